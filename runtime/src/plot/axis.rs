//! A value axis that is linear, or symmetric-logarithmic where the values span decades.
//!
//! A command clamped at ±xi = 1000 for a few samples, on a linear axis, flattens every other
//! sample (of size 1, say) to a line at zero. On a symmetric-log axis the value v is drawn
//! at sign(v) log10(1 + |v|/c): linear within the threshold c, logarithmic beyond it, and
//! defined at zero and for both signs, which a plain log axis is not.

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use std::ops::Range;

/// How far apart the largest magnitude and the typical one (the median) must be before an
/// axis that may be logarithmic is: two decades.
pub const DECADES_FOR_LOG: f64 = 100.0;

/// A value axis over [lo, hi], drawn linearly or on a symmetric-log scale.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueAxis {
    lo: f64,
    hi: f64,
    /// The symmetric-log scale's linear threshold c (a power of ten); `None` for linear.
    threshold: Option<f64>,
}

impl ValueAxis {
    /// A linear axis over the finite values, padded by 5% (or [-1, 1] when there are none).
    pub fn linear(values: impl Iterator<Item = f64>) -> ValueAxis {
        let (lo, hi) = finite_range(values);
        let pad = ((hi - lo) * 0.05).max(1e-9);
        if !lo.is_finite() {
            return ValueAxis {
                lo: -1.0,
                hi: 1.0,
                threshold: None,
            };
        }
        ValueAxis {
            lo: lo - pad,
            hi: hi + pad,
            threshold: None,
        }
    }

    /// A symmetric-log axis when the finite values' largest magnitude is at least
    /// [`DECADES_FOR_LOG`] times their median magnitude, with the threshold the power of
    /// ten at or below that median; a linear one otherwise.
    pub fn auto(values: impl Iterator<Item = f64> + Clone) -> ValueAxis {
        let mut magnitudes: Vec<f64> = values
            .clone()
            .filter(|v| v.is_finite() && *v != 0.0)
            .map(f64::abs)
            .collect();
        if magnitudes.is_empty() {
            return ValueAxis::linear(values);
        }
        magnitudes.sort_by(f64::total_cmp);
        let median = magnitudes[magnitudes.len() / 2];
        let largest = magnitudes[magnitudes.len() - 1];
        if largest < DECADES_FOR_LOG * median {
            return ValueAxis::linear(values);
        }
        let threshold = 10f64.powf(median.log10().floor());
        let (lo, hi) = finite_range(values);
        let axis = ValueAxis {
            lo,
            hi,
            threshold: Some(threshold),
        };
        // Padded by 5% of the drawn range, as a linear axis is.
        let (a, b) = (axis.drawn_at(lo), axis.drawn_at(hi));
        let pad = ((b - a) * 0.05).max(1e-9);
        ValueAxis {
            lo: axis.value_drawn_at(a - pad),
            hi: axis.value_drawn_at(b + pad),
            ..axis
        }
    }

    /// Whether the axis is symmetric-logarithmic.
    pub fn is_log(&self) -> bool {
        self.threshold.is_some()
    }

    /// Where a value is drawn, in the axis's own linear coordinate.
    fn drawn_at(&self, v: f64) -> f64 {
        match self.threshold {
            None => v,
            Some(c) => v.signum() * (v.abs() / c).ln_1p() / std::f64::consts::LN_10,
        }
    }

    /// The value drawn at a coordinate: the inverse of `drawn_at`.
    fn value_drawn_at(&self, s: f64) -> f64 {
        match self.threshold {
            None => s,
            Some(c) => s.signum() * c * (s.abs() * std::f64::consts::LN_10).exp_m1(),
        }
    }

    /// A tick label: up to three decimals, trailing zeros cut, and ticks that are zero up
    /// to rounding printed as 0, not -0.0; on a log axis, decades past 10^4 as 1e5.
    pub fn label(&self, v: f64) -> String {
        let tiny = 1e-9 * (self.hi - self.lo).abs().max(f64::MIN_POSITIVE);
        let v = if v.abs() < tiny { 0.0 } else { v };
        if self.is_log() && (v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3)) {
            return format!("{v:e}");
        }
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_owned()
    }

    /// The symmetric-log axis's ticks: zero and ±c 10^k (k >= 1) inside the range, every other
    /// decade (or fewer) when there are more than `most`.
    fn log_ticks(&self, threshold: f64, most: usize) -> Vec<f64> {
        let largest = self.lo.abs().max(self.hi.abs());
        let decades = (largest / threshold).log10().floor().clamp(0.0, 300.0) as i32;
        let mut ticks = vec![0.0];
        // From c 10^1: the ticks at 0 and ±c lie too close to be read apart.
        for k in 1..=decades {
            let magnitude = threshold * 10f64.powi(k);
            ticks.extend([-magnitude, magnitude]);
        }
        ticks.retain(|v| (self.lo..=self.hi).contains(v));
        ticks.sort_by(f64::total_cmp);
        let mut stride = 1;
        while ticks.len().div_ceil(stride) > most.max(2) {
            stride += 1;
        }
        if stride == 1 {
            return ticks;
        }
        // Keep zero and every stride-th decade on each side, counted out from zero.
        ticks
            .into_iter()
            .filter(|&v| {
                v == 0.0 || {
                    let k = (v.abs() / threshold).log10().round() as usize;
                    k.is_multiple_of(stride)
                }
            })
            .collect()
    }
}

/// The least and greatest finite values, (inf, -inf) when there are none.
fn finite_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

impl Ranged for ValueAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.drawn_at(self.lo), self.drawn_at(self.hi));
        let fraction = (self.drawn_at(*value) - a) / (b - a);
        let pixels = f64::from(limit.1 - limit.0);
        // As plotters' linear axis rounds, so a linear ValueAxis draws what it drew.
        limit.0 + (fraction * pixels + 1e-3).floor() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        match self.threshold {
            None => plotters::coord::types::RangedCoordf64::from(self.lo..self.hi).key_points(hint),
            Some(c) => self.log_ticks(c, hint.max_num_points()),
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for ValueAxis {
    fn format_ext(&self, value: &f64) -> String {
        self.label(*value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_within_two_decades_keep_a_linear_axis() {
        let axis = ValueAxis::auto([0.5, -1.0, 2.0, 40.0].into_iter());
        assert!(!axis.is_log());
        assert_eq!(axis, ValueAxis::linear([0.5, -1.0, 2.0, 40.0].into_iter()));
    }

    #[test]
    fn a_clamped_command_gets_a_symmetric_log_axis_whose_ticks_are_decades() {
        // Most samples near 1, a few clamped at +-1000.
        let mut values = vec![0.8, -1.2, 1.5, 0.9, -0.7, 1.1, 0.6];
        values.extend([1000.0, -1000.0]);
        let axis = ValueAxis::auto(values.iter().copied());
        assert!(axis.is_log());
        let ticks = axis.key_points(12usize);
        for v in [-1000.0, -100.0, -10.0, 0.0, 10.0, 100.0, 1000.0] {
            assert!(ticks.contains(&v), "{v} in {ticks:?}");
        }
        // The drawn coordinate is odd, monotone, and inverts.
        for v in [-1000.0, -3.0, -0.01, 0.0, 0.2, 7.0, 999.0] {
            let s = axis.drawn_at(v);
            assert!((axis.value_drawn_at(s) - v).abs() <= 1e-12 * v.abs().max(1.0));
            assert_eq!(axis.drawn_at(-v), -s);
        }
        // A sample at 1 and one at 10 lie a visible part of the panel apart, which on a
        // linear axis to 1000 they do not (under 1% of it).
        let (at1, at10) = (axis.map(&1.0, (0, 1000)), axis.map(&10.0, (0, 1000)));
        assert!(at10 - at1 > 100, "{at1} {at10}");
    }

    #[test]
    fn labels_are_short() {
        let axis = ValueAxis::auto([1.0, 1.0, 1.0, 1e6].into_iter());
        assert_eq!(axis.label(1000.0), "1000");
        assert_eq!(axis.label(-1e6), "-1e6");
        assert_eq!(axis.label(0.0), "0");
        assert_eq!(axis.label(-0.0), "0");
    }
}
