//! The scenario file: a spec, its gains, initial states, actuator, reference, optional output
//! bounds and run settings, parsed and validated where they enter.
//!
//! Every value is checked here, with the key it came from and its line, so that a run
//! never starts from a value outside the law's domain; the rest of the crate takes a
//! [`Scenario`] as proof that its values are valid. Its fields are private: a program
//! changes a value only through [`Scenario::with_knobs`] (and [`Scenario::with_semantics`]),
//! which hold it to the same rules ([`check::rules`]).

pub(crate) mod block;
pub(crate) mod block_knob;
mod check;
pub(crate) mod knob;
mod problems;
mod raw;
mod signal;
pub(crate) mod tables;

pub use block::{BlockBounds, BlockScenario};
pub use knob::Knob;
pub use problems::{Problems, ScenarioError};
pub use signal::Signal;

use backstep_design::{Design, FloatType, LawKind, TomlText, design_from_toml, error_lines};
use backstep_eval::Tapes;
use backstep_runtime::integrate::Tolerances;
use backstep_runtime::sim::ActuatorSemantics;
use backstep_runtime::{ActuatorParams, Sampling};
use check::{Adjustable, Checker, rules};
use raw::RawScenario;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The largest scenario file read, in bytes.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// The most initial states (runs) one scenario holds.
pub const MAX_RUNS: usize = 1000;
/// The deepest nesting of `sum` signals.
pub const MAX_SIGNAL_DEPTH: usize = 8;
/// The most terms of one `sum`, and the most coefficients of one `polynomial`.
pub const MAX_SIGNAL_TERMS: usize = 64;

/// Which closed loop a run simulates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Semantics {
    /// The idealised loop: the law at every integrator stage.
    Continuous,
    /// The deployable loop: the law every Ts, its command held.
    Sampled,
}

impl Semantics {
    /// Its name, as files and messages write it.
    pub fn name(self) -> &'static str {
        match self {
            Semantics::Continuous => "continuous",
            Semantics::Sampled => "sampled",
        }
    }

    /// The semantics a name means, the one rule every front door reads names by.
    pub fn from_name(name: &str) -> Option<Semantics> {
        match name {
            "continuous" => Some(Semantics::Continuous),
            "sampled" => Some(Semantics::Sampled),
            _ => None,
        }
    }
}

/// The barrier law's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    pub delta: f64,
    pub lower: Signal,
    pub upper: Signal,
}

/// The run settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    pub t_end: f64,
    pub semantics: Semantics,
    /// Ts and xi, when given (required for the sampled semantics, checked when it is chosen).
    pub sampling: Option<Sampling>,
    /// What the sampled loop's held command drives.
    pub actuator: ActuatorSemantics,
    /// The integrator's tolerances: the runtime's defaults unless `[run]` sets `rtol` or
    /// `atol`.
    pub tolerances: Tolerances,
    /// A sampled run's trace keeps every this many samples (`[run] record_every`, default
    /// [`DEFAULT_RECORD_EVERY`]); the summary counts every sample whatever it is.
    pub record_every: usize,
}

/// The samples a sampled run's trace keeps one of, unless `[run] record_every` says.
pub const DEFAULT_RECORD_EVERY: usize = 10;
/// The largest `[run] record_every`.
pub const MAX_RECORD_EVERY: u64 = 1_000_000;

impl RunSettings {
    /// The sampled controller's command bound, in the sampled semantics only.
    pub fn sampled_xi(&self) -> Option<f64> {
        self.sampling
            .filter(|_| self.semantics == Semantics::Sampled)
            .map(|s| s.xi)
    }
}

/// The `[adaptation]` table of a scenario whose spec lists unknowns: Gamma's diagonal and
/// theta_hat(0), one each per unknown in the order of the spec's `unknown`.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptationSettings {
    pub gains: Vec<f64>,
    pub initial: Vec<f64>,
    /// The box the estimates are projected onto, `[lo, hi]` per unknown; `None`: no
    /// projection.
    pub projection: Option<Vec<[f64; 2]>>,
}

/// What a scenario is loaded for. A run evaluates the law in f64, so it refuses a spec
/// whose generated code is f32 (it would simulate another controller than the one
/// deployed); a certification encloses the law in f64 intervals and bounds the f32 code's
/// rounding over the box besides, so it takes either.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Run,
    Certify,
}

/// A valid scenario: its spec designed and compiled, every value in its law's domain.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it was read from, as the user named it.
    path: PathBuf,
    /// The spec file, as the scenario names it, resolved against the scenario's directory.
    spec_path: PathBuf,
    /// The spec's plant and laws, compiled for evaluation at run time.
    tapes: Arc<Tapes>,
    /// The generated code's float type; f32 only for a scenario loaded to certify.
    float: FloatType,
    gains: Vec<f64>,
    /// One run per initial state, with its name.
    runs: Vec<(String, Vec<f64>)>,
    u0: f64,
    /// The design model's parameter values, in the spec's order.
    params: Vec<f64>,
    /// The simulated plant's parameter values: `params` with `[truth]` applied.
    truth: Vec<f64>,
    /// `[truth]` as written, by parameter name, so that a change of the design's values
    /// (an exploration's knob) leaves the mismatch where the file put it.
    truth_overrides: BTreeMap<String, f64>,
    /// The file's text: the exploration reads its `[explore]` table (with line numbers) and
    /// writes variants of it (best.toml).
    text: String,
    /// The spec file's text, as it was designed (the FMU export prints its C from it).
    spec_text: String,
    actuator: ActuatorParams,
    reference: Signal,
    bounds: Option<Bounds>,
    run: RunSettings,
    adaptation: Option<AdaptationSettings>,
}

impl Scenario {
    /// The file it was read from, as the user named it.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The spec file, resolved against the scenario's directory.
    pub fn spec_path(&self) -> &Path {
        &self.spec_path
    }

    /// The spec's plant and laws, compiled for evaluation at run time.
    pub fn tapes(&self) -> &Arc<Tapes> {
        &self.tapes
    }

    /// The generated code's float type; f32 only for a scenario loaded to certify.
    pub fn float(&self) -> FloatType {
        self.float
    }

    /// k_1 .. k_{n+1}.
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// One run per initial state: its name and x0.
    pub fn runs(&self) -> &[(String, Vec<f64>)] {
        &self.runs
    }

    /// The actuator's initial input.
    pub fn u0(&self) -> f64 {
        self.u0
    }

    /// The design model's parameter values, in the spec's order.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The simulated plant's parameter values: `params` with `[truth]` applied.
    pub fn truth(&self) -> &[f64] {
        &self.truth
    }

    /// The file's text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The spec file's text, as it was read and designed with the scenario.
    pub fn spec_text(&self) -> &str {
        &self.spec_text
    }

    pub fn actuator(&self) -> ActuatorParams {
        self.actuator
    }

    pub fn reference(&self) -> &Signal {
        &self.reference
    }

    /// The barrier law's bounds and delta; `None` for a tracking scenario.
    pub fn bounds(&self) -> Option<&Bounds> {
        self.bounds.as_ref()
    }

    pub fn run(&self) -> &RunSettings {
        &self.run
    }

    /// The adaptive law's gains and initial estimates; `None` for a spec without unknowns.
    pub fn adaptation(&self) -> Option<&AdaptationSettings> {
        self.adaptation.as_ref()
    }

    /// The names of the spec's unknowns, in the order of `unknown` (empty for none).
    pub fn unknown_names(&self) -> Vec<String> {
        self.tapes.unknown_names()
    }

    /// The simulated plant's values of the unknowns, what the estimates chase.
    pub fn true_unknowns(&self) -> Vec<f64> {
        self.tapes
            .unknowns()
            .iter()
            .map(|&i| self.truth[i])
            .collect()
    }

    /// The law the scenario runs: the barrier law where it has `[bounds]`. Every caller
    /// asks here.
    pub fn law(&self) -> LawKind {
        if self.bounds.is_some() {
            LawKind::Constrained
        } else {
            LawKind::Tracking
        }
    }

    /// The file's stem, which names the scenario in `summary.json`.
    pub fn stem(&self) -> String {
        file_stem(&self.path)
    }

    /// The plant's order.
    pub fn order(&self) -> usize {
        self.tapes.order()
    }

    /// Whether the simulated plant differs from the design model.
    pub fn has_mismatch(&self) -> bool {
        self.truth != self.params
    }

    /// The scenario's problem, as its file's own: the file's name, the key, the message.
    pub(crate) fn problem(&self, key: &str, message: impl std::fmt::Display) -> ScenarioError {
        ScenarioError::one(format!("{}: `{key}`: {message}", self.path.display()))
    }

    /// A failure of the scenario as a whole, naming its file.
    pub(crate) fn failure(&self, message: impl std::fmt::Display) -> ScenarioError {
        ScenarioError::one(format!("{}: {message}", self.path.display()))
    }

    /// Chooses the semantics (the `--semantics` flag), checking what it needs.
    pub fn with_semantics(mut self, semantics: Semantics) -> Result<Scenario, ScenarioError> {
        self.run.semantics = semantics;
        match rules::sampling(&self.run) {
            Err(problem) => Err(self.problem("run", problem)),
            Ok(()) => Ok(self),
        }
    }

    /// Chooses what the sampled loop's held command drives (`[run] actuator`).
    pub fn with_actuator_semantics(mut self, actuator: ActuatorSemantics) -> Scenario {
        self.run.actuator = actuator;
        self
    }

    /// The scenario with knobs set, checked by the rules the file's values met, every
    /// problem reported with its key: the one path by which a program changes a value. The
    /// design's parameters carry the simulated plant's with them, except where `[truth]`
    /// sets it.
    pub fn with_knobs(
        &self,
        values: impl IntoIterator<Item = (Knob, f64)>,
    ) -> Result<Scenario, ScenarioError> {
        let mut s = self.clone();
        for (knob, value) in values {
            if knob.is_block() {
                return Err(self.failure(format!(
                    "internal error: {knob:?} is a block plant's knob, not this scenario's"
                )));
            }
            s.set(knob, value);
        }
        s.truth = followed_truth(self.tapes.parameter_names(), &s.truth_overrides, &s.params);
        s.check_adjustable()?;
        Ok(s)
    }

    /// The scenario with the simulated plant's parameters replaced (a sweep's robust case),
    /// checked as [`Scenario::with_knobs`] checks.
    pub fn with_truth(&self, truth: &[f64]) -> Result<Scenario, ScenarioError> {
        truth_of_count(truth, self.truth.len()).map_err(|e| self.failure(e))?;
        let mut s = self.clone();
        s.truth = truth.to_vec();
        s.check_adjustable()?;
        Ok(s)
    }

    /// Checks the values a program may change after loading by [`check::rules`].
    fn check_adjustable(&self) -> Result<(), ScenarioError> {
        let mut problems = Problems::new(&self.path.display().to_string(), None);
        let unknowns = self.unknown_names();
        Adjustable {
            order: self.order(),
            gains: &self.gains,
            actuator: self.actuator,
            gamma: self.tapes.gamma(),
            u0: self.u0,
            run: &self.run,
            delta: self.bounds.as_ref().map(|b| b.delta),
            params: &self.params,
            truth: &self.truth,
            names: self.tapes.parameter_names(),
            adaptation: self.adaptation.as_ref().map(|a| (a, &unknowns[..])),
        }
        .check(&mut problems);
        problems.finish()
    }

    /// Reads, validates and designs a scenario file, to run.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::load_for(path, Purpose::Run)
    }

    /// Reads, validates and designs a scenario file, for `purpose`.
    pub fn load_for(path: &Path, purpose: Purpose) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_for(&read_scenario_file(path)?, path, purpose)
    }

    /// Validates and designs a scenario from its text; `path` names it in messages and
    /// anchors the relative spec path.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_for(text, path, Purpose::Run)
    }

    /// [`Scenario::from_toml`], for `purpose`: a block plant's scenario is refused, with what
    /// takes it.
    pub fn from_toml_for(
        text: &str,
        path: &Path,
        purpose: Purpose,
    ) -> Result<Scenario, ScenarioError> {
        match AnyScenario::from_toml_for(text, path, purpose)? {
            AnyScenario::Single(scenario) => Ok(scenario),
            AnyScenario::Block(block) => Err(block.failure(
                "its spec is a block plant (several inputs): `backstep simulate`, `explore` and `tune` take it (as do Python's `backstep.simulate`, `explore` and `tune`); certify and the FMU export take single-input plants today",
            )),
        }
    }

    /// The single-input scenario of a designed spec: every value checked in one pass.
    fn from_design(
        text: &str,
        path: &Path,
        (spec_path, spec_text, design): (PathBuf, String, Design),
    ) -> Result<Scenario, ScenarioError> {
        let shown = path.display().to_string();
        let source = TomlText::new(text);
        let raw: RawScenario = toml::from_str(text).map_err(|error| {
            ScenarioError::one(source.parse_error(&shown, "scenario file", &error))
        })?;
        let mut cx = Checker {
            problems: Problems::new(&shown, Some(text)),
        };
        let tapes = Tapes::compile(&design);
        let values = cx.values(&raw, &tapes, design.model().gamma());
        cx.problems.finish()?;
        let Some(values) = values else {
            unreachable!("a value that failed its check reported a message");
        };
        Ok(Scenario {
            truth_overrides: raw
                .truth
                .iter()
                .map(|(name, value)| (name.clone(), *value.get_ref()))
                .collect(),
            text: text.to_owned(),
            spec_text,
            path: path.to_owned(),
            spec_path,
            float: design.model().float(),
            tapes: Arc::new(tapes),
            gains: values.gains,
            runs: values.runs,
            u0: values.u0,
            params: values.params,
            truth: values.truth,
            actuator: values.actuator,
            reference: values.reference,
            bounds: values.bounds,
            run: values.run,
            adaptation: values.adaptation,
        })
    }
}

/// The simulated plant's parameters once the design's are `params`: `[truth]`'s where it
/// sets one (`overrides`, by name), the design's otherwise. Of either kind of scenario.
pub(crate) fn followed_truth(
    names: &[String],
    overrides: &BTreeMap<String, f64>,
    params: &[f64],
) -> Vec<f64> {
    (names.iter().zip(params))
        .map(|(name, &design)| overrides.get(name).copied().unwrap_or(design))
        .collect()
}

/// Whether a robust case gives one value per parameter (`count`), which a sweep's cases do.
pub(crate) fn truth_of_count(truth: &[f64], count: usize) -> Result<(), String> {
    if truth.len() == count {
        Ok(())
    } else {
        Err(format!(
            "internal error: {} parameter values for {count}",
            truth.len()
        ))
    }
}

/// A scenario of either kind of plant: one input, or a block plant's several.
#[derive(Clone, Debug)]
pub enum AnyScenario {
    Single(Scenario),
    Block(BlockScenario),
}

impl AnyScenario {
    /// Reads, validates and designs a scenario file of either kind, to run.
    pub fn load(path: &Path) -> Result<AnyScenario, ScenarioError> {
        AnyScenario::from_toml_for(&read_scenario_file(path)?, path, Purpose::Run)
    }

    /// The spec first (its kind decides the format of the rest, and its sizes every list),
    /// then the scenario of its kind.
    pub fn from_toml_for(
        text: &str,
        path: &Path,
        purpose: Purpose,
    ) -> Result<AnyScenario, ScenarioError> {
        /// The one key every scenario has, read before the rest.
        #[derive(Deserialize)]
        struct SpecKey {
            spec: toml::Spanned<String>,
        }
        let shown = path.display().to_string();
        let source = TomlText::new(text);
        let key: SpecKey = toml::from_str(text).map_err(|error| {
            ScenarioError::one(source.parse_error(&shown, "scenario file", &error))
        })?;
        let (spec_path, spec_text, design) = spec_design(&key.spec, path, purpose, &source)?;
        if block::is_block(&design) {
            return BlockScenario::from_design(text, path, spec_path, &design)
                .map(AnyScenario::Block);
        }
        Scenario::from_design(text, path, (spec_path, spec_text, design)).map(AnyScenario::Single)
    }
}

/// A scenario file's stem, which names it in `summary.json` and the default output folder.
pub(crate) fn file_stem(path: &Path) -> String {
    path.file_stem().map_or_else(
        || "scenario".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// A scenario file's text, its size within [`MAX_SCENARIO_BYTES`].
fn read_scenario_file(path: &Path) -> Result<String, ScenarioError> {
    let shown = path.display().to_string();
    let size = std::fs::metadata(path)
        .map_err(|e| ScenarioError::one(format!("cannot read {shown}: {e}")))?
        .len();
    if size > MAX_SCENARIO_BYTES {
        return Err(ScenarioError::one(format!(
            "{shown}: the file has {size} bytes, more than {MAX_SCENARIO_BYTES}, the limit for a scenario"
        )));
    }
    std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::one(format!("cannot read {shown}: {e}")))
}

/// The scenario's spec, read and designed, with its path resolved against the scenario's
/// directory; an f32 spec is refused for a run.
fn spec_design(
    spec: &toml::Spanned<String>,
    path: &Path,
    purpose: Purpose,
    source: &TomlText<'_>,
) -> Result<(PathBuf, String, Design), ScenarioError> {
    let shown = path.display().to_string();
    let spec_path = path
        .parent()
        .unwrap_or_else(|| Path::new(""))
        .join(spec.get_ref());
    let spec_shown = spec_path.display().to_string();
    let spec_text = std::fs::read_to_string(&spec_path).map_err(|e| {
        ScenarioError::one(format!(
            "{shown}: `spec`{}: cannot read {spec_shown}: {e}",
            source.at(spec)
        ))
    })?;
    let design = design_from_toml(&spec_text, &spec_shown).map_err(|e| ScenarioError {
        messages: error_lines(&e)
            .into_iter()
            .map(|line| format!("{shown}: in its spec: {line}"))
            .collect(),
    })?;
    // The run-time evaluator computes in f64; an f32 design would be simulated as another
    // controller than the one it generates, so a run refuses it.
    if design.model().float() == FloatType::F32 && purpose == Purpose::Run {
        return Err(ScenarioError::one(format!(
            "{shown}: `spec`{}: {spec_shown} asks for `float = \"f32\"`, and scenarios run laws in f64 only (`backstep certify` takes it, and bounds its rounding); point the scenario at the spec without `float`, and run the f32 controller from Rust (docs/firmware.md)",
            source.at(spec)
        )));
    }
    Ok((spec_path, spec_text, design))
}
