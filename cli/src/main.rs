//! The `backstep` command: arguments, progress bars and exit codes over the library
//! (`backstep-studio`, the compiler and the evaluator). Each command is a function that reads
//! its arguments, calls the library and prints what it returns.

use backstep_design::{Design, FloatType, Function, LawKind, Spec, design_from_spec, error_lines};
use backstep_eval::{BlockPoint, Point, evaluate_block_signals, evaluate_signals};
use backstep_studio::{
    AnyScenario, CertifyTable, Error, Explore, MergeOptions, Progress, Purpose, Scenario,
    ScenarioError, Semantics, Shard, Silent, Staged, SweepOptions, Sweepable, Terminal,
    TuneOptions, Work,
};
use clap::{Args, Parser, Subcommand, ValueEnum};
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
    Expand(ExpandArgs),
    /// Evaluate the law at points read as a JSON array on standard input.
    Eval(EvalArgs),
    /// Run a scenario file in closed loop: every initial state, with a table on standard
    /// output, and summary.json, a CSV per run and figure.svg in the output directory.
    Simulate(SimulateArgs),
    /// Tune a scenario's design with Nelder–Mead (argmin) over the knobs, objective and
    /// constraints of its [explore] table, from the file's own values; the rows, best.toml and
    /// the figures as explore writes them.
    Tune(TuneArgs),
    /// Prove over the operating box of the scenario's [certify] table, by interval
    /// arithmetic, that its law is defined and its command bounded there, or find a
    /// counterexample: a table, certificate.json and boxes.svg.
    Certify(CertifyArgs),
    /// Compare specs side by side: order, operations per signal of both laws, design time,
    /// lines of generated code, and the run-time evaluator's cost per evaluation.
    Stats(StatsArgs),
    /// Sweep a scenario's design over the knobs of its [explore] table: every candidate
    /// against every initial state and robust case, in parallel, one row per candidate in
    /// results.jsonl and results.csv, the best feasible one in best.toml.
    #[command(args_conflicts_with_subcommands = true)]
    Explore(ExploreArgs),
    /// Export a scenario's sampled controller (or, with --plant, its plant) as an FMI 2.0 or
    /// 3.0 co-simulation FMU: its C sources and this platform's binary, for Simulink,
    /// OpenModelica, Dymola or FMPy.
    Fmu(FmuArgs),
}

#[derive(Args)]
struct FmuArgs {
    /// The TOML scenario file.
    scenario: PathBuf,
    /// The FMI version: 2 (FMI 2.0) or 3 (FMI 3.0).
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=3), default_value = "2")]
    fmi: u32,
    /// The FMU file to write [default: backstep-out/<scenario's file stem>_<controller|plant>_fmi<N>.fmu].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The scenario's plant at its [truth], with its actuator, instead of the controller.
    #[arg(long)]
    plant: bool,
    /// The sources alone, without this platform's binary (no C compiler needed).
    #[arg(long)]
    sources_only: bool,
}

#[derive(Args)]
struct ExpandArgs {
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
}

#[derive(Args)]
struct EvalArgs {
    /// The TOML spec file.
    spec: PathBuf,
    /// Which law to evaluate.
    #[arg(long, value_enum, default_value = "tracking")]
    mode: Mode,
}

#[derive(Args)]
struct SimulateArgs {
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
}

#[derive(Args)]
struct TuneArgs {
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
}

#[derive(Args)]
struct CertifyArgs {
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
}

#[derive(Args)]
struct StatsArgs {
    /// The TOML spec files.
    #[arg(required = true)]
    specs: Vec<PathBuf>,
    /// Print JSON, one object per spec, instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ExploreArgs {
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
    /// The barrier-Lyapunov law (also `barrier`).
    #[value(alias = "barrier")]
    Constrained,
}

impl From<Mode> for LawKind {
    fn from(mode: Mode) -> LawKind {
        match mode {
            Mode::Tracking => LawKind::Tracking,
            Mode::Constrained => LawKind::Constrained,
        }
    }
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
enum Failure {
    /// An error of the library, reported to the user one line per message.
    #[error("{}", flagged(.0))]
    Library(#[from] Error),
    /// A command used in a way its arguments do not say (clap checks the rest).
    #[error("{0}")]
    Usage(&'static str),
    /// An FMU export refused, with the scenario it was for.
    #[error("{0}")]
    Fmu(String),
    /// The reader of standard output went away (`backstep expand … | head`): not an error
    /// of ours, so the command ends quietly.
    #[error("broken pipe")]
    BrokenPipe,
}

/// A library error as the command says it: a setting by the flag that gives it.
fn flagged(error: &Error) -> String {
    match error {
        Error::Setting {
            setting,
            value,
            requirement,
        } => format!("--{setting} {value}: {requirement}"),
        other => other.to_string(),
    }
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
        Err(failure) => {
            eprintln!("error: {failure}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Expand(args) => expand_command(args),
        Command::Eval(args) => eval_command(&args),
        Command::Simulate(args) => simulate_command(args),
        Command::Tune(args) => tune_command(args),
        Command::Stats(args) => stats_command(&args),
        Command::Certify(args) => certify_command(args),
        Command::Explore(args) => explore_command(args),
        Command::Fmu(args) => fmu_command(&args),
    }
}

/// `backstep fmu`: the scenario's controller or plant as an FMU, written whole or not at all.
fn fmu_command(args: &FmuArgs) -> Result<(), Failure> {
    let scenario = Scenario::load(&args.scenario)?;
    // clap holds --fmi to 2 or 3.
    let options = backstep_fmu::FmuOptions::from_flags(args.fmi, args.plant, args.sources_only)
        .map_err(|e| Failure::Fmu(e.to_string()))?;
    let out = args.out.clone().unwrap_or_else(|| {
        let what = if args.plant { "plant" } else { "controller" };
        PathBuf::from("backstep-out").join(format!(
            "{}_{what}_fmi{}.fmu",
            scenario.stem(),
            args.fmi
        ))
    });
    let exported = backstep_fmu::export_fmu(&scenario, &options, &out)
        .map_err(|e| Failure::Fmu(format!("{}: {e}", args.scenario.display())))?;
    emit(&format!(
        "wrote {} (FMI {}, model identifier {}, {} files{})\n",
        exported.path.display(),
        options.version.number(),
        exported.model_identifier,
        exported.files.len(),
        if args.sources_only {
            ", sources only"
        } else {
            ""
        }
    ))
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

/// The progress bars on standard error, or none under `--quiet`.
fn progress(quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(Silent)
    } else {
        Box::new(Terminal::new())
    }
}

/// Where a command writes when `--out` is not given: `backstep-out/<stem><suffix>`.
fn default_out(scenario: &impl Sweepable, suffix: &str) -> PathBuf {
    PathBuf::from("backstep-out").join(format!("{}{suffix}", scenario.stem()))
}

/// `backstep expand`: the generated code, or its operation counts; with `--lang c`, the C
/// files.
fn expand_command(args: ExpandArgs) -> Result<(), Failure> {
    let float = args.float.map(|f| match f {
        FloatArg::F64 => FloatType::F64,
        FloatArg::F32 => FloatType::F32,
    });
    match (args.lang, args.out) {
        (Lang::Rust, Some(_)) => Err(Failure::Usage(
            "--out is for --lang c; the Rust code goes to standard output",
        )),
        (Lang::Rust, None) => expand(&args.spec, args.stats, float),
        (Lang::C, None) => Err(Failure::Usage(
            "--lang c writes two files: give the directory with --out DIR",
        )),
        (Lang::C, Some(out)) => expand_c(&args.spec, float, &out),
    }
}

/// The generated Rust, or its operation counts.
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
fn eval_command(args: &EvalArgs) -> Result<(), Failure> {
    let design = load(&args.spec)?;
    let mut input = String::new();
    std::io::stdin()
        .read_to_string(&mut input)
        .map_err(Error::io("read", Path::new("standard input")))?;
    let law = LawKind::from(args.mode);
    let constrained = law == LawKind::Constrained;
    if constrained {
        note_barrier_order(&design);
    }
    // A plant of several inputs has its own point format (docs/mimo.md), checked the same way.
    let json = if design.shape().inputs() > 1 {
        let points: Vec<BlockPoint> = points_of(&input)?;
        evaluate_points(&points, |point| {
            point
                .check(&design, constrained)
                .and_then(|()| point.check_domain(&design, constrained))
                .and_then(|()| evaluate_block_signals(&design, law, point))
        })?
    } else {
        let points: Vec<Point> = points_of(&input)?;
        evaluate_points(&points, |point| {
            point
                .check(&design, constrained)
                .and_then(|()| point.check_domain(&design, constrained))
                .and_then(|()| evaluate_signals(&design, law, point))
        })?
    };
    emit(&format!("{json}\n"))
}

/// Standard input's JSON array of points.
fn points_of<P: serde::de::DeserializeOwned>(input: &str) -> Result<Vec<P>, Error> {
    serde_json::from_str(input).map_err(|e| Error::Corrupt {
        path: PathBuf::from("standard input"),
        line: None,
        message: format!("not a JSON array of points: {e}"),
    })
}

/// Every point evaluated, every bad one reported; the results as JSON only when all are good.
fn evaluate_points<P, R: serde::Serialize>(
    points: &[P],
    evaluate: impl Fn(&P) -> Result<R, backstep_eval::PointError>,
) -> Result<String, Error> {
    let mut results = Vec::with_capacity(points.len());
    let mut bad = Vec::new();
    for (i, point) in points.iter().enumerate() {
        match evaluate(point) {
            Ok(values) => results.push(values),
            Err(error) => bad.push((i, error.to_string())),
        }
    }
    if !bad.is_empty() {
        return Err(Error::Domain {
            points: bad,
            total: points.len(),
        });
    }
    serde_json::to_string(&results)
        .map_err(|e| Error::Internal(format!("the results as JSON: {e}")))
}

/// `backstep expand --lang c`: the C header and source, written into `out` together or not
/// at all.
fn expand_c(spec: &Path, float: Option<FloatType>, out: &Path) -> Result<(), Failure> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Setting {
            setting: "out",
            value: out.display().to_string(),
            requirement: "is a file; give a directory for the .h and .c files".to_owned(),
        }
        .into());
    }
    let (parsed, design) = load_spec_as(spec, float)?;
    note_barrier_order(&design);
    let header = backstep_design::CHeader {
        dynamics: parsed.dynamics_as_written(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let files = backstep_design::expand_to_c(&design, &header).map_err(|e| Error::Spec {
        messages: vec![format!("{}: {e}", spec.display())],
    })?;
    let mut staged = Staged::new(out)?;
    staged.write(&files.header_name, &files.header)?;
    staged.write(&files.source_name, &files.source)?;
    staged.commit()?;
    emit(&format!(
        "wrote {} and {} into {}\n",
        files.header_name,
        files.source_name,
        out.display()
    ))
}

/// `backstep simulate`: every run of a scenario, its table and its files.
fn simulate_command(args: SimulateArgs) -> Result<(), Failure> {
    let mut scenario = match backstep_studio::AnyScenario::load(&args.scenario)? {
        backstep_studio::AnyScenario::Single(scenario) => scenario,
        backstep_studio::AnyScenario::Block(block) => return simulate_block_command(block, args),
    };
    if let Some(semantics) = args.semantics {
        scenario = scenario.with_semantics(semantics.into())?;
    }
    let (order, r) = (scenario.order(), scenario.tapes().barrier_order());
    if scenario.law() == LawKind::Constrained
        && !backstep_design::barrier_order_meets_paper_condition(r, order)
    {
        eprintln!("{}", barrier_note(r, order));
    }
    let simulation = backstep_studio::simulate(&scenario, progress(args.quiet).as_ref())?;
    let out = args
        .out
        .unwrap_or_else(|| backstep_studio::default_out(&scenario));
    let files = backstep_studio::write_simulation(&out, &scenario, &simulation)?;
    if !args.quiet {
        emit(&backstep_studio::simulation_table(&simulation))?;
        emit(&format!(
            "\nwrote {} files into {}\n",
            files.len(),
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep simulate` of a block plant's scenario: the same table and files, per output
/// and per input.
fn simulate_block_command(
    mut scenario: backstep_studio::BlockScenario,
    args: SimulateArgs,
) -> Result<(), Failure> {
    if let Some(semantics) = args.semantics {
        scenario = scenario.with_semantics(semantics.into())?;
    }
    let simulation = backstep_studio::simulate_block(&scenario, progress(args.quiet).as_ref())?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("backstep-out").join(scenario.stem()));
    let files = backstep_studio::write_block_simulation(&out, &scenario, &simulation)?;
    if !args.quiet {
        emit(&backstep_studio::block_simulation_table(
            &scenario,
            &simulation,
        ))?;
        emit(&format!(
            "\nwrote {} files into {}\n",
            files.len(),
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep tune`: Nelder–Mead over the knobs of the scenario's `[explore]` table.
fn tune_command(args: TuneArgs) -> Result<(), Failure> {
    let scenario = AnyScenario::load(&args.scenario)?;
    let explore = Explore::for_tuning(&scenario)?;
    let out = args.out.unwrap_or_else(|| default_out(&scenario, "-tune"));
    let progress = progress(args.quiet);
    let options = TuneOptions {
        budget: args.budget,
        out: Some(out.clone()),
        progress: progress.as_ref(),
        cancel: None,
    };
    let rows = backstep_studio::tune(&scenario, &explore, &options)?;
    if !args.quiet {
        emit(&backstep_studio::sweep_table(&explore, &rows))?;
        emit(&format!(
            "\nwrote results.jsonl, results.csv, best.toml and the figures into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep certify`: the scenario's law over its operating box.
fn certify_command(args: CertifyArgs) -> Result<(), Failure> {
    let scenario = Scenario::load_for(&args.scenario, Purpose::Certify)?;
    let table = CertifyTable::from_scenario(&scenario)?;
    let plane = backstep_studio::plane(&scenario, args.plane.as_deref())?;
    let outcome =
        backstep_studio::certify_scenario(&scenario, &table, progress(args.quiet).as_ref(), None)?;
    let out = args
        .out
        .unwrap_or_else(|| default_out(&scenario, "-certify"));
    backstep_studio::write_certificate(&out, &scenario, &table, &outcome, plane)?;
    if !args.quiet {
        emit(&backstep_studio::certificate_table(
            &scenario,
            &outcome.certificate,
        ))?;
        emit(&format!(
            "\nwrote certificate.json, boxes.svg and invariant.svg into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep stats`: specs side by side.
fn stats_command(args: &StatsArgs) -> Result<(), Failure> {
    let stats = args
        .specs
        .iter()
        .map(|spec| backstep_studio::measure_spec(spec))
        .collect::<Result<Vec<_>, _>>()?;
    if args.json {
        let text = serde_json::to_string_pretty(&stats)
            .map_err(|e| Error::Internal(format!("the statistics as JSON: {e}")))?;
        emit(&format!("{text}\n"))
    } else {
        emit(&backstep_studio::stats_table(&stats))
    }
}

/// `backstep explore`: a sweep of the scenario's design, or the merge of a sweep's shards.
fn explore_command(args: ExploreArgs) -> Result<(), Failure> {
    if let Some(ExploreCommand::Merge {
        dirs,
        out,
        allow_partial,
    }) = args.command
    {
        return merge_command(
            &dirs,
            &MergeOptions {
                out: Some(out),
                allow_partial,
            },
        );
    }
    let Some(path) = args.scenario else {
        return Err(Failure::Usage(
            "explore needs a scenario file: backstep explore SCENARIO.toml",
        ));
    };
    let progress = progress(args.quiet);
    let work = Work {
        jobs: args.jobs,
        progress: progress.as_ref(),
        cancel: None,
    };
    // Settings first: a refused command reads and writes nothing.
    work.check()?;
    let scenario = AnyScenario::load(&path)?;
    let explore = Explore::from_scenario(&scenario)?;
    let out = args
        .out
        .unwrap_or_else(|| default_out(&scenario, "-explore"));
    let options = SweepOptions {
        out: out.clone(),
        shard: args.shard.unwrap_or(Shard::WHOLE),
        resume: args.resume,
        work,
    };
    let rows = backstep_studio::sweep(&scenario, &explore, &options)?;
    if !args.quiet {
        emit(&backstep_studio::sweep_table(&explore, &rows))?;
        emit(&format!(
            "\nwrote results.jsonl, results.csv and best.toml into {}\n",
            out.display()
        ))?;
    }
    Ok(())
}

/// `backstep explore merge`: shards joined into one sweep.
fn merge_command(dirs: &[PathBuf], options: &MergeOptions) -> Result<(), Failure> {
    let merged = backstep_studio::merge(dirs, options)?;
    emit(&backstep_studio::sweep_table(&merged.explore, &merged.rows))?;
    if let Some(partial) = &merged.partial {
        emit(&format!("{}\n", partial.describe(merged.candidates)))?;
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
    load_spec_as(path, float).map(|(_, design)| design)
}

/// The spec file read once, and its design (in `float` where given).
fn load_spec_as(path: &Path, float: Option<FloatType>) -> Result<(Spec, Design), Failure> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
    let spec_error = |e: syn::Error| {
        Failure::Library(Error::Spec {
            messages: error_lines(&e),
        })
    };
    let mut spec = backstep_design::limits::with_design_stack(|| {
        Spec::from_toml(&text, &shown, proc_macro2::Span::call_site())
    })
    .map_err(spec_error)?;
    if float.is_some() {
        spec.float = float;
    }
    let design = design_from_spec(&spec).map_err(spec_error)?;
    Ok((spec, design))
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
/// cost weighs each operation by its measured cost on the host, in multiplications (the
/// design's cost model, `cost_weights_in_words`), which is what the design
/// chooses its derivative strategy and the form of its divisions by.
fn stats_table(design: &Design) -> String {
    let per = backstep_design::PER_MULTIPLICATION as f64;
    let mut out = String::new();
    let mut functions: Vec<(String, Function)> = LawKind::ALL
        .iter()
        .map(|&law| (format!("{} law", law.name()), Function::Law(law)))
        .collect();
    if design.is_adaptive() {
        functions.extend(LawKind::ALL.iter().map(|&law| {
            (
                format!("adaptive {} law", law.name()),
                Function::AdaptiveLaw(law),
            )
        }));
    }
    for (title, function) in functions {
        let body = function.schedule(design).body;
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
    out.push_str(&format!(
        "cost: operations weighed by their measured cost on the host, in multiplications \
         ({}); the design keeps, law by law, the form that costs least\n",
        backstep_design::cost_weights_in_words()
    ));
    out
}
