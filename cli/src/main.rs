//! The `backstep` command: expands plant specs into Rust, evaluates their laws at points, and
//! simulates scenarios in closed loop.

use backstep_cli::error::Error;
use backstep_cli::explore::Explore;
use backstep_cli::scenario::{Scenario, ScenarioError, Semantics};
use backstep_cli::sweep::{self, Shard, SweepOptions};
use backstep_cli::{report, simulate};
use backstep_design::LawKind;
use backstep_design::{
    Design, FloatType, Spec, design_from_spec, design_from_toml, error_lines, law_schedule,
};
use backstep_eval::{Point, evaluate_signals};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::{Read, Write};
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
    /// Print the generated Rust code for a spec, formatted; or, with `--lang c`, write a C99
    /// header and source for firmware into `--out`.
    Expand {
        /// The TOML spec file.
        spec: PathBuf,
        /// Print the operation count of each signal instead of the code.
        #[arg(long)]
        stats: bool,
        /// The language of the code.
        #[arg(long, value_enum, default_value = "rust")]
        lang: Lang,
        /// The float type of the code [default: the spec's `float`, else f64].
        #[arg(long, value_enum)]
        float: Option<FloatArg>,
        /// Where `--lang c` writes `<name>.h` and `<name>.c` (a directory, made if missing).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Evaluate the law at points read as a JSON array on standard input.
    Eval {
        /// The TOML spec file.
        spec: PathBuf,
        /// Which law to evaluate.
        #[arg(long, value_enum, default_value = "tracking")]
        mode: Mode,
    },
    /// Run a scenario file in closed loop: every initial state, with a table on standard
    /// output, and summary.json, a CSV per run and figure.svg in the output directory.
    Simulate {
        /// The TOML scenario file.
        scenario: PathBuf,
        /// Where to write the results [default: backstep-out/<scenario's file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the scenario's [run] semantics.
        #[arg(long, value_enum)]
        semantics: Option<SemanticsArg>,
        /// No progress bar and no table; errors are still reported.
        #[arg(long)]
        quiet: bool,
    },
    /// Tune a scenario's design with Nelder–Mead (argmin) over the knobs, objective and
    /// constraints of its [explore] table, from the file's own values; the rows, best.toml and
    /// the figures as explore writes them.
    Tune {
        /// The TOML scenario file, with an [explore] table (its sampling is not used).
        scenario: PathBuf,
        /// The most candidate evaluations.
        #[arg(long)]
        budget: usize,
        /// Where to write [default: backstep-out/<scenario's file stem>-tune].
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar and no table.
        #[arg(long)]
        quiet: bool,
    },
    /// Prove over the operating box of the scenario's [certify] table, by interval
    /// arithmetic, that its law is defined and its command bounded there, or find a
    /// counterexample: a table, certificate.json and boxes.svg.
    Certify {
        /// The TOML scenario file, with a [certify] table.
        scenario: PathBuf,
        /// Where to write [default: backstep-out/<scenario's file stem>-certify].
        #[arg(long)]
        out: Option<PathBuf>,
        /// The figure's two coordinates, as x1,x2 (states, u or t) [default: the first two states].
        #[arg(long)]
        plane: Option<String>,
        /// No progress bar and no table.
        #[arg(long)]
        quiet: bool,
    },
    /// Compare specs side by side: order, operations per signal of both laws, design time,
    /// lines of generated code, and the run-time evaluator's cost per evaluation.
    Stats {
        /// The TOML spec files.
        #[arg(required = true)]
        specs: Vec<PathBuf>,
        /// Print JSON, one object per spec, instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Sweep a scenario's design over the knobs of its [explore] table: every candidate
    /// against every initial state and robust case, in parallel, one row per candidate in
    /// results.jsonl and results.csv, the best feasible one in best.toml.
    #[command(args_conflicts_with_subcommands = true)]
    Explore {
        #[command(subcommand)]
        command: Option<ExploreCommand>,
        /// The TOML scenario file, with an [explore] table.
        scenario: Option<PathBuf>,
        /// Where to write the sweep [default: backstep-out/<scenario's file stem>-explore].
        #[arg(long)]
        out: Option<PathBuf>,
        /// The most worker threads [default: one per core].
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the candidates whose index is K mod N.
        #[arg(long, value_name = "K/N")]
        shard: Option<Shard>,
        /// Continue a sweep in --out, skipping the candidates it has.
        #[arg(long)]
        resume: bool,
        /// No progress bar and no table.
        #[arg(long)]
        quiet: bool,
    },
}

/// `backstep explore`'s own subcommand.
#[derive(Subcommand)]
enum ExploreCommand {
    /// Join the outputs of shards (`--shard K/N`) into what one unsharded sweep writes.
    Merge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the merged sweep.
        #[arg(long)]
        out: PathBuf,
        /// Merge what is there when shards (or rows of a shard) are missing; the merged
        /// sweep.json records which shards it holds, and the table says "partial".
        #[arg(long)]
        allow_partial: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum SemanticsArg {
    Continuous,
    Sampled,
}

impl From<SemanticsArg> for Semantics {
    fn from(arg: SemanticsArg) -> Semantics {
        match arg {
            SemanticsArg::Continuous => Semantics::Continuous,
            SemanticsArg::Sampled => Semantics::Sampled,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Lang {
    Rust,
    C,
}

#[derive(Clone, Copy, ValueEnum)]
enum FloatArg {
    F64,
    F32,
}

#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    Tracking,
    Constrained,
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
enum Failure {
    /// An error of the library, reported to the user one line per message.
    #[error(transparent)]
    Library(#[from] Error),
    /// The reader of standard output went away (`backstep expand … | head`): not an error
    /// of ours, so the command ends quietly.
    #[error("broken pipe")]
    BrokenPipe,
}

impl From<ScenarioError> for Failure {
    fn from(error: ScenarioError) -> Failure {
        Failure::Library(error.into())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The design runs on its own large stack already (`limits::with_design_stack`); the
    // whole command runs on a thread of known size too, so nothing depends on the main
    // thread's stack, whatever the platform gives it.
    let worker = std::thread::Builder::new()
        .name("backstep".to_owned())
        .stack_size(backstep_design::limits::DESIGN_STACK_BYTES)
        .spawn(move || run(cli));
    let outcome = match worker {
        Ok(handle) => handle
            .join()
            .unwrap_or_else(|_| Err(Error::Internal("the command panicked".to_owned()).into())),
        Err(error) => {
            Err(Error::Internal(format!("cannot start the worker thread: {error}")).into())
        }
    };
    match outcome {
        Ok(()) | Err(Failure::BrokenPipe) => ExitCode::SUCCESS,
        Err(Failure::Library(error)) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}

/// Writes the command's output to standard output, telling a closed pipe from a real
/// write error (a full disk, say).
fn emit(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|error| match error.kind() {
            std::io::ErrorKind::BrokenPipe => Failure::BrokenPipe,
            _ => Error::io("write", Path::new("standard output"))(error).into(),
        })
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Expand {
            spec,
            stats,
            lang,
            float,
            out,
        } => {
            let float = float.map(|f| match f {
                FloatArg::F64 => FloatType::F64,
                FloatArg::F32 => FloatType::F32,
            });
            match lang {
                Lang::Rust if out.is_some() => Err(usage(
                    "--out is for --lang c; the Rust code goes to standard output",
                )),
                Lang::Rust => expand(&spec, stats, float),
                Lang::C => {
                    let Some(out) = out else {
                        return Err(usage(
                            "--lang c writes two files: give the directory with --out DIR",
                        ));
                    };
                    expand_c(&spec, float, &out)
                }
            }
        }
        Command::Eval { spec, mode } => eval(&spec, mode),
        Command::Simulate {
            scenario,
            out,
            semantics,
            quiet,
        } => simulate_command(&scenario, out, semantics, quiet),
        Command::Tune {
            scenario,
            budget,
            out,
            quiet,
        } => tune_command(&scenario, budget, out, quiet),
        Command::Stats { specs, json } => stats_command(&specs, json),
        Command::Certify {
            scenario,
            out,
            plane,
            quiet,
        } => certify_command(&scenario, out, plane.as_deref(), quiet),
        Command::Explore {
            command:
                Some(ExploreCommand::Merge {
                    dirs,
                    out,
                    allow_partial,
                }),
            ..
        } => merge_command(
            &dirs,
            sweep::MergeOptions {
                out: Some(out),
                allow_partial,
            },
        ),
        Command::Explore {
            command: None,
            scenario,
            out,
            jobs,
            shard,
            resume,
            quiet,
        } => {
            let Some(scenario) = scenario else {
                return Err(usage(
                    "explore needs a scenario file: backstep explore SCENARIO.toml",
                ));
            };
            let settings = ExploreSettings {
                out,
                jobs,
                shard,
                resume,
                quiet,
            };
            explore_command(&scenario, settings)
        }
    }
}

/// A usage error of ours, past what clap checks.
fn usage(message: &'static str) -> Failure {
    Failure::Library(Error::Usage(message))
}

/// `backstep expand`: the generated code, or its operation counts.
fn expand(spec: &Path, stats: bool, float: Option<FloatType>) -> Result<(), Failure> {
    let design = load_as(spec, float)?;
    note_barrier_order(&design);
    if stats {
        emit(&stats_table(&design))
    } else {
        let code = backstep_design::expand_to_string(&design)
            .map_err(|e| Error::Internal(format!("formatting the code: {e}")))?;
        emit(&code)
    }
}

/// `backstep eval`: every signal at each point of standard input. Every point is checked,
/// and every bad one reported; the results are written only when all points are good, so a
/// consumer never mistakes a partial answer for a whole one.
fn eval(spec: &Path, mode: Mode) -> Result<(), Failure> {
    let design = load(spec)?;
    let mut input = String::new();
    std::io::stdin()
        .read_to_string(&mut input)
        .map_err(Error::io("read", Path::new("standard input")))?;
    let points: Vec<Point> = serde_json::from_str(&input).map_err(|e| Error::Corrupt {
        path: PathBuf::from("standard input"),
        line: None,
        message: format!("not a JSON array of points: {e}"),
    })?;
    let (law, constrained) = match mode {
        Mode::Tracking => (LawKind::Tracking, false),
        Mode::Constrained => {
            note_barrier_order(&design);
            (LawKind::Constrained, true)
        }
    };
    let mut results = Vec::with_capacity(points.len());
    let mut bad = Vec::new();
    for (i, point) in points.iter().enumerate() {
        let result = point
            .check(&design, constrained)
            .and_then(|()| point.check_domain(&design, constrained))
            .and_then(|()| evaluate_signals(&design, law, point));
        match result {
            Ok(values) => results.push(values),
            Err(error) => bad.push((i, error.to_string())),
        }
    }
    if !bad.is_empty() {
        return Err(Error::Domain {
            points: bad,
            total: points.len(),
        }
        .into());
    }
    let json = serde_json::to_string(&results)
        .map_err(|e| Error::Internal(format!("the results as JSON: {e}")))?;
    emit(&format!("{json}\n"))
}

/// `backstep expand --lang c`: the C header and source, written into `out` whole or not at
/// all (each file beside its place first, then renamed into it).
fn expand_c(spec: &Path, float: Option<FloatType>, out: &Path) -> Result<(), Failure> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Setting {
            option: "--out",
            value: out.display().to_string(),
            requirement: "is a file; give a directory for the .h and .c files".to_owned(),
        }
        .into());
    }
    let design = load_as(spec, float)?;
    note_barrier_order(&design);
    let header = backstep_design::CHeader {
        dynamics: dynamics_lines(spec)?,
        version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let files = backstep_design::expand_to_c(&design, &header);
    std::fs::create_dir_all(out).map_err(Error::io("create", out))?;
    let written = [
        (&files.header_name, &files.header),
        (&files.source_name, &files.source),
    ];
    let mut staged = Vec::new();
    for (name, text) in written {
        let staging = out.join(format!(".{name}.partial"));
        std::fs::write(&staging, text).map_err(Error::io("write", &staging))?;
        staged.push((staging, out.join(name)));
    }
    for (staging, target) in &staged {
        std::fs::rename(staging, target).map_err(Error::io("write", target))?;
    }
    emit(&format!(
        "wrote {} and {} into {}\n",
        files.header_name,
        files.source_name,
        out.display()
    ))
}

/// The spec file's right-hand sides as written, `x1' = …`, for the C header's comment.
fn dynamics_lines(spec: &Path) -> Result<Vec<String>, Failure> {
    #[derive(serde::Deserialize)]
    struct Dynamics {
        states: Vec<String>,
        dynamics: std::collections::BTreeMap<String, String>,
    }
    // The file designed, so it reads again; its lines are only a comment.
    let text = std::fs::read_to_string(spec).map_err(Error::io("read", spec))?;
    let lines = toml::from_str::<Dynamics>(&text)
        .map(|d| {
            d.states
                .iter()
                .map(|s| format!("{s}' = {}", d.dynamics.get(s).map_or("", String::as_str)))
                .collect()
        })
        .unwrap_or_default();
    Ok(lines)
}

/// `backstep simulate`: every run of a scenario, its table and its files.
fn simulate_command(
    path: &Path,
    out: Option<PathBuf>,
    semantics: Option<SemanticsArg>,
    quiet: bool,
) -> Result<(), Failure> {
    let mut scenario = Scenario::load(path)?;
    if let Some(semantics) = semantics {
        scenario = scenario.with_semantics(semantics.into())?;
    }
    let (order, r) = (scenario.order(), scenario.tapes.barrier_order());
    if scenario.bounds.is_some() && 2 * r < order as u32 {
        eprintln!("{}", barrier_note(r, order));
    }
    let progress = simulate::Progress::new(!quiet);
    let simulation = simulate::simulate(&scenario, &progress)?;
    let out = out.unwrap_or_else(|| report::default_out(&scenario));
    let files = report::write(&out, &scenario, &simulation)?;
    if !quiet {
        emit(&report::table(&simulation))?;
        emit(&format!(
            "\nwrote {} files into {}\n",
            files.len(),
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep tune`: Nelder–Mead over the knobs of the scenario's `[explore]` table.
fn tune_command(
    path: &Path,
    budget: usize,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<(), Failure> {
    let scenario = Scenario::load(path)?;
    let explore = Explore::for_tuning(&scenario)?;
    let out = out
        .unwrap_or_else(|| PathBuf::from("backstep-out").join(format!("{}-tune", scenario.stem())));
    let options = backstep_cli::tune::TuneOptions {
        budget,
        out: Some(out.clone()),
        quiet,
        cancel: None,
    };
    let rows = backstep_cli::tune::tune(&scenario, &explore, &options)?;
    if !quiet {
        emit(&sweep::table(&explore, &rows))?;
        emit(&format!(
            "\nwrote results.jsonl, results.csv, best.toml and the figures into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep certify`: the scenario's law over its operating box.
fn certify_command(
    path: &Path,
    out: Option<PathBuf>,
    plane: Option<&str>,
    quiet: bool,
) -> Result<(), Failure> {
    use backstep_cli::certify;
    let scenario = Scenario::load_for(path, backstep_cli::scenario::Purpose::Certify)?;
    let config = certify::Certify::from_scenario(&scenario)?;
    let plane = certify::plane(&scenario, plane)?;
    let outcome = certify::certify(&scenario, &config, quiet, None)?;
    let out = out.unwrap_or_else(|| {
        PathBuf::from("backstep-out").join(format!("{}-certify", scenario.stem()))
    });
    certify::write(&out, &scenario, &outcome, plane)?;
    if !quiet {
        emit(&certify::table(&outcome.certificate))?;
        emit(&format!(
            "\nwrote certificate.json and boxes.svg into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep stats`: specs side by side.
fn stats_command(specs: &[PathBuf], json: bool) -> Result<(), Failure> {
    let stats = specs
        .iter()
        .map(|spec| backstep_cli::stats::measure(spec))
        .collect::<Result<Vec<_>, _>>()?;
    if json {
        let text = serde_json::to_string_pretty(&stats)
            .map_err(|e| Error::Internal(format!("the statistics as JSON: {e}")))?;
        emit(&format!("{text}\n"))
    } else {
        emit(&backstep_cli::stats::table(&stats))
    }
}

/// `backstep explore merge`: shards joined into one sweep.
fn merge_command(dirs: &[PathBuf], options: sweep::MergeOptions) -> Result<(), Failure> {
    let merged = sweep::merge(dirs, &options)?;
    emit(&sweep::table(&merged.explore, &merged.rows))?;
    if let Some(partial) = &merged.partial {
        emit(&format!("{}\n", partial.describe(merged.candidates)))?;
    }
    Ok(())
}

/// `backstep explore`'s settings, as the command line gives them.
struct ExploreSettings {
    out: Option<PathBuf>,
    jobs: Option<usize>,
    shard: Option<Shard>,
    resume: bool,
    quiet: bool,
}

/// `backstep explore`: a sweep of the scenario's design.
fn explore_command(path: &Path, settings: ExploreSettings) -> Result<(), Failure> {
    if settings.jobs == Some(0) {
        return Err(Failure::Library(Error::Setting {
            option: "--jobs",
            value: "0".to_owned(),
            requirement: "give at least one worker".to_owned(),
        }));
    }
    let scenario = Scenario::load(path)?;
    let explore = Explore::from_scenario(&scenario)?;
    let out = settings.out.unwrap_or_else(|| {
        PathBuf::from("backstep-out").join(format!("{}-explore", scenario.stem()))
    });
    let options = SweepOptions {
        out: out.clone(),
        jobs: settings.jobs,
        shard: settings.shard.unwrap_or(Shard { k: 0, n: 1 }),
        resume: settings.resume,
        quiet: settings.quiet,
        cancel: None,
    };
    let rows = sweep::run(&scenario, &explore, &options)?;
    if !settings.quiet {
        emit(&sweep::table(&explore, &rows))?;
        emit(&format!(
            "\nwrote results.jsonl, results.csv and best.toml into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// Reads and designs a spec, with every error message naming the file.
fn load(path: &Path) -> Result<Design, Failure> {
    load_as(path, None)
}

/// Reads and designs a spec in the float type `float` (the spec's own when `None`), with
/// every error message naming the file.
fn load_as(path: &Path, float: Option<FloatType>) -> Result<Design, Failure> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
    let spec_error = |e: syn::Error| {
        Failure::Library(Error::Spec {
            messages: error_lines(&e),
        })
    };
    let Some(float) = float else {
        return design_from_toml(&text, &shown).map_err(spec_error);
    };
    let mut spec = backstep_design::limits::with_design_stack(|| {
        Spec::from_toml(&text, &shown, proc_macro2::Span::call_site())
    })
    .map_err(spec_error)?;
    spec.float = Some(float);
    design_from_spec(&spec).map_err(spec_error)
}

/// Says on standard error when the barrier exponent misses the paper's condition.
fn note_barrier_order(design: &Design) {
    if !design.barrier_order_meets_paper_condition() {
        let model = design.model();
        eprintln!("{}", barrier_note(model.barrier_order(), model.order()));
    }
}

fn barrier_note(r: u32, n: usize) -> String {
    format!(
        "note: r = {r} and n = {n}: the paper's condition 2r >= n does not hold; the constrained law is still exact, but the paper's proof assumes it (set `r` in the spec)"
    )
}

/// The operation count and the cost of each signal of both laws, and of each whole law. The
/// cost weighs each operation by its measured cost on the host, in multiplications (a
/// division 4.5, a logarithm 54.2, ...: the design's cost model), which is what the design
/// chooses its derivative strategy and the form of its divisions by.
fn stats_table(design: &Design) -> String {
    let per = backstep_design::PER_MULTIPLICATION as f64;
    let mut out = String::new();
    for (title, body) in [
        ("tracking law", law_schedule(design, LawKind::Tracking)),
        (
            "constrained law",
            law_schedule(design, LawKind::Constrained),
        ),
    ] {
        out.push_str(&format!(
            "{title}\n{:<14} {:>10} {:>10}\n",
            "signal", "operations", "cost"
        ));
        for (name, measure) in body.measures() {
            out.push_str(&format!(
                "{name:<14} {:>10} {:>10.1}\n",
                measure.operations,
                measure.cost as f64 / per
            ));
        }
        out.push_str(&format!(
            "{:<14} {:>10} {:>10.1}\n\n",
            "(whole law)",
            body.total_operations(),
            body.total_cost() as f64 / per
        ));
    }
    out.push_str(
        "cost: operations weighed by their measured cost on the host, in multiplications \
         (a division 4.5, sqrt 13.7, exp 51.6, ln 54.2, sin 19.5, cos 28.4, tan 42.3, tanh 25.3, \
         powf 294); the design keeps, law by law, the form that costs least\n",
    );
    out
}
