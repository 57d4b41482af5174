//! The `backstep` command: expands plant specs into Rust and evaluates their laws at points.

use backstep_design::interp::{Point, evaluate_signals};
use backstep_design::{Design, ctxt, design_from_toml, emit};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "backstep",
    version,
    about = "Generate and evaluate backstepping controllers for strict-feedback plants"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the generated Rust code for a spec, formatted.
    Expand {
        /// The TOML spec file.
        spec: PathBuf,
        /// Print the operation count of each signal instead of the code.
        #[arg(long)]
        stats: bool,
    },
    /// Evaluate the law at points read as a JSON array on standard input.
    Eval {
        /// The TOML spec file.
        spec: PathBuf,
        /// Which law to evaluate.
        #[arg(long, value_enum)]
        mode: Mode,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    Tracking,
    Constrained,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Expand { spec, stats } => {
            let design = load(&spec)?;
            note_barrier_order(&design);
            if stats {
                print!("{}", stats_table(&design));
            } else {
                let code = backstep_design::expand_to_string(&design)
                    .map_err(|e| format!("internal error formatting the code: {e}"))?;
                print!("{code}");
            }
            Ok(())
        }
        Command::Eval { spec, mode } => {
            let design = load(&spec)?;
            let mut input = String::new();
            std::io::stdin()
                .read_to_string(&mut input)
                .map_err(|e| format!("cannot read standard input: {e}"))?;
            let points: Vec<Point> = serde_json::from_str(&input)
                .map_err(|e| format!("standard input is not a JSON array of points: {e}"))?;
            let (signals, constrained) = match mode {
                Mode::Tracking => (&design.tracking, false),
                Mode::Constrained => {
                    note_barrier_order(&design);
                    (&design.constrained, true)
                }
            };
            let mut results = Vec::with_capacity(points.len());
            for (i, point) in points.iter().enumerate() {
                point
                    .check(&design, constrained)
                    .map_err(|e| format!("point {i}: {e}"))?;
                results.push(
                    evaluate_signals(&design, signals, point)
                        .map_err(|e| format!("point {i}: {e}"))?,
                );
            }
            let json = serde_json::to_string(&results)
                .map_err(|e| format!("cannot write the results: {e}"))?;
            println!("{json}");
            Ok(())
        }
    }
}

/// Reads and designs a spec, with every error message naming the file.
fn load(path: &Path) -> Result<Design, String> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    design_from_toml(&text, &shown).map_err(|e| ctxt::error_lines(&e).join("\nerror: "))
}

/// Says on standard error when the barrier exponent misses the paper's condition.
fn note_barrier_order(design: &Design) {
    if !design.barrier_order_meets_paper_condition() {
        eprintln!(
            "note: r = {} and n = {}: the paper's condition 2r >= n does not hold; the constrained law is still exact, but the paper's proof assumes it (set `r` in the spec)",
            design.model.barrier_order,
            design.model.order()
        );
    }
}

/// The operation count of each signal of both laws, and of each whole law.
fn stats_table(design: &Design) -> String {
    let mut out = String::new();
    for (title, body) in [
        ("tracking law", emit::tracking_body(design)),
        ("constrained law", emit::constrained_body(design)),
    ] {
        out.push_str(&format!("{title}\n{:<14} {:>10}\n", "signal", "operations"));
        for (name, ops) in body.stats() {
            out.push_str(&format!("{name:<14} {ops:>10}\n"));
        }
        out.push_str(&format!(
            "{:<14} {:>10}\n\n",
            "(whole law)",
            body.total_operations()
        ));
    }
    out
}
