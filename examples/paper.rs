//! The paper's simulation study (Section IV): tracking C1–C3, time-varying output bounds
//! I1–I3 and constant output bounds S1–S2, each in continuous and sampled semantics.
//!
//! `cargo run --release --example paper [-- --out DIR]` writes into `target/paper/` (or DIR):
//! `summary.json` (one entry per run, sixteen in all), one CSV per run, and three four-panel
//! SVG figures (tracking, time-varying bounds, constant bounds), each with a column per
//! semantics. The set-up is the math note's: y_d = 0.2 + 0.3 sin t, k1 = k2 = k3 = 2,
//! u_min = -0.5, u_max = 0.75, p1 = 100, p2 = 0.1, gamma = 2, on t in [0, 20] s; the sampled
//! controller uses Ts = 1 ms and xi = 1000. The paper gives no values for the constant bounds,
//! delta, r or the horizon; as the math note says, these runs use y_hi = 0.6, y_lo = -0.5,
//! delta = 1, r = 1 (the spec's default) and t in [0, 20] s.

use backstep::plot::{Column, Curve, four_panels};
use backstep::prelude::*;
use backstep::sim::{
    ActuatorSemantics, ContinuousConfig, Run, SampledConfig, simulate_continuous, simulate_sampled,
};
use backstep::trace::Summary;
use backstep::{
    Barrier, Constant, ConstrainedController, ControlError, Controller, SampledController,
    Sampling, Sinusoid, TrackingController,
};
use clap::Parser;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[backstep::plant(spec = "specs/paper.toml")]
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

const T_END: f64 = 20.0;
const PERIOD: f64 = 1e-3;
const XI: f64 = 1000.0;
const ACTUATOR: ActuatorParams = ActuatorParams {
    u_min: -0.5,
    u_max: 0.75,
    p1: 100.0,
    p2: 0.1,
};
const GAINS: [f64; 3] = [2.0; 3];
/// The barrier design's delta (the paper gives none; the math note says 1).
const DELTA: f64 = 1.0;

/// y_d = 0.2 + 0.3 sin t.
const REFERENCE: Sinusoid = Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};
/// y_hi = 0.6 + 0.1 cos t and y_lo = -0.5 + 0.4 sin t, for I1–I3.
const UPPER_VARYING: Sinusoid = Sinusoid {
    offset: 0.6,
    amplitude: 0.1,
    frequency: 1.0,
    phase: std::f64::consts::FRAC_PI_2,
};
const LOWER_VARYING: Sinusoid = Sinusoid {
    offset: -0.5,
    amplitude: 0.4,
    frequency: 1.0,
    phase: 0.0,
};
/// y_hi = 0.6 and y_lo = -0.5, for S1–S2 (values the paper leaves out; the math note's).
const UPPER_CONSTANT: Constant = Constant(0.6);
const LOWER_CONSTANT: Constant = Constant(-0.5);

const SEMANTICS: [&str; 2] = ["continuous", "sampled"];

/// A scenario group of the math note's table: its runs share a law and a figure.
#[derive(Clone, Copy)]
enum Group {
    Tracking,
    Varying,
    Static,
}

const GROUPS: [Group; 3] = [Group::Tracking, Group::Varying, Group::Static];

impl Group {
    fn scenarios(self) -> &'static [(&'static str, [f64; 2])] {
        match self {
            Group::Tracking => &[
                ("C1", [0.0, 0.0]),
                ("C2", [-0.35, 0.25]),
                ("C3", [1.25, -0.15]),
            ],
            Group::Varying => &[
                ("I1", [0.0, 0.0]),
                ("I2", [-0.35, 0.35]),
                ("I3", [0.65, -0.32]),
            ],
            Group::Static => &[("S1", [0.0, 0.1]), ("S2", [-0.24, 0.36])],
        }
    }

    fn figure(self) -> (&'static str, &'static str) {
        match self {
            Group::Tracking => ("tracking.svg", "Tracking, C1–C3"),
            Group::Varying => (
                "time_varying_bounds.svg",
                "Time-varying output bounds, I1–I3",
            ),
            Group::Static => ("constant_bounds.svg", "Constant output bounds, S1–S2"),
        }
    }

    fn simulate(
        self,
        semantics: &str,
        x0: [f64; 2],
        actuator: ActuatorSemantics,
    ) -> Result<Run, String> {
        let plant = Paper::SPEC_DEFAULTS;
        let error = |e: ControlError| e.to_string();
        match self {
            Group::Tracking => simulate(
                TrackingController::new(plant, REFERENCE, GAINS, ACTUATOR).map_err(error)?,
                semantics,
                x0,
                actuator,
            ),
            Group::Varying => {
                let law = ConstrainedController::new(
                    plant,
                    REFERENCE,
                    GAINS,
                    ACTUATOR,
                    Barrier {
                        lower: LOWER_VARYING,
                        upper: UPPER_VARYING,
                        delta: DELTA,
                    },
                );
                simulate(law.map_err(error)?, semantics, x0, actuator)
            }
            Group::Static => {
                let law = ConstrainedController::new(
                    plant,
                    REFERENCE,
                    GAINS,
                    ACTUATOR,
                    Barrier {
                        lower: LOWER_CONSTANT,
                        upper: UPPER_CONSTANT,
                        delta: DELTA,
                    },
                );
                simulate(law.map_err(error)?, semantics, x0, actuator)
            }
        }
    }
}

/// One entry of summary.json. This is a contract: keep the keys exactly.
#[derive(Serialize)]
struct SummaryEntry {
    scenario: String,
    semantics: &'static str,
    u_min: f64,
    u_max: f64,
    #[serde(rename = "uc_min")]
    u_c_lowest: f64,
    #[serde(rename = "uc_max")]
    u_c_highest: f64,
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

fn run(args: Args) -> Result<(), String> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let total: usize = GROUPS
        .iter()
        .map(|g| g.scenarios().len() * SEMANTICS.len())
        .sum();
    let mut entries = Vec::new();
    let mut table = Vec::new();
    for group in GROUPS {
        let mut runs: Vec<(&str, &str, Run)> = Vec::new();
        for semantics in SEMANTICS {
            for &(name, x0) in group.scenarios() {
                eprint!(
                    "[{:>2}/{total}] {name} {semantics:<10} on [0, {T_END}] s … ",
                    entries.len() + 1
                );
                let started = std::time::Instant::now();
                let run = group
                    .simulate(semantics, x0, args.actuator.into())
                    .map_err(|e| format!("{name} ({semantics}): {e}"))?;
                eprintln!("{:.2} s", started.elapsed().as_secs_f64());
                write_csv(&args.out.join(format!("{name}_{semantics}.csv")), &run)?;
                entries.push(entry(name, semantics, &run.summary));
                table.push((name, semantics, run.summary.clone()));
                runs.push((name, semantics, run));
            }
        }
        let columns: Vec<Column<'_>> = SEMANTICS
            .iter()
            .map(|&semantics| Column {
                title: semantics,
                curves: runs
                    .iter()
                    .filter(|r| r.1 == semantics)
                    .map(|(label, _, run)| Curve {
                        label,
                        trace: &run.trace,
                    })
                    .collect(),
            })
            .collect();
        let (file, title) = group.figure();
        let figure = args.out.join(file);
        four_panels(&figure, title, &columns, ACTUATOR.bounds())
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

fn simulate<L: Controller<2>>(
    law: L,
    semantics: &str,
    x0: [f64; 2],
    actuator: ActuatorSemantics,
) -> Result<Run, String> {
    let x0 = SVector::from(x0);
    if semantics == "continuous" {
        simulate_continuous(&law, x0, 0.0, &ContinuousConfig::new(T_END)).map_err(|e| e.to_string())
    } else {
        let mut controller = SampledController::new(
            law,
            Sampling {
                period: PERIOD,
                xi: XI,
            },
        )
        .map_err(|e| e.to_string())?;
        let config = SampledConfig {
            actuator,
            ..SampledConfig::new(T_END)
        };
        simulate_sampled(&mut controller, x0, &config).map_err(|e| e.to_string())
    }
}

fn entry(name: &str, semantics: &'static str, s: &Summary) -> SummaryEntry {
    SummaryEntry {
        scenario: name.to_owned(),
        semantics,
        u_min: s.u_lowest,
        u_max: s.u_highest,
        u_c_lowest: s.u_c_lowest,
        u_c_highest: s.u_c_highest,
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

fn print_table(rows: &[(&str, &str, Summary)]) {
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
