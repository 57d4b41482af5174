//! The one schedule printer: a body's statements and its expressions with the parentheses
//! precedence needs, generic over a small [`Syntax`] that each backend implements.
//!
//! The precedence levels ([`Code::precedence`]) and the rule for each operator's operands
//! live here once; a backend says only how a token of its language is spelled.

use crate::dag::{Func, Var};
use crate::schedule::{Code, Schedule, StepValue};
use std::collections::{BTreeMap, BTreeSet};

/// A binary operator of [`Code`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Operator {
    Add,
    Sub,
    Mul,
    Div,
}

impl Operator {
    /// The operator as Rust and C both spell it.
    pub(crate) fn symbol(self) -> &'static str {
        match self {
            Operator::Add => "+",
            Operator::Sub => "-",
            Operator::Mul => "*",
            Operator::Div => "/",
        }
    }
}

/// `a op b`, as Rust and C both spell it in text.
pub(crate) fn binary_text(a: &str, op: Operator, b: &str) -> String {
    format!("{a} {} {b}", op.symbol())
}

/// `-a`, as Rust and C both spell it in text.
pub(crate) fn negated_text(a: &str) -> String {
    format!("-{a}")
}

/// `(a)`, as Rust and C both spell it in text.
pub(crate) fn parenthesized_text(a: &str) -> String {
    format!("({a})")
}

/// How a language spells a schedule: its expressions and its statements.
pub(crate) trait Syntax {
    /// An expression or a run of statements, printed.
    type Out;

    /// Whether a conditional's branches are parenthesized when they are conditionals
    /// themselves (C's `?:` binds loosest; Rust's `if` has braces).
    const PARENTHESIZED_BRANCHES: bool;

    /// Whether a sine and a cosine of one argument are printed as one call
    /// ([`Syntax::bind_sin_cos`]).
    fn pairs_sin_cos(&self) -> bool;

    /// A local (or a parameter bound to one), by its name in the schedule.
    fn local(&self, name: &str) -> Self::Out;
    /// A finite constant in the float type.
    fn literal(&self, value: f64) -> Self::Out;
    /// A leaf's load from the function's parameters.
    fn load(&self, var: Var) -> Self::Out;
    fn binary(&self, a: Self::Out, op: Operator, b: Self::Out) -> Self::Out;
    fn negate(&self, a: Self::Out) -> Self::Out;
    fn parenthesized(&self, a: Self::Out) -> Self::Out;
    fn call(&self, func: Func, argument: Self::Out) -> Self::Out;
    fn powi(&self, base: Self::Out, k: i32) -> Self::Out;
    fn powf(&self, base: Self::Out, exponent: f64) -> Self::Out;
    /// `if condition > 0 { a } else { b }`.
    fn select(&self, condition: Self::Out, a: Self::Out, b: Self::Out) -> Self::Out;
    /// The statement that binds `local` to `value`.
    fn bind(&self, local: &str, value: Self::Out) -> Self::Out;
    /// The statement that binds a sine and a cosine of one argument, where the language
    /// pairs them.
    fn bind_sin_cos(&self, sin: &str, cos: &str, argument: Self::Out) -> Self::Out;
    /// Statements, in order.
    fn sequence(&self, statements: Vec<Self::Out>) -> Self::Out;
}

/// An expression printed, each operand parenthesized where precedence needs it.
pub(crate) fn expression<S: Syntax>(syntax: &S, code: &Code) -> S::Out {
    let wrap = |code: &Code, parenthesize: bool| {
        let printed = expression(syntax, code);
        if parenthesize {
            syntax.parenthesized(printed)
        } else {
            printed
        }
    };
    // Binary operators are left-associative: the right operand needs parentheses at equal
    // precedence too.
    let binary = |a: &Code, op: Operator, b: &Code, level: u8| {
        syntax.binary(
            wrap(a, a.precedence() < level),
            op,
            wrap(b, b.precedence() <= level),
        )
    };
    match code {
        Code::Local(name) => syntax.local(name),
        Code::Literal(v) => syntax.literal(*v),
        Code::Add(a, b) => binary(a, Operator::Add, b, 1),
        Code::Sub(a, b) => binary(a, Operator::Sub, b, 1),
        Code::Mul(a, b) => binary(a, Operator::Mul, b, 2),
        Code::Div(a, b) => binary(a, Operator::Div, b, 2),
        Code::Neg(a) => syntax.negate(wrap(a, a.precedence() <= 3)),
        Code::Func(func, arg) => syntax.call(*func, expression(syntax, arg)),
        Code::Powi(base, k) => syntax.powi(expression(syntax, base), *k),
        Code::Powf(base, p) => syntax.powf(expression(syntax, base), *p),
        Code::Select(c, a, b) => {
            let branch =
                |code: &Code| wrap(code, S::PARENTHESIZED_BRANCHES && code.precedence() == 0);
            syntax.select(wrap(c, c.precedence() == 0), branch(a), branch(b))
        }
    }
}

/// A body's statements in the schedule's order (see [`statements_in`]).
pub(crate) fn statements<S: Syntax>(syntax: &S, body: &Schedule) -> S::Out {
    let order: Vec<usize> = (0..body.steps().len()).collect();
    statements_in(syntax, body, &order)
}

/// A body's statements in `order`, a permutation of the steps' indices with every step
/// after those it reads (the schedule's own, or [`Schedule::first_use_order`]): one binding
/// per step (a parameter step binds nothing: the parameter is the local); a sine and a
/// cosine of one argument as one, where the language pairs them, at the first of their two
/// steps printed.
pub(crate) fn statements_in<S: Syntax>(syntax: &S, body: &Schedule, order: &[usize]) -> S::Out {
    let steps = body.steps();
    debug_assert_eq!(order.len(), steps.len(), "the order is of every step");
    // Each paired step's pair, by either of its two indices.
    let mut pair_of: BTreeMap<usize, (usize, usize)> = BTreeMap::new();
    if syntax.pairs_sin_cos() {
        for &(sin, cos) in body.sin_cos_pairs().values() {
            pair_of.insert(sin, (sin, cos));
            pair_of.insert(cos, (sin, cos));
        }
    }
    let mut printed_pairs = BTreeSet::new();
    let mut printed = Vec::with_capacity(steps.len());
    for &index in order {
        let step = &steps[index];
        if let Some(&(sin, cos)) = pair_of.get(&index)
            && let StepValue::Node {
                code: Code::Func(_, arg),
                ..
            } = &steps[sin].value
        {
            // Both steps read the argument's locals, so they are bound before the first.
            if printed_pairs.insert(sin) {
                let argument = expression(syntax, arg);
                printed.push(syntax.bind_sin_cos(&steps[sin].local, &steps[cos].local, argument));
            }
            continue;
        }
        let value = match &step.value {
            StepValue::Parameter(_) => continue,
            StepValue::Load(var) => syntax.load(*var),
            StepValue::Node { code, .. } | StepValue::Alias(code) => expression(syntax, code),
        };
        printed.push(syntax.bind(&step.local, value));
    }
    syntax.sequence(printed)
}
