//! `backstep tune`: derivative-free optimisation (argmin's Nelder–Mead) over a sweep's
//! knobs, objective and constraints, with the sweep's rows and `best.toml`.

use crate::error::Error;
use crate::explore::{Explore, Range, Row};
use crate::progress::{Progress, Task};
use crate::sweep;
use crate::sweepable::Sweepable;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The most candidate evaluations one tuning run may make.
pub const MAX_BUDGET: usize = 100_000;

/// What an infeasible candidate costs the optimiser: above any objective it can reach, so
/// the simplex moves away from it, and finite, so its arithmetic stays defined.
const INFEASIBLE_COST: f64 = 1e30;

/// The settings of one tuning run.
pub struct TuneOptions<'a> {
    pub budget: usize,
    /// Where to write the rows, `best.toml` and the figures; `None` writes nothing (the
    /// Python package's `tune` without `out`).
    pub out: Option<PathBuf>,
    /// Told of each evaluation.
    pub progress: &'a dyn Progress,
    /// Set by another thread (the Python package's Ctrl-C) to stop between evaluations.
    pub cancel: Option<&'a AtomicBool>,
}

/// The optimiser's problem: each knob as a fraction of its range (in its scale), each
/// evaluation a candidate row.
struct Problem<'a, S> {
    scenario: S,
    explore: Explore,
    budget: usize,
    rows: Arc<Mutex<Vec<Row>>>,
    /// Set when the budget is spent or a cancellation asks.
    stop: Arc<Mutex<Option<Stop>>>,
    progress: &'a dyn Progress,
    cancel: Option<&'a AtomicBool>,
}

/// Why a tuning run stopped evaluating before the optimiser finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stop {
    /// The budget of evaluations is spent.
    Budget,
    /// A cancellation asked it to stop.
    Cancelled,
}

impl<S: Sweepable> CostFunction for Problem<'_, S> {
    type Param = Vec<f64>;
    type Output = f64;

    /// A candidate's objective, or the infeasible cost. Once the budget is spent or a
    /// cancellation asks, no candidate is evaluated again and every cost is the infeasible
    /// one, so the simplex collapses and the optimiser ends: argmin unwraps a cost's error
    /// while it builds its first simplex, so a stop is never an error here.
    fn cost(&self, fractions: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let mut rows = self
            .rows
            .lock()
            .map_err(|_| argmin::core::Error::msg("a previous evaluation panicked"))?;
        let mut stop = self
            .stop
            .lock()
            .map_err(|_| argmin::core::Error::msg("a previous evaluation panicked"))?;
        if stop.is_none() && self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            *stop = Some(Stop::Cancelled);
        }
        if stop.is_none() && rows.len() >= self.budget {
            *stop = Some(Stop::Budget);
        }
        if stop.is_some() {
            return Ok(INFEASIBLE_COST);
        }
        let values: Vec<f64> = self
            .explore
            .knobs
            .iter()
            .zip(fractions)
            .map(|(knob, &f)| crate::explore::at_fraction(&knob.range, f.clamp(0.0, 1.0)))
            .collect();
        let row = self.explore.evaluate(&self.scenario, rows.len(), &values);
        let cost = match (row.feasible, row.objective) {
            (true, Some(objective)) if objective.is_finite() => objective,
            _ => INFEASIBLE_COST,
        };
        rows.push(row);
        self.progress.advance(1);
        Ok(cost)
    }
}

/// Where the scenario's own values sit in each knob's range, as fractions: the start of the
/// search, so a tuning run begins at the design the file describes.
fn start(scenario: &impl Sweepable, explore: &Explore) -> Vec<f64> {
    explore
        .knobs
        .iter()
        .map(|knob| {
            let current = scenario.knob_value(knob.knob);
            let fraction = match &knob.range {
                Range::Interval { min, max, .. } if max == min => 0.5,
                Range::Interval {
                    min,
                    max,
                    log: false,
                    ..
                } => (current - min) / (max - min),
                Range::Interval {
                    min,
                    max,
                    log: true,
                    ..
                } => (current.ln() - min.ln()) / (max.ln() - min.ln()),
                Range::Values(values) => values
                    .iter()
                    .position(|&v| v == current)
                    .map_or(0.5, |i| (i as f64 + 0.5) / values.len() as f64),
            };
            if fraction.is_finite() {
                fraction.clamp(0.0, 1.0)
            } else {
                0.5
            }
        })
        .collect()
}

/// Runs Nelder–Mead from the scenario's own values, a quarter of each range across, until
/// the budget is spent or the simplex has collapsed; writes the rows, `best.toml` and the
/// figures as a sweep does. Returns the rows, by evaluation.
pub fn tune(
    scenario: &impl Sweepable,
    explore: &Explore,
    options: &TuneOptions<'_>,
) -> Result<Vec<Row>, Error> {
    if options.budget == 0 || options.budget > MAX_BUDGET {
        return Err(Error::Setting {
            setting: "budget",
            value: options.budget.to_string(),
            requirement: format!("must be 1 to {MAX_BUDGET}"),
        });
    }
    let origin = start(scenario, explore);
    let mut simplex = vec![origin.clone()];
    for i in 0..origin.len() {
        let mut vertex = origin.clone();
        vertex[i] = if vertex[i] + 0.25 <= 1.0 {
            vertex[i] + 0.25
        } else {
            vertex[i] - 0.25
        };
        simplex.push(vertex);
    }
    let rows = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(Mutex::new(None));
    options.progress.start(Task::Tuning, options.budget as u64);
    let problem = Problem {
        scenario: scenario.clone(),
        explore: explore.clone(),
        budget: options.budget,
        rows: Arc::clone(&rows),
        stop: Arc::clone(&stop),
        progress: options.progress,
        cancel: options.cancel,
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-12)
        .map_err(|e| Error::Internal(e.to_string()))?;
    let outcome = Executor::new(problem, solver)
        .configure(|state| state.max_iters(options.budget as u64))
        .run();
    options.progress.finish();
    if let Err(error) = outcome {
        return Err(Error::Internal(format!("the optimiser failed: {error}")));
    }
    let stopped = *stop
        .lock()
        .map_err(|_| Error::Internal("an evaluation panicked".to_owned()))?;
    if stopped == Some(Stop::Cancelled) {
        return Err(Error::Interrupted);
    }
    let rows = rows
        .lock()
        .map_err(|_| Error::Internal("an evaluation panicked".to_owned()))?
        .clone();
    if let Some(out) = &options.out {
        std::fs::create_dir_all(out).map_err(Error::io("create", out))?;
        sweep::finish(scenario, explore, out, &rows)?;
    }
    Ok(rows)
}
