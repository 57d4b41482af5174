//! Where to split a box that did not decide: along the side whose halves come closest to
//! certifying, or along the side u_c changes most along.

use crate::engine::Engine;
use crate::region::Region;
use backstep_eval::Enclosed;

impl Engine<'_> {
    /// How far a box is from certifying: how many of the plant's gains may vanish and how
    /// many of the law's operations may be undefined in it, then the width of its enclosure
    /// of u_c: the natural form's, or the centred form's where that decides more (measured
    /// on the barrier law's S1-S2 box: half the boxes of the natural form alone, in less
    /// time). A box with no admissible point scores (0, 0).
    pub(crate) fn distance_from_certified(&self, region: &Region) -> (usize, f64) {
        let Some(region) = self.admissible(region) else {
            return (0, 0.0);
        };
        let n = region.order();
        let plant = self.problem.tapes.plant();
        let enclosed = plant.enclose(|v| self.leaf(&region, v));
        let vanishing = (0..n)
            .filter(|&i| plant.enclosed_output(&enclosed, n + i).contains(0.0))
            .count();
        let score = |enclosed: &Enclosed| {
            let u_c = self.tape.enclosed_output(enclosed, self.uc_output);
            let width = if u_c.is_finite() {
                u_c.width()
            } else {
                f64::INFINITY
            };
            (vanishing + enclosed.issues.len(), width)
        };
        let natural = score(&self.tape.enclose(|v| self.leaf(&region, v)));
        if natural.0 == vanishing && natural.1.is_finite() {
            return natural;
        }
        let centred = score(&self.enclose_centred(self.tape, &region));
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
    /// the wider half's enclosure), every side tried, for the enclosure may lose most along
    /// a side the command hardly changes along (the barrier law's margins, through the
    /// reference's dependence on t); where no side does better than another,
    /// [`Engine::side_to_split`].
    pub(crate) fn side_by_trial(&self, region: &Region, whole: &Region) -> Option<usize> {
        let scored: Vec<(usize, (usize, f64))> = region
            .splittable(whole)
            .map(|side| {
                let [left, right] = region.bisect(side);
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
    /// enclosure loses most; the widest relative to the operating region where the command
    /// is not finite at those points. Sides already at the smallest width are not split.
    pub(crate) fn side_to_split(&self, region: &Region, whole: &Region) -> Option<usize> {
        let widest = region.widest(whole)?;
        let centre = region.centre();
        let mut best: Option<(usize, f64)> = None;
        for i in region.splittable(whole) {
            let face = |end: f64| {
                let mut p = centre.clone();
                p[i] = end;
                if self.point_admissible(&p) {
                    self.command_at(&p)
                } else {
                    None
                }
            };
            let side = region.sides()[i];
            let (Some(low), Some(high)) = (face(side.lo), face(side.hi)) else {
                return Some(widest);
            };
            let smear = (high - low).abs();
            if best.is_none_or(|(_, b)| smear > b) {
                best = Some((i, smear));
            }
        }
        let relative = |i: usize| region.relative_width(i, whole);
        match best {
            // The smear leads, unless it would leave another side far wider (relative to the
            // operating region), where the enclosure's loss is not the command's alone.
            Some((side, smear)) if smear > 0.0 && relative(widest) <= 4.0 * relative(side) => {
                Some(side)
            }
            _ => Some(widest),
        }
    }
}
