//! The operating region: a box in (x_1..x_n, u, t) and an adaptive law's estimates, and the
//! boxes a search cuts it into.

use backstep_design::Shape;
use backstep_eval::Enclosure;

/// A box in (x_1..x_n, u, t, theta_hat_1..theta_hat_p): one interval per state, the
/// input's and the time's, then, for an adaptive law, one per estimate (p = 0 otherwise).
///
/// Invariant: `sides.len() == shape.box_sides()`, every side with `lo <= hi` (an
/// enclosure's own invariant), the states first, then u, then t, then the estimates, each
/// where [`Shape`]'s `box_*` puts it: every offset is read through the shape, never counted.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    sides: Vec<Enclosure>,
    shape: Shape,
}

/// A box narrower than this, relative to the operating region, in every side, is not split.
const SMALLEST_RELATIVE_WIDTH: f64 = 1e-12;

impl Region {
    /// The box of `states` (x_1..x_n), `input` and `time`.
    pub fn new(states: Vec<Enclosure>, input: Enclosure, time: Enclosure) -> Region {
        let shape = Shape::single_input(states.len(), 0);
        let mut sides = states;
        sides.extend([input, time]);
        debug_assert_eq!(sides.len(), shape.box_sides());
        Region { sides, shape }
    }

    /// The box with an adaptive law's estimates' intervals, theta_hat_1 first, as more sides.
    pub fn with_estimates(mut self, estimates: Vec<Enclosure>) -> Region {
        self.sides.truncate(self.shape.box_estimate(0));
        self.shape = self.shape.with_unknowns(estimates.len());
        self.sides.extend(estimates);
        debug_assert_eq!(self.sides.len(), self.shape.box_sides());
        self
    }

    /// A point of this box's space (x_1..x_n, u, t, theta_hat) as a degenerate box.
    pub(crate) fn at_point(&self, point: &[f64]) -> Region {
        debug_assert_eq!(
            point.len(),
            self.sides.len(),
            "a point has every coordinate"
        );
        Region {
            sides: point.iter().map(|&v| Enclosure::point(v)).collect(),
            shape: self.shape,
        }
    }

    /// The plant's sizes, which place every side.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The plant's order n.
    pub fn order(&self) -> usize {
        self.shape.order()
    }

    /// theta_hat_{j+1}'s interval.
    pub fn estimate(&self, j: usize) -> Enclosure {
        self.sides[self.shape.box_estimate(j)]
    }

    /// The estimates' intervals (none for a known plant's law).
    pub fn estimates(&self) -> &[Enclosure] {
        &self.sides[self.shape.box_estimate(0)..]
    }

    /// x_{i+1}'s interval.
    pub fn state(&self, i: usize) -> Enclosure {
        self.sides[i]
    }

    /// The states' intervals, x_1 first.
    pub fn states(&self) -> &[Enclosure] {
        &self.sides[..self.shape.states()]
    }

    /// Input u_{j+1}'s interval.
    pub fn input(&self, j: usize) -> Enclosure {
        self.sides[self.shape.box_input(j)]
    }

    /// t's interval.
    pub fn time(&self) -> Enclosure {
        self.sides[self.shape.box_time()]
    }

    /// Every side, in the order x_1..x_n, u, t, theta_hat: what splitting and sampling index.
    pub fn sides(&self) -> &[Enclosure] {
        &self.sides
    }

    /// The box with the output's side replaced.
    pub(crate) fn with_output(&self, output: Enclosure) -> Region {
        self.with_side(0, output)
    }

    /// The box with one side replaced.
    pub(crate) fn with_side(&self, side: usize, value: Enclosure) -> Region {
        let mut region = self.clone();
        region.sides[side] = value;
        region
    }

    /// The box cut where u changes sign: [lo, 0] and [0, hi] where u's side holds both
    /// signs, the second `true`: it stands for (0, hi], where u > 0 (the tape enclosed
    /// assuming so, `Tape::enclose_assuming`). The law's h(u) takes one branch for u > 0
    /// and the other for u <= 0, and a `Select` whose condition is undecided is the hull of
    /// its branches, which loses the factor between them (u_c's b^gamma, b = u_max or
    /// u_min, in its numerator and denominator alike); in each part the branch is decided,
    /// and the parts cover the box. Elsewhere, the box itself.
    pub(crate) fn input_sign_parts(&self) -> Vec<(Region, bool)> {
        let u = self.input(0);
        if !(u.lo <= 0.0 && u.hi > 0.0) {
            return vec![(self.clone(), false)];
        }
        let side = self.shape.box_input(0);
        let upper = (self.with_side(side, Enclosure { lo: 0.0, hi: u.hi }), true);
        if u.lo == 0.0 {
            // The point u = 0 is the lower branch's.
            return vec![(self.with_side(side, Enclosure::point(0.0)), false), upper];
        }
        vec![
            (self.with_side(side, Enclosure { lo: u.lo, hi: 0.0 }), false),
            upper,
        ]
    }

    /// The centre.
    pub(crate) fn centre(&self) -> Vec<f64> {
        self.sides.iter().map(|e| e.midpoint()).collect()
    }

    /// The box's two halves along `side`.
    pub(crate) fn bisect(&self, side: usize) -> [Region; 2] {
        let (mut left, mut right) = (self.clone(), self.clone());
        let middle = self.sides[side].midpoint();
        left.sides[side].hi = middle;
        right.sides[side].lo = middle;
        [left, right]
    }

    /// Side `side`'s width relative to the same side of `whole`.
    pub(crate) fn relative_width(&self, side: usize, whole: &Region) -> f64 {
        self.sides[side].width() / whole.sides[side].width()
    }

    /// The sides that may still be split: of positive width in `whole` and wider than the
    /// smallest relative width.
    pub(crate) fn splittable<'a>(&'a self, whole: &'a Region) -> impl Iterator<Item = usize> + 'a {
        (0..self.sides.len()).filter(|&i| {
            whole.sides[i].width() > 0.0 && self.relative_width(i, whole) > SMALLEST_RELATIVE_WIDTH
        })
    }

    /// The side that is widest relative to `whole`.
    pub(crate) fn widest(&self, whole: &Region) -> Option<usize> {
        self.splittable(whole).max_by(|&a, &b| {
            self.relative_width(a, whole)
                .total_cmp(&self.relative_width(b, whole))
        })
    }

    /// The fraction of `whole`'s volume the box holds (its degenerate sides count 1).
    pub(crate) fn volume_fraction(&self, whole: &Region) -> f64 {
        (0..self.sides.len())
            .filter(|&i| whole.sides[i].width() > 0.0)
            .map(|i| self.relative_width(i, whole))
            .product()
    }

    /// The centre and at most `most` corners (every corner when there are that few; else a
    /// fixed spread of them, the bits of a multiplicative sequence).
    pub(crate) fn centre_and_corners(&self, most: usize) -> Vec<Vec<f64>> {
        let d = self.sides.len();
        let mut points = vec![self.centre()];
        let corners: Vec<u64> = if d < 63 && (1u64 << d) as usize <= most {
            (0..(1u64 << d)).collect()
        } else {
            (0..most as u64)
                .map(|i| i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
                .collect()
        };
        for mask in corners {
            let corner = self.sides.iter().enumerate().map(|(i, e)| {
                if (mask >> (i % 64)) & 1 == 1 {
                    e.hi
                } else {
                    e.lo
                }
            });
            points.push(corner.collect());
        }
        points
    }
}
