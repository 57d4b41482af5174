//! The scenario file: a spec, its gains, initial states, actuator, reference, optional output
//! bounds and run settings, parsed and validated where they enter.
//!
//! Every value is checked here, with the key it came from and its line, so that a run
//! never starts from a value outside the law's domain; the rest of the crate takes a
//! [`Scenario`] as proof that its values are valid.

use backstep_design::{FloatType, TomlText, design_from_toml, error_lines};
use backstep_eval::Tapes;
use backstep_runtime::domain;
use backstep_runtime::integrate::{IntegrationError, Tolerances};
use backstep_runtime::reference::polynomial_derivative;
use backstep_runtime::sim::{ActuatorSemantics, MAX_SAMPLES, sample_count};
use backstep_runtime::{
    Actuator, ActuatorParams, Constant, Reference, Sampling, Sinusoid, SmoothStep,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// The largest scenario file read, in bytes.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// The most initial states (runs) one scenario holds.
pub const MAX_RUNS: usize = 1000;
/// The deepest nesting of `sum` signals.
pub const MAX_SIGNAL_DEPTH: usize = 8;
/// The most terms of one `sum`, and the most coefficients of one `polynomial`.
pub const MAX_SIGNAL_TERMS: usize = 64;

/// Why a scenario cannot be run: every message names the file and, where there is one, the
/// key and its line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", .messages.join("\nerror: "))]
pub struct ScenarioError {
    pub messages: Vec<String>,
}

impl ScenarioError {
    fn one(message: String) -> ScenarioError {
        ScenarioError {
            messages: vec![message],
        }
    }
}

/// The one collector of a scenario's problems: each message names the file, the key and,
/// where the key has one, its line, so that one pass reports every mistake.
pub struct Problems<'a> {
    file: String,
    source: Option<TomlText<'a>>,
    messages: Vec<String>,
}

impl<'a> Problems<'a> {
    /// A collector for the file `file`, whose text gives lines to byte offsets when known.
    pub fn new(file: &str, text: Option<&'a str>) -> Problems<'a> {
        Problems {
            file: file.to_owned(),
            source: text.map(TomlText::new),
            messages: Vec::new(),
        }
    }

    /// A problem with `key`, at the byte `offset` of the file's text when known.
    pub fn report(&mut self, key: &str, offset: Option<usize>, message: impl Into<String>) {
        let at = match (offset, &self.source) {
            (Some(offset), Some(source)) => format!(" (line {})", source.line(offset)),
            _ => String::new(),
        };
        self.messages
            .push(format!("{}: `{key}`{at}: {}", self.file, message.into()));
    }

    /// A problem with a value's key, at the value's line.
    pub fn report_at<T>(&mut self, key: &str, value: &Spanned<T>, message: impl Into<String>) {
        self.report(key, Some(value.span().start), message);
    }

    /// How many problems so far.
    pub fn len(&self) -> usize {
        self.messages.len()
    }

    /// Whether there is none so far.
    pub fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }

    /// Every problem as one error, or `Ok` when there is none.
    pub fn finish(self) -> Result<(), ScenarioError> {
        if self.messages.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError {
                messages: self.messages,
            })
        }
    }
}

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
    pub fn name(self) -> &'static str {
        match self {
            Semantics::Continuous => "continuous",
            Semantics::Sampled => "sampled",
        }
    }
}

/// A signal of time with every derivative: a reference or an output bound.
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    Constant(Constant),
    Sinusoid(Sinusoid),
    /// Coefficients in ascending powers of t.
    Polynomial(Vec<f64>),
    SmoothStep(SmoothStep),
    Sum(Vec<Signal>),
}

impl Reference for Signal {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        match self {
            Signal::Constant(c) => c.derivative(t, k),
            Signal::Sinusoid(s) => s.derivative(t, k),
            Signal::Polynomial(coefficients) => polynomial_derivative(coefficients, t, k),
            Signal::SmoothStep(s) => s.derivative(t, k),
            // Depth is at most MAX_SIGNAL_DEPTH, checked where the signal is read.
            Signal::Sum(terms) => terms.iter().map(|term| term.derivative(t, k)).sum(),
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
    pub path: PathBuf,
    /// The spec file, as the scenario names it, resolved against the scenario's directory.
    pub spec_path: PathBuf,
    /// The spec's plant and laws, compiled for evaluation at run time.
    pub tapes: Arc<Tapes>,
    /// The generated code's float type; f32 only for a scenario loaded to certify.
    pub float: FloatType,
    pub gains: Vec<f64>,
    /// One run per initial state, with its name.
    pub runs: Vec<(String, Vec<f64>)>,
    pub u0: f64,
    /// The design model's parameter values, in the spec's order.
    pub params: Vec<f64>,
    /// The simulated plant's parameter values: `params` with `[truth]` applied.
    pub truth: Vec<f64>,
    /// `[truth]` as written, by parameter name, so that a change of the design's values
    /// (an exploration's knob) leaves the mismatch where the file put it.
    pub truth_overrides: BTreeMap<String, f64>,
    /// The file's text: the exploration reads its `[explore]` table (with line numbers) and
    /// writes variants of it (best.toml).
    pub text: String,
    pub actuator: ActuatorParams,
    pub reference: Signal,
    pub bounds: Option<Bounds>,
    pub run: RunSettings,
}

impl Scenario {
    /// The file's stem, which names the scenario in `summary.json`.
    pub fn stem(&self) -> String {
        self.path.file_stem().map_or_else(
            || "scenario".to_owned(),
            |s| s.to_string_lossy().into_owned(),
        )
    }

    /// The plant's order.
    pub fn order(&self) -> usize {
        self.tapes.order()
    }

    /// Whether the simulated plant differs from the design model.
    pub fn has_mismatch(&self) -> bool {
        self.truth != self.params
    }

    /// Chooses the semantics (the `--semantics` flag), checking what it needs.
    pub fn with_semantics(mut self, semantics: Semantics) -> Result<Scenario, ScenarioError> {
        self.run.semantics = semantics;
        match sampling_problem(&self.run) {
            Some(problem) => Err(ScenarioError::one(format!(
                "{}: `run`: {problem}",
                self.path.display()
            ))),
            None => Ok(self),
        }
    }

    /// Checks the values a program may change after loading (an exploration's knobs: gains,
    /// actuator constants, ts, xi, delta, parameters) by the rules the file's values met.
    pub fn revalidate(&self) -> Result<(), ScenarioError> {
        let mut problems = Problems::new(&self.path.display().to_string(), None);
        let mut check = |key: &str, result: Result<(), String>| {
            if let Err(message) = result {
                problems.report(key, None, message);
            }
        };
        check(
            "gains",
            domain::gains(&self.gains).map_err(|e| e.to_string()),
        );
        match Actuator::new(self.actuator, self.tapes.gamma()) {
            Ok(model) => check(
                "u0",
                domain::input(&model, self.u0).map_err(|e| e.to_string()),
            ),
            Err(error) => check("actuator", Err(error.to_string())),
        }
        if let Some(Sampling { period, xi }) = self.run.sampling {
            for (key, value) in [("run.ts", period), ("run.xi", xi)] {
                if !(value.is_finite() && value > 0.0) {
                    check(key, Err(format!("{value} must be a finite number > 0")));
                }
            }
        }
        if let Some(problem) = sampling_problem(&self.run) {
            check("run", Err(problem));
        }
        if let Some(bounds) = &self.bounds {
            check(
                "bounds.delta",
                domain::delta(bounds.delta).map_err(|e| e.to_string()),
            );
        }
        for (name, value) in self.tapes.parameter_names().iter().zip(&self.params) {
            if !value.is_finite() {
                check(
                    &format!("params.{name}"),
                    Err(format!("{value} is not a finite number")),
                );
            }
        }
        problems.finish()
    }

    /// Reads, validates and designs a scenario file, to run.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::load_for(path, Purpose::Run)
    }

    /// Reads, validates and designs a scenario file, for `purpose`.
    pub fn load_for(path: &Path, purpose: Purpose) -> Result<Scenario, ScenarioError> {
        let shown = path.display().to_string();
        let size = std::fs::metadata(path)
            .map_err(|e| ScenarioError::one(format!("cannot read {shown}: {e}")))?
            .len();
        if size > MAX_SCENARIO_BYTES {
            return Err(ScenarioError::one(format!(
                "{shown}: the file has {size} bytes, more than {MAX_SCENARIO_BYTES}, the limit for a scenario"
            )));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::one(format!("cannot read {shown}: {e}")))?;
        Scenario::from_toml_for(&text, path, purpose)
    }

    /// Validates and designs a scenario from its text; `path` names it in messages and
    /// anchors the relative spec path.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_for(text, path, Purpose::Run)
    }

    /// [`Scenario::from_toml`], for `purpose`.
    pub fn from_toml_for(
        text: &str,
        path: &Path,
        purpose: Purpose,
    ) -> Result<Scenario, ScenarioError> {
        let shown = path.display().to_string();
        let source = TomlText::new(text);
        let raw: RawScenario = toml::from_str(text).map_err(|error| {
            ScenarioError::one(source.parse_error(&shown, "scenario file", &error))
        })?;
        let mut cx = Checker {
            source,
            problems: Problems::new(&shown, Some(text)),
        };

        // The spec first: its order sizes every list below.
        let spec_path = path
            .parent()
            .unwrap_or_else(|| Path::new(""))
            .join(raw.spec.get_ref());
        let spec_shown = spec_path.display().to_string();
        let spec_text = std::fs::read_to_string(&spec_path).map_err(|e| {
            ScenarioError::one(format!(
                "{shown}: `spec`{}: cannot read {spec_shown}: {e}",
                cx.source.at(&raw.spec)
            ))
        })?;
        let design = design_from_toml(&spec_text, &spec_shown).map_err(|e| ScenarioError {
            messages: error_lines(&e)
                .into_iter()
                .map(|line| format!("{shown}: in its spec: {line}"))
                .collect(),
        })?;
        // The run-time evaluator computes in f64; an f32 design would be simulated as
        // another controller than the one it generates, so a run refuses it.
        let float = design.model().float();
        if float == FloatType::F32 && purpose == Purpose::Run {
            return Err(ScenarioError::one(format!(
                "{shown}: `spec`{}: {spec_shown} asks for `float = \"f32\"`, and scenarios run laws in f64 only (`backstep certify` takes it, and bounds its rounding); point the scenario at the spec without `float`, and run the f32 controller from Rust (docs/firmware.md)",
                cx.source.at(&raw.spec)
            )));
        }
        let tapes = Tapes::compile(&design);
        let n = tapes.order();

        let gains = cx.gains(&raw.gains, n);
        let runs = cx.runs(&raw.x0, raw.names.as_ref(), n);
        let u0 = raw.u0.as_ref().map_or(0.0, |u0| {
            cx.finite("u0", u0);
            *u0.get_ref()
        });
        let (params, truth) = cx.parameters(&tapes, &raw.params, &raw.truth);
        let actuator = cx.actuator(&raw.actuator, design.model().gamma());
        if let Some((_, model)) = &actuator
            && let Err(error) = domain::input(model, u0)
        {
            cx.report(
                "u0",
                raw.u0.as_ref().map(|v| v.span().start),
                error.to_string(),
            );
        }
        let actuator = actuator.map(|(params, _)| params);
        let reference = cx.signal("reference", &raw.reference, n, 0);
        let bounds = raw.bounds.as_ref().and_then(|bounds| {
            let at = bounds.span().start;
            let raw_bounds = bounds.get_ref();
            if let Err(error) = domain::delta(raw_bounds.delta) {
                cx.report("bounds.delta", Some(at), error.to_string());
            }
            let lower = cx.signal("bounds.lower", &raw_bounds.lower, n, 0);
            let upper = cx.signal("bounds.upper", &raw_bounds.upper, n, 0);
            Some(Bounds {
                delta: raw_bounds.delta,
                lower: lower?,
                upper: upper?,
            })
        });
        let run = cx.run(&raw.run);
        cx.problems.finish()?;
        let (Some(actuator), Some(reference), Some(run)) = (actuator, reference, run) else {
            unreachable!("a value that failed its check reported a message");
        };
        Ok(Scenario {
            truth_overrides: raw
                .truth
                .iter()
                .map(|(name, value)| (name.clone(), *value.get_ref()))
                .collect(),
            text: text.to_owned(),
            path: path.to_owned(),
            spec_path,
            tapes: Arc::new(tapes),
            float,
            gains,
            runs,
            u0,
            params,
            truth,
            actuator,
            reference,
            bounds,
            run,
        })
    }
}

/// The scenario file format. It is a contract: keep these keys, add only optional ones.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    spec: Spanned<String>,
    gains: Spanned<Vec<f64>>,
    x0: Spanned<Vec<Vec<f64>>>,
    /// Optional: a name per initial state, for the table, the CSVs and the figure.
    names: Option<Spanned<Vec<String>>>,
    u0: Option<Spanned<f64>>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<f64>>,
    #[serde(default)]
    truth: BTreeMap<String, Spanned<f64>>,
    actuator: Spanned<RawActuator>,
    reference: Spanned<RawSignal>,
    bounds: Option<Spanned<RawBounds>>,
    run: Spanned<RawRun>,
    /// Optional: the design exploration's settings, read by `explore.rs`; a scenario with
    /// them still simulates its own values.
    #[allow(dead_code)]
    explore: Option<toml::Value>,
    /// Optional: the operating box of `backstep certify`, read by `certify.rs`.
    #[allow(dead_code)]
    certify: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawActuator {
    u_min: f64,
    u_max: f64,
    p1: f64,
    p2: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBounds {
    delta: f64,
    lower: Spanned<RawSignal>,
    upper: Spanned<RawSignal>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RawSignal {
    Constant {
        value: f64,
    },
    Sinusoid {
        #[serde(default)]
        offset: f64,
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
    },
    Polynomial {
        coefficients: Vec<f64>,
    },
    SmoothStep {
        from: f64,
        to: f64,
        start: f64,
        duration: f64,
    },
    Sum {
        terms: Vec<RawSignal>,
    },
}

impl RawSignal {
    /// A signal of one kind, its values checked; the message says what is wrong. A sum's
    /// terms are signals of their own, which `Checker::signal_at` reads one by one.
    fn checked(&self, n: usize) -> Result<Signal, String> {
        let finite = |values: &[f64], names: &str| {
            if values.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(format!("{names} must be finite numbers"))
            }
        };
        match *self {
            RawSignal::Constant { value } => {
                if !value.is_finite() {
                    return Err(format!("value = {value} is not a finite number"));
                }
                Ok(Signal::Constant(Constant(value)))
            }
            RawSignal::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
            } => {
                finite(
                    &[offset, amplitude, frequency, phase],
                    "offset, amplitude, frequency and phase",
                )?;
                Ok(Signal::Sinusoid(Sinusoid {
                    offset,
                    amplitude,
                    frequency,
                    phase,
                }))
            }
            RawSignal::Polynomial { ref coefficients } => {
                if coefficients.is_empty() || coefficients.len() > MAX_SIGNAL_TERMS {
                    return Err(format!(
                        "a polynomial takes 1 to {MAX_SIGNAL_TERMS} coefficients, in ascending powers of t; {} given",
                        coefficients.len()
                    ));
                }
                if !coefficients.iter().all(|v| v.is_finite()) {
                    return Err("every coefficient must be a finite number".to_owned());
                }
                Ok(Signal::Polynomial(coefficients.clone()))
            }
            RawSignal::SmoothStep {
                from,
                to,
                start,
                duration,
            } => {
                finite(&[from, to, start, duration], "from, to, start and duration")?;
                if duration <= 0.0 {
                    return Err(format!("duration = {duration} must be > 0"));
                }
                Ok(Signal::SmoothStep(SmoothStep {
                    from,
                    to,
                    start,
                    duration,
                    smoothness: (n + 1) as u32,
                }))
            }
            RawSignal::Sum { .. } => Err("a sum is read term by term".to_owned()),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    t_end: f64,
    semantics: Semantics,
    ts: Option<f64>,
    xi: Option<f64>,
    /// Optional: "physical" (default) or "filter", what the sampled loop's command drives.
    actuator: Option<RawActuatorSemantics>,
    /// Optional: the integrator's relative and absolute tolerances (defaults 1e-9, 1e-12).
    rtol: Option<f64>,
    atol: Option<f64>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum RawActuatorSemantics {
    Physical,
    Filter,
}

/// Collects every problem of a scenario, each naming its key and line, so that one pass
/// reports them all.
struct Checker<'a> {
    source: TomlText<'a>,
    problems: Problems<'a>,
}

impl Checker<'_> {
    fn report(&mut self, key: &str, offset: Option<usize>, message: String) {
        self.problems.report(key, offset, message);
    }

    fn finite(&mut self, key: &str, value: &Spanned<f64>) {
        if !value.get_ref().is_finite() {
            self.report(
                key,
                Some(value.span().start),
                format!("{} is not a finite number", value.get_ref()),
            );
        }
    }

    fn gains(&mut self, gains: &Spanned<Vec<f64>>, n: usize) -> Vec<f64> {
        let at = Some(gains.span().start);
        let values = gains.get_ref();
        if values.len() != n + 1 {
            self.report(
                "gains",
                at,
                format!(
                    "{} gains given; a plant of order {n} takes {} (k_1 .. k_{})",
                    values.len(),
                    n + 1,
                    n + 1
                ),
            );
        } else if let Err(error) = domain::gains(values) {
            self.report("gains", at, error.to_string());
        }
        values.clone()
    }

    fn runs(
        &mut self,
        x0: &Spanned<Vec<Vec<f64>>>,
        names: Option<&Spanned<Vec<String>>>,
        n: usize,
    ) -> Vec<(String, Vec<f64>)> {
        let at = Some(x0.span().start);
        let states = x0.get_ref();
        if states.is_empty() {
            self.report(
                "x0",
                at,
                "no initial state given; give at least one, like x0 = [[0.0, 0.0]]".to_owned(),
            );
        }
        if states.len() > MAX_RUNS {
            self.report(
                "x0",
                at,
                format!(
                    "{} initial states, more than {MAX_RUNS}, the limit",
                    states.len()
                ),
            );
        }
        for (i, x) in states.iter().enumerate() {
            if x.len() != n {
                self.report(
                    "x0",
                    at,
                    format!(
                        "initial state {i} has {} entries; the plant has {n} states",
                        x.len()
                    ),
                );
            } else if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
                self.report(
                    "x0",
                    at,
                    format!("initial state {i} has {bad}, not a finite number"),
                );
            }
        }
        let names: Vec<String> = match names {
            Some(names) if names.get_ref().len() != states.len() => {
                self.report(
                    "names",
                    Some(names.span().start),
                    format!(
                        "{} names for {} initial states; give one per state",
                        names.get_ref().len(),
                        states.len()
                    ),
                );
                Vec::new()
            }
            Some(names) => {
                let list = names.get_ref();
                let valid = |name: &String| {
                    !name.is_empty()
                        && name.len() <= 64
                        && name
                            .chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                };
                if let Some(bad) = list.iter().find(|name| !valid(name)) {
                    self.report(
                        "names",
                        Some(names.span().start),
                        format!(
                            "{bad:?} cannot name a run's files; use 1 to 64 letters, digits, `_` or `-`"
                        ),
                    );
                }
                let distinct: std::collections::BTreeSet<&String> = list.iter().collect();
                if distinct.len() != list.len() {
                    self.report(
                        "names",
                        Some(names.span().start),
                        "two runs have the same name; each names its own CSV".to_owned(),
                    );
                }
                list.clone()
            }
            None => (1..=states.len()).map(|i| format!("run{i}")).collect(),
        };
        names.into_iter().zip(states.iter().cloned()).collect()
    }

    /// The design's parameter values (the spec's, with `[params]` applied) and the
    /// simulated plant's (those, with `[truth]` applied).
    fn parameters(
        &mut self,
        tapes: &Tapes,
        overrides: &BTreeMap<String, Spanned<f64>>,
        truth: &BTreeMap<String, Spanned<f64>>,
    ) -> (Vec<f64>, Vec<f64>) {
        let names = tapes.parameter_names();
        let valid_names = || {
            if names.is_empty() {
                "the spec has no parameters".to_owned()
            } else {
                format!("the spec's parameters are {}", quoted(names))
            }
        };
        for (table, values) in [("params", overrides), ("truth", truth)] {
            for (name, value) in values {
                let key = format!("{table}.{name}");
                if !names.contains(name) {
                    self.report(
                        &key,
                        Some(value.span().start),
                        format!("no parameter `{name}`; {}", valid_names()),
                    );
                }
                self.finite(&key, value);
            }
        }
        let mut params = Vec::with_capacity(names.len());
        for (name, default) in names.iter().zip(tapes.parameter_defaults()) {
            match overrides.get(name).map(|v| *v.get_ref()).or(*default) {
                Some(value) => params.push(value),
                None => {
                    self.report(
                        "params",
                        None,
                        format!(
                            "parameter `{name}` has no value in the spec; give it one in [params]"
                        ),
                    );
                    params.push(f64::NAN);
                }
            }
        }
        let simulated = names
            .iter()
            .zip(&params)
            .map(|(name, design)| truth.get(name).map_or(*design, |v| *v.get_ref()))
            .collect();
        (params, simulated)
    }

    /// The actuator's constants, checked by the runtime's own model (with the spec's gamma).
    fn actuator(
        &mut self,
        raw: &Spanned<RawActuator>,
        gamma: f64,
    ) -> Option<(ActuatorParams, Actuator)> {
        let a = raw.get_ref();
        let params = ActuatorParams {
            u_min: a.u_min,
            u_max: a.u_max,
            p1: a.p1,
            p2: a.p2,
        };
        match Actuator::new(params, gamma) {
            Ok(model) => Some((params, model)),
            Err(error) => {
                self.report("actuator", Some(raw.span().start), error.to_string());
                None
            }
        }
    }

    /// A signal, checked: finite values, a positive duration, nesting and sizes within
    /// their limits. A smooth step is made C^(n+1), as smooth as the law needs.
    fn signal(
        &mut self,
        key: &str,
        raw: &Spanned<RawSignal>,
        n: usize,
        depth: usize,
    ) -> Option<Signal> {
        let at = raw.span().start;
        self.signal_at(key, raw.get_ref(), at, n, depth)
    }

    fn signal_at(
        &mut self,
        key: &str,
        raw: &RawSignal,
        at: usize,
        n: usize,
        depth: usize,
    ) -> Option<Signal> {
        let RawSignal::Sum { terms } = raw else {
            return match raw.checked(n) {
                Ok(signal) => Some(signal),
                Err(message) => {
                    self.report(key, Some(at), message);
                    None
                }
            };
        };
        if depth + 1 >= MAX_SIGNAL_DEPTH {
            self.report(
                key,
                Some(at),
                format!("sums are nested more than {MAX_SIGNAL_DEPTH} deep, the limit"),
            );
            return None;
        }
        if terms.is_empty() || terms.len() > MAX_SIGNAL_TERMS {
            self.report(
                key,
                Some(at),
                format!(
                    "a sum takes 1 to {MAX_SIGNAL_TERMS} terms; {} given",
                    terms.len()
                ),
            );
            return None;
        }
        // Every term is checked, so one pass reports every bad one.
        let checked: Vec<Option<Signal>> = terms
            .iter()
            .enumerate()
            .map(|(i, term)| self.signal_at(&format!("{key}.terms[{i}]"), term, at, n, depth + 1))
            .collect();
        checked
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .map(Signal::Sum)
    }

    fn run(&mut self, raw: &Spanned<RawRun>) -> Option<RunSettings> {
        let at = raw.span().start;
        let r = raw.get_ref();
        let before = self.problems.len();
        if !(r.t_end.is_finite() && r.t_end > 0.0) {
            self.report(
                "run.t_end",
                Some(at),
                format!("t_end = {} must be a finite number > 0", r.t_end),
            );
        }
        for (key, value) in [("run.ts", r.ts), ("run.xi", r.xi)] {
            if let Some(v) = value
                && !(v.is_finite() && v > 0.0)
            {
                self.report(key, Some(at), format!("{v} must be a finite number > 0"));
            }
        }
        let defaults = Tolerances::default();
        let tolerances = Tolerances {
            rtol: r.rtol.unwrap_or(defaults.rtol),
            atol: r.atol.unwrap_or(defaults.atol),
            ..defaults
        };
        if let Err(IntegrationError::InvalidTolerance {
            name,
            value,
            requirement,
        }) = tolerances.validate()
        {
            self.report(
                &format!("run.{name}"),
                Some(at),
                format!("{value} is out of range; it must satisfy {requirement}"),
            );
        }
        let settings = RunSettings {
            tolerances,
            t_end: r.t_end,
            semantics: r.semantics,
            sampling: r.ts.zip(r.xi).map(|(period, xi)| Sampling { period, xi }),
            actuator: match r.actuator {
                None | Some(RawActuatorSemantics::Physical) => ActuatorSemantics::Physical,
                Some(RawActuatorSemantics::Filter) => ActuatorSemantics::Filter,
            },
        };
        if self.problems.len() > before {
            return None;
        }
        if r.ts.is_some() != r.xi.is_some() {
            self.report(
                "run",
                Some(at),
                "give both ts and xi, or neither (they are the sampled controller's)".to_owned(),
            );
            return None;
        }
        if let Some(problem) = sampling_problem(&settings) {
            self.report("run", Some(at), problem);
            return None;
        }
        Some(settings)
    }
}

/// What is wrong with the run settings for the sampled semantics, if it is chosen: it needs
/// ts and xi, ts <= t_end, and a sample count within the runtime's limit.
fn sampling_problem(run: &RunSettings) -> Option<String> {
    if run.semantics != Semantics::Sampled {
        return None;
    }
    let Some(Sampling { period: ts, .. }) = run.sampling else {
        return Some(
            "the sampled semantics needs ts and xi; add them to [run], or run with --semantics continuous"
                .to_owned(),
        );
    };
    if ts > run.t_end {
        return Some(format!(
            "ts = {ts} is longer than t_end = {}; a run needs at least one full sample",
            run.t_end
        ));
    }
    let samples = sample_count(run.t_end, ts);
    (samples > MAX_SAMPLES as f64).then(|| {
        format!(
            "t_end / ts = {samples:.3e} samples, more than {MAX_SAMPLES}, the limit; shorten t_end or lengthen ts"
        )
    })
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
