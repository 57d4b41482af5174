//! The sides of the benchmark compute the same u_c: the generated Rust, backstep's generated
//! C (checked and unchecked, one point from Rust and a batch from the loop in C, bit for bit
//! alike) and CasADi's C, both laws of every benchmarked spec, at every fixture point, to
//! 1e-10 relative.

use backstep::prelude::*;
use backstep_bench::{
    CasadiError, CasadiLaw, Chain8, GeneratedC, GeneratedCError, Paper, RustArguments, SixthOrder,
};
use backstep_design::LawKind;

fn agree<P, const N: usize, const J: usize, const K: usize>(stem: &str, plant: &P)
where
    P: TrackingLaw<N, Jet = [f64; J], Gains = [f64; K]> + ConstrainedLaw<N>,
{
    for (law, name) in [
        (LawKind::Tracking, "tracking"),
        (LawKind::Constrained, "constrained"),
    ] {
        let mut casadi = CasadiLaw::new(&format!("{stem}_{name}_uc")).expect("laws.c has it");
        let generated = GeneratedC::new(stem).expect("build.rs compiles it");
        let params = backstep_bench::spec_parameters(stem);
        let points = backstep_bench::fixture_points(stem, law);
        assert!(points.len() >= 10, "{stem}: too few points");
        // The bench's timed path, the loop in C, gives each call's own value.
        let batch = casadi.prepare_batch(&points).expect("the law's sizes");
        let mut in_c = vec![f64::NAN; points.len()];
        casadi.evaluate_in_c(&batch, &mut in_c).expect("evaluates");
        let constrained = law == LawKind::Constrained;
        let ours_in_c = |checked: bool| {
            let arguments = (points.iter())
                .map(|p| generated.arguments(p, &params).expect("the spec's sizes"))
                .collect();
            let batch = generated.batch(arguments).expect("the spec's sizes");
            let mut out = vec![f64::NAN; points.len()];
            (generated.evaluate_in_c(&batch, constrained, checked, &mut out))
                .expect("inside the domain");
            out
        };
        let (checked_in_c, unchecked_in_c) = (ours_in_c(true), ours_in_c(false));
        for (i, point) in points.iter().enumerate() {
            let arguments = RustArguments::<N, J, K>::new(point).expect("the law's sizes");
            let rust = arguments.command(plant, law);
            let call = casadi.prepare(point).expect("the law's sizes");
            let c = casadi.evaluate(&call).expect("evaluates");
            assert_eq!(
                c.to_bits(),
                in_c[i].to_bits(),
                "{stem} {name} point {i}: the C loop"
            );
            let arguments = generated
                .arguments(point, &params)
                .expect("the spec's sizes");
            let ours = generated
                .command(&arguments, constrained)
                .expect("inside the domain");
            let unchecked = generated
                .command_unchecked(&arguments, constrained)
                .expect("the spec's sizes");
            assert_eq!(
                unchecked.to_bits(),
                ours.to_bits(),
                "{stem} {name} point {i}: the unchecked C is the checked C's command"
            );
            for (path, value) in [
                ("checked", checked_in_c[i]),
                ("unchecked", unchecked_in_c[i]),
            ] {
                assert_eq!(
                    value.to_bits(),
                    ours.to_bits(),
                    "{stem} {name} point {i}: the loop in C, {path}"
                );
            }
            for (side, value) in [("CasADi C", c), ("generated C", ours)] {
                let scale = rust.abs().max(value.abs()).max(1e-300);
                assert!(
                    (rust - value).abs() <= 1e-10 * scale,
                    "{stem} {name} point {i}: Rust {rust}, {side} {value}"
                );
            }
        }
    }
}

#[test]
fn generated_rust_and_casadi_c_compute_the_same_command() {
    // The harness guard's function takes the paper tracking law's inputs and does nothing.
    let mut empty = CasadiLaw::new(backstep_bench::HARNESS_EMPTY).expect("harness.c has it");
    for point in backstep_bench::fixture_points("paper", LawKind::Tracking) {
        let call = empty
            .prepare(&point)
            .expect("the paper tracking law's sizes");
        assert_eq!(empty.evaluate(&call), Ok(0.0));
    }
    agree("paper", &Paper::SPEC_DEFAULTS);
    agree("sixth_order", &SixthOrder::SPEC_DEFAULTS);
    agree("chain8", &Chain8);
}

/// A point of another spec is refused by its input lengths, never read out of bounds.
#[test]
fn a_point_of_the_wrong_shape_is_an_error() {
    let mut casadi = CasadiLaw::new("paper_tracking_uc").expect("laws.c has it");
    let point = &backstep_bench::fixture_points("sixth_order", LawKind::Tracking)[0];
    let error = casadi.prepare(point).err().expect("refused");
    assert!(
        matches!(
            error,
            CasadiError::Input {
                input: 0,
                wanted: 2,
                got: 6,
                ..
            }
        ),
        "{error}"
    );
    assert!(matches!(
        CasadiLaw::new("no_such_law"),
        Err(CasadiError::Unknown(_))
    ));
    // A call prepared for one function is refused by another, though the lengths match.
    let mut sixth = CasadiLaw::new("sixth_order_tracking_uc").expect("laws.c has it");
    let call = sixth.prepare(point).expect("its own sizes");
    assert!(matches!(
        casadi.evaluate(&call),
        Err(CasadiError::Foreign {
            name: "paper_tracking_uc",
            prepared: "sixth_order_tracking_uc"
        })
    ));
    assert!(sixth.evaluate(&call).is_ok());
    // The generated C's arguments are checked against the spec's sizes, and arguments of
    // one spec are refused by another's law.
    let paper = GeneratedC::new("paper").expect("built");
    let sixth = GeneratedC::new("sixth_order").expect("built");
    assert!(matches!(
        paper.arguments(point, &[0.1]),
        Err(GeneratedCError::Length {
            name: "x",
            got: 6,
            wanted: 2
        })
    ));
    let arguments = sixth.arguments(point, &[0.3]).expect("its own sizes");
    assert!(matches!(
        paper.command(&arguments, false),
        Err(GeneratedCError::Length { .. })
    ));
    assert!(matches!(
        paper.command_unchecked(&arguments, true),
        Err(GeneratedCError::Length { .. })
    ));
    assert!(matches!(
        GeneratedC::new("no_such_spec"),
        Err(GeneratedCError::Unknown(_))
    ));
    // A batch is checked as a point is, and its output's length against its own.
    assert!(matches!(
        paper.batch(vec![sixth.arguments(point, &[0.3]).expect("its own sizes")]),
        Err(GeneratedCError::Length { name: "x", .. })
    ));
    let batch = sixth.batch(vec![arguments]).expect("its own sizes");
    assert!(matches!(
        paper.evaluate_in_c(&batch, false, false, &mut [0.0]),
        Err(GeneratedCError::Length { name: "x", .. })
    ));
    assert!(matches!(
        sixth.evaluate_in_c(&batch, false, false, &mut [0.0, 0.0]),
        Err(GeneratedCError::Length {
            name: "out",
            got: 2,
            wanted: 1
        })
    ));
    assert!(
        sixth
            .evaluate_in_c(&batch, false, false, &mut [0.0])
            .is_ok()
    );
}

/// The block bench's two sides: the generated Rust of the arm's laws and CasADi's C of
/// them compute the same u_c at every block fixture point, to 1e-10 relative.
#[test]
fn the_block_sides_of_the_benchmark_agree() {
    use backstep_bench::{Arm2, BlockArguments, CasadiBlockLaw};
    let arm = Arm2::SPEC_DEFAULTS;
    for law in [LawKind::Tracking, LawKind::Constrained] {
        let mut casadi =
            CasadiBlockLaw::new(&format!("arm2_{}_uc", law.name())).expect("block_laws.c has it");
        assert_eq!(casadi.output_length(), 2);
        let points = backstep_bench::block_fixture_points("arm2", law);
        assert!(points.len() >= 10);
        for (i, point) in points.iter().enumerate() {
            let arguments = BlockArguments::<4, 2, 4, 6>::new(point).expect("the arm's sizes");
            let rust = arguments.command(&arm, law);
            let call = casadi.prepare(point).expect("the law's sizes");
            let mut c = [f64::NAN; 2];
            casadi.evaluate(&call, &mut c).expect("evaluates");
            for (a, b) in rust.iter().zip(&c) {
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "arm2 {law} point {i}: Rust {a}, CasADi {b}"
                );
            }
        }
    }
}
