//! Reference signals with their derivatives to any order: the jets the laws take.

use crate::real::Real;
use core::f64::consts::FRAC_PI_2;

/// A signal of time with derivatives of every order, computed in the float type `T`.
///
/// [`Constant`], [`Sinusoid`], [`Polynomial`] and [`Sum`] exist in both float types, for
/// controllers in either; [`SmoothStep`] is `f64` only.
pub trait Reference<T: Real = f64> {
    /// The k-th time derivative at t.
    fn derivative(&self, t: T, k: usize) -> T;

    /// Fills `jet` with the value and derivatives 0..jet.len() at t.
    fn fill_jet(&self, t: T, jet: &mut [T]) {
        for (k, slot) in jet.iter_mut().enumerate() {
            *slot = self.derivative(t, k);
        }
    }

    /// The value at t.
    fn value(&self, t: T) -> T {
        self.derivative(t, 0)
    }

    /// This signal plus another.
    fn plus<R: Reference<T>>(self, other: R) -> Sum<Self, R>
    where
        Self: Sized,
    {
        Sum(self, other)
    }
}

/// A constant c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant<T = f64>(pub T);

impl<T: Real> Reference<T> for Constant<T> {
    fn derivative(&self, _t: T, k: usize) -> T {
        if k == 0 { self.0 } else { T::ZERO }
    }
}

/// offset + amplitude sin(frequency t + phase), frequency in rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid<T = f64> {
    pub offset: T,
    pub amplitude: T,
    pub frequency: T,
    pub phase: T,
}

impl Sinusoid {
    /// A cosine is a sinusoid with phase pi/2.
    pub fn cosine(offset: f64, amplitude: f64, frequency: f64) -> Sinusoid {
        Sinusoid {
            offset,
            amplitude,
            frequency,
            phase: FRAC_PI_2,
        }
    }
}

impl<T: Real> Sinusoid<T> {
    /// The k-th derivative from sin and cos of the phase w t + p and the scale A w^k (w
    /// multiplied in k times, as [`Reference::fill_jet`] builds it order by order).
    fn derivative_from(&self, (sin, cos): (T, T), scale: T, k: usize) -> T {
        let wave = scale
            * match k % 4 {
                0 => sin,
                1 => cos,
                2 => -sin,
                _ => -cos,
            };
        if k == 0 { self.offset + wave } else { wave }
    }
}

impl<T: Real> Reference<T> for Sinusoid<T> {
    /// d^k/dt^k A sin(w t + p) = A w^k sin(w t + p + k pi/2): A w^k times sin, cos, -sin or
    /// -cos of w t + p, without the shifted argument's rounding.
    fn derivative(&self, t: T, k: usize) -> T {
        let phase = self.frequency * t + self.phase;
        let wave = if k.is_multiple_of(2) {
            (phase.sin(), T::ZERO)
        } else {
            (T::ZERO, phase.cos())
        };
        let scale = (0..k).fold(self.amplitude, |scale, _| scale * self.frequency);
        self.derivative_from(wave, scale, k)
    }

    /// Every derivative from one sin and cos of the phase: the bits of
    /// [`Reference::derivative`] at each order.
    fn fill_jet(&self, t: T, jet: &mut [T]) {
        let wave = (self.frequency * t + self.phase).sin_cos();
        let mut scale = self.amplitude;
        for (k, slot) in jet.iter_mut().enumerate() {
            *slot = self.derivative_from(wave, scale, k);
            scale *= self.frequency;
        }
    }
}

/// c_0 + c_1 t + … + c_{D-1} t^{D-1}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polynomial<const D: usize, T = f64> {
    pub coefficients: [T; D],
}

impl<const D: usize, T: Real> Reference<T> for Polynomial<D, T> {
    fn derivative(&self, t: T, k: usize) -> T {
        polynomial_derivative(&self.coefficients, t, k)
    }
}

/// The k-th derivative at t of the polynomial with `coefficients` in ascending powers of t.
pub fn polynomial_derivative<T: Real>(coefficients: &[T], t: T, k: usize) -> T {
    // The k-th derivative of c_j t^j is c_j j!/(j-k)! t^(j-k); Horner's rule from the top.
    let mut sum = T::ZERO;
    for j in (k..coefficients.len()).rev() {
        let falling: T = ((j - k + 1)..=j).map(T::from_count).product();
        sum = sum * t + coefficients[j] * falling;
    }
    sum
}

/// A smooth transition from `from` to `to` over [start, start + duration]: constant before
/// and after, and in between `from + (to - from) S_m(tau)`, tau = (t - start) / duration,
/// where S_m is the smoothstep polynomial of degree 2m + 1 whose derivatives 1..m vanish at
/// both ends. The signal is C^m, so a law that needs the reference's derivatives up to order
/// m sees them continuous: the scenario files take m = n + 1 (degree 2n + 3).
///
/// S_m is evaluated in the Bernstein basis and its derivatives through
/// S_m' = c tau^m (1 - tau)^m, c = (2m + 1)!/(m!)^2, by Leibniz's rule: both are sums of terms
/// of one sign or of moderate size, where the monomial form cancels terms of size C(2m, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothStep {
    pub from: f64,
    pub to: f64,
    pub start: f64,
    /// The transition's length, > 0.
    pub duration: f64,
    /// m: the number of derivatives that are continuous at both ends.
    pub smoothness: u32,
}

impl Reference for SmoothStep {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        let tau = (t - self.start) / self.duration;
        let m = self.smoothness as usize;
        if tau <= 0.0 || tau >= 1.0 {
            return match k {
                0 if tau <= 0.0 => self.from,
                0 => self.to,
                _ => 0.0,
            };
        }
        let rise = self.to - self.from;
        if k == 0 {
            // S_m(tau) = sum_{j = m+1}^{2m+1} C(2m+1, j) tau^j (1 - tau)^(2m+1-j).
            let degree = 2 * m + 1;
            let s: f64 = (m + 1..=degree)
                .map(|j| {
                    binomial(degree, j)
                        * libm::pow(tau, j as f64)
                        * libm::pow(1.0 - tau, (degree - j) as f64)
                })
                .sum();
            return self.from + rise * s;
        }
        // d^(k-1)/dtau^(k-1) [tau^m (1 - tau)^m] by Leibniz's rule.
        let order = k - 1;
        if order > 2 * m {
            return 0.0;
        }
        let falling = |from: usize, count: usize| -> f64 {
            (0..count).map(|i| (from - i) as f64).product::<f64>()
        };
        let mut sum = 0.0;
        for j in order.saturating_sub(m)..=order.min(m) {
            let i = order - j;
            let left = falling(m, j) * libm::pow(tau, (m - j) as f64);
            let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
            let right = sign * falling(m, i) * libm::pow(1.0 - tau, (m - i) as f64);
            sum += binomial(order, j) * left * right;
        }
        let c = (2 * m + 1) as f64 * binomial(2 * m, m);
        rise * c * sum / libm::pow(self.duration, k as f64)
    }
}

/// C(n, k) as a float, by the multiplicative formula.
fn binomial(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

/// The sum of two references.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sum<A, B>(pub A, pub B);

impl<T: Real, A: Reference<T>, B: Reference<T>> Reference<T> for Sum<A, B> {
    fn derivative(&self, t: T, k: usize) -> T {
        self.0.derivative(t, k) + self.1.derivative(t, k)
    }
}

impl<T: Real, R: Reference<T> + ?Sized> Reference<T> for &R {
    fn derivative(&self, t: T, k: usize) -> T {
        (**self).derivative(t, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoid_derivatives_match_closed_forms() {
        let s = Sinusoid {
            offset: 0.2,
            amplitude: 0.3,
            frequency: 2.0,
            phase: 0.4,
        };
        let t = 0.7;
        let arg = 2.0 * t + 0.4;
        let expected = [
            0.2 + 0.3 * libm::sin(arg),
            0.6 * libm::cos(arg),
            -1.2 * libm::sin(arg),
            -2.4 * libm::cos(arg),
            4.8 * libm::sin(arg),
        ];
        for (k, want) in expected.iter().enumerate() {
            let got = s.derivative(t, k);
            assert!(
                (got - want).abs() <= 1e-14 * want.abs().max(1.0),
                "k {k}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn polynomial_derivatives_match_closed_forms() {
        // 1 + 2t + 3t^2 + 4t^3
        let p = Polynomial {
            coefficients: [1.0, 2.0, 3.0, 4.0],
        };
        let t = 1.5;
        let expected = [
            1.0 + 2.0 * t + 3.0 * t * t + 4.0 * t * t * t,
            2.0 + 6.0 * t + 12.0 * t * t,
            6.0 + 24.0 * t,
            24.0,
            0.0,
            0.0,
        ];
        for (k, want) in expected.iter().enumerate() {
            assert_eq!(p.derivative(t, k), *want, "k {k}");
        }
    }

    /// The smooth step's derivatives are those of its closed form, checked by central
    /// differences of the derivative below, and those up to m vanish at both ends.
    #[test]
    fn smooth_step_derivatives_are_consistent_and_vanish_at_the_ends() {
        for m in [1u32, 3, 5, 13] {
            let step = SmoothStep {
                from: -0.2,
                to: 0.5,
                start: 1.0,
                duration: 2.0,
                smoothness: m,
            };
            assert_eq!(step.value(0.5), -0.2);
            assert_eq!(step.value(3.5), 0.5);
            assert!((step.value(2.0) - 0.15).abs() < 1e-14, "symmetric midpoint");
            for k in 1..=(m as usize + 1) {
                for t in [1.3, 1.9, 2.6] {
                    let h = 1e-5;
                    let fd =
                        (step.derivative(t + h, k - 1) - step.derivative(t - h, k - 1)) / (2.0 * h);
                    let exact = step.derivative(t, k);
                    let scale = step.derivative(t, k - 1).abs().max(exact.abs()).max(1.0);
                    assert!(
                        (fd - exact).abs() <= 1e-6 * scale,
                        "m {m} k {k} t {t}: {fd} vs {exact}"
                    );
                }
            }
            // Continuity at the ends: derivative k <= m departs from its constant value
            // outside as eps^(m + 1 - k), so shrinking eps tenfold shrinks it that much.
            // The value's departure is below rounding of from and to; it is checked by size.
            assert!((step.value(1.0 + 1e-3) + 0.2).abs() < 1e-6);
            assert!((step.value(3.0 - 1e-3) - 0.5).abs() < 1e-6);
            for k in 1..=(m as usize) {
                let near_start = |eps: f64| step.derivative(1.0 + eps, k);
                let near_end = |eps: f64| step.derivative(3.0 - eps, k);
                let power = 10f64.powi((m as usize + 1 - k) as i32);
                for near in [&near_start as &dyn Fn(f64) -> f64, &near_end] {
                    let (far, close) = (near(1e-3), near(1e-4));
                    assert!(far != 0.0, "m {m} k {k}");
                    let ratio = (far / close).abs();
                    assert!(
                        (ratio / power - 1.0).abs() < 0.1,
                        "m {m} k {k}: ratio {ratio}, want {power}"
                    );
                }
            }
        }
    }

    /// m = 1 is the cubic smoothstep 3 tau^2 - 2 tau^3.
    #[test]
    fn smooth_step_of_order_one_is_the_cubic() {
        let step = SmoothStep {
            from: 0.0,
            to: 1.0,
            start: 0.0,
            duration: 1.0,
            smoothness: 1,
        };
        for tau in [0.1, 0.25, 0.5, 0.8] {
            let want = 3.0 * tau * tau - 2.0 * tau * tau * tau;
            assert!((step.value(tau) - want).abs() < 1e-15);
            let want_rate = 6.0 * tau - 6.0 * tau * tau;
            assert!((step.derivative(tau, 1) - want_rate).abs() < 1e-14);
            assert!((step.derivative(tau, 2) - (6.0 - 12.0 * tau)).abs() < 1e-13);
            assert!((step.derivative(tau, 3) + 12.0).abs() < 1e-12);
            assert_eq!(step.derivative(tau, 4), 0.0);
        }
    }

    #[test]
    fn a_sinusoids_jet_is_its_derivatives_bit_for_bit_and_the_closed_form() {
        let s = Sinusoid {
            offset: 0.2,
            amplitude: 0.3,
            frequency: 1.7,
            phase: 0.4,
        };
        for t in [0.0f64, 0.3, 2.5, 19.999, 1234.5] {
            let mut jet = [0.0f64; 7];
            s.fill_jet(t, &mut jet);
            for (k, value) in jet.iter().enumerate() {
                let alone: f64 = s.derivative(t, k);
                assert_eq!(value.to_bits(), alone.to_bits(), "t = {t}, k = {k}");
                // The printed form, A w^k sin(w t + p + k pi/2): its shifted argument rounds.
                let shifted = 1.7 * t + 0.4 + k as f64 * FRAC_PI_2;
                let closed = 0.3 * 1.7f64.powi(k as i32) * libm::sin(shifted);
                let closed = if k == 0 { 0.2 + closed } else { closed };
                assert!(
                    (value - closed).abs() < 1e-12,
                    "t = {t}, k = {k}: {value} {closed}"
                );
            }
        }
    }

    #[test]
    fn sums_and_constants_add_derivatives() {
        let r = Constant(2.0).plus(Polynomial {
            coefficients: [0.0, 1.0],
        });
        let mut jet = [0.0; 3];
        r.fill_jet(3.0, &mut jet);
        assert_eq!(jet, [5.0, 1.0, 0.0]);
    }
}
