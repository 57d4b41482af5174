//! Shared by the integration tests: a generated plant for every spec in `specs/`, and helpers.
#![allow(dead_code)]

use backstep::prelude::*;
use serde::Deserialize;

/// The paper's actuator: u in (-0.5, 0.75), p1 = 100, p2 = 0.1.
pub const ACTUATOR: ActuatorParams = ActuatorParams {
    u_min: -0.5,
    u_max: 0.75,
    p1: 100.0,
    p2: 0.1,
};

/// The paper's reference, y_d = 0.2 + 0.3 sin t.
pub const REFERENCE: backstep::Sinusoid = backstep::Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};

/// The paper's tracking law with gains (2, 2, 2).
pub fn paper_law() -> backstep::TrackingController<Paper, backstep::Sinusoid, 2> {
    backstep::TrackingController::new(Paper::SPEC_DEFAULTS, REFERENCE, [2.0; 3], ACTUATOR)
        .expect("valid")
}

#[backstep::plant(spec = "specs/paper.toml")]
#[derive(Clone, Copy, Debug)]
pub struct Paper {
    pub a: f64,
}

#[backstep::plant(spec = "specs/first_order.toml")]
pub struct FirstOrder {
    pub a: f64,
    pub b: f64,
}

#[backstep::plant(spec = "specs/third_order.toml")]
pub struct ThirdOrder {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

#[backstep::plant(spec = "specs/fourth_order.toml")]
pub struct FourthOrder {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

#[backstep::plant(spec = "specs/sixth_order.toml")]
pub struct SixthOrder {
    pub a: f64,
}

/// The spec files the tests cover, by stem: the hand-written specs, then the chain family of
/// the performance issue ([`CHAIN_ORDERS`]). A test checks this is every file in `specs/`.
pub const SPEC_STEMS: &[&str] = &[
    "first_order",
    "fourth_order",
    "paper",
    "sixth_order",
    "third_order",
    "chain2",
    "chain3",
    "chain4",
    "chain5",
    "chain6",
    "chain7",
    "chain8",
    "chain9",
    "chain10",
    "chain11",
    "chain12",
    "first_order_adaptive",
    "paper_adaptive",
    "third_order_adaptive",
    "sixth_order_adaptive",
];

/// The orders of the chain family in `specs/` (chain2.toml … chain12.toml): f_1 = 0.1 x1^2,
/// f_i = 0.1 x1 x_i - 0.2 sin x_i, g_i = 1 + 0.1 x_i^2.
pub const CHAIN_ORDERS: std::ops::RangeInclusive<usize> = 2..=12;

/// The specs whose generated code is snapshotted and compiled into every test binary: the
/// hand-written ones and the small chains, the first eight of [`SPEC_STEMS`]. The larger
/// chains are held by the fixtures, their operation counts and `tests/chain_family.rs`, not
/// read as snapshots.
pub const SNAPSHOT_STEMS: &[&str] = SPEC_STEMS.split_at(8).0;

/// Runs `$body` once per spec with `$plant` bound to that spec's generated plant (at the
/// spec's parameter values) and `$stem` to its file stem.
#[macro_export]
macro_rules! for_each_plant {
    (|$plant:ident, $stem:ident| $body:block) => {{
        {
            let $plant = common::FirstOrder::SPEC_DEFAULTS;
            let $stem = "first_order";
            $body
        }
        {
            let $plant = common::Paper::SPEC_DEFAULTS;
            let $stem = "paper";
            $body
        }
        {
            let $plant = common::ThirdOrder::SPEC_DEFAULTS;
            let $stem = "third_order";
            $body
        }
        {
            let $plant = common::FourthOrder::SPEC_DEFAULTS;
            let $stem = "fourth_order";
            $body
        }
        {
            let $plant = common::SixthOrder::SPEC_DEFAULTS;
            let $stem = "sixth_order";
            $body
        }
    }};
}

/// A CasADi fixture file (see tests/casadi/generate.py).
#[derive(Deserialize)]
pub struct Fixture {
    pub spec: String,
    pub generator: String,
    pub casadi_uc_operations: usize,
    pub casadi_constrained_uc_operations: usize,
    pub points: Vec<FixturePoint>,
    pub constrained_points: Vec<ConstrainedFixturePoint>,
    /// The adaptive laws' points, for a spec that lists unknowns.
    #[serde(default)]
    pub adaptive_points: Vec<FixturePoint>,
    #[serde(default)]
    pub adaptive_constrained_points: Vec<ConstrainedFixturePoint>,
}

#[derive(Deserialize)]
pub struct FixturePoint {
    pub point: backstep_eval::Point,
    pub tracking: backstep_eval::SignalValues,
}

#[derive(Deserialize)]
pub struct ConstrainedFixturePoint {
    pub point: backstep_eval::Point,
    pub constrained: backstep_eval::SignalValues,
}

pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(stem: &str) -> Fixture {
    let path = root().join("tests/casadi").join(format!("{stem}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not a fixture: {e}", path.display()))
}

pub fn design(stem: &str) -> backstep_design::Design {
    let path = root().join("specs").join(format!("{stem}.toml"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    backstep_design::design_from_toml(&text, &format!("specs/{stem}.toml"))
        .unwrap_or_else(|e| panic!("{stem}: {e}"))
}

/// A fixed-size array from a slice of the right length.
pub fn array<A: FloatArray>(values: &[f64]) -> A {
    let mut array = A::filled(0.0);
    array.as_mut().copy_from_slice(values);
    array
}

pub fn actuator(point: &backstep_eval::Point) -> ActuatorParams {
    ActuatorParams {
        u_min: point.u_min,
        u_max: point.u_max,
        p1: point.p1,
        p2: point.p2,
    }
}

/// The `eval` result's shape from a generated law's common signals.
fn values(
    phi: &[f64],
    eta: &[f64],
    eta_dot: &[f64],
    scalars: [f64; 4],
) -> backstep_eval::SignalValues {
    let [rho, u_c, v, v_dot] = scalars;
    backstep_eval::SignalValues {
        phi: phi.to_vec(),
        eta: eta.to_vec(),
        eta_dot: eta_dot.to_vec(),
        rho,
        u_c,
        v,
        v_dot,
        theta_hat_dot: None,
    }
}

/// A fixture point in law `P`'s argument types.
pub fn arguments<P: TrackingLaw<N>, const N: usize>(
    point: &backstep_eval::Point,
) -> backstep_eval::PointArguments<N, P::Jet, P::Gains> {
    backstep_eval::PointArguments::new(point).expect("the point fits the law's sizes")
}

/// Evaluates a generated tracking law at a fixture point.
pub fn generated_signals<P: TrackingLaw<N>, const N: usize>(
    plant: &P,
    point: &backstep_eval::Point,
) -> backstep_eval::SignalValues {
    let s = plant.tracking(arguments::<P, N>(point).inputs());
    values(
        s.backstepping.phi.as_slice(),
        s.backstepping.eta.as_slice(),
        s.backstepping.eta_dot.as_slice(),
        [s.backstepping.rho, s.backstepping.u_c, s.v, s.v_dot],
    )
}

/// Evaluates a generated constrained law at a fixture point, in the `eval` result's shape.
pub fn generated_constrained<P: ConstrainedLaw<N>, const N: usize>(
    plant: &P,
    point: &backstep_eval::Point,
) -> backstep_eval::SignalValues {
    assert!(point.delta.is_some(), "constrained points have delta");
    let arguments = arguments::<P, N>(point);
    let s = plant.constrained(arguments.inputs(), arguments.barrier());
    values(
        s.backstepping.phi.as_slice(),
        s.backstepping.eta.as_slice(),
        s.backstepping.eta_dot.as_slice(),
        [s.backstepping.rho, s.backstepping.u_c, s.w, s.w_dot],
    )
}

/// Both generated laws of a spec's plant against its CasADi fixture, every signal at every
/// point, to `tolerance` relative.
pub fn assert_generated_laws_match_fixture<P: ConstrainedLaw<N>, const N: usize>(
    plant: &P,
    stem: &str,
    tolerance: f64,
) {
    let fixture = fixture(stem);
    for (i, fp) in fixture.points.iter().enumerate() {
        assert_signals_close(
            &format!("{stem} point {i} (generated)"),
            &generated_signals(plant, &fp.point),
            &fp.tracking,
            tolerance,
        );
    }
    for (i, fp) in fixture.constrained_points.iter().enumerate() {
        assert_signals_close(
            &format!("{stem} constrained point {i} (generated)"),
            &generated_constrained(plant, &fp.point),
            &fp.constrained,
            tolerance,
        );
    }
}

/// Relative agreement: |a - b| <= tol * max(|a|, |b|). Exact zeros must match exactly.
pub fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    let scale = got.abs().max(want.abs());
    assert!(
        got.is_finite() && want.is_finite() && (got - want).abs() <= tol * scale,
        "{what}: got {got:e}, want {want:e} (relative error {:e}, tolerance {tol:e})",
        (got - want).abs() / scale
    );
}

pub fn assert_signals_close(
    what: &str,
    got: &backstep_eval::SignalValues,
    want: &backstep_eval::SignalValues,
    tol: f64,
) {
    for (name, g, w) in [
        ("phi", &got.phi, &want.phi),
        ("eta", &got.eta, &want.eta),
        ("eta_dot", &got.eta_dot, &want.eta_dot),
    ] {
        assert_eq!(g.len(), w.len(), "{what}: {name} length");
        for (i, (g, w)) in g.iter().zip(w).enumerate() {
            assert_close(&format!("{what}: {name}_{}", i + 1), *g, *w, tol);
        }
    }
    for (name, g, w) in [
        ("rho", got.rho, want.rho),
        ("uc", got.u_c, want.u_c),
        ("v", got.v, want.v),
        ("v_dot", got.v_dot, want.v_dot),
    ] {
        assert_close(&format!("{what}: {name}"), g, w, tol);
    }
}

/// u_c from the command-only entry point of `law`.
pub fn command_only<P: TrackingLaw<N> + ConstrainedLaw<N>, const N: usize>(
    plant: &P,
    point: &backstep_eval::Point,
    law: backstep_design::LawKind,
) -> f64 {
    let constrained = law == backstep_design::LawKind::Constrained;
    assert!(
        !constrained || point.delta.is_some(),
        "constrained points have delta"
    );
    arguments::<P, N>(point).command(plant, law)
}
