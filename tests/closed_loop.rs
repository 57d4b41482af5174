//! Closed-loop behaviour of generated laws with the runtime: the input bound in sampled
//! time, what the continuous-time law does at the bounds, the integrators, and the errors.

mod common;

use backstep::integrate::Tolerances;
use backstep::prelude::*;
use backstep::sim::{
    ContinuousConfig, EventPolicy, Method, SampledConfig, simulate_continuous, simulate_sampled,
};
use backstep::trace::Event;
use backstep::{
    Barrier, ControlError, Controller, SampledController, Sampling, Sinusoid, TrackingController,
};
use common::{ACTUATOR, Paper, REFERENCE};

use common::paper_law as law;

#[test]
fn sampled_control_keeps_u_inside_theorem1_interval_for_every_paper_scenario() {
    for x0 in [[0.0, 0.0], [-0.35, 0.25], [1.25, -0.15]] {
        let mut controller = SampledController::new(
            law(),
            Sampling {
                period: 1e-3,
                xi: 1000.0,
            },
        )
        .expect("valid");
        let backstep::Interval { lo, hi } = controller.input_interval();
        let config = SampledConfig {
            record_every: 1,
            ..SampledConfig::new(20.0)
        };
        let run = simulate_sampled(&mut controller, SVector::from(x0), &config).expect("runs");
        assert!(run.summary.u_within_bounds, "{x0:?}");
        for r in &run.trace.records {
            assert!(
                r.u >= lo && r.u <= hi,
                "{x0:?}: u = {} outside [{lo}, {hi}] at t = {}",
                r.u,
                r.t
            );
            assert!(r.u_c.abs() <= 1000.0);
        }
        // Every clamp is counted, and only clamps.
        let stats = run.summary.clamps.expect("sampled runs count clamps");
        let clamped_records = run
            .trace
            .records
            .iter()
            .filter(|r| r.u_c != r.u_c_requested)
            .count() as u64;
        assert_eq!(stats.clamped, clamped_records, "{x0:?}");
        assert!(
            stats.largest_requested
                >= run
                    .trace
                    .records
                    .iter()
                    .map(|r| r.u_c_requested.abs())
                    .fold(0.0, f64::max)
        );
        assert!(
            run.summary.err_final < 1e-3,
            "{x0:?}: tracks, |e(T)| = {}",
            run.summary.err_final
        );
    }
}

#[test]
fn the_continuous_law_crosses_the_input_bound_from_c2_and_says_when() {
    let run = simulate_continuous(
        &law(),
        SVector::from([-0.35, 0.25]),
        0.0,
        &ContinuousConfig::new(20.0),
    )
    .expect("runs");
    assert!(!run.summary.u_within_bounds);
    let first = run.summary.events.first().expect("an event");
    match *first {
        Event::InputBoundCrossed { t, bound, .. } => {
            assert_eq!(bound, -0.5);
            assert!((1.0..1.3).contains(&t), "crossing at {t}");
            // At the reported time u is at the bound, to the accuracy of the interpolation.
            let r = run
                .trace
                .records
                .iter()
                .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
                .expect("records");
            assert!((r.u + 0.5).abs() < 0.01, "u = {} near t = {t}", r.u);
        }
        other => panic!("expected an input-bound crossing, got {other:?}"),
    }
}

#[test]
fn stopping_at_the_first_event_ends_the_run_there() {
    let config = ContinuousConfig {
        on_event: EventPolicy::Stop,
        ..ContinuousConfig::new(20.0)
    };
    let run =
        simulate_continuous(&law(), SVector::from([-0.35, 0.25]), 0.0, &config).expect("runs");
    assert_eq!(run.summary.events.len(), 1);
    assert!(
        run.summary.t_final < 1.3 && run.summary.t_final > 1.0,
        "{}",
        run.summary.t_final
    );
}

#[test]
fn from_c1_the_continuous_loop_stays_inside_and_converges() {
    let run = simulate_continuous(
        &law(),
        SVector::from([0.0, 0.0]),
        0.0,
        &ContinuousConfig::new(20.0),
    )
    .expect("runs");
    assert!(run.summary.events.is_empty(), "{:?}", run.summary.events);
    assert!(run.summary.u_within_bounds);
    assert!(
        run.summary.err_final < 1e-9,
        "|e(T)| = {}",
        run.summary.err_final
    );
    // V decays at least as fast as the smallest gain allows: V' <= -2 min k V.
    let v: Vec<(f64, f64)> = run.trace.records.iter().map(|r| (r.t, r.v)).collect();
    let (t0, v0) = v[0];
    for &(t, vt) in &v {
        assert!(
            vt <= v0 * (-4.0 * (t - t0)).exp() * (1.0 + 1e-6) + 1e-15,
            "V({t}) = {vt} decays slower than exp(-4t)"
        );
    }
}

#[test]
fn dormand_prince_and_rk4_agree_on_the_closed_loop() {
    let x0 = SVector::from([0.0, 0.0]);
    let tight = ContinuousConfig {
        method: Method::DormandPrince(Tolerances {
            rtol: 1e-11,
            atol: 1e-13,
            ..Tolerances::default()
        }),
        ..ContinuousConfig::new(5.0)
    };
    let rk4 = ContinuousConfig {
        method: Method::Rk4 { step: 1e-4 },
        ..ContinuousConfig::new(5.0)
    };
    let a = simulate_continuous(&law(), x0, 0.0, &tight).expect("runs");
    let b = simulate_continuous(&law(), x0, 0.0, &rk4).expect("runs");
    let (ra, rb) = (
        a.trace.records.last().expect("records"),
        b.trace.records.last().expect("records"),
    );
    assert!((ra.t - 5.0).abs() < 1e-12 && (rb.t - 5.0).abs() < 1e-9);
    for i in 0..2 {
        assert!(
            (ra.x[i] - rb.x[i]).abs() < 1e-8,
            "x{}: {} vs {}",
            i + 1,
            ra.x[i],
            rb.x[i]
        );
    }
    assert!((ra.u - rb.u).abs() < 1e-8);
}

#[test]
fn out_of_range_constants_are_typed_errors_naming_them() {
    let named = |result: Result<TrackingController<Paper, Sinusoid, 2>, ControlError>| match result
    {
        Err(ControlError::InvalidParameter { name, .. }) => name,
        other => panic!("expected an invalid parameter, got {other:?}"),
    };
    assert!(
        matches!(
            TrackingController::new(Paper::SPEC_DEFAULTS, REFERENCE, [2.0, 0.0, 2.0], ACTUATOR),
            Err(ControlError::InvalidGain {
                index: 1,
                value: 0.0
            })
        ),
        "a zero gain is named by its index"
    );
    assert_eq!(
        named(TrackingController::new(
            Paper::SPEC_DEFAULTS,
            REFERENCE,
            [2.0; 3],
            ActuatorParams {
                p1: -1.0,
                ..ACTUATOR
            }
        )),
        "p1"
    );
    assert_eq!(
        named(TrackingController::new(
            Paper::SPEC_DEFAULTS,
            REFERENCE,
            [2.0; 3],
            ActuatorParams {
                u_max: -0.1,
                ..ACTUATOR
            }
        )),
        "u_max"
    );
    assert!(matches!(
        SampledController::new(
            law(),
            Sampling {
                period: 0.0,
                xi: 1.0
            }
        ),
        Err(ControlError::InvalidParameter { name: "period", .. })
    ));
    assert!(matches!(
        SampledController::new(
            law(),
            Sampling {
                period: 1e-3,
                xi: f64::INFINITY
            }
        ),
        Err(ControlError::InvalidParameter { name: "xi", .. })
    ));
}

#[test]
fn the_continuous_law_refuses_at_the_bound_and_non_finite_inputs() {
    let law = law();
    let x = SVector::from([0.1, 0.0]);
    assert!(matches!(
        law.checked_output(At::new(0.0, &x, 0.75)),
        Err(ControlError::SaturationReached { .. })
    ));
    assert!(matches!(
        law.checked_output(At::new(0.0, &x, -0.5)),
        Err(ControlError::SaturationReached { .. })
    ));
    assert!(matches!(
        law.checked_output(At::new(0.0, &SVector::from([0.1, f64::NAN]), 0.0)),
        Err(ControlError::NonFiniteState { index: 1, .. })
    ));
    let bad_reference = TrackingController::new(
        Paper::SPEC_DEFAULTS,
        Sinusoid {
            amplitude: f64::NAN,
            ..REFERENCE
        },
        [2.0; 3],
        ACTUATOR,
    )
    .expect("valid");
    assert!(matches!(
        bad_reference.checked_output(At::new(0.0, &x, 0.0)),
        Err(ControlError::NonFiniteReference { order: 0, .. })
    ));
    let mut controller = SampledController::new(
        law.clone(),
        Sampling {
            period: 1e-3,
            xi: 10.0,
        },
    )
    .expect("valid");
    assert!(
        controller
            .step(0.0, &SVector::from([f64::INFINITY, 0.0]))
            .is_err()
    );
}

#[test]
fn csv_has_a_header_and_a_row_per_record() {
    let mut controller = SampledController::new(
        law(),
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let run = simulate_sampled(
        &mut controller,
        SVector::from([0.0, 0.0]),
        &SampledConfig::new(0.5),
    )
    .expect("runs");
    let mut csv = Vec::new();
    run.trace.write_csv(&mut csv).expect("writes");
    let text = String::from_utf8(csv).expect("utf-8");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&header[..6], ["t", "x1", "x2", "y", "yd", "u"]);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().expect("a number")).collect())
        .collect();
    assert_eq!(rows.len(), run.trace.records.len());
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let last = run.trace.records.last().expect("records");
    assert_eq!(rows.last().expect("rows")[0], last.t);
}

mod constrained {
    use super::*;
    use backstep::{Constant, ConstrainedController, Reference};

    const UPPER: Sinusoid = Sinusoid {
        offset: 0.6,
        amplitude: 0.1,
        frequency: 1.0,
        phase: std::f64::consts::FRAC_PI_2,
    };
    const LOWER: Sinusoid = Sinusoid {
        offset: -0.5,
        amplitude: 0.4,
        frequency: 1.0,
        phase: 0.0,
    };

    fn law() -> ConstrainedController<Paper, Sinusoid, Sinusoid, Sinusoid, 2> {
        ConstrainedController::new(
            Paper::SPEC_DEFAULTS,
            REFERENCE,
            [2.0; 3],
            ACTUATOR,
            Barrier {
                lower: LOWER,
                upper: UPPER,
                delta: 1.0,
            },
        )
        .expect("valid")
    }

    #[test]
    fn the_output_stays_inside_time_varying_bounds_in_both_semantics() {
        for x0 in [[0.0, 0.0], [-0.35, 0.35], [0.65, -0.32]] {
            let continuous =
                simulate_continuous(&law(), SVector::from(x0), 0.0, &ContinuousConfig::new(20.0))
                    .expect("runs");
            let mut controller = SampledController::new(
                law(),
                Sampling {
                    period: 1e-3,
                    xi: 1000.0,
                },
            )
            .expect("valid");
            let sampled = simulate_sampled(
                &mut controller,
                SVector::from(x0),
                &SampledConfig::new(20.0),
            )
            .expect("runs");
            for run in [&continuous, &sampled] {
                let margin = run
                    .summary
                    .min_output_margin
                    .expect("constrained runs report margins");
                assert!(margin > 0.0, "{x0:?}: margin {margin}");
                assert!(
                    !run.summary
                        .events
                        .iter()
                        .any(|e| matches!(e, Event::OutputBoundCrossed { .. }))
                );
                for r in &run.trace.records {
                    let backstep::Interval { lo, hi } = r.bounds.expect("bounds are recorded");
                    assert!(
                        lo < r.y() && r.y() < hi,
                        "{x0:?}: y = {} outside ({lo}, {hi}) at t = {}",
                        r.y(),
                        r.t
                    );
                    let backstep::Margins { upper, lower } =
                        r.margins.expect("margins are recorded");
                    assert!(
                        (upper - (hi - r.y())).abs() < 1e-15
                            && (lower - (r.y() - lo)).abs() < 1e-15
                    );
                }
            }
            assert!(sampled.summary.u_within_bounds, "{x0:?}");
        }
    }

    #[test]
    fn an_initial_output_outside_the_bounds_is_refused_with_its_values() {
        let result = simulate_continuous(
            &law(),
            SVector::from([0.8, 0.0]),
            0.0,
            &ContinuousConfig::new(20.0),
        );
        match result {
            Err(backstep::sim::SimError::Control {
                t,
                error: ControlError::OutputOutOfBounds { y, y_hi, .. },
            }) => {
                assert_eq!(t, 0.0);
                assert_eq!(y, 0.8);
                assert!((y_hi - 0.7).abs() < 1e-15);
            }
            other => panic!("expected an output-bound error, got {other:?}"),
        }
    }

    #[test]
    fn an_infeasible_reference_is_refused_naming_the_first_time() {
        // y_hi = 0.45 is below y_d = 0.2 + 0.3 sin t from t = asin(5/6) on.
        let law = ConstrainedController::new(
            Paper::SPEC_DEFAULTS,
            REFERENCE,
            [2.0; 3],
            ACTUATOR,
            Barrier {
                lower: Constant(-0.5),
                upper: Constant(0.45),
                delta: 1.0,
            },
        )
        .expect("valid");
        let mut controller = SampledController::new(
            law,
            Sampling {
                period: 1e-3,
                xi: 1000.0,
            },
        )
        .expect("valid");
        match simulate_sampled(
            &mut controller,
            SVector::from([0.0, 0.0]),
            &SampledConfig::new(20.0),
        ) {
            Err(backstep::sim::SimError::Control {
                t,
                error: ControlError::InfeasibleReference { y_d, y_hi, .. },
            }) => {
                let first = (5.0f64 / 6.0).asin();
                assert!(
                    t >= first && t < first + 1.5e-3,
                    "first infeasible sample at {t}, expected just after {first}"
                );
                assert!(y_d >= y_hi && y_hi == 0.45);
            }
            other => panic!("expected an infeasible reference, got {other:?}"),
        }
    }

    #[test]
    fn bad_delta_is_a_typed_error() {
        let result = ConstrainedController::new(
            Paper::SPEC_DEFAULTS,
            REFERENCE,
            [2.0; 3],
            ACTUATOR,
            Barrier {
                lower: LOWER,
                upper: UPPER,
                delta: 0.0,
            },
        );
        assert!(matches!(
            result,
            Err(ControlError::InvalidParameter { name: "delta", .. })
        ));
    }

    /// An upper bound that moves down but tells the law it stands still: its jet lies, so the
    /// barrier cannot keep the output below it, and the run must say so.
    struct LyingBound;

    impl Reference for LyingBound {
        fn derivative(&self, t: f64, k: usize) -> f64 {
            if k == 0 {
                (0.6 - 2.0 * t).max(0.05)
            } else {
                0.0
            }
        }
    }

    #[test]
    fn an_output_bound_crossing_is_detected_with_its_time() {
        let law = || {
            ConstrainedController::new(
                Paper::SPEC_DEFAULTS,
                Constant(0.0),
                [2.0; 3],
                ACTUATOR,
                Barrier {
                    lower: Constant(-0.5),
                    upper: LyingBound,
                    delta: 1.0,
                },
            )
            .expect("valid")
        };
        // Feasible: y_hi >= 0.05 > y_d = 0 > y_lo. The bound falls faster than the loop, held
        // for 50 ms at a time with |u_c| <= 5, can bring y down from 0.3.
        let mut controller = SampledController::new(
            law(),
            Sampling {
                period: 0.05,
                xi: 5.0,
            },
        )
        .expect("valid");
        let run = simulate_sampled(
            &mut controller,
            SVector::from([0.3, 0.0]),
            &SampledConfig::new(5.0),
        )
        .expect("runs");
        let crossing = run.summary.events.iter().find_map(|e| match *e {
            Event::OutputBoundCrossed { t, y, bound } => Some((t, y, bound)),
            _ => None,
        });
        let (t, y, bound) =
            crossing.unwrap_or_else(|| panic!("no crossing in {:?}", run.summary.events));
        assert!(y >= bound, "y = {y} at the upper bound {bound}");
        assert!(
            (bound - (0.6 - 2.0 * t).max(0.05)).abs() < 1e-12,
            "the bound at the reported time"
        );
        assert!(run.summary.t_final < t, "the run ends at the violation");
        assert!(run.summary.min_output_margin.expect("margins") <= 0.0);
        // In continuous time the same loop goes singular instead, and says so.
        let continuous = simulate_continuous(
            &law(),
            SVector::from([0.3, 0.0]),
            0.0,
            &ContinuousConfig::new(5.0),
        )
        .expect("runs");
        assert!(
            continuous
                .summary
                .events
                .iter()
                .any(|e| matches!(e, Event::Singular { .. } | Event::OutputBoundCrossed { .. }))
        );
    }
}

fn tracking_command_is_the_laws<P: TrackingLaw<N>, const N: usize>(
    plant: &P,
    point: &backstep_eval::Point,
) -> bool {
    let arguments = common::arguments::<P, N>(point);
    let full = plant.tracking(arguments.inputs());
    let lean = plant.tracking_command(arguments.inputs());
    lean.to_bits() == full.backstepping.u_c.to_bits()
}

fn constrained_command_is_the_laws<P: ConstrainedLaw<N>, const N: usize>(
    plant: &P,
    point: &backstep_eval::Point,
) -> bool {
    assert!(point.delta.is_some(), "constrained points have delta");
    let arguments = common::arguments::<P, N>(point);
    let (inputs, barrier) = (arguments.inputs(), arguments.barrier());
    let full = plant.constrained(inputs, barrier);
    let lean = plant.constrained_command(inputs, barrier);
    lean.to_bits() == full.backstepping.u_c.to_bits()
}

/// The command-only entry points compute the full laws' u_c bit for bit: every spec, both
/// laws, every CasADi fixture point. And a sampled run through `step_command` (what the
/// firmware calls) holds the same inputs as one through `step`.
#[test]
fn the_command_only_entry_points_are_the_laws_u_c() {
    for_each_plant!(|plant, stem| {
        let fixture = common::fixture(stem);
        for (i, fp) in fixture.points.iter().enumerate() {
            assert!(
                tracking_command_is_the_laws(&plant, &fp.point),
                "{stem} point {i}"
            );
        }
        for (i, fp) in fixture.constrained_points.iter().enumerate() {
            assert!(
                constrained_command_is_the_laws(&plant, &fp.point),
                "{stem} constrained point {i}"
            );
        }
    });

    let sampling = Sampling {
        period: 1e-3,
        xi: 1000.0,
    };
    let mut full = SampledController::new(law(), sampling).expect("valid");
    let mut lean = SampledController::new(law(), sampling).expect("valid");
    let config = SampledConfig {
        record_every: 1,
        actuator: backstep::sim::ActuatorSemantics::Filter,
        ..SampledConfig::new(2.0)
    };
    let mut reference = SampledController::new(law(), sampling).expect("valid");
    let run =
        simulate_sampled(&mut reference, SVector::from([-0.35, 0.25]), &config).expect("runs");
    for record in &run.trace.records[..run.trace.records.len() - 1] {
        let x = SVector::from_column_slice(&record.x);
        let a = full.step(record.t, &x).expect("steps");
        let b = lean.step_command(record.t, &x).expect("steps");
        assert_eq!(
            (a.u.to_bits(), a.u_c.to_bits(), a.clamped),
            (b.u.to_bits(), b.u_c.to_bits(), b.clamped),
            "t = {}",
            record.t
        );
    }
    assert_eq!(full.stats(), lean.stats());
    assert!(
        full.stats().clamped > 0,
        "the run clamps, so the clamp is compared too"
    );
}
