//! `backstep certify`: a proof, by interval arithmetic over an operating box in (x, u, t),
//! that the scenario's law is defined there and its command bounded, or a counterexample.
//!
//! The phases: [`Certify::from_scenario`] reads and validates the `[certify]` table;
//! [`certify`] bisects the box, each sub-box examined by `Engine::examine` (the plant's and
//! the law's tapes in interval arithmetic, `backstep_eval::Enclosure`, then, where that
//! cannot decide, the law at points of the box to refute it); [`write()`] writes
//! `certificate.json` and `boxes.svg`.
//!
//! What a certificate says: at every point of the box (for the barrier law, every point
//! whose output keeps the margin from the bounds at its time), every g_i, every divisor and
//! h(u) of the law are non-zero, every function's argument is in its domain, and u_c lies in
//! `uc_bound`. It says nothing about whether the closed loop stays in the box.

use crate::error::Error;
use crate::scenario::{Problems, Scenario, ScenarioError, Semantics, Signal};
use backstep_design::Signal as LawSignal;
use backstep_design::internals::{ActuatorConst, Var};
use backstep_design::{FloatType, LawKind};
use backstep_eval::{Batch, BoxLeaf, Enclosed, Enclosure, Input, Tape};
use backstep_runtime::plot::{BoxOutcome, PlaneBox, boxes as draw_boxes};
use backstep_runtime::{Actuator, Reference};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Add;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use toml::Spanned;

/// The bisection's work limit when the table gives none.
pub const DEFAULT_MAX_BOXES: usize = 200_000;
/// The largest `max_boxes` a table may ask for.
pub const MAX_BOXES_LIMIT: usize = 10_000_000;
/// The most points of a box tried as counterexamples: its centre and up to this many corners.
const MAX_CORNERS: usize = 256;
/// The most corners of a box at which the tightening evaluates the command.
const TIGHTENING_CORNERS: usize = 16;
/// The most boxes a tightening (of the command's bound, of the f32 rounding bound) keeps
/// as halves; splitting by trial examines more to choose each split.
const MAX_TIGHTENING_BOXES: usize = 20_000;

/// A box narrower than this, relative to the operating box, in every side, is not split.
const SMALLEST_RELATIVE_WIDTH: f64 = 1e-12;

/// A `[certify]` table, validated: the operating box and the bisection's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Certify {
    /// One interval per state.
    pub x: Vec<Enclosure>,
    pub u: Enclosure,
    pub t: Enclosure,
    /// Barrier law only: certify for y_lo + m <= y <= y_hi - m.
    pub output_margin: f64,
    pub max_boxes: usize,
}

#[derive(Deserialize)]
struct CertifyOnly {
    certify: Option<Spanned<RawCertify>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCertify {
    x: Spanned<Vec<Spanned<Vec<f64>>>>,
    u: Option<Spanned<Vec<f64>>>,
    t: Option<Spanned<Vec<f64>>>,
    output_margin: Option<Spanned<f64>>,
    max_boxes: Option<Spanned<i64>>,
}

/// An interval of the table: two finite numbers, the first no larger than the second.
fn interval(
    key: &str,
    value: &Spanned<Vec<f64>>,
    problems: &mut Problems<'_>,
) -> Option<Enclosure> {
    match value.get_ref().as_slice() {
        &[lo, hi] if lo.is_finite() && hi.is_finite() && lo <= hi => Some(Enclosure { lo, hi }),
        &[lo, hi] if lo.is_finite() && hi.is_finite() => {
            problems.report_at(
                key,
                value,
                format!("[{lo}, {hi}] is inverted; write [low, high]"),
            );
            None
        }
        &[lo, hi] => {
            problems.report_at(
                key,
                value,
                format!("[{lo}, {hi}] is not two finite numbers"),
            );
            None
        }
        other => {
            problems.report_at(
                key,
                value,
                format!(
                    "an interval is [low, high], two numbers, not {} of them",
                    other.len()
                ),
            );
            None
        }
    }
}

impl Certify {
    /// Reads and validates the scenario's `[certify]` table, every problem with its key and
    /// line.
    pub fn from_scenario(scenario: &Scenario) -> Result<Certify, ScenarioError> {
        let file = scenario.path.display().to_string();
        let text = backstep_design::TomlText::new(&scenario.text);
        let raw: CertifyOnly = toml::from_str(&scenario.text).map_err(|e| ScenarioError {
            messages: vec![text.parse_error(&file, "[certify] table", &e)],
        })?;
        let Some(raw) = raw.certify else {
            return Err(ScenarioError {
                messages: vec![format!(
                    "{file}: the scenario has no [certify] table; add one with the operating box, x = [[lo, hi], …] (see docs/certify.md)"
                )],
            });
        };
        let at = raw.span().start;
        let raw = raw.into_inner();
        let mut problems = Problems::new(&file, Some(&scenario.text));
        let n = scenario.order();
        let x: Vec<Option<Enclosure>> = raw
            .x
            .get_ref()
            .iter()
            .enumerate()
            .map(|(i, v)| interval(&format!("certify.x[{i}]"), v, &mut problems))
            .collect();
        if x.len() != n {
            problems.report_at(
                "certify.x",
                &raw.x,
                format!(
                    "{} intervals, but the plant has {n} states: give one per state",
                    x.len()
                ),
            );
        }
        let u = match &raw.u {
            Some(u) => interval("certify.u", u, &mut problems),
            None => default_u(scenario, at, &mut problems),
        };
        let t = match &raw.t {
            Some(t) => interval("certify.t", t, &mut problems),
            None => Some(Enclosure {
                lo: 0.0,
                hi: scenario.run.t_end,
            }),
        };
        let output_margin = match (&raw.output_margin, scenario.bounds.is_some()) {
            (None, _) => 0.0,
            (Some(m), true) if m.get_ref().is_finite() && *m.get_ref() >= 0.0 => *m.get_ref(),
            (Some(m), true) => {
                problems.report_at(
                    "certify.output_margin",
                    m,
                    format!("{} must be a finite number >= 0", m.get_ref()),
                );
                0.0
            }
            (Some(m), false) => {
                problems.report_at(
                    "certify.output_margin",
                    m,
                    "is the barrier law's: this scenario has no [bounds], so its output has no margin to keep",
                );
                0.0
            }
        };
        let max_boxes = match &raw.max_boxes {
            None => DEFAULT_MAX_BOXES,
            Some(m) => match usize::try_from(*m.get_ref()) {
                Ok(v) if (1..=MAX_BOXES_LIMIT).contains(&v) => v,
                _ => {
                    problems.report_at(
                        "certify.max_boxes",
                        m,
                        format!("{} must be 1 to {MAX_BOXES_LIMIT}", m.get_ref()),
                    );
                    DEFAULT_MAX_BOXES
                }
            },
        };
        problems.finish()?;
        let (Some(u), Some(t)) = (u, t) else {
            unreachable!("a missing interval is a reported problem")
        };
        let x: Vec<Enclosure> = x.into_iter().flatten().collect();
        let certify = Certify {
            x,
            u,
            t,
            output_margin,
            max_boxes,
        };
        certify.check_against_bounds(scenario, &raw.x)?;
        Ok(certify)
    }

    /// For the barrier law: the box's output range must reach the band the bounds leave
    /// (with the margin) somewhere on the horizon, or there is nothing to certify.
    fn check_against_bounds(
        &self,
        scenario: &Scenario,
        key: &Spanned<Vec<Spanned<Vec<f64>>>>,
    ) -> Result<(), ScenarioError> {
        let Some(bounds) = &scenario.bounds else {
            return Ok(());
        };
        let lower = signal_enclosure(&bounds.lower, self.t, 0);
        let upper = signal_enclosure(&bounds.upper, self.t, 0);
        let y = self.x[0];
        let (band_lo, band_hi) = (lower.lo + self.output_margin, upper.hi - self.output_margin);
        if y.hi < band_lo || y.lo > band_hi || band_lo > band_hi {
            let mut problems =
                Problems::new(&scenario.path.display().to_string(), Some(&scenario.text));
            problems.report_at(
                "certify.x",
                key,
                format!(
                    "the output's range [{}, {}] lies outside the bounds over t in [{}, {}] (y_lo >= {}, y_hi <= {}, margin {}): the barrier law is defined only between them",
                    y.lo, y.hi, self.t.lo, self.t.hi, lower.lo, upper.hi, self.output_margin
                ),
            );
            return problems.finish();
        }
        Ok(())
    }
}

/// u's range when the table gives none: Theorem 1's interval for the scenario's xi, in
/// sampled semantics, where the sampled controller keeps u in it.
fn default_u(scenario: &Scenario, at: usize, problems: &mut Problems<'_>) -> Option<Enclosure> {
    let sampling = scenario
        .run
        .sampling
        .filter(|_| scenario.run.semantics == Semantics::Sampled);
    let Some(sampling) = sampling else {
        problems.report(
            "certify.u",
            Some(at),
            "give u's range, u = [lo, hi]: the default is Theorem 1's interval for xi, which holds in sampled semantics",
        );
        return None;
    };
    let actuator = Actuator::new(scenario.actuator, scenario.tapes.gamma()).ok()?;
    let i = actuator.theorem1_interval(sampling.xi);
    Some(Enclosure { lo: i.lo, hi: i.hi })
}

/// An enclosure of a signal's k-th derivative over a time interval.
pub fn signal_enclosure(signal: &Signal, t: Enclosure, k: usize) -> Enclosure {
    match signal {
        Signal::Constant(c) => Enclosure::point(if k == 0 { c.0 } else { 0.0 }),
        Signal::Sinusoid(s) => {
            // A w^k sin(w t + p + k pi/2), as the runtime computes it, each factor enclosed.
            let scale = s.amplitude * backstep_runtime::math::powf(s.frequency, k as f64);
            let scale = widen(Enclosure::point(scale), 1e-12);
            let shift = (k % 4) as f64 * core::f64::consts::FRAC_PI_2;
            let argument = Enclosure::point(s.frequency) * t
                + Enclosure::point(s.phase)
                + Enclosure::point(shift);
            let wave = scale * argument.sin();
            if k == 0 {
                wave + Enclosure::point(s.offset)
            } else {
                wave
            }
        }
        Signal::Polynomial(coefficients) => polynomial_enclosure(coefficients, t, k),
        Signal::SmoothStep(s) => {
            let end = s.start + s.duration;
            if t.hi <= s.start || t.lo >= end {
                let value = if t.hi <= s.start { s.from } else { s.to };
                return Enclosure::point(if k == 0 { value } else { 0.0 });
            }
            if k == 0 {
                // S_m is monotone from 0 to 1, so the value lies between the two levels.
                return Enclosure::point(s.from).hull(Enclosure::point(s.to));
            }
            // |d^k/dt^k| <= |rise| c sum_j C(k-1, j) m!/(m-j)! m!/(m-i)! / duration^k, each
            // power of tau and 1 - tau at most 1 on the transition: a bound of both signs.
            let m = s.smoothness as usize;
            let order = k - 1;
            if order > 2 * m {
                return Enclosure::point(0.0);
            }
            let falling =
                |from: usize, count: usize| (0..count).map(|i| (from - i) as f64).product::<f64>();
            let binomial = |n: usize, j: usize| {
                let j = j.min(n - j);
                (0..j).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
            };
            let sum: f64 = (order.saturating_sub(m)..=order.min(m))
                .map(|j| binomial(order, j) * falling(m, j) * falling(m, order - j))
                .sum();
            let c = (2 * m + 1) as f64 * binomial(2 * m, m);
            let bound = (s.to - s.from).abs() * c * sum / s.duration.powi(k as i32);
            let bound = bound * (1.0 + 1e-9);
            Enclosure::new(-bound, bound)
        }
        Signal::Sum(terms) => terms
            .iter()
            .map(|term| signal_enclosure(term, t, k))
            .fold(Enclosure::point(0.0), Enclosure::add),
    }
}

/// The enclosure widened by a relative amount on each side: for a value computed in a few
/// floating-point operations, far more than their rounding.
fn widen(x: Enclosure, relative: f64) -> Enclosure {
    let pad = relative * x.lo.abs().max(x.hi.abs());
    Enclosure::new(x.lo - pad, x.hi + pad)
}

/// The k-th derivative of a polynomial over t by interval Horner, as the runtime's
/// `polynomial_derivative` computes it at a point.
fn polynomial_enclosure(coefficients: &[f64], t: Enclosure, k: usize) -> Enclosure {
    let mut sum = Enclosure::point(0.0);
    for j in (k..coefficients.len()).rev() {
        let falling: f64 = ((j - k + 1)..=j).map(|v| v as f64).product();
        let term = widen(Enclosure::point(coefficients[j] * falling), 1e-15);
        sum = sum * t + term;
    }
    sum
}

/// What was proved of a box.
#[derive(Clone, Debug, PartialEq)]
enum Verdict {
    /// The law is defined throughout, with u_c in this enclosure (`None` for a box with no
    /// admissible point, where the barrier's band excludes it).
    Certified(Option<Enclosure>),
    Refuted(Counterexample),
    /// Not decided: split it.
    Split,
}

/// A proof that the law is undefined somewhere in the box, as points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Counterexample {
    pub points: Vec<WitnessPoint>,
    pub signal: String,
    pub reason: String,
}

/// A point of a counterexample, and the signal's value there (`null` where the law errs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WitnessPoint {
    pub x: Vec<f64>,
    pub u: f64,
    pub t: f64,
    pub value: Option<f64>,
}

/// The box of `certificate.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxFile {
    pub x: Vec<[f64; 2]>,
    pub u: [f64; 2],
    pub t: [f64; 2],
}

/// How many boxes ended each way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct BoxCounts {
    pub certified: usize,
    pub refuted: usize,
    pub undecided: usize,
}

/// `certificate.json`. This is a contract: keep the keys.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    pub scenario: String,
    pub law: &'static str,
    pub status: &'static str,
    #[serde(rename = "box")]
    pub region: BoxFile,
    /// The barrier law's output margin; `null` for the tracking law.
    pub output_margin: Option<f64>,
    /// The hull of the certified boxes' enclosures of u_c (`null` when none is certified).
    pub uc_bound: Option<[f64; 2]>,
    /// The range of u_c at the points the tightening evaluated (the boxes' centres and
    /// corners): the
    /// true range contains it, and `uc_bound` contains the true range.
    pub uc_seen: Option<[f64; 2]>,
    /// The sampled controller's command bound; `null` in continuous semantics.
    pub xi: Option<f64>,
    /// Whether `uc_bound` lies within [-xi, xi]; `null` without xi or without a bound.
    pub clamp_free: Option<bool>,
    pub boxes: BoxCounts,
    /// The fraction of the box's volume left undecided.
    pub undecided_volume: f64,
    pub counterexample: Option<Counterexample>,
    /// For a spec with `float = "f32"`, certified: the f32 law's rounding over the box;
    /// `null` otherwise.
    pub f32: Option<RoundingBound>,
}

/// The f32 law's rounding error over a certified box: the running error analysis of
/// `rounding_error_bounds` in interval form, over every certified sub-box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RoundingBound {
    /// f32's unit roundoff, 2^-24.
    pub unit_roundoff: f64,
    /// A first-order bound on |u_c(f32) - u_c| anywhere in the box, with the inputs rounded
    /// to f32 (`null` where a sub-box's bound is not finite).
    pub uc_error_bound: Option<f64>,
    /// Whether every value the f32 code computes stays within f32's range over the box, so
    /// it never overflows to infinity.
    pub in_range: bool,
}

/// f32's unit roundoff.
const F32_UNIT_ROUNDOFF: f64 = f32::EPSILON as f64 / 2.0;
/// How far past the largest running error bound at the boxes' points the certified f32
/// rounding bound may stay before the tightening stops splitting, relative to it.
const ROUNDING_TOLERANCE: f64 = 0.25;

/// A certification's result: the certificate and every final box with its outcome.
pub struct Outcome {
    pub certificate: Certificate,
    pub boxes: Vec<(Vec<Enclosure>, BoxOutcome)>,
}

/// The examination of boxes: the scenario's tapes, values and the operating box.
struct Engine<'a> {
    scenario: &'a Scenario,
    law: LawKind,
    config: &'a Certify,
    uc_output: usize,
}

impl Engine<'_> {
    fn order(&self) -> usize {
        self.scenario.order()
    }

    /// The box's y (x1) range cut to the bounds' band over its time, for the barrier law;
    /// `None` when no admissible output remains.
    fn admissible(&self, region: &[Enclosure]) -> Option<Vec<Enclosure>> {
        let mut region = region.to_vec();
        if let Some(bounds) = &self.scenario.bounds {
            let t = region[self.order() + 1];
            let m = self.config.output_margin;
            let lower = signal_enclosure(&bounds.lower, t, 0);
            let upper = signal_enclosure(&bounds.upper, t, 0);
            let lo = region[0].lo.max(lower.lo + m);
            let hi = region[0].hi.min(upper.hi - m);
            if lo > hi {
                return None;
            }
            region[0] = Enclosure { lo, hi };
        }
        Some(region)
    }

    /// The leaves' enclosures over a region (x_1..x_n, u, t).
    fn leaf(&self, region: &[Enclosure], var: Var) -> Enclosure {
        let n = self.order();
        let s = self.scenario;
        let t = region[n + 1];
        match var {
            Var::State(i) => region[i],
            Var::Input => region[n],
            Var::Param(i) => Enclosure::point(s.params[i]),
            Var::Ref(k) => signal_enclosure(&s.reference, t, k),
            Var::Lower(k) => s
                .bounds
                .as_ref()
                .map_or(Enclosure::ENTIRE, |b| signal_enclosure(&b.lower, t, k)),
            Var::Upper(k) => s
                .bounds
                .as_ref()
                .map_or(Enclosure::ENTIRE, |b| signal_enclosure(&b.upper, t, k)),
            Var::Gain(_) | Var::Actuator(_) | Var::Delta => Enclosure::point(self.constant(var)),
        }
    }

    /// A tape over a region in the centred form: each leaf with its value at the region's
    /// centre and its gradient in (x_1..x_n, u, t), the reference's and the bounds' by their
    /// next derivative in t.
    fn enclose_centred(&self, tape: &Tape, region: &[Enclosure]) -> Enclosed {
        let n = self.order();
        let d = region.len();
        let centre: Vec<Enclosure> = region
            .iter()
            .map(|e| Enclosure::point(e.midpoint()))
            .collect();
        let offsets: Vec<Enclosure> = region.iter().zip(&centre).map(|(&e, &c)| e - c).collect();
        let s = self.scenario;
        let zero = Enclosure::point(0.0);
        let unit = |j: usize| {
            let mut g = vec![zero; d];
            g[j] = Enclosure::point(1.0);
            g
        };
        let in_time = |signal: Option<&Signal>, k: usize| match signal {
            Some(signal) => {
                let mut g = vec![zero; d];
                g[n + 1] = signal_enclosure(signal, region[n + 1], k + 1);
                g
            }
            None => vec![Enclosure::ENTIRE; d],
        };
        let lower = s.bounds.as_ref().map(|b| &b.lower);
        let upper = s.bounds.as_ref().map(|b| &b.upper);
        tape.enclose_centred(&offsets, |var| BoxLeaf {
            over: self.leaf(region, var),
            centre: self.leaf(&centre, var),
            gradient: match var {
                Var::State(i) => unit(i),
                Var::Input => unit(n),
                Var::Ref(k) => in_time(Some(&s.reference), k),
                Var::Lower(k) => in_time(lower, k),
                Var::Upper(k) => in_time(upper, k),
                Var::Param(_) | Var::Gain(_) | Var::Actuator(_) | Var::Delta => vec![zero; d],
            },
        })
    }

    /// The value of a leaf that is the same everywhere in the box: a gain, an actuator
    /// constant, delta (NaN for any other leaf).
    fn constant(&self, var: Var) -> f64 {
        let s = self.scenario;
        match var {
            Var::Gain(i) => s.gains[i],
            Var::Actuator(c) => match c {
                ActuatorConst::P1 => s.actuator.p1,
                ActuatorConst::P2 => s.actuator.p2,
                ActuatorConst::UMin => s.actuator.u_min,
                ActuatorConst::UMax => s.actuator.u_max,
            },
            Var::Delta => s.bounds.as_ref().map_or(f64::NAN, |b| b.delta),
            _ => f64::NAN,
        }
    }

    /// The value of a leaf at a point (x_1..x_n, u, t) of the box: [`Engine::leaf`] at a point.
    fn value_at(&self, p: &[f64], var: Var) -> f64 {
        let n = self.order();
        let s = self.scenario;
        let t = p[n + 1];
        match var {
            Var::State(i) => p[i],
            Var::Input => p[n],
            Var::Param(i) => s.params[i],
            Var::Ref(k) => s.reference.derivative(t, k),
            Var::Lower(k) => s
                .bounds
                .as_ref()
                .map_or(f64::NAN, |b| b.lower.derivative(t, k)),
            Var::Upper(k) => s
                .bounds
                .as_ref()
                .map_or(f64::NAN, |b| b.upper.derivative(t, k)),
            Var::Gain(_) | Var::Actuator(_) | Var::Delta => self.constant(var),
        }
    }

    /// g_1..g_n at a point, from the plant's tape.
    fn input_gains_at(&self, p: &[f64]) -> Vec<f64> {
        let n = self.order();
        let plant = self.scenario.tapes.plant();
        let mut registers = plant.registers();
        plant.run(&mut registers, |v| self.value_at(p, v));
        (0..n).map(|i| plant.output(&registers, n + i)).collect()
    }

    /// Decides a box: certified, refuted by points, or to be split.
    fn examine(&self, region: &[Enclosure]) -> Verdict {
        let Some(region) = self.admissible(region) else {
            return Verdict::Certified(None);
        };
        let n = self.order();
        let plant = self.scenario.tapes.plant();
        let enclosed = plant.enclose(|v| self.leaf(&region, v));
        let gains_clear = (0..n).all(|i| {
            let g = plant.enclosed_output(&enclosed, n + i);
            g.is_finite() && !g.contains(0.0)
        });
        if !enclosed.issues.is_empty() || !gains_clear {
            // g's own code is defined on the box when it raised no issue, so g is continuous
            // there and a change of sign proves a zero between.
            if let Some(counterexample) =
                self.input_gain_vanishes(&region, enclosed.issues.is_empty())
            {
                return Verdict::Refuted(counterexample);
            }
            return Verdict::Split;
        }
        let tape = self.scenario.tapes.law(self.law);
        // The natural form first, cheap; where it cannot decide, the centred form, which
        // wins on small boxes where terms that depend on the same coordinates cancel.
        let enclosed = tape.enclose(|v| self.leaf(&region, v));
        let u_c = tape.enclosed_output(&enclosed, self.uc_output);
        if enclosed.issues.is_empty() && u_c.is_finite() {
            return Verdict::Certified(Some(u_c));
        }
        let enclosed = self.enclose_centred(tape, &region);
        let u_c = tape.enclosed_output(&enclosed, self.uc_output);
        if enclosed.issues.is_empty() && u_c.is_finite() {
            return Verdict::Certified(Some(u_c));
        }
        match self.law_fails_at_a_point(&region) {
            Some(counterexample) => Verdict::Refuted(counterexample),
            None => Verdict::Split,
        }
    }

    /// The box's centre, then its corners (all of them up to [`MAX_CORNERS`], else a fixed
    /// spread of them), the admissible ones only.
    fn sample_points(&self, region: &[Enclosure]) -> Vec<Vec<f64>> {
        self.sample_points_up_to(region, MAX_CORNERS)
    }

    /// The box's centre and at most `most` of its corners, the admissible ones only.
    fn sample_points_up_to(&self, region: &[Enclosure], most: usize) -> Vec<Vec<f64>> {
        let d = region.len();
        let mut points = vec![region.iter().map(|e| e.midpoint()).collect::<Vec<f64>>()];
        let corners: Vec<u64> = if d < 63 && (1u64 << d) as usize <= most {
            (0..(1u64 << d)).collect()
        } else {
            // A fixed spread of corners: the bits of a multiplicative sequence.
            (0..most as u64)
                .map(|i| i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
                .collect()
        };
        for mask in corners {
            points.push(
                region
                    .iter()
                    .enumerate()
                    .map(|(i, e)| {
                        if (mask >> (i % 64)) & 1 == 1 {
                            e.hi
                        } else {
                            e.lo
                        }
                    })
                    .collect(),
            );
        }
        points.retain(|p| self.point_admissible(p));
        points
    }

    /// Whether a point keeps the barrier's margin at its time.
    fn point_admissible(&self, p: &[f64]) -> bool {
        let Some(bounds) = &self.scenario.bounds else {
            return true;
        };
        let t = p[self.order() + 1];
        let m = self.config.output_margin;
        bounds.lower.value(t) + m <= p[0] && p[0] <= bounds.upper.value(t) - m
    }

    /// A proof that some g_i vanishes in the box: a point where it is 0, or (when g is
    /// continuous on the box) two points where it has opposite signs.
    fn input_gain_vanishes(
        &self,
        region: &[Enclosure],
        continuous: bool,
    ) -> Option<Counterexample> {
        let n = self.order();
        let points = self.sample_points(region);
        let g_at: Vec<Vec<f64>> = points.iter().map(|p| self.input_gains_at(p)).collect();
        let witness = |p: &[f64], value: f64| WitnessPoint {
            x: p[..n].to_vec(),
            u: p[n],
            t: p[n + 1],
            value: Some(value),
        };
        for i in 0..n {
            for (p, g) in points.iter().zip(&g_at) {
                if g[i] == 0.0 {
                    return Some(Counterexample {
                        points: vec![witness(p, 0.0)],
                        signal: format!("g_{}", i + 1),
                        reason: "is exactly 0".to_owned(),
                    });
                }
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
                    points: vec![witness(&p, gp), witness(&q, gq)],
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
    fn law_fails_at_a_point(&self, region: &[Enclosure]) -> Option<Counterexample> {
        let n = self.order();
        let s = self.scenario;
        for p in self.sample_points(region) {
            let t = p[n + 1];
            let jet = |signal: &Signal| -> Vec<f64> {
                (0..n + 2).map(|k| signal.derivative(t, k)).collect()
            };
            let y_d = jet(&s.reference);
            let (lo, hi, delta) = match &s.bounds {
                Some(b) => (jet(&b.lower), jet(&b.upper), vec![b.delta]),
                None => (Vec::new(), Vec::new(), Vec::new()),
            };
            fn input(values: &[f64]) -> Input<'_> {
                if values.is_empty() {
                    Input::none()
                } else {
                    Input::shared(values)
                }
            }
            let a = s.actuator;
            let batch = Batch {
                points: 1,
                x: Input::shared(&p[..n]),
                u: Input::shared(&p[n..=n]),
                y_d: Input::shared(&y_d),
                lo: input(&lo),
                hi: input(&hi),
                k: Input::shared(&s.gains),
                p1: Input::shared(std::slice::from_ref(&a.p1)),
                p2: Input::shared(std::slice::from_ref(&a.p2)),
                u_min: Input::shared(std::slice::from_ref(&a.u_min)),
                u_max: Input::shared(std::slice::from_ref(&a.u_max)),
                delta: input(&delta),
            };
            if let Err(error) = s.tapes.evaluate_batch(self.law, &batch, &s.params) {
                let reason = match error {
                    backstep_eval::BatchError::Points { points, .. } => points
                        .first()
                        .map_or_else(|| "the law fails".to_owned(), |(_, e)| e.to_string()),
                    other => other.to_string(),
                };
                return Some(Counterexample {
                    points: vec![WitnessPoint {
                        x: p[..n].to_vec(),
                        u: p[n],
                        t,
                        value: None,
                    }],
                    signal: "u_c".to_owned(),
                    reason,
                });
            }
        }
        None
    }
}

impl Engine<'_> {
    /// The f32 law's rounding over the certified boxes: its tape over each, split further
    /// where the bound runs far past the bound at the boxes' points (the interval form
    /// multiplies the enclosures' magnitudes, so it overestimates where they are wide), the
    /// largest bound on u_c's error, and whether every value stays in f32's range.
    fn f32_rounding(
        &self,
        certified: &[(Vec<Enclosure>, Enclosure)],
        whole: &[Enclosure],
    ) -> RoundingBound {
        let mut boxes: Vec<(Vec<Enclosure>, Enclosure)> = certified
            .par_iter()
            .filter_map(|(region, _)| {
                let (bound, _) = self.rounding_over(region)?;
                Some((region.clone(), Enclosure { lo: 0.0, hi: bound }))
            })
            .collect();
        self.tighten(
            &mut boxes,
            MAX_TIGHTENING_BOXES,
            &self.rounding_tightening(whole),
        );
        let per_box: Vec<Option<(f64, bool)>> = boxes
            .par_iter()
            .map(|(region, _)| self.rounding_over(region))
            .collect();
        let (mut worst, mut in_range) = (0.0f64, true);
        for (bound, fits) in per_box.into_iter().flatten() {
            worst = if bound.is_finite() {
                worst.max(bound)
            } else {
                f64::INFINITY
            };
            in_range &= fits;
        }
        RoundingBound {
            unit_roundoff: F32_UNIT_ROUNDOFF,
            uc_error_bound: worst.is_finite().then_some(worst),
            in_range,
        }
    }

    /// The f32 code's rounding over a certified box: its tape (the schedule the code is
    /// printed from) over the box, the bound on u_c's error and whether every value stays
    /// in f32's range.
    fn rounding_over(&self, region: &[Enclosure]) -> Option<(f64, bool)> {
        let region = self.admissible(region)?;
        let tape = self.scenario.tapes.law(self.law);
        let enclosed = tape.enclose(|v| self.leaf(&region, v));
        let bounds = tape.rounding_bounds_over(&enclosed, F32_UNIT_ROUNDOFF);
        let in_range = enclosed.issues.is_empty() && enclosed.within(f64::from(f32::MAX));
        Some((tape.output_of(&bounds, self.uc_output), in_range))
    }

    /// The running error bound of u_c's f32 rounding at a point of the box (`None` where the
    /// law is not finite there).
    fn rounding_at(&self, p: &[f64]) -> Option<f64> {
        let tape = self.scenario.tapes.law(self.law);
        let mut registers = tape.registers();
        tape.run(&mut registers, |v| self.value_at(p, v));
        let bounds = tape.rounding_bounds(&registers, F32_UNIT_ROUNDOFF);
        let bound = tape.output_of(&bounds, self.uc_output);
        bound.is_finite().then_some(bound)
    }

    /// u_c at a point of the box (its centre), from the law's tape; `None` where the law
    /// fails there (a box outside the admissible set).
    fn command_at(&self, p: &[f64]) -> Option<f64> {
        let tape = self.scenario.tapes.law(self.law);
        let mut registers = tape.registers();
        tape.run(&mut registers, |v| self.value_at(p, v));
        let value = tape.output(&registers, self.uc_output);
        value.is_finite().then_some(value)
    }

    /// The command's tightening: each half's enclosure of u_c by [`Engine::examine`], and
    /// the command at a box's centre and corners as the values seen. The tracking law's box
    /// is split where the command changes most ([`Engine::side_to_split`]: its bound runs
    /// past the values seen where the command is steep, as 1/h(u) near u's limits); the
    /// barrier law's by trial, for its enclosure loses most through the dependency of its
    /// margins on y_d(t), along a side the command hardly changes along (measured on the
    /// barrier box around the paper's runs S1-S2: the bound 29 times the largest |u_c| seen
    /// by the smear, 1.5 times by trial; on the tracking box the trial stays 1.3 times off
    /// where the smear reaches 1.02).
    fn command_tightening<'a>(&'a self, whole: &'a [Enclosure]) -> Tightening<'a> {
        Tightening {
            bound: Box::new(|r: &[Enclosure]| match self.examine(r) {
                Verdict::Certified(bound) => Some(bound),
                _ => None,
            }),
            split: match self.law {
                LawKind::Tracking => Split::Smear,
                LawKind::Constrained => Split::Trial,
            },
            seen: Box::new(|r: &[Enclosure]| {
                self.seen_at_points(r, |p| self.command_at(p).map(Enclosure::point))
            }),
            tolerance: 0.02,
            whole,
        }
    }

    /// The f32 rounding bound's tightening: each half's bound by [`Engine::rounding_over`]
    /// as the enclosure [0, bound], split by trial (the bound depends on every coordinate
    /// through the magnitudes it multiplies), and the running error bound at a box's centre
    /// and corners as the values seen.
    fn rounding_tightening<'a>(&'a self, whole: &'a [Enclosure]) -> Tightening<'a> {
        Tightening {
            bound: Box::new(|r: &[Enclosure]| {
                Some(
                    self.rounding_over(r)
                        .map(|(bound, _)| Enclosure { lo: 0.0, hi: bound }),
                )
            }),
            split: Split::Trial,
            seen: Box::new(|r: &[Enclosure]| {
                self.seen_at_points(r, |p| {
                    self.rounding_at(p)
                        .map(|bound| Enclosure { lo: 0.0, hi: bound })
                })
            }),
            tolerance: ROUNDING_TOLERANCE,
            whole,
        }
    }

    /// The hull of `value` at a box's centre and corners (the admissible ones; `None` where
    /// none is, or `value` is `None` at every one): values a tightening has seen.
    fn seen_at_points(
        &self,
        region: &[Enclosure],
        value: impl Fn(&[f64]) -> Option<Enclosure>,
    ) -> Option<Enclosure> {
        let region = self.admissible(region)?;
        self.sample_points_up_to(&region, TIGHTENING_CORNERS)
            .iter()
            .filter_map(|p| value(p))
            .reduce(Enclosure::hull)
    }

    /// A box's halves with their enclosures, split by `how`'s rule; `None` where no side
    /// can be split. By trial, every side is tried and the one kept whose halves' excess
    /// past `seen` sums least: a split that lowers one half's and keeps the other's beats
    /// one that keeps both (the worse half alone would prefer slivers off a side the bound
    /// hardly depends on).
    fn split_for(
        &self,
        region: &[Enclosure],
        seen: Enclosure,
        how: &Tightening<'_>,
    ) -> Option<[Half; 2]> {
        let halves = |side: usize| {
            bisect(region, side).map(|half| {
                let bound = (how.bound)(&half);
                (half, bound)
            })
        };
        match how.split {
            Split::Smear => Some(halves(self.side_to_split(region, how.whole)?)),
            Split::Trial => splittable(region, how.whole)
                .map(|side| {
                    let halves = halves(side);
                    let excess: f64 = halves
                        .iter()
                        .map(|(_, bound)| match bound {
                            Some(Some(b)) => excess_past(*b, seen),
                            Some(None) => 0.0,
                            None => f64::INFINITY,
                        })
                        .sum();
                    (excess, halves)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, halves)| halves),
        }
    }

    /// Tightens the hull of the boxes' enclosures: the box whose enclosure reaches furthest
    /// past the values seen at the boxes' centres and corners is split, its halves bounded
    /// again (a part of a certified box certifies: interval evaluation is
    /// inclusion-monotone), until every box's excess is within `tolerance` of the largest
    /// magnitude seen, or `budget` boxes are examined. Returns the range of the values
    /// seen, which the true range contains.
    fn tighten(
        &self,
        boxes: &mut Vec<(Vec<Enclosure>, Enclosure)>,
        budget: usize,
        how: &Tightening<'_>,
    ) -> Option<Enclosure> {
        let seen = boxes
            .iter()
            .filter_map(|(region, _)| (how.seen)(region))
            .reduce(Enclosure::hull);
        let mut seen = seen?;
        let excess = excess_past;
        // The boxes by their excess, largest first; a key goes stale (too large) as `seen`
        // grows, and is renewed when it comes to the top.
        let mut slots: Vec<Option<(Vec<Enclosure>, Enclosure)>> =
            boxes.drain(..).map(Some).collect();
        let key = |x: f64| x.to_bits(); // non-negative floats order as their bits
        let mut heap: std::collections::BinaryHeap<(u64, usize)> = slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.as_ref().map(|(_, b)| (key(excess(*b, seen)), i)))
            .collect();
        let mut examined = 0;
        while let Some((stale, index)) = heap.pop() {
            let Some((region, bound)) = slots[index].clone() else {
                continue;
            };
            let now = excess(bound, seen);
            if key(now) < stale {
                heap.push((key(now), index));
                continue;
            }
            if now <= how.tolerance * seen.magnitude() || examined + 2 > budget {
                break;
            }
            let Some(halves) = self.split_for(&region, seen, how) else {
                continue;
            };
            examined += 2;
            if halves.iter().any(|(_, bound)| bound.is_none()) {
                // Not expected of a part of a certified box: keep the box whole.
                continue;
            }
            slots[index] = None;
            // A half with no admissible point holds no value, and is dropped.
            for (region, bound) in halves {
                if let Some(Some(bound)) = bound {
                    if let Some(v) = (how.seen)(&region) {
                        seen = seen.hull(v);
                    }
                    heap.push((key(excess(bound, seen)), slots.len()));
                    slots.push(Some((region, bound)));
                }
            }
        }
        boxes.extend(slots.into_iter().flatten());
        Some(seen)
    }
}

/// A half of a split box, with its enclosure: `None` where the half does not certify,
/// `Some(None)` where it has no admissible point.
type Half = (Vec<Enclosure>, Option<Option<Enclosure>>);

/// What a tightening bounds over boxes: a box's enclosure (`None` where the box does not
/// certify, `Some(None)` where it has no admissible point), how a box is split, the values
/// at a box's points, which the true range holds, and the excess it leaves, relative to
/// the largest magnitude seen.
struct Tightening<'a> {
    bound: Bound<'a>,
    split: Split,
    seen: Seen<'a>,
    tolerance: f64,
    /// The operating box, which sides are measured against.
    whole: &'a [Enclosure],
}

/// A tightening's enclosure of a box.
type Bound<'a> = Box<dyn Fn(&[Enclosure]) -> Option<Option<Enclosure>> + 'a>;

/// The values a tightening sees at a box's points (`None` where none is admissible).
type Seen<'a> = Box<dyn Fn(&[Enclosure]) -> Option<Enclosure> + 'a>;

/// How a tightening chooses the side to split.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Split {
    /// Where the command changes most ([`Engine::side_to_split`]), two boxes a split.
    Smear,
    /// Every side tried, two boxes a side.
    Trial,
}

/// How far an enclosure reaches past the values seen.
fn excess_past(bound: Enclosure, seen: Enclosure) -> f64 {
    (bound.hi - seen.hi).max(seen.lo - bound.lo).max(0.0)
}

/// A box's two halves along `side`.
fn bisect(region: &[Enclosure], side: usize) -> [Vec<Enclosure>; 2] {
    let (mut left, mut right) = (region.to_vec(), region.to_vec());
    let middle = region[side].midpoint();
    left[side].hi = middle;
    right[side].lo = middle;
    [left, right]
}

/// The sides of a box that may still be split: of positive width in the operating box and
/// wider than the smallest relative width.
fn splittable<'a>(
    region: &'a [Enclosure],
    whole: &'a [Enclosure],
) -> impl Iterator<Item = usize> + 'a {
    region
        .iter()
        .zip(whole)
        .enumerate()
        .filter(|(_, (r, w))| w.width() > 0.0 && r.width() / w.width() > SMALLEST_RELATIVE_WIDTH)
        .map(|(i, _)| i)
}

impl Engine<'_> {
    /// How far a box is from certifying: how many of the plant's gains may vanish and how
    /// many of the law's operations may be undefined in it, then the width of its enclosure
    /// of u_c: the natural form's, or the centred form's where that decides more (measured
    /// on the barrier law's S1-S2 box: half the boxes of the natural form alone, in less
    /// time). A box with no admissible point scores (0, 0).
    fn distance_from_certified(&self, region: &[Enclosure]) -> (usize, f64) {
        let Some(region) = self.admissible(region) else {
            return (0, 0.0);
        };
        let n = self.order();
        let plant = self.scenario.tapes.plant();
        let enclosed = plant.enclose(|v| self.leaf(&region, v));
        let vanishing = (0..n)
            .filter(|&i| plant.enclosed_output(&enclosed, n + i).contains(0.0))
            .count();
        let tape = self.scenario.tapes.law(self.law);
        let score = |enclosed: &Enclosed| {
            let u_c = tape.enclosed_output(enclosed, self.uc_output);
            let width = if u_c.is_finite() {
                u_c.width()
            } else {
                f64::INFINITY
            };
            (vanishing + enclosed.issues.len(), width)
        };
        let natural = score(&tape.enclose(|v| self.leaf(&region, v)));
        if natural.0 == vanishing && natural.1.is_finite() {
            return natural;
        }
        let centred = score(&self.enclose_centred(tape, &region));
        if centred
            .0
            .cmp(&natural.0)
            .then(centred.1.total_cmp(&natural.1))
            .is_lt()
        {
            centred
        } else {
            natural
        }
    }

    /// The side to split a box that did not decide: the one whose halves come closest to
    /// certifying ([`Engine::distance_from_certified`]: the halves' issues together, then
    /// the wider half's enclosure), every side tried,
    /// for the enclosure may lose most along a side the command hardly changes along (the
    /// barrier law's margins, through the reference's dependence on t); where no side does
    /// better than another, [`Engine::side_to_split`].
    fn side_by_trial(&self, region: &[Enclosure], whole: &[Enclosure]) -> Option<usize> {
        let scored: Vec<(usize, (usize, f64))> = splittable(region, whole)
            .map(|side| {
                let [left, right] = bisect(region, side);
                let (a, b) = (
                    self.distance_from_certified(&left),
                    self.distance_from_certified(&right),
                );
                (side, (a.0 + b.0, a.1.max(b.1)))
            })
            .collect();
        let best = scored
            .iter()
            .min_by(|a, b| a.1.0.cmp(&b.1.0).then(a.1.1.total_cmp(&b.1.1)))?;
        if scored.iter().all(|(_, score)| *score == best.1) {
            return self.side_to_split(region, whole);
        }
        Some(best.0)
    }

    /// The side to split: the one along which u_c changes most across the box (the
    /// "smear", its change between the centres of the two faces), which is where the
    /// enclosure loses most; the widest relative to the operating box where the command is
    /// not finite at those points. Sides already at the smallest width are not split.
    fn side_to_split(&self, region: &[Enclosure], whole: &[Enclosure]) -> Option<usize> {
        let widest = widest(region, whole)?;
        let centre: Vec<f64> = region.iter().map(|e| e.midpoint()).collect();
        let mut best: Option<(usize, f64)> = None;
        for (i, (r, w)) in region.iter().zip(whole).enumerate() {
            if w.width() <= 0.0 || r.width() / w.width() <= SMALLEST_RELATIVE_WIDTH {
                continue;
            }
            let face = |end: f64| {
                let mut p = centre.clone();
                p[i] = end;
                if self.point_admissible(&p) {
                    self.command_at(&p)
                } else {
                    None
                }
            };
            let (Some(low), Some(high)) = (face(r.lo), face(r.hi)) else {
                return Some(widest);
            };
            let smear = (high - low).abs();
            if best.is_none_or(|(_, b)| smear > b) {
                best = Some((i, smear));
            }
        }
        let relative = |i: usize| region[i].width() / whole[i].width();
        match best {
            // The smear leads, unless it would leave another side far wider (relative to the
            // operating box), where the enclosure's loss is not the command's alone.
            Some((side, smear)) if smear > 0.0 && relative(widest) <= 4.0 * relative(side) => {
                Some(side)
            }
            _ => Some(widest),
        }
    }
}

/// The side to split: the widest relative to the operating box's own width.
fn widest(region: &[Enclosure], whole: &[Enclosure]) -> Option<usize> {
    let relative = |i: usize| region[i].width() / whole[i].width();
    splittable(region, whole).max_by(|&a, &b| relative(a).total_cmp(&relative(b)))
}

/// The fraction of the operating box's volume a region holds (its degenerate sides count 1).
fn volume_fraction(region: &[Enclosure], whole: &[Enclosure]) -> f64 {
    region
        .iter()
        .zip(whole)
        .filter(|(_, w)| w.width() > 0.0)
        .map(|(r, w)| r.width() / w.width())
        .product()
}

/// Certifies the scenario's law over the table's box: bisection in generations, each
/// generation's boxes examined in parallel, until every box is decided, one is refuted, or
/// `max_boxes` boxes have been examined. `cancel`, when set, stops it between generations.
pub fn certify(
    scenario: &Scenario,
    config: &Certify,
    quiet: bool,
    cancel: Option<&AtomicBool>,
) -> Result<Outcome, Error> {
    let law = if scenario.bounds.is_some() {
        LawKind::Constrained
    } else {
        LawKind::Tracking
    };
    let tape: &Tape = scenario.tapes.law(law);
    let uc_output = tape
        .signals()
        .iter()
        .position(|&s| s == LawSignal::Uc)
        .ok_or_else(|| Error::Internal("the law's tape has no u_c".to_owned()))?;
    let engine = Engine {
        scenario,
        law,
        config,
        uc_output,
    };
    let mut whole = config.x.clone();
    whole.extend([config.u, config.t]);
    let bar = crate::progress::progress_bar(config.max_boxes, quiet, "certifying", "boxes");
    let mut frontier = vec![whole.clone()];
    let mut done: Vec<(Vec<Enclosure>, BoxOutcome)> = Vec::new();
    // The certified boxes with their enclosures of u_c, for the tightening below.
    let mut certified: Vec<(Vec<Enclosure>, Enclosure)> = Vec::new();
    let mut uc_bound: Option<Enclosure> = None;
    let mut counterexample = None;
    let mut examined = 0usize;
    while !frontier.is_empty() && counterexample.is_none() && examined < config.max_boxes {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(Error::Interrupted);
        }
        let room = config.max_boxes - examined;
        let later = if frontier.len() > room {
            frontier.split_off(room)
        } else {
            Vec::new()
        };
        // Each box's verdict, and for one to split, its side (trying the sides costs as much
        // as the verdict, so it is done in parallel too).
        let verdicts: Vec<(Verdict, Option<usize>)> = frontier
            .par_iter()
            .map(|r| {
                let verdict = engine.examine(r);
                let side = match verdict {
                    Verdict::Split => engine.side_by_trial(r, &whole),
                    _ => None,
                };
                (verdict, side)
            })
            .collect();
        examined += frontier.len();
        bar.inc(frontier.len() as u64);
        let mut next = later;
        for (region, (verdict, side)) in frontier.into_iter().zip(verdicts) {
            match verdict {
                Verdict::Certified(Some(bound)) => certified.push((region, bound)),
                Verdict::Certified(None) => done.push((region, BoxOutcome::Certified)),
                Verdict::Refuted(c) => {
                    if counterexample.is_none() {
                        counterexample = Some(c);
                    }
                    done.push((region, BoxOutcome::Refuted));
                }
                Verdict::Split => match side {
                    Some(side) => next.extend(bisect(&region, side)),
                    None => done.push((region, BoxOutcome::Undecided)),
                },
            }
        }
        frontier = next;
    }
    let mut uc_seen = None;
    if counterexample.is_none() && frontier.is_empty() {
        let budget = (config.max_boxes - examined).min(MAX_TIGHTENING_BOXES);
        uc_seen = engine.tighten(&mut certified, budget, &engine.command_tightening(&whole));
    }
    bar.finish_and_clear();
    for (_, bound) in &certified {
        uc_bound = Some(uc_bound.map_or(*bound, |u| u.hull(*bound)));
    }
    let whole_certified = counterexample.is_none()
        && frontier.is_empty()
        && !done.iter().any(|(_, o)| *o == BoxOutcome::Undecided);
    let rounding = (scenario.float == FloatType::F32 && whole_certified)
        .then(|| engine.f32_rounding(&certified, &whole));
    done.extend(
        certified
            .into_iter()
            .map(|(region, _)| (region, BoxOutcome::Certified)),
    );
    done.extend(frontier.into_iter().map(|r| (r, BoxOutcome::Undecided)));
    let count = |o: BoxOutcome| done.iter().filter(|(_, outcome)| *outcome == o).count();
    let boxes = BoxCounts {
        certified: count(BoxOutcome::Certified),
        refuted: count(BoxOutcome::Refuted),
        undecided: count(BoxOutcome::Undecided),
    };
    let undecided_volume: f64 = done
        .iter()
        .filter(|(_, o)| *o == BoxOutcome::Undecided)
        .map(|(r, _)| volume_fraction(r, &whole))
        .fold(0.0, |sum, v| sum + v);
    let status = if boxes.refuted > 0 {
        "refuted"
    } else if boxes.undecided > 0 {
        "undecided"
    } else {
        "certified"
    };
    let xi = scenario
        .run
        .sampling
        .filter(|_| scenario.run.semantics == Semantics::Sampled)
        .map(|s| s.xi);
    let clamp_free = match (xi, uc_bound) {
        (Some(xi), Some(b)) if status == "certified" => Some(-xi <= b.lo && b.hi <= xi),
        _ => None,
    };
    let pair = |e: Enclosure| [e.lo, e.hi];
    let certificate = Certificate {
        scenario: scenario.stem(),
        law: match law {
            LawKind::Tracking => "tracking",
            LawKind::Constrained => "constrained",
        },
        status,
        region: BoxFile {
            x: config.x.iter().copied().map(pair).collect(),
            u: pair(config.u),
            t: pair(config.t),
        },
        output_margin: scenario.bounds.as_ref().map(|_| config.output_margin),
        uc_bound: uc_bound.map(pair),
        uc_seen: uc_seen.filter(|_| status == "certified").map(pair),
        xi,
        clamp_free,
        boxes,
        undecided_volume,
        counterexample,
        f32: rounding,
    };
    Ok(Outcome {
        certificate,
        boxes: done,
    })
}

/// The two coordinates of the figure, by state name (`--plane x1,x2`); the first two states
/// by default, or x1 against u for a first-order plant.
pub fn plane(scenario: &Scenario, names: Option<&str>) -> Result<(usize, usize), Error> {
    let states = scenario.tapes.state_names();
    let n = states.len();
    let Some(names) = names else {
        return Ok(if n >= 2 { (0, 1) } else { (0, n) });
    };
    let index = |name: &str| -> Option<usize> {
        let name = name.trim();
        states
            .iter()
            .position(|s| s == name)
            .or_else(|| match name {
                "u" => Some(n),
                "t" => Some(n + 1),
                _ => None,
            })
    };
    let refuse = || Error::Setting {
        option: "--plane",
        value: names.to_owned(),
        requirement: format!("give two of {}, u, t, as x1,x2", states.join(", ")),
    };
    let (a, b) = names.split_once(',').ok_or_else(refuse)?;
    match (index(a), index(b)) {
        (Some(a), Some(b)) if a != b => Ok((a, b)),
        _ => Err(refuse()),
    }
}

/// The table `backstep certify` prints.
pub fn table(certificate: &Certificate) -> String {
    let mut out = format!(
        "{} ({} law): {}\n",
        certificate.scenario, certificate.law, certificate.status
    );
    let b = &certificate.boxes;
    out.push_str(&format!(
        "boxes: {} certified, {} refuted, {} undecided (undecided volume {:.3e})\n",
        b.certified, b.refuted, b.undecided, certificate.undecided_volume
    ));
    if let Some([lo, hi]) = certificate.uc_bound {
        out.push_str(&format!("u_c in [{lo:.6e}, {hi:.6e}]"));
        match (certificate.xi, certificate.clamp_free) {
            (Some(xi), Some(true)) => out.push_str(&format!(
                ", within xi = {xi}: the sampled controller never clamps in the box\n"
            )),
            (Some(xi), Some(false)) => out.push_str(&format!(
                ", beyond xi = {xi}: the sampled controller may clamp\n"
            )),
            _ => out.push('\n'),
        }
    }
    if let Some(f32) = &certificate.f32 {
        match f32.uc_error_bound {
            Some(bound) => out.push_str(&format!(
                "f32 law: |u_c(f32) - u_c| <= {bound:.3e} over the box (first order)"
            )),
            None => out.push_str("f32 law: no finite bound on its rounding over the box"),
        }
        out.push_str(if f32.in_range {
            ", every value within f32's range\n"
        } else {
            ", and a value may leave f32's range (overflow)\n"
        });
    }
    if let Some(c) = &certificate.counterexample {
        out.push_str(&format!("counterexample: {} {}\n", c.signal, c.reason));
        for p in &c.points {
            out.push_str(&format!("  at x = {:?}, u = {}, t = {}", p.x, p.u, p.t));
            if let Some(v) = p.value {
                out.push_str(&format!(": {v:e}"));
            }
            out.push('\n');
        }
    }
    out
}

/// Writes `certificate.json` and `boxes.svg` into `out`, each whole or not at all.
pub fn write(
    out: &Path,
    scenario: &Scenario,
    outcome: &Outcome,
    plane: (usize, usize),
) -> Result<Vec<PathBuf>, Error> {
    std::fs::create_dir_all(out).map_err(Error::io("create", out))?;
    let json = serde_json::to_string_pretty(&outcome.certificate)
        .map_err(|e| Error::Internal(format!("the certificate as JSON: {e}")))?;
    let certificate = out.join("certificate.json");
    let staged = out.join(".certificate.json.partial");
    std::fs::write(&staged, json + "\n")
        .and_then(|()| std::fs::rename(&staged, &certificate))
        .map_err(Error::io("write", &certificate))?;
    let names: Vec<String> = scenario
        .tapes
        .state_names()
        .iter()
        .cloned()
        .chain(["u".to_owned(), "t".to_owned()])
        .collect();
    let drawn: Vec<PlaneBox> = outcome
        .boxes
        .iter()
        .map(|(r, outcome)| PlaneBox {
            x: (r[plane.0].lo, r[plane.0].hi),
            y: (r[plane.1].lo, r[plane.1].hi),
            outcome: *outcome,
        })
        .collect();
    let n = scenario.order();
    let coordinate = |p: &WitnessPoint, i: usize| {
        if i < n {
            p.x[i]
        } else if i == n {
            p.u
        } else {
            p.t
        }
    };
    let points: Vec<(f64, f64)> = outcome
        .certificate
        .counterexample
        .iter()
        .flat_map(|c| &c.points)
        .map(|p| (coordinate(p, plane.0), coordinate(p, plane.1)))
        .collect();
    let figure = out.join("boxes.svg");
    let staged = out.join(".boxes.svg.partial.svg");
    let title = format!(
        "{}: {} ({} boxes)",
        scenario.stem(),
        outcome.certificate.status,
        outcome.boxes.len()
    );
    draw_boxes(
        &staged,
        &title,
        (&names[plane.0], &names[plane.1]),
        &drawn,
        &points,
    )?;
    std::fs::rename(&staged, &figure).map_err(Error::io("write", &figure))?;
    Ok(vec![certificate, figure])
}
