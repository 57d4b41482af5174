//! The two sides of the benchmark: the generated Rust laws of paper, sixth_order and chain8,
//! and CasADi's generated C of the same laws, evaluated on the same fixture points.
//!
//! `cargo bench -p backstep-bench` times both; `cargo test -p backstep-bench` checks that the
//! two compute the same u_c at every point, so the comparison is of equals.

pub mod block_growth;
mod casadi;
mod casadi_block;
mod generated_c;
pub mod growth;

pub use casadi::{CasadiBatch, CasadiCall, CasadiError, CasadiLaw, HARNESS_EMPTY};
pub use casadi_block::{BLOCK_BENCH_SPECS, CasadiBlockCall, CasadiBlockLaw};
pub use generated_c::{CArguments, CBatch, GeneratedC, GeneratedCError};

use backstep_design::LawKind;
use backstep_eval::Point;

#[backstep::plant(spec = "../specs/paper.toml")]
#[derive(Clone, Copy)]
pub struct Paper {
    pub a: f64,
}

#[backstep::plant(spec = "../specs/sixth_order.toml")]
#[derive(Clone, Copy)]
pub struct SixthOrder {
    pub a: f64,
}

#[backstep::plant(spec = "../specs/chain8.toml")]
#[derive(Clone, Copy)]
pub struct Chain8;

/// The specs benchmarked, by file stem: what tests/casadi/generate.py writes C for.
pub const BENCH_SPECS: [&str; 3] = ["paper", "sixth_order", "chain8"];

/// The CasADi fixture points of a spec for one law: tracking points for the tracking law,
/// feasible ones (inside the output bounds) for the constrained law.
///
/// # Panics
/// If the committed fixture is missing or malformed, which `cargo test` reports first.
pub fn fixture_points(stem: &str, law: LawKind) -> Vec<Point> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/casadi")
        .join(format!("{stem}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let fixture: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()));
    let key = match law {
        LawKind::Tracking => "points",
        LawKind::Constrained => "constrained_points",
    };
    fixture[key]
        .as_array()
        .unwrap_or_else(|| panic!("{} has no `{key}`", path.display()))
        .iter()
        .map(|entry| {
            serde_json::from_value(entry["point"].clone())
                .unwrap_or_else(|e| panic!("{}: a point is malformed: {e}", path.display()))
        })
        .collect()
}

/// A spec's parameter values, in the order the generated code declares them.
///
/// # Panics
/// If the committed spec does not design, which `cargo test` reports first.
pub fn spec_parameters(stem: &str) -> Vec<f64> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../specs")
        .join(format!("{stem}.toml"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let design = backstep_design::design_from_toml(&text, stem)
        .unwrap_or_else(|e| panic!("{stem} does not design: {e}"));
    design
        .model()
        .params()
        .iter()
        .map(|p| p.default.unwrap_or(0.0))
        .collect()
}

/// One point in the generated Rust law's argument types: N states, jets of J, K gains.
pub type RustArguments<const N: usize, const J: usize, const K: usize> =
    backstep_eval::PointArguments<N, [f64; J], [f64; K]>;

/// The two-link arm (docs/mimo.md), the block plant the benchmark times.
#[backstep::plant(spec = "../specs/block/arm2.toml")]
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

/// The CasADi fixture points of a block spec for one law (tests/casadi/block/).
///
/// # Panics
/// If the committed fixture is missing or malformed, which `cargo test` reports first.
pub fn block_fixture_points(stem: &str, law: LawKind) -> Vec<backstep_eval::BlockPoint> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/casadi/block")
        .join(format!("{stem}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let fixture: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()));
    let key = format!("{}_points", law.name());
    fixture[&key]
        .as_array()
        .unwrap_or_else(|| panic!("{} has no `{key}`", path.display()))
        .iter()
        .map(|entry| {
            serde_json::from_value(entry["point"].clone())
                .unwrap_or_else(|e| panic!("{}: a point: {e}", path.display()))
        })
        .collect()
}

/// One block point in the generated Rust law's argument types: S states, M inputs, jets
/// of J, G gains.
pub type BlockArguments<const S: usize, const M: usize, const J: usize, const G: usize> =
    backstep_eval::BlockPointArguments<S, M, J, G>;
