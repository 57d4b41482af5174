//! Signals of time over an interval of time: the reference's and the bounds' jets enclosed,
//! for the runtime's reference kinds.

use backstep_eval::Enclosure;
use backstep_runtime::{Constant, Reference, Sinusoid, SmoothStep};

/// A signal of time with every derivative, at a point and over an interval: what the
/// reference and the output bounds of a certified law are.
pub trait TimeSignal: Reference + Sync {
    /// An enclosure of the k-th derivative over the times in `t`.
    fn enclose(&self, t: Enclosure, k: usize) -> Enclosure;
}

impl TimeSignal for Constant {
    fn enclose(&self, _: Enclosure, k: usize) -> Enclosure {
        Enclosure::point(if k == 0 { self.0 } else { 0.0 })
    }
}

impl TimeSignal for Sinusoid {
    fn enclose(&self, t: Enclosure, k: usize) -> Enclosure {
        // A w^k sin(w t + p + k pi/2), as the runtime computes it, each factor enclosed.
        let scale = self.amplitude * backstep_runtime::math::powf(self.frequency, k as f64);
        let scale = widen(Enclosure::point(scale), 1e-12);
        let shift = (k % 4) as f64 * core::f64::consts::FRAC_PI_2;
        let argument = Enclosure::point(self.frequency) * t
            + Enclosure::point(self.phase)
            + Enclosure::point(shift);
        let wave = scale * argument.sin();
        if k == 0 {
            wave + Enclosure::point(self.offset)
        } else {
            wave
        }
    }
}

impl TimeSignal for SmoothStep {
    fn enclose(&self, t: Enclosure, k: usize) -> Enclosure {
        let end = self.start + self.duration;
        if t.hi <= self.start || t.lo >= end {
            let value = if t.hi <= self.start {
                self.from
            } else {
                self.to
            };
            return Enclosure::point(if k == 0 { value } else { 0.0 });
        }
        if k == 0 {
            // S_m is monotone from 0 to 1, so the value lies between the two levels.
            return Enclosure::point(self.from).hull(Enclosure::point(self.to));
        }
        let bound = smooth_step_rate_bound(self, k) * (1.0 + 1e-9);
        Enclosure::new(-bound, bound)
    }
}

/// |d^k/dt^k| of a smooth step on its transition: at most |rise| c sum_j C(k-1, j)
/// m!/(m-j)! m!/(m-i)! / duration^k, each power of tau and 1 - tau at most 1 there.
fn smooth_step_rate_bound(s: &SmoothStep, k: usize) -> f64 {
    let m = s.smoothness as usize;
    let order = k - 1;
    if order > 2 * m {
        return 0.0;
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
    (s.to - s.from).abs() * c * sum / s.duration.powi(k as i32)
}

/// The enclosure widened by a relative amount on each side: for a value computed in a few
/// floating-point operations, far more than their rounding.
fn widen(x: Enclosure, relative: f64) -> Enclosure {
    let pad = relative * x.lo.abs().max(x.hi.abs());
    Enclosure::new(x.lo - pad, x.hi + pad)
}

/// The k-th derivative of a polynomial (coefficients in ascending powers of t) over `t` by
/// interval Horner, as the runtime's `polynomial_derivative` computes it at a point.
pub fn enclose_polynomial(coefficients: &[f64], t: Enclosure, k: usize) -> Enclosure {
    let mut sum = Enclosure::point(0.0);
    for j in (k..coefficients.len()).rev() {
        let falling: f64 = ((j - k + 1)..=j).map(|v| v as f64).product();
        let term = widen(Enclosure::point(coefficients[j] * falling), 1e-15);
        sum = sum * t + term;
    }
    sum
}
