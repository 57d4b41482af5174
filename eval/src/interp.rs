//! The numeric interpreter: evaluates DAG nodes at a point, over f64 or dual numbers.
//!
//! It walks the same DAG the emitter prints, so agreement between the interpreter and the
//! generated code checks the emitter, and dual-number evaluation gives exact directional
//! derivatives that are independent of the design's own symbolic derivatives.

use backstep_design::Design;
use backstep_design::internals::{ActuatorConst, Func, Graph, Id, Node, Var};
use backstep_design::{LawKind, Signal};
use backstep_runtime::{Actuator, ActuatorParams, ControlError, Interval, domain};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the interpreter needs.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn constant(value: f64) -> Self;
    /// The real part, which decides the branch of a piecewise node.
    fn real(self) -> f64;
    fn powi(self, k: i32) -> Self;
    fn powf(self, p: f64) -> Self;
    fn apply(self, func: Func) -> Self;
}

impl Scalar for f64 {
    fn constant(value: f64) -> f64 {
        value
    }
    fn real(self) -> f64 {
        self
    }
    fn powi(self, k: i32) -> f64 {
        f64::powi(self, k)
    }
    fn powf(self, p: f64) -> f64 {
        f64::powf(self, p)
    }
    fn apply(self, func: Func) -> f64 {
        func.apply(self)
    }
}

/// A dual number a + b ε with ε² = 0: forward-mode differentiation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    pub re: f64,
    pub eps: f64,
}

impl Dual {
    pub fn new(re: f64, eps: f64) -> Dual {
        Dual { re, eps }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual::new(
            self.re / o.re,
            (self.eps * o.re - self.re * o.eps) / (o.re * o.re),
        )
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.re, -self.eps)
    }
}

impl Scalar for Dual {
    fn constant(value: f64) -> Dual {
        Dual::new(value, 0.0)
    }
    fn real(self) -> f64 {
        self.re
    }
    fn powi(self, k: i32) -> Dual {
        Dual::new(
            self.re.powi(k),
            // The DAG keeps |k| far inside i32 (`dag::MAX_NODE_EXPONENT`), so this never saturates.
            f64::from(k) * self.re.powi(k.saturating_sub(1)) * self.eps,
        )
    }
    fn powf(self, p: f64) -> Dual {
        Dual::new(self.re.powf(p), p * self.re.powf(p - 1.0) * self.eps)
    }
    fn apply(self, func: Func) -> Dual {
        let x = self.re;
        let (value, slope) = match func {
            Func::Sqrt => (x.sqrt(), 0.5 / x.sqrt()),
            Func::Exp => (x.exp(), x.exp()),
            Func::Ln => (x.ln(), 1.0 / x),
            Func::Sin => (x.sin(), x.cos()),
            Func::Cos => (x.cos(), -x.sin()),
            Func::Tan => (x.tan(), 1.0 + x.tan() * x.tan()),
            Func::Tanh => (x.tanh(), 1.0 - x.tanh() * x.tanh()),
        };
        Dual::new(value, slope * self.eps)
    }
}

/// A leaf had no value.
#[derive(Clone, Debug, PartialEq)]
pub struct Unbound(pub Var);

/// Evaluates `outputs`, looking leaves up with `leaf`. Only the nodes the outputs need are visited.
pub fn evaluate<T: Scalar>(
    graph: &Graph,
    outputs: &[Id],
    leaf: impl Fn(Var) -> Option<T>,
) -> Result<Vec<T>, Unbound> {
    let Some(top) = outputs.iter().max() else {
        return Ok(Vec::new());
    };
    let mut needed = vec![false; top.index() + 1];
    for o in outputs {
        needed[o.index()] = true;
    }
    // Children have smaller ids, so one backward sweep marks everything needed.
    for id in graph.ids().take(needed.len()).rev() {
        if needed[id.index()] {
            graph
                .node(id)
                .for_each_child(|child| needed[child.index()] = true);
        }
    }
    // One forward sweep in id order computes every needed node after its children, so a
    // node's operands are always already in `values` (the unneeded slots are never read).
    let mut values: Vec<T> = vec![T::constant(0.0); needed.len()];
    for id in graph.ids().take(needed.len()) {
        let i = id.index();
        if !needed[i] {
            continue;
        }
        let get = |id: Id| values[id.index()];
        let value = match graph.node(id) {
            Node::Const(k) => T::constant(k.value()),
            Node::Var(v) => leaf(*v).ok_or(Unbound(*v))?,
            Node::Add(ops) => ops
                .iter()
                .skip(1)
                .fold(get(ops[0]), |acc, &op| acc + get(op)),
            Node::Mul(ops) => ops
                .iter()
                .skip(1)
                .fold(get(ops[0]), |acc, &op| acc * get(op)),
            Node::Scale(c, x) => T::constant(c.value()) * get(*x),
            Node::Powi(base, k) => get(*base).powi(*k),
            Node::Powf(base, p) => get(*base).powf(p.value()),
            Node::Call(func, arg) => get(*arg).apply(*func),
            Node::Held(x) => get(*x),
            Node::Select {
                cond,
                positive,
                otherwise,
            } => {
                if get(*cond).real() > 0.0 {
                    get(*positive)
                } else {
                    get(*otherwise)
                }
            }
        };
        values[i] = value;
    }
    Ok(outputs.iter().map(|o| values[o.index()]).collect())
}

/// One evaluation point of the CLI's `eval` contract.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    pub x: Vec<f64>,
    pub u: f64,
    #[serde(rename = "yd")]
    pub y_d: Vec<f64>,
    #[serde(default)]
    pub lo: Vec<f64>,
    #[serde(default)]
    pub hi: Vec<f64>,
    pub k: Vec<f64>,
    pub p1: f64,
    pub p2: f64,
    #[serde(rename = "umin")]
    pub u_min: f64,
    #[serde(rename = "umax")]
    pub u_max: f64,
    #[serde(default)]
    pub delta: Option<f64>,
    /// The estimates theta_hat, in the order of the spec's `unknown` (an adaptive spec's
    /// points only; default the parameters' nominal values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_hat: Option<Vec<f64>>,
    /// Gamma's diagonal, each >= 0 (an adaptive spec's points only, where it is required).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<Vec<f64>>,
}

/// One result of the `eval` contract.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct SignalValues {
    pub phi: Vec<f64>,
    pub eta: Vec<f64>,
    pub eta_dot: Vec<f64>,
    pub rho: f64,
    #[serde(rename = "uc")]
    pub u_c: f64,
    pub v: f64,
    pub v_dot: f64,
    /// The update law theta_hat' = Gamma tau_{n+1} (an adaptive spec's points only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_hat_dot: Option<Vec<f64>>,
}

/// Why a point cannot be evaluated: it does not fit the design, or lies outside the law's
/// domain (the same checks as the runtime's controllers, from `backstep_runtime::domain`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PointError {
    #[error("`{name}` has {got} entries but this order-{order} plant needs {want}")]
    Length {
        name: &'static str,
        got: usize,
        want: usize,
        order: usize,
    },
    #[error("the constrained mode needs `delta`")]
    MissingDelta,
    #[error(
        "the spec lists unknown parameters, so the adaptive law needs `adaptation`, Gamma's diagonal ({count} values >= 0, in the order of `unknown`; 0 holds an estimate)"
    )]
    MissingAdaptation { count: usize },
    #[error("the spec lists no unknown parameters, so its laws take no `{name}`; remove it")]
    NotAdaptive { name: &'static str },
    #[error("no value for {0:?}; give every parameter a default in [params]")]
    Unbound(Var),
    #[error("outside the law's domain: {}", describe(.0))]
    Domain(ControlError),
    /// A block plant's matrix is singular (or too ill-conditioned to solve with) here.
    #[error(
        "outside the law's domain: {matrix} is singular at {at} (its reciprocal condition number is {reciprocal_condition:.3e}, below {threshold:e}, the threshold); the law solves with {matrix}, so it is undefined here"
    )]
    Singular {
        matrix: String,
        at: String,
        reciprocal_condition: f64,
        threshold: f64,
    },
    /// A block plant's point gives bounds to an output the spec leaves unbounded, or none to
    /// one it bounds.
    #[error(
        "`{side}[{channel}]` (output {output}): {}",
        if *.unbounded { "the spec lists this output as `unbounded`, so the barrier law takes no bounds for it; write null" } else { "the barrier law bounds this output, so it needs its jet here" }
    )]
    BoundsOfOutput {
        side: &'static str,
        channel: usize,
        output: String,
        unbounded: bool,
    },
    /// An error of one channel of a block plant's point: an input's, an output's.
    #[error("{channel}: {error}")]
    Channel {
        channel: String,
        error: Box<PointError>,
    },
}

impl PointError {
    /// `Ok` where a vector `name` has the `want` entries an order-`order` plant needs, the
    /// length error otherwise: every point's one rule for its lengths.
    pub(crate) fn expect_length(
        name: &'static str,
        got: usize,
        want: usize,
        order: usize,
    ) -> Result<(), PointError> {
        if got == want {
            Ok(())
        } else {
            Err(PointError::Length {
                name,
                got,
                want,
                order,
            })
        }
    }
}

/// A domain error in the words of a point, which has no time.
pub(crate) fn describe(error: &ControlError) -> String {
    match *error {
        ControlError::InfeasibleReference {
            y_lo, y_d, y_hi, ..
        } => format!(
            "the barrier law needs y_lo < y_d < y_hi, but y_lo = {y_lo}, y_d = {y_d}, y_hi = {y_hi}"
        ),
        ControlError::OutputOutOfBounds { y_lo, y, y_hi, .. } => format!(
            "the barrier law needs y_lo < y < y_hi, but y_lo = {y_lo}, y = {y}, y_hi = {y_hi}"
        ),
        ControlError::SaturationReached { u, h } => format!(
            "h(u) = {h} at u = {u}: the law needs u strictly inside (u_min, u_max), where h(u) > 0"
        ),
        other => other.to_string(),
    }
}

impl Point {
    /// Checks the lengths of the point's vectors against the design.
    pub fn check(&self, design: &Design, constrained: bool) -> Result<(), PointError> {
        let order = design.model().order();
        let expect = |name, got, want| PointError::expect_length(name, got, want, order);
        expect("x", self.x.len(), order)?;
        expect("yd", self.y_d.len(), design.jet_len())?;
        expect("k", self.k.len(), design.gain_count())?;
        self.check_adaptation(design, &expect)?;
        if constrained {
            expect("lo", self.lo.len(), design.jet_len())?;
            expect("hi", self.hi.len(), design.jet_len())?;
            if self.delta.is_none() {
                return Err(PointError::MissingDelta);
            }
        }
        Ok(())
    }

    /// theta_hat and Gamma: given for an adaptive spec's points only, with one value per
    /// unknown; Gamma required.
    fn check_adaptation(
        &self,
        design: &Design,
        expect: &dyn Fn(&'static str, usize, usize) -> Result<(), PointError>,
    ) -> Result<(), PointError> {
        let count = design.unknown_count();
        if !design.is_adaptive() {
            if self.theta_hat.is_some() {
                return Err(PointError::NotAdaptive { name: "theta_hat" });
            }
            if self.adaptation.is_some() {
                return Err(PointError::NotAdaptive { name: "adaptation" });
            }
            return Ok(());
        }
        if let Some(theta_hat) = &self.theta_hat {
            expect("theta_hat", theta_hat.len(), count)?;
        }
        match &self.adaptation {
            Some(adaptation) => expect("adaptation", adaptation.len(), count),
            None => Err(PointError::MissingAdaptation { count }),
        }
    }

    /// Checks that the point lies in the law's domain, by the runtime's own rules: the
    /// actuator constants, u inside its bounds, positive gains, finite inputs, every g_i
    /// finite and non-zero here, and for the barrier law delta > 0 and the output and the
    /// reference strictly inside the bounds.
    pub fn check_domain(&self, design: &Design, constrained: bool) -> Result<(), PointError> {
        let g = evaluate(design.model().graph(), design.model().g(), |v| {
            self.leaf(design, v)
        })
        .map_err(|Unbound(var)| PointError::Unbound(var))?;
        self.view()
            .check_domain(design.model().gamma(), &g, constrained)?;
        if let Some(theta_hat) = &self.theta_hat {
            domain::estimates(theta_hat).map_err(PointError::Domain)?;
        }
        if let Some(adaptation) = &self.adaptation {
            domain::adaptation_gains(adaptation).map_err(PointError::Domain)?;
        }
        Ok(())
    }

    /// The point as the slices a batch holds.
    fn view(&self) -> PointView<'_> {
        PointView {
            x: &self.x,
            u: self.u,
            y_d: &self.y_d,
            lo: &self.lo,
            hi: &self.hi,
            k: &self.k,
            actuator: ActuatorParams {
                u_min: self.u_min,
                u_max: self.u_max,
                p1: self.p1,
                p2: self.p2,
            },
            delta: self.delta,
        }
    }

    /// The value of a leaf at this point; parameters take the spec's defaults.
    pub fn leaf(&self, design: &Design, var: Var) -> Option<f64> {
        match var {
            Var::State(i) => self.x.get(i).copied(),
            Var::Input(0) => Some(self.u),
            Var::Input(_) => None,
            Var::Param(i) => design.model().params().get(i).and_then(|p| p.default),
            Var::Ref(0, k) => self.y_d.get(k).copied(),
            Var::Lower(0, k) => self.lo.get(k).copied(),
            Var::Upper(0, k) => self.hi.get(k).copied(),
            // One output's jets: a point has no other.
            Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => None,
            Var::Gain(i) => self.k.get(i).copied(),
            Var::Actuator(ActuatorConst::P1, 0) => Some(self.p1),
            Var::Actuator(ActuatorConst::P2, 0) => Some(self.p2),
            Var::Actuator(ActuatorConst::UMin, 0) => Some(self.u_min),
            Var::Actuator(ActuatorConst::UMax, 0) => Some(self.u_max),
            // One input's actuator: a point has no other.
            Var::Actuator(..) => None,
            Var::Delta(_) => self.delta,
            Var::Estimate(k) => match &self.theta_hat {
                Some(theta_hat) => theta_hat.get(k).copied(),
                None => design
                    .model()
                    .unknown()
                    .get(k)
                    .and_then(|&index| design.model().params()[index].default),
            },
            Var::Adaptation(k) => self.adaptation.as_ref()?.get(k).copied(),
        }
    }
}

/// One point's inputs, borrowed: a [`Point`]'s or a row of a batch's, checked by one rule.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PointView<'a> {
    pub x: &'a [f64],
    pub u: f64,
    pub y_d: &'a [f64],
    /// Empty for the tracking law.
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    pub k: &'a [f64],
    pub actuator: ActuatorParams,
    pub delta: Option<f64>,
}

impl PointView<'_> {
    /// Checks that the point lies in the law's domain, by the runtime's own rules (see
    /// [`Point::check_domain`]), with the input gains `g` already evaluated at it.
    pub fn check_domain(&self, gamma: f64, g: &[f64], constrained: bool) -> Result<(), PointError> {
        self.check_domain_sharing(gamma, g, constrained, &SharedChecks::default())
    }

    /// [`PointView::check_domain`], the checks of the inputs a batch shares taken from
    /// `shared`, where a batch checked them once: the same checks in the same order, so a
    /// point fails with the error it would fail with alone.
    pub fn check_domain_sharing(
        &self,
        gamma: f64,
        g: &[f64],
        constrained: bool,
        shared: &SharedChecks,
    ) -> Result<(), PointError> {
        let actuator = shared.actuator.unwrap_or_else(|| self.actuator(gamma));
        let actuator = actuator.map_err(PointError::Domain)?;
        domain::state(self.x).map_err(PointError::Domain)?;
        domain::input(&actuator, self.u).map_err(PointError::Domain)?;
        let gains = shared.gains.unwrap_or_else(|| domain::gains(self.k));
        gains.map_err(PointError::Domain)?;
        let jets = shared.jets.unwrap_or_else(|| self.jets_finite());
        jets.map_err(PointError::Domain)?;
        domain::input_gains(g).map_err(PointError::Domain)?;
        if constrained {
            let delta = shared.delta.unwrap_or_else(|| self.delta_valid());
            delta.map_err(PointError::Domain)?;
            let bounds = Interval {
                lo: self.lo[0],
                hi: self.hi[0],
            };
            domain::reference_inside(0.0, self.y_d[0], bounds).map_err(PointError::Domain)?;
            domain::output_inside(0.0, self.x[0], bounds).map_err(PointError::Domain)?;
        }
        Ok(())
    }

    /// The actuator's constants checked (with the plant's gamma).
    pub fn actuator(&self, gamma: f64) -> Result<Actuator, ControlError> {
        Actuator::new(self.actuator, gamma)
    }

    /// Every entry of the reference's and the bounds' jets finite.
    pub fn jets_finite(&self) -> Result<(), ControlError> {
        for jet in [self.y_d, self.lo, self.hi] {
            if let Some((order, &value)) = jet.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(ControlError::NonFiniteReference {
                    order,
                    t: 0.0,
                    value,
                });
            }
        }
        Ok(())
    }

    /// delta > 0, finite.
    pub fn delta_valid(&self) -> Result<(), ControlError> {
        domain::delta(self.delta.unwrap_or(f64::NAN))
    }
}

/// The outcomes of the checks on inputs that every point of a batch shares, each taken once
/// (`None`: given per point, checked at each).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SharedChecks {
    pub actuator: Option<Result<Actuator, ControlError>>,
    pub gains: Option<Result<(), ControlError>>,
    pub jets: Option<Result<(), ControlError>>,
    pub delta: Option<Result<(), ControlError>>,
}

/// A signal's value, or the error that names it when it is NaN or infinite: a law's value is
/// never NaN in an answer.
pub(crate) fn finite_signal(law: LawKind, signal: Signal, value: f64) -> Result<f64, PointError> {
    if value.is_finite() {
        return Ok(value);
    }
    Err(PointError::Domain(ControlError::NonFiniteSignal {
        signal: signal.field(law),
        index: match signal {
            Signal::Phi(i) | Signal::Eta(i) | Signal::EtaDot(i) | Signal::ThetaHatDot(i) => Some(i),
            _ => None,
        },
        value,
    }))
}

impl SignalValues {
    /// The `eval` result's shape from a value per signal of a law of order `n`.
    fn from_table(n: usize, value: &BTreeMap<Signal, f64>) -> SignalValues {
        let vector = |entry: fn(usize) -> Signal| (0..n).map(|i| value[&entry(i)]).collect();
        SignalValues {
            phi: vector(Signal::Phi),
            eta: vector(Signal::Eta),
            eta_dot: vector(Signal::EtaDot),
            rho: value[&Signal::Rho(0)],
            u_c: value[&Signal::Uc(0)],
            v: value[&Signal::Lyapunov],
            v_dot: value[&Signal::LyapunovRate],
            theta_hat_dot: None,
        }
    }
}

/// A first-order bound on each signal's rounding error at `point`, for the law's generated
/// code run in a float type of unit roundoff `unit` (2^-24 for f32) on inputs rounded to that
/// type: the running error analysis of [`crate::Tape::rounding_bounds`] over the schedule the
/// code is printed from. The f32 laws are tested against the f64 ones within it.
pub fn rounding_error_bounds(
    design: &Design,
    law: LawKind,
    point: &Point,
    unit: f64,
) -> Result<SignalValues, PointError> {
    let tape = crate::Tape::compile(design, law);
    let mut registers = tape.registers();
    if let Some(&var) = tape
        .leaves()
        .iter()
        .find(|&&var| point.leaf(design, var).is_none())
    {
        return Err(PointError::Unbound(var));
    }
    tape.run(&mut registers, |var| {
        point.leaf(design, var).unwrap_or(f64::NAN)
    });
    let bounds = tape.rounding_bounds(&registers, unit);
    let value: BTreeMap<Signal, f64> = tape
        .signals()
        .iter()
        .enumerate()
        .map(|(index, signal)| (*signal, tape.output_of(&bounds, index)))
        .collect();
    Ok(SignalValues::from_table(design.model().order(), &value))
}

/// Evaluates every signal of a law at `point` through the interpreter, by the signal table:
/// for a spec that lists unknowns, the adaptive law's, with theta_hat' (the `eval`
/// contract). A signal that comes out NaN or infinite is an error, never an answer.
pub fn evaluate_signals(
    design: &Design,
    law: LawKind,
    point: &Point,
) -> Result<SignalValues, PointError> {
    if design.is_adaptive() {
        evaluate_table(design, law, point, &design.adaptive_signals(law))
    } else {
        evaluate_table(design, law, point, &design.signals(law))
    }
}

/// [`evaluate_signals`] for the law that knows its plant, also where the spec lists
/// unknowns (they take their `[params]` values): the law the runtime's traits run.
pub fn evaluate_known_signals(
    design: &Design,
    law: LawKind,
    point: &Point,
) -> Result<SignalValues, PointError> {
    evaluate_table(design, law, point, &design.signals(law))
}

fn evaluate_table(
    design: &Design,
    law: LawKind,
    point: &Point,
    signals: &[(Signal, Id)],
) -> Result<SignalValues, PointError> {
    let ids: Vec<Id> = signals.iter().map(|(_, id)| *id).collect();
    let values = evaluate(design.model().graph(), &ids, |v| point.leaf(design, v))
        .map_err(|Unbound(var)| PointError::Unbound(var))?;
    let value: BTreeMap<Signal, f64> = signals
        .iter()
        .zip(&values)
        .map(|((signal, _), &value)| (*signal, value))
        .collect();
    // Every signal finite, named as in the generated code.
    for (&signal, &v) in &value {
        finite_signal(law, signal, v)?;
    }
    let mut values = SignalValues::from_table(design.model().order(), &value);
    let p = design.unknown_count();
    if value.contains_key(&Signal::ThetaHatDot(0)) {
        values.theta_hat_dot = Some((0..p).map(|k| value[&Signal::ThetaHatDot(k)]).collect());
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    // The graph's constant folding, checked by evaluating what it keeps: folding stops
    // where the folded constant would leave f64's range.
    #[test]
    fn constants_that_would_underflow_or_overflow_stay_unfolded() {
        // ((2a)^-2)^1023 at a = 0.5 is 1, but distributing the power over the constant gives
        // 0.25^1023 = 2^-2046, which underflows to 0: folding it would make the term vanish.
        let mut g = Graph::new();
        let a = g.var(Var::Param(0));
        let two_a = g.add(a, a);
        let inverse_square = g.powi(two_a, -2);
        let power = g.powi(inverse_square, 1023);
        let at_half = |g: &Graph, id| {
            evaluate(g, &[id], |v| (v == Var::Param(0)).then_some(0.5)).expect("bound")[0]
        };
        assert_eq!(at_half(&g, power), 1.0);
        // Two scales whose product overflows stay nested and are computed in order.
        let big = g.scale(1e300, a);
        let bigger = g.scale(1e300, big);
        assert_eq!(at_half(&g, bigger), 1e300 * (1e300 * 0.5));
        assert!(matches!(g.node(bigger), Node::Scale(_, inner) if *inner == big));
        // And a product of constants that underflows keeps its factors.
        let tiny = g.constant(1e-200);
        let huge = g.constant(1e300);
        let product = g.mul_all(&[tiny, tiny, a, huge]);
        // The exact value is 1e-400 * 1e300 * 0.5 = 5e-101 (1e-200 * 1e-200 alone would be 0).
        let expected = 5e-101;
        let got = at_half(&g, product);
        assert!((got - expected).abs() <= 1e-12 * expected, "{got}");
    }
}
