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

#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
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
}
