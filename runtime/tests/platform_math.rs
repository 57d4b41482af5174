//! The agreement that remains between a `std` build, whose generated code calls the
//! platform's math functions, and a build without `std` (firmware), which calls libm's: within
//! two ulp everywhere on a sweep of each function's domain, and exactly for sqrt.

use backstep_runtime::math;

/// Units in the last place between a and b, at b's magnitude.
fn ulps(a: f64, b: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    let spacing = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
    (a - b).abs() / spacing
}

/// Points spread over many decades of both signs, and the region near 0.
fn sweep(positive_only: bool) -> Vec<f64> {
    let mut points = Vec::new();
    for exponent in -300..=300 {
        for mantissa in [1.0, 1.234_567_891, 3.141_592_653, 7.777_777] {
            let x = mantissa * 10f64.powi(exponent / 10);
            points.push(x);
            if !positive_only {
                points.push(-x);
            }
        }
    }
    for i in -2000..=2000 {
        let x = f64::from(i) * 0.003_7;
        if !positive_only || x > 0.0 {
            points.push(x);
        }
    }
    points
}

#[test]
fn the_platform_functions_agree_with_libm_to_two_ulp() {
    let cases: [(&str, fn(f64) -> f64, fn(f64) -> f64, bool, f64); 6] = [
        ("exp", math::exp, libm::exp, false, 700.0),
        ("ln", math::ln, libm::log, true, f64::MAX),
        ("sin", math::sin, libm::sin, false, 1e6),
        ("cos", math::cos, libm::cos, false, 1e6),
        ("tan", math::tan, libm::tan, false, 1e6),
        ("tanh", math::tanh, libm::tanh, false, f64::MAX),
    ];
    for (name, platform, portable, positive_only, limit) in cases {
        let mut worst: f64 = 0.0;
        for x in sweep(positive_only).into_iter().filter(|x| x.abs() <= limit) {
            let (a, b) = (platform(x), portable(x));
            if b.is_finite() && b != 0.0 {
                let distance = ulps(a, b);
                worst = worst.max(distance);
                assert!(distance <= 2.0, "{name}({x}): {a} against libm's {b}, {distance} ulp");
            } else {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{name}({x}): {a} against {b}");
            }
        }
        eprintln!("{name}: at most {worst} ulp apart");
    }
    for x in sweep(true) {
        assert_eq!(math::sqrt(x).to_bits(), libm::sqrt(x).to_bits(), "sqrt({x})");
    }
    for (x, p) in [(2.0, 0.5), (0.3, 1.7), (12.5, -2.25), (1e-3, 3.5)] {
        let distance = ulps(math::powf(x, p), libm::pow(x, p));
        assert!(distance <= 2.0, "pow({x}, {p}): {distance} ulp");
    }
}
