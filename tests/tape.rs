//! The run-time evaluator (`Tape`) against the generated code: every spec, both laws, at the
//! CasADi fixture points. The tape is compiled from the schedule the generated function is
//! printed from and calls the same math, so it agrees to 1e-12 (issue 9's target), and in
//! fact bit for bit.

mod common;

use backstep_design::{LawKind, Point, Signal, SignalValues, Tape};

/// The signals of the `eval` contract, from a tape run at a point.
fn tape_signals(tape: &Tape, design: &backstep_design::Design, point: &Point) -> SignalValues {
    let mut registers = vec![0.0; tape.registers()];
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
        rho: get(Signal::Rho),
        u_c: get(Signal::Uc),
        v: get(Signal::Lyapunov),
        v_dot: get(Signal::LyapunovRate),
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
        assert!(tracking.registers() < constrained.registers());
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
    use backstep_design::internals::dag::Var;
    assert!(tracking.leaves().contains(&Var::State(0)));
    assert!(!tracking.leaves().contains(&Var::Delta));
    assert!(constrained.leaves().contains(&Var::Delta));
    assert!(constrained.leaves().contains(&Var::Lower(1)));
    assert_eq!(tracking.law(), LawKind::Tracking);
    // The constrained law's own signals are there, the tracking law has none of them.
    let registers = vec![0.0; tracking.registers()];
    assert_eq!(tracking.signal(&registers, Signal::Zeta), None);
    assert!(
        constrained
            .outputs()
            .iter()
            .any(|(s, _)| *s == Signal::Zeta)
    );
}
