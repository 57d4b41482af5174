//! What a sweep and a tuning run need of a scenario, of either kind: its knobs, its robust
//! cases, its runs' worst-case metrics and its certification, so that `explore`, `tune`
//! and `merge` are written once for a single-input and a block plant.

use crate::certify::{CertifyTable, certify_scenario};
use crate::error::Error;
use crate::metrics::{InputMetrics, Metrics, OutputMetrics};
use crate::progress::Silent;
use crate::scenario::knob::Location;
use crate::scenario::{AnyScenario, BlockScenario, Knob, Scenario, ScenarioError};
use crate::simulate::simulate_recording;
use backstep_certify::Certificate;
use backstep_runtime::sim::Recording;
use backstep_runtime::trace::Event;
use std::path::Path;

/// One run of a candidate, as a sweep reads it: its metrics, and why it stopped short of
/// t_end, if it did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    pub metrics: Metrics,
    pub stopped: Option<String>,
}

/// A scenario a sweep varies: a single-input [`Scenario`], a [`BlockScenario`], or either
/// ([`AnyScenario`], which the commands load).
pub trait Sweepable: Clone + Send + Sync + Sized {
    fn path(&self) -> &Path;
    fn text(&self) -> &str;
    fn spec_path(&self) -> &Path;
    fn stem(&self) -> String;
    /// Every knob, in the order messages list them.
    fn knobs(&self) -> Vec<Knob>;
    /// A knob's name in `[explore.vary]`.
    fn knob_name(&self, knob: Knob) -> String;
    /// The scenario's value of a knob (NaN where it has none).
    fn knob_value(&self, knob: Knob) -> f64;
    /// Where a knob's value goes in the scenario file (the keys from the top) and the value
    /// that goes there, for `best.toml`.
    fn knob_entry(&self, knob: Knob) -> (Vec<String>, toml::Value);
    /// The scenario with knobs set, checked by the file's rules.
    fn with_knobs(&self, values: &[(Knob, f64)]) -> Result<Self, ScenarioError>;
    /// The simulated plant's parameters, by name, which robust cases vary.
    fn parameter_names(&self) -> &[String];
    fn truth(&self) -> &[f64];
    fn with_truth(&self, truth: &[f64]) -> Result<Self, ScenarioError>;
    /// Whether the law bounds an output (the Pareto figure's margin panel).
    fn has_output_bounds(&self) -> bool;
    /// A block plant's outputs' and inputs' names, which its metrics are by; `None` for a
    /// single-input plant.
    fn channel_names(&self) -> Option<(Vec<String>, Vec<String>)>;
    /// Each run's worst-case metrics (no trace kept), with the settling band.
    fn run_outcomes(&self, settling_band: f64) -> Result<Vec<RunOutcome>, ScenarioError>;
    /// The `[certify]` table the constraints `certified` and `inside_invariant` need.
    fn certify_table(&self) -> Result<CertifyTable, ScenarioError>;
    /// The law certified over `table`'s box, or why it could not be.
    fn certificate(&self, table: &CertifyTable) -> Result<Certificate, String>;
    /// Runs the scenario on its nominal plant and draws its figure, as `simulate` does,
    /// titled `title` (a sweep's best candidate).
    fn draw_runs(&self, path: &Path, title: &str) -> Result<(), Error>;

    /// The knob named `name`, if the scenario has one.
    fn knob_named(&self, name: &str) -> Option<Knob> {
        self.knobs()
            .into_iter()
            .find(|&knob| self.knob_name(knob) == name)
    }

    /// Every knob's name, for a message that lists them.
    fn knob_names(&self) -> String {
        let names: Vec<String> = (self.knobs().into_iter())
            .map(|knob| self.knob_name(knob))
            .collect();
        names.join(", ")
    }

    /// [`Sweepable::with_knobs`] by the knobs' names; an unknown name is refused with the
    /// names the scenario has, every one reported at once.
    fn with_named_knobs(&self, values: &[(String, f64)]) -> Result<Self, ScenarioError> {
        let mut knobs = Vec::with_capacity(values.len());
        let mut unknown = Vec::new();
        for (name, value) in values {
            match self.knob_named(name) {
                Some(knob) => knobs.push((knob, *value)),
                None => unknown.push(format!(
                    "{}: `{name}` is not a knob of this scenario; the knobs are {}",
                    self.path().display(),
                    self.knob_names()
                )),
            }
        }
        if !unknown.is_empty() {
            return Err(ScenarioError { messages: unknown });
        }
        self.with_knobs(&knobs)
    }
}

impl Sweepable for Scenario {
    fn path(&self) -> &Path {
        Scenario::path(self)
    }

    fn text(&self) -> &str {
        Scenario::text(self)
    }

    fn spec_path(&self) -> &Path {
        Scenario::spec_path(self)
    }

    fn stem(&self) -> String {
        Scenario::stem(self)
    }

    fn knobs(&self) -> Vec<Knob> {
        Knob::all(self)
    }

    fn knob_name(&self, knob: Knob) -> String {
        knob.name(self)
    }

    fn knob_value(&self, knob: Knob) -> f64 {
        knob.value(self)
    }

    fn knob_entry(&self, knob: Knob) -> (Vec<String>, toml::Value) {
        let floats = |values: &[f64]| {
            toml::Value::Array(values.iter().map(|&v| toml::Value::Float(v)).collect())
        };
        match knob.location(self) {
            Location::Gains => (vec!["gains".into()], floats(self.gains())),
            Location::AdaptationGains => {
                let gains = self.adaptation().map_or(Vec::new(), |a| a.gains.clone());
                (vec!["adaptation".into(), "gains".into()], floats(&gains))
            }
            Location::Entry { table, key } => (
                vec![table.to_owned(), key],
                toml::Value::Float(knob.value(self)),
            ),
        }
    }

    fn with_knobs(&self, values: &[(Knob, f64)]) -> Result<Scenario, ScenarioError> {
        Scenario::with_knobs(self, values.iter().copied())
    }

    fn parameter_names(&self) -> &[String] {
        self.tapes().parameter_names()
    }

    fn truth(&self) -> &[f64] {
        Scenario::truth(self)
    }

    fn with_truth(&self, truth: &[f64]) -> Result<Scenario, ScenarioError> {
        Scenario::with_truth(self, truth)
    }

    fn has_output_bounds(&self) -> bool {
        self.bounds().is_some()
    }

    fn channel_names(&self) -> Option<(Vec<String>, Vec<String>)> {
        None
    }

    fn run_outcomes(&self, settling_band: f64) -> Result<Vec<RunOutcome>, ScenarioError> {
        let recording = candidate_recording(settling_band);
        let t_end = self.run().t_end;
        let simulation = simulate_recording(self, &Silent, recording)?;
        Ok((simulation.runs.iter())
            .map(|result| {
                let s = &result.run.summary;
                RunOutcome {
                    metrics: Metrics::single(
                        OutputMetrics {
                            iae: s.iae,
                            ise: s.ise,
                            err_final: s.err_final,
                            // The last recorded instant outside the band: the run settles
                            // after it (at 0 when it never leaves it).
                            settling_time: s.settling_time.unwrap_or(0.0),
                            min_output_margin: s.min_output_margin,
                        },
                        InputMetrics {
                            peak_uc: s.u_c_lowest.abs().max(s.u_c_highest.abs()),
                            u_within_bounds: s.u_within_bounds,
                            clamps: s.clamps.map(|c| c.clamped),
                        },
                    ),
                    stopped: stopped(&result.name, s.t_final, t_end, &s.events, |_| None),
                }
            })
            .collect())
    }

    fn certify_table(&self) -> Result<CertifyTable, ScenarioError> {
        CertifyTable::from_scenario(self)
    }

    fn certificate(&self, table: &CertifyTable) -> Result<Certificate, String> {
        // The candidate's own table: its xi moves Theorem 1's interval, the default u.
        let table = CertifyTable::from_scenario(self).unwrap_or_else(|_| table.clone());
        certify_scenario(self, &table, &Silent, None)
            .map(|outcome| outcome.certificate)
            .map_err(|error| format!("certification failed: {error}"))
    }

    fn draw_runs(&self, path: &Path, title: &str) -> Result<(), Error> {
        let simulation = crate::simulate::simulate(self, &Silent)?;
        crate::report::simulation_figure(path, title, self, &simulation)
    }
}

impl Sweepable for BlockScenario {
    fn path(&self) -> &Path {
        BlockScenario::path(self)
    }

    fn text(&self) -> &str {
        BlockScenario::text(self)
    }

    fn spec_path(&self) -> &Path {
        BlockScenario::spec_path(self)
    }

    fn stem(&self) -> String {
        BlockScenario::stem(self)
    }

    fn knobs(&self) -> Vec<Knob> {
        BlockScenario::knobs(self)
    }

    fn knob_name(&self, knob: Knob) -> String {
        BlockScenario::knob_name(self, knob)
    }

    fn knob_value(&self, knob: Knob) -> f64 {
        BlockScenario::knob_value(self, knob)
    }

    fn knob_entry(&self, knob: Knob) -> (Vec<String>, toml::Value) {
        let float = toml::Value::Float;
        let list = |values: &[f64]| toml::Value::Array(values.iter().map(|&v| float(v)).collect());
        let m = self.input_names().len();
        // A shared knob writes every channel's value where a channel's own would go, so
        // that it wins over whatever the channel's own table says.
        let input = |j: usize, key: &str, value: f64| {
            let name = self.input_names()[j].clone();
            (vec!["actuator".into(), name, key.into()], float(value))
        };
        match knob {
            Knob::LevelGain { .. } => {
                let levels = self.gains().chunks(m).map(list).collect();
                (vec!["gains".into()], toml::Value::Array(levels))
            }
            Knob::InputP1(Some(j)) => input(j, "p1", self.actuators()[j].p1),
            Knob::InputP2(Some(j)) => input(j, "p2", self.actuators()[j].p2),
            Knob::InputP1(None) | Knob::InputP2(None) => {
                let key = if knob == Knob::InputP1(None) {
                    "p1"
                } else {
                    "p2"
                };
                let values: Vec<f64> = (self.actuators().iter())
                    .map(|a| if key == "p1" { a.p1 } else { a.p2 })
                    .collect();
                // One entry per input, as `[actuator.<input>]`: the caller writes each.
                let entries = (0..m).map(|j| input(j, key, values[j]));
                let table = entries.fold(toml::Table::new(), |mut table, (path, value)| {
                    let inner = table
                        .entry(path[1].clone())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    if let Some(inner) = inner.as_table_mut() {
                        inner.insert(key.into(), value);
                    }
                    table
                });
                (vec!["actuator".into()], toml::Value::Table(table))
            }
            Knob::InputXi(_) => {
                let xi = self.given_xi();
                (vec!["run".into(), "xi".into()], list(&xi))
            }
            Knob::OutputDelta(_) => {
                let delta = self.bounds().map_or(Vec::new(), |b| b.delta.clone());
                (vec!["bounds".into(), "delta".into()], list(&delta))
            }
            Knob::Ts => {
                let ts = self.run().sampling.map_or(f64::NAN, |s| s.period);
                (vec!["run".into(), "ts".into()], float(ts))
            }
            Knob::Param(i) => {
                let name = self.tapes().parameter_names()[i].clone();
                (vec!["params".into(), name], float(self.params()[i]))
            }
            other => (vec![format!("{other:?}")], float(f64::NAN)),
        }
    }

    fn with_knobs(&self, values: &[(Knob, f64)]) -> Result<BlockScenario, ScenarioError> {
        BlockScenario::with_knobs(self, values.iter().copied())
    }

    fn parameter_names(&self) -> &[String] {
        self.tapes().parameter_names()
    }

    fn truth(&self) -> &[f64] {
        BlockScenario::truth(self)
    }

    fn with_truth(&self, truth: &[f64]) -> Result<BlockScenario, ScenarioError> {
        BlockScenario::with_truth(self, truth)
    }

    fn has_output_bounds(&self) -> bool {
        self.bounds().is_some()
    }

    fn channel_names(&self) -> Option<(Vec<String>, Vec<String>)> {
        Some((self.output_names().to_vec(), self.input_names().to_vec()))
    }

    fn run_outcomes(&self, settling_band: f64) -> Result<Vec<RunOutcome>, ScenarioError> {
        let recording = candidate_recording(settling_band);
        let t_end = self.run().t_end;
        let simulation = crate::block::simulate_block_recording(self, &Silent, recording)?;
        let (outputs, inputs) = (self.output_names(), self.input_names());
        let channel = |event: &Event, j: usize| {
            Some(match event {
                Event::OutputBoundCrossed { .. } => outputs[j].clone(),
                _ => inputs[j].clone(),
            })
        };
        Ok((simulation.runs.iter())
            .map(|result| {
                let s = &result.run.summary;
                let events: Vec<Event> = s.events.iter().map(|e| e.event).collect();
                let channels: Vec<Option<usize>> = s.events.iter().map(|e| e.channel).collect();
                RunOutcome {
                    metrics: block_metrics(s, (outputs, inputs)),
                    stopped: stopped(&result.name, s.t_final, t_end, &events, |i| {
                        channels[i].and_then(|j| channel(&events[i], j))
                    }),
                }
            })
            .collect())
    }

    fn certify_table(&self) -> Result<CertifyTable, ScenarioError> {
        Err(ScenarioError::one(
            "certify takes single-input plants today, so a block plant's sweep cannot ask for `certified` or `inside_invariant`; remove them from [explore.constraints]"
                .to_owned(),
        ))
    }

    fn certificate(&self, _: &CertifyTable) -> Result<Certificate, String> {
        Err("certify takes single-input plants today".to_owned())
    }

    fn draw_runs(&self, path: &Path, title: &str) -> Result<(), Error> {
        let simulation = crate::block::simulate_block(self, &Silent)?;
        crate::block::block_figure_titled(path, title, self, &simulation)
    }
}

/// What a sweep's candidate keeps of its runs: no trace, only their summaries, with the
/// settling time at the instants a trace would record.
fn candidate_recording(settling_band: f64) -> Recording {
    Recording {
        trace: false,
        settling_band: Some(settling_band),
    }
}

/// A block run's metrics: each output's and each input's figures by name, and their worst
/// over the channels (docs/exploration.md).
fn block_metrics(
    s: &backstep_runtime::block_loop::BlockSummary,
    (output_names, input_names): (&[String], &[String]),
) -> Metrics {
    let outputs = (output_names.iter().cloned().zip(&s.outputs))
        .map(|(name, o)| {
            let figures = OutputMetrics {
                iae: o.iae,
                ise: o.ise,
                err_final: o.err_final,
                settling_time: o.settling_time.unwrap_or(0.0),
                min_output_margin: o.min_margin,
            };
            (name, figures)
        })
        .collect();
    let inputs = (input_names.iter().cloned().zip(&s.inputs))
        .map(|(name, i)| {
            let figures = InputMetrics {
                peak_uc: i.u_c_lowest.abs().max(i.u_c_highest.abs()),
                u_within_bounds: i.within_bounds,
                clamps: i.clamped_samples,
            };
            (name, figures)
        })
        .collect();
    Metrics::channels(outputs, inputs)
}

/// Why a run stopped short of `t_end`, if it did: the last event that stops a run, with
/// the channel it concerns where `channel` names one (by the event's index).
fn stopped(
    name: &str,
    t_final: f64,
    t_end: f64,
    events: &[Event],
    channel: impl Fn(usize) -> Option<String>,
) -> Option<String> {
    (t_final < t_end).then(|| {
        let cause = (events.iter().enumerate().rev())
            .find(|(_, e)| {
                matches!(
                    e,
                    Event::Singular { .. }
                        | Event::Refused { .. }
                        | Event::OutputBoundCrossed { .. }
                )
            })
            .map_or_else(
                || "it stopped".to_owned(),
                |(i, e)| match channel(i) {
                    Some(name) => format!("{e} ({name})"),
                    None => e.to_string(),
                },
            );
        format!("run {name} ended at t = {t_final:.6}: {cause}")
    })
}

/// Either kind, as the commands load it: each call goes to the scenario's own.
impl Sweepable for AnyScenario {
    fn path(&self) -> &Path {
        self.either(Sweepable::path, Sweepable::path)
    }

    fn text(&self) -> &str {
        self.either(Sweepable::text, Sweepable::text)
    }

    fn spec_path(&self) -> &Path {
        self.either(Sweepable::spec_path, Sweepable::spec_path)
    }

    fn stem(&self) -> String {
        self.either(Sweepable::stem, Sweepable::stem)
    }

    fn knobs(&self) -> Vec<Knob> {
        self.either(Sweepable::knobs, Sweepable::knobs)
    }

    fn knob_name(&self, knob: Knob) -> String {
        self.either(|s| s.knob_name(knob), |s| s.knob_name(knob))
    }

    fn knob_value(&self, knob: Knob) -> f64 {
        self.either(|s| s.knob_value(knob), |s| s.knob_value(knob))
    }

    fn knob_entry(&self, knob: Knob) -> (Vec<String>, toml::Value) {
        self.either(|s| s.knob_entry(knob), |s| s.knob_entry(knob))
    }

    fn with_knobs(&self, values: &[(Knob, f64)]) -> Result<AnyScenario, ScenarioError> {
        match self {
            AnyScenario::Single(s) => Sweepable::with_knobs(s, values).map(AnyScenario::Single),
            AnyScenario::Block(s) => Sweepable::with_knobs(s, values).map(AnyScenario::Block),
        }
    }

    fn parameter_names(&self) -> &[String] {
        self.either(Sweepable::parameter_names, Sweepable::parameter_names)
    }

    fn truth(&self) -> &[f64] {
        self.either(Sweepable::truth, Sweepable::truth)
    }

    fn with_truth(&self, truth: &[f64]) -> Result<AnyScenario, ScenarioError> {
        match self {
            AnyScenario::Single(s) => s.with_truth(truth).map(AnyScenario::Single),
            AnyScenario::Block(s) => s.with_truth(truth).map(AnyScenario::Block),
        }
    }

    fn has_output_bounds(&self) -> bool {
        self.either(Sweepable::has_output_bounds, Sweepable::has_output_bounds)
    }

    fn channel_names(&self) -> Option<(Vec<String>, Vec<String>)> {
        self.either(Sweepable::channel_names, Sweepable::channel_names)
    }

    fn run_outcomes(&self, band: f64) -> Result<Vec<RunOutcome>, ScenarioError> {
        self.either(|s| s.run_outcomes(band), |s| s.run_outcomes(band))
    }

    fn certify_table(&self) -> Result<CertifyTable, ScenarioError> {
        self.either(Sweepable::certify_table, Sweepable::certify_table)
    }

    fn certificate(&self, table: &CertifyTable) -> Result<Certificate, String> {
        self.either(|s| s.certificate(table), |s| s.certificate(table))
    }

    fn draw_runs(&self, path: &Path, title: &str) -> Result<(), Error> {
        self.either(|s| s.draw_runs(path, title), |s| s.draw_runs(path, title))
    }
}

impl AnyScenario {
    /// `single` of a single-input scenario, `block` of a block one.
    fn either<'a, T>(
        &'a self,
        single: impl FnOnce(&'a Scenario) -> T,
        block: impl FnOnce(&'a BlockScenario) -> T,
    ) -> T {
        match self {
            AnyScenario::Single(s) => single(s),
            AnyScenario::Block(s) => block(s),
        }
    }
}
