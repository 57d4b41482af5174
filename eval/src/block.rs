//! The `eval` contract of a block plant (m inputs, docs/mimo.md): its points, their checks
//! (each G_i, and M, regular at the point), its results, and the Lyapunov identity along
//! its closed loop.
//!
//! A single-input plant's points keep their own format ([`crate::Point`]); this one differs
//! where a value is per input or per output: `u` a list of m, `yd`, `lo`, `hi` lists of m
//! jets, the actuator's constants and each level's gains a number (every channel) or a list
//! of m.

use crate::interp::{Dual, PointError, Unbound, evaluate, finite_signal};
use backstep_design::internals::{ActuatorConst, Id, Var};
use backstep_design::{Design, LawKind, Shape, Signal};
use backstep_runtime::{Actuator, ActuatorParams, ControlError, Interval, domain};
use serde::{Deserialize, Serialize};

/// The reciprocal condition number (smallest over largest singular value) below which a
/// block plant's G_i (or M) counts as singular at a point: there, one solve of the law
/// loses all but about six of f64's sixteen digits, and the command is not worth having.
pub const MIN_RECIPROCAL_CONDITION: f64 = 1e-10;

/// A value given once for every channel, or once per channel.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum PerChannel {
    Every(f64),
    Each(Vec<f64>),
}

impl PerChannel {
    /// Channel j's value, where the list (if one) has m entries (checked by [`BlockPoint::check`]).
    fn get(&self, j: usize) -> Option<f64> {
        match self {
            PerChannel::Every(value) => Some(*value),
            PerChannel::Each(values) => values.get(j).copied(),
        }
    }

    fn len_ok(&self, m: usize) -> bool {
        match self {
            PerChannel::Every(_) => true,
            PerChannel::Each(values) => values.len() == m,
        }
    }
}

/// One evaluation point of a block plant.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BlockPoint {
    /// Every state, level by level (the spec's order).
    pub x: Vec<f64>,
    /// Each input.
    pub u: Vec<f64>,
    /// Each output's reference jet, n + 2 long.
    #[serde(rename = "yd")]
    pub y_d: Vec<Vec<f64>>,
    /// The barrier law's bounds, one jet per output (n + 2 long), `null` for an output the
    /// spec leaves `unbounded`.
    #[serde(default)]
    pub lo: Vec<Option<Vec<f64>>>,
    #[serde(default)]
    pub hi: Vec<Option<Vec<f64>>>,
    /// n + 1 entries, one per level and the actuators', each for every channel or per channel.
    pub k: Vec<PerChannel>,
    pub p1: PerChannel,
    pub p2: PerChannel,
    #[serde(rename = "umin")]
    pub u_min: PerChannel,
    #[serde(rename = "umax")]
    pub u_max: PerChannel,
    /// The barrier law's delta: a number (every output) or one per output.
    #[serde(default)]
    pub delta: Option<PerChannel>,
}

/// One result of a block plant's `eval`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct BlockSignalValues {
    /// Flat in the spec's state order, level by level.
    pub phi: Vec<f64>,
    pub eta: Vec<f64>,
    pub eta_dot: Vec<f64>,
    /// One per input.
    pub rho: Vec<f64>,
    #[serde(rename = "uc")]
    pub u_c: Vec<f64>,
    pub v: f64,
    pub v_dot: f64,
}

impl BlockPoint {
    /// Checks every length against the design's shape.
    pub fn check(&self, design: &Design, constrained: bool) -> Result<(), PointError> {
        let shape = design.shape();
        let (m, order) = (shape.inputs(), shape.order());
        let expect = |name, got, want| PointError::expect_length(name, got, want, order);
        expect("x", self.x.len(), shape.states())?;
        expect("u", self.u.len(), m)?;
        expect("yd", self.y_d.len(), m)?;
        for jet in &self.y_d {
            expect("yd[j]", jet.len(), shape.jet())?;
        }
        expect("k", self.k.len(), shape.gain_levels())?;
        for (name, value) in self.per_input() {
            if !value.len_ok(m) {
                return Err(PointError::Length {
                    name,
                    got: 0,
                    want: m,
                    order,
                }
                .with_count(value));
            }
        }
        for gains in &self.k {
            if !gains.len_ok(m) {
                return Err(PointError::Length {
                    name: "k[i]",
                    got: 0,
                    want: m,
                    order,
                }
                .with_count(gains));
            }
        }
        if constrained {
            self.check_bounds(design)?;
            match &self.delta {
                None => return Err(PointError::MissingDelta),
                Some(delta) if !delta.len_ok(m) => {
                    return Err(PointError::Length {
                        name: "delta",
                        got: 0,
                        want: m,
                        order,
                    }
                    .with_count(delta));
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// `lo` and `hi`: m entries each, a jet of n + 2 for every bounded output and `null` for
    /// every unbounded one.
    fn check_bounds(&self, design: &Design) -> Result<(), PointError> {
        let shape = design.shape();
        let model = design.model();
        for (side, jets) in [("lo", &self.lo), ("hi", &self.hi)] {
            if jets.len() != shape.inputs() {
                return Err(PointError::Length {
                    name: side,
                    got: jets.len(),
                    want: shape.inputs(),
                    order: shape.order(),
                });
            }
            for (channel, jet) in jets.iter().enumerate() {
                let bounded = model.is_bounded(channel);
                match jet {
                    Some(jet) if bounded && jet.len() != shape.jet() => {
                        return Err(PointError::Length {
                            name: "lo[j] and hi[j]",
                            got: jet.len(),
                            want: shape.jet(),
                            order: shape.order(),
                        });
                    }
                    Some(_) if bounded => {}
                    None if !bounded => {}
                    _ => {
                        return Err(PointError::BoundsOfOutput {
                            side,
                            channel,
                            output: model.states()[channel].to_string(),
                            unbounded: !bounded,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// `lo` as m jets, each as long as the references', zeros where the point gives none (a
    /// tracking point; an unbounded output): what a generated law takes, which reads no
    /// bound of an unbounded output.
    pub fn lower_jets(&self) -> Vec<Vec<f64>> {
        self.filled(&self.lo)
    }

    /// `hi` likewise.
    pub fn upper_jets(&self) -> Vec<Vec<f64>> {
        self.filled(&self.hi)
    }

    fn filled(&self, jets: &[Option<Vec<f64>>]) -> Vec<Vec<f64>> {
        let len = self.y_d.first().map_or(0, Vec::len);
        (0..self.y_d.len())
            .map(|j| match jets.get(j) {
                Some(Some(jet)) => jet.clone(),
                _ => vec![0.0; len],
            })
            .collect()
    }

    fn per_input(&self) -> [(&'static str, &PerChannel); 4] {
        [
            ("p1", &self.p1),
            ("p2", &self.p2),
            ("umin", &self.u_min),
            ("umax", &self.u_max),
        ]
    }

    /// Input j's actuator constants.
    fn actuator(&self, j: usize) -> ActuatorParams {
        let get = |value: &PerChannel| value.get(j).unwrap_or(f64::NAN);
        ActuatorParams {
            u_min: get(&self.u_min),
            u_max: get(&self.u_max),
            p1: get(&self.p1),
            p2: get(&self.p2),
        }
    }

    /// Every gain, flat in the shape's order (level by level, then the actuators').
    fn gains(&self, shape: Shape) -> Vec<f64> {
        let m = shape.inputs();
        (0..shape.gains())
            .map(|i| self.k[i / m].get(i % m).unwrap_or(f64::NAN))
            .collect()
    }

    /// The value of a leaf at this point; parameters take the spec's defaults.
    pub fn leaf(&self, design: &Design, var: Var) -> Option<f64> {
        let shape = design.shape();
        let m = shape.inputs();
        let jet = |jets: &[Vec<f64>], j: usize, k: usize| jets.get(j)?.get(k).copied();
        let bound =
            |jets: &[Option<Vec<f64>>], j: usize, k: usize| jets.get(j)?.as_ref()?.get(k).copied();
        match var {
            Var::State(i) => self.x.get(i).copied(),
            Var::Input(j) => self.u.get(j).copied(),
            Var::Param(i) => design.model().params().get(i).and_then(|p| p.default),
            Var::Ref(j, k) => jet(&self.y_d, j, k),
            Var::Lower(j, k) => bound(&self.lo, j, k),
            Var::Upper(j, k) => bound(&self.hi, j, k),
            Var::Gain(i) => self.k.get(i / m)?.get(i % m),
            Var::Actuator(constant, j) => match constant {
                ActuatorConst::P1 => self.p1.get(j),
                ActuatorConst::P2 => self.p2.get(j),
                ActuatorConst::UMin => self.u_min.get(j),
                ActuatorConst::UMax => self.u_max.get(j),
            },
            Var::Delta(j) => self.delta.as_ref()?.get(j),
            Var::Estimate(_) | Var::Adaptation(_) => None,
        }
    }

    /// Checks that the point lies in the law's domain: the runtime's rules per channel
    /// (each actuator's constants and input, the gains, finite values, each output and
    /// reference inside its bounds for the barrier law), and every G_i (and M) regular here.
    pub fn check_domain(&self, design: &Design, constrained: bool) -> Result<(), PointError> {
        let shape = design.shape();
        let model = design.model();
        let inputs = model.inputs();
        let states = model.states();
        let in_channel = |channel: String| {
            move |error: ControlError| PointError::Channel {
                channel: channel.clone(),
                error: Box::new(PointError::Domain(error)),
            }
        };
        domain::state(&self.x).map_err(PointError::Domain)?;
        for (j, name) in inputs.iter().enumerate() {
            let input = format!("input {name}");
            let actuator = Actuator::new(self.actuator(j), model.gamma())
                .map_err(in_channel(input.clone()))?;
            domain::input(&actuator, self.u[j]).map_err(in_channel(input))?;
        }
        domain::gains(&self.gains(shape)).map_err(PointError::Domain)?;
        let bounds = self
            .lo
            .iter()
            .chain(&self.hi)
            .map(|jet| jet.as_deref().unwrap_or(&[]));
        for (j, jet) in self.y_d.iter().map(Vec::as_slice).chain(bounds).enumerate() {
            if let Some((order, &value)) = jet.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                let output = format!("output {}", states[j % shape.inputs()]);
                return Err(in_channel(output)(ControlError::NonFiniteReference {
                    order,
                    t: 0.0,
                    value,
                }));
            }
        }
        self.matrices_regular(design)?;
        if constrained {
            let bounded = states.iter().enumerate().take(shape.inputs());
            for (j, name) in bounded.filter(|(j, _)| model.is_bounded(*j)) {
                let output = format!("output {name}");
                let delta = self
                    .delta
                    .as_ref()
                    .and_then(|d| d.get(j))
                    .unwrap_or(f64::NAN);
                domain::delta(delta).map_err(in_channel(output.clone()))?;
                let end =
                    |jets: &[Option<Vec<f64>>]| jets[j].as_ref().map_or(f64::NAN, |jet| jet[0]);
                let bounds = Interval {
                    lo: end(&self.lo),
                    hi: end(&self.hi),
                };
                domain::reference_inside(0.0, self.y_d[j][0], bounds)
                    .map_err(in_channel(output.clone()))?;
                domain::output_inside(0.0, self.x[j], bounds).map_err(in_channel(output))?;
            }
        }
        Ok(())
    }

    /// Every level's G_i, and the mass matrix, regular at the point by
    /// [`MIN_RECIPROCAL_CONDITION`].
    fn matrices_regular(&self, design: &Design) -> Result<(), PointError> {
        let model = design.model();
        let shape = design.shape();
        let mut matrices: Vec<(String, Vec<Id>)> = (0..shape.order())
            .map(|level| {
                (
                    format!("G_{}", level + 1),
                    model.g_matrix(level).entries().to_vec(),
                )
            })
            .collect();
        if let Some(mass) = model.mass() {
            let name = format!("the mass matrix of level {}", mass.level() + 1);
            matrices.push((name, mass.matrix().entries().to_vec()));
        }
        for (name, entries) in matrices {
            let values = evaluate(model.graph(), &entries, |v| self.leaf(design, v))
                .map_err(|Unbound(var)| PointError::Unbound(var))?;
            let reciprocal_condition = reciprocal_condition(shape.inputs(), &values);
            if reciprocal_condition.is_nan() || reciprocal_condition < MIN_RECIPROCAL_CONDITION {
                return Err(PointError::Singular {
                    at: self.where_matrix_reads(design, &entries),
                    matrix: name,
                    reciprocal_condition,
                    threshold: MIN_RECIPROCAL_CONDITION,
                });
            }
        }
        Ok(())
    }

    /// `q2 = 1.5708, …`: the states a matrix reads, at this point (`every state` for a
    /// constant matrix, which reads none).
    fn where_matrix_reads(&self, design: &Design, entries: &[Id]) -> String {
        let graph = design.model().graph();
        let states = design.model().states();
        let mut read: Vec<usize> = entries
            .iter()
            .flat_map(|&id| graph.vars_of(id))
            .filter_map(|v| match v {
                Var::State(i) => Some(i),
                _ => None,
            })
            .collect();
        read.sort_unstable();
        read.dedup();
        if read.is_empty() {
            return "every state (it is constant)".to_owned();
        }
        read.iter()
            .map(|&i| format!("{} = {}", states[i], self.x[i]))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// sigma_min / sigma_max of an m x m matrix given row-major; NaN where an entry is not
/// finite, 0 for the zero matrix.
///
/// Every point of a batch and every evaluation of a block loop asks this of each level, so
/// the sizes a plant most often has take no allocation: 2 x 2 in closed form (with
/// s = |A|_F^2 = sigma_1^2 + sigma_2^2 and d = |det A| = sigma_1 sigma_2, sigma_1^2 =
/// (s + sqrt(s^2 - 4 d^2)) / 2 and sigma_2 / sigma_1 = d / sigma_1^2, with no cancellation),
/// 3 x 3 on the stack; larger, nalgebra's SVD.
pub fn reciprocal_condition(m: usize, row_major: &[f64]) -> f64 {
    if row_major.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let (largest, smallest) = match m {
        1 => (row_major[0].abs(), row_major[0].abs()),
        2 => {
            let [a, b, c, d] = [row_major[0], row_major[1], row_major[2], row_major[3]];
            let s = a * a + b * b + c * c + d * d;
            let det = (a * d - b * c).abs();
            let largest_squared = 0.5 * (s + (s * s - 4.0 * det * det).max(0.0).sqrt());
            if largest_squared == 0.0 {
                return 0.0;
            }
            return det / largest_squared;
        }
        3 => {
            let sigma = nalgebra::Matrix3::from_row_slice(row_major).singular_values();
            (sigma.max(), sigma.min())
        }
        _ => {
            let sigma = nalgebra::DMatrix::from_row_slice(m, m, row_major).singular_values();
            (sigma.max(), sigma.min())
        }
    };
    if largest == 0.0 {
        return 0.0;
    }
    smallest / largest
}

impl PointError {
    /// A length error for a per-channel list, with the list's own length.
    fn with_count(self, value: &PerChannel) -> PointError {
        match (self, value) {
            (
                PointError::Length {
                    name, want, order, ..
                },
                PerChannel::Each(values),
            ) => PointError::Length {
                name,
                got: values.len(),
                want,
                order,
            },
            (other, _) => other,
        }
    }
}

/// Every signal of a block plant's law at `point`, through the interpreter; a signal that
/// comes out NaN or infinite is an error, never an answer.
pub fn evaluate_block_signals(
    design: &Design,
    law: LawKind,
    point: &BlockPoint,
) -> Result<BlockSignalValues, PointError> {
    let signals = design.signals(law);
    let ids: Vec<Id> = signals.iter().map(|(_, id)| *id).collect();
    let values = evaluate(design.model().graph(), &ids, |v| point.leaf(design, v))
        .map_err(|Unbound(var)| PointError::Unbound(var))?;
    for ((signal, _), &value) in signals.iter().zip(&values) {
        finite_signal(law, *signal, value)?;
    }
    let pick = |wanted: fn(Signal) -> bool| -> Vec<f64> {
        signals
            .iter()
            .zip(&values)
            .filter(|((signal, _), _)| wanted(*signal))
            .map(|(_, &value)| value)
            .collect()
    };
    let one = |wanted: Signal| {
        signals
            .iter()
            .zip(&values)
            .find(|((signal, _), _)| *signal == wanted)
            .map_or(f64::NAN, |(_, &value)| value)
    };
    Ok(BlockSignalValues {
        phi: pick(|s| matches!(s, Signal::Phi(_))),
        eta: pick(|s| matches!(s, Signal::Eta(_))),
        eta_dot: pick(|s| matches!(s, Signal::EtaDot(_))),
        rho: pick(|s| matches!(s, Signal::Rho(_))),
        u_c: pick(|s| matches!(s, Signal::Uc(_))),
        v: one(Signal::Lyapunov),
        v_dot: one(Signal::LyapunovRate),
    })
}

/// V' of a block plant's law along its closed loop at `point`, measured by dual numbers
/// (each actuator u_j' = p1_j h_j u_c_j - p1_j p2_j u_j, each jet advancing), and what the
/// design predicts: docs/mimo.md's identity.
pub fn block_lyapunov_check(
    design: &Design,
    law: LawKind,
    point: &BlockPoint,
) -> Result<crate::LyapunovCheck, PointError> {
    let graph = design.model().graph();
    let shape = design.shape();
    let (states, m) = (shape.states(), shape.inputs());
    let unbound = |Unbound(var): Unbound| PointError::Unbound(var);
    // Both laws of a block design have every signal the oracle reads.
    let node = |signal: Signal| match design.signal(law, signal) {
        Some(id) => id,
        None => unreachable!("{law:?} has no {signal:?}"),
    };
    let mut outputs = design.model().rhs().to_vec();
    for j in 0..m {
        outputs.push(node(Signal::Uc(j)));
        outputs.push(node(Signal::H(j)));
        outputs.push(node(Signal::Rho(j)));
    }
    outputs.push(node(Signal::LyapunovRate));
    let values = evaluate(graph, &outputs, |v| point.leaf(design, v)).map_err(unbound)?;
    let predicted = values[states + 3 * m];
    let mut u_rate = Vec::with_capacity(m);
    let mut actuator_terms = 0.0;
    for j in 0..m {
        let (u_c, h, rho) = (
            values[states + 3 * j],
            values[states + 3 * j + 1],
            values[states + 3 * j + 2],
        );
        let a = point.actuator(j);
        let rate = a.p1 * h * u_c - a.p1 * a.p2 * point.u[j];
        actuator_terms += (rho * rate).abs();
        u_rate.push(rate);
    }
    let jet_rate = |jets: &[Vec<f64>], j: usize, k: usize| {
        jets.get(j)
            .and_then(|jet| jet.get(k + 1))
            .copied()
            .unwrap_or(0.0)
    };
    // An unbounded output's bounds enter no law, so their rate is never read.
    let bound_rate = |jets: &[Option<Vec<f64>>], j: usize, k: usize| {
        jets.get(j)
            .and_then(|jet| jet.as_ref()?.get(k + 1))
            .copied()
            .unwrap_or(0.0)
    };
    let rate = |var: Var| -> f64 {
        match var {
            Var::State(i) => values[i],
            Var::Input(j) => u_rate[j],
            Var::Ref(j, k) => jet_rate(&point.y_d, j, k),
            Var::Lower(j, k) => bound_rate(&point.lo, j, k),
            Var::Upper(j, k) => bound_rate(&point.hi, j, k),
            Var::Param(_)
            | Var::Gain(_)
            | Var::Actuator(..)
            | Var::Delta(_)
            | Var::Estimate(_)
            | Var::Adaptation(_) => 0.0,
        }
    };
    let measured = evaluate(graph, &[node(Signal::Lyapunov)], |v| {
        point.leaf(design, v).map(|value| Dual::new(value, rate(v)))
    })
    .map_err(unbound)?[0]
        .eps;
    let state_terms: f64 = values[..states].iter().map(|v| v.abs()).sum();
    Ok(crate::LyapunovCheck {
        measured,
        predicted,
        scale: predicted.abs() + actuator_terms + state_terms,
    })
}
