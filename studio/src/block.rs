//! A block scenario's closed-loop runs (several inputs), through the runtime's block loop on
//! the spec's tapes, and what they write: `summary.json` per output and per input, a CSV per
//! run, and the figure with a panel per output and per input.

use crate::error::Error;
use crate::progress::{Progress, Task};
use crate::report::{CsvWriter, EventEntry, write_results};
use crate::scenario::{BlockScenario, ScenarioError, Semantics, Signal};
use backstep_design::LawKind;
use backstep_eval::{BlockLawSettings, BlockTapeLaw, BlockTapePlant};
use backstep_runtime::block_loop::{
    BlockController, BlockRecord, BlockRun, BlockRunConfig, simulate_block as run_block,
};
use backstep_runtime::plot::{BlockCurve, BlockFigure, block_panels};
use backstep_runtime::sim::Recording;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One finished run of a block scenario.
#[derive(Clone, Debug)]
pub struct BlockRunResult {
    pub name: String,
    pub x0: Vec<f64>,
    pub run: BlockRun,
}

/// Every run of a block scenario, in the order of its initial states.
#[derive(Clone, Debug)]
pub struct BlockSimulation {
    pub law: LawKind,
    pub semantics: Semantics,
    pub runs: Vec<BlockRunResult>,
}

/// The law of a block scenario on its tapes, with the scenario's settings.
pub fn block_law(scenario: &BlockScenario) -> Result<BlockTapeLaw, ScenarioError> {
    let m = scenario.input_names().len();
    let settings = BlockLawSettings {
        gains: scenario.gains().to_vec(),
        actuators: scenario.actuators().to_vec(),
        delta: scenario.bounds().map_or(vec![1.0; m], |b| b.delta.clone()),
    };
    let (tapes, params) = (scenario.tapes().clone(), scenario.params().to_vec());
    BlockTapeLaw::new(tapes, params, scenario.law(), &settings)
        .map_err(|e| scenario.failure(format!("internal error: {e}")))
}

/// The block loop's settings for a scenario: its horizon, tolerances and semantics, and
/// what a run keeps besides its summary.
pub fn block_config(scenario: &BlockScenario, recording: Recording) -> BlockRunConfig {
    let run = scenario.run();
    let sampling = match (scenario.sampled_xi(), run.sampling) {
        (Some(xi), Some(sampling)) => Some((sampling.period, xi.to_vec())),
        _ => None,
    };
    BlockRunConfig {
        t_end: run.t_end,
        tolerances: run.tolerances,
        record_every: if sampling.is_some() {
            run.record_every
        } else {
            1
        },
        sampling,
        actuator: run.actuator,
        trace: recording.trace,
        settling_band: recording.settling_band,
    }
}

/// Runs every initial state of a block scenario: the design model's law against the
/// simulated plant (`[truth]`). Every start is checked before the first run, so a bad one
/// fails before any work.
pub fn simulate_block(
    scenario: &BlockScenario,
    progress: &dyn Progress,
) -> Result<BlockSimulation, ScenarioError> {
    simulate_block_recording(scenario, progress, Recording::default())
}

/// [`simulate_block`], keeping what `recording` asks besides each run's summary (a sweep's
/// candidate keeps no trace, and its outputs' settling times).
pub fn simulate_block_recording(
    scenario: &BlockScenario,
    progress: &dyn Progress,
    recording: Recording,
) -> Result<BlockSimulation, ScenarioError> {
    let law = block_law(scenario)?;
    let truth = BlockTapePlant::new(scenario.tapes().clone(), scenario.truth().to_vec())
        .map_err(|e| scenario.failure(format!("internal error: {e}")))?;
    let bounds = scenario.bounds().map(|b| b.outputs.clone());
    let actuators = scenario.actuator_models()?;
    let controller =
        BlockController::<Signal>::new(&law, scenario.references().to_vec(), bounds, actuators)
            .map_err(|e| scenario.failure(format!("internal error: {e}")))?;
    let config = block_config(scenario, recording);
    progress.start(
        Task::Simulating,
        scenario.runs().len() as u64 * milliseconds(config.t_end),
    );
    let mut runs = Vec::with_capacity(scenario.runs().len());
    for (name, x0) in scenario.runs() {
        let run = run_block(&controller, &truth, x0, scenario.u0(), &config).map_err(|e| {
            progress.finish();
            scenario.failure(format!("run `{name}` (x0 = {x0:?}): {e}"))
        })?;
        progress.advance(milliseconds(config.t_end));
        runs.push(BlockRunResult {
            name: name.clone(),
            x0: x0.clone(),
            run,
        });
    }
    progress.finish();
    Ok(BlockSimulation {
        law: scenario.law(),
        semantics: scenario.run().semantics,
        runs,
    })
}

fn milliseconds(t: f64) -> u64 {
    (t * 1000.0).ceil() as u64
}

/// `summary.json` of a block scenario: each run's figures per output and per input.
#[derive(Serialize)]
pub struct BlockSummaryFile {
    pub format: u32,
    pub scenario: String,
    pub law: &'static str,
    pub semantics: Semantics,
    pub outputs: Vec<String>,
    pub inputs: Vec<String>,
    pub runs: Vec<BlockRunSummary>,
}

/// One run in a block `summary.json`.
#[derive(Serialize)]
pub struct BlockRunSummary {
    pub name: String,
    pub x0: Vec<f64>,
    pub t_final: f64,
    /// Samples in the sampled semantics; `null` in continuous time.
    pub samples: Option<u64>,
    pub outputs: Vec<OutputEntry>,
    pub inputs: Vec<InputEntry>,
    pub events: Vec<BlockEventEntry>,
}

/// One output's figures over a run.
#[derive(Serialize)]
pub struct OutputEntry {
    pub name: String,
    pub iae: f64,
    pub ise: f64,
    pub max_abs_error: f64,
    pub err_final: f64,
    /// The smallest of y_hi - y and y - y_lo; `null` where the output is not bounded.
    pub min_output_margin: Option<f64>,
}

/// One input's figures over a run.
#[derive(Serialize)]
pub struct InputEntry {
    pub name: String,
    pub u_lowest: f64,
    pub u_highest: f64,
    pub u_c_lowest: f64,
    pub u_c_highest: f64,
    pub u_within_bounds: bool,
    /// Samples whose requested |u_c| exceeded xi; `null` in continuous time.
    pub clamps: Option<u64>,
}

/// An event, with the output or input it concerns (`null` for the loop as a whole).
#[derive(Serialize)]
pub struct BlockEventEntry {
    #[serde(flatten)]
    pub event: EventEntry,
    pub channel: Option<String>,
}

/// The summary of a block simulation, as `summary.json` holds it.
pub fn block_summary(scenario: &BlockScenario, simulation: &BlockSimulation) -> BlockSummaryFile {
    let outputs = scenario.output_names().to_vec();
    let inputs = scenario.input_names().to_vec();
    let runs = simulation.runs.iter().map(|r| {
        let s = &r.run.summary;
        let channel_name = |event: &backstep_runtime::trace::Event, channel: usize| {
            use backstep_runtime::trace::Event as E;
            match event {
                E::OutputBoundCrossed { .. } => outputs[channel].clone(),
                E::Refused {
                    error: backstep_runtime::ControlError::OutputOutOfBounds { .. },
                    ..
                } => outputs[channel].clone(),
                _ => inputs[channel].clone(),
            }
        };
        BlockRunSummary {
            name: r.name.clone(),
            x0: r.x0.clone(),
            t_final: s.t_final,
            samples: s.samples,
            outputs: (s.outputs.iter().zip(&outputs))
                .map(|(o, name)| OutputEntry {
                    name: name.clone(),
                    iae: o.iae,
                    ise: o.ise,
                    max_abs_error: o.max_abs_error,
                    err_final: o.err_final,
                    min_output_margin: o.min_margin,
                })
                .collect(),
            inputs: (s.inputs.iter().zip(&inputs))
                .map(|(i, name)| InputEntry {
                    name: name.clone(),
                    u_lowest: i.u_lowest,
                    u_highest: i.u_highest,
                    u_c_lowest: i.u_c_lowest,
                    u_c_highest: i.u_c_highest,
                    u_within_bounds: i.within_bounds,
                    clamps: i.clamped_samples,
                })
                .collect(),
            events: (s.events.iter())
                .map(|e| BlockEventEntry {
                    event: EventEntry::of(&e.event),
                    channel: e.channel.map(|j| channel_name(&e.event, j)),
                })
                .collect(),
        }
    });
    BlockSummaryFile {
        format: crate::report::SUMMARY_FORMAT,
        scenario: scenario.stem(),
        law: simulation.law.name(),
        semantics: simulation.semantics,
        outputs: outputs.clone(),
        inputs: inputs.clone(),
        runs: runs.collect(),
    }
}

/// The per-run table: a line per output and per input under each run, and its events.
pub fn block_simulation_table(scenario: &BlockScenario, simulation: &BlockSimulation) -> String {
    let summary = block_summary(scenario, simulation);
    let mut out = String::new();
    for run in &summary.runs {
        out.push_str(&format!("run {} (t end {:.2})\n", run.name, run.t_final));
        out.push_str(&format!(
            "  {:<10} {:>10} {:>10} {:>10} {:>9}\n",
            "output", "|e(T)|", "max |e|", "IAE", "y margin"
        ));
        for o in &run.outputs {
            let margin = o
                .min_output_margin
                .map_or("-".to_owned(), |m| format!("{m:.4}"));
            out.push_str(&format!(
                "  {:<10} {:>10.3e} {:>10.3e} {:>10.3e} {:>9}\n",
                o.name, o.err_final, o.max_abs_error, o.iae, margin
            ));
        }
        out.push_str(&format!(
            "  {:<10} {:>9} {:>9} {:>11} {:>11} {:>5} {:>7}\n",
            "input", "u min", "u max", "u_c min", "u_c max", "u in", "clamps"
        ));
        for i in &run.inputs {
            let clamps = i.clamps.map_or("-".to_owned(), |c| c.to_string());
            out.push_str(&format!(
                "  {:<10} {:>9.4} {:>9.4} {:>11.4e} {:>11.4e} {:>5} {:>7}\n",
                i.name,
                i.u_lowest,
                i.u_highest,
                i.u_c_lowest,
                i.u_c_highest,
                if i.u_within_bounds { "yes" } else { "NO" },
                clamps
            ));
        }
        for e in &run.events {
            let channel = e
                .channel
                .as_ref()
                .map_or(String::new(), |c| format!("{c}: "));
            out.push_str(&format!("  {channel}{}\n", e.event.message));
        }
    }
    out
}

/// A run's trace as columns: t, every state, then per input u, u_c and the requested u_c
/// (`u.tau1`, `uc.tau1`, `uc_requested.tau1`), per output y_d and, where bounded, y_lo and
/// y_hi (`yd.q1`, `ylo.q1`, `yhi.q1`), then V (`lyapunov.v`; `lyapunov.w`, W, for the
/// barrier law). The dot, which no name of a spec holds, keeps them apart from the states
/// (the ship has states `u` and `v`). The CSV's columns, and the Python package's.
pub fn block_columns(scenario: &BlockScenario, records: &[BlockRecord]) -> Vec<(String, Vec<f64>)> {
    let outputs = scenario.output_names();
    let bounded: Vec<bool> = match scenario.bounds() {
        Some(b) => b.outputs.iter().map(Option::is_some).collect(),
        None => vec![false; outputs.len()],
    };
    let column = |name: String, value: &dyn Fn(&BlockRecord) -> f64| {
        (name, records.iter().map(value).collect::<Vec<f64>>())
    };
    let mut columns = vec![column("t".to_owned(), &|r| r.t)];
    for (i, name) in scenario.tapes().state_names().iter().enumerate() {
        columns.push(column(name.clone(), &|r| r.x[i]));
    }
    for (j, name) in scenario.input_names().iter().enumerate() {
        columns.push(column(format!("u.{name}"), &|r| r.u[j]));
        columns.push(column(format!("uc.{name}"), &|r| r.u_c[j]));
        columns.push(column(format!("uc_requested.{name}"), &|r| {
            r.u_c_requested[j]
        }));
    }
    for (j, (name, &bounded)) in outputs.iter().zip(&bounded).enumerate() {
        columns.push(column(format!("yd.{name}"), &|r| r.y_d[j]));
        if bounded {
            let side = |r: &BlockRecord, hi: bool| {
                r.bounds[j].map_or(f64::NAN, |b| if hi { b.hi } else { b.lo })
            };
            columns.push(column(format!("ylo.{name}"), &|r| side(r, false)));
            columns.push(column(format!("yhi.{name}"), &|r| side(r, true)));
        }
    }
    let v = if scenario.bounds().is_some() {
        "lyapunov.w"
    } else {
        "lyapunov.v"
    };
    columns.push(column(v.to_owned(), &|r| r.v));
    columns
}

/// A run's trace as CSV, [`block_columns`]'s columns, each value as Rust prints an f64 in
/// scientific notation (exact: it reads back to the same float).
pub fn write_block_csv(
    scenario: &BlockScenario,
    records: &[BlockRecord],
    mut out: impl Write,
) -> std::io::Result<()> {
    let columns = block_columns(scenario, records);
    let header: Vec<&str> = columns.iter().map(|(name, _)| name.as_str()).collect();
    writeln!(out, "{}", header.join(","))?;
    for i in 0..records.len() {
        let row: Vec<String> = columns
            .iter()
            .map(|(_, values)| format!("{:e}", values[i]))
            .collect();
        writeln!(out, "{}", row.join(","))?;
    }
    Ok(())
}

/// The figure: a panel per output, titled with its worst IAE over the runs, beside a panel
/// per input, titled with how close u came to its bounds and how often it was clamped.
pub fn block_figure(
    path: &Path,
    scenario: &BlockScenario,
    simulation: &BlockSimulation,
) -> Result<(), Error> {
    let title = format!(
        "{} ({} law, {})",
        scenario.stem(),
        simulation.law.name(),
        simulation.semantics.name()
    );
    block_figure_titled(path, &title, scenario, simulation)
}

/// [`block_figure`], titled `title` (a sweep's best candidate).
pub fn block_figure_titled(
    path: &Path,
    title: &str,
    scenario: &BlockScenario,
    simulation: &BlockSimulation,
) -> Result<(), Error> {
    let summary = block_summary(scenario, simulation);
    let worst = |f: &dyn Fn(&BlockRunSummary) -> f64| {
        summary.runs.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
    };
    let outputs = (scenario.output_names().iter().enumerate())
        .map(|(j, name)| {
            let iae = worst(&|r| r.outputs[j].iae);
            let err = worst(&|r| r.outputs[j].err_final);
            format!("output {name}: IAE {iae:.3e}, |e(T)| {err:.2e}")
        })
        .collect();
    let inputs = (scenario.input_names().iter().enumerate())
        .map(|(j, name)| {
            let bounds = scenario.actuators()[j].bounds();
            // How far u went from rest (0, where the bounds hold it; else their middle)
            // toward either bound: 100% is at a bound.
            let rest = if bounds.lo < 0.0 && bounds.hi > 0.0 {
                0.0
            } else {
                0.5 * (bounds.lo + bounds.hi)
            };
            let used = worst(&|r| {
                let i = &r.inputs[j];
                ((i.u_highest - rest) / (bounds.hi - rest))
                    .max((rest - i.u_lowest) / (rest - bounds.lo))
            });
            let clamps: u64 = summary.runs.iter().filter_map(|r| r.inputs[j].clamps).sum();
            let clamped = if clamps > 0 {
                format!(", clamped on {clamps} samples")
            } else {
                String::new()
            };
            let saturates = if used >= 0.95 { " (saturates)" } else { "" };
            (
                (format!(
                    "input {name}: up to {:.0}% of its bound{saturates}{clamped}",
                    100.0 * used
                )),
                bounds,
            )
        })
        .collect();
    let figure = BlockFigure {
        curves: (simulation.runs.iter())
            .map(|r| BlockCurve {
                label: &r.name,
                records: &r.run.records,
            })
            .collect(),
        outputs,
        inputs,
    };
    Ok(block_panels(path, title, &figure)?)
}

/// Writes `summary.json`, `<run>.csv` per run and `figure.svg` into `out`, all or nothing.
pub fn write_block_simulation(
    out: &Path,
    scenario: &BlockScenario,
    simulation: &BlockSimulation,
) -> Result<Vec<PathBuf>, Error> {
    let runs = (simulation.runs.iter()).map(|result| {
        let write: CsvWriter<'_> =
            Box::new(move |out| write_block_csv(scenario, &result.run.records, out));
        (result.name.as_str(), write)
    });
    let summary = block_summary(scenario, simulation);
    write_results(out, &summary, runs, |path| {
        block_figure(path, scenario, simulation)
    })
}
