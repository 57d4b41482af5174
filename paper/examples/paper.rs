//! The paper's simulation study (Section IV): tracking C1–C3, time-varying output bounds
//! I1–I3 and constant output bounds S1–S2, each in continuous and sampled semantics.
//!
//! `cargo run --release --example paper [-- --out DIR]` writes into `target/paper/` (or DIR):
//! `summary.json` (one entry per run, sixteen in all), one CSV per run, and three four-panel
//! SVG figures (tracking, time-varying bounds, constant bounds), each with a column per
//! semantics.
//!
//! Every number of the study (gains, initial states, actuator, reference, bounds, delta, the
//! horizon, Ts and xi) comes from the scenario files in `scenarios/`, the same files
//! `backstep simulate` runs; this program runs them on the plant the attribute generates
//! from `specs/paper.toml`, where `simulate` evaluates the spec at run time. The paper gives
//! no values for the constant bounds, delta, r or the horizon; as the math note says, the
//! files use y_hi = 0.6, y_lo = -0.5, delta = 1, r = 1 (the spec's default) and t in [0, 20] s.

use backstep::plot::{Column, Curve, four_panels};
use backstep::sim::{ActuatorSemantics, Run};
use backstep::trace::Summary;
use backstep_studio::{Extremes, Scenario, Semantics, Silent, Simulation, simulate_with_plant};
use clap::Parser;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[backstep::plant(spec = "../specs/paper.toml")]
#[derive(Clone, Copy)]
pub struct Paper {
    pub a: f64,
}

#[derive(Parser)]
#[command(
    about = "Reproduce the paper's scenarios: tracking C1–C3, time-varying bounds I1–I3, constant bounds S1–S2"
)]
struct Args {
    /// Where to write summary.json, the CSVs and the figures.
    #[arg(long, default_value = "target/paper")]
    out: PathBuf,
    /// What the sampled runs' held command drives: the physical actuator, integrated with
    /// the plant (the math note's loop), or a software filter stepped by the controller.
    #[arg(long, value_enum, default_value = "physical")]
    actuator: Actuator,
}

/// The sampled semantics, as a command-line value.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Actuator {
    Physical,
    Filter,
}

impl From<Actuator> for ActuatorSemantics {
    fn from(actuator: Actuator) -> ActuatorSemantics {
        match actuator {
            Actuator::Physical => ActuatorSemantics::Physical,
            Actuator::Filter => ActuatorSemantics::Filter,
        }
    }
}

/// The study's groups: a scenario file each, with its figure's file name and title.
const GROUPS: [(&str, &str, &str); 3] = [
    (
        "scenarios/paper_tracking.toml",
        "tracking.svg",
        "Tracking, C1–C3",
    ),
    (
        "scenarios/paper_varying_bounds.toml",
        "time_varying_bounds.svg",
        "Time-varying output bounds, I1–I3",
    ),
    (
        "scenarios/paper_constant_bounds.toml",
        "constant_bounds.svg",
        "Constant output bounds, S1–S2",
    ),
];

const SEMANTICS: [Semantics; 2] = [Semantics::Continuous, Semantics::Sampled];

/// One entry of summary.json. This is a contract: keep the keys exactly. The extremes of u
/// and u_c are named as `backstep simulate`'s format 2 names them, and, for that version only,
/// by format 1's names too (`u_min` read like the actuator's bound).
#[derive(Serialize)]
struct SummaryEntry {
    scenario: String,
    semantics: &'static str,
    #[serde(flatten)]
    extremes: Extremes,
    err_final: f64,
    u_within_bounds: bool,
    min_output_margin: Option<f64>,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// A scenario of the study, in one semantics, on the generated plant.
fn simulate(
    scenario: &Scenario,
    semantics: Semantics,
    actuator: ActuatorSemantics,
) -> Result<Simulation, String> {
    let scenario = scenario
        .clone()
        .with_semantics(semantics)
        .map_err(|e| e.to_string())?
        .with_actuator_semantics(actuator);
    let plant = Paper {
        a: scenario.params()[0],
    };
    let truth = Paper {
        a: scenario.truth()[0],
    };
    simulate_with_plant(&scenario, &plant, &truth, &Silent).map_err(|e| e.to_string())
}

fn run(args: Args) -> Result<(), String> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut entries = Vec::new();
    let mut table = Vec::new();
    for (path, file, title) in GROUPS {
        let scenario = Scenario::load(Path::new(path)).map_err(|e| e.to_string())?;
        let mut columns_runs: Vec<(Semantics, Vec<(String, Run)>)> = Vec::new();
        for semantics in SEMANTICS {
            eprint!("{path} {:<10} … ", semantics.name());
            let started = std::time::Instant::now();
            let simulation = simulate(&scenario, semantics, args.actuator.into())?;
            eprintln!("{:.2} s", started.elapsed().as_secs_f64());
            let mut runs = Vec::new();
            for result in simulation.runs {
                let name = result.name;
                write_csv(
                    &args.out.join(format!("{name}_{}.csv", semantics.name())),
                    &result.run,
                )?;
                entries.push(entry(&name, semantics.name(), &result.run.summary));
                table.push((name.clone(), semantics.name(), result.run.summary.clone()));
                runs.push((name, result.run));
            }
            columns_runs.push((semantics, runs));
        }
        let columns: Vec<Column<'_>> = columns_runs
            .iter()
            .map(|(semantics, runs)| Column {
                title: semantics.name(),
                curves: runs
                    .iter()
                    .map(|(label, run)| Curve {
                        label,
                        trace: &run.trace,
                    })
                    .collect(),
                true_estimates: &[],
            })
            .collect();
        let figure = args.out.join(file);
        four_panels(&figure, title, &columns, scenario.actuator().bounds())
            .map_err(|e| format!("{}: {e}", figure.display()))?;
    }
    let summary = args.out.join("summary.json");
    let json = serde_json::to_string_pretty(&entries).map_err(|e| e.to_string())?;
    std::fs::write(&summary, json + "\n")
        .map_err(|e| format!("cannot write {}: {e}", summary.display()))?;
    print_table(&table);
    println!(
        "\nwrote {} runs, their CSVs and {} figures into {}",
        entries.len(),
        GROUPS.len(),
        args.out.display()
    );
    Ok(())
}

fn entry(name: &str, semantics: &'static str, s: &Summary) -> SummaryEntry {
    SummaryEntry {
        scenario: name.to_owned(),
        semantics,
        extremes: Extremes::of(s),
        err_final: s.err_final,
        u_within_bounds: s.u_within_bounds,
        min_output_margin: s.min_output_margin,
    }
}

fn write_csv(path: &Path, run: &Run) -> Result<(), String> {
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    run.trace
        .write_csv(std::io::BufWriter::new(file))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn print_table(rows: &[(String, &str, Summary)]) {
    println!(
        "\n{:<4} {:<11} {:>9} {:>9} {:>12} {:>12} {:>10} {:>5} {:>9} {:>7} {:>7}",
        "run",
        "semantics",
        "u min",
        "u max",
        "u_c min",
        "u_c max",
        "|e(T)|",
        "u in",
        "y margin",
        "t end",
        "clamps"
    );
    for (name, semantics, s) in rows {
        let clamps = s
            .clamps
            .map_or("-".to_owned(), |c| format!("{}", c.clamped));
        let margin = s
            .min_output_margin
            .map_or("-".to_owned(), |m| format!("{m:.4}"));
        println!(
            "{:<4} {:<11} {:>9.4} {:>9.4} {:>12.4e} {:>12.4e} {:>10.3e} {:>5} {:>9} {:>7.2} {:>7}",
            name,
            semantics,
            s.u_lowest,
            s.u_highest,
            s.u_c_lowest,
            s.u_c_highest,
            s.err_final,
            if s.u_within_bounds { "yes" } else { "NO" },
            margin,
            s.t_final,
            clamps
        );
        for event in s.events.iter().take(3) {
            println!("       {event}");
        }
        if s.events.len() > 3 {
            println!("       … and {} more events", s.events.len() - 3);
        }
    }
}
