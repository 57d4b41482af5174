//! The invariant level: a sound lower bound of V (W for the barrier law) over the boundary of
//! a certified box and its horizon, by a best-first branch and bound, and where a
//! scenario's starts lie against it.
//!
//! Why it is a proof (continuous semantics): inside the certified box the law is defined, so
//! the Lyapunov identity gives V' <= 0 there; a start inside the box with V < level cannot
//! reach the box's boundary while t is in the horizon, for V >= level everywhere on it. For
//! the barrier law the box is cut to the band y_lo(t) + m <= y <= y_hi(t) - m at each time,
//! whose edges are part of the boundary too.
//!
//! An adaptive law's V adds the estimates' part, 1/2 sum (theta_j - theta_hat_j)^2 / gamma_j,
//! to the z part its tape computes, and its identity V' <= 0 holds with the plant's true
//! theta. The region's estimates' sides are part of its boundary, and the level is the least
//! V there for every truth in the problem's box: a start below it keeps x, u and the
//! estimates in the region.

use crate::engine::Engine;
use crate::region::Region;
use crate::{CertifyError, Invariant, InvariantStatus, Start, StartPlacement, Watch};
use backstep_design::{LawKind, Signal};
use backstep_eval::{Enclosed, Enclosure};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The search stops when its sound lower bound is within this fraction of the smallest V
/// seen at points of the boundary.
pub(crate) const LEVEL_TOLERANCE: f64 = 0.05;

/// ... or within this much of it, absolutely (a boundary that reaches the reference, where
/// the smallest V is 0).
const LEVEL_ABSOLUTE_TOLERANCE: f64 = 1e-12;

/// The most corners of a piece V is evaluated at.
const PIECE_CORNERS: usize = 16;

/// How many boxes of the search are split together, in parallel.
const BATCH: usize = 64;

/// A piece of the boundary: a box of a face of the certified box (one side held at an
/// end), or of the barrier band's edge, where x1 = y_lo(t) + m or y_hi(t) - m.
#[derive(Clone, Debug)]
struct Piece {
    /// The box; on a band edge, its x1 side is held at a point and stands for nothing: x1
    /// is the edge's over the box's times.
    region: Region,
    edge: Option<Edge>,
}

/// Which of the problem's true parameters an adaptive law's V is taken at, at a point: the
/// one that makes it least (the boundary's V, which the level must stay below for every
/// truth) or most (a start's, which must be below the level for every truth).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Truth {
    Least,
    Most,
}

/// An edge of the barrier law's band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Edge {
    Lower,
    Upper,
}

/// A piece with its bound: the lower bound of V over it (-inf where it is not finite).
struct Bounded {
    lower: f64,
    piece: Piece,
}

impl PartialEq for Bounded {
    fn eq(&self, other: &Bounded) -> bool {
        self.lower.total_cmp(&other.lower) == Ordering::Equal
    }
}

impl Eq for Bounded {}

impl PartialOrd for Bounded {
    fn partial_cmp(&self, other: &Bounded) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Bounded {
    /// The smallest lower bound first, in a max-heap.
    fn cmp(&self, other: &Bounded) -> Ordering {
        other.lower.total_cmp(&self.lower)
    }
}

/// The branch and bound's state: the pieces by their lower bound, the smallest V seen, the
/// least bound of the pieces too small to split, the boxes examined.
struct LevelSearch {
    heap: BinaryHeap<Bounded>,
    seen: f64,
    stuck: f64,
    examined: usize,
}

impl Default for LevelSearch {
    fn default() -> LevelSearch {
        LevelSearch {
            heap: BinaryHeap::new(),
            seen: f64::INFINITY,
            stuck: f64::INFINITY,
            examined: 0,
        }
    }
}

impl LevelSearch {
    /// The bound a piece must reach to need no split: within the tolerance of `seen`.
    fn target(&self) -> f64 {
        let seen = self.seen;
        (seen - LEVEL_TOLERANCE * seen.abs()).min(seen - LEVEL_ABSOLUTE_TOLERANCE)
    }

    /// Files newly bounded pieces (the ones with an admissible point), and the V at their
    /// points.
    fn file(&mut self, bounded: Vec<Option<(Bounded, Option<f64>)>>) {
        self.examined += bounded.len();
        for (b, value) in bounded.into_iter().flatten() {
            if let Some(v) = value {
                self.seen = self.seen.min(v);
            }
            self.heap.push(b);
        }
    }

    /// Up to [`BATCH`] pieces whose bound is below `goal`, least first; the ones too small
    /// to split are set aside, their bound standing in the level.
    fn take_below(&mut self, goal: f64, whole: &Region) -> Vec<Bounded> {
        let mut batch = Vec::new();
        while batch.len() < BATCH && self.heap.peek().is_some_and(|b| b.lower < goal) {
            let Some(b) = self.heap.pop() else { break };
            if b.piece.region.widest(whole).is_none() {
                self.stuck = self.stuck.min(b.lower);
            } else {
                batch.push(b);
            }
        }
        batch
    }
}

/// What the search found: the sound level, the smallest V seen at points of the boundary,
/// the boxes examined and whether the level came within the tolerance.
pub(crate) struct Level {
    pub(crate) level: f64,
    pub(crate) seen: Option<f64>,
    pub(crate) examined: usize,
    pub(crate) decided: bool,
}

impl Engine<'_> {
    /// Where the law's tape holds V (or W).
    fn lyapunov_output(&self) -> Option<usize> {
        self.tape
            .signals()
            .iter()
            .position(|&s| s == Signal::Lyapunov)
    }

    /// V at a point (x_1..x_n, u, t, theta_hat), from the law's tape, with an adaptive law's
    /// estimates' part at the truth that makes it least; `None` where it is not finite.
    pub(crate) fn lyapunov_at(&self, point: &[f64]) -> Option<f64> {
        self.lyapunov_at_truth(point, Truth::Least)
    }

    /// V at a point, with an adaptive law's estimates' part at the truth `truth` picks.
    fn lyapunov_at_truth(&self, point: &[f64], truth: Truth) -> Option<f64> {
        let output = self.lyapunov_output()?;
        let mut registers = self.tape.registers();
        self.tape.run(&mut registers, |v| self.value_at(point, v));
        let value = self.tape.output(&registers, output) + self.estimates_part_at(point, truth);
        value.is_finite().then_some(value)
    }

    /// The estimates' part of an adaptive law's V at a point, 1/2 sum (theta_j -
    /// theta_hat_j)^2 / gamma_j, at the truth of the problem's box that makes it least or
    /// most; 0 for a known plant's law.
    fn estimates_part_at(&self, point: &[f64], truth: Truth) -> f64 {
        let Some(adaptive) = &self.problem.adaptive else {
            return 0.0;
        };
        let estimates = &point[self.shape().box_estimate(0)..];
        (estimates.iter().zip(&adaptive.truth).zip(&adaptive.gains))
            .map(|((&theta_hat, theta), gamma)| {
                let (below, above) = (theta.lo - theta_hat, theta_hat - theta.hi);
                let distance = match truth {
                    Truth::Least => below.max(above).max(0.0),
                    Truth::Most => (theta_hat - theta.lo)
                        .abs()
                        .max((theta.hi - theta_hat).abs()),
                };
                0.5 * distance * distance / gamma
            })
            .sum()
    }

    /// The estimates' part's enclosure over a box and every truth in the problem's box,
    /// outward rounded (the point 0 for a known plant's law).
    fn estimates_part_over(&self, region: &Region) -> Enclosure {
        let Some(adaptive) = &self.problem.adaptive else {
            return Enclosure::point(0.0);
        };
        (region
            .estimates()
            .iter()
            .zip(&adaptive.truth)
            .zip(&adaptive.gains))
        .map(|((&theta_hat, &theta), &gamma)| {
            let (term, _) = (theta - theta_hat)
                .square()
                .divide(Enclosure::point(2.0 * gamma));
            term
        })
        .fold(Enclosure::point(0.0), |sum, term| sum + term)
    }

    /// The estimates' part's derivative in theta_hat_j over a box and every truth,
    /// (theta_hat_j - theta_j) / gamma_j.
    fn estimates_part_slope(&self, region: &Region, j: usize) -> Enclosure {
        let Some(adaptive) = &self.problem.adaptive else {
            return Enclosure::point(0.0);
        };
        let difference = region.estimate(j) - adaptive.truth[j];
        difference.divide(Enclosure::point(adaptive.gains[j])).0
    }

    /// The pieces of the boundary of `whole` over its horizon: both ends of every side in
    /// (x, u, theta_hat), and for the barrier law both edges of the band.
    fn boundary(&self, whole: &Region) -> Vec<Piece> {
        let time = self.shape().box_time();
        let mut pieces = Vec::new();
        for side in (0..whole.sides().len()).filter(|&side| side != time) {
            let e = whole.sides()[side];
            for end in [e.lo, e.hi] {
                pieces.push(Piece {
                    region: whole.with_side(side, Enclosure::point(end)),
                    edge: None,
                });
            }
        }
        if self.problem.barrier.is_some() {
            for edge in [Edge::Lower, Edge::Upper] {
                pieces.push(Piece {
                    region: whole.with_side(0, Enclosure::point(whole.state(0).midpoint())),
                    edge: Some(edge),
                });
            }
        }
        pieces
    }

    /// The band's edge over a box's times, with the margin: the x1 it holds.
    fn edge_over(&self, edge: Edge, t: Enclosure) -> Enclosure {
        let Some(barrier) = &self.problem.barrier else {
            return Enclosure::ENTIRE;
        };
        let m = Enclosure::point(barrier.output_margin);
        match edge {
            Edge::Lower => barrier.lower.enclose(t, 0) + m,
            Edge::Upper => barrier.upper.enclose(t, 0) - m,
        }
    }

    /// The box a piece's V is enclosed over: a face's, cut to the band; an edge's, with x1
    /// the edge's over its times within the box's x1. `None` where it holds no admissible
    /// point.
    fn piece_box(&self, piece: &Piece, whole: &Region) -> Option<Region> {
        match piece.edge {
            None => self.admissible(&piece.region),
            Some(edge) => {
                let x1 = self
                    .edge_over(edge, piece.region.time())
                    .intersect(whole.state(0))?;
                self.admissible(&piece.region.with_output(x1))
            }
        }
    }

    /// A point of a piece on a band edge moved onto the edge at its time: x1 = y_lo(t) + m
    /// or y_hi(t) - m; any other point left as it is.
    fn put_on_edge(&self, edge: Option<Edge>, p: &mut [f64]) {
        let (Some(edge), Some(barrier)) = (edge, &self.problem.barrier) else {
            return;
        };
        let t = p[self.shape().box_time()];
        let m = barrier.output_margin;
        p[0] = match edge {
            Edge::Lower => barrier.lower.value(t) + m,
            Edge::Upper => barrier.upper.value(t) - m,
        };
    }

    /// The points of a piece V is evaluated at: its centre and corners (the smallest V of a
    /// face is often at its edge, which no centre reaches), on a band edge with x1 on the
    /// edge at each point's time; only the admissible ones in the box.
    fn piece_points(&self, piece: &Piece, whole: &Region) -> Vec<Vec<f64>> {
        let mut points = piece.region.centre_and_corners(PIECE_CORNERS);
        if piece.edge.is_some() {
            for p in &mut points {
                self.put_on_edge(piece.edge, p);
            }
            points.retain(|p| whole.state(0).contains(p[0]));
        }
        points.retain(|p| self.point_admissible(p));
        points
    }

    /// The side to split a piece along: the one along which V changes most from the centre
    /// to the middles of the two faces across it (the larger change, so a side across
    /// which V curves around a minimum counts too), which is where its enclosure loses most;
    /// the widest relative to the box where V is not finite at those points.
    fn side_of_piece(&self, piece: &Piece, whole: &Region) -> Option<usize> {
        let widest = piece.region.widest(whole)?;
        let at = |p: &[f64]| {
            let mut p = p.to_vec();
            self.put_on_edge(piece.edge, &mut p);
            self.lyapunov_at(&p)
        };
        let centre = piece.region.centre();
        let Some(middle) = at(&centre) else {
            return Some(widest);
        };
        let mut best: Option<(usize, f64)> = None;
        for side in piece.region.splittable(whole) {
            let e = piece.region.sides()[side];
            let mut change = 0.0f64;
            for end in [e.lo, e.hi] {
                let mut p = centre.clone();
                p[side] = end;
                match at(&p) {
                    Some(v) => change = change.max((v - middle).abs()),
                    None => return Some(widest),
                }
            }
            if best.is_none_or(|(_, b)| change > b) {
                best = Some((side, change));
            }
        }
        match best {
            Some((side, change)) if change > 0.0 => Some(side),
            _ => Some(widest),
        }
    }

    /// V's lower bound over a box: the natural form, and where it does not reach `target`,
    /// the centred one (the better of the two), with V's gradient over the box where that
    /// form knows it. -inf where it is not finite. An adaptive law's estimates' part is
    /// enclosed on its own and added, with its slope in the gradient.
    fn lyapunov_lower_bound(
        &self,
        region: &Region,
        output: usize,
        target: f64,
    ) -> (f64, Option<Vec<Enclosure>>) {
        let part = self.estimates_part_over(region);
        let lower = |enclosed: &Enclosed| {
            let v = self.tape.enclosed_output(enclosed, output) + part;
            if v.lo.is_nan() {
                f64::NEG_INFINITY
            } else {
                v.lo
            }
        };
        let natural = lower(&self.tape.enclose(|v| self.leaf(region, v)));
        if natural >= target {
            return (natural, None);
        }
        let (centred, gradient) =
            self.enclose_centred_with_gradient(self.tape, region, Some(output), false);
        let shape = self.shape();
        let gradient = gradient.map(|mut g| {
            for j in 0..region.estimates().len() {
                let side = shape.box_estimate(j);
                g[side] = g[side] + self.estimates_part_slope(region, j);
            }
            g
        });
        (natural.max(lower(&centred)), gradient)
    }

    /// The piece with each side along which V is monotone over it held at the end where V
    /// is least (the monotonicity test of interval minimisation): V's least value over the
    /// piece is its least over that face. Only sides the barrier's band does not depend on
    /// (x1 and t do), so the face's admissible points are the piece's; never on a band edge.
    fn monotone_face(&self, piece: &Piece, gradient: &[Enclosure]) -> Option<Region> {
        if piece.edge.is_some() {
            return None;
        }
        let time = self.shape().box_time();
        let barrier = self.problem.barrier.is_some();
        let mut face = piece.region.clone();
        let mut held = false;
        for (side, g) in gradient.iter().enumerate() {
            let e = face.sides()[side];
            if e.width() == 0.0 || (barrier && (side == 0 || side == time)) {
                continue;
            }
            let end = if g.lo > 0.0 {
                e.lo
            } else if g.hi < 0.0 {
                e.hi
            } else {
                continue;
            };
            face = face.with_side(side, Enclosure::point(end));
            held = true;
        }
        held.then_some(face)
    }

    /// A piece bounded, and V at its points: `None` where it holds no admissible point. A
    /// piece along whose sides V is monotone is replaced by the face where V is least.
    fn bound_piece(
        &self,
        mut piece: Piece,
        whole: &Region,
        output: usize,
        target: f64,
    ) -> Option<(Bounded, Option<f64>)> {
        let region = self.piece_box(&piece, whole)?;
        let (mut lower, gradient) = self.lyapunov_lower_bound(&region, output, target);
        if lower < target
            && let Some(face) = gradient.and_then(|g| self.monotone_face(&piece, &g))
        {
            piece.region = face;
            let region = self.piece_box(&piece, whole)?;
            lower = lower.max(self.lyapunov_lower_bound(&region, output, target).0);
        }
        let value = self
            .piece_points(&piece, whole)
            .iter()
            .filter_map(|p| self.lyapunov_at(p))
            .reduce(f64::min);
        Some((Bounded { lower, piece }, value))
    }

    /// The invariant level of the certified box `whole`: the smallest V over its boundary
    /// and horizon, bounded from below by a best-first branch and bound (the piece of least
    /// lower bound split along its widest side, relative to the box) until the bound is
    /// within [`LEVEL_TOLERANCE`] of the smallest V seen at the pieces' points, or `budget`
    /// boxes are examined.
    pub(crate) fn invariant_level(
        &self,
        whole: &Region,
        budget: usize,
        watch: &Watch<'_>,
    ) -> Result<Option<Level>, CertifyError> {
        let Some(output) = self.lyapunov_output() else {
            return Ok(None);
        };
        let mut search = LevelSearch::default();
        let first: Vec<_> = self
            .boundary(whole)
            .into_par_iter()
            .map(|p| self.bound_piece(p, whole, output, f64::INFINITY))
            .collect();
        search.file(first);
        let decided = loop {
            if watch
                .cancel
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
            {
                return Err(CertifyError::Interrupted);
            }
            let goal = search.target();
            match search.heap.peek() {
                None => break search.seen.is_finite(),
                Some(top) if top.lower >= goal => break true,
                Some(_) if search.examined >= budget => break false,
                Some(_) => {}
            }
            let batch = search.take_below(goal, whole);
            let halves: Vec<_> = batch
                .into_par_iter()
                .flat_map_iter(|b| {
                    let side = self.side_of_piece(&b.piece, whole);
                    let edge = b.piece.edge;
                    side.map(|side| b.piece.region.bisect(side))
                        .into_iter()
                        .flatten()
                        .map(move |region| {
                            self.bound_piece(Piece { region, edge }, whole, output, goal)
                        })
                })
                .collect();
            (watch.examined)(halves.len());
            search.file(halves);
        };
        let least = search.heap.peek().map_or(f64::INFINITY, |b| b.lower);
        let level = least.min(search.stuck).min(search.seen).max(0.0);
        Ok(Some(Level {
            level: if level.is_finite() { level } else { 0.0 },
            seen: search.seen.is_finite().then_some(search.seen),
            examined: search.examined,
            decided: decided && search.stuck >= search.target(),
        }))
    }

    /// Whether a point is in the region (and the barrier's band at its time) with V below
    /// `level`, for an adaptive law at every truth of the problem's box.
    pub(crate) fn in_level_set(&self, point: &[f64], level: f64) -> bool {
        let region = &self.problem.region;
        point.len() == region.sides().len()
            && point
                .iter()
                .zip(region.sides())
                .all(|(&v, e)| e.contains(v))
            && self.point_admissible(point)
            && (self.lyapunov_at_truth(point, Truth::Most)).is_some_and(|v| v < level)
    }

    /// Where each start lies: its V at t = 0 with the scenario's u0, and whether it is in
    /// the invariant set of `level`.
    pub(crate) fn place(&self, starts: &[Start], level: Option<f64>) -> Vec<StartPlacement> {
        let d = self.problem.region.sides().len();
        starts
            .iter()
            .map(|start| {
                let mut point = start.x0.clone();
                point.extend([start.u0, 0.0]);
                if let Some(adaptive) = &self.problem.adaptive {
                    point.extend(&adaptive.initial);
                }
                let v0 = (point.len() == d)
                    .then(|| self.lyapunov_at_truth(&point, Truth::Most))
                    .flatten();
                StartPlacement {
                    name: start.name.clone(),
                    x0: start.x0.clone(),
                    u0: start.u0,
                    v0,
                    inside: level.is_some_and(|level| self.in_level_set(&point, level)),
                }
            })
            .collect()
    }

    /// The invariant of a certified box, or of one the law did not certify (`not_attempted`,
    /// its starts placed against no level).
    pub(crate) fn invariant(
        &self,
        whole: &Region,
        certified: bool,
        budget: usize,
        watch: &Watch<'_>,
    ) -> Result<Invariant, CertifyError> {
        let lyapunov = match self.law {
            LawKind::Tracking => "V",
            LawKind::Constrained => "W",
        };
        let t = [whole.time().lo, whole.time().hi];
        let semantics = if self.problem.sampled {
            "sampled"
        } else {
            "continuous"
        };
        // An adaptive law's V divides by each adaptation gain: with one that is not
        // positive (a sweep's knob may set it so) no level holds, and none is attempted.
        let adapts = (self.adaptation_gains().iter()).all(|&g| g.is_finite() && g > 0.0);
        let found = if certified && adapts {
            self.invariant_level(whole, budget, watch)?
        } else {
            None
        };
        let (status, level, seen, boxes) = match found {
            Some(found) => (
                if found.decided {
                    InvariantStatus::Certified
                } else {
                    InvariantStatus::Undecided
                },
                Some(found.level),
                found.seen,
                found.examined,
            ),
            None => (InvariantStatus::NotAttempted, None, None, 0),
        };
        Ok(Invariant {
            status,
            level,
            lyapunov,
            semantics,
            t,
            boundary_min_seen: seen,
            boxes,
            runs: self.place(&self.problem.starts, level),
        })
    }
}
