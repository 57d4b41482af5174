//! A sweep on disk: candidates run in parallel, each row appended as it completes (so a
//! killed sweep keeps its rows and `--resume` skips them), shards, their merge, and the
//! outputs of a finished sweep: rows sorted by index, `best.toml` and the ten best.

use crate::error::{Error, MergeError};
use crate::explore::{Explore, Row};
use crate::files::write_whole;
use crate::progress::{Progress, Silent, Task};
use crate::scenario::AnyScenario;
use crate::sweepable::Sweepable;
use backstep_runtime::plot::{ScatterPanel, scatter};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which candidates a process runs: those whose index is `k` mod `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// The whole sweep: one shard of one.
    pub const WHOLE: Shard = Shard { k: 0, n: 1 };

    /// Shard `k` of `n`: 0 <= k < n, refused otherwise with the setting's name.
    pub fn new(k: usize, n: usize) -> Result<Shard, Error> {
        if n == 0 || k >= n {
            return Err(Error::Setting {
                setting: "shard",
                value: format!("({k}, {n})"),
                requirement: "give shard k of n with 0 <= k < n".to_owned(),
            });
        }
        Ok(Shard { k, n })
    }

    /// Whether candidate `index` is this shard's.
    pub fn holds(self, index: usize) -> bool {
        index % self.n == self.k
    }
}

impl std::str::FromStr for Shard {
    type Err = Error;
    fn from_str(text: &str) -> Result<Shard, Error> {
        let refuse = |requirement: &str| Error::Setting {
            setting: "shard",
            value: text.to_owned(),
            requirement: requirement.to_owned(),
        };
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| refuse("write it K/N, as 0/4"))?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| refuse("K is not a number"))?,
            n.trim().parse().map_err(|_| refuse("N is not a number"))?,
        );
        Shard::new(k, n).map_err(|_| refuse("K must be 0 to N - 1, and N >= 1"))
    }
}

/// `sweep.json`: what a sweep's directory holds, so that a resume or a merge can check it
/// is continuing the same sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub scenario: PathBuf,
    /// A fingerprint of the scenario file's text (FNV-1a, 64 bits).
    pub fingerprint: String,
    pub candidates: usize,
    pub shard: Shard,
    /// Set on a merge given `--allow-partial` that lacks shards or rows: what it holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial: Option<Partial>,
}

/// What a partial merge holds: the shards of `of` it was given, and the rows they had.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Partial {
    /// N, the number of shards the sweep was cut into.
    pub of: usize,
    /// The shard indices K the merge was given, ascending.
    pub shards: Vec<usize>,
    /// The rows it holds, of `candidates`.
    pub rows: usize,
}

impl Partial {
    /// One line for the table: which shards are there and how many rows are missing.
    pub fn describe(&self, candidates: usize) -> String {
        let held: Vec<String> = self.shards.iter().map(usize::to_string).collect();
        format!(
            "partial: shards {} of {} ({} of {candidates} candidates)",
            held.join(", "),
            self.of,
            self.rows
        )
    }
}

/// FNV-1a over bytes: stable across platforms and Rust versions, unlike `DefaultHasher`.
fn fingerprint(text: &str) -> String {
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{hash:016x}")
}

/// The settings of one sweep on disk.
pub struct SweepOptions<'a> {
    pub out: PathBuf,
    pub shard: Shard,
    pub resume: bool,
    /// How the candidates are worked through.
    pub work: Work<'a>,
}

/// Runs a sweep: every candidate of this shard not already in `out/results.jsonl` (with
/// `resume`), in parallel, then writes the finished outputs. Returns every row, by index.
pub fn sweep(
    scenario: &impl Sweepable,
    explore: &Explore,
    options: &SweepOptions<'_>,
) -> Result<Vec<Row>, Error> {
    options.work.check()?;
    let candidates = explore.candidates();
    let manifest = Manifest {
        scenario: std::fs::canonicalize(scenario.path())
            .unwrap_or_else(|_| scenario.path().to_owned()),
        fingerprint: fingerprint(scenario.text()),
        candidates: candidates.len(),
        shard: options.shard,
        partial: None,
    };
    let mut done = rows_to_resume(options, &manifest)?;
    let todo: Vec<usize> = (0..candidates.len())
        .filter(|i| options.shard.holds(*i) && !done.contains_key(i))
        .collect();
    // Rows go to disk as they complete: the jsonl is rewritten whole, sorted, at the end.
    let path = options.out.join("results.jsonl");
    let jsonl = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(Error::io("open", &path))?;
    let sink = Mutex::new(jsonl);
    let best = done
        .values()
        .filter(|r| r.feasible)
        .filter_map(|r| r.objective)
        .reduce(f64::min);
    let new_rows = evaluate(
        scenario,
        explore,
        &candidates,
        &todo,
        &options.work,
        best,
        &|row| {
            let line = row_line(row)?;
            let mut jsonl = sink
                .lock()
                .map_err(|_| Error::Internal("a worker panicked".to_owned()))?;
            writeln!(jsonl, "{line}")
                .and_then(|()| jsonl.flush())
                .map_err(Error::io("write", &path))
        },
    )?;
    for row in new_rows {
        done.insert(row.index, row);
    }
    let rows: Vec<Row> = done.into_values().collect();
    finish(scenario, explore, &options.out, &rows)?;
    Ok(rows)
}

/// The output directory made ready for the sweep `manifest` describes: the rows it already
/// holds when resuming the same sweep, none for a new one; a directory that holds another
/// sweep is refused.
fn rows_to_resume(
    options: &SweepOptions<'_>,
    manifest: &Manifest,
) -> Result<BTreeMap<usize, Row>, Error> {
    std::fs::create_dir_all(&options.out).map_err(Error::io("create", &options.out))?;
    let manifest_path = options.out.join("sweep.json");
    let results = options.out.join("results.jsonl");
    let mut done = BTreeMap::new();
    if options.resume && manifest_path.exists() {
        let previous: Manifest = read_json(&manifest_path)?;
        if previous.fingerprint != manifest.fingerprint || previous.shard != manifest.shard {
            return Err(Error::OtherSweep {
                out: options.out.clone(),
                resuming: true,
            });
        }
        done = read_rows(&results)?;
    } else if results.exists() && !options.resume {
        return Err(Error::OtherSweep {
            out: options.out.clone(),
            resuming: false,
        });
    }
    write_json(&manifest_path, manifest)?;
    Ok(done)
}

/// How the candidates of a sweep are worked through.
#[derive(Clone, Copy)]
pub struct Work<'a> {
    /// The most worker threads; `None` for one per core.
    pub jobs: Option<usize>,
    /// Told of each candidate done, and of the best feasible objective so far.
    pub progress: &'a dyn Progress,
    /// Set by another thread (the Python package's Ctrl-C) to stop between candidates.
    pub cancel: Option<&'a AtomicBool>,
}

impl Work<'_> {
    /// One worker per core, no progress shown, nothing to stop it.
    pub fn quiet() -> Work<'static> {
        Work {
            jobs: None,
            progress: &Silent,
            cancel: None,
        }
    }

    /// Whether `jobs` is at least one.
    pub fn check(&self) -> Result<(), Error> {
        match self.jobs {
            Some(0) => Err(Error::Setting {
                setting: "jobs",
                value: "0".to_owned(),
                requirement: "give at least one worker".to_owned(),
            }),
            _ => Ok(()),
        }
    }

    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Evaluates the candidates `todo` (indices into `candidates`) in parallel, handing each row
/// to `on_row` as it completes; returns the rows in the order of `todo`. `best` is the best
/// feasible objective of rows already done, for the progress's note. With `cancel` set, no
/// further candidate starts and the result is [`Error::Interrupted`], the rows handed to
/// `on_row` so far kept by it.
pub fn evaluate(
    scenario: &impl Sweepable,
    explore: &Explore,
    candidates: &[Vec<f64>],
    todo: &[usize],
    work: &Work<'_>,
    best: Option<f64>,
    on_row: &(dyn Fn(&Row) -> Result<(), Error> + Sync),
) -> Result<Vec<Row>, Error> {
    work.check()?;
    let best = Mutex::new(best);
    let progress = work.progress;
    progress.start(Task::Exploring, todo.len() as u64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(work.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("cannot start the worker threads: {e}")))?;
    let rows: Result<Vec<Row>, Error> = pool.install(|| {
        todo.par_iter()
            .map(|&index| {
                if work.cancelled() {
                    return Err(Error::Interrupted);
                }
                let row = explore.evaluate(scenario, index, &candidates[index]);
                on_row(&row)?;
                let mut best = best
                    .lock()
                    .map_err(|_| Error::Internal("a worker panicked".to_owned()))?;
                if row.feasible
                    && let Some(objective) = row.objective
                {
                    *best = Some(best.map_or(objective, |b| b.min(objective)));
                }
                if let Some(best) = *best {
                    progress.note(&format!("best {best:.6e}"));
                }
                progress.advance(1);
                Ok(row)
            })
            .collect()
    });
    progress.finish();
    rows
}

/// The rows of one shard of a sweep, computed in memory: what [`sweep`] writes to
/// `results.jsonl`, without a file (the Python package's `explore` without `out`).
pub fn sweep_rows(
    scenario: &impl Sweepable,
    explore: &Explore,
    shard: Shard,
    work: &Work<'_>,
) -> Result<Vec<Row>, Error> {
    let candidates = explore.candidates();
    let todo: Vec<usize> = (0..candidates.len()).filter(|&i| shard.holds(i)).collect();
    evaluate(scenario, explore, &candidates, &todo, work, None, &|_| {
        Ok(())
    })
}

/// The rows of a `results.jsonl`, by index; a last line cut short by a kill is dropped.
pub fn read_rows(path: &Path) -> Result<BTreeMap<usize, Row>, Error> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(Error::io("read", path)(e)),
    };
    let mut rows = BTreeMap::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str::<Row>(line) {
            Ok(row) => {
                rows.insert(row.index, row);
            }
            // Only the last line can be partial: a killed writer stops mid-line.
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {}
            Err(e) => {
                return Err(Error::Corrupt {
                    path: path.to_owned(),
                    line: Some(i + 1),
                    message: format!("not a row: {e}"),
                });
            }
        }
    }
    Ok(rows)
}

/// A row as the one line of JSON `results.jsonl` holds.
fn row_line(row: &Row) -> Result<String, Error> {
    serde_json::to_string(row).map_err(|e| Error::Internal(format!("a row as JSON: {e}")))
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, Error> {
    let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
    serde_json::from_str(&text).map_err(|e| Error::Corrupt {
        path: path.to_owned(),
        line: None,
        message: e.to_string(),
    })
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Internal(format!("{} as JSON: {e}", path.display())))?;
    write_whole(path, text + "\n")
}

/// The outputs of a finished sweep (or merge): `results.jsonl` and `results.csv` sorted by
/// index, `best.toml`, and the ten best feasible candidates on stdout's table.
pub fn finish(
    scenario: &impl Sweepable,
    explore: &Explore,
    out: &Path,
    rows: &[Row],
) -> Result<(), Error> {
    let mut jsonl = String::new();
    for row in rows {
        jsonl.push_str(&row_line(row)?);
        jsonl.push('\n');
    }
    write_whole(&out.join("results.jsonl"), &jsonl)?;
    write_whole(&out.join("results.csv"), csv(explore, rows))?;
    pareto(scenario, explore, &out.join("pareto.svg"), rows)?;
    if let Some(best) = best(rows) {
        let text = best_scenario(scenario, explore, best)?;
        write_whole(&out.join("best.toml"), &text)?;
        // The best candidate's runs, on the nominal plant, as `simulate` draws them.
        let values: Vec<f64> = explore.knobs.iter().map(|k| best.knobs[&k.name]).collect();
        let candidate = explore.apply(scenario, &values)?;
        let title = format!(
            "{}: the best candidate (index {})",
            scenario.stem(),
            best.index
        );
        candidate.draw_runs(&out.join("best.svg"), &title)?;
    }
    Ok(())
}

/// `pareto.svg`: the objective against peak |u_c| (and, for the barrier law, against the
/// smallest output margin), feasible candidates filled, infeasible ones as rings, and the
/// feasible Pareto front (lower objective and lower peak, or larger margin) as a line.
fn pareto(
    scenario: &impl Sweepable,
    explore: &Explore,
    path: &Path,
    rows: &[Row],
) -> Result<(), Error> {
    let objective = explore.objective_name();
    let points = |metric: &dyn Fn(&crate::metrics::Metrics) -> Option<f64>, feasible: bool| {
        rows.iter()
            .filter(|r| r.feasible == feasible)
            .filter_map(|r| Some((r.objective?, metric(r.metrics.as_ref()?)?)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect::<Vec<_>>()
    };
    // Non-dominated points, minimising x and minimising (or maximising) y.
    let front = |points: &[(f64, f64)], maximise: bool| {
        let mut sorted = points.to_vec();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut front: Vec<(f64, f64)> = Vec::new();
        for p in sorted {
            let better = front
                .last()
                .is_none_or(|last| if maximise { p.1 > last.1 } else { p.1 < last.1 });
            if better {
                front.push(p);
            }
        }
        front
    };
    let peak = |m: &crate::metrics::Metrics| Some(m.peak_uc);
    let margin = |m: &crate::metrics::Metrics| m.min_output_margin;
    let (peak_feasible, peak_infeasible) = (points(&peak, true), points(&peak, false));
    let peak_front = front(&peak_feasible, false);
    let (margin_feasible, margin_infeasible) = (points(&margin, true), points(&margin, false));
    let margin_front = front(&margin_feasible, true);
    let mut panels = vec![ScatterPanel {
        x_label: &objective,
        y_label: "peak |u_c|",
        feasible: &peak_feasible,
        infeasible: &peak_infeasible,
        front: &peak_front,
    }];
    if scenario.has_output_bounds() {
        panels.push(ScatterPanel {
            x_label: &objective,
            y_label: "smallest output margin",
            feasible: &margin_feasible,
            infeasible: &margin_infeasible,
            front: &margin_front,
        });
    }
    let title = format!("{}: {} candidates", scenario.stem(), rows.len());
    Ok(scatter(path, &title, &panels)?)
}

/// The feasible rows with a finite objective, best first: the smallest objective, the
/// lowest index among equals.
fn ranked(rows: &[Row]) -> Vec<&Row> {
    let mut feasible: Vec<&Row> = rows
        .iter()
        .filter(|r| r.feasible && r.objective.is_some_and(f64::is_finite))
        .collect();
    feasible.sort_by(|a, b| {
        a.objective
            .partial_cmp(&b.objective)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.index.cmp(&b.index))
    });
    feasible
}

/// The best feasible row.
pub fn best(rows: &[Row]) -> Option<&Row> {
    ranked(rows).first().copied()
}

/// `results.csv`: a row per candidate, its knobs, objective and worst-case metrics, for a
/// block plant each output's and each input's own (`iae.q1`, `peak_uc.tau2`, …), and the
/// reason last.
fn csv(explore: &Explore, rows: &[Row]) -> String {
    let channels = Channels::of(rows);
    let mut header = vec!["index".to_owned()];
    header.extend(explore.knobs.iter().map(|k| k.name.clone()));
    header.extend(
        [
            "objective",
            "feasible",
            "iae",
            "ise",
            "err_final",
            "peak_uc",
            "settling_time",
            "u_within_bounds",
            "min_output_margin",
            "clamps",
        ]
        .map(String::from),
    );
    header.extend(channels.header());
    header.push("reason".to_owned());
    let mut out = header.join(",") + "\n";
    for row in rows {
        let mut cells = vec![row.index.to_string()];
        cells.extend(
            explore
                .knobs
                .iter()
                .map(|k| cell(row.knobs.get(&k.name).copied())),
        );
        cells.push(cell(row.objective));
        cells.push(row.feasible.to_string());
        let m = row.metrics.as_ref();
        for value in [
            m.map(|m| m.iae),
            m.map(|m| m.ise),
            m.map(|m| m.err_final),
            m.map(|m| m.peak_uc),
            m.map(|m| m.settling_time),
        ] {
            cells.push(cell(value));
        }
        cells.push(m.map_or(String::new(), |m| m.u_within_bounds.to_string()));
        cells.push(cell(m.and_then(|m| m.min_output_margin)));
        cells.push(
            m.and_then(|m| m.clamps)
                .map_or(String::new(), |c| c.to_string()),
        );
        cells.extend(channels.cells(m));
        // The reason is free text: quoted, with quotes doubled.
        cells.push(
            row.reason
                .as_ref()
                .map_or(String::new(), |r| format!("\"{}\"", r.replace('"', "\"\""))),
        );
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// A CSV cell of a number, empty where there is none.
fn cell(value: Option<f64>) -> String {
    value.map_or(String::new(), |v| v.to_string())
}

/// A block sweep's channels, by name, as its rows' metrics have them (none for one input).
struct Channels {
    outputs: Vec<String>,
    inputs: Vec<String>,
}

impl Channels {
    fn of(rows: &[Row]) -> Channels {
        let names = |m: &crate::metrics::Metrics| {
            let outputs = m.outputs.as_ref().map(|o| o.keys().cloned().collect());
            let inputs = m.inputs.as_ref().map(|i| i.keys().cloned().collect());
            (outputs.unwrap_or_default(), inputs.unwrap_or_default())
        };
        let (outputs, inputs) = (rows.iter())
            .find_map(|r| r.metrics.as_ref().filter(|m| m.outputs.is_some()))
            .map_or((Vec::new(), Vec::new()), names);
        Channels { outputs, inputs }
    }

    fn header(&self) -> Vec<String> {
        let outputs = self.outputs.iter().flat_map(|name| {
            [
                "iae",
                "ise",
                "err_final",
                "settling_time",
                "min_output_margin",
            ]
            .map(|figure| format!("{figure}.{name}"))
        });
        let inputs = self.inputs.iter().flat_map(|name| {
            ["peak_uc", "u_within_bounds", "clamps"].map(|figure| format!("{figure}.{name}"))
        });
        outputs.chain(inputs).collect()
    }

    fn cells(&self, metrics: Option<&crate::metrics::Metrics>) -> Vec<String> {
        let mut cells = Vec::new();
        for name in &self.outputs {
            let o = metrics.and_then(|m| m.outputs.as_ref()?.get(name));
            cells.extend([
                cell(o.map(|o| o.iae)),
                cell(o.map(|o| o.ise)),
                cell(o.map(|o| o.err_final)),
                cell(o.map(|o| o.settling_time)),
                cell(o.and_then(|o| o.min_output_margin)),
            ]);
        }
        for name in &self.inputs {
            let i = metrics.and_then(|m| m.inputs.as_ref()?.get(name));
            cells.extend([
                cell(i.map(|i| i.peak_uc)),
                i.map_or(String::new(), |i| i.u_within_bounds.to_string()),
                i.and_then(|i| i.clamps)
                    .map_or(String::new(), |c| c.to_string()),
            ]);
        }
        cells
    }
}

/// The scenario file with a row's knob values in place and no `[explore]` table: a complete
/// scenario that `backstep simulate` runs, its spec path made absolute.
pub fn best_scenario(
    scenario: &impl Sweepable,
    explore: &Explore,
    row: &Row,
) -> Result<String, Error> {
    // The text validated as a scenario, so it parses as TOML.
    let mut doc: toml::Table = toml::from_str(scenario.text())
        .map_err(|e| Error::Internal(format!("{}: {e}", scenario.path().display())))?;
    doc.remove("explore");
    let spec = std::fs::canonicalize(scenario.spec_path())
        .unwrap_or_else(|_| scenario.spec_path().to_owned());
    doc.insert(
        "spec".into(),
        toml::Value::String(spec.display().to_string()),
    );
    let values: Vec<f64> = explore.knobs.iter().map(|k| row.knobs[&k.name]).collect();
    let applied = explore.apply(scenario, &values)?;
    for varied in &explore.knobs {
        let (keys, value) = applied.knob_entry(varied.knob);
        insert(&mut doc, &keys, value)?;
    }
    let body =
        toml::to_string(&doc).map_err(|e| Error::Internal(format!("best.toml as TOML: {e}")))?;
    Ok(format!(
        "# The best feasible candidate (index {}) of the sweep of {}.toml: a complete scenario\n# for `backstep simulate`.\n{body}",
        row.index,
        scenario.stem()
    ))
}

/// Puts `value` at `keys` (from the top) of a scenario document, making the tables on the
/// way; a table merges into the one there key by key, so `[actuator.tau1] p1` keeps the
/// input's other keys.
fn insert(doc: &mut toml::Table, keys: &[String], value: toml::Value) -> Result<(), Error> {
    let Some((last, path)) = keys.split_last() else {
        return Err(Error::Internal(
            "a knob with no place in the file".to_owned(),
        ));
    };
    let mut table = doc;
    for key in path {
        let entry = table
            .entry(key.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        // The scenario validated, and its known keys hold tables.
        table = entry
            .as_table_mut()
            .ok_or_else(|| Error::Internal(format!("`{key}` is not a table")))?;
    }
    match (table.get_mut(last), value) {
        (Some(toml::Value::Table(there)), toml::Value::Table(new)) => {
            for (key, value) in new {
                insert(there, &[key], value)?;
            }
        }
        (_, value) => {
            table.insert(last.clone(), value);
        }
    }
    Ok(())
}

/// The ten best feasible candidates, as a table.
pub fn sweep_table(explore: &Explore, rows: &[Row]) -> String {
    let feasible = ranked(rows);
    let mut out = format!("{:>7} {:>13}", "index", "objective");
    for knob in &explore.knobs {
        out.push_str(&format!(" {:>12}", knob.name));
    }
    out.push('\n');
    for row in feasible.iter().take(10) {
        out.push_str(&format!(
            "{:>7} {:>13.6e}",
            row.index,
            row.objective.unwrap_or(f64::NAN)
        ));
        for knob in &explore.knobs {
            out.push_str(&format!(" {:>12.6}", row.knobs[&knob.name]));
        }
        out.push('\n');
    }
    let infeasible = rows.len() - feasible.len();
    out.push_str(&format!(
        "\n{} candidates, {} feasible, {infeasible} infeasible\n",
        rows.len(),
        feasible.len()
    ));
    out
}

/// The settings of a merge.
pub struct MergeOptions {
    /// Where to write the merged sweep; `None` writes nothing (the Python package's
    /// `merge` without `out`).
    pub out: Option<PathBuf>,
    /// Merge what is there when shards or rows are missing, recording it in `sweep.json`.
    pub allow_partial: bool,
}

/// A merged sweep: its scenario, table and rows, and what it lacks when it is partial.
pub struct Merged {
    pub scenario: AnyScenario,
    pub explore: Explore,
    pub rows: Vec<Row>,
    /// How many candidates the whole sweep has.
    pub candidates: usize,
    pub partial: Option<Partial>,
}

/// How many of `candidates` shard `k` of `n` runs: the indices `k`, `k + n`, ….
fn shard_size(candidates: usize, Shard { k, n }: Shard) -> usize {
    if k >= candidates {
        0
    } else {
        (candidates - k).div_ceil(n)
    }
}

/// Joins shard directories into what one unsharded sweep writes. Every shard of the sweep
/// must be there, each with all its rows, unless `allow_partial`: a missing shard or a
/// shard cut short is refused, naming it and the candidates it lacks, before anything is
/// written. A shard given twice counts once.
pub fn merge(dirs: &[PathBuf], options: &MergeOptions) -> Result<Merged, Error> {
    let mut manifests = Vec::new();
    for dir in dirs {
        let manifest: Manifest = read_json(&dir.join("sweep.json"))?;
        manifests.push((dir, manifest));
    }
    let Some((first_dir, first)) = manifests.first() else {
        return Err(MergeError::NoDirectories.into());
    };
    let (first_dir, first) = ((*first_dir).clone(), first.clone());
    for (dir, m) in &manifests {
        if m.fingerprint != first.fingerprint || m.candidates != first.candidates {
            return Err(MergeError::OtherScenario {
                dir: (*dir).clone(),
                first: first_dir.clone(),
            }
            .into());
        }
        if m.shard.n != first.shard.n {
            return Err(MergeError::OtherSplit {
                dir: (*dir).clone(),
                shard: (m.shard.k, m.shard.n),
                first: first_dir.clone(),
                first_shard: (first.shard.k, first.shard.n),
            }
            .into());
        }
    }
    let scenario = AnyScenario::load(&first.scenario)?;
    if fingerprint(scenario.text()) != first.fingerprint {
        return Err(MergeError::ScenarioChanged {
            scenario: first.scenario.clone(),
        }
        .into());
    }
    let explore = Explore::from_scenario(&scenario)?;
    let mut rows = BTreeMap::new();
    let mut held = std::collections::BTreeSet::new();
    for (dir, manifest) in &manifests {
        held.insert(manifest.shard.k);
        for (index, row) in read_rows(&dir.join("results.jsonl"))? {
            if let Some(previous) = rows.insert(index, row.clone())
                && previous != row
            {
                return Err(MergeError::RowsDiffer { index }.into());
            }
        }
    }
    let partial = missing_work(&first, &held, &rows, options.allow_partial)?;
    let rows: Vec<Row> = rows.into_values().collect();
    let candidates = first.candidates;
    if let Some(out) = &options.out {
        std::fs::create_dir_all(out).map_err(Error::io("create", out))?;
        write_json(
            &out.join("sweep.json"),
            &Manifest {
                shard: Shard { k: 0, n: 1 },
                partial: partial.clone(),
                ..first
            },
        )?;
        finish(&scenario, &explore, out, &rows)?;
    }
    Ok(Merged {
        scenario,
        explore,
        rows,
        candidates,
        partial,
    })
}

/// What a merge of the shards `held` (of the sweep `manifest` describes), holding `rows`,
/// lacks: an error naming the missing shards and the shards cut short, unless
/// `allow_partial`, when it is what `sweep.json` records. `None` when nothing is missing.
fn missing_work(
    manifest: &Manifest,
    held: &std::collections::BTreeSet<usize>,
    rows: &BTreeMap<usize, Row>,
    allow_partial: bool,
) -> Result<Option<Partial>, MergeError> {
    let n = manifest.shard.n;
    let candidates = manifest.candidates;
    let mut problems = Vec::new();
    for k in 0..n {
        let size = shard_size(candidates, Shard { k, n });
        if !held.contains(&k) {
            problems.push(format!("shard {k}/{n} is missing ({size} candidates)"));
            continue;
        }
        let have = rows.keys().filter(|&&i| i % n == k).count();
        if have < size {
            problems.push(format!(
                "shard {k}/{n} holds {have} of its {size} candidates (finish it with --resume)"
            ));
        }
    }
    if problems.is_empty() {
        return Ok(None);
    }
    if !allow_partial {
        return Err(MergeError::Incomplete {
            problems,
            rows: rows.len(),
            candidates,
        });
    }
    Ok(Some(Partial {
        of: n,
        shards: held.iter().copied().collect(),
        rows: rows.len(),
    }))
}

#[cfg(test)]
mod tests {
    use crate::explore::{Explore, Row};
    use crate::scenario::{AnyScenario, BlockScenario, Purpose};
    use crate::sweepable::Sweepable;
    use std::path::Path;

    /// The shipped barrier arm, its spec path made absolute, with a sweep of `vary`.
    fn arm_barrier(vary: &str) -> BlockScenario {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let text = std::fs::read_to_string(root.join("scenarios/arm_barrier.toml"))
            .expect("the shipped scenario")
            .replace(
                "\"../specs/",
                &format!("\"{}/", root.join("specs").display()),
            )
            + &format!(
                "\n[explore]\nsampling = \"random\"\ncount = 2\nobjective = \"iae\"\n\n[explore.vary]\n{vary}\n"
            );
        let path = root.join("scenarios/arm_barrier_sweep.toml");
        match AnyScenario::from_toml_for(&text, &path, Purpose::Run) {
            Ok(AnyScenario::Block(block)) => block,
            Ok(AnyScenario::Single(_)) => panic!("the arm is a block plant"),
            Err(error) => panic!("{error}"),
        }
    }

    const EVERY_KIND: &str = r#"k1 = { min = 1.0, max = 2.0 }
"k2.q2" = { min = 1.0, max = 2.0 }
"k3.tau1" = { min = 1.0, max = 2.0 }
p2 = { min = 0.01, max = 0.02 }
"p1.tau2" = { min = 50.0, max = 60.0 }
"xi.tau1" = { min = 100.0, max = 200.0 }
"delta.q1" = { min = 0.5, max = 2.0 }
ts = { min = 0.001, max = 0.002 }
"params.b" = { min = 0.1, max = 0.2 }"#;

    /// A shared knob sets every channel and a channel's own sets only its own, each
    /// revalidated; a value outside its domain is refused naming its key.
    #[test]
    fn block_knobs_set_every_channel_or_one() {
        let arm = arm_barrier("k1 = { min = 1.0, max = 2.0 }");
        let names = arm.knob_names();
        for name in [
            "k1, k1.q1, k1.q2",
            "k3.tau1",
            "p1.tau2",
            "xi.tau1",
            "delta.q1",
            "ts",
        ] {
            assert!(names.contains(name), "{name}: {names}");
        }
        assert!(!names.contains("delta.q2"), "q2 is unbounded: {names}");
        let knob = |name: &str| arm.knob_named(name).expect(name);
        let both = arm
            .with_knobs([(knob("k2"), 7.0), (knob("k2.q1"), 5.0), (knob("p1"), 80.0)])
            .expect("valid values");
        assert_eq!(
            &both.gains()[2..4],
            &[5.0, 7.0],
            "level 2: q1 own, q2 shared"
        );
        assert!(both.actuators().iter().all(|a| a.p1 == 80.0));
        assert!(
            both.knob_value(knob("k2")).is_nan(),
            "channels that differ have no shared value"
        );
        let refused = arm
            .with_knobs([(knob("xi.tau2"), -1.0)])
            .expect_err("a negative xi");
        assert!(refused.to_string().contains("`run.xi[1]`"), "{refused}");
        let refused = arm.with_knobs([(knob("delta"), 0.0)]).expect_err("delta 0");
        assert!(
            refused.to_string().contains("`bounds.delta[0]`"),
            "{refused}"
        );
    }

    /// `best.toml` of a block sweep, read back as a scenario, has every knob's value the row
    /// gave, of every kind of knob.
    #[test]
    fn a_block_sweeps_best_toml_reads_back_with_the_rows_values() {
        let arm = arm_barrier(EVERY_KIND);
        let explore = Explore::from_scenario(&arm).expect("the [explore] table");
        let values = explore.candidates().remove(0);
        let row = Row {
            index: 0,
            knobs: (explore.knobs.iter().map(|k| k.name.clone()))
                .zip(values.iter().copied())
                .collect(),
            objective: Some(1.0),
            feasible: true,
            reason: None,
            metrics: None,
        };
        let text = super::best_scenario(&arm, &explore, &row).expect("best.toml");
        let back = match AnyScenario::from_toml_for(&text, arm.path(), Purpose::Run) {
            Ok(AnyScenario::Block(block)) => block,
            other => panic!(
                "best.toml reads back as a block scenario: {:?}",
                other.err()
            ),
        };
        for (varied, value) in explore.knobs.iter().zip(&values) {
            assert_eq!(back.knob_value(varied.knob), *value, "{}", varied.name);
        }
        let shared_p2 = back.knob_named("p2").expect("p2");
        assert!(
            back.actuators()
                .iter()
                .all(|a| a.p2 == back.knob_value(shared_p2))
        );
        assert_eq!(
            back.actuators()[1].u_max,
            8.0,
            "the input's other keys kept"
        );
    }
}
