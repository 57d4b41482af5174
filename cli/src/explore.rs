//! Design exploration: the `[explore]` table of a scenario, its candidates (grid, seeded
//! random, Latin hypercube), their evaluation in parallel with worst-case metrics over the
//! initial states and the robust cases, and the rows a sweep writes.

use crate::scenario::{Scenario, ScenarioError};
use crate::simulate::{Progress, Simulation, simulate};
use backstep_design::TomlText;
use backstep_runtime::trace::Event;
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
pub enum Sampling {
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

/// What a knob sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Gain(usize),
    P1,
    P2,
    Ts,
    Xi,
    Delta,
    Param(usize),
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

/// A knob of the sweep, by the name it has in `[explore.vary]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Knob {
    pub name: String,
    pub target: Target,
    pub range: Range,
}

/// The constraints a feasible candidate meets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    pub u_within_bounds: Option<bool>,
    pub min_output_margin: Option<f64>,
    pub max_clamps: Option<u64>,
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
    pub sampling: Option<Sampling>,
    pub count: usize,
    pub seed: u64,
    pub objective: Objective,
    pub settling_band: f64,
    pub knobs: Vec<Knob>,
    pub constraints: Constraints,
    /// Each robust parameter (by index) with its values; every candidate runs against each
    /// combination.
    pub robust: Vec<(String, usize, Vec<f64>)>,
}

#[derive(Deserialize)]
struct ExploreOnly {
    explore: Option<Spanned<RawExplore>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExplore {
    sampling: Option<Sampling>,
    count: Option<Spanned<i64>>,
    seed: Option<u64>,
    objective: Objective,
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
    pub fn from_scenario(scenario: &Scenario) -> Result<Explore, ScenarioError> {
        Explore::read(scenario, Purpose::Sweep)
    }

    /// Reads and validates a scenario's `[explore]` table for tuning, which needs no
    /// `sampling` and no `count`.
    pub fn for_tuning(scenario: &Scenario) -> Result<Explore, ScenarioError> {
        Explore::read(scenario, Purpose::Tune)
    }

    /// Reads and validates a scenario's `[explore]` table for `purpose`.
    pub fn read(scenario: &Scenario, purpose: Purpose) -> Result<Explore, ScenarioError> {
        let file = scenario.path.display().to_string();
        let text = TomlText::new(&scenario.text);
        let raw: ExploreOnly = toml::from_str(&scenario.text).map_err(|e| ScenarioError {
            messages: vec![text.parse_error(&file, "[explore] table", &e)],
        })?;
        let Some(raw) = raw.explore else {
            return Err(ScenarioError {
                messages: vec![format!(
                    "{file}: the scenario has no [explore] table; add one (see the README) to sweep its design"
                )],
            });
        };
        let at = text.at(&raw);
        let raw = raw.into_inner();
        let mut messages = Vec::new();
        let mut report = |key: &str, line: String, message: String| {
            messages.push(format!("{file}: `explore.{key}`{line}: {message}"));
        };
        let count = match (raw.sampling, &raw.count) {
            (None, _) => {
                if purpose == Purpose::Sweep {
                    report(
                        "sampling",
                        at.clone(),
                        "a sweep needs sampling = \"grid\", \"random\" or \"lhs\" to draw its candidates (backstep tune needs none)".into(),
                    );
                }
                0
            }
            (Some(Sampling::Grid), None) => 0,
            (Some(Sampling::Grid), Some(count)) => {
                report(
                    "count",
                    text.at(count),
                    "a grid takes no count; its size is the product of the knobs' steps".into(),
                );
                0
            }
            (_, None) => {
                report(
                    "count",
                    at.clone(),
                    "random and lhs sampling need a count".into(),
                );
                0
            }
            (_, Some(count)) => {
                let value = *count.get_ref();
                if value < 1 || value as u64 > MAX_CANDIDATES as u64 {
                    report(
                        "count",
                        text.at(count),
                        format!("count = {value} must be 1 to {MAX_CANDIDATES}"),
                    );
                    0
                } else {
                    value as usize
                }
            }
        };
        let settling_band = match &raw.settling_band {
            None => 0.02,
            Some(band) => {
                let value = *band.get_ref();
                if !(value.is_finite() && value > 0.0) {
                    report(
                        "settling_band",
                        text.at(band),
                        format!("{value} must be a finite number > 0"),
                    );
                }
                value
            }
        };
        let n = scenario.order();
        let parameters = scenario.tapes.parameter_names();
        let constrained = scenario.bounds.is_some();
        let valid_names = || {
            let mut names: Vec<String> = (1..=n + 1).map(|i| format!("k{i}")).collect();
            names.extend(["p1", "p2", "ts", "xi"].map(String::from));
            if constrained {
                names.push("delta".into());
            }
            names.extend(parameters.iter().map(|p| format!("params.{p}")));
            names.join(", ")
        };
        if raw.vary.get_ref().is_empty() {
            report(
                "vary",
                text.at(&raw.vary),
                format!("no knobs; vary at least one of {}", valid_names()),
            );
        }
        let mut knobs = Vec::new();
        for (name, knob) in raw.vary.get_ref() {
            let line = text.at(knob);
            let key = format!("vary.{name}");
            let target = match name.as_str() {
                "p1" => Some(Target::P1),
                "p2" => Some(Target::P2),
                "ts" => Some(Target::Ts),
                "xi" => Some(Target::Xi),
                "delta" if constrained => Some(Target::Delta),
                other => other
                    .strip_prefix('k')
                    .and_then(|i| i.parse::<usize>().ok())
                    .filter(|i| (1..=n + 1).contains(i))
                    .map(|i| Target::Gain(i - 1))
                    .or_else(|| {
                        other
                            .strip_prefix("params.")
                            .and_then(|p| parameters.iter().position(|q| q == p))
                            .map(Target::Param)
                    }),
            };
            let Some(target) = target else {
                report(
                    &key,
                    line,
                    format!("no knob `{name}`; the knobs are {}", valid_names()),
                );
                continue;
            };
            let k = knob.get_ref();
            let range = match (&k.values, k.min, k.max) {
                (Some(values), None, None) if k.scale.is_none() && k.steps.is_none() => {
                    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
                        report(
                            &key,
                            line,
                            "values must be a non-empty list of finite numbers".into(),
                        );
                        continue;
                    }
                    Range::Values(values.clone())
                }
                (None, Some(min), Some(max)) => {
                    let log = matches!(k.scale, Some(Scale::Log));
                    if !(min.is_finite() && max.is_finite()) || min > max {
                        report(
                            &key,
                            line,
                            format!(
                                "the range [{min}, {max}] is empty or not finite; give min <= max"
                            ),
                        );
                        continue;
                    }
                    if log && min <= 0.0 {
                        report(
                            &key,
                            line,
                            format!("a log scale needs min > 0; min = {min}"),
                        );
                        continue;
                    }
                    let steps = match k.steps {
                        None => None,
                        Some(steps) if (1..=MAX_CANDIDATES as i64).contains(&steps) => {
                            Some(steps as usize)
                        }
                        Some(steps) => {
                            report(
                                &key,
                                line,
                                format!("steps = {steps} must be 1 to {MAX_CANDIDATES}"),
                            );
                            continue;
                        }
                    };
                    if raw.sampling == Some(Sampling::Grid) && steps.is_none() {
                        report(
                            &key,
                            line,
                            "a grid needs steps = N for a range (or give values)".into(),
                        );
                        continue;
                    }
                    Range::Interval {
                        min,
                        max,
                        log,
                        steps,
                    }
                }
                _ => {
                    report(
                        &key,
                        line,
                        "give either min and max (with an optional scale and steps), or values"
                            .into(),
                    );
                    continue;
                }
            };
            knobs.push(Knob {
                name: name.clone(),
                target,
                range,
            });
        }
        let mut robust = Vec::new();
        let mut cases = 1usize;
        for (name, values) in &raw.robust {
            let line = text.at(values);
            let key = format!("robust.\"{name}\"");
            let Some(index) = name
                .strip_prefix("truth.")
                .and_then(|p| parameters.iter().position(|q| q == p))
            else {
                let names: Vec<String> = parameters.iter().map(|p| format!("truth.{p}")).collect();
                report(
                    &key,
                    line,
                    format!(
                        "robust cases vary the simulated plant's parameters: {}",
                        names.join(", ")
                    ),
                );
                continue;
            };
            let list = values.get_ref();
            if list.is_empty() || list.iter().any(|v| !v.is_finite()) {
                report(&key, line, "give a non-empty list of finite values".into());
                continue;
            }
            cases = cases.saturating_mul(list.len());
            robust.push((name.clone(), index, list.clone()));
        }
        if cases > MAX_ROBUST_CASES {
            report(
                "robust",
                at.clone(),
                format!("{cases} robust cases, more than {MAX_ROBUST_CASES}, the limit"),
            );
        }
        if let Some(margin) = raw.constraints.min_output_margin
            && !margin.is_finite()
        {
            report(
                "constraints.min_output_margin",
                at.clone(),
                format!("{margin} is not a finite number"),
            );
        }
        if raw.sampling == Some(Sampling::Grid) {
            let size = knobs.iter().try_fold(1usize, |size, knob| {
                size.checked_mul(match &knob.range {
                    Range::Values(values) => values.len(),
                    Range::Interval { steps, .. } => steps.unwrap_or(1),
                })
            });
            if size.is_none_or(|size| size > MAX_CANDIDATES) {
                report(
                    "vary",
                    at,
                    format!("the grid has more than {MAX_CANDIDATES} candidates, the limit"),
                );
            }
        }
        if !messages.is_empty() {
            return Err(ScenarioError { messages });
        }
        Ok(Explore {
            sampling: raw.sampling,
            count,
            seed: raw.seed.unwrap_or(0),
            objective: raw.objective,
            settling_band,
            knobs,
            constraints: raw.constraints,
            robust,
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
            Sampling::Grid => {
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
            Sampling::Random => {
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
            Sampling::Lhs => {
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
    pub fn robust_cases(&self, scenario: &Scenario) -> Vec<Vec<f64>> {
        let mut cases = vec![scenario.truth.clone()];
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

/// The worst case of a candidate's runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub iae: f64,
    pub ise: f64,
    pub err_final: f64,
    pub peak_uc: f64,
    pub settling_time: f64,
    pub u_within_bounds: bool,
    pub min_output_margin: Option<f64>,
    pub clamps: Option<u64>,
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
    pub fn apply(&self, scenario: &Scenario, values: &[f64]) -> Result<Scenario, String> {
        let mut s = scenario.clone();
        for (knob, &value) in self.knobs.iter().zip(values) {
            match knob.target {
                Target::Gain(i) => s.gains[i] = value,
                Target::P1 => s.actuator.p1 = value,
                Target::P2 => s.actuator.p2 = value,
                Target::Ts => {
                    let xi = s.run.sampling.map_or(f64::NAN, |(_, xi)| xi);
                    s.run.sampling = Some((value, xi));
                }
                Target::Xi => {
                    let ts = s.run.sampling.map_or(f64::NAN, |(ts, _)| ts);
                    s.run.sampling = Some((ts, value));
                }
                Target::Delta => {
                    if let Some(bounds) = &mut s.bounds {
                        bounds.delta = value;
                    }
                }
                Target::Param(i) => s.params[i] = value,
            }
        }
        // The design's parameters moved: the truth follows, except where [truth] sets it.
        for (i, name) in scenario.tapes.parameter_names().iter().enumerate() {
            s.truth[i] = s.truth_overrides.get(name).copied().unwrap_or(s.params[i]);
        }
        s.revalidate().map_err(|e| e.messages.join("; "))?;
        Ok(s)
    }

    /// The scenario's own value of a knob.
    pub fn current(&self, scenario: &Scenario, knob: &Knob) -> f64 {
        match knob.target {
            Target::Gain(i) => scenario.gains[i],
            Target::P1 => scenario.actuator.p1,
            Target::P2 => scenario.actuator.p2,
            Target::Ts => scenario.run.sampling.map_or(f64::NAN, |s| s.0),
            Target::Xi => scenario.run.sampling.map_or(f64::NAN, |s| s.1),
            Target::Delta => scenario.bounds.as_ref().map_or(f64::NAN, |b| b.delta),
            Target::Param(i) => scenario.params[i],
        }
    }

    /// Runs a candidate against every robust case and aggregates the worst case.
    pub fn evaluate(&self, scenario: &Scenario, index: usize, values: &[f64]) -> Row {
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
            Err(reason) => return row(None, false, Some(reason), None),
        };
        let mut worst: Option<Metrics> = None;
        let mut stopped = None;
        for truth in self.robust_cases(&candidate) {
            let mut case = candidate.clone();
            case.truth = truth;
            let simulation = match simulate(&case, &Progress::hidden()) {
                Ok(simulation) => simulation,
                Err(error) => return row(None, false, Some(error.messages.join("; ")), None),
            };
            if stopped.is_none() {
                stopped = first_stop(&simulation, case.run.t_end);
            }
            if let Some(metrics) = self.metrics(&simulation) {
                worst = Some(match worst {
                    None => metrics,
                    Some(w) => worse(w, metrics),
                });
            }
        }
        let Some(metrics) = worst else {
            return row(None, false, Some("no runs".into()), None);
        };
        let objective = match self.objective {
            Objective::Iae => metrics.iae,
            Objective::Ise => metrics.ise,
            Objective::ErrFinal => metrics.err_final,
            Objective::PeakUc => metrics.peak_uc,
            Objective::SettlingTime => metrics.settling_time,
        };
        let reason = stopped.or_else(|| self.violation(&metrics));
        row(Some(objective), reason.is_none(), reason, Some(metrics))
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

    /// The worst case over a simulation's runs.
    fn metrics(&self, simulation: &Simulation) -> Option<Metrics> {
        simulation
            .runs
            .iter()
            .map(|result| {
                let s = &result.run.summary;
                // The last recorded instant outside the band: the run settles after it.
                let settling_time = result
                    .run
                    .trace
                    .records
                    .iter()
                    .rev()
                    .find(|r| r.error.abs() > self.settling_band)
                    .map_or(0.0, |r| r.t);
                Metrics {
                    iae: s.iae,
                    ise: s.ise,
                    err_final: s.err_final,
                    peak_uc: s.u_c_lowest.abs().max(s.u_c_highest.abs()),
                    settling_time,
                    u_within_bounds: s.u_within_bounds,
                    min_output_margin: s.min_output_margin,
                    clamps: s.clamps.map(|c| c.clamped),
                }
            })
            .reduce(worse)
    }
}

/// The worse of two runs or cases, metric by metric.
fn worse(a: Metrics, b: Metrics) -> Metrics {
    Metrics {
        iae: a.iae.max(b.iae),
        ise: a.ise.max(b.ise),
        err_final: a.err_final.max(b.err_final),
        peak_uc: a.peak_uc.max(b.peak_uc),
        settling_time: a.settling_time.max(b.settling_time),
        u_within_bounds: a.u_within_bounds && b.u_within_bounds,
        min_output_margin: match (a.min_output_margin, b.min_output_margin) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        },
        clamps: match (a.clamps, b.clamps) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        },
    }
}

/// Why a simulation's runs did not all reach t_end, if one did not.
fn first_stop(simulation: &Simulation, t_end: f64) -> Option<String> {
    simulation.runs.iter().find_map(|r| {
        let s = &r.run.summary;
        (s.t_final < t_end).then(|| {
            let cause = s
                .events
                .iter()
                .rev()
                .find(|e| {
                    matches!(
                        e,
                        Event::Singular { .. }
                            | Event::Refused { .. }
                            | Event::OutputBoundCrossed { .. }
                    )
                })
                .map_or_else(|| "it stopped".to_owned(), ToString::to_string);
            format!("run {} ended at t = {:.6}: {cause}", r.name, s.t_final)
        })
    })
}
