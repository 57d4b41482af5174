//! What a simulation writes: the per-run table, `summary.json`, a CSV per run and the
//! four-panel figure, all into one directory, all or nothing.

use crate::error::Error;
use crate::files::Staged;
use crate::scenario::{Scenario, Semantics};
use crate::simulate::Simulation;
use backstep_runtime::plot::{Column, Curve, four_panels};
use backstep_runtime::trace::{Event, Summary};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// `summary.json`'s format: 2 names the extremes of u and u_c `u_lowest`, `u_highest`,
/// `u_c_lowest`, `u_c_highest`, and keeps format 1's `u_min`, `u_max`, `uc_min`, `uc_max` (the
/// same values, which read like the actuator's bounds) for this one version; format 3 drops
/// them (docs/scenarios.md).
pub const SUMMARY_FORMAT: u32 = 2;

/// `summary.json`. This is a contract: keep the keys exactly, add only new ones, and rename
/// only in a new [`SUMMARY_FORMAT`], the old key kept one version.
#[derive(Serialize)]
pub struct SummaryFile {
    pub format: u32,
    pub scenario: String,
    pub law: &'static str,
    pub semantics: Semantics,
    pub runs: Vec<RunSummary>,
}

/// One run in `summary.json`.
#[derive(Serialize)]
pub struct RunSummary {
    pub name: String,
    pub x0: Vec<f64>,
    #[serde(flatten)]
    pub extremes: Extremes,
    /// |y - y_d| at the end of the run.
    pub err_final: f64,
    /// The integral of |y - y_d| over the run.
    pub iae: f64,
    /// The integral of (y - y_d)^2 over the run.
    pub ise: f64,
    pub u_within_bounds: bool,
    /// `null` for the tracking law.
    pub min_output_margin: Option<f64>,
    /// Samples whose requested |u_c| exceeded xi; `null` in continuous time.
    pub clamps: Option<u64>,
    /// The time the run reached: t_end, unless it ended at an event.
    pub t_final: f64,
    pub events: Vec<EventEntry>,
    /// An adaptive law's estimates, one per unknown in the order of the spec's `unknown`;
    /// absent for a known plant's law.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimates: Option<Vec<EstimateEntry>>,
}

/// A run's extremes of u and u_c (`summary.json` and the main job's summary both flatten it
/// into a run's entry). It is written under format 2's names and, for that version only, under
/// format 1's too: the same four values, each written twice, stored once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extremes {
    /// The lowest and highest u of the run (the actuator's bounds are the scenario's).
    pub u_lowest: f64,
    pub u_highest: f64,
    /// The lowest and highest command u_c of the run.
    pub u_c_lowest: f64,
    pub u_c_highest: f64,
}

impl Extremes {
    /// A run's extremes, from its summary.
    pub fn of(s: &Summary) -> Extremes {
        Extremes {
            u_lowest: s.u_lowest,
            u_highest: s.u_highest,
            u_c_lowest: s.u_c_lowest,
            u_c_highest: s.u_c_highest,
        }
    }

    /// Each value with its format 2 name, then with its format 1 name (kept for format 2).
    fn named(&self) -> [(&'static str, f64); 8] {
        let values = [
            self.u_lowest,
            self.u_highest,
            self.u_c_lowest,
            self.u_c_highest,
        ];
        let new = ["u_lowest", "u_highest", "u_c_lowest", "u_c_highest"];
        let old = ["u_min", "u_max", "uc_min", "uc_max"];
        std::array::from_fn(|i| ([new, old][i / 4][i % 4], values[i % 4]))
    }
}

impl Serialize for Extremes {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let named = self.named();
        let mut map = serializer.serialize_map(Some(named.len()))?;
        for (name, value) in named {
            map.serialize_entry(name, &value)?;
        }
        map.end()
    }
}

/// One unknown of an adaptive run: its estimate's start and end, and the simulated plant's
/// value (which the estimate need not reach: without persistent excitation the adaptive law
/// guarantees tracking, not convergence of the estimates).
#[derive(Serialize)]
pub struct EstimateEntry {
    pub name: String,
    pub initial: f64,
    #[serde(rename = "final")]
    pub last: f64,
    #[serde(rename = "true")]
    pub truth: f64,
}

/// An event of a run: its time, its kind and what happened, in words.
#[derive(Serialize)]
pub struct EventEntry {
    pub t: f64,
    pub kind: &'static str,
    pub message: String,
}

impl EventEntry {
    pub(crate) fn of(event: &Event) -> EventEntry {
        let kind = match event {
            Event::InputBoundCrossed { .. } => "input_bound_crossed",
            Event::Singular { .. } => "singular",
            Event::CommandClamped { .. } => "command_clamped",
            Event::OutputBoundCrossed { .. } => "output_bound_crossed",
            Event::Refused { .. } => "refused",
        };
        EventEntry {
            t: event.time(),
            kind,
            message: event.to_string(),
        }
    }
}

impl RunSummary {
    fn of(name: &str, x0: &[f64], s: &Summary, scenario: &Scenario) -> RunSummary {
        RunSummary {
            name: name.to_owned(),
            x0: x0.to_vec(),
            extremes: Extremes::of(s),
            err_final: s.err_final,
            iae: s.iae,
            ise: s.ise,
            u_within_bounds: s.u_within_bounds,
            min_output_margin: s.min_output_margin,
            clamps: s.clamps.map(|c| c.clamped),
            t_final: s.t_final,
            events: s.events.iter().map(EventEntry::of).collect(),
            estimates: estimates(scenario, s),
        }
    }
}

/// The estimates of an adaptive scenario's run; `None` for a known plant's.
fn estimates(scenario: &Scenario, s: &Summary) -> Option<Vec<EstimateEntry>> {
    let adaptation = scenario.adaptation()?;
    let names = scenario.unknown_names();
    let truth = scenario.true_unknowns();
    let entries = (names.into_iter().enumerate()).map(|(k, name)| EstimateEntry {
        name,
        initial: adaptation.initial[k],
        last: s.theta_hat_final.get(k).copied().unwrap_or(f64::NAN),
        truth: truth[k],
    });
    Some(entries.collect())
}

/// The summary of a simulation, as `summary.json` holds it.
pub fn summary(scenario: &Scenario, simulation: &Simulation) -> SummaryFile {
    SummaryFile {
        format: SUMMARY_FORMAT,
        scenario: scenario.stem(),
        law: simulation.law.name(),
        semantics: simulation.semantics,
        runs: simulation
            .runs
            .iter()
            .map(|r| RunSummary::of(&r.name, &r.x0, &r.run.summary, scenario))
            .collect(),
    }
}

/// The per-run table, with the events of each run (input-bound crossings with their times).
pub fn simulation_table(simulation: &Simulation) -> String {
    let mut out = format!(
        "{:<8} {:>9} {:>9} {:>11} {:>11} {:>10} {:>10} {:>5} {:>9} {:>7} {:>7}\n",
        "run",
        "u min",
        "u max",
        "u_c min",
        "u_c max",
        "|e(T)|",
        "IAE",
        "u in",
        "y margin",
        "t end",
        "clamps"
    );
    for result in &simulation.runs {
        let s = &result.run.summary;
        let clamps = s.clamps.map_or("-".to_owned(), |c| c.clamped.to_string());
        let margin = s
            .min_output_margin
            .map_or("-".to_owned(), |m| format!("{m:.4}"));
        out.push_str(&format!(
            "{:<8} {:>9.4} {:>9.4} {:>11.4e} {:>11.4e} {:>10.3e} {:>10.3e} {:>5} {:>9} {:>7.2} {:>7}\n",
            result.name,
            s.u_lowest,
            s.u_highest,
            s.u_c_lowest,
            s.u_c_highest,
            s.err_final,
            s.iae,
            if s.u_within_bounds { "yes" } else { "NO" },
            margin,
            s.t_final,
            clamps
        ));
        if let Some(line) = estimates_line(&result.run.trace.estimate_names, s) {
            out.push_str(&line);
        }
        for event in &s.events {
            out.push_str(&format!("         {event}\n"));
        }
    }
    out
}

/// A run's final estimates, for the table: `theta_hat(T): a = 0.2261, b = …`.
fn estimates_line(names: &[String], s: &Summary) -> Option<String> {
    if s.theta_hat_final.is_empty() {
        return None;
    }
    let values = (names.iter().zip(&s.theta_hat_final)).map(|(name, v)| format!("{name} = {v:.4}"));
    Some(format!(
        "         theta_hat(T): {}\n",
        values.collect::<Vec<_>>().join(", ")
    ))
}

/// The four panels of a simulation's runs, one column in its semantics.
pub fn simulation_figure(
    path: &Path,
    title: &str,
    scenario: &Scenario,
    simulation: &Simulation,
) -> Result<(), Error> {
    let curves = simulation
        .runs
        .iter()
        .map(|r| Curve {
            label: &r.name,
            trace: &r.run.trace,
        })
        .collect();
    let truth = scenario.true_unknowns();
    let column = Column {
        title: simulation.semantics.name(),
        curves,
        true_estimates: &truth,
    };
    Ok(four_panels(
        path,
        title,
        &[column],
        scenario.actuator().bounds(),
    )?)
}

/// The directory a scenario's results go to when `--out` is not given:
/// `backstep-out/<scenario stem>` in the working directory.
pub fn default_out(scenario: &Scenario) -> PathBuf {
    Path::new("backstep-out").join(scenario.stem())
}

/// Writes `summary.json`, `<run>.csv` per run and `figure.svg` into `out`, all or nothing
/// ([`Staged`]). Returns the files written.
pub fn write_simulation(
    out: &Path,
    scenario: &Scenario,
    simulation: &Simulation,
) -> Result<Vec<PathBuf>, Error> {
    let runs = (simulation.runs.iter()).map(|result| {
        let write: CsvWriter<'_> = Box::new(move |out| result.run.trace.write_csv(out));
        (result.name.as_str(), write)
    });
    let title = format!("{} ({} law)", scenario.stem(), simulation.law.name());
    write_results(out, &summary(scenario, simulation), runs, |path| {
        simulation_figure(path, &title, scenario, simulation)
    })
}

/// A run's CSV, written into what it is given.
pub(crate) type CsvWriter<'a> = Box<dyn Fn(&mut dyn std::io::Write) -> std::io::Result<()> + 'a>;

/// What every simulation writes into `out`, all or nothing ([`Staged`]): `summary.json`,
/// `<run>.csv` per run by its writer, and `figure.svg` by `figure`. Returns the files written.
pub(crate) fn write_results<'a>(
    out: &Path,
    summary: &impl Serialize,
    runs: impl Iterator<Item = (&'a str, CsvWriter<'a>)>,
    figure: impl FnOnce(&Path) -> Result<(), Error>,
) -> Result<Vec<PathBuf>, Error> {
    let mut files = Staged::new(out)?;
    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| Error::Internal(format!("summary.json as JSON: {e}")))?;
    files.write("summary.json", json + "\n")?;
    for (run, write) in runs {
        let name = format!("{run}.csv");
        let path = files.path(&name);
        let file = std::fs::File::create(&path).map_err(Error::io("create", &path))?;
        let mut buffered = std::io::BufWriter::new(file);
        write(&mut buffered)
            .and_then(|()| std::io::Write::flush(&mut buffered))
            .map_err(Error::io("write", &path))?;
        files.add(&name);
    }
    figure(&files.path("figure.svg"))?;
    files.add("figure.svg");
    files.commit()
}
