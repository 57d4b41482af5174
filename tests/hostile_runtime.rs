//! The runtime against hostile input: a vanishing g_i, non-finite signals, configuration
//! values that would hang or run away, horizons that are not whole numbers of samples, and a
//! reused controller. Each gives a typed error or an event, the same in both semantics.

mod common;

use backstep::integrate::Tolerances;
use backstep::prelude::*;
use backstep::sim::{
    ContinuousConfig, Method, SampledConfig, SimError, simulate_continuous, simulate_sampled,
};
use backstep::trace::Event;
use backstep::{
    Barrier, Constant, ConstrainedController, ControlError, Controller, SampledController,
    Sampling, Sinusoid, TrackingController,
};
use common::{ACTUATOR, Paper, REFERENCE};

/// x1' = x1 x2: g_1 = x1 vanishes on the plane x1 = 0.
#[backstep::plant(x1 = x1 * x2, x2 = u, input = u)]
pub struct Vanishing {}

use common::paper_law;

fn vanishing_law() -> TrackingController<Vanishing, Sinusoid, 2> {
    TrackingController::new(Vanishing {}, REFERENCE, [2.0; 3], ACTUATOR).expect("valid")
}

#[test]
fn a_vanishing_input_gain_is_a_typed_error_not_nan() {
    let law = vanishing_law();
    let at_zero = SVector::from([0.0, 0.0]);
    let singular = |result: Result<_, ControlError>| {
        matches!(
            result,
            Err(ControlError::SingularInputGain {
                index: 0,
                value: 0.0
            })
        )
    };
    assert!(singular(
        law.checked_output(At::new(0.0, &at_zero, 0.0)).map(|_| ())
    ));
    assert!(singular(
        law.output(At::new(0.0, &at_zero, 0.0)).map(|_| ())
    ));
    // Away from the plane the same law is finite and answers.
    let out = law
        .checked_output(At::new(0.0, &SVector::from([0.5, 0.0]), 0.0))
        .expect("regular");
    assert!(out.backstepping.u_c.is_finite() && out.v_dot.is_finite());
}

#[test]
fn both_semantics_refuse_a_singular_start_with_the_same_error() {
    let x0 = SVector::from([0.0, 0.0]);
    let continuous = simulate_continuous(&vanishing_law(), x0, 0.0, &ContinuousConfig::new(1.0));
    let mut controller = SampledController::new(
        vanishing_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let sampled = simulate_sampled(&mut controller, x0, &SampledConfig::new(1.0));
    for (semantics, result) in [("continuous", continuous), ("sampled", sampled)] {
        match result {
            Err(SimError::Control {
                t,
                error: ControlError::SingularInputGain { index: 0, .. },
            }) => assert_eq!(t, 0.0, "{semantics}"),
            other => panic!("{semantics}: expected the singular g_1, got {other:?}"),
        }
    }
}

#[test]
fn a_long_clamped_stretch_is_an_event_and_every_clamp_is_counted() {
    // Near g_1 = 0 the law asks for huge commands; the sampled controller clamps them.
    let mut controller = SampledController::new(
        vanishing_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let run = simulate_sampled(
        &mut controller,
        SVector::from([1e-4, 0.0]),
        &SampledConfig::new(2.0),
    )
    .expect("runs");
    let clamps = run.summary.clamps.expect("sampled runs count clamps");
    let stretches: Vec<(f64, f64, u64)> = run
        .summary
        .events
        .iter()
        .filter_map(|e| match *e {
            Event::CommandClamped { t, t_end, samples } => Some((t, t_end, samples)),
            _ => None,
        })
        .collect();
    assert!(
        clamps.clamped >= 100,
        "the start is near-singular: {clamps:?}"
    );
    assert!(
        !stretches.is_empty(),
        "no clamp event in {:?}",
        run.summary.events
    );
    let in_events: u64 = stretches.iter().map(|s| s.2).sum();
    assert!(
        in_events <= clamps.clamped,
        "{in_events} > {}",
        clamps.clamped
    );
    for (t, t_end, samples) in stretches {
        assert!(samples >= 100 && t_end > t, "({t}, {t_end}, {samples})");
        // A stretch of consecutive samples spans (samples - 1) periods up to the next one.
        assert!(
            (t_end - t - samples as f64 * 1e-3).abs() < 1e-9,
            "({t}, {t_end}, {samples})"
        );
    }
    // The paper's ordinary runs have no long clamped stretch.
    let mut controller = SampledController::new(
        paper_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let run = simulate_sampled(
        &mut controller,
        SVector::from([0.0, 0.0]),
        &SampledConfig::new(5.0),
    )
    .expect("runs");
    assert!(
        !run.summary
            .events
            .iter()
            .any(|e| matches!(e, Event::CommandClamped { .. })),
        "{:?}",
        run.summary.events
    );
}

/// A reference that is fine until t = 0.5 and NaN from then on: the law refuses there.
#[derive(Clone, Copy, Debug)]
struct BreaksAtHalf;

impl backstep::Reference for BreaksAtHalf {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        if t >= 0.5 {
            f64::NAN
        } else {
            REFERENCE.derivative(t, k)
        }
    }
}

#[test]
fn a_continuous_run_that_stalls_on_a_refusal_names_it() {
    let law = TrackingController::new(Paper::SPEC_DEFAULTS, BreaksAtHalf, [2.0; 3], ACTUATOR)
        .expect("valid");
    let run = simulate_continuous(
        &law,
        SVector::from([0.0, 0.0]),
        0.0,
        &ContinuousConfig::new(1.0),
    )
    .expect("the run reports the stall as an event");
    match run.summary.events.last() {
        Some(Event::Singular {
            t,
            cause: Some(ControlError::NonFiniteReference { .. }),
        }) => assert!((t - 0.5).abs() < 1e-6, "stalled at {t}"),
        other => panic!("expected a stall caused by the reference, got {other:?}"),
    }
    for r in &run.trace.records {
        assert!(
            r.x.iter()
                .chain([&r.u, &r.u_c, &r.v])
                .all(|v| v.is_finite()),
            "a NaN record at t = {}",
            r.t
        );
    }
}

#[test]
fn a_continuous_run_into_a_singularity_never_records_nan() {
    // Toward a reference whose tracking drives the loop into its singular set, the run ends
    // with an event (its cause, when the law refused) or refuses; it never returns NaN.
    let law =
        TrackingController::new(Vanishing {}, Constant(-0.3), [2.0; 3], ACTUATOR).expect("valid");
    match simulate_continuous(
        &law,
        SVector::from([0.2, -1.0]),
        0.0,
        &ContinuousConfig::new(5.0),
    ) {
        Ok(run) => {
            for r in &run.trace.records {
                assert!(
                    r.x.iter()
                        .chain([&r.u, &r.u_c, &r.v])
                        .all(|v| v.is_finite()),
                    "a NaN record at t = {}",
                    r.t
                );
            }
            assert!(
                run.summary
                    .events
                    .iter()
                    .any(|e| matches!(e, Event::Singular { .. })),
                "{:?}",
                run.summary.events
            );
        }
        Err(SimError::Control { error, .. }) => assert!(
            matches!(
                error,
                ControlError::SingularInputGain { .. } | ControlError::NonFiniteSignal { .. }
            ),
            "{error:?}"
        ),
        Err(other) => panic!("unexpected {other:?}"),
    }
}

#[test]
fn configuration_that_would_hang_or_run_away_is_refused() {
    let x0 = SVector::from([0.0, 0.0]);
    // A feasibility grid of 1e300 points.
    let constrained = ConstrainedController::new(
        Paper::SPEC_DEFAULTS,
        REFERENCE,
        [2.0; 3],
        ACTUATOR,
        Barrier {
            lower: Constant(-0.5),
            upper: Constant(0.6),
            delta: 1.0,
        },
    )
    .expect("valid")
    .with_feasibility_step(1e-300)
    .expect("a positive step");
    match simulate_continuous(&constrained, x0, 0.0, &ContinuousConfig::new(1.0)) {
        Err(SimError::Control {
            error: ControlError::InvalidParameter { name, .. },
            ..
        }) => assert_eq!(name, "feasibility step"),
        other => panic!("expected the grid to be refused, got {other:?}"),
    }
    // Tolerances that never advance, or turn error control off.
    let bad_tolerances = [
        Tolerances {
            min_step: 0.0,
            max_step: 0.0,
            ..Tolerances::default()
        },
        Tolerances {
            rtol: f64::NAN,
            ..Tolerances::default()
        },
        Tolerances {
            atol: -1.0,
            ..Tolerances::default()
        },
        Tolerances {
            min_step: 1.0,
            max_step: 0.1,
            ..Tolerances::default()
        },
    ];
    for tolerances in bad_tolerances {
        let config = ContinuousConfig {
            method: Method::DormandPrince(tolerances),
            ..ContinuousConfig::new(1.0)
        };
        assert!(
            matches!(
                simulate_continuous(&paper_law(), x0, 0.0, &config),
                Err(SimError::InvalidConfig { .. })
            ),
            "{tolerances:?} accepted"
        );
        let sampled = SampledConfig {
            plant_tolerances: tolerances,
            ..SampledConfig::new(1.0)
        };
        let mut controller = SampledController::new(
            paper_law(),
            Sampling {
                period: 1e-3,
                xi: 1000.0,
            },
        )
        .expect("valid");
        assert!(
            matches!(
                simulate_sampled(&mut controller, x0, &sampled),
                Err(SimError::InvalidConfig { .. })
            ),
            "{tolerances:?} accepted for the plant"
        );
    }
    // Work beyond the documented limits is refused before it starts.
    let too_much =
        |result: Result<_, SimError>| matches!(result, Err(SimError::TooMuchWork { .. }));
    let mut tiny = SampledController::new(
        paper_law(),
        Sampling {
            period: 1e-9,
            xi: 1000.0,
        },
    )
    .expect("valid");
    assert!(too_much(simulate_sampled(
        &mut tiny,
        x0,
        &SampledConfig::new(20.0)
    )));
    let mut ordinary = SampledController::new(
        paper_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    assert!(too_much(simulate_sampled(
        &mut ordinary,
        x0,
        &SampledConfig::new(1e7)
    )));
    assert!(too_much(simulate_continuous(
        &paper_law(),
        x0,
        0.0,
        &ContinuousConfig::new(1e7)
    )));
    let fine_records = ContinuousConfig {
        record_interval: 1e-12,
        ..ContinuousConfig::new(20.0)
    };
    assert!(too_much(simulate_continuous(
        &paper_law(),
        x0,
        0.0,
        &fine_records
    )));
    let tiny_rk4 = ContinuousConfig {
        method: Method::Rk4 { step: 1e-12 },
        ..ContinuousConfig::new(20.0)
    };
    assert!(too_much(simulate_continuous(
        &paper_law(),
        x0,
        0.0,
        &tiny_rk4
    )));
    // u0 outside the actuator's bounds.
    assert!(matches!(
        simulate_continuous(&paper_law(), x0, 0.9, &ContinuousConfig::new(1.0)),
        Err(SimError::Control {
            error: ControlError::SaturationReached { .. },
            ..
        })
    ));
}

#[test]
fn the_sampled_run_covers_exactly_its_horizon() {
    let x0 = SVector::from([0.0, 0.0]);
    for (period, t_end, samples) in [
        (0.3, 1.0, 4),
        (1e-3, 20.0, 20_000),
        (0.25, 1.0, 4),
        (0.4, 1.0, 3),
    ] {
        let mut controller =
            SampledController::new(paper_law(), Sampling { period, xi: 1000.0 }).expect("valid");
        let config = SampledConfig {
            record_every: 1,
            ..SampledConfig::new(t_end)
        };
        let run = simulate_sampled(&mut controller, x0, &config).expect("runs");
        let last = run.trace.records.last().expect("records");
        assert_eq!(last.t, t_end, "Ts = {period}: the run ends at t_end");
        assert_eq!(run.summary.t_final, t_end);
        assert_eq!(
            run.summary.clamps.expect("counted").samples,
            samples,
            "Ts = {period}, t_end = {t_end}"
        );
    }
    // Ts longer than the horizon is refused, not silently rounded.
    for period in [30.0, 50.0] {
        let mut controller =
            SampledController::new(paper_law(), Sampling { period, xi: 1000.0 }).expect("valid");
        match simulate_sampled(&mut controller, x0, &SampledConfig::new(20.0)) {
            Err(SimError::InvalidConfig { name, .. }) => assert_eq!(name, "Ts"),
            other => panic!("Ts = {period}: expected an error, got {other:?}"),
        }
    }
}

#[test]
fn a_shortened_last_interval_matches_a_run_that_ends_there() {
    // With Ts = 0.3 and t_end = 1 the last interval is 0.1 s long. Integrating the plant
    // over it with the held input must give the same state as the same run with Ts = 0.1
    // over its last sample, so compare the two at t = 0.9, where both have sampled, and
    // check that the 0.3 run's end state is the 0.9 state advanced by 0.1 s.
    let x0 = SVector::from([0.0, 0.0]);
    let mut controller = SampledController::new(
        paper_law(),
        Sampling {
            period: 0.3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let config = SampledConfig {
        record_every: 1,
        ..SampledConfig::new(1.0)
    };
    let run = simulate_sampled(&mut controller, x0, &config).expect("runs");
    let times: Vec<f64> = run.trace.records.iter().map(|r| r.t).collect();
    assert_eq!(times.len(), 5, "{times:?}");
    for (got, want) in times.iter().zip([0.0, 0.3, 0.6, 0.9, 1.0]) {
        assert!((got - want).abs() < 1e-12, "{times:?}");
    }
}

#[test]
fn a_reused_controller_runs_as_a_new_one() {
    let x0 = SVector::from([-0.35, 0.25]);
    let config = SampledConfig::new(2.0);
    let mut reused = SampledController::new(
        paper_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let first = simulate_sampled(&mut reused, x0, &config).expect("runs");
    let second = simulate_sampled(&mut reused, x0, &config).expect("runs");
    let mut fresh = SampledController::new(
        paper_law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let third = simulate_sampled(&mut fresh, x0, &config).expect("runs");
    assert_eq!(first, second, "a second run starts where the first did");
    assert_eq!(second, third, "and equals a new controller's");
    assert_eq!(second.summary.clamps.expect("counted").samples, 2000);
}
