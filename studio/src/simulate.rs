//! A scenario's closed-loop runs, through the runtime's controllers and simulations, on a
//! plant evaluated at run time (`TapePlant`) or on a generated one.

use crate::progress::{Progress, Task};
use crate::scenario::{Scenario, ScenarioError, Semantics, Signal};
use backstep_design::LawKind;
use backstep_eval::{MAX_DYNAMIC_ORDER, TapePlant, with_order};
use backstep_runtime::nalgebra::SVector;
use backstep_runtime::sim::{
    ContinuousConfig, Method, Run, SampledConfig, SimError, simulate_continuous_with_plant,
    simulate_sampled_with_plant,
};
use backstep_runtime::{
    Barrier, ConstrainedController, ConstrainedLaw, ControlError, Controller, FloatArray, Plant,
    Reference, SampledController, TrackingController,
};
use std::cell::Cell;

/// One finished run of a scenario.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub name: String,
    pub x0: Vec<f64>,
    pub run: Run,
}

/// Every run of a scenario, in the order of its initial states.
#[derive(Clone, Debug)]
pub struct Simulation {
    pub law: LawKind,
    pub semantics: Semantics,
    pub runs: Vec<RunResult>,
}

/// Runs every initial state of a scenario on its spec's `TapePlant`: the design model with
/// the scenario's parameters, the simulated plant with `[truth]`'s.
pub fn simulate(scenario: &Scenario, progress: &dyn Progress) -> Result<Simulation, ScenarioError> {
    let order = scenario.order();
    with_order!(
        order,
        |N, J, G| {
            let plant = |values: &[f64]| {
                TapePlant::<N, J, G>::new(scenario.tapes().clone(), values.to_vec())
                    .map_err(|e| scenario.failure(format!("internal error: {e}")))
            };
            let (design, truth) = (plant(scenario.params())?, plant(scenario.truth())?);
            simulate_with_plant(scenario, &design, &truth, progress)
        },
        Err(scenario.failure(format!(
            "the spec has order {order}; simulate runs plants of order 1 to {MAX_DYNAMIC_ORDER}"
        )))
    )
}

/// Runs every initial state of a scenario with `plant` as the design model and `truth` as the
/// simulated plant: the dynamic path passes `TapePlant`s, and a program with a generated
/// plant (the paper example) passes its own, so both run the same loop.
///
/// Every run is checked before the first starts (the bounds' feasibility on the horizon, each
/// initial state inside them), so a bad scenario fails before any work. A run that fails
/// part-way is reported in its events.
pub fn simulate_with_plant<P, const N: usize, const J: usize, const G: usize>(
    scenario: &Scenario,
    plant: &P,
    truth: &dyn Plant<N>,
    progress: &dyn Progress,
) -> Result<Simulation, ScenarioError>
where
    P: ConstrainedLaw<N, Jet = [f64; J], Gains = [f64; G]> + Clone,
{
    let gains: [f64; G] = array(scenario.gains())
        .ok_or_else(|| scenario.failure("internal error: gains of the wrong length"))?;
    let x0s = initial_states::<N>(scenario)?;
    let t_end = scenario.run().t_end;
    progress.start(Task::Simulating, x0s.len() as u64 * milliseconds(t_end));
    let mut runs = Vec::with_capacity(x0s.len());
    for pass in [Pass::Check, Pass::Run] {
        for (i, (name, x0)) in x0s.iter().enumerate() {
            let clock = Clock::new(progress, i, t_end);
            let loop_ = Loop {
                scenario,
                truth,
                x0,
                pass,
            };
            match loop_.run(plant.clone(), gains, &clock) {
                Ok(Some(run)) => runs.push(RunResult {
                    name: name.clone(),
                    x0: x0.iter().copied().collect(),
                    run,
                }),
                Ok(None) => {}
                Err(error) => {
                    progress.finish();
                    return Err(describe(scenario, i, name, error));
                }
            }
        }
    }
    progress.finish();
    Ok(Simulation {
        law: scenario.law(),
        semantics: scenario.run().semantics,
        runs,
    })
}

/// The scenario's initial states as vectors of the plant's order, with their names.
fn initial_states<const N: usize>(
    scenario: &Scenario,
) -> Result<Vec<(String, SVector<f64, N>)>, ScenarioError> {
    scenario
        .runs()
        .iter()
        .map(|(name, x0)| {
            (x0.len() == N)
                .then(|| (name.clone(), SVector::<f64, N>::from_column_slice(x0)))
                .ok_or_else(|| scenario.failure("internal error: a state of the wrong size"))
        })
        .collect()
}

/// One closed loop of a scenario: the simulated plant, the start, and whether to check it
/// or run it.
struct Loop<'a, const N: usize> {
    scenario: &'a Scenario,
    truth: &'a dyn Plant<N>,
    x0: &'a SVector<f64, N>,
    pass: Pass,
}

impl<const N: usize> Loop<'_, N> {
    /// The scenario's law as a controller of `plant`, its reference telling `clock` the
    /// time, checked or run from x0.
    fn run<P, const J: usize, const G: usize>(
        &self,
        plant: P,
        gains: [f64; G],
        clock: &Clock<'_>,
    ) -> Result<Option<Run>, SimError>
    where
        P: ConstrainedLaw<N, Jet = [f64; J], Gains = [f64; G]>,
    {
        let s = self.scenario;
        let reference = Clocked {
            signal: s.reference(),
            clock,
        };
        match s.bounds() {
            None => {
                let law = TrackingController::new(plant, reference, gains, s.actuator());
                run_law(s, law, self.truth, self.x0, self.pass)
            }
            Some(bounds) => {
                let barrier = Barrier {
                    lower: &bounds.lower,
                    upper: &bounds.upper,
                    delta: bounds.delta,
                };
                let law =
                    ConstrainedController::new(plant, reference, gains, s.actuator(), barrier);
                run_law(s, law, self.truth, self.x0, self.pass)
            }
        }
    }
}

/// The check of every run before any runs, then the runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    Check,
    Run,
}

/// Checks or runs one law from x0, in the scenario's semantics.
fn run_law<L: Controller<N, Float = f64>, const N: usize>(
    scenario: &Scenario,
    law: Result<L, ControlError>,
    truth: &dyn Plant<N>,
    x0: &SVector<f64, N>,
    pass: Pass,
) -> Result<Option<Run>, SimError> {
    let settings = scenario.run();
    let start = |error| SimError::Control { t: 0.0, error };
    let law = law.map_err(start)?;
    if pass == Pass::Check {
        // The errors carry their own times; `describe` names the key from the error.
        law.check_feasibility(x0, settings.t_end).map_err(start)?;
        return Ok(None);
    }
    let run = match settings.semantics {
        Semantics::Continuous => simulate_continuous_with_plant(
            &law,
            truth,
            *x0,
            scenario.u0(),
            &ContinuousConfig {
                method: Method::DormandPrince(settings.tolerances),
                ..ContinuousConfig::new(settings.t_end)
            },
        )?,
        Semantics::Sampled => {
            // Checked where the scenario was read, so this refusal is never met by a file.
            let Some(sampling) = settings.sampling else {
                return Err(SimError::InvalidConfig {
                    name: "ts",
                    value: f64::NAN,
                    requirement: "the sampled semantics needs ts and xi",
                });
            };
            let mut controller = SampledController::new(law, sampling)
                .and_then(|c| c.with_initial_input(scenario.u0()))
                .map_err(start)?;
            let config = SampledConfig {
                actuator: settings.actuator,
                plant_tolerances: settings.tolerances,
                ..SampledConfig::new(settings.t_end)
            };
            simulate_sampled_with_plant(&mut controller, truth, *x0, &config)?
        }
    };
    Ok(Some(run))
}

/// A run's error as the scenario's: the key it comes from, where that is clear.
fn describe(scenario: &Scenario, index: usize, name: &str, error: SimError) -> ScenarioError {
    let message = match error {
        SimError::Control {
            error: error @ ControlError::InfeasibleReference { .. },
            ..
        } => format!("`bounds`: the reference leaves the output bounds: {error}"),
        SimError::Control {
            error: error @ ControlError::OutputOutOfBounds { .. },
            ..
        } => format!("`x0`: initial state {index} ({name}) is outside the output bounds: {error}"),
        SimError::Control { t, error } => {
            format!("run {name} (initial state {index}) cannot start at t = {t}: {error}")
        }
        other => format!("`run`: {other}"),
    };
    scenario.failure(message)
}

fn array<A: FloatArray>(values: &[f64]) -> Option<A> {
    let mut array = A::filled(0.0);
    (values.len() == A::LEN).then(|| {
        array.as_mut().copy_from_slice(values);
        array
    })
}

/// The reference, telling the progress the time of each law evaluation: the controllers
/// fill the reference's jet once per evaluation, and the feasibility check reads only its
/// value, so the jets' times are the run's progress.
struct Clocked<'a> {
    signal: &'a Signal,
    clock: &'a Clock<'a>,
}

impl Reference for Clocked<'_> {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        self.signal.derivative(t, k)
    }

    fn fill_jet(&self, t: f64, jet: &mut [f64]) {
        self.clock.tick(t);
        for (k, slot) in jet.iter_mut().enumerate() {
            *slot = self.signal.derivative(t, k);
        }
    }
}

/// How often a run reports its progress: this many times over its horizon.
const REPORTS_PER_RUN: u64 = 1000;

fn milliseconds(t: f64) -> u64 {
    (t * 1e3).round() as u64
}

/// One run's clock: reports the milliseconds simulated to the progress, at most
/// [`REPORTS_PER_RUN`] times a run.
struct Clock<'a> {
    progress: &'a dyn Progress,
    /// The milliseconds of the runs before this one.
    base: u64,
    t_end: f64,
    /// The time of the next report.
    next: Cell<f64>,
}

impl<'a> Clock<'a> {
    fn new(progress: &'a dyn Progress, run: usize, t_end: f64) -> Clock<'a> {
        Clock {
            progress,
            base: run as u64 * milliseconds(t_end),
            t_end,
            next: Cell::new(0.0),
        }
    }

    fn tick(&self, t: f64) {
        if t >= self.next.get() {
            let fraction = (t / self.t_end).clamp(0.0, 1.0);
            let report = (fraction * REPORTS_PER_RUN as f64) as u64;
            self.next
                .set((report + 1) as f64 / REPORTS_PER_RUN as f64 * self.t_end);
            self.progress
                .reach(self.base + milliseconds(t.clamp(0.0, self.t_end)));
        }
    }
}
