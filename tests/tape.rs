//! The run-time evaluator (`Tape`) against the generated code: every spec, both laws, at the
//! CasADi fixture points. The tape is compiled from the schedule the generated function is
//! printed from and calls the same math, so it agrees to 1e-12 (issue 9's target), and in
//! fact bit for bit.

mod common;

use backstep::prelude::*;
use backstep_design::{LawKind, Signal};
use backstep_eval::{
    Evaluation, MAX_DYNAMIC_ORDER, Point, SignalValues, Tape, TapePlant, Tapes, with_order,
};
use std::sync::Arc;

/// The signals of the `eval` contract, from a tape run at a point.
fn tape_signals(tape: &Tape, design: &backstep_design::Design, point: &Point) -> SignalValues {
    let mut registers = tape.registers();
    tape.run(&mut registers, |var| {
        point.leaf(design, var).expect("every leaf has a value")
    });
    let n = point.x.len();
    let get = |signal| {
        tape.signal(&registers, signal)
            .expect("the law has the signal")
    };
    let vector = |entry: fn(usize) -> Signal| (0..n).map(|i| get(entry(i))).collect();
    SignalValues {
        phi: vector(Signal::Phi),
        eta: vector(Signal::Eta),
        eta_dot: vector(Signal::EtaDot),
        rho: get(Signal::Rho(0)),
        u_c: get(Signal::Uc(0)),
        v: get(Signal::Lyapunov),
        v_dot: get(Signal::LyapunovRate),
        theta_hat_dot: None,
    }
}

#[test]
fn the_tape_agrees_with_the_generated_code_on_every_spec_and_both_laws() {
    let mut bit_identical = 0usize;
    let mut compared = 0usize;
    for_each_plant!(|plant, stem| {
        let design = common::design(stem);
        let fixture = common::fixture(stem);
        let tracking = Tape::compile(&design, LawKind::Tracking);
        let constrained = Tape::compile(&design, LawKind::Constrained);
        assert!(tracking.instruction_count() < constrained.instruction_count());
        for (i, fp) in fixture.points.iter().enumerate() {
            let got = tape_signals(&tracking, &design, &fp.point);
            let want = common::generated_signals(&plant, &fp.point);
            common::assert_signals_close(&format!("{stem} point {i} (tape)"), &got, &want, 1e-12);
            bit_identical += usize::from(got == want);
            compared += 1;
        }
        for (i, fp) in fixture.constrained_points.iter().enumerate() {
            let got = tape_signals(&constrained, &design, &fp.point);
            let want = common::generated_constrained(&plant, &fp.point);
            common::assert_signals_close(
                &format!("{stem} constrained point {i} (tape)"),
                &got,
                &want,
                1e-12,
            );
            bit_identical += usize::from(got == want);
            compared += 1;
        }
    });
    // Same operations in the same order through the same math: the same floats.
    assert_eq!(
        bit_identical, compared,
        "the tape and the generated code differ in some bit"
    );
}

#[test]
fn the_tape_reads_the_leaves_its_law_needs() {
    let design = common::design("paper");
    let tracking = Tape::compile(&design, LawKind::Tracking);
    let constrained = Tape::compile(&design, LawKind::Constrained);
    use backstep_design::internals::Var;
    assert!(tracking.leaves().contains(&Var::State(0)));
    assert!(!tracking.leaves().contains(&Var::Delta(0)));
    assert!(constrained.leaves().contains(&Var::Delta(0)));
    assert!(constrained.leaves().contains(&Var::Lower(0, 1)));
    assert_eq!(tracking.law(), Some(LawKind::Tracking));
    // The constrained law's own signals are there, the tracking law has none of them.
    let registers = tracking.registers();
    assert_eq!(tracking.signal(&registers, Signal::Zeta), None);
    assert!(constrained.signals().contains(&Signal::Zeta));
}

/// f, g and the vector field of a plant at a point, flat, the field twice: by value and
/// into a slice (the integrators' entry point).
fn plant_functions<P: Plant<N>, const N: usize>(plant: &P, point: &Point) -> Vec<f64> {
    let x = SVector::<f64, N>::from_column_slice(&point.x);
    let mut values: Vec<f64> = plant.drift(&x).iter().copied().collect();
    values.extend(plant.input_gain(&x).iter());
    values.extend(plant.vector_field(&x, point.u).iter());
    let mut into = [f64::NAN; N];
    plant.vector_field_into(x.as_slice(), point.u, &mut into);
    values.extend(into);
    values
}

/// A law's signals and the plant's functions at a point, through a `TapePlant` of the
/// spec's order with the spec's parameter values, reached by the run-time order dispatch.
fn through_tape_plant(
    tapes: &Arc<Tapes>,
    law: LawKind,
    point: &Point,
) -> (SignalValues, f64, Vec<f64>) {
    let parameters = tapes
        .parameter_defaults()
        .iter()
        .map(|p| p.expect("the spec gives every parameter"))
        .collect();
    with_order!(
        tapes.order(),
        |N, J, G| {
            let plant = TapePlant::<N, J, G>::new(Arc::clone(tapes), parameters)
                .expect("sizes and parameters fit");
            let signals = match law {
                LawKind::Tracking => common::generated_signals(&plant, point),
                LawKind::Constrained => common::generated_constrained(&plant, point),
            };
            let command = common::command_only(&plant, point, law);
            (signals, command, plant_functions(&plant, point))
        },
        unreachable!("the specs have orders up to {MAX_DYNAMIC_ORDER}")
    )
}

/// The dynamic path, as `backstep simulate` runs it: a `TapePlant` through the runtime's
/// traits gives the generated plant's f, g, vector field and both laws (whole, and u_c
/// alone), bit for bit, with its tapes compiled to native code and with the interpreter.
#[test]
fn a_tape_plant_is_the_generated_plant_through_the_runtime_traits() {
    for evaluation in [Evaluation::Native, Evaluation::Interpreted] {
        tape_plant_against_generated(evaluation);
    }
}

fn tape_plant_against_generated(evaluation: Evaluation) {
    for_each_plant!(|plant, stem| {
        let design = common::design(stem);
        let tapes = Arc::new(Tapes::with_evaluation(&design, evaluation));
        assert_eq!(
            tapes.evaluation(),
            evaluation,
            "this host compiles tapes natively"
        );
        let fixture = common::fixture(stem);
        let tracking = fixture
            .points
            .iter()
            .map(|fp| (LawKind::Tracking, &fp.point));
        let constrained =
            (fixture.constrained_points.iter()).map(|fp| (LawKind::Constrained, &fp.point));
        for (i, (law, point)) in tracking.chain(constrained).enumerate() {
            let (signals, command, functions) = through_tape_plant(&tapes, law, point);
            let want = match law {
                LawKind::Tracking => common::generated_signals(&plant, point),
                LawKind::Constrained => common::generated_constrained(&plant, point),
            };
            assert_eq!(signals, want, "{stem} {law:?} point {i} ({evaluation:?})");
            // The command tape is its own body (u_c's nodes only): the same bits.
            assert_eq!(
                command.to_bits(),
                common::command_only(&plant, point, law).to_bits(),
                "{stem} {law:?} point {i} ({evaluation:?}): u_c alone"
            );
            assert_eq!(
                command.to_bits(),
                want.u_c.to_bits(),
                "{stem} {law:?} point {i}"
            );
            assert_eq!(
                functions,
                plant_functions(&plant, point),
                "{stem} point {i}: f, g, x'"
            );
        }
    });
}

/// The order dispatch covers exactly 1..=MAX_DYNAMIC_ORDER, with the jets' and gains'
/// lengths that go with each order.
#[test]
fn the_order_dispatch_covers_its_documented_range() {
    for order in 0..=MAX_DYNAMIC_ORDER + 2 {
        let got = with_order!(order, |N, J, G| Some((N, J, G)), None);
        if (1..=MAX_DYNAMIC_ORDER).contains(&order) {
            assert_eq!(got, Some((order, order + 2, order + 1)));
        } else {
            assert_eq!(got, None, "order {order}");
        }
    }
}

/// A plant made for the wrong order, or with the wrong parameters, is refused.
#[test]
fn a_tape_plant_checks_its_sizes_and_parameters() {
    let tapes = Arc::new(Tapes::compile(&common::design("paper")));
    assert!(TapePlant::<3, 5, 4>::new(Arc::clone(&tapes), vec![0.1]).is_err());
    assert!(TapePlant::<2, 5, 3>::new(Arc::clone(&tapes), vec![0.1]).is_err());
    assert!(TapePlant::<2, 4, 3>::new(Arc::clone(&tapes), vec![]).is_err());
    let nan = TapePlant::<2, 4, 3>::new(Arc::clone(&tapes), vec![f64::NAN]);
    assert!(nan.unwrap_err().to_string().contains("`a`"));
    assert!(TapePlant::<2, 4, 3>::new(tapes, vec![0.1]).is_ok());
}

/// An adaptive law through a `TapePlant`, as the runtime's adaptive controllers call it
/// (theta_hat and Gamma as slices): every signal with theta_hat', and the command entry
/// point's u_c and theta_hat'.
fn adaptive_through_tape_plant(
    tapes: &Arc<Tapes>,
    law: LawKind,
    point: &Point,
) -> (SignalValues, (f64, Vec<f64>)) {
    let parameters: Vec<f64> = (tapes.parameter_defaults().iter())
        .map(|p| p.expect("the spec gives every parameter"))
        .collect();
    let nominal: Vec<f64> = tapes.unknowns().iter().map(|&i| parameters[i]).collect();
    let theta_hat = point.theta_hat.clone().unwrap_or(nominal);
    let gamma = point
        .adaptation
        .clone()
        .expect("an adaptive point has Gamma");
    let p = theta_hat.len();
    with_order!(
        tapes.order(),
        |N, J, G| {
            let plant = TapePlant::<N, J, G>::new(Arc::clone(tapes), parameters)
                .expect("sizes and parameters fit");
            assert_eq!(plant.estimate_count(), p);
            let x = SVector::<f64, N>::from_column_slice(&point.x);
            let (jet, gains) = (common::array(&point.y_d), common::array(&point.k));
            let actuator = common::actuator(point);
            let delta = point.delta.unwrap_or(f64::NAN);
            let (mut rates, mut command_rates) = (vec![f64::NAN; p], vec![f64::NAN; p]);
            let estimation = |rates| backstep::Estimation {
                theta_hat: &theta_hat,
                adaptation: &gamma,
                theta_hat_dot: rates,
            };
            let inputs = LawInputs {
                x: &x,
                u: point.u,
                reference: &jet,
                gains: &gains,
                actuator: &actuator,
            };
            let (b, v, v_dot, u_c) = match law {
                LawKind::Tracking => {
                    let e = estimation(&mut rates);
                    let s = plant.estimated_tracking(inputs, e);
                    let e = estimation(&mut command_rates);
                    let u_c = (plant).estimated_tracking_command(inputs, e);
                    (s.backstepping, s.v, s.v_dot, u_c)
                }
                LawKind::Constrained => {
                    let bounds = backstep::OutputBounds {
                        lower: common::array(&point.lo),
                        upper: common::array(&point.hi),
                    };
                    let barrier = BarrierInputs {
                        bounds: &bounds,
                        delta,
                    };
                    let e = estimation(&mut rates);
                    let s = (plant).estimated_constrained(inputs, barrier, e);
                    let e = estimation(&mut command_rates);
                    let u_c = (plant).estimated_constrained_command(inputs, barrier, e);
                    (s.backstepping, s.w, s.w_dot, u_c)
                }
            };
            let signals = SignalValues {
                phi: b.phi.iter().copied().collect(),
                eta: b.eta.iter().copied().collect(),
                eta_dot: b.eta_dot.iter().copied().collect(),
                rho: b.rho,
                u_c: b.u_c,
                v,
                v_dot,
                theta_hat_dot: Some(rates),
            };
            (signals, (u_c, command_rates))
        },
        unreachable!("the specs have orders up to {MAX_DYNAMIC_ORDER}")
    )
}

/// A `TapePlant` of an adaptive spec evaluates both adaptive laws as `backstep simulate`'s
/// adaptive controllers call them: every signal and theta_hat' to CasADi's fixtures within
/// 1e-10, natively and interpreted, and the command tapes' u_c and theta_hat' are the whole
/// laws' bit for bit.
#[test]
fn a_tape_plant_evaluates_the_adaptive_laws_to_casadi() {
    let mut checked = 0;
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        if !design.is_adaptive() {
            continue;
        }
        let fixture = common::fixture(stem);
        for evaluation in [Evaluation::Native, Evaluation::Interpreted] {
            let tapes = Arc::new(Tapes::with_evaluation(&design, evaluation));
            let tracking = (fixture.adaptive_points.iter())
                .map(|fp| (LawKind::Tracking, &fp.point, &fp.tracking));
            let constrained = (fixture.adaptive_constrained_points.iter())
                .map(|fp| (LawKind::Constrained, &fp.point, &fp.constrained));
            for (i, (law, point, want)) in tracking.chain(constrained).enumerate() {
                let what = format!("{stem} adaptive {law:?} point {i} ({evaluation:?})");
                let (got, (u_c, command_rates)) = adaptive_through_tape_plant(&tapes, law, point);
                common::assert_signals_close(&what, &got, want, 1e-10);
                let (got_rates, want_rates) = (
                    got.theta_hat_dot.clone().expect("rates"),
                    want.theta_hat_dot.clone().expect("the fixture's rates"),
                );
                for (k, (g, w)) in got_rates.iter().zip(&want_rates).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-10 * w.abs().max(1.0),
                        "{what}: theta_hat_dot_{} = {g:e}, CasADi {w:e}",
                        k + 1
                    );
                }
                assert_eq!(u_c.to_bits(), got.u_c.to_bits(), "{what}: u_c alone");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&command_rates),
                    bits(&got_rates),
                    "{what}: theta_hat' alone"
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 4 * 2 * 20,
        "every adaptive spec's points: {checked}"
    );
}
