//! The physical sampled semantics: u_c held on the actuator, the plant integrated against the
//! actuator's exact flow (gamma = 2) or together with it in the bounded coordinate (another
//! gamma). u stays inside Theorem 1's interval at every stage, the run agrees with a
//! reference computed independently (in the original coordinate, at a far tighter
//! tolerance), the summary's extremes of u are those of a dense sampling, and the two
//! semantics differ by what the issue reported.

mod common;

use backstep::integrate::{Tolerances, dormand_prince};
use backstep::prelude::*;
use backstep::sim::{ActuatorSemantics, SampledConfig, simulate_sampled};
use backstep::{Actuator, BoundedInput, SampledController, Sampling, Sinusoid, TrackingController};
use common::{ACTUATOR, Paper, REFERENCE};
use proptest::prelude::*;

fn law(
    plant: Paper,
    gains: [f64; 3],
    actuator: ActuatorParams,
) -> TrackingController<Paper, Sinusoid, 2> {
    TrackingController::new(plant, REFERENCE, gains, actuator).expect("valid")
}

fn physical(t_end: f64) -> SampledConfig {
    SampledConfig {
        record_every: 1,
        ..SampledConfig::new(t_end)
    }
}

#[test]
fn the_physical_semantics_is_the_default() {
    assert_eq!(
        SampledConfig::new(1.0).actuator,
        ActuatorSemantics::Physical
    );
}

/// The reference loop, written here from the math note and not from `sim.rs`: at each sample
/// the controller's command at the measured (x, u), then (x, u) integrated together in the
/// original coordinate, with tolerances a thousand times tighter.
fn reference_run(x0: [f64; 2], t_end: f64, period: f64, xi: f64) -> Vec<(f64, [f64; 2], f64)> {
    reference_loop(Paper::SPEC_DEFAULTS, x0, t_end, period, xi)
}

/// The reference loop for any plant of the paper's shape, with its own gamma.
fn reference_loop<P: TrackingLaw<2, Jet = [f64; 4], Gains = [f64; 3]> + Clone>(
    plant: P,
    x0: [f64; 2],
    t_end: f64,
    period: f64,
    xi: f64,
) -> Vec<(f64, [f64; 2], f64)> {
    let law = TrackingController::new(plant.clone(), REFERENCE, [2.0; 3], ACTUATOR).expect("valid");
    let mut controller = SampledController::new(law, Sampling { period, xi }).expect("valid");
    let actuator = Actuator::for_plant(&plant, ACTUATOR).expect("valid");
    let tight = Tolerances {
        rtol: 1e-12,
        atol: 1e-15,
        max_step: period,
        min_step: 1e-16,
    };
    let samples = (t_end / period).round() as usize;
    let (mut x, mut u) = (x0, 0.0);
    let mut out = Vec::with_capacity(samples + 1);
    for k in 0..samples {
        let t = k as f64 * period;
        out.push((t, x, u));
        let u_c = controller
            .command(t, &SVector::from(x), u)
            .expect("in the domain")
            .u_c;
        let mut z = [x[0], x[1], u];
        dormand_prince(
            |_, z, dz| {
                let dx = plant.vector_field(&SVector::from([z[0], z[1]]), z[2]);
                dz[0] = dx[0];
                dz[1] = dx[1];
                dz[2] = actuator.rate(z[2], u_c);
            },
            t,
            t + period,
            &mut z,
            &tight,
            |_, _| true,
        )
        .expect("integrates");
        (x, u) = ([z[0], z[1]], z[2]);
    }
    out.push((t_end, x, u));
    out
}

#[test]
fn the_paper_c1_agrees_with_a_tighter_reference_over_the_horizon() {
    let (t_end, period, xi) = (20.0, 1e-3, 1000.0);
    let mut controller = SampledController::new(
        law(Paper::SPEC_DEFAULTS, [2.0; 3], ACTUATOR),
        Sampling { period, xi },
    )
    .expect("valid");
    let run = simulate_sampled(&mut controller, SVector::from([0.0, 0.0]), &physical(t_end))
        .expect("runs");
    let reference = reference_run([0.0, 0.0], t_end, period, xi);
    assert_eq!(run.trace.records.len(), reference.len());
    let mut worst = 0.0f64;
    for (r, (t, x, u)) in run.trace.records.iter().zip(&reference) {
        assert!((r.t - t).abs() < 1e-9);
        for (got, want) in [(r.x[0], x[0]), (r.x[1], x[1]), (r.u, *u)] {
            worst = worst.max((got - want).abs());
        }
    }
    assert!(worst < 1e-6, "largest difference in x and u: {worst:e}");
    // And the figure from an independent CVODES run: u_max = 0.7300 for C1.
    assert!(
        (run.summary.u_highest - 0.7300).abs() < 5e-4,
        "u_max {}",
        run.summary.u_highest
    );
}

/// The paper's dynamics with gamma = 3, which has no closed-form actuator flow: the plant
/// and the actuator are integrated together in the bounded coordinate, and the run agrees with
/// the reference loop as the gamma = 2 run does.
#[backstep::plant(
    x1 = a * x1.powi(2) + x2,
    x2 = 0.1 * x1 * x2 - 0.2 * x1 + (1.0 + x1.powi(2)) * u,
    input = u,
    gamma = 3
)]
#[derive(Clone, Copy)]
pub struct PaperCubic {
    pub a: f64,
}

#[test]
fn another_gamma_takes_the_coupled_integration_and_agrees_with_the_reference() {
    let (t_end, period, xi) = (5.0, 1e-3, 1000.0);
    let plant = PaperCubic { a: 0.1 };
    let law = TrackingController::new(plant, REFERENCE, [2.0; 3], ACTUATOR).expect("valid");
    let mut controller = SampledController::new(law, Sampling { period, xi }).expect("valid");
    let run = simulate_sampled(
        &mut controller,
        SVector::from([-0.35, 0.25]),
        &physical(t_end),
    )
    .expect("runs");
    let reference = reference_loop(plant, [-0.35, 0.25], t_end, period, xi);
    assert_eq!(run.trace.records.len(), reference.len());
    let mut worst = 0.0f64;
    for (r, (_, x, u)) in run.trace.records.iter().zip(&reference) {
        for (got, want) in [(r.x[0], x[0]), (r.x[1], x[1]), (r.u, *u)] {
            worst = worst.max((got - want).abs());
        }
    }
    assert!(worst < 1e-6, "largest difference in x and u: {worst:e}");
}

#[test]
fn the_two_semantics_differ_as_reported() {
    let run = |actuator| {
        let mut controller = SampledController::new(
            law(Paper::SPEC_DEFAULTS, [2.0; 3], ACTUATOR),
            Sampling {
                period: 1e-3,
                xi: 1000.0,
            },
        )
        .expect("valid");
        let config = SampledConfig {
            actuator,
            ..SampledConfig::new(20.0)
        };
        simulate_sampled(&mut controller, SVector::from([0.0, 0.0]), &config).expect("runs")
    };
    let (physical, filter) = (
        run(ActuatorSemantics::Physical),
        run(ActuatorSemantics::Filter),
    );
    // The issue: u_max 0.7300 (physical) against 0.7257 (filter) for C1.
    assert!(
        (filter.summary.u_highest - 0.7257).abs() < 5e-4,
        "{}",
        filter.summary.u_highest
    );
    let gap = physical.summary.u_highest - filter.summary.u_highest;
    assert!((3e-3..6e-3).contains(&gap), "u_max differs by {gap}");
    assert!(physical.summary.u_within_bounds && filter.summary.u_within_bounds);
}

#[test]
fn the_extremes_of_u_lie_at_the_samples() {
    // With u_c held, u' = F(u) is scalar and autonomous: u moves monotonically over each
    // interval. Integrate each recorded interval densely from its recorded u with its
    // recorded command, and check that every dense value lies between the interval's ends
    // and that the end matches the next sample.
    let mut controller = SampledController::new(
        law(Paper::SPEC_DEFAULTS, [2.0; 3], ACTUATOR),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let run = simulate_sampled(
        &mut controller,
        SVector::from([-0.35, 0.25]),
        &physical(3.0),
    )
    .expect("runs");
    let actuator = Actuator::new(ACTUATOR, 2.0).expect("valid");
    let (mut dense_min, mut dense_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for pair in run.trace.records.windows(2) {
        let (start, end) = (&pair[0], &pair[1]);
        let steps = 200;
        let h = (end.t - start.t) / steps as f64;
        let mut u = start.u;
        let (lo, hi) = (start.u.min(end.u), start.u.max(end.u));
        for _ in 0..steps {
            // RK4 on the scalar actuator alone, with the held command.
            let f = |u: f64| actuator.rate(u, start.u_c);
            let k1 = f(u);
            let k2 = f(u + 0.5 * h * k1);
            let k3 = f(u + 0.5 * h * k2);
            let k4 = f(u + h * k3);
            u += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            assert!(
                u >= lo - 1e-9 && u <= hi + 1e-9,
                "t = {}: {u} outside [{lo}, {hi}]",
                start.t
            );
            dense_min = dense_min.min(u);
            dense_max = dense_max.max(u);
        }
        assert!(
            (u - end.u).abs() < 1e-7,
            "t = {}: {u} against {}",
            end.t,
            end.u
        );
    }
    assert!(run.summary.u_lowest <= dense_min + 1e-9 && run.summary.u_highest >= dense_max - 1e-9);
    assert!(
        (run.summary.u_lowest - dense_min).abs() < 1e-7
            && (run.summary.u_highest - dense_max).abs() < 1e-7
    );
}

fn actuator_params() -> impl Strategy<Value = (ActuatorParams, f64)> {
    (
        -2.0f64..-0.1,
        0.1f64..2.0,
        1.0f64..1000.0,
        0.01f64..1.0,
        0.5f64..8.0,
    )
        .prop_map(|(u_min, u_max, p1, p2, gamma)| {
            (
                ActuatorParams {
                    u_min,
                    u_max,
                    p1,
                    p2,
                },
                gamma,
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// The coordinate maps every finite w, and so every stage, into Theorem 1's interval,
    /// and its rate is the actuator's rate in that coordinate.
    #[test]
    fn the_bounded_coordinate_never_leaves_theorem1_interval(
        (params, gamma) in actuator_params(),
        xi in prop_oneof![0.1f64..10.0, 10.0f64..1e6],
        w in prop_oneof![-40.0f64..40.0, -1e300f64..1e300],
        uc_fraction in -1.0f64..1.0,
    ) {
        let actuator = Actuator::new(params, gamma).expect("valid");
        let bounded = BoundedInput::new(&actuator, xi);
        let backstep::Interval { lo, hi } = actuator.theorem1_interval(xi);
        prop_assert_eq!(bounded.interval(), backstep::Interval { lo, hi });
        let u = bounded.input(w);
        prop_assert!(u >= lo && u <= hi, "w {w}: u {u} outside [{lo}, {hi}]");
        prop_assert!(u > params.u_min && u < params.u_max);
        // Where du/dw is not lost in rounding (it falls as e^(-2|w|)), a central difference
        // of u checks the rate's chain rule, and the coordinate inverts the input.
        if w.abs() < 5.0 {
            let u_c = uc_fraction * xi;
            let dw = 1e-6;
            let slope = (bounded.input(w + dw) - bounded.input(w - dw)) / (2.0 * dw);
            let expected = actuator.rate(u, u_c);
            let got = bounded.rate(&actuator, w, u_c) * slope;
            prop_assert!((got - expected).abs() <= 1e-5 * (1.0 + expected.abs()), "{got} against {expected}");
            let back = bounded.coordinate(u).expect("inside");
            prop_assert!((back - w).abs() <= 1e-6 * (1.0 + w.abs()), "{back} against {w}");
        }
    }
}

/// Actuators whose bounds a tracking reference near 0 can reach without demanding unbounded
/// commands: the physical semantics integrates the actuator explicitly, and a command held
/// at a huge xi on a bound it cannot reach is the documented stiff case, refused with a work
/// limit (docs/scenarios.md, "What the two semantics show").
fn reachable_actuator() -> impl Strategy<Value = ActuatorParams> {
    (-2.0f64..-0.3, 0.3f64..2.0, 1.0f64..100.0, 0.01f64..1.0).prop_map(|(u_min, u_max, p1, p2)| {
        ActuatorParams {
            u_min,
            u_max,
            p1,
            p2,
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random plants, actuators, command bounds up to 1e6 and periods from 1e-5 to 0.1 s:
    /// u never leaves Theorem 1's interval, and the plant's state agrees with a reference of
    /// the same loop integrated in the original coordinate at a far tighter tolerance.
    #[test]
    fn random_physical_runs_keep_u_inside_and_match_a_fine_reference(
        a in 0.0f64..0.3,
        params in reachable_actuator(),
        xi in prop_oneof![1.0f64..100.0, 100.0f64..1e6],
        period in prop_oneof![1e-5f64..1e-3, 1e-3f64..0.1],
        gains in [0.5f64..4.0, 0.5f64..4.0, 0.5f64..4.0],
        x0 in [0.0f64..0.4, -0.2f64..0.2],
    ) {
        let plant = Paper { a };
        let t_end = 5.0 * period;
        let mut controller = SampledController::new(law(plant, gains, params), Sampling { period, xi }).expect("valid");
        let backstep::Interval { lo, hi } = controller.input_interval();
        let run = simulate_sampled(&mut controller, SVector::from(x0), &physical(t_end)).expect("runs");
        for r in &run.trace.records {
            prop_assert!(r.u >= lo && r.u <= hi, "t = {}: u {} outside [{lo}, {hi}]", r.t, r.u);
        }
        // The reference: the recorded commands, held, on (x, u) in the original coordinate,
        // by the adaptive integrator at a thousand times tighter tolerance.
        let actuator = Actuator::new(params, 2.0).expect("valid");
        let tight = Tolerances { rtol: 1e-12, atol: 1e-15, max_step: period, min_step: 1e-18 };
        let (mut x, mut u) = (x0, 0.0);
        for pair in run.trace.records.windows(2) {
            let uc = pair[0].u_c;
            let mut z = [x[0], x[1], u];
            dormand_prince(
                |_, z, dz| {
                    let dx = plant.vector_field(&SVector::from([z[0], z[1]]), z[2]);
                    dz[0] = dx[0];
                    dz[1] = dx[1];
                    dz[2] = actuator.rate(z[2], uc);
                },
                pair[0].t,
                pair[1].t,
                &mut z,
                &tight,
                |_, _| true,
            )
            .expect("the reference integrates");
            (x, u) = ([z[0], z[1]], z[2]);
            let got = &pair[1];
            prop_assert!((got.x[0] - x[0]).abs() < 1e-6 && (got.x[1] - x[1]).abs() < 1e-6,
                "t = {}: x {:?} against {x:?}", got.t, got.x);
            prop_assert!((got.u - u).abs() < 1e-6, "t = {}: u {} against {u}", got.t, got.u);
        }
    }
}
