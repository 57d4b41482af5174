//! The branch and bound: the operating region bisected in generations, each generation's
//! boxes examined in parallel, then the command's bound tightened and the certificate made.

use crate::engine::{Engine, Verdict};
use crate::region::Region;
use crate::tighten::{Bounded, MAX_TIGHTENING_BOXES};
use crate::{
    BoxCounts, BoxFile, Certificate, CertifyError, Counterexample, Outcome, Problem, Status, Watch,
};
use backstep_design::FloatType;
use backstep_eval::Enclosure;
use backstep_runtime::plot::BoxOutcome;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Certifies the problem's law over its region: bisection in generations, each generation's
/// boxes examined in parallel, until every box is decided, one is refuted, or
/// `max_boxes` boxes have been examined; then the command's bound is tightened over the
/// certified boxes, and for an f32 law its rounding bounded. `watch` hears of the boxes
/// examined, and its flag, when raised, stops the search between generations.
pub fn certify(problem: &Problem<'_>, watch: &Watch<'_>) -> Result<Outcome, CertifyError> {
    let engine = Engine::new(problem).map_err(CertifyError::Internal)?;
    let whole = &problem.region;
    let mut search = Search::new(whole);
    while search.goes_on(problem.max_boxes) {
        if watch.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(CertifyError::Interrupted);
        }
        let examined = search.generation(&engine, whole, problem.max_boxes);
        (watch.examined)(examined);
    }
    let mut uc_seen = None;
    if search.counterexample.is_none() && search.frontier.is_empty() {
        let budget = (problem.max_boxes - search.examined).min(MAX_TIGHTENING_BOXES);
        uc_seen = engine.tighten(
            &mut search.certified,
            budget,
            &engine.command_tightening(whole),
        );
    }
    let uc_bound = search
        .certified
        .iter()
        .map(|(_, bound)| *bound)
        .reduce(Enclosure::hull);
    let uc_bound_attained = engine.command_bound_attained(&search.certified, whole);
    let rounding = (problem.float == FloatType::F32 && search.wholly_certified())
        .then(|| engine.f32_rounding(&search.certified, whole));
    let (mut boxes, mut counts, undecided_volume) = search.finish(whole);
    // A pole between the undecided boxes' sample points, at a float point where the law is
    // not finite, refutes the law there.
    if search.counterexample.is_none()
        && let Some((index, pole)) = engine.pole_among(&boxes)
    {
        boxes[index].1 = BoxOutcome::Refuted;
        counts.undecided -= 1;
        counts.refuted += 1;
        search.counterexample = Some(pole);
    }
    let undecided = engine.undecided_summary(&boxes, whole);
    // The undecided boxes' volume, less a box a pole refuted.
    let undecided_volume = undecided
        .as_ref()
        .map_or(0.0, |u| u.volume)
        .min(undecided_volume);
    let status = Status::of(&counts);
    let invariant = engine.invariant(
        whole,
        status == Status::Certified,
        problem.invariant_boxes,
        watch,
    )?;
    let pair = |e: Enclosure| [e.lo, e.hi];
    let clamp_free = match (problem.xi, uc_bound) {
        (Some(xi), Some(b)) if status == Status::Certified => Some(-xi <= b.lo && b.hi <= xi),
        _ => None,
    };
    let certificate = Certificate {
        law: engine.law.name(),
        status,
        region: BoxFile::of(whole),
        output_margin: problem.barrier.as_ref().map(|b| b.output_margin),
        uc_bound: uc_bound.map(pair),
        uc_seen: uc_seen.filter(|_| status == Status::Certified).map(pair),
        uc_bound_attained,
        xi: problem.xi,
        clamp_free,
        boxes: counts,
        undecided_volume,
        undecided,
        counterexample: search.counterexample,
        f32: rounding,
        invariant,
    };
    Ok(Outcome { certificate, boxes })
}

/// The bisection's state between generations.
struct Search {
    /// The boxes still to examine.
    frontier: Vec<Region>,
    /// The boxes decided without a bound to tighten (no admissible point, refuted, or too
    /// small to split), with their outcome.
    done: Vec<(Region, BoxOutcome)>,
    /// The certified boxes with their enclosures of u_c, for the tightening.
    certified: Vec<Bounded>,
    counterexample: Option<Counterexample>,
    examined: usize,
}

impl Search {
    fn new(whole: &Region) -> Search {
        Search {
            frontier: vec![whole.clone()],
            done: Vec::new(),
            certified: Vec::new(),
            counterexample: None,
            examined: 0,
        }
    }

    /// Whether another generation runs: boxes remain, none is refuted, and the work limit
    /// is not spent.
    fn goes_on(&self, max_boxes: usize) -> bool {
        !self.frontier.is_empty() && self.counterexample.is_none() && self.examined < max_boxes
    }

    /// Examines one generation (as much of the frontier as the work limit leaves), in
    /// parallel, and files each box by its verdict; returns how many it examined.
    fn generation(&mut self, engine: &Engine<'_>, whole: &Region, max_boxes: usize) -> usize {
        let room = max_boxes - self.examined;
        let mut frontier = std::mem::take(&mut self.frontier);
        let mut next = if frontier.len() > room {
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
                    Verdict::Split => engine.side_by_trial(r, whole),
                    _ => None,
                };
                (verdict, side)
            })
            .collect();
        let examined = frontier.len();
        self.examined += examined;
        for (region, (verdict, side)) in frontier.into_iter().zip(verdicts) {
            match verdict {
                Verdict::Certified(Some(bound)) => self.certified.push((region, bound)),
                Verdict::Certified(None) => self.done.push((region, BoxOutcome::Certified)),
                Verdict::Refuted(c) => {
                    self.counterexample.get_or_insert(c);
                    self.done.push((region, BoxOutcome::Refuted));
                }
                Verdict::Split => match side {
                    Some(side) => next.extend(region.bisect(side)),
                    None => self.done.push((region, BoxOutcome::Undecided)),
                },
            }
        }
        self.frontier = next;
        examined
    }

    /// Whether the whole region is certified: nothing refuted, nothing left undecided.
    fn wholly_certified(&self) -> bool {
        self.counterexample.is_none()
            && self.frontier.is_empty()
            && !self.done.iter().any(|(_, o)| *o == BoxOutcome::Undecided)
    }

    /// Every final box with its outcome, the counts, and the undecided fraction of the
    /// region's volume.
    fn finish(&mut self, whole: &Region) -> (Vec<(Region, BoxOutcome)>, BoxCounts, f64) {
        let mut boxes = std::mem::take(&mut self.done);
        boxes.extend(
            self.certified
                .drain(..)
                .map(|(region, _)| (region, BoxOutcome::Certified)),
        );
        boxes.extend(self.frontier.drain(..).map(|r| (r, BoxOutcome::Undecided)));
        let count = |o: BoxOutcome| boxes.iter().filter(|(_, outcome)| *outcome == o).count();
        let counts = BoxCounts {
            certified: count(BoxOutcome::Certified),
            refuted: count(BoxOutcome::Refuted),
            undecided: count(BoxOutcome::Undecided),
        };
        let undecided_volume = boxes
            .iter()
            .filter(|(_, o)| *o == BoxOutcome::Undecided)
            .map(|(r, _)| r.volume_fraction(whole))
            .fold(0.0, |sum, v| sum + v);
        (boxes, counts, undecided_volume)
    }
}
