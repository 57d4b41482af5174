//! The float types the laws and the controllers compute in: `f64`, and `f32` for hardware
//! with a single-precision unit only.
//!
//! [`Real`] is the runtime's own, and small on purpose: what the actuator model, the
//! controllers, the reference signals and generated code use, each function through libm's
//! function of that width (`sinf` for `f32`, `sin` for `f64`), so that an `f32` controller
//! never widens to `f64` on its way. It is sealed: the laws' accuracy is tested for these two
//! types, and no other.

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// A float type the runtime computes in: `f32` or `f64`.
pub trait Real:
    sealed::Sealed
    + nalgebra::Scalar
    + Copy
    + Default
    + PartialOrd
    + Debug
    + Display
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + core::iter::Sum
    + core::iter::Product
{
    const ZERO: Self;
    const ONE: Self;
    const HALF: Self;
    const TWO: Self;
    const FOUR: Self;
    const FRAC_PI_2: Self;
    /// Not a number: a signal a light evaluation leaves uncomputed.
    const NAN: Self;
    /// The type's name as a spec writes it: `"f32"` or `"f64"`.
    const NAME: &'static str;

    /// The nearest value of this type: exact for `f64`, rounded to nearest for `f32`. Meant
    /// for configuration as it enters, and for constants, which the compiler folds.
    fn from_f64(value: f64) -> Self;
    /// The exact `f64` of this value (every `f32` is an `f64`).
    fn to_f64(self) -> f64;
    /// A count as a float, rounded to nearest when it has more digits than the type.
    fn from_count(count: usize) -> Self;

    fn abs(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
    /// `self` limited to [lo, hi], for lo <= hi.
    fn clamp(self, lo: Self, hi: Self) -> Self;
    fn copysign(self, sign: Self) -> Self;
    fn is_finite(self) -> bool;
    /// The float next to a finite non-zero value on the side of zero: one ulp less in
    /// magnitude.
    fn toward_zero(self) -> Self;

    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    /// e^x - 1, exact near 0.
    fn exp_m1(self) -> Self;
    fn ln(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// (sin x, cos x), the bits of [`Real::sin`] and [`Real::cos`], from one argument
    /// reduction where the type has one (libm's `sincos` for `f64`).
    fn sin_cos(self) -> (Self, Self);
    fn tan(self) -> Self;
    fn tanh(self) -> Self;
    fn atanh(self) -> Self;
    fn powf(self, p: Self) -> Self;
    fn ceil(self) -> Self;
}

macro_rules! real {
    ($t:ident, $name:literal, {
        sqrt: $sqrt:ident, exp: $exp:ident, exp_m1: $expm1:ident, ln: $ln:ident,
        sin: $sin:path, cos: $cos:path, sin_cos: $sin_cos:path, tan: $tan:path, tanh: $tanh:ident,
        atanh: $atanh:ident, powf: $pow:ident, ceil: $ceil:ident, abs: $abs:ident,
        copysign: $copysign:ident $(,)?
    }) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const HALF: Self = 0.5;
            const TWO: Self = 2.0;
            const FOUR: Self = 4.0;
            const FRAC_PI_2: Self = core::$t::consts::FRAC_PI_2;
            const NAN: Self = $t::NAN;
            const NAME: &'static str = $name;

            #[inline]
            #[allow(clippy::cast_possible_truncation)]
            fn from_f64(value: f64) -> Self {
                value as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            #[inline]
            #[allow(clippy::cast_precision_loss)]
            fn from_count(count: usize) -> Self {
                count as $t
            }
            #[inline]
            fn abs(self) -> Self {
                libm::$abs(self)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
            #[inline]
            fn copysign(self, sign: Self) -> Self {
                libm::$copysign(self, sign)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn toward_zero(self) -> Self {
                debug_assert!(self.is_finite() && self != 0.0, "toward_zero of {self}");
                <$t>::from_bits(self.to_bits() - 1)
            }
            #[inline]
            fn sqrt(self) -> Self {
                libm::$sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                libm::$exp(self)
            }
            #[inline]
            fn exp_m1(self) -> Self {
                libm::$expm1(self)
            }
            #[inline]
            fn ln(self) -> Self {
                libm::$ln(self)
            }
            #[inline]
            fn sin(self) -> Self {
                $sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                $cos(self)
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                $sin_cos(self)
            }
            #[inline]
            fn tan(self) -> Self {
                $tan(self)
            }
            #[inline]
            fn tanh(self) -> Self {
                libm::$tanh(self)
            }
            #[inline]
            fn atanh(self) -> Self {
                libm::$atanh(self)
            }
            #[inline]
            fn powf(self, p: Self) -> Self {
                libm::$pow(self, p)
            }
            #[inline]
            fn ceil(self) -> Self {
                libm::$ceil(self)
            }
        }
    };
}

real!(f64, "f64", {
    sqrt: sqrt, exp: exp, exp_m1: expm1, ln: log, sin: libm::sin, cos: libm::cos,
    sin_cos: libm::sincos, tan: libm::tan, tanh: tanh, atanh: atanh, powf: pow, ceil: ceil, abs: fabs,
    copysign: copysign,
});
real!(f32, "f32", {
    sqrt: sqrtf, exp: expf, exp_m1: expm1f, ln: logf, sin: single::sin, cos: single::cos,
    sin_cos: single::sin_cos, tan: single::tan, tanh: tanhf, atanh: atanhf, powf: powf, ceil: ceilf, abs: fabsf,
    copysign: copysignf,
});

/// sin, cos and tan of an f32 in f32 arithmetic only.
///
/// Why not libm's `sinf`: it reduces and evaluates in f64 (musl's kernels), which a
/// single-precision FPU emulates in software, ten to fifty times slower. This is Cephes'
/// `sinf`/`cosf`: the argument is reduced by octant with pi/4 split in three parts
/// (Cody–Waite), exactly for |x| up to 8192, then a minimax polynomial of degree 7 or 8 on
/// [-pi/4, pi/4]; the error is within 2 ulp there. Beyond |x| = 8192 the reduction's
/// products round, and the error grows with |x|, below |x| 2^-34 absolute: 1e-6 at
/// |x| = 16384, the firmware's longest horizon for sin t. A NaN or an infinity gives NaN.
mod single {
    const FOUR_OVER_PI: f32 = 1.273_239_5;
    const PI_4_A: f32 = 0.785_156_25;
    const PI_4_B: f32 = 2.418_756_5e-4;
    const PI_4_C: f32 = 3.774_895e-8;

    /// The octant j (0..8) of |x| and the reduced argument r = |x| - j pi/4, |r| <= pi/4. The
    /// cast saturates past 2^32 octants, where an f32 no longer resolves a period, and gives 0
    /// for a NaN; r is then meaningless or NaN, and the kernels pass a NaN on.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    fn reduce(magnitude: f32) -> (u32, f32) {
        let mut j = (FOUR_OVER_PI * magnitude) as u32;
        let mut y = j as f32;
        // Map zeros to the origin: an odd octant moves to the next one.
        if j & 1 == 1 {
            j = j.wrapping_add(1);
            y += 1.0;
        }
        let r = ((magnitude - y * PI_4_A) - y * PI_4_B) - y * PI_4_C;
        (j & 7, r)
    }

    fn sin_kernel(r: f32) -> f32 {
        let z = r * r;
        ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r
    }

    fn cos_kernel(r: f32) -> f32 {
        let z = r * r;
        ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0
    }

    pub fn sin(x: f32) -> f32 {
        let magnitude = libm::fabsf(x);
        let (mut j, r) = reduce(magnitude);
        let mut negative = x < 0.0;
        if j > 3 {
            negative = !negative;
            j -= 4;
        }
        let y = if j == 1 || j == 2 {
            cos_kernel(r)
        } else {
            sin_kernel(r)
        };
        if negative { -y } else { y }
    }

    /// (sin x, cos x): the two functions' bits.
    pub fn sin_cos(x: f32) -> (f32, f32) {
        (sin(x), cos(x))
    }

    pub fn cos(x: f32) -> f32 {
        let magnitude = libm::fabsf(x);
        let (mut j, r) = reduce(magnitude);
        let mut negative = false;
        if j > 3 {
            negative = true;
            j -= 4;
        }
        if j > 1 {
            negative = !negative;
        }
        let y = if j == 1 || j == 2 {
            sin_kernel(r)
        } else {
            cos_kernel(r)
        };
        if negative { -y } else { y }
    }

    pub fn tan(x: f32) -> f32 {
        sin(x) / cos(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toward_zero_is_one_ulp_inward() {
        assert!(0.75_f64.toward_zero() < 0.75 && 0.75_f64.toward_zero() > 0.75 - 1e-15);
        assert!((-0.5_f32).toward_zero() > -0.5 && (-0.5_f32).toward_zero() < -0.5 + 1e-7);
    }

    /// The f32 sin and cos against f64's, on a grid over the exact reduction's range: within
    /// 2 eps |value| where |value| >= 1/16, and within eps / 8 absolutely nearer the zeros,
    /// where the last rounding of the reduced argument dominates (eps = 2^-23).
    #[test]
    fn single_precision_sin_and_cos_are_within_two_ulp() {
        let eps = f64::from(f32::EPSILON);
        let (mut relative, mut absolute): (f64, f64) = (0.0, 0.0);
        for i in -200_000..=200_000 {
            let x = i as f32 * 0.040_96;
            let xd = f64::from(x);
            for (got, want) in [
                (single::sin(x), libm::sin(xd)),
                (single::cos(x), libm::cos(xd)),
            ] {
                let error = (f64::from(got) - want).abs();
                relative = relative.max(error / (eps * want.abs().max(f64::MIN_POSITIVE)));
                absolute = absolute.max(error / eps);
                assert!(
                    error <= 2.0 * eps * want.abs().max(1.0 / 16.0),
                    "x = {x}: got {got}, want {want}"
                );
            }
        }
        eprintln!("worst: {relative:.2} eps relative, {absolute:.2} eps absolute");
        assert!(absolute > 0.0);
    }

    /// Past the exact reduction, the error grows with |x| as the reduction's roundings do,
    /// and stays below |x| 2^-34 up to 2^15; a NaN or an infinity gives NaN.
    #[test]
    fn single_precision_sin_and_cos_degrade_gracefully_on_large_arguments() {
        let mut worst: f64 = 0.0;
        for i in 0..=100_000 {
            let x = 8192.0 + i as f32 * 0.245_76;
            let xd = f64::from(x);
            for (got, want) in [
                (single::sin(x), libm::sin(xd)),
                (single::cos(x), libm::cos(xd)),
            ] {
                let error = (f64::from(got) - want).abs();
                worst = worst.max(error / xd);
                let allowed = 2.0 * f64::from(f32::EPSILON) * want.abs().max(1.0 / 16.0)
                    + xd * 2f64.powi(-34);
                assert!(error <= allowed, "x = {x}: got {got}, want {want}");
            }
        }
        eprintln!("worst error / |x| beyond 8192: {worst:e}");
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert!(single::sin(bad).is_nan() && single::cos(bad).is_nan());
        }
    }

    #[test]
    fn conversions_round_to_nearest() {
        assert_eq!(f32::from_f64(0.1), 0.1_f32);
        assert_eq!(0.1_f32.to_f64(), f64::from(0.1_f32));
        assert_eq!(f64::from_f64(0.1), 0.1);
    }
}
