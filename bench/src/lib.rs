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

use backstep::prelude::*;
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

/// One point in the generated Rust law's argument types.
pub struct RustArguments<const N: usize, const J: usize, const K: usize> {
    pub x: SVector<f64, N>,
    pub u: f64,
    pub jet: [f64; J],
    pub bounds: backstep::OutputBounds<[f64; J]>,
    pub gains: [f64; K],
    pub delta: f64,
    pub actuator: ActuatorParams,
}

impl<const N: usize, const J: usize, const K: usize> RustArguments<N, J, K> {
    /// The arguments at a fixture point. Tracking points have no bounds and no delta, which
    /// the tracking law does not read; they are zero and one.
    ///
    /// # Panics
    /// If the point's lengths do not match N, N + 2 and N + 1.
    pub fn new(point: &Point) -> Self {
        let jet = |values: &[f64], what: &str| -> [f64; J] {
            match values {
                [] => [0.0; J],
                values => values
                    .try_into()
                    .unwrap_or_else(|_| panic!("{what} has {} entries, not {J}", values.len())),
            }
        };
        Self {
            x: SVector::from_column_slice(&point.x),
            u: point.u,
            jet: jet(&point.y_d, "the reference jet"),
            bounds: backstep::OutputBounds {
                lower: jet(&point.lo, "the lower bound's jet"),
                upper: jet(&point.hi, "the upper bound's jet"),
            },
            gains: point.k.as_slice().try_into().expect("N + 1 gains"),
            delta: point.delta.unwrap_or(1.0),
            actuator: ActuatorParams {
                u_min: point.u_min,
                u_max: point.u_max,
                p1: point.p1,
                p2: point.p2,
            },
        }
    }

    /// u_c from the generated command-only entry point of `law`.
    pub fn command<P>(&self, plant: &P, law: LawKind) -> f64
    where
        P: TrackingLaw<N, Jet = [f64; J], Gains = [f64; K]> + ConstrainedLaw<N>,
    {
        match law {
            LawKind::Tracking => {
                plant.tracking_command(&self.x, self.u, &self.jet, &self.gains, &self.actuator)
            }
            LawKind::Constrained => plant.constrained_command(
                &self.x,
                self.u,
                &self.jet,
                &self.bounds,
                &self.gains,
                self.delta,
                &self.actuator,
            ),
        }
    }
}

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
pub struct BlockArguments<const S: usize, const M: usize, const J: usize, const G: usize> {
    pub x: SVector<f64, S>,
    pub u: SVector<f64, M>,
    pub jet: [[f64; J]; M],
    pub bounds: backstep::OutputBounds<[[f64; J]; M]>,
    pub gains: [f64; G],
    pub delta: [f64; M],
    pub actuator: [ActuatorParams; M],
}

impl<const S: usize, const M: usize, const J: usize, const G: usize> BlockArguments<S, M, J, G> {
    /// The arguments at a fixture point (tracking points have no bounds: zeros, and each
    /// delta 1).
    ///
    /// # Panics
    /// If the point's lengths do not match the sizes.
    pub fn new(point: &backstep_eval::BlockPoint) -> Self {
        use backstep_eval::PerChannel;
        let each = |value: &PerChannel, j: usize| match value {
            PerChannel::Every(v) => *v,
            PerChannel::Each(values) => values[j],
        };
        let jets = |rows: &[Vec<f64>]| -> [[f64; J]; M] {
            std::array::from_fn(|j| std::array::from_fn(|k| rows.get(j).map_or(0.0, |r| r[k])))
        };
        Self {
            x: SVector::from_column_slice(&point.x),
            u: SVector::from_column_slice(&point.u),
            jet: jets(&point.y_d),
            bounds: backstep::OutputBounds {
                lower: jets(&point.lower_jets()),
                upper: jets(&point.upper_jets()),
            },
            gains: std::array::from_fn(|i| each(&point.k[i / M], i % M)),
            delta: std::array::from_fn(|j| point.delta.as_ref().map_or(1.0, |d| each(d, j))),
            actuator: std::array::from_fn(|j| ActuatorParams {
                u_min: each(&point.u_min, j),
                u_max: each(&point.u_max, j),
                p1: each(&point.p1, j),
                p2: each(&point.p2, j),
            }),
        }
    }

    /// The generated law's u_c, from its command-only entry point.
    pub fn command<P>(&self, plant: &P, law: LawKind) -> SVector<f64, M>
    where
        P: backstep::BlockConstrainedLaw<S, M, Jet = [[f64; J]; M], Gains = [f64; G]>,
    {
        match law {
            LawKind::Tracking => {
                plant.tracking_command(&self.x, &self.u, &self.jet, &self.gains, &self.actuator)
            }
            LawKind::Constrained => plant.constrained_command(
                &self.x,
                &self.u,
                &self.jet,
                &self.bounds,
                &self.gains,
                &self.delta,
                &self.actuator,
            ),
        }
    }
}
