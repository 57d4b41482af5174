//! The scenario of a block plant (several inputs, docs/mimo.md): a reference per output, an
//! actuator per input, gains per level and channel, bounds per output, each value checked
//! where it enters, with its key and line.
//!
//! Where a value can be given once for every channel or once per channel, a number (or a
//! table without a channel's name) is every channel's and a list (or `[table.name]`) is per
//! channel; a channel's own table takes precedence over the shared one, key by key for an
//! actuator and whole for a signal.

use super::check::{Checker, rules};
use super::problems::{Problems, ScenarioError};
use super::raw::RawRun;
use super::signal::{RawSignal, Signal};
use super::{RunSettings, Semantics};
use backstep_design::{Design, LawKind, TomlText};
use backstep_eval::Tapes;
use backstep_runtime::sim::ActuatorSemantics;
use backstep_runtime::{Actuator, ActuatorParams};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// A value for every channel, or one per channel.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub(super) enum PerChannel {
    Every(f64),
    Each(Vec<f64>),
}

impl PerChannel {
    /// The m values, or a message when a list has another length.
    fn values(&self, m: usize, names: &[String]) -> Result<Vec<f64>, String> {
        match self {
            PerChannel::Every(value) => Ok(vec![*value; m]),
            PerChannel::Each(values) if values.len() == m => Ok(values.clone()),
            PerChannel::Each(values) => Err(format!(
                "{} values given; give one number for every channel, or {m}, one each for {}",
                values.len(),
                quoted(names)
            )),
        }
    }
}

/// A block scenario as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBlockScenario {
    /// Read first, by `AnyScenario`, whose design decides this format.
    #[allow(dead_code)]
    spec: Spanned<String>,
    gains: Spanned<Vec<PerChannel>>,
    x0: Spanned<Vec<Vec<f64>>>,
    names: Option<Spanned<Vec<String>>>,
    u0: Option<Spanned<PerChannel>>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<f64>>,
    #[serde(default)]
    truth: BTreeMap<String, Spanned<f64>>,
    actuator: Spanned<BTreeMap<String, Spanned<toml::Value>>>,
    reference: Spanned<BTreeMap<String, Spanned<toml::Value>>>,
    bounds: Option<Spanned<BTreeMap<String, Spanned<toml::Value>>>>,
    run: Spanned<RawBlockRun>,
    adaptation: Option<Spanned<toml::Value>>,
    /// Read by the workflows that take a block scenario, when they do.
    #[allow(dead_code)]
    explore: Option<toml::Value>,
    #[allow(dead_code)]
    certify: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBlockRun {
    t_end: f64,
    semantics: Semantics,
    ts: Option<f64>,
    xi: Option<Spanned<PerChannel>>,
    actuator: Option<super::raw::RawActuatorSemantics>,
    rtol: Option<f64>,
    atol: Option<f64>,
    record_every: Option<u64>,
}

/// The barrier law's settings of a block scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockBounds {
    /// Each output's delta (an unbounded output's is unread).
    pub delta: Vec<f64>,
    /// Each output's [lower, upper], `None` for an output the spec leaves `unbounded`.
    pub outputs: Vec<Option<[Signal; 2]>>,
}

/// A valid block scenario: its spec designed and compiled, every value in its law's domain.
#[derive(Clone, Debug)]
pub struct BlockScenario {
    pub(super) path: PathBuf,
    pub(super) spec_path: PathBuf,
    pub(super) tapes: Arc<Tapes>,
    pub(super) text: String,
    /// Flat: level by level, each level's channels in order, the actuators' last.
    pub(super) gains: Vec<f64>,
    pub(super) runs: Vec<(String, Vec<f64>)>,
    pub(super) u0: Vec<f64>,
    pub(super) params: Vec<f64>,
    pub(super) truth: Vec<f64>,
    pub(super) actuators: Vec<ActuatorParams>,
    pub(super) references: Vec<Signal>,
    pub(super) bounds: Option<BlockBounds>,
    pub(super) run: RunSettings,
    /// Each input's command bound xi_j (the sampled controller's), when given.
    pub(super) xi: Option<Vec<f64>>,
    /// The simulated plant's parameters `[truth]` sets, by name: the others follow the
    /// design's when a knob moves them.
    pub(super) truth_overrides: BTreeMap<String, f64>,
}

impl BlockScenario {
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn spec_path(&self) -> &Path {
        &self.spec_path
    }

    pub fn tapes(&self) -> &Arc<Tapes> {
        &self.tapes
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// The gains, flat: level by level, each level's channels in order, the actuators' last.
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    pub fn runs(&self) -> &[(String, Vec<f64>)] {
        &self.runs
    }

    /// Each actuator's initial input.
    pub fn u0(&self) -> &[f64] {
        &self.u0
    }

    pub fn params(&self) -> &[f64] {
        &self.params
    }

    pub fn truth(&self) -> &[f64] {
        &self.truth
    }

    pub fn actuators(&self) -> &[ActuatorParams] {
        &self.actuators
    }

    /// Each output's reference.
    pub fn references(&self) -> &[Signal] {
        &self.references
    }

    pub fn bounds(&self) -> Option<&BlockBounds> {
        self.bounds.as_ref()
    }

    pub fn run(&self) -> &RunSettings {
        &self.run
    }

    /// Each input's command bound xi_j, in the sampled semantics only.
    pub fn sampled_xi(&self) -> Option<&[f64]> {
        (self.run.semantics == Semantics::Sampled)
            .then_some(self.xi.as_deref())
            .flatten()
    }

    /// The law it runs: the barrier law where it has `[bounds]`.
    pub fn law(&self) -> LawKind {
        match self.bounds {
            Some(_) => LawKind::Constrained,
            None => LawKind::Tracking,
        }
    }

    /// The file's stem, which names the scenario in `summary.json`.
    pub fn stem(&self) -> String {
        super::file_stem(&self.path)
    }

    /// The outputs' names (the first level's states).
    pub fn output_names(&self) -> &[String] {
        &self.tapes.state_names()[..self.tapes.shape().inputs()]
    }

    pub fn input_names(&self) -> &[String] {
        self.tapes.input_names()
    }

    pub fn has_mismatch(&self) -> bool {
        self.truth != self.params
    }

    pub(crate) fn failure(&self, message: impl std::fmt::Display) -> ScenarioError {
        ScenarioError::one(format!("{}: {message}", self.path.display()))
    }

    /// Chooses the semantics (the `--semantics` flag), checking what it needs.
    pub fn with_semantics(mut self, semantics: Semantics) -> Result<BlockScenario, ScenarioError> {
        self.run.semantics = semantics;
        match rules::sampling(&self.run) {
            Err(problem) => Err(ScenarioError::one(format!(
                "{}: `run`: {problem}",
                self.path.display()
            ))),
            Ok(()) => Ok(self),
        }
    }

    /// Chooses what the sampled loop's held commands drive (`[run] actuator`).
    pub fn with_actuator_semantics(mut self, actuator: ActuatorSemantics) -> BlockScenario {
        self.run.actuator = actuator;
        self
    }

    /// Reads and checks a block scenario whose spec is designed (`design`, read from
    /// `spec_path`): every value checked in one pass.
    pub(super) fn from_design(
        text: &str,
        path: &Path,
        spec_path: PathBuf,
        design: &Design,
    ) -> Result<BlockScenario, ScenarioError> {
        let shown = path.display().to_string();
        let source = TomlText::new(text);
        let raw: RawBlockScenario = toml::from_str(text).map_err(|error| {
            ScenarioError::one(source.parse_error(&shown, "scenario file", &error))
        })?;
        let mut cx = Checker {
            problems: Problems::new(&shown, Some(text)),
        };
        let tapes = Tapes::compile(design);
        let values = BlockValues::read(&mut cx, &raw, &tapes, design);
        cx.problems.finish()?;
        let Some(values) = values else {
            unreachable!("a value that failed its check reported a message");
        };
        Ok(BlockScenario {
            truth_overrides: (raw.truth.iter())
                .map(|(name, value)| (name.clone(), *value.get_ref()))
                .collect(),
            path: path.to_owned(),
            spec_path,
            tapes: Arc::new(tapes),
            text: text.to_owned(),
            gains: values.gains,
            runs: values.runs,
            u0: values.u0,
            params: values.params,
            truth: values.truth,
            actuators: values.actuators,
            references: values.references,
            bounds: values.bounds,
            run: values.run,
            xi: values.xi,
        })
    }
}

/// A block scenario's values, each checked.
struct BlockValues {
    gains: Vec<f64>,
    runs: Vec<(String, Vec<f64>)>,
    u0: Vec<f64>,
    params: Vec<f64>,
    truth: Vec<f64>,
    actuators: Vec<ActuatorParams>,
    references: Vec<Signal>,
    bounds: Option<BlockBounds>,
    run: RunSettings,
    xi: Option<Vec<f64>>,
}

/// What a channel's value is read against: the plant's outputs or its inputs.
struct Channels<'a> {
    names: &'a [String],
    what: &'static str,
}

impl BlockValues {
    fn read(
        cx: &mut Checker<'_>,
        raw: &RawBlockScenario,
        tapes: &Tapes,
        design: &Design,
    ) -> Option<BlockValues> {
        let shape = tapes.shape();
        let (m, levels) = (shape.inputs(), shape.order());
        let outputs = Channels {
            names: &tapes.state_names()[..m],
            what: "output",
        };
        let inputs = Channels {
            names: tapes.input_names(),
            what: "input",
        };
        if let Some(adaptation) = &raw.adaptation {
            cx.report(
                "adaptation",
                Some(adaptation.span().start),
                "a block plant's laws estimate nothing (its spec lists no unknowns); remove [adaptation]".to_owned(),
            );
        }
        let gains = gains(cx, &raw.gains, m, levels);
        let runs = cx.runs(&raw.x0, raw.names.as_ref(), shape.states());
        let u0 = match &raw.u0 {
            None => Some(vec![0.0; m]),
            Some(u0) => per_channel(cx, "u0", u0, &inputs),
        };
        let (params, truth) = cx.parameters(tapes, &raw.params, &raw.truth);
        let gamma = design.model().gamma();
        let actuators = actuators(cx, &raw.actuator, &inputs, gamma, u0.as_deref());
        let references = signals(cx, "reference", &raw.reference, &outputs, levels);
        let bounds = match &raw.bounds {
            None => Some(None),
            Some(b) => bounds(cx, b, &outputs, tapes.bounded_outputs(), levels).map(Some),
        };
        let (run, xi) = block_run(cx, &raw.run, &inputs)?;
        Some(BlockValues {
            gains: gains?,
            runs,
            u0: u0?,
            params,
            truth,
            actuators: actuators?,
            references: references?.into_iter().collect::<Option<Vec<_>>>()?,
            bounds: bounds?,
            run,
            xi,
        })
    }
}

/// `gains`: one entry per level and the actuators' (levels + 1), each a number (every
/// channel) or a list of m; each gain finite and > 0.
fn gains(
    cx: &mut Checker<'_>,
    raw: &Spanned<Vec<PerChannel>>,
    m: usize,
    levels: usize,
) -> Option<Vec<f64>> {
    let at = Some(raw.span().start);
    let entries = raw.get_ref();
    if entries.len() != levels + 1 {
        cx.report(
            "gains",
            at,
            format!(
                "{} entries given; a plant of {levels} levels takes {}, one per level and the actuators' last, each a number (every channel) or a list of {m} (one per channel), like gains = [[2.0, 3.0], 2.0, 1.0]",
                entries.len(),
                levels + 1
            ),
        );
        return None;
    }
    let mut flat = Vec::with_capacity((levels + 1) * m);
    for (i, entry) in entries.iter().enumerate() {
        match entry {
            PerChannel::Every(k) => flat.extend(std::iter::repeat_n(*k, m)),
            PerChannel::Each(ks) if ks.len() == m => flat.extend(ks),
            PerChannel::Each(ks) => {
                cx.report(
                    &format!("gains[{i}]"),
                    at,
                    format!(
                        "{} gains given; give one number for every channel, or {m}",
                        ks.len()
                    ),
                );
                return None;
            }
        }
    }
    if let Some((i, &k)) = flat
        .iter()
        .enumerate()
        .find(|(_, k)| !(k.is_finite() && **k > 0.0))
    {
        cx.report(
            &format!("gains[{}][{}]", i / m, i % m),
            at,
            format!("gain {k} must be a finite number greater than 0"),
        );
        return None;
    }
    Some(flat)
}

/// A value for every channel or one per channel, each finite.
fn per_channel(
    cx: &mut Checker<'_>,
    key: &str,
    raw: &Spanned<PerChannel>,
    channels: &Channels<'_>,
) -> Option<Vec<f64>> {
    let at = Some(raw.span().start);
    match raw.get_ref().values(channels.names.len(), channels.names) {
        Err(message) => {
            cx.report(key, at, message);
            None
        }
        Ok(values) => match values.iter().find(|v| !v.is_finite()) {
            Some(bad) => {
                cx.report(key, at, format!("{bad} is not a finite number"));
                None
            }
            None => Some(values),
        },
    }
}

/// A table shared by every channel, with `[table.name]` tables of channels' own: the shared
/// keys, and each channel's table by name. A key that is neither a shared key nor a
/// channel's name is refused, naming both.
type Split<'t> = (toml::Table, BTreeMap<&'t str, &'t Spanned<toml::Value>>);

fn split<'t>(
    cx: &mut Checker<'_>,
    key: &str,
    table: &'t BTreeMap<String, Spanned<toml::Value>>,
    channels: &Channels<'_>,
    shared_keys: &[&str],
) -> Option<Split<'t>> {
    let mut shared = toml::Table::new();
    let mut own = BTreeMap::new();
    let mut ok = true;
    for (name, value) in table {
        if channels.names.contains(name) {
            if !value.get_ref().is_table() {
                cx.report(
                    &format!("{key}.{name}"),
                    Some(value.span().start),
                    format!("the {} `{name}`'s {key} must be a table", channels.what),
                );
                ok = false;
            }
            own.insert(name.as_str(), value);
        } else if shared_keys.contains(&name.as_str()) {
            shared.insert(name.clone(), value.get_ref().clone());
        } else {
            cx.report(
                &format!("{key}.{name}"),
                Some(value.span().start),
                format!(
                    "`{name}` is neither a key of [{key}] ({}) nor an {} of the plant ({})",
                    shared_keys.join(", "),
                    channels.what,
                    quoted(channels.names)
                ),
            );
            ok = false;
        }
    }
    ok.then_some((shared, own))
}

/// `[actuator]`: u_min, u_max, p1, p2 for every input, and `[actuator.name]` an input's
/// own, key by key over the shared ones; each actuator checked by the runtime's model, and
/// u0 strictly inside its bounds.
fn actuators(
    cx: &mut Checker<'_>,
    raw: &Spanned<BTreeMap<String, Spanned<toml::Value>>>,
    inputs: &Channels<'_>,
    gamma: f64,
    u0: Option<&[f64]>,
) -> Option<Vec<ActuatorParams>> {
    let keys = ["u_min", "u_max", "p1", "p2"];
    let (shared, own) = split(cx, "actuator", raw.get_ref(), inputs, &keys)?;
    let mut actuators = Vec::with_capacity(inputs.names.len());
    let mut ok = true;
    for (j, name) in inputs.names.iter().enumerate() {
        let mut table = shared.clone();
        let mut at = raw.span().start;
        if let Some(value) = own.get(name.as_str()) {
            at = value.span().start;
            if let Some(overrides) = value.get_ref().as_table() {
                table.extend(overrides.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
        }
        let key = format!("actuator.{name}");
        let read: Result<super::raw::RawActuator, _> = toml::Value::Table(table).try_into();
        let params = match read {
            Ok(a) => ActuatorParams {
                u_min: a.u_min,
                u_max: a.u_max,
                p1: a.p1,
                p2: a.p2,
            },
            Err(e) => {
                cx.report(
                    &key,
                    Some(at),
                    format!("{}; give u_min, u_max, p1 and p2 in [actuator] (every input) or in [actuator.{name}]", e.message()),
                );
                ok = false;
                continue;
            }
        };
        match rules::actuator(params, gamma) {
            Err(message) => {
                cx.report(&key, Some(at), message);
                ok = false;
            }
            Ok(model) => {
                if let Some(u0) = u0
                    && let Err(message) = rules::input(&model, u0[j])
                {
                    cx.report(&format!("u0[{j}]"), Some(at), message);
                    ok = false;
                }
                actuators.push(params);
            }
        }
    }
    ok.then_some(actuators)
}

/// A signal per output: `[key.name]` an output's own, else the shared `[key]` (a table
/// with `kind`); an output with neither is refused. `None` in the list for an output whose
/// signal did not check (its problem reported); `None` for the whole where the table did
/// not split.
fn signals(
    cx: &mut Checker<'_>,
    key: &str,
    raw: &Spanned<BTreeMap<String, Spanned<toml::Value>>>,
    outputs: &Channels<'_>,
    levels: usize,
) -> Option<Vec<Option<Signal>>> {
    let keys = [
        "kind",
        "value",
        "offset",
        "amplitude",
        "frequency",
        "phase",
        "coefficients",
        "from",
        "to",
        "start",
        "duration",
        "terms",
    ];
    let (shared, own) = split(cx, key, raw.get_ref(), outputs, &keys)?;
    let list = outputs.names.iter().map(|name| {
        let (table, at) = match own.get(name.as_str()) {
            Some(value) => (value.get_ref().clone(), value.span().start),
            None if !shared.is_empty() => (toml::Value::Table(shared.clone()), raw.span().start),
            None => {
                cx.report(
                    &format!("{key}.{name}"),
                    Some(raw.span().start),
                    format!("the output `{name}` has no {key}; give it [{key}.{name}], or give [{key}] a `kind` for every output"),
                );
                return None;
            }
        };
        signal_value(cx, &format!("{key}.{name}"), table, at, levels)
    });
    Some(list.collect())
}

/// One signal from its table's value.
fn signal_value(
    cx: &mut Checker<'_>,
    key: &str,
    value: toml::Value,
    at: usize,
    levels: usize,
) -> Option<Signal> {
    match value.try_into::<RawSignal>() {
        Ok(raw) => cx.signal_at(key, &raw, at, levels, 0),
        Err(e) => {
            cx.report(key, Some(at), format!("not a signal: {}", e.message()));
            None
        }
    }
}

/// `[bounds]`: delta (a number, or one per output), and lower and upper for every bounded
/// output or in `[bounds.name]` an output's own. An output the spec leaves `unbounded` takes
/// none; every other output needs both.
fn bounds(
    cx: &mut Checker<'_>,
    raw: &Spanned<BTreeMap<String, Spanned<toml::Value>>>,
    outputs: &Channels<'_>,
    bounded: &[bool],
    levels: usize,
) -> Option<BlockBounds> {
    let keys = ["delta", "lower", "upper"];
    let (shared, own) = split(cx, "bounds", raw.get_ref(), outputs, &keys)?;
    let at = raw.span().start;
    let delta = bounds_delta(cx, shared.get("delta"), at, outputs, bounded);
    let mut per_output = Vec::with_capacity(outputs.names.len());
    let mut ok = true;
    for (j, name) in outputs.names.iter().enumerate() {
        let table = own.get(name.as_str()).copied();
        if !bounded[j] {
            if let Some(value) = table {
                cx.report(
                    &format!("bounds.{name}"),
                    Some(value.span().start),
                    format!("the spec lists `{name}` as unbounded, so the barrier law reads no bounds of it; remove [bounds.{name}], or take `{name}` out of the spec's `unbounded`"),
                );
                ok = false;
            }
            per_output.push(None);
            continue;
        }
        let output = OutputTables {
            name,
            own: table,
            shared: &shared,
            at,
        };
        match output.read(cx, levels) {
            Some(pair) => per_output.push(Some(pair)),
            None => ok = false,
        }
    }
    let delta = delta?;
    ok.then_some(BlockBounds {
        delta,
        outputs: per_output,
    })
}

/// `[bounds] delta`: a number (every output) or one per output; each bounded output's in
/// the law's domain.
fn bounds_delta(
    cx: &mut Checker<'_>,
    raw: Option<&toml::Value>,
    at: usize,
    outputs: &Channels<'_>,
    bounded: &[bool],
) -> Option<Vec<f64>> {
    let mut refuse = |message: String| {
        cx.report("bounds.delta", Some(at), message);
        None
    };
    let delta = match raw.cloned().map(toml::Value::try_into::<PerChannel>) {
        None => return refuse("give delta, a number (every output) or one per output".to_owned()),
        Some(Err(e)) => return refuse(e.message().to_owned()),
        Some(Ok(delta)) => delta,
    };
    let values = match delta.values(outputs.names.len(), outputs.names) {
        Err(message) => return refuse(message),
        Ok(values) => values,
    };
    let mut each = (values.iter().zip(bounded)).filter(|(_, bounded)| **bounded);
    match each.find_map(|(&d, _)| rules::delta(d).err()) {
        Some(message) => refuse(message),
        None => Some(values),
    }
}

/// One bounded output's bounds: its own table's sides, else the shared ones.
struct OutputTables<'a> {
    name: &'a str,
    own: Option<&'a Spanned<toml::Value>>,
    shared: &'a toml::Table,
    at: usize,
}

impl OutputTables<'_> {
    fn read(&self, cx: &mut Checker<'_>, levels: usize) -> Option<[Signal; 2]> {
        let name = self.name;
        let own_at = self.own.map_or(self.at, |t| t.span().start);
        if let Some(extra) = (self.own.and_then(|t| t.get_ref().as_table())).and_then(|t| {
            t.keys()
                .find(|k| !["lower", "upper"].contains(&k.as_str()))
                .cloned()
        }) {
            cx.report(
                &format!("bounds.{name}.{extra}"),
                Some(own_at),
                "an output's bounds take lower and upper only (delta is [bounds]')".to_owned(),
            );
            return None;
        }
        let lower = self.side(cx, "lower", levels);
        let upper = self.side(cx, "upper", levels);
        Some([lower?, upper?])
    }

    fn side(&self, cx: &mut Checker<'_>, side: &str, levels: usize) -> Option<Signal> {
        let (name, key) = (self.name, format!("bounds.{}.{side}", self.name));
        let own = (self.own.and_then(|v| v.get_ref().get(side)))
            .map(|v| (v.clone(), self.own.map_or(self.at, |t| t.span().start)));
        match own.or_else(|| self.shared.get(side).map(|v| (v.clone(), self.at))) {
            Some((value, at)) => signal_value(cx, &key, value, at, levels),
            None => {
                cx.report(
                    &key,
                    Some(self.at),
                    format!("the output `{name}` has no {side} bound; give [bounds.{name}] {side} = {{ kind = ... }}, or [bounds] {side} for every output"),
                );
                None
            }
        }
    }
}

/// `[run]`: the single-input rules, with xi a number (every input) or one per input.
fn block_run(
    cx: &mut Checker<'_>,
    raw: &Spanned<RawBlockRun>,
    inputs: &Channels<'_>,
) -> Option<(RunSettings, Option<Vec<f64>>)> {
    let r = raw.get_ref();
    let at = r.xi.as_ref().map_or(raw.span().start, |xi| xi.span().start);
    let xi = match &r.xi {
        None => None,
        Some(xi) => match xi.get_ref().values(inputs.names.len(), inputs.names) {
            Ok(values) => Some(values),
            Err(message) => {
                cx.report("run.xi", Some(at), message);
                return None;
            }
        },
    };
    let bad = xi
        .as_ref()
        .and_then(|values| values.iter().find(|v| rules::positive(**v).is_err()));
    if let Some(&bad) = bad {
        cx.report(
            "run.xi",
            Some(at),
            rules::positive(bad).err().unwrap_or_default(),
        );
        return None;
    }
    // The single-input reader checks the rest: xi stands in by its smallest.
    let single = RawRun {
        t_end: r.t_end,
        semantics: r.semantics,
        ts: r.ts,
        xi: xi
            .as_ref()
            .map(|v| v.iter().copied().fold(f64::INFINITY, f64::min)),
        actuator: r.actuator,
        rtol: r.rtol,
        atol: r.atol,
        record_every: r.record_every,
    };
    let settings = cx.run(&Spanned::new(raw.span(), single))?;
    Some((settings, xi))
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether a design is a block plant's, whose scenario this module reads.
pub(super) fn is_block(design: &Design) -> bool {
    !design.model().is_single_input()
}

impl BlockScenario {
    /// The actuators as the runtime's models (checked when the scenario was read).
    pub fn actuator_models(&self) -> Result<Vec<Actuator>, ScenarioError> {
        (self.actuators.iter())
            .map(|&p| Actuator::new(p, self.tapes.gamma()).map_err(|e| self.failure(e)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::AnyScenario;
    use super::super::Purpose;
    use std::path::Path;

    /// A block scenario of the arm, valid as written.
    fn base() -> String {
        let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/block/arm2.toml");
        format!(
            r#"spec = {spec:?}
gains = [[4.0, 3.0], 4.0, 2.0]
x0 = [[0.0, 0.0, 0.0, 0.0]]
u0 = [19.6, 4.9]

[actuator]
p1 = 100.0
p2 = 0.01
u_min = -40.0
u_max = 40.0

[actuator.tau2]
u_min = -15.0
u_max = 15.0

[reference]
kind = "constant"
value = 0.1

[reference.q2]
kind = "sinusoid"
amplitude = 0.2
frequency = 1.0

[run]
t_end = 1.0
semantics = "sampled"
ts = 0.01
xi = [100.0, 50.0]
"#,
            spec = spec.display().to_string()
        )
    }

    fn read(text: &str) -> Result<AnyScenario, String> {
        AnyScenario::from_toml_for(text, Path::new("arm.toml"), Purpose::Run)
            .map_err(|e| e.messages.join("\n"))
    }

    #[test]
    fn the_base_scenario_reads_every_channel_its_own_or_the_shared_value() {
        let Ok(AnyScenario::Block(s)) = read(&base()) else {
            panic!("the base scenario reads as a block scenario");
        };
        assert_eq!(s.gains(), [4.0, 3.0, 4.0, 4.0, 2.0, 2.0]);
        assert_eq!(s.actuators()[0].u_max, 40.0);
        assert_eq!((s.actuators()[1].u_max, s.actuators()[1].p1), (15.0, 100.0));
        assert_eq!(s.sampled_xi(), Some(&[100.0, 50.0][..]));
        assert_eq!(s.u0(), [19.6, 4.9]);
        use backstep_runtime::Reference;
        assert_eq!(s.references()[0].value(0.3), 0.1);
        assert!((s.references()[1].value(0.3) - 0.2 * 0.3f64.sin()).abs() < 1e-15);
    }

    /// Each new key's mistake is refused with the key, its line and what to do.
    #[test]
    fn a_mistake_in_each_per_channel_key_names_the_key_and_its_line() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "gains = [[4.0, 3.0], 4.0, 2.0]",
                "gains = [[4.0, 3.0], 4.0]",
                "`gains` (line 2): 2 entries given",
            ),
            (
                "gains = [[4.0, 3.0], 4.0, 2.0]",
                "gains = [[4.0, 3.0, 1.0], 4.0, 2.0]",
                "`gains[0]` (line 2): 3 gains given",
            ),
            (
                "gains = [[4.0, 3.0], 4.0, 2.0]",
                "gains = [[4.0, -3.0], 4.0, 2.0]",
                "`gains[0][1]` (line 2)",
            ),
            (
                "x0 = [[0.0, 0.0, 0.0, 0.0]]",
                "x0 = [[0.0, 0.0]]",
                "the plant has 4 states",
            ),
            (
                "u0 = [19.6, 4.9]",
                "u0 = [19.6, 4.9, 1.0]",
                "`u0` (line 4): 3 values given",
            ),
            ("u0 = [19.6, 4.9]", "u0 = [19.6, 20.0]", "`u0[1]`"),
            (
                "[actuator.tau2]",
                "[actuator.tau3]",
                "`actuator.tau3` (line 12): `tau3` is neither a key of [actuator]",
            ),
            (
                "u_min = -40.0\nu_max = 40.0\n",
                "",
                "`actuator.tau1` (line 6): missing field `u_min`",
            ),
            (
                "u_min = -15.0\n",
                "u_min = 15.0\n",
                "`actuator.tau2` (line 12)",
            ),
            (
                "[reference]\nkind = \"constant\"\nvalue = 0.1\n",
                "[reference.q5]\nkind = \"constant\"\nvalue = 0.1\n",
                "`reference.q5`",
            ),
            (
                "[reference]\nkind = \"constant\"\nvalue = 0.1\n\n",
                "",
                "`reference.q1`",
            ),
            (
                "xi = [100.0, 50.0]",
                "xi = [100.0]",
                "`run.xi` (line 29): 1 values given",
            ),
            (
                "xi = [100.0, 50.0]",
                "xi = [100.0, -50.0]",
                "`run.xi` (line 29)",
            ),
        ];
        for (from, to, expected) in cases {
            let text = base().replacen(from, to, 1);
            assert_ne!(text, base(), "the case {to:?} changes the scenario");
            match read(&text) {
                Ok(_) => panic!("{to:?} is refused"),
                Err(message) => assert!(
                    message.contains(expected),
                    "{to:?}: expected {expected:?} in\n{message}"
                ),
            }
        }
    }

    /// Bounds: every bounded output needs both, an unbounded one takes none, delta one per
    /// output or one for all.
    #[test]
    fn bounds_are_per_output_and_only_for_bounded_outputs() {
        let bounded = |extra: &str| base() + "\n[bounds]\ndelta = 1.0\n" + extra;
        let both = "[bounds.q1]\nlower = { kind = \"constant\", value = -1.0 }\nupper = { kind = \"constant\", value = 1.0 }\n";
        let Ok(AnyScenario::Block(s)) = read(&bounded(&format!(
            "lower = {{ kind = \"constant\", value = -2.0 }}\nupper = {{ kind = \"constant\", value = 2.0 }}\n{both}"
        ))) else {
            panic!("bounds for every output, q1 its own");
        };
        let b = s.bounds().expect("bounds");
        assert_eq!(b.delta, [1.0, 1.0]);
        assert!(b.outputs.iter().all(Option::is_some));
        let message = read(&bounded(both)).expect_err("q2 has no bounds");
        assert!(message.contains("`bounds.q2.lower`"), "{message}");
        let message = read(&(base() + "\n[bounds]\ndelta = [1.0, 2.0, 3.0]\n" + both))
            .expect_err("three deltas");
        assert!(message.contains("`bounds.delta`"), "{message}");
        // The free elbow's spec: q2 takes no bounds.
        let free = base().replace("arm2.toml", "variants/arm2_q2_unbounded.toml");
        let Ok(AnyScenario::Block(s)) = read(&(free.clone() + "\n[bounds]\ndelta = 1.0\n" + both))
        else {
            panic!("q1 bounded, q2 free");
        };
        assert!(s.bounds().expect("bounds").outputs[1].is_none());
        let message = read(
            &(free
                + "\n[bounds]\ndelta = 1.0\n"
                + both
                + "[bounds.q2]\nlower = { kind = \"constant\", value = -1.0 }\n"),
        )
        .expect_err("bounds of a free output");
        assert!(
            message.contains("`bounds.q2`") && message.contains("unbounded"),
            "{message}"
        );
    }

    /// A block scenario is refused where it is not built yet, saying what takes it.
    #[test]
    fn the_single_input_workflows_refuse_a_block_scenario_saying_what_takes_it() {
        let message = super::super::Scenario::from_toml(&base(), Path::new("arm.toml"))
            .expect_err("refused")
            .messages
            .join("\n");
        assert!(
            message.contains("`backstep simulate`, `explore` and `tune` take it"),
            "{message}"
        );
    }
}
