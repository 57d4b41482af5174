//! Float math for generated code, through libm so that it is the same with and without `std`.

/// `x^k` for an integer k, by repeated squaring, as `f64::powi` does.
#[inline]
pub fn powi(x: f64, k: i32) -> f64 {
    repeated_squaring(x, k)
}

/// `x^k` by repeated squaring, in either float type: the multiplications `powi` performs,
/// in its order (the run-time tape expands `powi` into the same ones).
#[inline]
fn repeated_squaring<T: crate::real::Real>(x: T, k: i32) -> T {
    let mut base = if k < 0 { T::ONE / x } else { x };
    let mut exponent = k.unsigned_abs();
    let mut result = T::ONE;
    while exponent > 0 {
        if exponent & 1 == 1 {
            result *= base;
        }
        exponent >>= 1;
        if exponent > 0 {
            base *= base;
        }
    }
    result
}

#[inline]
pub fn powf(x: f64, p: f64) -> f64 {
    libm::pow(x, p)
}

#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// (sin x, cos x) from one call: libm's `sincos`, whose results are the bits of `sin` and
/// `cos` (tested), for about 70% of the two calls' time.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// tanh by Cephes' method: a rational function of x^2 below |x| = 0.625, and
/// 1 - 2 / (e^(2|x|) + 1) above, where there is no cancellation. libm's `tanh` goes through
/// `expm1` everywhere, which made it the costliest call of the generated laws (20% of the
/// sixth-order law's time); this takes 5.7 ns against its 13.3, and stays within 2 ulp of it
/// (identical for 98.7% of arguments; tested). Odd, |tanh x| <= 1, NaN for NaN.
#[inline]
pub fn tanh(x: f64) -> f64 {
    let z = x.abs();
    if z >= 0.625 {
        // e^(2|x|) overflows to infinity past |x| = 355, where this gives exactly 1.
        let s = libm::exp(2.0 * z);
        let t = 1.0 - 2.0 / (s + 1.0);
        if x < 0.0 { -t } else { t }
    } else if z < 7.450_580_596_923_828e-9 {
        // Below 2^-27, x^3 / 3 is below half an ulp of x: tanh x rounds to x, -0 included.
        x
    } else {
        // tanh x = x + x^3 P(x^2) / Q(x^2), Cephes' coefficients (relative error 2.5e-16).
        let s = x * x;
        let p = (-9.643_991_794_250_523e-1 * s - 9.928_772_310_019_186e1) * s
            - 1.614_687_684_417_084_5e3;
        let q = ((s + 1.128_116_784_916_329_3e2) * s + 2.235_488_390_601_004_5e3) * s
            + 4.844_063_053_251_255e3;
        x + x * (s * (p / q))
    }
}

/// The same functions in single precision, for laws generated with `float = "f32"`: each
/// is libm's `f32` function (`sinf`, `logf`, …), so that nothing widens to f64.
pub mod f32 {
    /// `x^k` for an integer k, by repeated squaring, as `f32::powi` does.
    #[inline]
    pub fn powi(x: f32, k: i32) -> f32 {
        super::repeated_squaring(x, k)
    }

    #[inline]
    pub fn powf(x: f32, p: f32) -> f32 {
        libm::powf(x, p)
    }

    #[inline]
    pub fn sqrt(x: f32) -> f32 {
        libm::sqrtf(x)
    }

    #[inline]
    pub fn exp(x: f32) -> f32 {
        libm::expf(x)
    }

    #[inline]
    pub fn ln(x: f32) -> f32 {
        libm::logf(x)
    }

    /// In f32 arithmetic only ([`crate::Real`]), not libm's `sinf`, which computes in f64.
    #[inline]
    pub fn sin(x: f32) -> f32 {
        crate::real::Real::sin(x)
    }

    /// In f32 arithmetic only ([`crate::Real`]), not libm's `cosf`, which computes in f64.
    #[inline]
    pub fn cos(x: f32) -> f32 {
        crate::real::Real::cos(x)
    }

    /// (sin x, cos x): the two f32 functions above, so that the pair is their bits.
    #[inline]
    pub fn sin_cos(x: f32) -> (f32, f32) {
        (sin(x), cos(x))
    }

    /// In f32 arithmetic only ([`crate::Real`]), not libm's `tanf`, which computes in f64.
    #[inline]
    pub fn tan(x: f32) -> f32 {
        crate::real::Real::tan(x)
    }

    #[inline]
    pub fn tanh(x: f32) -> f32 {
        libm::tanhf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powi_matches_repeated_multiplication() {
        let x = 1.3_f64;
        assert_eq!(powi(x, 0), 1.0);
        assert_eq!(powi(x, 1), x);
        assert_eq!(powi(x, 2), x * x);
        assert_eq!(powi(x, 3), x * x * x);
        assert!((powi(x, -2) - 1.0 / (x * x)).abs() < 1e-15);
        assert!((powi(2.0, 10) - 1024.0).abs() == 0.0);
    }

    /// Generated code computes a sine and a cosine of one argument with `sin_cos`, and the
    /// run-time tape with the two functions apart; they agree bit for bit only if the pair
    /// is the two functions' bits. Checked over 280 000 arguments from 1e-300 to 1e300
    /// of both signs (every range of libm's argument reduction), and the special values.
    #[test]
    fn sin_cos_is_the_bits_of_sin_and_cos() {
        let same = |x: f64| {
            let (s, c) = sin_cos(x);
            let bits = |v: f64| if v.is_nan() { u64::MAX } else { v.to_bits() };
            assert_eq!(bits(s), bits(sin(x)), "sin({x:e})");
            assert_eq!(bits(c), bits(cos(x)), "cos({x:e})");
        };
        let mut x = 1e-300_f64;
        while x < 1e300 {
            same(x);
            same(-x);
            x *= 1.005;
        }
        for x in [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ] {
            same(x);
        }
        for x in [1.0_f32, -3.5, 1e-20, 1e20, 8192.0] {
            let (s, c) = f32::sin_cos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (f32::sin(x).to_bits(), f32::cos(x).to_bits())
            );
        }
    }

    /// The generated laws' tanh against libm's, which is correctly rounded but for rare
    /// cases: within 2 ulp everywhere, from 1e-300 to past the saturation at 19 (where both
    /// are exactly 1), of both signs; odd; and the special values.
    #[test]
    fn tanh_is_within_two_ulp_of_libm() {
        let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
        let mut x = 1e-300_f64;
        let mut identical = 0_u64;
        let mut total = 0_u64;
        while x < 40.0 {
            for v in [x, -x] {
                let (ours, libm) = (tanh(v), libm::tanh(v));
                assert!(
                    ulps(ours, libm) <= 2,
                    "tanh({v:e}) = {ours:e}, libm {libm:e}"
                );
                assert!(ours.abs() <= 1.0);
                assert_eq!(tanh(-v).to_bits(), (-ours).to_bits(), "odd at {v:e}");
                identical += u64::from(ours == libm);
                total += 1;
            }
            x *= 1.0003;
        }
        assert!(
            identical * 100 > total * 95,
            "{identical} of {total} identical"
        );
        assert_eq!(tanh(0.0).to_bits(), 0.0_f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0_f64).to_bits());
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(f64::NAN).is_nan());
        // Just below and above the switch between the two forms.
        for v in [0.625_f64.next_down(), 0.625, 0.625_f64.next_up()] {
            assert!(ulps(tanh(v), libm::tanh(v)) <= 2);
        }
    }
}
