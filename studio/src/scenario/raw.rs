//! The scenario file as written: its tables and keys, each value with its place in the
//! text, before any check.

use super::Semantics;
use super::signal::RawSignal;
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// The scenario file format. It is a contract: keep these keys, add only optional ones.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    /// Read first, by `AnyScenario`, whose design decides this format.
    #[allow(dead_code)]
    pub(super) spec: Spanned<String>,
    pub(super) gains: Spanned<Vec<f64>>,
    pub(super) x0: Spanned<Vec<Vec<f64>>>,
    /// Optional: a name per initial state, for the table, the CSVs and the figure.
    pub(super) names: Option<Spanned<Vec<String>>>,
    pub(super) u0: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) params: BTreeMap<String, Spanned<f64>>,
    #[serde(default)]
    pub(super) truth: BTreeMap<String, Spanned<f64>>,
    pub(super) actuator: Spanned<RawActuator>,
    pub(super) reference: Spanned<RawSignal>,
    pub(super) bounds: Option<Spanned<RawBounds>>,
    pub(super) run: Spanned<RawRun>,
    /// Optional, and required for a spec with `unknown`: the adaptive law's update gains and
    /// initial estimates.
    pub(super) adaptation: Option<Spanned<RawAdaptation>>,
    /// Optional: the design exploration's settings, read by `explore.rs`; a scenario with
    /// them still simulates its own values.
    #[allow(dead_code)]
    pub(super) explore: Option<toml::Value>,
    /// Optional: the operating box of `backstep certify`, read by `certify.rs`.
    #[allow(dead_code)]
    pub(super) certify: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawActuator {
    pub(super) u_min: f64,
    pub(super) u_max: f64,
    pub(super) p1: f64,
    pub(super) p2: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAdaptation {
    pub(super) gains: Vec<f64>,
    pub(super) initial: Option<Vec<f64>>,
    /// Optional: the projection's box, `[[lo, hi], …]`, one interval per unknown.
    pub(super) projection: Option<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBounds {
    pub(super) delta: f64,
    pub(super) lower: Spanned<RawSignal>,
    pub(super) upper: Spanned<RawSignal>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRun {
    pub(super) t_end: f64,
    pub(super) semantics: Semantics,
    pub(super) ts: Option<f64>,
    pub(super) xi: Option<f64>,
    /// Optional: "physical" (default) or "filter", what the sampled loop's command drives.
    pub(super) actuator: Option<RawActuatorSemantics>,
    /// Optional: the integrator's relative and absolute tolerances (defaults 1e-9, 1e-12).
    pub(super) rtol: Option<f64>,
    pub(super) atol: Option<f64>,
    /// Optional: a sampled run's trace keeps every this many samples (default 10; 1 keeps
    /// every sample).
    pub(super) record_every: Option<u64>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawActuatorSemantics {
    Physical,
    Filter,
}
