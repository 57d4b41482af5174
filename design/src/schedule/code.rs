//! Code trees: a statement's expression as every backend prints it, and its operation count.

use crate::dag::Func;

/// A statement's expression, one step above any language's tokens: what a backend prints
/// (with the parentheses its precedence needs) and what the counts count.
#[derive(Clone, Debug, PartialEq)]
pub enum Code {
    /// A local of the body (a leaf's, a shared node's or an output's), by name.
    Local(String),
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
    pub fn operations(&self) -> usize {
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
    pub fn has_multiply_add(&self) -> bool {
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

    /// Binding strength, higher binding tighter, as Rust and C both rank these: a select
    /// (an `if` or `?:`), then sums, then products, then negation, then the atoms.
    pub fn precedence(&self) -> u8 {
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
