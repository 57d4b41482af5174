//! The f32 law's rounding over the certified boxes: the running error analysis of the law's
//! tape in interval form, tightened where it runs far past the bound at points.

use crate::RoundingBound;
use crate::engine::Engine;
use crate::region::Region;
use crate::tighten::{Bounded, MAX_TIGHTENING_BOXES};
use backstep_eval::Enclosure;
use rayon::prelude::*;

/// f32's unit roundoff.
const F32_UNIT_ROUNDOFF: f64 = f32::EPSILON as f64 / 2.0;

/// How far past the largest running error bound at the boxes' points the certified f32
/// rounding bound may stay before the tightening stops splitting, relative to it.
const ROUNDING_TOLERANCE: f64 = 0.25;

impl Engine<'_> {
    /// The f32 law's rounding over the certified boxes: its tape over each, split further
    /// where the bound runs far past the bound at the boxes' points (the interval form
    /// multiplies the enclosures' magnitudes, so it overestimates where they are wide), the
    /// largest bound on u_c's error, and whether every value stays in f32's range.
    pub(crate) fn f32_rounding(&self, certified: &[Bounded], whole: &Region) -> RoundingBound {
        let mut boxes: Vec<Bounded> = certified
            .par_iter()
            .filter_map(|(region, _)| {
                let (bound, _) = self.rounding_over(region)?;
                Some((region.clone(), Enclosure { lo: 0.0, hi: bound }))
            })
            .collect();
        self.tighten(
            &mut boxes,
            MAX_TIGHTENING_BOXES,
            &self.rounding_tightening(whole, ROUNDING_TOLERANCE),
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
    pub(crate) fn rounding_over(&self, region: &Region) -> Option<(f64, bool)> {
        let region = self.admissible(region)?;
        let enclosed = self.tape.enclose(|v| self.leaf(&region, v));
        let bounds = self.tape.rounding_bounds_over(&enclosed, F32_UNIT_ROUNDOFF);
        let in_range = enclosed.issues.is_empty() && enclosed.within(f64::from(f32::MAX));
        Some((self.tape.output_of(&bounds, self.uc_output), in_range))
    }

    /// The running error bound of u_c's f32 rounding at a point of the box (`None` where the
    /// law is not finite there).
    pub(crate) fn rounding_at(&self, p: &[f64]) -> Option<f64> {
        let mut registers = self.tape.registers();
        self.tape.run(&mut registers, |v| self.value_at(p, v));
        let bounds = self.tape.rounding_bounds(&registers, F32_UNIT_ROUNDOFF);
        let bound = self.tape.output_of(&bounds, self.uc_output);
        bound.is_finite().then_some(bound)
    }
}
