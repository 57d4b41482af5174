//! The generated Rust of the block plants (several inputs, docs/mimo.md) against the
//! interpreter and the CasADi fixtures: every signal of both laws of every shipped block
//! spec, through the runtime's block traits, and the vector field against the plant's.

#[path = "block_generated/closed_loop.rs"]
mod closed_loop;

use backstep::BlockSignals;
use backstep::prelude::*;
use backstep_design::{Design, LawKind};
use backstep_eval::{
    BlockPoint, BlockPointArguments, BlockSignalValues, evaluate, evaluate_block_signals,
};

#[backstep::plant(spec = "specs/block/arm2.toml")]
#[derive(Clone, Copy)]
pub struct Arm2 {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub p4: f64,
    pub p5: f64,
    pub grav: f64,
    pub b: f64,
}

#[backstep::plant(spec = "specs/block/ship3.toml")]
#[derive(Clone, Copy)]
pub struct Ship3 {
    pub m11: f64,
    pub m22: f64,
    pub m23: f64,
    pub m33: f64,
    pub d11: f64,
    pub d22: f64,
    pub d23: f64,
    pub d32: f64,
    pub d33: f64,
}

#[backstep::plant(spec = "specs/block/coupled2.toml")]
#[derive(Clone, Copy)]
pub struct Coupled2 {
    pub a: f64,
    pub c: f64,
}

/// The coupled pair written in the attribute, level by level: the same plant as
/// `specs/block/coupled2.toml`, so the same laws.
#[backstep::plant(
    levels = [[x1, x2], [w1, w2]],
    input = [u1, u2],
    x1 = -a * x1 + x2.powi(2) * 0.1 + (2.0 + x1.cos()) * w1 + 0.5 * w2,
    x2 = x1 * x2 * 0.2 - 0.3 * w1 + (1.5 + 0.5 * x2.sin()) * w2,
    w1 = -w1 + x1 * x2 + u1 + 0.4 * u2,
    w2 = -w2 + x1.sin() * w1 - 0.2 * u1 + (1.0 + c * x1 * x1) * u2,
)]
#[derive(Clone, Copy)]
pub struct CoupledInline {
    pub a: f64,
    pub c: f64,
}

/// The coupled pair again, with the barrier law leaving its first output unbounded.
#[backstep::plant(
    levels = [[x1, x2], [w1, w2]],
    input = [u1, u2],
    unbounded = [x1],
    x1 = -a * x1 + x2.powi(2) * 0.1 + (2.0 + x1.cos()) * w1 + 0.5 * w2,
    x2 = x1 * x2 * 0.2 - 0.3 * w1 + (1.5 + 0.5 * x2.sin()) * w2,
    w1 = -w1 + x1 * x2 + u1 + 0.4 * u2,
    w2 = -w2 + x1.sin() * w1 - 0.2 * u1 + (1.0 + c * x1 * x1) * u2,
)]
#[derive(Clone, Copy)]
pub struct CoupledFreeX1 {
    pub a: f64,
    pub c: f64,
}

/// The arm with its mass matrix in the attribute.
#[backstep::plant(
    levels = [[q1, q2], [w1, w2]],
    input = [tau1, tau2],
    q1 = w1,
    q2 = w2,
    w1 = tau1 + p3 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - p4 * grav * q1.cos() - p5 * grav * (q1 + q2).cos() - b * w1,
    w2 = tau2 - p3 * q2.sin() * w1 * w1 - p5 * grav * (q1 + q2).cos() - b * w2,
    mass = [[p1 + 2.0 * p3 * q2.cos(), p2 + p3 * q2.cos()], [p2 + p3 * q2.cos(), p2]],
    mass_level = 2,
)]
#[derive(Clone, Copy)]
pub struct ArmInline {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub p4: f64,
    pub p5: f64,
    pub grav: f64,
    pub b: f64,
}

fn design(stem: &str) -> Design {
    let path = format!("{}/specs/block/{stem}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("spec");
    backstep_design::design_from_toml(&text, &path).expect("designs")
}

fn fixture_points(stem: &str, law: LawKind) -> Vec<BlockPoint> {
    let path = format!(
        "{}/tests/casadi/block/{stem}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let fixture: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    fixture[format!("{}_points", law.name())]
        .as_array()
        .expect("points")
        .iter()
        .map(|e| serde_json::from_value(e["point"].clone()).expect("a point"))
        .collect()
}

/// The generated laws of one plant against the interpreter at the fixture's points.
fn check<P, const S: usize, const M: usize, const J: usize, const G: usize>(stem: &str, plant: &P)
where
    P: BlockConstrainedLaw<S, M, Jet = [[f64; J]; M], Gains = [f64; G]>,
{
    check_against(stem, &design(stem), plant);
}

/// [`check`] at the points of fixture `stem`, with the interpreter on `design`.
fn check_against<P, const S: usize, const M: usize, const J: usize, const G: usize>(
    stem: &str,
    design: &Design,
    plant: &P,
) where
    P: BlockConstrainedLaw<S, M, Jet = [[f64; J]; M], Gains = [f64; G]>,
{
    for law in LawKind::ALL {
        for point in fixture_points(stem, law) {
            let arguments =
                BlockPointArguments::<S, M, J, G>::new(&point).expect("the point fits the law");
            let (x, u) = (arguments.x, arguments.u);
            let inputs = arguments.inputs();
            let (got, command): (BlockSignals<S, M>, SVector<f64, M>) = match law {
                LawKind::Tracking => (plant.tracking(inputs), plant.tracking_command(inputs)),
                LawKind::Constrained => {
                    assert!(point.delta.is_some(), "constrained points have delta");
                    let barrier = arguments.barrier();
                    (
                        plant.constrained(inputs, barrier),
                        plant.constrained_command(inputs, barrier),
                    )
                }
            };
            let want: BlockSignalValues =
                evaluate_block_signals(design, law, &point).expect("interpreter");
            let pairs = (got.phi.iter().zip(&want.phi))
                .chain(got.eta.iter().zip(&want.eta))
                .chain(got.eta_dot.iter().zip(&want.eta_dot))
                .chain(got.rho.iter().zip(&want.rho))
                .chain(got.u_c.iter().zip(&want.u_c))
                .chain(command.iter().zip(&want.u_c))
                .chain([(&got.v, &want.v), (&got.v_dot, &want.v_dot)]);
            for (a, b) in pairs {
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "{stem} {law}: generated {a}, interpreter {b}"
                );
            }
            // The vector field, against the model's by the interpreter.
            let dx = plant.vector_field(&x, &u);
            let model = design.model();
            let want =
                evaluate(model.graph(), model.rhs(), |v| point.leaf(design, v)).expect("rhs");
            for (a, b) in dx.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "{stem}: x' {a} against {b}"
                );
            }
        }
    }
    assert_eq!(plant.input_names().len(), M);
    assert_eq!(plant.state_names().len(), S);
}

#[test]
fn the_generated_block_laws_compute_the_interpreters_signals() {
    check::<_, 4, 2, 4, 6>("arm2", &Arm2::SPEC_DEFAULTS);
    check::<_, 6, 3, 4, 9>("ship3", &Ship3::SPEC_DEFAULTS);
    check::<_, 4, 2, 4, 6>("coupled2", &Coupled2::SPEC_DEFAULTS);
}

#[test]
fn the_attributes_inline_block_form_is_the_spec_files_plant() {
    let c = Coupled2::SPEC_DEFAULTS;
    check::<_, 4, 2, 4, 6>("coupled2", &CoupledInline { a: c.a, c: c.c });
    let a = Arm2::SPEC_DEFAULTS;
    let inline = ArmInline {
        p1: a.p1,
        p2: a.p2,
        p3: a.p3,
        p4: a.p4,
        p5: a.p5,
        grav: a.grav,
        b: a.b,
    };
    check::<_, 4, 2, 4, 6>("arm2", &inline);
}

/// `unbounded = [x1]` in the attribute: the generated barrier law is the one CasADi derives
/// with output x1 free (tests/casadi/block.py's `coupled2_x1_unbounded`), through the
/// interpreter, which the fixture holds to 1e-10; the bounds the generated law is handed
/// for x1 are zeros, which it does not read.
#[test]
fn an_unbounded_output_in_the_attribute_is_the_fixtures_law() {
    let path = format!("{}/specs/block/coupled2.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("spec");
    let text = text.replace(
        "input = [\"u1\", \"u2\"]",
        "input = [\"u1\", \"u2\"]\nunbounded = [\"x1\"]",
    );
    let design = backstep_design::design_from_toml(&text, &path).expect("designs");
    assert_eq!(design.model().unbounded(), &[0]);
    let c = Coupled2::SPEC_DEFAULTS;
    let plant = CoupledFreeX1 { a: c.a, c: c.c };
    assert_eq!(plant.bounded_outputs(), [false, true]);
    assert_eq!(Coupled2::SPEC_DEFAULTS.bounded_outputs(), [true, true]);
    check_against::<_, 4, 2, 4, 6>("coupled2_x1_unbounded", &design, &plant);
}
