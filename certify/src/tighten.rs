//! Tightening a bound over the certified boxes: the box whose enclosure reaches furthest
//! past the values seen at points is split, its halves bounded again, until every box is
//! within a tolerance of what was seen or a work limit is spent.

use crate::engine::{Engine, Verdict};
use crate::region::Region;
use crate::{BoundAttainedAt, BoxFile, CommandBoundAttained};
use backstep_design::LawKind;
use backstep_eval::Enclosure;
use std::collections::BinaryHeap;

/// The most corners of a box at which a tightening evaluates what it bounds.
const TIGHTENING_CORNERS: usize = 16;

/// The most boxes a tightening (of the command's bound, of the f32 rounding bound) keeps
/// as halves; splitting by trial examines more to choose each split.
pub(crate) const MAX_TIGHTENING_BOXES: usize = 20_000;

/// The share of a box's excess a split by trial must leave in its worse half to count as
/// progress; a split that leaves more has stalled, and the widest side is split instead.
/// Measured on a pendulum's barrier box (cli/tests/certify.rs,
/// `a_loose_command_bound_names_the_box_that_attains_it`): without the rule the bound was 13.2
/// times the largest |u_c| seen, slivers cut off the two sides the worse half's excess does
/// not depend on; with it, at 0.999, 0.99, 0.95 and 0.9, 4.5, 4.7, 1.13 and 1.05 times.
const STALL: f64 = 0.9;

/// A box with the enclosure a tightening holds of it.
pub(crate) type Bounded = (Region, Enclosure);

/// A half of a split box, with its enclosure: `None` where the half does not certify,
/// `Some(None)` where it has no admissible point.
type Half = (Region, Option<Option<Enclosure>>);

/// A tightening's enclosure of a box.
type Bound<'a> = Box<dyn Fn(&Region) -> Option<Option<Enclosure>> + 'a>;

/// The values a tightening sees at a box's points (`None` where none is admissible).
type Seen<'a> = Box<dyn Fn(&Region) -> Option<Enclosure> + 'a>;

/// What a tightening bounds over boxes: a box's enclosure (`None` where the box does not
/// certify, `Some(None)` where it has no admissible point), how a box is split, the values
/// at a box's points, which the true range holds, and the excess it leaves, relative to
/// the largest magnitude seen.
pub(crate) struct Tightening<'a> {
    bound: Bound<'a>,
    split: Split,
    seen: Seen<'a>,
    tolerance: f64,
    /// The operating region, which sides are measured against.
    whole: &'a Region,
}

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

impl Engine<'_> {
    /// The command's tightening: each half's enclosure of u_c by [`Engine::examine`], and
    /// the command at a box's centre and corners as the values seen. The tracking law's box
    /// is split where the command changes most ([`Engine::side_to_split`]: its bound runs
    /// past the values seen where the command is steep, as 1/h(u) near u's limits); the
    /// barrier law's by trial, for its enclosure loses most through the dependency of its
    /// margins on y_d(t), along a side the command hardly changes along (measured on the
    /// barrier box around the paper's runs S1-S2: the bound 29 times the largest |u_c| seen
    /// by the smear, 1.5 times by trial; on the tracking box the trial stays 1.3 times off
    /// where the smear reaches 1.02).
    pub(crate) fn command_tightening<'a>(&'a self, whole: &'a Region) -> Tightening<'a> {
        Tightening {
            bound: Box::new(|r: &Region| match self.examine(r) {
                Verdict::Certified(bound) => Some(bound),
                _ => None,
            }),
            split: match self.law {
                LawKind::Tracking => Split::Smear,
                LawKind::Constrained => Split::Trial,
            },
            seen: Box::new(|r: &Region| {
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
    pub(crate) fn rounding_tightening<'a>(
        &'a self,
        whole: &'a Region,
        tolerance: f64,
    ) -> Tightening<'a> {
        Tightening {
            bound: Box::new(|r: &Region| {
                Some(
                    self.rounding_over(r)
                        .map(|(bound, _)| Enclosure { lo: 0.0, hi: bound }),
                )
            }),
            split: Split::Trial,
            seen: Box::new(|r: &Region| {
                self.seen_at_points(r, |p| {
                    self.rounding_at(p)
                        .map(|bound| Enclosure { lo: 0.0, hi: bound })
                })
            }),
            tolerance,
            whole,
        }
    }

    /// The hull of `value` at a box's centre and corners (the admissible ones; `None` where
    /// none is, or `value` is `None` at every one): values a tightening has seen.
    fn seen_at_points(
        &self,
        region: &Region,
        value: impl Fn(&[f64]) -> Option<Enclosure>,
    ) -> Option<Enclosure> {
        let region = self.admissible(region)?;
        self.sample_points_up_to(&region, TIGHTENING_CORNERS)
            .iter()
            .filter_map(|p| value(p))
            .reduce(Enclosure::hull)
    }

    /// A box's halves with their enclosures, split by `how`'s rule; `None` where no side
    /// can be split. By trial, every side is tried and the one kept whose worse half's excess
    /// past `seen` is least, then whose halves' excess sums least; where even that split
    /// leaves the worse half [`STALL`] of the box's excess, the loss is spread over sides no
    /// one split reaches (the barrier's margins depend on y_d(t) and y together), and the
    /// side widest relative to the region is split instead: the sum alone cut slivers off
    /// sides the bound hardly depends on, forever. `parent` is the box's own excess.
    fn split_for(
        &self,
        region: &Region,
        (seen, parent): (Enclosure, f64),
        how: &Tightening<'_>,
    ) -> Option<[Half; 2]> {
        let halves = |side: usize| {
            region.bisect(side).map(|half| {
                let bound = (how.bound)(&half);
                (half, bound)
            })
        };
        match how.split {
            Split::Smear => Some(halves(self.side_to_split(region, how.whole)?)),
            Split::Trial => {
                let (worst, best) = region
                    .splittable(how.whole)
                    .map(|side| {
                        let halves = halves(side);
                        let [a, b] = halves.each_ref().map(|(_, bound)| match bound {
                            Some(Some(b)) => excess_past(*b, seen),
                            Some(None) => 0.0,
                            None => f64::INFINITY,
                        });
                        ((a.max(b), a + b), halves)
                    })
                    .min_by(|a, b| a.0.0.total_cmp(&b.0.0).then(a.0.1.total_cmp(&b.0.1)))
                    .map(|((worst, _), halves)| (worst, halves))?;
                // Where no one split lowers the worse half's excess, the loss is spread over
                // several sides (a dependency through y_d(t)): the widest side is split.
                if worst < STALL * parent {
                    Some(best)
                } else {
                    Some(halves(region.widest(how.whole)?))
                }
            }
        }
    }

    /// Tightens the hull of the boxes' enclosures: the box whose enclosure reaches furthest
    /// past the values seen at the boxes' centres and corners is split, its halves bounded
    /// again (a part of a certified box certifies: interval evaluation is
    /// inclusion-monotone), until every box's excess is within `tolerance` of the largest
    /// magnitude seen, or `budget` boxes are examined. Returns the range of the values
    /// seen, which the true range contains.
    pub(crate) fn tighten(
        &self,
        boxes: &mut Vec<Bounded>,
        budget: usize,
        how: &Tightening<'_>,
    ) -> Option<Enclosure> {
        let mut seen = boxes
            .iter()
            .filter_map(|(region, _)| (how.seen)(region))
            .reduce(Enclosure::hull)?;
        // The boxes by their excess, largest first; a key goes stale (too large) as `seen`
        // grows, and is renewed when it comes to the top.
        let mut slots: Vec<Option<Bounded>> = boxes.drain(..).map(Some).collect();
        let key = |x: f64| x.to_bits(); // non-negative floats order as their bits
        let mut heap: BinaryHeap<(u64, usize)> = slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.as_ref().map(|(_, b)| (key(excess_past(*b, seen)), i)))
            .collect();
        let mut examined = 0;
        while let Some((stale, index)) = heap.pop() {
            let Some((region, bound)) = slots[index].clone() else {
                continue;
            };
            let now = excess_past(bound, seen);
            if key(now) < stale {
                heap.push((key(now), index));
                continue;
            }
            if now <= how.tolerance * seen.magnitude() || examined + 2 > budget {
                break;
            }
            let Some(halves) = self.split_for(&region, (seen, now), how) else {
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
                    heap.push((key(excess_past(bound, seen)), slots.len()));
                    slots.push(Some((region, bound)));
                }
            }
        }
        boxes.extend(slots.into_iter().flatten());
        Some(seen)
    }

    /// Where the hull of the certified boxes' enclosures of u_c reaches each of its ends:
    /// the box whose enclosure attains the lower end and the one attaining the upper, each
    /// with the command seen at its points ([`Engine::command_tightening`]'s values seen),
    /// so a user sees where a loose bound is loose.
    pub(crate) fn command_bound_attained(
        &self,
        boxes: &[Bounded],
        whole: &Region,
    ) -> Option<CommandBoundAttained> {
        let how = self.command_tightening(whole);
        let at = |pick: fn(&Enclosure) -> f64, better: fn(f64, f64) -> bool| {
            let (region, bound) = boxes
                .iter()
                .reduce(|a, b| if better(pick(&b.1), pick(&a.1)) { b } else { a })?;
            Some(BoundAttainedAt {
                region: BoxFile::of(region),
                bound: pick(bound),
                seen: (how.seen)(region).map(|e| [e.lo, e.hi]),
            })
        };
        Some(CommandBoundAttained {
            lower: at(|e| e.lo, |a, b| a < b)?,
            upper: at(|e| e.hi, |a, b| a > b)?,
        })
    }
}
