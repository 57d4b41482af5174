//! Lowers a right-hand side from Rust expression syntax into the DAG, rejecting what is not smooth.

use crate::ctxt::Ctxt;
use crate::dag::{Func, Graph, Id, Var};
use crate::float::FloatType;
use crate::limits::MAX_POWI_EXPONENT;
use proc_macro2::Span;
use std::collections::BTreeMap;
use syn::{BinOp, Expr, Lit, UnOp};

const ALLOWED: &str = "literals, states, parameters, the input, `+ - * /`, unary minus, parentheses \
     and the f64 methods powi, powf, sqrt, exp, ln, sin, cos, tan, tanh";

/// The names an expression may use, and the leaf each stands for.
pub struct Scope {
    pub names: BTreeMap<String, Var>,
    /// Fields of the struct that are not of the float type, with their types: not parameters.
    pub non_parameters: BTreeMap<String, String>,
    /// The float type of the generated code: parameter fields have it, and constants must
    /// fit it.
    pub float: FloatType,
    /// A readable list of the names, for messages.
    pub described: String,
}

/// A lowered right-hand side, with the first place each leaf occurs, for spanned errors.
pub struct Lowered {
    pub id: Id,
    pub occurrences: BTreeMap<Var, Span>,
}

/// Lowers one right-hand side. On error it reports to `cx` and returns `None`.
pub fn lower(
    cx: &mut Ctxt,
    graph: &mut Graph,
    scope: &Scope,
    state: &str,
    expr: &Expr,
) -> Option<Lowered> {
    let mut lowering = Lowering {
        cx,
        graph,
        scope,
        state,
        occurrences: BTreeMap::new(),
        failed: false,
    };
    let id = lowering.expr(expr);
    if lowering.failed {
        return None;
    }
    // Constant folding can turn `(-1.0).ln()` or `1.0 / 0.0` into NaN or infinity, which
    // would pass into the generated code unnoticed.
    if let Some(value) = lowering.graph.non_finite_constant(id) {
        cx.error_spanned(
            expr,
            format!("in the dynamics of {state}: a constant part evaluates to {value}; check for ln or sqrt of a negative number, or division by zero"),
        );
        return None;
    }
    let float = lowering.scope.float;
    if let Some(value) = lowering.graph.constant_beyond(id, float.max_value()) {
        cx.error_spanned(
            expr,
            format!(
                "in the dynamics of {state}: a constant ({value:e}) is beyond the range of {}, the plant's float type; rescale the dynamics",
                float.name()
            ),
        );
        return None;
    }
    Some(Lowered {
        id,
        occurrences: lowering.occurrences,
    })
}

struct Lowering<'a> {
    cx: &'a mut Ctxt,
    graph: &'a mut Graph,
    scope: &'a Scope,
    state: &'a str,
    occurrences: BTreeMap<Var, Span>,
    failed: bool,
}

impl Lowering<'_> {
    /// Reports an error and returns a placeholder so that lowering can go on and find more.
    fn error(&mut self, tokens: &dyn quote::ToTokens, message: String) -> Id {
        self.cx.error_spanned(
            tokens,
            format!("in the dynamics of {}: {message}", self.state),
        );
        self.failed = true;
        self.graph.constant(0.0)
    }

    fn expr(&mut self, expr: &Expr) -> Id {
        match expr {
            Expr::Lit(lit) => match literal(&lit.lit) {
                Ok(value) => self.graph.constant(value),
                Err(message) => self.error(lit, message),
            },
            Expr::Path(path) => match path.path.get_ident() {
                Some(ident) if path.qself.is_none() => {
                    match self.scope.names.get(&ident.to_string()) {
                        Some(&var) => {
                            self.occurrences.entry(var).or_insert_with(|| ident.span());
                            self.graph.var(var)
                        }
                        None => {
                            let message = match self.scope.non_parameters.get(&ident.to_string()) {
                                Some(ty) => format!(
                                    "`{ident}` is a field of type `{ty}`, and only `{float}` fields are parameters; declare it `{ident}: {float}`",
                                    float = self.scope.float.name()
                                ),
                                None => format!(
                                    "unknown identifier `{ident}`; expected {}",
                                    self.scope.described
                                ),
                            };
                            self.error(ident, message)
                        }
                    }
                }
                _ => self.error(path, format!("unsupported path; dynamics allow {ALLOWED}")),
            },
            Expr::Paren(paren) => self.expr(&paren.expr),
            Expr::Group(group) => self.expr(&group.expr),
            Expr::Unary(unary) => match unary.op {
                UnOp::Neg(_) => {
                    let inner = self.expr(&unary.expr);
                    self.graph.neg(inner)
                }
                _ => self.error(
                    unary,
                    format!("unsupported operator; dynamics allow {ALLOWED}"),
                ),
            },
            Expr::Binary(binary) => {
                let left = self.expr(&binary.left);
                let right = self.expr(&binary.right);
                match binary.op {
                    BinOp::Add(_) => self.graph.add(left, right),
                    BinOp::Sub(_) => self.graph.sub(left, right),
                    BinOp::Mul(_) => self.graph.mul(left, right),
                    BinOp::Div(_) => self.graph.div(left, right),
                    op => self.error(
                        &op,
                        format!("unsupported operator; dynamics allow {ALLOWED}"),
                    ),
                }
            }
            Expr::MethodCall(call) => self.method(call),
            other => self.error(
                other,
                format!("unsupported expression; dynamics allow {ALLOWED}"),
            ),
        }
    }

    fn method(&mut self, call: &syn::ExprMethodCall) -> Id {
        let receiver = self.expr(&call.receiver);
        let name = call.method.to_string();
        if call.turbofish.is_some() {
            return self.error(call, "methods take no type arguments here".to_owned());
        }
        match name.as_str() {
            "powi" => {
                let exponent = match call.args.iter().collect::<Vec<_>>().as_slice() {
                    [arg] => integer_literal(arg),
                    _ => None,
                };
                match exponent {
                    Some(k) if k.unsigned_abs() <= u64::from(MAX_POWI_EXPONENT.unsigned_abs()) => {
                        // Within ±MAX_POWI_EXPONENT, so it fits i32.
                        self.graph.powi(receiver, k as i32)
                    }
                    Some(k) => self.error(
                        &call.args,
                        format!(
                            "`powi({k})` has an exponent beyond ±{MAX_POWI_EXPONENT}, the limit; use `powf` for a large exponent"
                        ),
                    ),
                    None => self.error(
                        &call.args,
                        "`powi` takes one integer literal, e.g. `x1.powi(2)`".to_owned(),
                    ),
                }
            }
            "powf" => {
                let [arg] = call.args.iter().collect::<Vec<_>>()[..] else {
                    return self.error(
                        &call.args,
                        "`powf` takes one constant exponent, e.g. `x1.powf(1.5)`".to_owned(),
                    );
                };
                let exponent = self.expr(arg);
                match self.graph.as_const(exponent) {
                    Some(p) => self.graph.powf(receiver, p),
                    None => self.error(
                        arg,
                        "the exponent of `powf` must be a constant; a state or parameter exponent is not supported".to_owned(),
                    ),
                }
            }
            _ => match Func::from_name(&name) {
                Some(func) => {
                    if !call.args.is_empty() {
                        return self.error(&call.args, format!("`{name}` takes no arguments"));
                    }
                    self.graph.call(func, receiver)
                }
                None => {
                    let why = match name.as_str() {
                        "abs" | "signum" | "floor" | "ceil" | "round" | "trunc" | "max" | "min"
                        | "clamp" => {
                            format!(
                                "`{name}` is not smooth, and the design differentiates every right-hand side; use a smooth function"
                            )
                        }
                        _ => {
                            format!("`{name}` is not a supported method; dynamics allow {ALLOWED}")
                        }
                    };
                    self.error(&call.method, why)
                }
            },
        }
    }
}

/// A float or integer literal; a suffix other than `f64` (or an integer type for integers) is an error.
fn literal(lit: &Lit) -> Result<f64, String> {
    match lit {
        Lit::Float(f) if matches!(f.suffix(), "" | "f64") => f
            .base10_parse::<f64>()
            .map_err(|e| format!("not a number: {e}")),
        Lit::Int(i) if matches!(i.suffix(), "" | "f64") => i
            .base10_parse::<f64>()
            .map_err(|e| format!("not a number: {e}")),
        Lit::Float(_) | Lit::Int(_) => {
            Err("numbers in dynamics are f64; drop the suffix or write `f64`".to_owned())
        }
        _ => Err("only numeric literals are allowed in dynamics".to_owned()),
    }
}

/// An integer literal, possibly negated, as i64 so that an exponent too large for i32 is
/// reported as too large, not as not an integer.
fn integer_literal(expr: &Expr) -> Option<i64> {
    match expr {
        Expr::Lit(lit) => match &lit.lit {
            Lit::Int(i) => i.base10_parse::<i64>().ok(),
            _ => None,
        },
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => {
            integer_literal(&u.expr).and_then(i64::checked_neg)
        }
        Expr::Paren(p) => integer_literal(&p.expr),
        _ => None,
    }
}
