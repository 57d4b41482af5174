//! Closed-loop simulation of plant plus controller, in continuous or sampled-data semantics.
//!
//! Continuous: the paper's idealised loop, (x, u) integrated together with the law evaluated
//! at every stage. Sampled: the deployable loop, where a [`SampledController`] reads x every
//! Ts, holds its input, and the plant is integrated accurately between samples.

use crate::actuator::{BoundedInput, HeldCommand};
use crate::controller::{Adaptation, At, Controller, SampleOutput, SampledController};
use crate::error::ControlError;
use crate::integrate::{IntegrationError, Stages, Tolerances, dormand_prince, landing_stage_times};
use crate::law::{Estimates, Interval, Plant};
use crate::real::Real;
use crate::trace::{Event, Instant, Recorder};
use core::cell::Cell;
use nalgebra::SVector;

/// What a continuous run does when it detects an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventPolicy {
    /// End the run at the event.
    Stop,
    /// Record the event and go on while the integrator can.
    Continue,
}

/// The integrator of a continuous run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Adaptive Dormand–Prince 5(4) with error control over (x, u).
    DormandPrince(Tolerances),
    /// Classical RK4 with a fixed step.
    Rk4 { step: f64 },
}

/// Settings of a continuous run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuousConfig {
    pub t_end: f64,
    pub method: Method,
    pub on_event: EventPolicy,
    /// Record at most one sample per this many seconds (every step still counts in the summary).
    pub record_interval: f64,
    /// What the run keeps of its instants besides the summary.
    pub recording: Recording,
    /// Whether the run checks its law's horizon before it starts.
    pub horizon: Horizon,
}

/// Whether a run checks its law's horizon ([`Controller::check_horizon`]: for the barrier
/// law, y_lo < y_d < y_hi on a grid over [0, t_end]) before it starts. The start itself (the
/// domain at (0, x0)) is always checked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Horizon {
    /// The run checks it (the default).
    #[default]
    Check,
    /// The caller has checked it for this law and t_end: the studio, whose runs of one law
    /// from several initial states share one check.
    Checked,
}

impl Horizon {
    /// The law's feasibility from x0 over [0, t_end], the horizon as this says.
    fn check<L: Controller<N>, const N: usize>(
        self,
        law: &L,
        x0: &SVector<L::Float, N>,
        t_end: L::Float,
    ) -> Result<(), ControlError<L::Float>> {
        match self {
            Horizon::Check => law.check_feasibility(x0, t_end),
            Horizon::Checked => law.check_domain(L::Float::ZERO, x0),
        }
    }
}

impl ContinuousConfig {
    /// Dormand–Prince at default tolerances, continuing past events, recording every 10 ms.
    pub fn new(t_end: f64) -> ContinuousConfig {
        ContinuousConfig {
            t_end,
            method: Method::DormandPrince(Tolerances::default()),
            on_event: EventPolicy::Continue,
            record_interval: 0.01,
            recording: Recording::default(),
            horizon: Horizon::Check,
        }
    }
}

/// What a run keeps besides its summary (defined with the recorder that keeps it).
pub use crate::trace::Recording;

/// What the held command drives between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ActuatorSemantics {
    /// The math note's loop: u_c is held on the physical actuator, and the plant and the
    /// actuator u' = p1 h(u) u_c - p1 p2 u are integrated together over the interval, so the
    /// plant sees u(t) move. The controller reads u with x at each sample.
    #[default]
    Physical,
    /// A software saturation filter: the controller advances its own actuator state by one
    /// bound-preserving backward-Euler step of Ts, and the plant sees that u through a
    /// zero-order hold, one sample behind.
    Filter,
}

/// Settings of a sampled run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledConfig {
    pub t_end: f64,
    /// What the held command drives: the physical actuator (default) or a software filter.
    pub actuator: ActuatorSemantics,
    /// Tolerances of the plant's integration between samples (its max step is capped at Ts).
    pub plant_tolerances: Tolerances,
    /// Record every this many samples (every sample still counts in the summary).
    pub record_every: usize,
    /// A stretch of at least this many consecutive clamped samples is recorded as a
    /// [`Event::CommandClamped`] event (every clamp still counts in the summary).
    pub clamp_event_samples: usize,
    /// What the run keeps of its instants besides the summary.
    pub recording: Recording,
    /// Whether the run checks its law's horizon before it starts.
    pub horizon: Horizon,
}

impl SampledConfig {
    /// Default tolerances, a record every 10 samples, and a clamp event after 100
    /// consecutive clamped samples (0.1 s at Ts = 1 ms).
    pub fn new(t_end: f64) -> SampledConfig {
        SampledConfig {
            t_end,
            actuator: ActuatorSemantics::Physical,
            plant_tolerances: Tolerances::default(),
            record_every: 10,
            clamp_event_samples: 100,
            recording: Recording::default(),
            horizon: Horizon::Check,
        }
    }
}

/// A finished run, as the simulations return it (defined with the trace it holds).
pub use crate::trace::Run;

/// Why a run could not be carried out.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The controller refused at time t.
    #[error("at t = {t}: {error}")]
    Control { t: f64, error: ControlError },
    /// A setting is out of range; `requirement` says what it must satisfy.
    #[error("{name} = {value} is out of range; it must satisfy {requirement}")]
    InvalidConfig {
        name: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// The run would need more of something than its documented limit allows.
    #[error(
        "the run would need {needed:.3e} {what}, more than {limit}, the limit; shorten the horizon or lengthen the step"
    )]
    TooMuchWork {
        what: &'static str,
        needed: f64,
        limit: usize,
    },
}

/// The most samples of a sampled run, steps of a fixed-step run, and records of any run.
pub const MAX_SAMPLES: usize = 10_000_000;
pub const MAX_RECORDS: usize = 1_000_000;

fn positive(name: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidConfig {
            name,
            value,
            requirement: "a finite number > 0",
        })
    }
}

/// Refuses work beyond a limit before it starts: `needed` may be a huge float.
fn within(what: &'static str, needed: f64, limit: usize) -> Result<(), SimError> {
    if needed <= limit as f64 {
        Ok(())
    } else {
        Err(SimError::TooMuchWork {
            what,
            needed,
            limit,
        })
    }
}

/// The integrator errors that are configuration or work errors; stalls are events (`None`).
fn integration_failure(error: IntegrationError) -> Option<SimError> {
    {
        match error {
            IntegrationError::InvalidTolerance {
                name,
                value,
                requirement,
            } => Some(SimError::InvalidConfig {
                name,
                value,
                requirement,
            }),
            IntegrationError::TooManySteps { .. } => Some(SimError::TooMuchWork {
                what: "integrator steps",
                needed: crate::integrate::MAX_STEPS as f64 + 1.0,
                limit: crate::integrate::MAX_STEPS,
            }),
            IntegrationError::Stalled { .. } | IntegrationError::NonFinite { .. } => None,
        }
    }
}

/// The number of samples that cover [0, t_end] with period Ts: t_end / Ts rounded up, where
/// a quotient within rounding of a whole number counts as that number (20 / 0.001 is 20,000
/// samples, not 20,001). The last interval is t_end - (samples - 1) Ts, at most Ts.
pub fn sample_count(t_end: f64, period: f64) -> f64 {
    let quotient = t_end / period;
    let nearest = quotient.round();
    if (quotient - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest.max(1.0)
    } else {
        quotient.ceil()
    }
}

/// The time a feasibility error names, for the run's error.
fn feasibility_time(error: &ControlError) -> f64 {
    match error {
        ControlError::InfeasibleReference { t, .. } | ControlError::OutputOutOfBounds { t, .. } => {
            *t
        }
        _ => 0.0,
    }
}

/// Simulates the continuous-time closed loop from (x0, u0) on [0, t_end].
///
/// Events (u crossing a bound, where h(u) = 0 and u_c is singular; the output leaving its
/// bounds; the integration stalling) are recorded with their times in the summary. A stall
/// always ends the run; other events end it under [`EventPolicy::Stop`].
pub fn simulate_continuous<L: Controller<N, Float = f64>, const N: usize>(
    law: &L,
    x0: SVector<f64, N>,
    u0: f64,
    config: &ContinuousConfig,
) -> Result<Run, SimError> {
    simulate_continuous_with_plant(law, law.plant(), x0, u0, config)
}

/// [`simulate_continuous`] with `truth` as the simulated plant, which may differ from the
/// law's design model (model mismatch): the law keeps computing with its own plant's
/// parameters while `truth`'s vector field moves the state.
pub fn simulate_continuous_with_plant<L: Controller<N, Float = f64>, const N: usize>(
    law: &L,
    truth: &dyn Plant<N>,
    x0: SVector<f64, N>,
    u0: f64,
    config: &ContinuousConfig,
) -> Result<Run, SimError> {
    check_continuous_config(config)?;
    crate::domain::input(law.actuator(), u0)
        .map_err(|error| SimError::Control { t: 0.0, error })?;
    (config.horizon)
        .check(law, &x0, config.t_end)
        .map_err(|error| SimError::Control {
            t: feasibility_time(&error),
            error,
        })?;
    let field = ContinuousField {
        law,
        truth,
        refusal: Cell::new(None),
    };
    let mut observer = ContinuousObserver::new(law, truth, config, x0, u0)?;
    // z = [x; u; theta_hat]: an adaptive law's estimates are integrated with the plant.
    let theta_hat = law.adaptation().map_or(&[][..], |a| a.initial());
    let mut z = pack(&x0, &[&[u0][..], theta_hat].concat());
    match config.method {
        Method::DormandPrince(tolerances) => {
            integrate_adaptively(&field, &mut observer, &mut z, config, tolerances)?;
        }
        Method::Rk4 { step } => integrate_fixed(&field, &mut observer, &mut z, config, step),
    }
    Ok(observer.recorder.finish(None))
}

/// The continuous run's settings, each within its range and its limit.
fn check_continuous_config(config: &ContinuousConfig) -> Result<(), SimError> {
    positive("t_end", config.t_end)?;
    positive("record_interval", config.record_interval)?;
    within(
        "records",
        config.t_end / config.record_interval,
        MAX_RECORDS,
    )?;
    match config.method {
        Method::DormandPrince(tolerances) => {
            validate(&tolerances)?;
            let max_step = tolerances.max_step.min(config.record_interval);
            within(
                "integrator steps",
                config.t_end / max_step,
                crate::integrate::MAX_STEPS,
            )
        }
        Method::Rk4 { step } => {
            positive("step", step)?;
            within("RK4 steps", config.t_end / step, MAX_SAMPLES)
        }
    }
}

/// The closed loop by Dormand–Prince, no step longer than the record interval; a stall or a
/// value that is not finite ends the run as a singular event.
fn integrate_adaptively<L: Controller<N, Float = f64>, const N: usize>(
    field: &ContinuousField<'_, L, N>,
    observer: &mut ContinuousObserver<'_, N>,
    z: &mut [f64],
    config: &ContinuousConfig,
    tolerances: Tolerances,
) -> Result<(), SimError> {
    let tolerances = Tolerances {
        max_step: tolerances.max_step.min(config.record_interval),
        ..tolerances
    };
    let result = dormand_prince(
        |t, z, dz| field.rate(t, z, dz),
        0.0,
        config.t_end,
        z,
        &tolerances,
        |t, z| observer.accept(field, t, z),
    );
    match result {
        Ok(_) => Ok(()),
        Err(IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t }) => {
            observer.recorder.event(Event::Singular {
                t,
                cause: field.refusal.get(),
            });
            Ok(())
        }
        Err(other) => integration_failure(other).map_or(Ok(()), Err),
    }
}

/// The closed loop by RK4 at a fixed step (the last one cut to end at t_end); a value that
/// is not finite ends the run as a singular event.
fn integrate_fixed<L: Controller<N, Float = f64>, const N: usize>(
    field: &ContinuousField<'_, L, N>,
    observer: &mut ContinuousObserver<'_, N>,
    z: &mut [f64],
    config: &ContinuousConfig,
    step: f64,
) {
    // Checked against MAX_SAMPLES, so the count fits.
    let steps = sample_count(config.t_end, step) as usize;
    let mut stages = Stages::new(z.len());
    for i in 0..steps {
        let t = i as f64 * step;
        let h = if i + 1 == steps {
            config.t_end - t
        } else {
            step
        };
        stages.rk4_step(|t, z, dz| field.rate(t, z, dz), t, z, h);
        if z.iter().any(|v| !v.is_finite()) {
            observer.recorder.event(Event::Singular {
                t: t + h,
                cause: field.refusal.get(),
            });
            break;
        }
        if !observer.accept(field, t + h, z) {
            break;
        }
    }
}

/// The continuous closed loop's vector field over z = [x; u] (and, for an adaptive law,
/// theta_hat after u: z = [x; u; theta_hat]), with the law's first refusal
/// since the last accepted step: a refused stage is a rejected trial step, and if the
/// integrator cannot get past it that refusal is the stall's cause (later refusals in the
/// same attempt are its echoes, a NaN stage state, say).
struct ContinuousField<'a, L, const N: usize> {
    law: &'a L,
    /// The simulated plant: the law's own, or a truth model that differs from it.
    truth: &'a dyn Plant<N>,
    refusal: Cell<Option<ControlError>>,
}

impl<L: Controller<N, Float = f64>, const N: usize> ContinuousField<'_, L, N> {
    fn rate(&self, t: f64, z: &[f64], dz: &mut [f64]) {
        let (x, rest) = unpack::<N>(z);
        let (u, theta_hat) = (rest[0], &rest[1..]);
        let at = At::new(t, &x, u).estimated(theta_hat, &mut dz[N + 1..]);
        match self.law.output(at) {
            Ok(out) => {
                if let Some(adaptation) = self.law.adaptation() {
                    adaptation.project_rate(theta_hat, &mut dz[N + 1..]);
                }
                dz[..N].copy_from_slice(self.truth.vector_field(&x, u).as_slice());
                dz[N] = self.law.actuator().rate(u, out.backstepping.u_c);
            }
            Err(error) => {
                if self.refusal.get().is_none() {
                    self.refusal.set(Some(error));
                }
                dz.fill(f64::NAN);
            }
        }
    }
}

/// What a continuous run has seen: its recorder and the last accepted (t, u), for crossing
/// times. A refusal of the law at an accepted step is recorded as the run's last event.
struct ContinuousObserver<'a, const N: usize> {
    config: &'a ContinuousConfig,
    recorder: Recorder<N>,
    previous: (f64, f64),
}

impl<'a, const N: usize> ContinuousObserver<'a, N> {
    /// Records the initial state.
    fn new<L: Controller<N, Float = f64>>(
        law: &L,
        truth: &dyn Plant<N>,
        config: &'a ContinuousConfig,
        x0: SVector<f64, N>,
        u0: f64,
    ) -> Result<Self, SimError> {
        let p = *law.actuator().params();
        let names = estimate_names(law);
        let mut recorder = Recorder::<N>::new(truth, names, p.bounds(), config.recording);
        let first = law
            .output(At::new(0.0, &x0, u0))
            .map_err(|error| SimError::Control { t: 0.0, error })?;
        recorder.observe(
            Instant {
                t: 0.0,
                x: &x0,
                u: u0,
                u_c: first.backstepping.u_c,
                u_c_requested: first.backstepping.u_c,
                out: &first,
                theta_hat: law.adaptation().map_or(&[][..], |a| a.initial()),
            },
            true,
        );
        Ok(ContinuousObserver {
            config,
            recorder,
            previous: (0.0, u0),
        })
    }

    /// Observes an accepted step; false ends the integration (an event under
    /// [`EventPolicy::Stop`], or the law's refusal).
    fn accept<L: Controller<N, Float = f64>>(
        &mut self,
        field: &ContinuousField<'_, L, N>,
        t: f64,
        z: &[f64],
    ) -> bool {
        field.refusal.set(None);
        let (x, rest) = unpack::<N>(z);
        let (u, theta_hat) = (rest[0], &rest[1..]);
        let mut rates = Estimates::from_slice(theta_hat);
        let at = At::new(t, &x, u).estimated(theta_hat, rates.as_mut_slice());
        let out = match field.law.output(at) {
            Ok(out) => out,
            // The run has started: the refusal is its last event, not a failure to run.
            Err(error) => {
                self.recorder.event(Event::Refused { t, error });
                return false;
            }
        };
        let record = t - self.recorder.last_record >= self.config.record_interval - 1e-12
            || t >= self.config.t_end;
        let mut events = Vec::new();
        events.extend(
            self.recorder
                .input_crossing(self.previous.0, self.previous.1, t, u),
        );
        events.extend(self.recorder.observe(
            Instant {
                t,
                x: &x,
                u,
                u_c: out.backstepping.u_c,
                u_c_requested: out.backstepping.u_c,
                out: &out,
                theta_hat,
            },
            record,
        ));
        self.previous = (t, u);
        let any = !events.is_empty();
        for e in events {
            self.recorder.event(e);
        }
        !(any && self.config.on_event == EventPolicy::Stop)
    }
}

/// z = [x; extra], the integrators' flat state.
fn pack<const N: usize>(x: &SVector<f64, N>, extra: &[f64]) -> Vec<f64> {
    x.iter().chain(extra).copied().collect()
}

/// The state x and the rest of a flat integrator state z = [x; rest].
fn unpack<const N: usize>(z: &[f64]) -> (SVector<f64, N>, &[f64]) {
    (SVector::from_column_slice(&z[..N]), &z[N..])
}

/// Tolerances checked, as a run's configuration error.
fn validate(tolerances: &Tolerances) -> Result<(), SimError> {
    tolerances.validate().map_err(|e| {
        integration_failure(e).unwrap_or(SimError::InvalidConfig {
            name: "tolerances",
            value: f64::NAN,
            requirement: "valid tolerances",
        })
    })
}

/// Simulates the sampled-data loop on exactly [0, t_end]: the controller reads x every Ts and
/// holds its input, and the plant is integrated with Dormand–Prince between samples. When
/// t_end is not a whole number of periods the last interval is shorter; Ts > t_end is an
/// error. The controller is reset first ([`SampledController::reset`]), so a reused
/// controller runs exactly as a new one would.
pub fn simulate_sampled<L: Controller<N, Float = f64>, const N: usize>(
    controller: &mut SampledController<L, N>,
    x0: SVector<f64, N>,
    config: &SampledConfig,
) -> Result<Run, SimError> {
    sampled(controller, Truth::Own(|c| c.law().plant()), x0, config)
}

/// [`simulate_sampled`] with `truth` as the simulated plant, which may differ from the law's
/// design model (model mismatch): the controller keeps computing with its own plant's
/// parameters while `truth`'s vector field moves the state between samples.
///
/// The controller may compute in `f32` (a law generated with `float = "f32"`): the plant
/// and the actuator are simulated in `f64`, and at each sample the controller reads the
/// time, the state and, in the physical semantics, u rounded to its type, as a
/// single-precision controller would; its command is widened exactly.
pub fn simulate_sampled_with_plant<L: Controller<N>, const N: usize>(
    controller: &mut SampledController<L, N>,
    truth: &dyn Plant<N>,
    x0: SVector<f64, N>,
    config: &SampledConfig,
) -> Result<Run, SimError> {
    sampled(controller, Truth::Given(truth), x0, config)
}

/// The simulated plant of a sampled run.
enum Truth<'a, L: Controller<N>, const N: usize> {
    /// A plant of the caller's (a model mismatch, or an f64 plant for an f32 law).
    Given(&'a dyn Plant<N>),
    /// The law's own, which only a law in `f64` has to give, so only the entry points
    /// that take such laws make this: the plant is read from the controller when needed,
    /// as the controller is borrowed mutably between samples.
    Own(fn(&SampledController<L, N>) -> &dyn Plant<N>),
}

impl<L: Controller<N>, const N: usize> Clone for Truth<'_, L, N> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<L: Controller<N>, const N: usize> Copy for Truth<'_, L, N> {}

impl<'a, L: Controller<N>, const N: usize> Truth<'a, L, N> {
    /// The simulated plant, given the controller.
    fn plant<'c>(self, controller: &'c SampledController<L, N>) -> &'c dyn Plant<N>
    where
        'a: 'c,
    {
        match self {
            Truth::Given(plant) => plant,
            Truth::Own(own) => own(controller),
        }
    }
}

/// The sampled loop, with `truth` the simulated plant: its settings checked and the
/// controller reset, then one sample at a time (the controller reads, the recorder records,
/// the plant moves to the next sample), then the state at the end.
fn sampled<L: Controller<N>, const N: usize>(
    controller: &mut SampledController<L, N>,
    truth: Truth<'_, L, N>,
    x0: SVector<f64, N>,
    config: &SampledConfig,
) -> Result<Run, SimError> {
    let plan = SamplePlan::new(controller.period().to_f64(), config)?;
    controller.reset();
    check_feasible(controller, &x0, (config.t_end, config.horizon))?;
    let actuator = controller.law().actuator().widen();
    let mut recorder = Recorder::<N>::new(
        truth.plant(controller),
        estimate_names(controller.law()),
        actuator.params().bounds(),
        config.recording,
    );
    let mut clamped_run = ClampedStretch::default();
    let mut input = PhysicalInput::<N>::new(
        &actuator,
        controller.xi().to_f64(),
        controller.u().to_f64(),
        config.actuator,
    )?;
    let mut x = x0;
    let stop = |recorder: Recorder<N>, controller: &SampledController<L, N>| {
        recorder.finish(Some(controller.stats().widen()))
    };
    for k in 0..plan.samples {
        let (t, t_next) = plan.interval(k);
        let how = (config.actuator, config.recording.trace);
        // The estimates this sample's law is evaluated at, before the sample advances them.
        let theta_hat = widened(controller.estimates());
        let out = match read_sample(controller, &input, how, (t, t_next), &x) {
            Ok(out) => out,
            Err(error) if k == 0 && !matches!(error, ControlError::OutputOutOfBounds { .. }) => {
                return Err(SimError::Control { t, error });
            }
            Err(error) => {
                let t = refused(&mut recorder, error, t);
                clamped_run.close(&mut recorder, t, config.clamp_event_samples);
                return Ok(stop(recorder, controller));
            }
        };
        if out.clamped {
            clamped_run.extend(t);
        } else {
            clamped_run.close(&mut recorder, t, config.clamp_event_samples);
        }
        // The summary's u_min and u_max are taken here, at the samples, and that is exact in
        // both semantics: with u_c held the physical actuator is a scalar autonomous ODE, so u
        // moves monotonically over each interval and its extremes lie at the interval's ends
        // (tests/sampled_physical.rs checks this against dense samples); the filter's u is
        // constant over each interval.
        let now = Instant {
            t,
            x: &x,
            u: out.u,
            u_c: out.u_c,
            u_c_requested: out.u_c_requested,
            out: &out.signals,
            theta_hat: theta_hat.as_slice(),
        };
        if let Some(e) = recorder.observe(now, k % config.record_every == 0) {
            recorder.event(e);
        }
        let plant: &dyn Plant<N> = truth.plant(controller);
        let moved = input.advance(plant, &mut x, (t, t_next), &out, &plan.tolerances);
        match moved {
            Ok(_) => {}
            Err(IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t }) => {
                recorder.event(Event::Singular { t, cause: None });
                clamped_run.close(&mut recorder, t, config.clamp_event_samples);
                return Ok(stop(recorder, controller));
            }
            Err(other) => integration_failure(other).map_or(Ok(()), Err)?,
        }
    }
    clamped_run.close(&mut recorder, config.t_end, config.clamp_event_samples);
    Ok(record_the_end(controller, recorder, &x, &input, config))
}

/// A sample the controller refused, once the run has started (or the output found outside
/// its bounds at any sample), as the run's last event. The output can leave its bounds
/// between samples; the sample that finds it outside (the controller's own domain check)
/// records the violation and ends the run, since the barrier law is undefined there. Any
/// other refusal is the run's last event, not a failure to run. Returns the event's time.
fn refused<const N: usize>(recorder: &mut Recorder<N>, error: ControlError, t: f64) -> f64 {
    match error {
        ControlError::OutputOutOfBounds { t, y, y_lo, y_hi } => {
            let bounds = Interval { lo: y_lo, hi: y_hi };
            recorder.event(Event::output_crossed(t, y, bounds));
            recorder.summary.observe_margin(y_hi - y, y - y_lo);
            t
        }
        error => {
            recorder.event(Event::Refused { t, error });
            t
        }
    }
}

/// A sampled run's samples and the plant's tolerances, from its checked settings.
struct SamplePlan {
    period: f64,
    t_end: f64,
    samples: usize,
    /// The plant's tolerances, their step limits fitted to Ts.
    tolerances: Tolerances,
}

impl SamplePlan {
    fn new(period: f64, config: &SampledConfig) -> Result<SamplePlan, SimError> {
        positive("t_end", config.t_end)?;
        if period > config.t_end {
            return Err(SimError::InvalidConfig {
                name: "Ts",
                value: period,
                requirement: "Ts <= t_end, so the run has at least one full sample",
            });
        }
        if config.record_every == 0 {
            return Err(SimError::InvalidConfig {
                name: "record_every",
                value: 0.0,
                requirement: "record_every >= 1",
            });
        }
        if config.clamp_event_samples == 0 {
            return Err(SimError::InvalidConfig {
                name: "clamp_event_samples",
                value: 0.0,
                requirement: "clamp_event_samples >= 1",
            });
        }
        // The user's tolerances are checked as given, before the step limits are fitted to Ts.
        validate(&config.plant_tolerances)?;
        let samples = sample_count(config.t_end, period);
        within("samples", samples, MAX_SAMPLES)?;
        within("records", samples / config.record_every as f64, MAX_RECORDS)?;
        Ok(SamplePlan {
            period,
            t_end: config.t_end,
            // Checked against MAX_SAMPLES, so the count fits.
            samples: samples as usize,
            tolerances: Tolerances {
                max_step: config.plant_tolerances.max_step.min(period),
                min_step: config.plant_tolerances.min_step.min(period),
                ..config.plant_tolerances
            },
        })
    }

    /// Sample k's interval [t_k, t_{k+1}]: t_k = k Ts formed afresh (no drifting sum), the
    /// last ending at t_end.
    fn interval(&self, k: usize) -> (f64, f64) {
        let t = k as f64 * self.period;
        let t_next = if k + 1 == self.samples {
            self.t_end
        } else {
            (k + 1) as f64 * self.period
        };
        (t, t_next)
    }
}

/// The law's feasibility over the horizon from x0, in its own float type.
fn check_feasible<L: Controller<N>, const N: usize>(
    controller: &SampledController<L, N>,
    x0: &SVector<f64, N>,
    (t_end, horizon): (f64, Horizon),
) -> Result<(), SimError> {
    let narrow = L::Float::from_f64;
    horizon
        .check(controller.law(), &x0.map(narrow), narrow(t_end))
        .map_err(|error| {
            let error = error.widen();
            SimError::Control {
                t: feasibility_time(&error),
                error,
            }
        })
}

/// The input the plant sees in the sampled loop.
///
/// In the physical semantics, the actuator's state: for gamma = 2 it is u itself, advanced
/// over each interval by its exact flow (`HeldCommand`), and the plant is integrated against
/// that u(t) alone; otherwise it is w, the coordinate that keeps every stage of the coupled
/// integration inside Theorem 1's interval. The filter semantics keeps u inside the
/// controller instead, held over each interval.
struct PhysicalInput<const N: usize> {
    actuator: crate::actuator::Actuator,
    bounded: BoundedInput,
    semantics: ActuatorSemantics,
    closed_form: bool,
    u: f64,
    w: f64,
    /// The integrator's storage, reused by every interval (a sample allocates nothing): for
    /// x alone in arrays, and for x with w where the actuator is integrated with the plant.
    plant: Stages<[f64; N]>,
    coupled: (Vec<f64>, Stages),
}

impl<const N: usize> PhysicalInput<N> {
    /// The input of a plant of order `N`.
    fn new(
        actuator: &crate::actuator::Actuator,
        xi: f64,
        u0: f64,
        semantics: ActuatorSemantics,
    ) -> Result<PhysicalInput<N>, SimError> {
        let bounded = BoundedInput::new(actuator, xi);
        let closed_form = HeldCommand::applies_to(actuator);
        let w = match semantics {
            ActuatorSemantics::Physical if !closed_form => bounded
                .coordinate(u0)
                .map_err(|error| SimError::Control { t: 0.0, error })?,
            _ => 0.0,
        };
        let coupled = semantics == ActuatorSemantics::Physical && !closed_form;
        let length = if coupled { N + 1 } else { 0 };
        Ok(PhysicalInput {
            actuator: *actuator,
            bounded,
            semantics,
            closed_form,
            u: u0,
            w,
            plant: Stages::fixed(),
            coupled: (vec![0.0; length], Stages::new(length)),
        })
    }

    /// The physical actuator's u now.
    fn state(&self) -> f64 {
        if self.closed_form {
            self.u
        } else {
            self.bounded.input(self.w)
        }
    }

    /// Moves the plant (and the physical actuator) over [t, t_next] under the sample's
    /// command: against the actuator's exact flow, with the actuator in its bounded
    /// coordinate, or with the filter's u held.
    fn advance(
        &mut self,
        plant: &dyn Plant<N>,
        x: &mut SVector<f64, N>,
        (t, t_next): (f64, f64),
        out: &SampleOutput<N>,
        tolerances: &Tolerances,
    ) -> Result<(), IntegrationError> {
        let (u, u_c) = (out.u, out.u_c);
        let flow = match self.semantics {
            ActuatorSemantics::Physical => {
                HeldCommand::new(&self.actuator, self.bounded.interval(), self.u, u_c)
            }
            ActuatorSemantics::Filter => None,
        };
        let flow = flow.as_ref();
        let PhysicalInput {
            actuator,
            bounded,
            plant: stages,
            coupled: (z, coupled),
            ..
        } = self;
        let interval = Interval { lo: t, hi: t_next };
        match (self.semantics, flow) {
            (ActuatorSemantics::Physical, Some(flow)) => {
                // Against the exact flow, the field at the sample's start is the last
                // sample's at its end (the same x, and u where the last flow left it), so the
                // integrator carries that stage over; the others change with the command.
                // Most samples take one step, at these times: the flow at its stages is
                // computed first, from two exponentials, independent of the plant.
                let after = flow.start() == self.u;
                let times = landing_stage_times(t, t_next);
                let inputs = flow.at_dormand_prince_stages(t_next - t);
                let field = |s, z: &[f64], dz: &mut [f64]| {
                    let u = match times.iter().position(|&time| time == s) {
                        Some(stage) => inputs[stage],
                        None => flow.at(s - t),
                    };
                    plant.vector_field_into(z, u, dz);
                };
                let result = over(stages, field, x.as_mut_slice(), interval, tolerances, after);
                // u at t_next, as the last stage saw it: where the next sample starts.
                self.u = inputs[6];
                result
            }
            (ActuatorSemantics::Physical, None) => {
                z[..N].copy_from_slice(x.as_slice());
                z[N] = self.w;
                let field = |_, z: &[f64], dz: &mut [f64]| {
                    let (x, rest) = unpack::<N>(z);
                    let (u, w_rate) = bounded.input_and_rate(actuator, rest[0], u_c);
                    dz[..N].copy_from_slice(plant.vector_field(&x, u).as_slice());
                    dz[N] = w_rate;
                };
                let result = over(coupled, field, z, interval, tolerances, false);
                self.w = z[N];
                *x = unpack::<N>(z).0;
                result
            }
            (ActuatorSemantics::Filter, _) => {
                let field = |_, z: &[f64], dz: &mut [f64]| plant.vector_field_into(z, u, dz);
                over(stages, field, x.as_mut_slice(), interval, tolerances, false)
            }
        }
    }
}

/// z moved over one sample's interval by the adaptive integrator, its first stage carried
/// over from the last interval when `after` says the field allows it.
fn over<B: AsRef<[f64]> + AsMut<[f64]>>(
    stages: &mut Stages<B>,
    field: impl Fn(f64, &[f64], &mut [f64]),
    z: &mut [f64],
    Interval { lo: t, hi: t_next }: Interval,
    tolerances: &Tolerances,
    after: bool,
) -> Result<(), IntegrationError> {
    let result = if after {
        stages.dormand_prince_after(field, t, t_next, z, tolerances, |_, _| true)
    } else {
        stages.dormand_prince(field, t, t_next, z, tolerances, |_, _| true)
    };
    result.map(|_| ())
}

/// One sample: the controller reads t, x and (physically) u in its own float type and
/// commands; its output widened, with the physical actuator's own state as u.
fn read_sample<L: Controller<N>, const N: usize>(
    controller: &mut SampledController<L, N>,
    input: &PhysicalInput<N>,
    (semantics, trace): (ActuatorSemantics, bool),
    (t, t_next): (f64, f64),
    x: &SVector<f64, N>,
) -> Result<SampleOutput<N>, ControlError> {
    let narrow = L::Float::from_f64;
    let (t_read, x_read) = (narrow(t), x.map(narrow));
    let u_read = narrow(input.state());
    // The interval in the controller's type, at most its own period.
    let dt = narrow(t_next - t).min(controller.period());
    let sample = match (semantics, trace) {
        (ActuatorSemantics::Physical, true) => controller.command_for(t_read, &x_read, u_read, dt),
        (ActuatorSemantics::Physical, false) => {
            controller.command_summary_for(t_read, &x_read, u_read, dt)
        }
        (ActuatorSemantics::Filter, true) => controller.step_for(t_read, &x_read, dt),
        (ActuatorSemantics::Filter, false) => controller.step_summary_for(t_read, &x_read, dt),
    };
    let mut out = sample.map_err(ControlError::widen)?.widen();
    // The physical actuator's own state is what is recorded, not the controller's reading
    // of it: the same for an f64 controller, rounded for an f32 one.
    if matches!(semantics, ActuatorSemantics::Physical) {
        out.u = input.state();
    }
    Ok(out)
}

/// The state at the end, with the input the controller would apply next, recorded; the
/// finished run.
fn record_the_end<L: Controller<N>, const N: usize>(
    controller: &SampledController<L, N>,
    mut recorder: Recorder<N>,
    x: &SVector<f64, N>,
    input: &PhysicalInput<N>,
    config: &SampledConfig,
) -> Run {
    let narrow = L::Float::from_f64;
    let t = config.t_end;
    let u = match config.actuator {
        ActuatorSemantics::Physical => input.state(),
        ActuatorSemantics::Filter => controller.u().to_f64(),
    };
    let xi = controller.xi().to_f64();
    let estimates = controller.estimates();
    let mut rates = Estimates::from_slice(estimates);
    let law = controller.law();
    let (x_read, rates) = (x.map(narrow), rates.as_mut_slice());
    match law.output(At::new(narrow(t), &x_read, narrow(u)).estimated(estimates, rates)) {
        Ok(out) => {
            let out = out.widen();
            let applied = out.backstepping.u_c.clamp(-xi, xi);
            let theta_hat = widened(estimates);
            let now = Instant {
                t,
                x,
                u,
                u_c: applied,
                u_c_requested: out.backstepping.u_c,
                out: &out,
                theta_hat: theta_hat.as_slice(),
            };
            if let Some(e) = recorder.observe(now, true) {
                recorder.event(e);
            }
        }
        Err(error) => recorder.event(Event::Refused {
            t,
            error: error.widen(),
        }),
    }
    recorder.finish(Some(controller.stats().widen()))
}

/// A controller's estimates in f64, exactly (none for a known plant's law).
fn widened<T: Real>(estimates: &[T]) -> Estimates {
    Estimates::from_slice(estimates).widen()
}

/// A run of consecutive clamped samples, reported as one event when it is long enough.
#[derive(Default)]
struct ClampedStretch {
    start: Option<f64>,
    samples: u64,
}

impl ClampedStretch {
    fn extend(&mut self, t: f64) {
        self.start.get_or_insert(t);
        self.samples += 1;
    }

    /// Ends the stretch at `t`, recording it if it lasted `threshold` samples or more.
    fn close<const N: usize>(&mut self, recorder: &mut Recorder<N>, t: f64, threshold: usize) {
        if let Some(start) = self.start.take()
            && self.samples >= threshold as u64
        {
            recorder.event(Event::CommandClamped {
                t: start,
                t_end: t,
                samples: self.samples,
            });
        }
        self.samples = 0;
    }
}

/// The names of a law's unknowns, for its trace's estimate columns (none for a known plant).
fn estimate_names<L: Controller<N>, const N: usize>(law: &L) -> Vec<String> {
    let count = law.adaptation().map_or(0, Adaptation::count);
    (0..count)
        .map(|k| law.estimate_name(k).to_owned())
        .collect()
}
