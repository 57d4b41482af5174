//! Design exploration: the `[explore]` table of a scenario, its candidates (grid, seeded
//! random, Latin hypercube), their evaluation in parallel with worst-case metrics over the
//! initial states and the robust cases, and the rows a sweep writes.

use crate::certify::CertifyTable;
use crate::metrics::Metrics;
use crate::scenario::tables::table;
use crate::scenario::{Knob, Problems, ScenarioError};
use crate::sweepable::Sweepable;
use backstep_certify::Status;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use toml::Spanned;

/// The most candidates one sweep may have.
pub const MAX_CANDIDATES: usize = 1_000_000;
/// The most robust cases (the product of the `[explore.robust]` lists) per candidate.
pub const MAX_ROBUST_CASES: usize = 1000;

/// How candidates are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Draw {
    /// Every combination of each knob's `steps` points or `values`.
    Grid,
    /// `count` candidates, each knob uniform (in its scale) over its range, seeded.
    Random,
    /// `count` candidates on a Latin hypercube: each knob's range cut into `count` strata,
    /// each stratum used once, seeded.
    Lhs,
}

/// What a sweep minimises: a worst case over the runs of a candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The integral of |y - y_d|.
    Iae,
    /// The integral of (y - y_d)^2.
    Ise,
    /// |y - y_d| at t_end.
    ErrFinal,
    /// The largest |u_c| applied.
    PeakUc,
    /// The time after which |y - y_d| stays within `settling_band`.
    SettlingTime,
}

/// A knob's range.
#[derive(Clone, Debug, PartialEq)]
pub enum Range {
    /// [min, max], linear or logarithmic, with `steps` points on a grid.
    Interval {
        min: f64,
        max: f64,
        log: bool,
        steps: Option<usize>,
    },
    /// A list of values.
    Values(Vec<f64>),
}

/// A knob of the sweep with its range, by the name it has in `[explore.vary]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Varied {
    pub name: String,
    pub knob: Knob,
    pub range: Range,
}

/// The constraints a feasible candidate meets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    pub u_within_bounds: Option<bool>,
    pub min_output_margin: Option<f64>,
    pub max_clamps: Option<u64>,
    /// A candidate is feasible only if its law certifies over the `[certify]` box
    /// (`backstep certify`).
    pub certified: Option<bool>,
    /// A candidate is feasible only if every initial state of the scenario is inside its
    /// certified invariant set (`backstep certify`'s `invariant`).
    pub inside_invariant: Option<bool>,
}

/// The certifications of a sweep's designs, by the knob values they depend on (all but the
/// sample period, which the law does not read): candidates that differ only in `ts` share
/// one. Shared by the clones of an `Explore` (tuning clones it), and never part of its
/// equality.
#[derive(Clone, Debug, Default)]
pub struct CertifiedCache(std::sync::Arc<std::sync::Mutex<Certifications>>);

/// Each design's certification (the reason it failed, or none), by its knobs' bits.
type Certifications = BTreeMap<Vec<u64>, Result<(), String>>;

impl PartialEq for CertifiedCache {
    fn eq(&self, _: &CertifiedCache) -> bool {
        true
    }
}

/// The `[certify]` table the constraints `certified` and `inside_invariant` need, its
/// problems reported under the constraint that asked for it.
fn certify_table(
    constraints: &Constraints,
    scenario: &impl Sweepable,
    at: usize,
    problems: &mut Problems<'_>,
) -> Option<CertifyTable> {
    let key = match (constraints.certified, constraints.inside_invariant) {
        (_, Some(true)) => "explore.constraints.inside_invariant",
        (Some(true), _) => "explore.constraints.certified",
        _ => return None,
    };
    match scenario.certify_table() {
        Ok(certify) => Some(certify),
        Err(error) => {
            for message in error.messages {
                problems.report(key, Some(at), message);
            }
            None
        }
    }
}

/// What an `[explore]` table is read for: a sweep draws candidates, so it needs `sampling`
/// (and a `count` for random and Latin-hypercube draws); tuning searches the knobs' ranges
/// from the file's own values and uses neither.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Sweep,
    Tune,
}

/// A validated `[explore]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct Explore {
    /// How candidates are drawn: always there for a sweep; `None` only for a table read for
    /// tuning that gives none, which draws no candidates.
    pub sampling: Option<Draw>,
    pub count: usize,
    pub seed: u64,
    pub objective: Objective,
    /// A block plant's channel whose figure the objective is (`iae.q2`: the output `q2`'s
    /// IAE); `None`: the worst over the channels.
    pub objective_channel: Option<String>,
    pub settling_band: f64,
    pub knobs: Vec<Varied>,
    pub constraints: Constraints,
    /// Each robust parameter (by index) with its values; every candidate runs against each
    /// combination.
    pub robust: Vec<(String, usize, Vec<f64>)>,
    /// The operating box, for the `certified` constraint.
    pub certify: Option<CertifyTable>,
    pub certified_cache: CertifiedCache,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExplore {
    sampling: Option<Draw>,
    count: Option<Spanned<i64>>,
    seed: Option<u64>,
    objective: Spanned<String>,
    settling_band: Option<Spanned<f64>>,
    vary: Spanned<BTreeMap<String, Spanned<RawKnob>>>,
    #[serde(default)]
    constraints: Constraints,
    #[serde(default)]
    robust: BTreeMap<String, Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKnob {
    min: Option<f64>,
    max: Option<f64>,
    scale: Option<Scale>,
    steps: Option<i64>,
    values: Option<Vec<f64>>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Scale {
    Linear,
    Log,
}

impl Explore {
    /// Reads and validates a scenario's `[explore]` table for a sweep; every problem names
    /// its key.
    pub fn from_scenario(scenario: &impl Sweepable) -> Result<Explore, ScenarioError> {
        Explore::read(scenario, Purpose::Sweep)
    }

    /// Reads and validates a scenario's `[explore]` table for tuning, which needs no
    /// `sampling` and no `count`.
    pub fn for_tuning(scenario: &impl Sweepable) -> Result<Explore, ScenarioError> {
        Explore::read(scenario, Purpose::Tune)
    }

    /// Reads and validates a scenario's `[explore]` table for `purpose`, every problem
    /// reported with its key and line: the table's phases, each a function below.
    pub fn read(scenario: &impl Sweepable, purpose: Purpose) -> Result<Explore, ScenarioError> {
        let (raw, at) = raw_table(scenario)?;
        let mut problems = Problems::new(
            &scenario.path().display().to_string(),
            Some(scenario.text()),
        );
        let count = count(&raw, purpose, at, &mut problems);
        let settling_band = settling_band(&raw, &mut problems);
        let (objective, objective_channel) = objective(&raw.objective, scenario, &mut problems);
        let knobs = knobs(&raw, scenario, &mut problems);
        let robust = robust(&raw, scenario, at, &mut problems);
        if let Some(margin) = raw.constraints.min_output_margin
            && !margin.is_finite()
        {
            problems.report(
                "explore.constraints.min_output_margin",
                Some(at),
                format!("{margin} is not a finite number"),
            );
        }
        if raw.sampling == Some(Draw::Grid) {
            grid_within_limit(&knobs, at, &mut problems);
        }
        let certify = certify_table(&raw.constraints, scenario, at, &mut problems);
        problems.finish()?;
        Ok(Explore {
            sampling: raw.sampling,
            count,
            seed: raw.seed.unwrap_or(0),
            objective,
            objective_channel,
            settling_band,
            knobs,
            constraints: raw.constraints,
            robust,
            certify,
            certified_cache: CertifiedCache::default(),
        })
    }

    /// Every candidate's knob values, by index, in the knobs' order. Deterministic given the
    /// seed, and drawn before any runs, so the rows do not depend on how they are run. A
    /// table read for tuning without `sampling` draws none.
    pub fn candidates(&self) -> Vec<Vec<f64>> {
        let Some(sampling) = self.sampling else {
            return Vec::new();
        };
        match sampling {
            Draw::Grid => {
                let axes: Vec<Vec<f64>> = self.knobs.iter().map(|k| grid_axis(&k.range)).collect();
                let total: usize = axes.iter().map(Vec::len).product();
                (0..total)
                    .map(|mut index| {
                        // The first knob varies slowest.
                        let mut values = vec![0.0; axes.len()];
                        for (j, axis) in axes.iter().enumerate().rev() {
                            values[j] = axis[index % axis.len()];
                            index /= axis.len();
                        }
                        values
                    })
                    .collect()
            }
            Draw::Random => {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
                (0..self.count)
                    .map(|_| {
                        self.knobs
                            .iter()
                            .map(|k| at_fraction(&k.range, unit(&mut rng)))
                            .collect()
                    })
                    .collect()
            }
            Draw::Lhs => {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
                let n = self.count;
                let columns: Vec<Vec<f64>> = self
                    .knobs
                    .iter()
                    .map(|k| {
                        let mut strata: Vec<usize> = (0..n).collect();
                        // Fisher–Yates, from the top.
                        for i in (1..n).rev() {
                            let j = (unit(&mut rng) * (i + 1) as f64) as usize;
                            strata.swap(i, j.min(i));
                        }
                        strata
                            .into_iter()
                            .map(|s| at_fraction(&k.range, (s as f64 + unit(&mut rng)) / n as f64))
                            .collect()
                    })
                    .collect();
                (0..n)
                    .map(|i| columns.iter().map(|c| c[i]).collect())
                    .collect()
            }
        }
    }

    /// The simulated plant's parameter values of every robust case of a scenario: the
    /// product of the robust lists, over the scenario's own truth; one case if none.
    pub fn robust_cases(&self, scenario: &impl Sweepable) -> Vec<Vec<f64>> {
        let mut cases = vec![scenario.truth().to_vec()];
        for (_, index, values) in &self.robust {
            cases = cases
                .into_iter()
                .flat_map(|case| {
                    values.iter().map(move |&v| {
                        let mut case = case.clone();
                        case[*index] = v;
                        case
                    })
                })
                .collect();
        }
        cases
    }
}

/// A uniform draw in [0, 1) from 53 random bits.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The point at `fraction` of a range (in its scale), or the value a fraction picks.
pub fn at_fraction(range: &Range, fraction: f64) -> f64 {
    match range {
        Range::Values(values) => {
            values[((fraction * values.len() as f64) as usize).min(values.len() - 1)]
        }
        Range::Interval {
            min,
            max,
            log: false,
            ..
        } => min + fraction * (max - min),
        Range::Interval {
            min,
            max,
            log: true,
            ..
        } => (min.ln() + fraction * (max.ln() - min.ln())).exp(),
    }
}

/// A grid's points on one knob: its values, or `steps` points spanning its range.
fn grid_axis(range: &Range) -> Vec<f64> {
    match range {
        Range::Values(values) => values.clone(),
        Range::Interval {
            min, max, steps, ..
        } => {
            let steps = steps.unwrap_or(1);
            if steps == 1 {
                return vec![*min];
            }
            (0..steps)
                .map(|i| {
                    if i + 1 == steps {
                        *max
                    } else {
                        at_fraction(range, i as f64 / (steps - 1) as f64)
                    }
                })
                .collect()
        }
    }
}

/// One candidate's row of `results.jsonl`. This is a contract: keep the keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub index: usize,
    pub knobs: BTreeMap<String, f64>,
    pub objective: Option<f64>,
    pub feasible: bool,
    pub reason: Option<String>,
    pub metrics: Option<Metrics>,
}

impl Explore {
    /// The scenario with a candidate's knob values in place, validated as the file's own
    /// values are; a value outside its domain is the reason the candidate is infeasible.
    pub fn apply<S: Sweepable>(&self, scenario: &S, values: &[f64]) -> Result<S, ScenarioError> {
        let knobs: Vec<(Knob, f64)> = (self.knobs.iter().map(|k| k.knob))
            .zip(values.iter().copied())
            .collect();
        scenario.with_knobs(&knobs)
    }

    /// Runs a candidate against every robust case and aggregates the worst case.
    pub fn evaluate(&self, scenario: &impl Sweepable, index: usize, values: &[f64]) -> Row {
        let knobs = self
            .knobs
            .iter()
            .zip(values)
            .map(|(k, &v)| (k.name.clone(), v))
            .collect();
        let row = |objective, feasible, reason: Option<String>, metrics| Row {
            index,
            knobs,
            objective,
            feasible,
            reason,
            metrics,
        };
        let candidate = match self.apply(scenario, values) {
            Ok(candidate) => candidate,
            // The reason a candidate is infeasible: its values' messages, on one line.
            Err(error) => return row(None, false, Some(error.messages.join("; ")), None),
        };
        if let Err(reason) = self.certified(&candidate, values) {
            return row(None, false, Some(reason), None);
        }
        let mut worst: Option<Metrics> = None;
        let mut stopped = None;
        for truth in self.robust_cases(&candidate) {
            // A candidate's runs keep no trace: only their summaries, with the settling
            // time at the instants a trace would record.
            let outcomes = match candidate
                .with_truth(&truth)
                .and_then(|case| case.run_outcomes(self.settling_band))
            {
                Ok(outcomes) => outcomes,
                Err(error) => return row(None, false, Some(error.messages.join("; ")), None),
            };
            for outcome in outcomes {
                stopped = stopped.or(outcome.stopped);
                worst = Some(match worst {
                    None => outcome.metrics,
                    Some(w) => w.worse(outcome.metrics),
                });
            }
        }
        let Some(metrics) = worst else {
            return row(None, false, Some("no runs".into()), None);
        };
        let objective = self.objective_of(&metrics);
        let reason = stopped.or_else(|| self.violation(&metrics));
        row(objective, reason.is_none(), reason, Some(metrics))
    }

    /// The objective's value of a candidate's metrics: its figure, worst over the channels or
    /// the one channel's it names.
    fn objective_of(&self, m: &Metrics) -> Option<f64> {
        let Some(channel) = &self.objective_channel else {
            return Some(match self.objective {
                Objective::Iae => m.iae,
                Objective::Ise => m.ise,
                Objective::ErrFinal => m.err_final,
                Objective::PeakUc => m.peak_uc,
                Objective::SettlingTime => m.settling_time,
            });
        };
        if self.objective == Objective::PeakUc {
            return Some(m.inputs.as_ref()?.get(channel)?.peak_uc);
        }
        let o = m.outputs.as_ref()?.get(channel)?;
        Some(match self.objective {
            Objective::Iae => o.iae,
            Objective::Ise => o.ise,
            Objective::ErrFinal => o.err_final,
            Objective::SettlingTime => o.settling_time,
            Objective::PeakUc => m.peak_uc,
        })
    }

    /// The objective as the file names it: `iae`, or a channel's, `iae.q2`.
    pub fn objective_name(&self) -> String {
        let figure = match self.objective {
            Objective::Iae => "iae",
            Objective::Ise => "ise",
            Objective::ErrFinal => "err_final",
            Objective::PeakUc => "peak_uc",
            Objective::SettlingTime => "settling_time",
        };
        match &self.objective_channel {
            None => figure.to_owned(),
            Some(channel) => format!("{figure}.{channel}"),
        }
    }

    /// Whether the candidate's law certifies over the `[certify]` box, when the constraint
    /// asks: the reason it is infeasible otherwise. Cached by the values the law depends on.
    fn certified(&self, candidate: &impl Sweepable, values: &[f64]) -> Result<(), String> {
        let Some(config) = &self.certify else {
            return Ok(());
        };
        let key: Vec<u64> = self
            .knobs
            .iter()
            .zip(values)
            .filter(|(k, _)| k.knob != Knob::Ts)
            .map(|(_, v)| v.to_bits())
            .collect();
        if let Ok(cache) = self.certified_cache.0.lock()
            && let Some(known) = cache.get(&key)
        {
            return known.clone();
        }
        let outcome = candidate
            .certificate(config)
            .and_then(|certificate| self.certificate_meets_constraints(&certificate));
        if let Ok(mut cache) = self.certified_cache.0.lock() {
            cache.insert(key, outcome.clone());
        }
        outcome
    }

    /// Whether a candidate's certificate meets the constraints that ask for one: its law
    /// certified, every start inside its invariant set; the first it breaks, in words.
    fn certificate_meets_constraints(
        &self,
        certificate: &backstep_certify::Certificate,
    ) -> Result<(), String> {
        let c = &self.constraints;
        if c.certified == Some(true) && certificate.status != Status::Certified {
            return Err(format!(
                "not certified over the [certify] box: {}",
                certificate.status
            ));
        }
        if c.inside_invariant == Some(true) {
            let invariant = &certificate.invariant;
            let outside: Vec<&str> = invariant
                .runs
                .iter()
                .filter(|r| !r.inside)
                .map(|r| r.name.as_str())
                .collect();
            if let Some(level) = invariant.level.filter(|_| !outside.is_empty()) {
                return Err(format!(
                    "not inside the invariant set {} < {level:.4e}: {}",
                    invariant.lyapunov,
                    outside.join(", ")
                ));
            }
            if invariant.level.is_none() {
                return Err(format!(
                    "no invariant set: the law is {} over the [certify] box",
                    certificate.status
                ));
            }
        }
        Ok(())
    }

    /// The first constraint the metrics break, in words.
    fn violation(&self, m: &Metrics) -> Option<String> {
        let c = &self.constraints;
        if c.u_within_bounds == Some(true) && !m.u_within_bounds {
            return Some("u left its bounds".into());
        }
        if let (Some(limit), Some(margin)) = (c.min_output_margin, m.min_output_margin)
            && margin < limit
        {
            return Some(format!("output margin {margin:.6} < {limit}"));
        }
        if let (Some(limit), Some(clamps)) = (c.max_clamps, m.clamps)
            && clamps > limit
        {
            return Some(format!("{clamps} clamped samples > {limit}"));
        }
        None
    }
}

/// The `[explore]` table as written, with the byte offset of its header, or why there is
/// none to read.
fn raw_table(scenario: &impl Sweepable) -> Result<(RawExplore, usize), ScenarioError> {
    table(
        scenario.path(),
        scenario.text(),
        "explore",
        "[explore] table",
        "the scenario has no [explore] table; add one (see docs/exploration.md) to sweep its design",
    )
}

/// How many candidates random and Latin-hypercube sampling draw; 0 for a grid, whose size
/// its knobs give, and for a table read for tuning without `sampling`.
fn count(raw: &RawExplore, purpose: Purpose, at: usize, problems: &mut Problems<'_>) -> usize {
    match (raw.sampling, &raw.count) {
        (None, _) => {
            if purpose == Purpose::Sweep {
                problems.report(
                    "explore.sampling",
                    Some(at),
                    "a sweep needs sampling = \"grid\", \"random\" or \"lhs\" to draw its candidates (backstep tune needs none)",
                );
            }
            0
        }
        (Some(Draw::Grid), None) => 0,
        (Some(Draw::Grid), Some(count)) => {
            problems.report_at(
                "explore.count",
                count,
                "a grid takes no count; its size is the product of the knobs' steps",
            );
            0
        }
        (_, None) => {
            problems.report(
                "explore.count",
                Some(at),
                "random and lhs sampling need a count",
            );
            0
        }
        (_, Some(count)) => {
            let value = *count.get_ref();
            if value < 1 || value as u64 > MAX_CANDIDATES as u64 {
                problems.report_at(
                    "explore.count",
                    count,
                    format!("count = {value} must be 1 to {MAX_CANDIDATES}"),
                );
                0
            } else {
                value as usize
            }
        }
    }
}

/// The objective, `figure` or, for a block plant, `figure.channel`: an output's name for
/// the output figures, an input's for `peak_uc`.
fn objective(
    raw: &Spanned<String>,
    scenario: &impl Sweepable,
    problems: &mut Problems<'_>,
) -> (Objective, Option<String>) {
    let text = raw.get_ref();
    let (figure, channel) = match text.split_once('.') {
        Some((figure, channel)) => (figure, Some(channel)),
        None => (text.as_str(), None),
    };
    let mut refuse = |message: String| {
        problems.report_at("explore.objective", raw, message);
        (Objective::Iae, None)
    };
    let objective = match figure {
        "iae" => Objective::Iae,
        "ise" => Objective::Ise,
        "err_final" => Objective::ErrFinal,
        "peak_uc" => Objective::PeakUc,
        "settling_time" => Objective::SettlingTime,
        _ => {
            return refuse(format!(
                "no objective `{text}`; give iae, ise, err_final, peak_uc or settling_time (a block plant's also for one channel: iae.<output>, peak_uc.<input>)"
            ));
        }
    };
    let Some(channel) = channel else {
        return (objective, None);
    };
    let Some((outputs, inputs)) = scenario.channel_names() else {
        return refuse(format!(
            "`{text}`: a single-input plant has one output and one input; give `{figure}`"
        ));
    };
    let (names, what) = match objective {
        Objective::PeakUc => (inputs, "input"),
        _ => (outputs, "output"),
    };
    if !names.iter().any(|n| n == channel) {
        return refuse(format!(
            "`{text}`: `{channel}` is not an {what} of the plant; {figure} is an {what}'s, of {}",
            names.join(", ")
        ));
    }
    (objective, Some(channel.to_owned()))
}

/// The band |y - y_d| settles into, for the settling-time objective.
fn settling_band(raw: &RawExplore, problems: &mut Problems<'_>) -> f64 {
    let Some(band) = &raw.settling_band else {
        return 0.02;
    };
    let value = *band.get_ref();
    if !(value.is_finite() && value > 0.0) {
        problems.report_at(
            "explore.settling_band",
            band,
            format!("{value} must be a finite number > 0"),
        );
    }
    value
}

/// The knobs of `[explore.vary]`, each a knob of the scenario with a valid range.
fn knobs(raw: &RawExplore, scenario: &impl Sweepable, problems: &mut Problems<'_>) -> Vec<Varied> {
    if raw.vary.get_ref().is_empty() {
        problems.report_at(
            "explore.vary",
            &raw.vary,
            format!("no knobs; vary at least one of {}", scenario.knob_names()),
        );
    }
    let mut knobs = Vec::new();
    for (name, knob) in raw.vary.get_ref() {
        let key = format!("explore.vary.{name}");
        let Some(target) = scenario.knob_named(name) else {
            problems.report_at(
                &key,
                knob,
                format!("no knob `{name}`; the knobs are {}", scenario.knob_names()),
            );
            continue;
        };
        let Some(range) = range(
            knob.get_ref(),
            raw.sampling,
            &key,
            knob.span().start,
            problems,
        ) else {
            continue;
        };
        knobs.push(Varied {
            name: name.clone(),
            knob: target,
            range,
        });
    }
    knobs
}

/// A knob's range: a list of values, or [min, max] with a scale and, on a grid, steps.
fn range(
    k: &RawKnob,
    sampling: Option<Draw>,
    key: &str,
    at: usize,
    problems: &mut Problems<'_>,
) -> Option<Range> {
    let mut refuse = |message: String| {
        problems.report(key, Some(at), message);
        None
    };
    match (&k.values, k.min, k.max) {
        (Some(values), None, None) if k.scale.is_none() && k.steps.is_none() => {
            if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
                return refuse("values must be a non-empty list of finite numbers".into());
            }
            Some(Range::Values(values.clone()))
        }
        (None, Some(min), Some(max)) => {
            let log = matches!(k.scale, Some(Scale::Log));
            if !(min.is_finite() && max.is_finite()) || min > max {
                return refuse(format!(
                    "the range [{min}, {max}] is empty or not finite; give min <= max"
                ));
            }
            if log && min <= 0.0 {
                return refuse(format!("a log scale needs min > 0; min = {min}"));
            }
            let steps = match k.steps {
                None => None,
                Some(steps) if (1..=MAX_CANDIDATES as i64).contains(&steps) => Some(steps as usize),
                Some(steps) => {
                    return refuse(format!("steps = {steps} must be 1 to {MAX_CANDIDATES}"));
                }
            };
            if sampling == Some(Draw::Grid) && steps.is_none() {
                return refuse("a grid needs steps = N for a range (or give values)".into());
            }
            Some(Range::Interval {
                min,
                max,
                log,
                steps,
            })
        }
        _ => refuse("give either min and max (with an optional scale and steps), or values".into()),
    }
}

/// The robust cases of `[explore.robust]`: each a simulated plant's parameter with its
/// values, their product within [`MAX_ROBUST_CASES`].
fn robust(
    raw: &RawExplore,
    scenario: &impl Sweepable,
    at: usize,
    problems: &mut Problems<'_>,
) -> Vec<(String, usize, Vec<f64>)> {
    let parameters = scenario.parameter_names();
    let mut robust = Vec::new();
    let mut cases = 1usize;
    for (name, values) in &raw.robust {
        let key = format!("explore.robust.\"{name}\"");
        let Some(index) = name
            .strip_prefix("truth.")
            .and_then(|p| parameters.iter().position(|q| q == p))
        else {
            let names: Vec<String> = parameters.iter().map(|p| format!("truth.{p}")).collect();
            problems.report_at(
                &key,
                values,
                format!(
                    "robust cases vary the simulated plant's parameters: {}",
                    names.join(", ")
                ),
            );
            continue;
        };
        let list = values.get_ref();
        if list.is_empty() || list.iter().any(|v| !v.is_finite()) {
            problems.report_at(&key, values, "give a non-empty list of finite values");
            continue;
        }
        cases = cases.saturating_mul(list.len());
        robust.push((name.clone(), index, list.clone()));
    }
    if cases > MAX_ROBUST_CASES {
        problems.report(
            "explore.robust",
            Some(at),
            format!("{cases} robust cases, more than {MAX_ROBUST_CASES}, the limit"),
        );
    }
    robust
}

/// A grid's size, the product of its knobs' points, within [`MAX_CANDIDATES`].
fn grid_within_limit(knobs: &[Varied], at: usize, problems: &mut Problems<'_>) {
    let size = knobs.iter().try_fold(1usize, |size, knob| {
        size.checked_mul(match &knob.range {
            Range::Values(values) => values.len(),
            Range::Interval { steps, .. } => steps.unwrap_or(1),
        })
    });
    if size.is_none_or(|size| size > MAX_CANDIDATES) {
        problems.report(
            "explore.vary",
            Some(at),
            format!("the grid has more than {MAX_CANDIDATES} candidates, the limit"),
        );
    }
}
