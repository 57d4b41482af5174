//! The bound-preserving actuator step: property tests with adversarial commands and steps,
//! and its order of convergence to the exact solution.

use backstep_runtime::integrate::{Tolerances, dormand_prince};
use backstep_runtime::{Actuator, ActuatorParams};
use proptest::prelude::*;

fn actuator_strategy() -> impl Strategy<Value = Actuator> {
    (
        -2.0..-0.05f64,
        0.05..2.0f64,
        0.1..1000.0f64,
        0.01..10.0f64,
        0.5..8.0f64,
    )
        .prop_map(|(u_min, u_max, p1, p2, gamma)| {
            Actuator::new(
                ActuatorParams {
                    u_min,
                    u_max,
                    p1,
                    p2,
                },
                gamma,
            )
            .expect("valid by construction")
        })
}

/// Commands from tiny to 1e12, of both signs.
fn command() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e12..1e12f64,
        -1e3..1e3f64,
        -1.0..1.0f64,
        Just(1e12),
        Just(-1e12),
        Just(0.0)
    ]
}

/// Steps from 1e-6 to 1 s, spread over the decades.
fn step() -> impl Strategy<Value = f64> {
    (-6.0..0.0f64).prop_map(|e| 10f64.powf(e))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn u_stays_strictly_inside_the_bounds(
        actuator in actuator_strategy(),
        start in 0.0..1.0f64,
        commands in prop::collection::vec((command(), step()), 1..40),
    ) {
        let p = *actuator.params();
        let mut u = p.u_min + start * (p.u_max - p.u_min);
        if !(u > p.u_min && u < p.u_max) { u = 0.0; }
        for (u_c, dt) in commands {
            u = actuator.step(u, u_c, dt).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(u > p.u_min && u < p.u_max, "u = {u} left ({}, {}) after u_c = {u_c}, dt = {dt}", p.u_min, p.u_max);
            prop_assert!(actuator.h(u) > 0.0, "h(u) = {} at u = {u}", actuator.h(u));
        }
    }

    /// The same in single precision, as firmware steps it: the f32 model of the same
    /// constants keeps u strictly inside its bounds and h(u) > 0, for every command and step.
    #[test]
    fn an_f32_actuator_keeps_u_strictly_inside_the_bounds(
        actuator in actuator_strategy(),
        start in 0.0..1.0f32,
        commands in prop::collection::vec((command(), step()), 1..40),
    ) {
        let single = Actuator::<f32>::new(actuator.params().to(), actuator.gamma() as f32)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let p = *single.params();
        let mut u = p.u_min + start * (p.u_max - p.u_min);
        if !(u > p.u_min && u < p.u_max) { u = 0.0; }
        for (u_c, dt) in commands {
            let (u_c, dt) = (u_c as f32, (dt as f32).max(f32::MIN_POSITIVE));
            u = single.step(u, u_c, dt).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(u > p.u_min && u < p.u_max, "u = {u} left ({}, {}) after u_c = {u_c}, dt = {dt}", p.u_min, p.u_max);
            prop_assert!(single.h(u) > 0.0, "h(u) = {} at u = {u}", single.h(u));
        }
    }

    /// And inside Theorem 1's interval as the f32 model computes it.
    #[test]
    fn an_f32_actuator_stays_in_its_theorem1_interval(
        actuator in actuator_strategy(),
        xi in (-1.0..4.0f32).prop_map(|e| 10f32.powf(e)),
        start in 0.0..1.0f32,
        commands in prop::collection::vec((-1.0..1.0f32, step()), 1..40),
    ) {
        let single = Actuator::<f32>::new(actuator.params().to(), actuator.gamma() as f32)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let backstep_runtime::Interval { lo, hi } = single.theorem1_interval(xi);
        let mut u = lo + start * (hi - lo);
        for (fraction, dt) in commands {
            let u_c = fraction * xi;
            u = single.step(u, u_c, dt as f32).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(u >= lo && u <= hi, "u = {u} left [{lo}, {hi}] with xi = {xi}, u_c = {u_c}, dt = {dt}");
        }
    }

    #[test]
    fn u_stays_in_theorem1_interval_when_the_command_is_bounded(
        actuator in actuator_strategy(),
        xi in (-1.0..4.0f64).prop_map(|e| 10f64.powf(e)),
        start in 0.0..1.0f64,
        commands in prop::collection::vec((-1.0..1.0f64, step()), 1..40),
    ) {
        let backstep_runtime::Interval { lo, hi } = actuator.theorem1_interval(xi);
        let mut u = lo + start * (hi - lo);
        for (fraction, dt) in commands {
            let u_c = fraction * xi;
            u = actuator.step(u, u_c, dt).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(u >= lo && u <= hi, "u = {u} left [{lo}, {hi}] with xi = {xi}, u_c = {u_c}, dt = {dt}");
        }
    }
}

#[test]
fn non_finite_commands_and_steps_are_errors() {
    let a = Actuator::new(
        ActuatorParams {
            u_min: -0.5,
            u_max: 0.75,
            p1: 100.0,
            p2: 0.1,
        },
        2.0,
    )
    .expect("valid");
    assert!(a.step(0.0, f64::NAN, 0.1).is_err());
    assert!(a.step(0.0, f64::INFINITY, 0.1).is_err());
    assert!(a.step(0.0, 1.0, 0.0).is_err());
    assert!(a.step(0.0, 1.0, -1.0).is_err());
    assert!(
        a.step(0.9, 1.0, 0.1).is_err(),
        "a state outside the bounds is rejected"
    );
}

/// Backward Euler is first order: halving dt halves the error against the exact solution
/// (here a Dormand–Prince solution at rtol 1e-13, many orders more accurate).
#[test]
fn the_step_converges_at_first_order() {
    let a = Actuator::new(
        ActuatorParams {
            u_min: -0.5,
            u_max: 0.75,
            p1: 100.0,
            p2: 0.1,
        },
        2.0,
    )
    .expect("valid");
    let (u_c, t_end, u0) = (0.8, 0.05, -0.3);
    let mut exact = [u0];
    let tol = Tolerances {
        rtol: 1e-13,
        atol: 1e-15,
        max_step: 1e-4,
        min_step: 1e-15,
    };
    dormand_prince(
        |_, y, dy| dy[0] = a.rate(y[0], u_c),
        0.0,
        t_end,
        &mut exact,
        &tol,
        |_, _| true,
    )
    .expect("integrates");
    let error = |steps: usize| {
        let dt = t_end / steps as f64;
        let mut u = u0;
        for _ in 0..steps {
            u = a.step(u, u_c, dt).expect("steps");
        }
        (u - exact[0]).abs()
    };
    // p1 dt <= 0.025 here: the asymptotic range (coarser steps show orders up to 1.2).
    let errors: Vec<f64> = [200, 400, 800, 1600, 3200]
        .iter()
        .map(|&s| error(s))
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (0.9..1.1).contains(&order),
            "observed order {order} from {errors:?}"
        );
    }
    assert!(errors[4] < 1e-4, "the finest step is accurate: {errors:?}");
}
