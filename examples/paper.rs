//! The paper's simulation study (Section IV): scenarios C1–C3 in continuous and sampled semantics.
//!
//! `cargo run --release --example paper [-- --out DIR]` writes into `target/paper/` (or DIR):
//! `summary.json` (one entry per run), one CSV per run, and one four-panel SVG per semantics.
//! The set-up is the math note's: y_d = 0.2 + 0.3 sin t, k1 = k2 = k3 = 2, u_min = -0.5,
//! u_max = 0.75, p1 = 100, p2 = 0.1, gamma = 2, on t in [0, 20] s; the sampled controller
//! uses Ts = 1 ms and xi = 1000.

use backstep::prelude::*;
use backstep::runtime::plot::{Curve, four_panels};
use backstep::runtime::sim::{
    ContinuousConfig, Run, SampledConfig, simulate_continuous, simulate_sampled,
};
use backstep::runtime::{SampledController, Sinusoid, TrackingController};
use clap::Parser;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[backstep::plant(spec = "specs/paper.toml")]
pub struct Paper {
    pub a: f64,
}

#[derive(Parser)]
#[command(about = "Reproduce the paper's tracking scenarios C1–C3")]
struct Args {
    /// Where to write summary.json, the CSVs and the figures.
    #[arg(long, default_value = "target/paper")]
    out: PathBuf,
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

/// y_d = 0.2 + 0.3 sin t.
const REFERENCE: Sinusoid = Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};

/// The tracking scenarios of the math note's table.
const TRACKING: [(&str, [f64; 2]); 3] = [
    ("C1", [0.0, 0.0]),
    ("C2", [-0.35, 0.25]),
    ("C3", [1.25, -0.15]),
];

/// One entry of summary.json. This is a contract: keep the keys exactly.
#[derive(Serialize)]
struct SummaryEntry {
    scenario: String,
    semantics: &'static str,
    u_min: f64,
    u_max: f64,
    uc_min: f64,
    uc_max: f64,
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
    let mut entries = Vec::new();
    let mut table = Vec::new();
    for semantics in ["continuous", "sampled"] {
        let mut runs = Vec::new();
        for (name, x0) in TRACKING {
            eprintln!("running {name} ({semantics}) on [0, {T_END}] s …");
            let started = std::time::Instant::now();
            let run = simulate(semantics, x0)?;
            eprintln!("  done in {:.2} s", started.elapsed().as_secs_f64());
            write_csv(&args.out.join(format!("{name}_{semantics}.csv")), &run)?;
            entries.push(entry(name, semantics, &run));
            table.push((name, semantics, run.summary.clone()));
            runs.push((name, run));
        }
        let curves: Vec<Curve<'_>> = runs
            .iter()
            .map(|(label, run)| Curve {
                label,
                trace: &run.trace,
            })
            .collect();
        let figure = args.out.join(format!("tracking_{semantics}.svg"));
        let title = format!("Tracking C1–C3, {semantics} semantics");
        four_panels(&figure, &title, &curves, (ACTUATOR.u_min, ACTUATOR.u_max))
            .map_err(|e| format!("{}: {e}", figure.display()))?;
    }
    let summary = args.out.join("summary.json");
    let json = serde_json::to_string_pretty(&entries).map_err(|e| e.to_string())?;
    std::fs::write(&summary, json + "\n")
        .map_err(|e| format!("cannot write {}: {e}", summary.display()))?;
    print_table(&table);
    println!(
        "\nwrote {} runs, their CSVs and figures into {}",
        entries.len(),
        args.out.display()
    );
    Ok(())
}

fn simulate(semantics: &str, x0: [f64; 2]) -> Result<Run, String> {
    let law = TrackingController::new(Paper::SPEC_DEFAULTS, REFERENCE, GAINS, ACTUATOR)
        .map_err(|e| e.to_string())?;
    let x0 = SVector::from(x0);
    if semantics == "continuous" {
        simulate_continuous(&law, x0, 0.0, &ContinuousConfig::new(T_END)).map_err(|e| e.to_string())
    } else {
        let mut controller = SampledController::new(law, PERIOD, XI).map_err(|e| e.to_string())?;
        simulate_sampled(&mut controller, x0, &SampledConfig::new(T_END)).map_err(|e| e.to_string())
    }
}

fn entry(name: &str, semantics: &'static str, run: &Run) -> SummaryEntry {
    let s = &run.summary;
    SummaryEntry {
        scenario: name.to_owned(),
        semantics,
        u_min: s.u_min,
        u_max: s.u_max,
        uc_min: s.uc_min,
        uc_max: s.uc_max,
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

fn print_table(rows: &[(&str, &str, backstep::runtime::trace::Summary)]) {
    println!(
        "\n{:<4} {:<11} {:>9} {:>9} {:>12} {:>12} {:>10} {:>7} {:>8} {:>8}",
        "run",
        "semantics",
        "u min",
        "u max",
        "u_c min",
        "u_c max",
        "|e(T)|",
        "u in",
        "t end",
        "clamps"
    );
    for (name, semantics, s) in rows {
        let clamps = s
            .clamps
            .map_or("-".to_owned(), |c| format!("{}", c.clamped));
        println!(
            "{:<4} {:<11} {:>9.4} {:>9.4} {:>12.4e} {:>12.4e} {:>10.3e} {:>7} {:>8.3} {:>8}",
            name,
            semantics,
            s.u_min,
            s.u_max,
            s.uc_min,
            s.uc_max,
            s.err_final,
            if s.u_within_bounds { "yes" } else { "NO" },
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
