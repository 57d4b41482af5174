//! The examination of one box: the plant's and the law's tapes enclosed over it (the natural
//! form, then the centred one), and where that cannot decide, the law at points of the box
//! to refute it.

use crate::region::Region;
use crate::{Counterexample, Problem, WitnessPoint};
use backstep_design::internals::{ActuatorConst, Var};
use backstep_design::{LawKind, Shape};
use backstep_eval::{Batch, BoxLeaf, Enclosed, Enclosure, Input, Tape};

/// The most points of a box tried as counterexamples: its centre and up to this many corners.
const MAX_CORNERS: usize = 256;

/// What was proved of a box.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Verdict {
    /// The law is defined throughout, with u_c in this enclosure (`None` for a box with no
    /// admissible point, where the barrier's band excludes it).
    Certified(Option<Enclosure>),
    Refuted(Counterexample),
    /// Not decided: split it.
    Split,
}

/// The examination of boxes: the problem, its law's tape and where u_c is among its outputs.
pub(crate) struct Engine<'a> {
    pub(crate) problem: &'a Problem<'a>,
    pub(crate) law: LawKind,
    pub(crate) tape: &'a Tape,
    pub(crate) uc_output: usize,
}

impl<'a> Engine<'a> {
    /// The engine of a problem (an adaptive problem's over its adaptive law's tape); an
    /// error where the law's tape has no u_c or an adaptive problem's spec has no adaptive
    /// law (bugs of ours).
    pub(crate) fn new(problem: &'a Problem<'a>) -> Result<Engine<'a>, String> {
        let law = problem.law();
        let tape = match &problem.adaptive {
            None => problem.tapes.law(law),
            Some(adaptive) => {
                let tape = (problem.tapes.adaptive_law(law))
                    .ok_or_else(|| "an adaptive problem of a spec without unknowns".to_owned())?;
                let p = problem.tapes.unknowns().len();
                let sizes = [
                    adaptive.gains.len(),
                    adaptive.truth.len(),
                    adaptive.initial.len(),
                ];
                if problem.region.estimates().len() != p || sizes.iter().any(|&s| s != p) {
                    return Err(format!(
                        "an adaptive problem of {p} unknowns with {} estimates' sides and {sizes:?} gains, truths and initial estimates",
                        problem.region.estimates().len()
                    ));
                }
                tape
            }
        };
        let uc_output = tape
            .signals()
            .iter()
            .position(|&s| s == backstep_design::Signal::Uc(0))
            .ok_or_else(|| "the law's tape has no u_c".to_owned())?;
        Ok(Engine {
            problem,
            law,
            tape,
            uc_output,
        })
    }

    pub(crate) fn order(&self) -> usize {
        self.problem.region.order()
    }

    /// The plant's sizes, which place a point's and a box's coordinates.
    pub(crate) fn shape(&self) -> Shape {
        self.problem.region.shape()
    }

    /// The box's y (x1) range cut to the bounds' band over its time, for the barrier law;
    /// `None` when no admissible output remains.
    pub(crate) fn admissible(&self, region: &Region) -> Option<Region> {
        let Some(barrier) = &self.problem.barrier else {
            return Some(region.clone());
        };
        let t = region.time();
        let m = barrier.output_margin;
        let lo = region.state(0).lo.max(barrier.lower.enclose(t, 0).lo + m);
        let hi = region.state(0).hi.min(barrier.upper.enclose(t, 0).hi - m);
        (lo <= hi).then(|| region.with_output(Enclosure { lo, hi }))
    }

    /// Whether a point keeps the barrier's margin at its time.
    pub(crate) fn point_admissible(&self, p: &[f64]) -> bool {
        let Some(barrier) = &self.problem.barrier else {
            return true;
        };
        let t = p[self.shape().box_time()];
        let m = barrier.output_margin;
        barrier.lower.value(t) + m <= p[0] && p[0] <= barrier.upper.value(t) - m
    }

    /// Gamma's diagonal, for an adaptive problem (empty otherwise).
    pub(crate) fn adaptation_gains(&self) -> &[f64] {
        self.problem.adaptive.as_ref().map_or(&[], |a| &a.gains)
    }

    /// A leaf's enclosure over a region.
    pub(crate) fn leaf(&self, region: &Region, var: Var) -> Enclosure {
        let p = self.problem;
        let t = region.time();
        match var {
            Var::State(i) => region.state(i),
            Var::Input(j) => region.input(j),
            Var::Param(i) => Enclosure::point(p.params[i]),
            Var::Ref(0, k) => p.reference.enclose(t, k),
            Var::Lower(0, k) => p
                .barrier
                .as_ref()
                .map_or(Enclosure::ENTIRE, |b| b.lower.enclose(t, k)),
            Var::Upper(0, k) => p
                .barrier
                .as_ref()
                .map_or(Enclosure::ENTIRE, |b| b.upper.enclose(t, k)),
            Var::Gain(_) | Var::Actuator(..) | Var::Delta(_) => {
                Enclosure::point(self.constant(var))
            }
            // The problem has one output's signals; any other jet is unbounded, soundly.
            Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => Enclosure::ENTIRE,
            // A known plant's law reads no estimate; an adaptive law's are the region's
            // last sides. Where the problem has none, the leaves are unbounded, soundly.
            Var::Estimate(j) => (region.estimates().get(j).copied()).unwrap_or(Enclosure::ENTIRE),
            Var::Adaptation(j) => {
                (self.adaptation_gains().get(j)).map_or(Enclosure::ENTIRE, |&g| Enclosure::point(g))
            }
        }
    }

    /// The value of a leaf at a point (x_1..x_n, u, t, theta_hat): [`Engine::leaf`] at a point.
    pub(crate) fn value_at(&self, point: &[f64], var: Var) -> f64 {
        let shape = self.shape();
        let p = self.problem;
        let t = point[shape.box_time()];
        match var {
            Var::State(i) => point[i],
            Var::Input(j) => point[shape.box_input(j)],
            Var::Param(i) => p.params[i],
            Var::Ref(0, k) => p.reference.derivative(t, k),
            Var::Lower(0, k) => p
                .barrier
                .as_ref()
                .map_or(f64::NAN, |b| b.lower.derivative(t, k)),
            Var::Upper(0, k) => p
                .barrier
                .as_ref()
                .map_or(f64::NAN, |b| b.upper.derivative(t, k)),
            Var::Gain(_) | Var::Actuator(..) | Var::Delta(_) => self.constant(var),
            Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => f64::NAN,
            Var::Estimate(j) => (point.get(shape.box_estimate(j)).copied()).unwrap_or(f64::NAN),
            Var::Adaptation(j) => self.adaptation_gains().get(j).copied().unwrap_or(f64::NAN),
        }
    }

    /// The value of a leaf that is the same everywhere in the box: a gain, an actuator
    /// constant, delta (NaN for any other leaf).
    fn constant(&self, var: Var) -> f64 {
        let p = self.problem;
        match var {
            Var::Gain(i) => p.gains[i],
            Var::Actuator(c, 0) => match c {
                ActuatorConst::P1 => p.actuator.p1,
                ActuatorConst::P2 => p.actuator.p2,
                ActuatorConst::UMin => p.actuator.u_min,
                ActuatorConst::UMax => p.actuator.u_max,
            },
            Var::Delta(_) => p.barrier.as_ref().map_or(f64::NAN, |b| b.delta),
            _ => f64::NAN,
        }
    }

    /// A tape over a region in the centred form: each leaf with its value at the region's
    /// centre and its gradient in (x_1..x_n, u, t), the reference's and the bounds' by their
    /// next derivative in t.
    pub(crate) fn enclose_centred(&self, tape: &Tape, region: &Region) -> Enclosed {
        self.enclose_centred_with_gradient(tape, region, None, false)
            .0
    }

    /// [`Engine::enclose_centred`], with output `gradient_of`'s gradient over the region in
    /// (x_1..x_n, u, t) where it asks for one and the function is differentiable there.
    pub(crate) fn enclose_centred_with_gradient(
        &self,
        tape: &Tape,
        region: &Region,
        gradient_of: Option<usize>,
        input_positive: bool,
    ) -> (Enclosed, Option<Vec<Enclosure>>) {
        let shape = self.shape();
        let d = region.sides().len();
        let centre = region.at_point(&region.centre());
        let offsets: Vec<Enclosure> = region
            .sides()
            .iter()
            .zip(centre.sides())
            .map(|(&e, &c)| e - c)
            .collect();
        let zero = Enclosure::point(0.0);
        let unit = |j: usize| {
            let mut g = vec![zero; d];
            g[j] = Enclosure::point(1.0);
            g
        };
        let in_time = |signal: Option<&dyn crate::TimeSignal>, k: usize| match signal {
            Some(signal) => {
                let mut g = vec![zero; d];
                g[shape.box_time()] = signal.enclose(region.time(), k + 1);
                g
            }
            None => vec![Enclosure::ENTIRE; d],
        };
        let p = self.problem;
        let lower = p.barrier.as_ref().map(|b| b.lower);
        let upper = p.barrier.as_ref().map(|b| b.upper);
        let leaf = |var| BoxLeaf {
            over: self.leaf(region, var),
            centre: self.leaf(&centre, var),
            gradient: match var {
                Var::State(i) => unit(i),
                Var::Input(j) => unit(shape.box_input(j)),
                Var::Ref(0, k) => in_time(Some(p.reference), k),
                Var::Lower(0, k) => in_time(lower, k),
                Var::Upper(0, k) => in_time(upper, k),
                Var::Param(_) | Var::Gain(_) | Var::Actuator(..) | Var::Delta(_) => vec![zero; d],
                Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => vec![Enclosure::ENTIRE; d],
                Var::Estimate(j) if j < region.estimates().len() => unit(shape.box_estimate(j)),
                Var::Adaptation(j) if j < self.adaptation_gains().len() => vec![zero; d],
                Var::Estimate(_) | Var::Adaptation(_) => vec![Enclosure::ENTIRE; d],
            },
        };
        let positive = input_positive.then_some(Var::Input(0));
        let index = gradient_of.unwrap_or(0);
        let (enclosed, gradient) =
            tape.enclose_centred_with_gradient(&offsets, leaf, index, positive);
        (enclosed, gradient.filter(|_| gradient_of.is_some()))
    }

    /// g_1..g_n at a point, from the plant's tape.
    pub(crate) fn input_gains_at(&self, p: &[f64]) -> Vec<f64> {
        let n = self.order();
        let plant = self.problem.tapes.plant();
        let mut registers = plant.registers();
        plant.run(&mut registers, |v| self.value_at(p, v));
        (0..n).map(|i| plant.output(&registers, n + i)).collect()
    }

    /// u_c at a point of the box, from the law's tape; `None` where it is not finite there.
    pub(crate) fn command_at(&self, p: &[f64]) -> Option<f64> {
        let mut registers = self.tape.registers();
        self.tape.run(&mut registers, |v| self.value_at(p, v));
        let value = self.tape.output(&registers, self.uc_output);
        value.is_finite().then_some(value)
    }

    /// Decides a box: certified, refuted by points, or to be split.
    pub(crate) fn examine(&self, region: &Region) -> Verdict {
        let Some(region) = self.admissible(region) else {
            return Verdict::Certified(None);
        };
        let n = self.order();
        let plant = self.problem.tapes.plant();
        let enclosed = plant.enclose(|v| self.leaf(&region, v));
        let gains_clear = (0..n).all(|i| {
            let g = plant.enclosed_output(&enclosed, n + i);
            g.is_finite() && !g.contains(0.0)
        });
        if !enclosed.issues.is_empty() || !gains_clear {
            // g's own code is defined on the box when it raised no issue, so g is continuous
            // there and a change of sign proves a zero between. Where the plant's code may
            // fail (a domain, a pole, an overflow in f or g), the law may fail at a point too:
            // both refutations are tried.
            let refuted = self
                .input_gain_vanishes(&region, enclosed.issues.is_empty())
                .or_else(|| self.law_fails_at_a_point(&region));
            return match refuted {
                Some(counterexample) => Verdict::Refuted(counterexample),
                None => Verdict::Split,
            };
        }
        if let Some(u_c) = self.command_enclosure(&region) {
            return Verdict::Certified(Some(u_c));
        }
        match self.law_fails_at_a_point(&region) {
            Some(counterexample) => Verdict::Refuted(counterexample),
            None => Verdict::Split,
        }
    }

    /// u_c's enclosure over an admissible box where the law raises no issue: the natural
    /// form first, cheap; where it cannot decide, the centred form, which wins on small
    /// boxes where terms that depend on the same coordinates cancel.
    fn command_enclosure(&self, region: &Region) -> Option<Enclosure> {
        let decided = |enclosed: &Enclosed| {
            let u_c = self.tape.enclosed_output(enclosed, self.uc_output);
            (enclosed.issues.is_empty() && u_c.is_finite()).then_some(u_c)
        };
        // Each part where h(u)'s branch is decided ([`Region::input_sign_parts`]), hulled.
        region
            .input_sign_parts()
            .iter()
            .map(|(part, positive)| {
                let input = positive.then_some(Var::Input(0));
                decided(&self.tape.enclose_assuming(|v| self.leaf(part, v), input)).or_else(|| {
                    decided(
                        &self
                            .enclose_centred_with_gradient(self.tape, part, None, *positive)
                            .0,
                    )
                })
            })
            .try_fold(None, |hull: Option<Enclosure>, part| {
                let part = part?;
                Some(Some(hull.map_or(part, |h| h.hull(part))))
            })
            .flatten()
    }

    /// The box's centre and at most `most` of its corners, the admissible ones only.
    pub(crate) fn sample_points_up_to(&self, region: &Region, most: usize) -> Vec<Vec<f64>> {
        let mut points = region.centre_and_corners(most);
        points.retain(|p| self.point_admissible(p));
        points
    }

    /// A proof that some g_i vanishes in the box: a point where it is 0, or (when g is
    /// continuous on the box) two points where it has opposite signs.
    fn input_gain_vanishes(&self, region: &Region, continuous: bool) -> Option<Counterexample> {
        let n = self.order();
        let points = self.sample_points_up_to(region, MAX_CORNERS);
        let g_at: Vec<Vec<f64>> = points.iter().map(|p| self.input_gains_at(p)).collect();
        for i in 0..n {
            if let Some((p, _)) = points.iter().zip(&g_at).find(|(_, g)| g[i] == 0.0) {
                return Some(Counterexample {
                    points: vec![witness(p, self.shape(), Some(0.0))],
                    signal: format!("g_{}", i + 1),
                    reason: "is exactly 0".to_owned(),
                });
            }
            if !continuous {
                continue;
            }
            let positive = points.iter().zip(&g_at).find(|(_, g)| g[i] > 0.0);
            let negative = points.iter().zip(&g_at).find(|(_, g)| g[i] < 0.0);
            if let (Some((p, _)), Some((q, _))) = (positive, negative) {
                // Narrowed along the segment between them, so the points bracket the zero.
                let Some((p, gp, q, gq)) = self.bracket(p, q, i) else {
                    continue;
                };
                return Some(Counterexample {
                    points: vec![
                        witness(&p, self.shape(), Some(gp)),
                        witness(&q, self.shape(), Some(gq)),
                    ],
                    signal: format!("g_{}", i + 1),
                    reason: "changes sign, so it vanishes between these points".to_owned(),
                });
            }
        }
        None
    }

    /// Bisects the segment from `p` (g_i > 0) to `q` (g_i < 0), keeping a point of each sign,
    /// until the two are within 1e-9 of each other: the zero lies between. `None` where the
    /// segment leaves the barrier's admissible set (time-varying bounds), whose zero would
    /// prove nothing.
    fn bracket(&self, p: &[f64], q: &[f64], i: usize) -> Option<(Vec<f64>, f64, Vec<f64>, f64)> {
        let (mut p, mut q) = (p.to_vec(), q.to_vec());
        for _ in 0..60 {
            let middle: Vec<f64> = p.iter().zip(&q).map(|(a, b)| 0.5 * a + 0.5 * b).collect();
            if !self.point_admissible(&middle) {
                return None;
            }
            let g = self.input_gains_at(&middle)[i];
            if g > 0.0 {
                p = middle;
            } else if g < 0.0 {
                q = middle;
            } else {
                break;
            }
            let apart = p
                .iter()
                .zip(&q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if apart <= 1e-9 {
                break;
            }
        }
        let (gp, gq) = (self.input_gains_at(&p)[i], self.input_gains_at(&q)[i]);
        Some((p, gp, q, gq))
    }

    /// A point of the box where the law errs or is not finite, by the runtime's own checks.
    fn law_fails_at_a_point(&self, region: &Region) -> Option<Counterexample> {
        self.sample_points_up_to(region, MAX_CORNERS)
            .into_iter()
            .find_map(|p| {
                let reason = self.law_error_at(&p)?;
                Some(Counterexample {
                    points: vec![witness(&p, self.shape(), None)],
                    signal: "u_c".to_owned(),
                    reason,
                })
            })
    }

    /// Why the law fails at a point by the batch evaluator's checks (the runtime's domain,
    /// finite values), or `None` where it does not.
    pub(crate) fn law_error_at(&self, p: &[f64]) -> Option<String> {
        let shape = self.shape();
        let problem = self.problem;
        let t = p[shape.box_time()];
        let jet = |signal: &dyn crate::TimeSignal| -> Vec<f64> {
            (0..shape.jet()).map(|k| signal.derivative(t, k)).collect()
        };
        let y_d = jet(problem.reference);
        let (lo, hi, delta) = match &problem.barrier {
            Some(b) => (jet(b.lower), jet(b.upper), vec![b.delta]),
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        fn optional(values: &[f64]) -> Input<'_> {
            if values.is_empty() {
                Input::none()
            } else {
                Input::shared(values)
            }
        }
        let a = &problem.actuator;
        let batch = Batch {
            points: 1,
            x: Input::shared(&p[..shape.states()]),
            u: Input::shared(&p[shape.box_input(0)..shape.box_time()]),
            y_d: Input::shared(&y_d),
            lo: optional(&lo),
            hi: optional(&hi),
            k: Input::shared(problem.gains),
            p1: Input::shared(std::slice::from_ref(&a.p1)),
            p2: Input::shared(std::slice::from_ref(&a.p2)),
            u_min: Input::shared(std::slice::from_ref(&a.u_min)),
            u_max: Input::shared(std::slice::from_ref(&a.u_max)),
            delta: optional(&delta),
            theta_hat: optional(&p[shape.box_estimate(0)..]),
            adaptation: optional(self.adaptation_gains()),
        };
        let error = problem
            .tapes
            .evaluate_batch(self.law, &batch, problem.params)
            .err()?;
        Some(match error {
            backstep_eval::BatchError::Points { points, .. } => points
                .first()
                .map_or_else(|| "the law fails".to_owned(), |(_, e)| e.to_string()),
            other => other.to_string(),
        })
    }
}

/// A point (x_1..x_n, u, t, theta_hat) of a counterexample with the signal's value there.
pub(crate) fn witness(p: &[f64], shape: Shape, value: Option<f64>) -> WitnessPoint {
    WitnessPoint {
        x: p[..shape.states()].to_vec(),
        u: p[shape.box_input(0)],
        t: p[shape.box_time()],
        theta_hat: p[shape.box_estimate(0)..].to_vec(),
        value,
    }
}
