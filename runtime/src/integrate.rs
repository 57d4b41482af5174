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

/// How close to t1, in ulps of t1, a step's end is taken as t1 itself.
const ULPS_TO_THE_END: f64 = 8.0;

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

/// The Dormand–Prince 5(4) nodes: stage s of a step of size h from t is at t + `NODES[s]` h.
pub const NODES: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const C: [f64; 7] = NODES;
// The rest of the Dormand–Prince 5(4) tableau.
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
// The fifth-order weights are the last row of A (the method is first same as last): the
// last stage's state is the fifth-order step (`trial_step`).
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
/// The tolerances are validated first, and the work is bounded by [`MAX_STEPS`]. A caller
/// that integrates again and again (a sampled loop, every sample) keeps a [`Stages`] and
/// calls [`Stages::dormand_prince`], which allocates nothing.
pub fn dormand_prince(
    f: impl FnMut(f64, &[f64], &mut [f64]),
    t0: f64,
    t1: f64,
    y: &mut [f64],
    tol: &Tolerances,
    accepted: impl FnMut(f64, &[f64]) -> bool,
) -> Result<f64, IntegrationError> {
    Stages::new(y.len()).dormand_prince(f, t0, t1, y, tol, accepted)
}

/// One classical Runge–Kutta 4 step of size h, in place (see [`Stages::rk4_step`]).
pub fn rk4_step(f: impl FnMut(f64, &[f64], &mut [f64]), t: f64, y: &mut [f64], h: f64) {
    Stages::new(y.len()).rk4_step(f, t, y, h);
}

/// The integrators' working storage for states of one length: the stages' derivatives, the
/// stage state and the trial step, allocated once and reused by every call.
///
/// `B` is one buffer: a `Vec<f64>` for a length known at run time ([`Stages::new`]), or an
/// array `[f64; M]` for one known when compiling ([`Stages::fixed`]), whose loops the
/// compiler unrolls (a sampled run's plant of order N: a fifth of its time per sample).
#[derive(Clone, Debug)]
pub struct Stages<B = Vec<f64>> {
    k: [B; 7],
    stage: B,
    y5: B,
    /// Where the last adaptive call ended, when it ended on an accepted step: `k[0]` is f
    /// there, at `y5`.
    carried: Option<f64>,
    /// The tolerances last checked valid (NaN ones never compare equal, so are never kept).
    validated: Option<Tolerances>,
}

impl Stages {
    /// Storage for states of `n` components.
    pub fn new(n: usize) -> Stages {
        Stages {
            k: std::array::from_fn(|_| vec![0.0; n]),
            stage: vec![0.0; n],
            y5: vec![0.0; n],
            carried: None,
            validated: None,
        }
    }
}

impl<const M: usize> Stages<[f64; M]> {
    /// Storage for states of `M` components, in arrays.
    pub fn fixed() -> Stages<[f64; M]> {
        Stages {
            k: [[0.0; M]; 7],
            stage: [0.0; M],
            y5: [0.0; M],
            carried: None,
            validated: None,
        }
    }
}

impl<B: AsRef<[f64]> + AsMut<[f64]>> Stages<B> {
    /// The length of the states this storage is for.
    pub fn len(&self) -> usize {
        self.stage.as_ref().len()
    }

    /// Whether it is for states of no component.
    pub fn is_empty(&self) -> bool {
        self.stage.as_ref().is_empty()
    }

    /// [`dormand_prince`], in this storage: `y` must have [`Stages::len`] components.
    pub fn dormand_prince(
        &mut self,
        f: impl FnMut(f64, &[f64], &mut [f64]),
        t0: f64,
        t1: f64,
        y: &mut [f64],
        tol: &Tolerances,
        accepted: impl FnMut(f64, &[f64]) -> bool,
    ) -> Result<f64, IntegrationError> {
        self.carried = None;
        self.integrate(f, (t0, t1), y, tol, accepted)
    }

    /// [`Stages::dormand_prince`], its first stage carried over from the last call (first
    /// same as last, across calls) when that call ended at `t0` with this very `y`.
    ///
    /// The caller promises that its `f` at `(t0, y)` is the last call's `f` there, bit for
    /// bit: a sampled loop whose field changes at each sample only in what it reads after
    /// the sample's start (the actuator's flow, equal at the boundary) saves one evaluation
    /// of the field a sample, and its result is the same as [`Stages::dormand_prince`]'s.
    pub fn dormand_prince_after(
        &mut self,
        f: impl FnMut(f64, &[f64], &mut [f64]),
        t0: f64,
        t1: f64,
        y: &mut [f64],
        tol: &Tolerances,
        accepted: impl FnMut(f64, &[f64]) -> bool,
    ) -> Result<f64, IntegrationError> {
        if !(self.carried == Some(t0) && *y == *self.y5.as_ref()) {
            self.carried = None;
        }
        self.integrate(f, (t0, t1), y, tol, accepted)
    }

    /// The adaptive loop: the first stage (unless carried), then steps to t1, each accepted
    /// one reported.
    fn integrate(
        &mut self,
        mut f: impl FnMut(f64, &[f64], &mut [f64]),
        (t0, t1): (f64, f64),
        y: &mut [f64],
        tol: &Tolerances,
        mut accepted: impl FnMut(f64, &[f64]) -> bool,
    ) -> Result<f64, IntegrationError> {
        // A sampled run passes the same tolerances every sample: checked once.
        if self.validated != Some(*tol) {
            tol.validate()?;
            self.validated = Some(*tol);
        }
        assert_eq!(y.len(), self.len(), "a state of the storage's length");
        let carried = self.carried.take();
        let Stages { k, stage, y5, .. } = self;
        let mut attempts = 0usize;
        let mut t = t0;
        let mut h = (tol.max_step).min((t1 - t0).abs()).max(tol.min_step);
        if carried.is_none() {
            f(t, y, k[0].as_mut());
        }
        while t < t1 {
            attempts += 1;
            if attempts > MAX_STEPS {
                return Err(IntegrationError::TooManySteps { t });
            }
            h = h.min(tol.max_step);
            // A step that would stop within rounding of t1 goes to t1 and ends on it: an
            // interval formed as t1 - t0 can exceed max_step by an ulp of t (a sampled run's
            // (k + 1) Ts - k Ts against max_step = Ts), and t + (t1 - t) can round short of
            // t1; either way the loop would take a whole step of the ulp left.
            let lands = t1 - t - h <= ULPS_TO_THE_END * f64::EPSILON * t1.abs();
            if lands {
                h = t1 - t;
            }
            let end = if lands { t1 } else { t + h };
            step_stages(&mut f, k, stage, y, (t, end), h);
            let err = trial_step(k, y, (stage, y5), h, tol);
            if !err.is_finite() || y5.as_ref().iter().any(|v| !v.is_finite()) {
                // A non-finite trial step: shrink and retry, unless the step is already
                // minimal.
                if h <= tol.min_step {
                    return Err(IntegrationError::NonFinite { t });
                }
                h = (h * 0.1).max(tol.min_step);
                continue;
            }
            if err <= 1.0 {
                t = end;
                // The storage's length, a constant for arrays: no call to copy two floats.
                let n = y5.as_ref().len();
                y[..n].copy_from_slice(&y5.as_ref()[..n]);
                // FSAL: the last stage is f at the new point.
                k.swap(0, 6);
                if !accepted(t, y) {
                    self.carried = Some(t);
                    return Ok(t);
                }
            }
            // The step that reaches t1 needs no successor (the next call starts afresh).
            if t < t1 {
                h = next_step(h, err, t, tol)?;
            }
        }
        self.carried = Some(t);
        Ok(t)
    }

    /// One classical Runge–Kutta 4 step of size h, in place, in this storage.
    pub fn rk4_step(
        &mut self,
        mut f: impl FnMut(f64, &[f64], &mut [f64]),
        t: f64,
        y: &mut [f64],
        h: f64,
    ) {
        assert_eq!(y.len(), self.len(), "a state of the storage's length");
        let Stages { k, stage, .. } = self;
        let stage = stage.as_mut();
        let [k1, k2, k3, k4, ..] = k.each_mut().map(AsMut::as_mut);
        f(t, y, k1);
        for i in 0..y.len() {
            stage[i] = y[i] + 0.5 * h * k1[i];
        }
        f(t + 0.5 * h, stage, k2);
        for i in 0..y.len() {
            stage[i] = y[i] + 0.5 * h * k2[i];
        }
        f(t + 0.5 * h, stage, k3);
        for i in 0..y.len() {
            stage[i] = y[i] + h * k3[i];
        }
        f(t + h, stage, k4);
        for i in 0..y.len() {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// The stages after the first of a step of size h from (t, y) to `end`: a stage at the
/// step's end is evaluated at `end` itself, so that the last stage is f at the point the
/// step reaches, whichever time it lands on.
#[inline]
fn step_stages<B: AsRef<[f64]> + AsMut<[f64]>>(
    f: &mut impl FnMut(f64, &[f64], &mut [f64]),
    k: &mut [B; 7],
    stage: &mut B,
    y: &[f64],
    (t, end): (f64, f64),
    h: f64,
) {
    let stage = stage.as_mut();
    let y = &y[..stage.len()];
    for s in 1..7 {
        // The newest stage last and alone: the stages form a chain, each waiting on the one
        // before, and only the newest term's product and sum lie on it.
        let newest = h * A[s][s - 1];
        for (i, value) in stage.iter_mut().enumerate() {
            let older = (0..s - 1).map(|j| A[s][j] * k[j].as_ref()[i]).sum::<f64>();
            *value = (y[i] + h * older) + newest * k[s - 1].as_ref()[i];
        }
        f(stage_time(s, (t, end), h), stage, k[s].as_mut());
    }
}

/// The time of stage `s` of a step of size h from t to `end`.
fn stage_time(s: usize, (t, end): (f64, f64), h: f64) -> f64 {
    if C[s] == 1.0 { end } else { t + C[s] * h }
}

/// The times, bit for bit, at which one step from t0 that lands on t1 evaluates its stages
/// (the first at t0 itself): a field whose time-dependent part is costly can compute it at
/// these times ahead of the step, where the evaluations overlap, and look them up.
pub fn landing_stage_times(t0: f64, t1: f64) -> [f64; 7] {
    let h = t1 - t0;
    core::array::from_fn(|s| stage_time(s, (t0, t1), h))
}

/// The next step size after a step of size h with relative error `err` (the usual safety
/// factor 0.9 and growth between 0.2 and 5), at t short of the end; an error if it falls
/// below the minimum.
fn next_step(h: f64, err: f64, t: f64, tol: &Tolerances) -> Result<f64, IntegrationError> {
    let factor = if err == 0.0 {
        5.0
    } else {
        (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
    };
    let next = h * factor;
    if next < tol.min_step {
        return Err(IntegrationError::Stalled { t, step: next });
    }
    Ok(next)
}

/// The fifth-order trial step into `y5`, and its error against the embedded fourth-order one,
/// relative to the tolerances (at most 1 to accept). The fifth-order step is the last stage's
/// state, which `step_stages` has left in `stage` (the last row of A is the fifth-order
/// weights): so the last stage is f at the step's end bit for bit, and first-same-as-last,
/// within a call and across calls, changes nothing.
#[inline]
fn trial_step<B: AsRef<[f64]> + AsMut<[f64]>>(
    k: &[B; 7],
    y: &[f64],
    (stage, y5): (&B, &mut B),
    h: f64,
    tol: &Tolerances,
) -> f64 {
    let y5 = y5.as_mut();
    let n = y5.len();
    y5.copy_from_slice(&stage.as_ref()[..n]);
    let y = &y[..n];
    let mut err = 0.0f64;
    for (i, &fifth) in y5.iter().enumerate() {
        let y4 = y[i] + h * (0..7).map(|j| B4[j] * k[j].as_ref()[i]).sum::<f64>();
        let scale = tol.atol + tol.rtol * y[i].abs().max(fifth.abs());
        err = err.max(((fifth - y4) / scale).abs());
    }
    err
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

    /// The oscillator over successive intervals [k T, (k + 1) T], as a sampled run steps:
    /// with T = max_step each interval is one step (the rounding of (k + 1) T - k T is no
    /// reason for a second), and the carried first stage changes no bit.
    #[test]
    fn successive_intervals_take_one_step_each_and_carry_their_first_stage() {
        let tol = Tolerances {
            max_step: 1e-3,
            ..Tolerances::default()
        };
        fn count(
            evaluations: &core::cell::Cell<usize>,
        ) -> impl FnMut(f64, &[f64], &mut [f64]) + '_ {
            move |t, y, dy| {
                evaluations.set(evaluations.get() + 1);
                oscillator(t, y, dy);
            }
        }
        let (fresh, carried) = (core::cell::Cell::new(0), core::cell::Cell::new(0));
        let mut plain = Stages::<[f64; 2]>::fixed();
        let mut after = Stages::<[f64; 2]>::fixed();
        let (mut y, mut z) = ([1.0, 0.0], [1.0, 0.0]);
        let intervals = 2000;
        for k in 0..intervals {
            let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
            let reached = plain
                .dormand_prince(count(&fresh), t0, t1, &mut y, &tol, |_, _| true)
                .expect("integrates");
            assert_eq!(reached, t1, "an interval ends on its end");
            after
                .dormand_prince_after(count(&carried), t0, t1, &mut z, &tol, |_, _| true)
                .expect("integrates");
            assert_eq!(y.map(f64::to_bits), z.map(f64::to_bits), "interval {k}");
        }
        assert_eq!(
            fresh.get(),
            7 * intervals,
            "one step of 7 stages an interval"
        );
        assert_eq!(carried.get(), 6 * intervals + 1, "the first stage carried");
        assert!(oscillator_error(&y, 2.0) < 1e-8);
        // A state that is not where the last call ended is not carried over.
        let mut w = [0.5, 0.0];
        carried.set(0);
        after
            .dormand_prince_after(count(&carried), 2.0, 2.001, &mut w, &tol, |_, _| true)
            .expect("integrates");
        assert_eq!(carried.get(), 7);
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
