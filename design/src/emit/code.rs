//! Code trees: a rendered expression one step above tokens, its operation count, and its
//! printing with the parentheses precedence needs.

use crate::dag::Func;
use crate::spec::FloatType;
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

/// A rendered expression, one step above tokens.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Code {
    Local(Ident),
    Literal(f64),
    Add(Box<Code>, Box<Code>),
    Sub(Box<Code>, Box<Code>),
    Mul(Box<Code>, Box<Code>),
    Div(Box<Code>, Box<Code>),
    Neg(Box<Code>),
    /// A smooth function of the runtime's `math`.
    Func(Func, Box<Code>),
    /// `base^k`, k >= 2 (a negative power prints as a quotient).
    Powi(Box<Code>, i32),
    /// `base.powf(p)` for a constant, non-integer p.
    Powf(Box<Code>, f64),
    Select(Box<Code>, Box<Code>, Box<Code>),
}

impl Code {
    /// Arithmetic operations and function calls; loads and constants are free.
    pub(crate) fn operations(&self) -> usize {
        match self {
            Code::Local(_) | Code::Literal(_) => 0,
            Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) | Code::Div(a, b) => {
                1 + a.operations() + b.operations()
            }
            Code::Neg(a) | Code::Func(_, a) | Code::Powi(a, _) | Code::Powf(a, _) => {
                1 + a.operations()
            }
            // The comparison counts; only one branch runs, but both are counted, as written.
            Code::Select(c, a, b) => 1 + c.operations() + a.operations() + b.operations(),
        }
    }

    /// Whether the tree has an addition or subtraction with a product for an operand. The
    /// trees are shallow (`schedule::MAX_INLINE_DEPTH`), so the recursion is too.
    pub(crate) fn has_multiply_add(&self) -> bool {
        // Conservative: a negated product counts too, as `c - a * b` may print from it.
        let is_product = |c: &Code| match c {
            Code::Mul(..) => true,
            Code::Neg(inner) => matches!(**inner, Code::Mul(..)),
            _ => false,
        };
        match self {
            Code::Local(_) | Code::Literal(_) => false,
            Code::Add(a, b) | Code::Sub(a, b) => {
                is_product(a) || is_product(b) || a.has_multiply_add() || b.has_multiply_add()
            }
            Code::Mul(a, b) | Code::Div(a, b) => a.has_multiply_add() || b.has_multiply_add(),
            Code::Neg(a) => a.has_multiply_add(),
            Code::Func(_, a) | Code::Powi(a, _) | Code::Powf(a, _) => a.has_multiply_add(),
            Code::Select(c, a, b) => {
                c.has_multiply_add() || a.has_multiply_add() || b.has_multiply_add()
            }
        }
    }

    /// Binding strength: higher binds tighter.
    fn precedence(&self) -> u8 {
        match self {
            Code::Select(..) => 0,
            Code::Add(..) | Code::Sub(..) => 1,
            Code::Mul(..) | Code::Div(..) => 2,
            Code::Neg(_) => 3,
            Code::Literal(v) if *v < 0.0 => 3,
            Code::Local(_)
            | Code::Literal(_)
            | Code::Func(..)
            | Code::Powi(..)
            | Code::Powf(..) => 4,
        }
    }

    /// The expression printed, its constants as literals of the float type.
    pub(crate) fn tokens(&self, float: FloatType) -> TokenStream {
        let binary = |a: &Code, op: TokenStream, b: &Code, level: u8| {
            let a = wrap(a, a.precedence() < level, float);
            let b = wrap(b, b.precedence() <= level, float);
            quote!(#a #op #b)
        };
        match self {
            Code::Local(ident) => quote!(#ident),
            Code::Literal(v) => literal_in(*v, float),
            Code::Add(a, b) => binary(a, quote!(+), b, 1),
            Code::Sub(a, b) => binary(a, quote!(-), b, 1),
            Code::Mul(a, b) => binary(a, quote!(*), b, 2),
            Code::Div(a, b) => binary(a, quote!(/), b, 2),
            Code::Neg(a) => {
                let inner = wrap(a, a.precedence() <= 3, float);
                quote!(-#inner)
            }
            Code::Func(func, arg) => {
                let name = format_ident!("{}", func.name());
                let arg = arg.tokens(float);
                quote!(math::#name(#arg))
            }
            Code::Powi(base, k) => {
                let (base, k) = (base.tokens(float), Literal::i32_unsuffixed(*k));
                quote!(math::powi(#base, #k))
            }
            Code::Powf(base, p) => {
                let (base, p) = (base.tokens(float), literal_in(*p, float));
                quote!(math::powf(#base, #p))
            }
            Code::Select(c, a, b) => {
                let (c, a, b) = (
                    wrap(c, c.precedence() == 0, float),
                    a.tokens(float),
                    b.tokens(float),
                );
                quote!(if #c > 0.0 { #a } else { #b })
            }
        }
    }
}

/// Left-associative binary operators: the right operand needs parentheses at equal
/// precedence, which `tokens` asks of `wrap`.
fn wrap(code: &Code, parenthesize: bool, float: FloatType) -> TokenStream {
    let tokens = code.tokens(float);
    if parenthesize {
        quote!((#tokens))
    } else {
        tokens
    }
}

/// A finite constant. Lowering rejects right-hand sides with non-finite constants, the
/// validator non-finite parameter values, and `Design::check_leaves` every law and plant
/// function that would hold one, so no other value reaches here.
pub(crate) fn literal(v: f64) -> TokenStream {
    debug_assert!(v.is_finite(), "non-finite literal {v}");
    signed(Literal::f64_unsuffixed(v.abs()), v < 0.0)
}

/// A finite constant as a literal of the float type: for f32, the f32 nearest to the value,
/// printed in the fewest digits that give it back (`0.3`, not the f64 `0.30000000000000004`).
/// The design checks that every constant of an f32 plant is within f32's range.
pub(crate) fn literal_in(v: f64, float: FloatType) -> TokenStream {
    match float {
        FloatType::F64 => literal(v),
        FloatType::F32 => {
            #[allow(clippy::cast_possible_truncation)]
            let single = v as f32;
            debug_assert!(single.is_finite(), "f32 literal out of range {v}");
            signed(Literal::f32_unsuffixed(single.abs()), single < 0.0)
        }
    }
}

/// A literal's magnitude with its sign as a unary minus: a negative literal token would not
/// print as a unary expression that the precedence rules know.
fn signed(magnitude: Literal, negative: bool) -> TokenStream {
    if negative {
        quote!(-#magnitude)
    } else {
        quote!(#magnitude)
    }
}

pub(crate) fn fold(items: Vec<Code>, op: fn(Box<Code>, Box<Code>) -> Code) -> Code {
    let mut iter = items.into_iter();
    let first = iter.next().unwrap_or(Code::Literal(1.0));
    iter.fold(first, |acc, next| op(Box::new(acc), Box::new(next)))
}

/// `base^k` for k >= 1: the base itself for k = 1, else a `powi` call. The DAG keeps |k|
/// within `dag::MAX_NODE_EXPONENT`, far inside i32, so the conversion never saturates.
pub(crate) fn power_code(base: Code, k: u32) -> Code {
    if k == 1 {
        base
    } else {
        Code::Powi(Box::new(base), i32::try_from(k).unwrap_or(i32::MAX))
    }
}
