//! Reference signals with their derivatives to any order: the jets the laws take.

use core::f64::consts::FRAC_PI_2;

/// A signal of time with derivatives of every order.
pub trait Reference {
    /// The k-th time derivative at t.
    fn derivative(&self, t: f64, k: usize) -> f64;

    /// Fills `jet` with the value and derivatives 0..jet.len() at t.
    fn fill_jet(&self, t: f64, jet: &mut [f64]) {
        for (k, slot) in jet.iter_mut().enumerate() {
            *slot = self.derivative(t, k);
        }
    }

    /// The value at t.
    fn value(&self, t: f64) -> f64 {
        self.derivative(t, 0)
    }

    /// This signal plus another.
    fn plus<R: Reference>(self, other: R) -> Sum<Self, R>
    where
        Self: Sized,
    {
        Sum(self, other)
    }
}

/// A constant c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant(pub f64);

impl Reference for Constant {
    fn derivative(&self, _t: f64, k: usize) -> f64 {
        if k == 0 { self.0 } else { 0.0 }
    }
}

/// offset + amplitude sin(frequency t + phase), frequency in rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    pub offset: f64,
    pub amplitude: f64,
    pub frequency: f64,
    pub phase: f64,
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

impl Reference for Sinusoid {
    /// d^k/dt^k A sin(w t + p) = A w^k sin(w t + p + k pi/2).
    fn derivative(&self, t: f64, k: usize) -> f64 {
        let shift = (k % 4) as f64 * FRAC_PI_2;
        let wave = self.amplitude
            * libm::pow(self.frequency, k as f64)
            * libm::sin(self.frequency * t + self.phase + shift);
        if k == 0 { self.offset + wave } else { wave }
    }
}

/// c_0 + c_1 t + … + c_{D-1} t^{D-1}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polynomial<const D: usize> {
    pub coefficients: [f64; D],
}

impl<const D: usize> Reference for Polynomial<D> {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        // The k-th derivative of c_j t^j is c_j j!/(j-k)! t^(j-k); Horner's rule from the top.
        let mut sum = 0.0;
        for j in (k..D).rev() {
            let falling: f64 = ((j - k + 1)..=j).map(|m| m as f64).product();
            sum = sum * t + self.coefficients[j] * falling;
        }
        sum
    }
}

/// The sum of two references.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sum<A, B>(pub A, pub B);

impl<A: Reference, B: Reference> Reference for Sum<A, B> {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        self.0.derivative(t, k) + self.1.derivative(t, k)
    }
}

impl<R: Reference + ?Sized> Reference for &R {
    fn derivative(&self, t: f64, k: usize) -> f64 {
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
