//! Interval proofs over an operating region: that a design's law is defined there and its
//! command bounded, or a counterexample.
//!
//! The phases: a [`Problem`] names the law, its constants and the [`Region`] (a box in
//! (x, u, t)); [`certify`] bisects the region, each box examined by the plant's and the
//! law's tapes in interval arithmetic (`backstep_eval::Enclosure`, outward rounding), then,
//! where that cannot decide, by the law at points of the box to refute it; the command's
//! bound is tightened over the certified boxes, and for an f32 law its rounding bounded.
//! The [`Certificate`] says what was proved.
//!
//! What a certificate says: at every point of the region (for the barrier law, every point
//! whose output keeps the margin from the bounds at its time), every g_i, every divisor and
//! h(u) of the law are non-zero, every function's argument is in its domain, and u_c lies in
//! `uc_bound`. Where it certifies, its [`Invariant`] says which starts the continuous closed
//! loop keeps in the region: a sound lower bound of V over the region's boundary, the level
//! below which V cannot reach it.
//!
//! This crate knows no file format: `backstep-studio` reads a scenario's `[certify]` table
//! into a [`Problem`] and writes the certificate's files.

mod engine;
mod invariant;
mod region;
mod rounding;
mod search;
mod signal;
mod split;
mod tighten;
mod undecided;

pub use region::Region;
pub use search::certify;
pub use signal::{TimeSignal, enclose_polynomial};

use backstep_design::{FloatType, LawKind};
use backstep_eval::Tapes;
use backstep_runtime::ActuatorParams;
use backstep_runtime::plot::BoxOutcome;
use serde::Serialize;
use std::sync::atomic::AtomicBool;

/// The bisection's work limit when the problem's caller gives none.
pub const DEFAULT_MAX_BOXES: usize = 200_000;
/// The largest work limit a problem may ask for.
pub const MAX_BOXES_LIMIT: usize = 10_000_000;

/// What is certified: a design's law with every constant it reads, over a region.
pub struct Problem<'a> {
    /// The design's plant and law tapes.
    pub tapes: &'a Tapes,
    /// The plant's parameter values, in the spec's order.
    pub params: &'a [f64],
    /// k_1 .. k_{n+1}.
    pub gains: &'a [f64],
    pub actuator: ActuatorParams,
    pub reference: &'a dyn TimeSignal,
    /// The barrier law's bounds and settings; `None` certifies the tracking law.
    pub barrier: Option<Barrier<'a>>,
    /// For a spec with unknowns, its adaptive law's update law and the plant's true
    /// parameters: the law is certified over the region's estimates too. `None` certifies
    /// a known plant's law.
    pub adaptive: Option<Adaptive>,
    /// The operating region, in (x_1..x_n, u, t), and for an adaptive law its estimates'
    /// box, one side per unknown ([`Region::with_estimates`]).
    pub region: Region,
    /// The most boxes the bisection examines.
    pub max_boxes: usize,
    /// The most boxes of the boundary the invariant level's search examines.
    pub invariant_boxes: usize,
    /// The generated code's float type: an f32 law's rounding is bounded too.
    pub float: FloatType,
    /// The sampled controller's command bound, when it has one: the certificate says
    /// whether the command stays within it.
    pub xi: Option<f64>,
    /// Whether the scenario runs in sampled semantics, where the invariant's claim is the
    /// continuous loop's only.
    pub sampled: bool,
    /// The scenario's initial states, placed against the invariant level.
    pub starts: Vec<Start>,
}

/// An adaptive law's constants besides the known law's, and what its invariant needs of the
/// plant.
///
/// The adaptive law's Lyapunov function is V = V_z + 1/2 sum (theta_j - theta_hat_j)^2 /
/// gamma_j, the z part the law's tape computes and the estimates' part, which holds the true
/// theta: its invariant level holds for every theta in `truth`, so each gamma_j must be
/// positive (Gamma = 0 holds an estimate, and the identity V' <= 0 needs it to adapt).
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptive {
    /// Gamma's diagonal, one gain per unknown, each finite and > 0.
    pub gains: Vec<f64>,
    /// The box the unknowns' true values lie in (a point for a known truth).
    pub truth: Vec<backstep_eval::Enclosure>,
    /// theta_hat(0), the estimates every start begins from.
    pub initial: Vec<f64>,
}

/// An initial state of the closed loop, at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Start {
    pub name: String,
    pub x0: Vec<f64>,
    pub u0: f64,
}

impl Problem<'_> {
    /// The law the problem certifies: the barrier law where it has bounds.
    pub fn law(&self) -> LawKind {
        if self.barrier.is_some() {
            LawKind::Constrained
        } else {
            LawKind::Tracking
        }
    }
}

/// The barrier law's output bounds and settings.
pub struct Barrier<'a> {
    pub lower: &'a dyn TimeSignal,
    pub upper: &'a dyn TimeSignal,
    pub delta: f64,
    /// The region's points count only where y_lo + margin <= y <= y_hi - margin.
    pub output_margin: f64,
}

/// What a certification tells its caller as it goes, and how it is stopped.
pub struct Watch<'a> {
    /// Called after each generation with the number of boxes it examined.
    pub examined: &'a (dyn Fn(usize) + Sync),
    /// Raised by another thread to stop between generations.
    pub cancel: Option<&'a AtomicBool>,
}

impl Watch<'_> {
    /// A certification nobody watches.
    pub fn none() -> Watch<'static> {
        Watch {
            examined: &|_| {},
            cancel: None,
        }
    }
}

/// Why a certification did not finish.
#[derive(Debug, thiserror::Error)]
pub enum CertifyError {
    /// The watch's flag was raised.
    #[error("interrupted")]
    Interrupted,
    /// A bug of ours, not of the input.
    #[error("internal error: {0}; please report this with its input")]
    Internal(String),
}

/// A certification's result: the certificate and every final box with its outcome.
pub struct Outcome {
    pub certificate: Certificate,
    pub boxes: Vec<(Region, BoxOutcome)>,
}

/// What a certification proved of the whole region.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Every box certified.
    Certified,
    /// A box holds a counterexample.
    Refuted,
    /// The work limit ran out with boxes undecided.
    Undecided,
}

impl Status {
    /// The status of a region whose final boxes ended as `counts` say.
    fn of(counts: &BoxCounts) -> Status {
        if counts.refuted > 0 {
            Status::Refuted
        } else if counts.undecided > 0 {
            Status::Undecided
        } else {
            Status::Certified
        }
    }

    /// Its name, as `certificate.json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            Status::Certified => "certified",
            Status::Refuted => "refuted",
            Status::Undecided => "undecided",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a certification proved. This is `certificate.json`'s contract (after the
/// scenario's name, which the file adds): keep the keys.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    pub law: &'static str,
    pub status: Status,
    #[serde(rename = "box")]
    pub region: BoxFile,
    /// The barrier law's output margin; `null` for the tracking law.
    pub output_margin: Option<f64>,
    /// The hull of the certified boxes' enclosures of u_c (`null` when none is certified).
    pub uc_bound: Option<[f64; 2]>,
    /// The range of u_c at the points the tightening evaluated (the boxes' centres and
    /// corners): the true range contains it, and `uc_bound` contains the true range.
    pub uc_seen: Option<[f64; 2]>,
    /// Where `uc_bound`'s ends are attained (`null` where nothing is certified): the box of
    /// each end, and the command seen at its points. Where the bound is loose against
    /// `uc_seen`, these are the boxes to shrink or to split.
    pub uc_bound_attained: Option<CommandBoundAttained>,
    /// The sampled controller's command bound; `null` in continuous semantics.
    pub xi: Option<f64>,
    /// Whether `uc_bound` lies within [-xi, xi]; `null` without xi or without a bound.
    pub clamp_free: Option<bool>,
    pub boxes: BoxCounts,
    /// The fraction of the region's volume left undecided.
    pub undecided_volume: f64,
    /// Where the undecided boxes are (`null` where none is).
    pub undecided: Option<UndecidedBoxes>,
    pub counterexample: Option<Counterexample>,
    /// For an f32 law, certified: its rounding over the region; `null` otherwise.
    pub f32: Option<RoundingBound>,
    /// Which starts stay in the region.
    pub invariant: Invariant,
}

/// The certified boxes where the command's bound reaches its two ends.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CommandBoundAttained {
    pub lower: BoundAttainedAt,
    pub upper: BoundAttainedAt,
}

/// A certified box whose enclosure of u_c reaches an end of `uc_bound`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundAttainedAt {
    #[serde(rename = "box")]
    pub region: BoxFile,
    /// The end of the box's enclosure: the end of `uc_bound` it attains.
    pub bound: f64,
    /// The range of u_c at the box's centre and corners (`null` where none is admissible).
    pub seen: Option<[f64; 2]>,
}

/// Where a search left boxes undecided: what a user needs to see where the law is hard (a
/// pole, a near-singular g_i) or where the work limit ran out.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UndecidedBoxes {
    /// The hull of the undecided boxes.
    pub hull: BoxFile,
    /// The fraction of the region's volume they fill.
    pub volume: f64,
    /// The largest |u_c| at their centres and corners (`null` where u_c is finite at none).
    pub uc_abs_max_seen: Option<f64>,
}

/// The invariant set {V < level} of the region: starts in the region with V below the level
/// stay in it over the horizon, in the continuous closed loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Invariant {
    pub status: InvariantStatus,
    /// A sound lower bound of V over the region's boundary and horizon (`null` where not
    /// attempted); 0 where the boundary reaches the reference.
    pub level: Option<f64>,
    /// `V` for the tracking law, `W` for the barrier law.
    pub lyapunov: &'static str,
    /// The scenario's semantics; the claim is the continuous loop's in either.
    pub semantics: &'static str,
    /// The horizon the claim holds over.
    pub t: [f64; 2],
    /// The smallest V at the points of the boundary the search evaluated: `level` is never
    /// above it.
    pub boundary_min_seen: Option<f64>,
    /// The boxes of the boundary the search examined.
    pub boxes: usize,
    pub runs: Vec<StartPlacement>,
}

/// What an invariant level proved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InvariantStatus {
    /// The level is within the search's tolerance of the boundary's smallest V seen.
    Certified,
    /// The work limit ran out first: the level is still sound, possibly 0.
    Undecided,
    /// The law did not certify over the region, so no level holds.
    NotAttempted,
}

impl InvariantStatus {
    /// Its name, as `certificate.json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            InvariantStatus::Certified => "certified",
            InvariantStatus::Undecided => "undecided",
            InvariantStatus::NotAttempted => "not_attempted",
        }
    }
}

/// Where a start lies against the level: its V at t = 0 and whether it is inside the set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartPlacement {
    pub name: String,
    pub x0: Vec<f64>,
    pub u0: f64,
    /// V at (x0, u0, 0); `null` where the law is not finite there.
    pub v0: Option<f64>,
    /// In the region (and the barrier's band) with `v0 < level`.
    pub inside: bool,
}

/// Whether a point (x_1..x_n, u, t, and an adaptive law's theta_hat) is in the invariant set
/// of `level`: in the problem's region (and, for the barrier law, its band at the point's
/// time) with V below the level (an adaptive law's V at the truth that makes it largest).
pub fn in_level_set(problem: &Problem<'_>, point: &[f64], level: f64) -> bool {
    engine::Engine::new(problem).is_ok_and(|engine| engine.in_level_set(point, level))
}

/// V (W for the barrier law) at a point (x_1..x_n, u, t, and an adaptive law's theta_hat) of
/// the problem, from its law's tape, with an adaptive law's estimates' part at the truth of
/// the problem's box that makes it least; `None` where it is not finite.
pub fn lyapunov_at(problem: &Problem<'_>, point: &[f64]) -> Option<f64> {
    let engine = engine::Engine::new(problem).ok()?;
    (point.len() == problem.region.sides().len())
        .then(|| engine.lyapunov_at(point))
        .flatten()
}

/// A proof that the law is undefined somewhere in the region, as points.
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
    /// An adaptive law's estimates at the point (absent for a known plant's law).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub theta_hat: Vec<f64>,
    pub value: Option<f64>,
}

/// The region as `certificate.json` writes it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxFile {
    pub x: Vec<[f64; 2]>,
    pub u: [f64; 2],
    pub t: [f64; 2],
    /// An adaptive law's estimates' box (absent for a known plant's law).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub theta_hat: Vec<[f64; 2]>,
}

impl BoxFile {
    pub(crate) fn of(region: &Region) -> BoxFile {
        let pair = |e: backstep_eval::Enclosure| [e.lo, e.hi];
        BoxFile {
            x: region.states().iter().copied().map(pair).collect(),
            u: pair(region.input(0)),
            t: pair(region.time()),
            theta_hat: region.estimates().iter().copied().map(pair).collect(),
        }
    }
}

/// How many boxes ended each way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct BoxCounts {
    pub certified: usize,
    pub refuted: usize,
    pub undecided: usize,
}

/// The f32 law's rounding error over a certified region: the running error analysis of
/// `rounding_error_bounds` in interval form, over every certified box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RoundingBound {
    /// f32's unit roundoff, 2^-24.
    pub unit_roundoff: f64,
    /// A first-order bound on |u_c(f32) - u_c| anywhere in the region, with the inputs
    /// rounded to f32 (`null` where a box's bound is not finite).
    pub uc_error_bound: Option<f64>,
    /// Whether every value the f32 code computes stays within f32's range over the region,
    /// so it never overflows to infinity.
    pub in_range: bool,
}
