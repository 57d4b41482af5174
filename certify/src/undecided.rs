//! Where a search left boxes undecided, said: their hull, their volume and the largest
//! |u_c| seen in them; and a pole between their sample points, found by climbing |u_c| (and
//! |g_i|) along each side down to adjacent floats, refutes the law with that point.
//!
//! A law undefined on a set of no volume (1/(x1 - 0.3) in f_2) leaves a sliver of boxes
//! around the set that neither certify (their enclosures hold the pole) nor refute (their
//! centres and corners miss it). Where a float point of the set makes the law non-finite
//! (x1 = 0.3 makes x1 - 0.3 exactly 0), the climb finds it; where none does (tan near
//! pi/2 stays finite in floats), the boxes stay undecided, and the certificate says where.

use crate::engine::{Engine, witness};
use crate::region::Region;
use crate::{BoxFile, Counterexample, UndecidedBoxes};
use backstep_runtime::plot::BoxOutcome;

/// The undecided boxes whose largest |u_c| seen is largest get the climb: the pole is
/// where |u_c| is large.
const CLIMBED_BOXES: usize = 8;

/// Steps of one climb along a side: each keeps the larger two thirds of a bracket, so 200
/// narrow any side of f64 to adjacent floats.
const CLIMB_STEPS: usize = 200;

impl Engine<'_> {
    /// The hull, volume and largest |u_c| seen of the undecided boxes; `None` where none is.
    pub(crate) fn undecided_summary(
        &self,
        boxes: &[(Region, BoxOutcome)],
        whole: &Region,
    ) -> Option<UndecidedBoxes> {
        let undecided: Vec<&Region> = undecided(boxes).map(|(_, r)| r).collect();
        let first = undecided.first()?;
        let hull = undecided.iter().skip(1).fold((*first).clone(), |hull, r| {
            let sides = hull.sides().iter().zip(r.sides()).map(|(a, b)| a.hull(*b));
            sides
                .enumerate()
                .fold(hull.clone(), |h, (side, value)| h.with_side(side, value))
        });
        let volume = undecided.iter().map(|r| r.volume_fraction(whole)).sum();
        let seen = undecided
            .iter()
            .filter_map(|r| self.largest_command_seen(r))
            .reduce(f64::max);
        Some(UndecidedBoxes {
            hull: BoxFile::of(&hull),
            volume,
            uc_abs_max_seen: seen,
        })
    }

    /// A float point of an undecided box where the law is not finite, with the index of its
    /// box: the climb of |u_c| along each side from the box's largest sample.
    pub(crate) fn pole_among(
        &self,
        boxes: &[(Region, BoxOutcome)],
    ) -> Option<(usize, Counterexample)> {
        let mut candidates: Vec<(usize, f64)> = undecided(boxes)
            .filter_map(|(i, r)| Some((i, self.largest_command_seen(r)?)))
            .collect();
        candidates.sort_by(|a, b| b.1.total_cmp(&a.1));
        candidates.iter().take(CLIMBED_BOXES).find_map(|&(i, _)| {
            let region = &boxes[i].0;
            let start = self.largest_sample(region)?;
            (0..region.sides().len()).find_map(|side| {
                let point = self.climb(region, &start, side)?;
                let reason = self.law_error_at(&point)?;
                Some((
                    i,
                    Counterexample {
                        points: vec![witness(&point, self.shape(), None)],
                        signal: "u_c".to_owned(),
                        reason,
                    },
                ))
            })
        })
    }

    /// The largest |u_c| at the box's centre and corners, where it is finite.
    fn largest_command_seen(&self, region: &Region) -> Option<f64> {
        let sample = self.largest_sample(region)?;
        self.command_at(&sample).map(f64::abs)
    }

    /// The admissible sample point of the box with the largest finite |u_c|.
    fn largest_sample(&self, region: &Region) -> Option<Vec<f64>> {
        self.sample_points_up_to(region, 16)
            .into_iter()
            .filter_map(|p| Some((self.command_at(&p)?.abs(), p)))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, p)| p)
    }

    /// A point of the segment through `start` along `side` (within the box) where the law
    /// is not finite, climbing |u_c| by ternary search down to adjacent floats and trying
    /// every float of the last bracket; `None` where the climb finds none.
    fn climb(&self, region: &Region, start: &[f64], side: usize) -> Option<Vec<f64>> {
        let along = |x: f64| {
            let mut p = start.to_vec();
            p[side] = x;
            p
        };
        // Failing by the batch evaluator's own checks, as every counterexample is.
        let failing = |x: f64| {
            let p = along(x);
            (self.point_admissible(&p) && self.law_error_at(&p).is_some()).then_some(p)
        };
        // What grows at a pole: |u_c|, or an input gain (whose pole u_c may divide away).
        let size = |x: f64| {
            let p = along(x);
            let gains = self.input_gains_at(&p).into_iter().map(f64::abs);
            let u_c = self.command_at(&p).map_or(f64::INFINITY, f64::abs);
            gains.fold(
                u_c,
                |a, g| if g.is_nan() { f64::INFINITY } else { a.max(g) },
            )
        };
        let (mut lo, mut hi) = (region.sides()[side].lo, region.sides()[side].hi);
        for _ in 0..CLIMB_STEPS {
            if lo.next_up() >= hi {
                break;
            }
            let third = (hi - lo) / 3.0;
            let (a, b) = (lo + third, hi - third);
            if let Some(p) = failing(a).or_else(|| failing(b)) {
                return Some(p);
            }
            if size(a) < size(b) {
                lo = a;
            } else {
                hi = b;
            }
        }
        let mut x = lo;
        for _ in 0..8 {
            if let Some(p) = failing(x) {
                return Some(p);
            }
            if x >= hi {
                break;
            }
            x = x.next_up();
        }
        None
    }
}

/// The undecided boxes, with their indices.
fn undecided(boxes: &[(Region, BoxOutcome)]) -> impl Iterator<Item = (usize, &Region)> {
    boxes
        .iter()
        .enumerate()
        .filter(|(_, (_, o))| *o == BoxOutcome::Undecided)
        .map(|(i, (r, _))| (i, r))
}
