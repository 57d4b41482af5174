//! The errors of the workflows, by what went wrong: the variants are what a caller (the
//! command, the Python package) tells apart, and each message is lowercase and says what to
//! do. Settings are named as the library takes them (`budget`, `jobs`, `shard`); the command
//! names its flags for them.

use crate::scenario::ScenarioError;
use backstep_runtime::plot::PlotError;
use backstep_runtime::sim::SimError;
use std::path::{Path, PathBuf};

/// Why a command of the library failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A spec that does not design: every message of the design's, naming the file.
    #[error("{}", .messages.join("\nerror: "))]
    Spec { messages: Vec<String> },
    /// Points outside the law's domain (`eval`'s input): every bad point by its index, with
    /// the reason; a batch with one writes nothing.
    #[error("{}", domain_lines(points, *total))]
    Domain {
        points: Vec<(usize, String)>,
        total: usize,
    },
    /// A scenario that does not validate, or a run that its values cannot carry out.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run that failed after it started.
    #[error("{0}")]
    Simulation(#[from] SimError),
    /// A file or a directory that cannot be read, created or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    /// A file a sweep wrote that is not what a sweep writes (edited, or of another version).
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Corrupt {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// Directories that do not hold one sweep, or not all of it.
    #[error(transparent)]
    Merge(#[from] MergeError),
    /// An output directory that holds another sweep.
    #[error(
        "{}: {}", out.display(),
        if *resuming {
            "--resume continues the same sweep, but this directory holds another scenario or shard; choose another --out"
        } else {
            "the directory already holds a sweep; pass --resume to continue it, or choose another --out"
        }
    )]
    OtherSweep { out: PathBuf, resuming: bool },
    /// A setting of a workflow out of its range (`budget`, `jobs`, `shard`, `plane`).
    #[error("{setting} = {value}: {requirement}")]
    Setting {
        setting: &'static str,
        value: String,
        requirement: String,
    },
    /// Work stopped from outside (Ctrl-C in Python) before it finished: what a sweep had
    /// appended to its `results.jsonl` stays there, for `--resume`.
    #[error("interrupted")]
    Interrupted,
    /// A figure that could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A certification that stopped on a bug of ours.
    #[error(transparent)]
    Certify(backstep_certify::CertifyError),
    /// A failure that is a bug of ours, not of the input: reported, never a panic.
    #[error("internal error: {0}; please report this with its input")]
    Internal(String),
}

/// Why shard directories do not merge into one sweep.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("merge needs at least one directory")]
    NoDirectories,
    #[error(
        "{}: a sweep of another scenario (or another version of it) than {}; merge only shards of one sweep",
        dir.display(), first.display()
    )]
    OtherScenario { dir: PathBuf, first: PathBuf },
    #[error(
        "{}: shard {}/{} of a sweep cut into {} shards, but {} is shard {}/{}; merge the shards of one --shard K/N split",
        dir.display(), shard.0, shard.1, shard.1, first.display(), first_shard.0, first_shard.1
    )]
    OtherSplit {
        dir: PathBuf,
        shard: (usize, usize),
        first: PathBuf,
        first_shard: (usize, usize),
    },
    #[error("{} changed since the sweep; merge needs the scenario it ran", scenario.display())]
    ScenarioChanged { scenario: PathBuf },
    #[error("candidate {index} differs between shards")]
    RowsDiffer { index: usize },
    /// Shards missing or cut short: each problem, and what the merge would hold.
    #[error(
        "{}; the merge would hold {rows} of {candidates} candidates: give every shard, or pass --allow-partial to merge what is there",
        problems.join("; ")
    )]
    Incomplete {
        problems: Vec<String>,
        rows: usize,
        candidates: usize,
    },
}

/// How many bad points a [`Error::Domain`] message lists before it summarises the rest.
pub const MAX_POINT_ERRORS_SHOWN: usize = 20;

/// The bad points, the first [`MAX_POINT_ERRORS_SHOWN`] by index and reason, then a count.
fn domain_lines(points: &[(usize, String)], total: usize) -> String {
    domain_report(points, total, "nothing was written").join("\nerror: ")
}

/// The lines that report bad points of a batch: the first [`MAX_POINT_ERRORS_SHOWN`] by
/// index (a number, or a batch's index tuple) and reason, then how many more, then how many
/// of `total`, and `consequence` (what the caller does not give: "nothing was written",
/// "no values are returned"). The one wording of `eval` and of the Python package.
pub fn domain_report<I: std::fmt::Display, R: std::fmt::Display>(
    points: &[(I, R)],
    total: usize,
    consequence: &str,
) -> Vec<String> {
    let mut lines: Vec<String> = points
        .iter()
        .take(MAX_POINT_ERRORS_SHOWN)
        .map(|(index, reason)| format!("point {index}: {reason}"))
        .collect();
    if points.len() > MAX_POINT_ERRORS_SHOWN {
        lines.push(format!(
            "and {} more bad points",
            points.len() - MAX_POINT_ERRORS_SHOWN
        ));
    }
    lines.push(format!(
        "{} of {total} points are outside the law's domain; {consequence}",
        points.len()
    ));
    lines
}

impl From<backstep_certify::CertifyError> for Error {
    fn from(error: backstep_certify::CertifyError) -> Error {
        match error {
            backstep_certify::CertifyError::Interrupted => Error::Interrupted,
            other => Error::Certify(other),
        }
    }
}

impl Error {
    /// An I/O error with what was being done and to which path.
    pub fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Error + use<> {
        let path = path.to_owned();
        move |source| Error::Io {
            action,
            path,
            source,
        }
    }
}
