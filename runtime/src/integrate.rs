//! ODE integrators over slices: adaptive Dormand–Prince 5(4) and fixed-step RK4.

/// Tolerances and limits of the adaptive integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    /// The largest step; also bounds the spacing of recorded samples.
    pub max_step: f64,
    /// Below this step the integration is reported as stalled (a singularity).
    pub min_step: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-9,
            atol: 1e-12,
            max_step: 0.01,
            min_step: 1e-13,
        }
    }
}

/// The most steps (accepted and rejected) one call of [`dormand_prince`] may take.
pub const MAX_STEPS: usize = 10_000_000;

impl Tolerances {
    /// rtol > 0, atol >= 0, and 0 < min_step <= max_step, all finite: with NaN tolerances
    /// error control would be off, and with a zero step the integrator would never advance.
    pub fn validate(&self) -> Result<(), IntegrationError> {
        let checks = [
            ("rtol", self.rtol, self.rtol > 0.0, "rtol > 0"),
            ("atol", self.atol, self.atol >= 0.0, "atol >= 0"),
            (
                "max_step",
                self.max_step,
                self.max_step > 0.0,
                "max_step > 0",
            ),
            (
                "min_step",
                self.min_step,
                self.min_step > 0.0 && self.min_step <= self.max_step,
                "0 < min_step <= max_step",
            ),
        ];
        for (name, value, ok, requirement) in checks {
            if !(value.is_finite() && ok) {
                return Err(IntegrationError::InvalidTolerance {
                    name,
                    value,
                    requirement,
                });
            }
        }
        Ok(())
    }
}

/// Why an adaptive integration stopped early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationError {
    /// A tolerance is out of range.
    InvalidTolerance {
        name: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// More than [`MAX_STEPS`] steps without reaching the end.
    TooManySteps { t: f64 },
    /// The step size fell below the minimum: the solution is (nearly) singular at t.
    Stalled { t: f64, step: f64 },
    /// The right-hand side produced NaN or infinity at t.
    NonFinite { t: f64 },
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (the last row of A: the method is FSAL).
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// Fourth-order embedded weights, for the error estimate.
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// Integrates y' = f(t, y) from t0 to t1 with Dormand–Prince 5(4), calling `accepted`
/// after every accepted step with (t, y). `accepted` returns false to stop early.
///
/// The tolerances are validated first, and the work is bounded by [`MAX_STEPS`].
pub fn dormand_prince(
    mut f: impl FnMut(f64, &[f64], &mut [f64]),
    t0: f64,
    t1: f64,
    y: &mut [f64],
    tol: &Tolerances,
    mut accepted: impl FnMut(f64, &[f64]) -> bool,
) -> Result<f64, IntegrationError> {
    tol.validate()?;
    let n = y.len();
    let mut attempts = 0usize;
    let mut k = vec![vec![0.0; n]; 7];
    let mut stage = vec![0.0; n];
    let mut y5 = vec![0.0; n];
    let mut t = t0;
    let mut h = (tol.max_step).min((t1 - t0).abs()).max(tol.min_step);
    f(t, y, &mut k[0]);
    while t < t1 {
        attempts += 1;
        if attempts > MAX_STEPS {
            return Err(IntegrationError::TooManySteps { t });
        }
        h = h.min(t1 - t).min(tol.max_step);
        for s in 1..7 {
            for i in 0..n {
                stage[i] = y[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
            }
            f(t + C[s] * h, &stage, &mut k[s]);
        }
        let mut err = 0.0f64;
        for i in 0..n {
            y5[i] = y[i] + h * (0..7).map(|j| B5[j] * k[j][i]).sum::<f64>();
            let y4 = y[i] + h * (0..7).map(|j| B4[j] * k[j][i]).sum::<f64>();
            let scale = tol.atol + tol.rtol * y[i].abs().max(y5[i].abs());
            err = err.max(((y5[i] - y4) / scale).abs());
        }
        if !err.is_finite() || y5.iter().any(|v| !v.is_finite()) {
            // A non-finite trial step: shrink and retry, unless the step is already minimal.
            if h <= tol.min_step {
                return Err(IntegrationError::NonFinite { t });
            }
            h = (h * 0.1).max(tol.min_step);
            continue;
        }
        if err <= 1.0 {
            t += h;
            y.copy_from_slice(&y5);
            // FSAL: the last stage is f at the new point.
            let last = k[6].clone();
            k[0].copy_from_slice(&last);
            if !accepted(t, y) {
                return Ok(t);
            }
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        let next = h * factor;
        if next < tol.min_step && t < t1 {
            return Err(IntegrationError::Stalled { t, step: next });
        }
        h = next;
    }
    Ok(t)
}

/// One classical Runge–Kutta 4 step of size h, in place.
pub fn rk4_step(mut f: impl FnMut(f64, &[f64], &mut [f64]), t: f64, y: &mut [f64], h: f64) {
    let n = y.len();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut stage = vec![0.0; n];
    f(t, y, &mut k1);
    for i in 0..n {
        stage[i] = y[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, &stage, &mut k2);
    for i in 0..n {
        stage[i] = y[i] + 0.5 * h * k2[i];
    }
    f(t + 0.5 * h, &stage, &mut k3);
    for i in 0..n {
        stage[i] = y[i] + h * k3[i];
    }
    f(t + h, &stage, &mut k4);
    for i in 0..n {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y'' = -y as a system: the exact solution is (cos t, -sin t).
    fn oscillator(_t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    /// The distance from the exact solution (cos t, -sin t) at t.
    fn oscillator_error(y: &[f64; 2], t: f64) -> f64 {
        ((y[0] - t.cos()).powi(2) + (y[1] + t.sin()).powi(2)).sqrt()
    }

    fn rk4_error(steps: usize) -> f64 {
        let t_end = 2.0;
        let h = t_end / steps as f64;
        let mut y = [1.0, 0.0];
        for i in 0..steps {
            rk4_step(oscillator, i as f64 * h, &mut y, h);
        }
        oscillator_error(&y, t_end)
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let errors: Vec<f64> = [20, 40, 80, 160].iter().map(|&s| rk4_error(s)).collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!(
                (3.8..4.2).contains(&order),
                "observed order {order} from {errors:?}"
            );
        }
    }

    #[test]
    fn dormand_prince_meets_its_tolerance_on_a_closed_form() {
        // y' = -2 t y, y(0) = 1: y = exp(-t^2).
        for rtol in [1e-6, 1e-9, 1e-12] {
            let tol = Tolerances {
                rtol,
                atol: rtol * 1e-3,
                max_step: 1.0,
                min_step: 1e-14,
            };
            let mut y = [1.0];
            let t = dormand_prince(
                |t, y, dy| dy[0] = -2.0 * t * y[0],
                0.0,
                2.0,
                &mut y,
                &tol,
                |_, _| true,
            )
            .expect("integrates");
            assert_eq!(t, 2.0);
            let exact = (-4.0f64).exp();
            assert!(
                (y[0] - exact).abs() <= 50.0 * rtol * exact.max(1e-3),
                "rtol {rtol}: error {}",
                (y[0] - exact).abs()
            );
        }
    }

    #[test]
    fn dormand_prince_error_shrinks_at_fifth_order_with_fixed_steps() {
        // Forcing the step with max_step and a loose tolerance isolates the method's order.
        let error = |h: f64| {
            let tol = Tolerances {
                rtol: 1.0,
                atol: 1.0,
                max_step: h,
                min_step: 1e-14,
            };
            let mut y = [1.0, 0.0];
            dormand_prince(oscillator, 0.0, 2.0, &mut y, &tol, |_, _| true).expect("integrates");
            oscillator_error(&y, 2.0)
        };
        let errors: Vec<f64> = [0.2, 0.1, 0.05].iter().map(|&h| error(h)).collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!(
                (4.6..5.6).contains(&order),
                "observed order {order} from {errors:?}"
            );
        }
    }

    #[test]
    fn a_blow_up_is_reported_not_hidden() {
        // y' = y^2, y(0) = 1 blows up at t = 1.
        let tol = Tolerances::default();
        let mut y = [1.0];
        let result = dormand_prince(
            |_, y, dy| dy[0] = y[0] * y[0],
            0.0,
            2.0,
            &mut y,
            &tol,
            |_, _| true,
        );
        match result {
            Err(IntegrationError::Stalled { t, .. }) | Err(IntegrationError::NonFinite { t }) => {
                assert!((t - 1.0).abs() < 1e-3, "stopped at {t}")
            }
            Ok(t) => panic!("integrated through a blow-up to {t}"),
            Err(other) => panic!("expected a stall at the blow-up, got {other:?}"),
        }
    }
}
