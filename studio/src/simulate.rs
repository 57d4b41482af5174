//! A scenario's closed-loop runs, through the runtime's controllers and simulations, on a
//! plant evaluated at run time (`TapePlant`) or on a generated one.

use crate::progress::{Progress, Task};
use crate::scenario::{Scenario, ScenarioError, Semantics, Signal};
use backstep_design::LawKind;
use backstep_eval::{MAX_DYNAMIC_ORDER, TapePlant, with_order};
use backstep_runtime::nalgebra::SVector;
use backstep_runtime::sim::{
    ContinuousConfig, Horizon, Method, Recording, Run, SampledConfig, SimError,
    simulate_continuous_with_plant, simulate_sampled_with_plant,
};
use backstep_runtime::{
    Adaptation, Barrier, ConstrainedController, ConstrainedLaw, ControlError, Controller,
    FloatArray, Plant, Reference, SampledController, TrackingController,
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
    simulate_recording(scenario, progress, Recording::default())
}

/// [`simulate`], keeping of each run what `recording` says: a sweep's candidate keeps no
/// trace (its sampled loop then evaluates only the law's command at each sample) and asks
/// for the settling time its objective may need.
pub fn simulate_recording(
    scenario: &Scenario,
    progress: &dyn Progress,
    recording: Recording,
) -> Result<Simulation, ScenarioError> {
    let order = scenario.order();
    with_order!(
        order,
        |N, J, G| {
            let plant = |values: &[f64]| {
                TapePlant::<N, J, G>::new(scenario.tapes().clone(), values.to_vec())
                    .map_err(|e| scenario.failure(format!("internal error: {e}")))
            };
            let (design, truth) = (plant(scenario.params())?, plant(scenario.truth())?);
            run_all(scenario, &design, &truth, progress, recording)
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
    run_all(scenario, plant, truth, progress, Recording::default())
}

/// Every run of a scenario on `plant` against `truth`, each kept as `recording` says.
fn run_all<P, const N: usize, const J: usize, const G: usize>(
    scenario: &Scenario,
    plant: &P,
    truth: &dyn Plant<N>,
    progress: &dyn Progress,
    recording: Recording,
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
    for checking in [true, false] {
        for (i, (name, x0)) in x0s.iter().enumerate() {
            let clock = Clock::new(progress, i, t_end);
            let pass = match checking {
                true => Pass::Check { horizon: i == 0 },
                false => Pass::Run,
            };
            let loop_ = Loop {
                scenario,
                truth,
                x0,
                pass,
                recording,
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
    recording: Recording,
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
        let adaptation = adaptation_of(s).map_err(|error| SimError::Control { t: 0.0, error })?;
        match s.bounds() {
            None => {
                let law = TrackingController::new(plant, reference, gains, s.actuator());
                let law = law.and_then(|law| match adaptation {
                    Some(adaptation) => law.with_adaptation(adaptation),
                    None => Ok(law),
                });
                run_law(s, law, self.truth, self.x0, (self.pass, self.recording))
            }
            Some(bounds) => {
                let barrier = Barrier {
                    lower: &bounds.lower,
                    upper: &bounds.upper,
                    delta: bounds.delta,
                };
                let law =
                    ConstrainedController::new(plant, reference, gains, s.actuator(), barrier);
                let law = law.and_then(|law| match adaptation {
                    Some(adaptation) => law.with_adaptation(adaptation),
                    None => Ok(law),
                });
                run_law(s, law, self.truth, self.x0, (self.pass, self.recording))
            }
        }
    }
}

/// The runtime's adaptation of an adaptive spec's scenario (its `[adaptation]`, checked where
/// it was read, so this refusal is never met by a file); `None` for a spec without unknowns.
fn adaptation_of(scenario: &Scenario) -> Result<Option<Adaptation>, ControlError> {
    let Some(settings) = scenario.adaptation() else {
        return Ok(None);
    };
    let adaptation = Adaptation::new(&settings.gains, &settings.initial)?;
    match &settings.projection {
        None => Ok(Some(adaptation)),
        Some(boxes) => {
            let (lo, hi): (Vec<f64>, Vec<f64>) = boxes.iter().map(|&[lo, hi]| (lo, hi)).unzip();
            adaptation.with_projection(&lo, &hi).map(Some)
        }
    }
}

/// The check of every run before any runs, then the runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// The checks of one run; with its law's horizon (the same law for every run, so the
    /// first run's check covers the others').
    Check {
        horizon: bool,
    },
    Run,
}

/// Checks or runs one law from x0, in the scenario's semantics.
fn run_law<L: Controller<N, Float = f64>, const N: usize>(
    scenario: &Scenario,
    law: Result<L, ControlError>,
    truth: &dyn Plant<N>,
    x0: &SVector<f64, N>,
    (pass, recording): (Pass, Recording),
) -> Result<Option<Run>, SimError> {
    let settings = scenario.run();
    let start = |error| SimError::Control { t: 0.0, error };
    let law = law.map_err(start)?;
    if let Pass::Check { horizon } = pass {
        // The errors carry their own times; `describe` names the key from the error.
        law.check_domain(0.0, x0).map_err(start)?;
        if horizon {
            law.check_horizon(settings.t_end).map_err(start)?;
        }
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
                recording,
                // The check pass checked it, for this law and t_end.
                horizon: Horizon::Checked,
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
                recording,
                record_every: settings.record_every,
                horizon: Horizon::Checked,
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
        self.signal.fill_jet(t, jet);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Silent;
    use backstep_runtime::sim::ActuatorSemantics;
    use backstep_runtime::trace::Summary;
    use std::path::Path;

    /// A sweep's runs keep no trace and evaluate only the law's command: every shipped
    /// scenario (tracking and barrier), in the sampled loop with either actuator and in
    /// continuous time, gives the summary the traced run gives, bit for bit, and the
    /// settling time its records give (the last record outside the band, 0 if none is).
    #[test]
    fn a_run_without_its_trace_has_the_traced_runs_summary() {
        let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let band = 0.02;
        let mut compared = 0;
        for entry in std::fs::read_dir(&scenarios).expect("the scenarios folder") {
            let path = entry.expect("an entry").path();
            // A block plant's loop records its trace or not from one computation
            // (`runtime/src/block_loop.rs`); this is the single-input loop's command path.
            let scenario = match crate::scenario::AnyScenario::load(&path) {
                Ok(crate::scenario::AnyScenario::Single(scenario)) => scenario,
                Ok(crate::scenario::AnyScenario::Block(_)) => continue,
                Err(e) => panic!("a shipped scenario loads: {e}"),
            };
            let variants = [
                scenario.clone(),
                scenario
                    .clone()
                    .with_actuator_semantics(ActuatorSemantics::Filter),
                scenario
                    .clone()
                    .with_semantics(Semantics::Continuous)
                    .expect("runs"),
            ];
            for (v, variant) in variants.into_iter().enumerate() {
                let traced = simulate(&variant, &Silent).expect("runs");
                let recording = Recording {
                    trace: false,
                    settling_band: Some(band),
                };
                let summarised = simulate_recording(&variant, &Silent, recording).expect("runs");
                for (full, bare) in traced.runs.iter().zip(&summarised.runs) {
                    let what = format!("{} {} (variant {v})", path.display(), full.name);
                    assert!(bare.run.trace.records.is_empty(), "{what}: no trace kept");
                    let records = full.run.trace.records.iter().rev();
                    let settled = { records }.find(|r| r.error.abs() > band);
                    let settled = settled.map_or(0.0, |r| r.t);
                    assert_eq!(bare.run.summary.settling_time, Some(settled), "{what}");
                    let bare = Summary {
                        settling_time: None,
                        ..bare.run.summary.clone()
                    };
                    assert_eq!(bare, full.run.summary, "{what}");
                    compared += 1;
                }
            }
        }
        assert!(compared >= 3 * 10, "every scenario's runs: {compared}");
    }
}
