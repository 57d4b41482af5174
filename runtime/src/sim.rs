//! Closed-loop simulation of plant plus controller, in continuous or sampled-data semantics.
//!
//! Continuous: the paper's idealised loop, (x, u) integrated together with the law evaluated
//! at every stage. Sampled: the deployable loop, where a [`SampledController`] reads x every
//! Ts, holds its input, and the plant is integrated accurately between samples.

use crate::actuator::BoundedInput;
use crate::controller::{Law, LawOutput, SampledController};
use crate::error::ControlError;
use crate::integrate::{IntegrationError, Tolerances, dormand_prince, rk4_step};
use crate::law::Plant;
use crate::trace::{Event, Record, Summary, SummaryBuilder, Trace};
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
}

impl ContinuousConfig {
    /// Dormand–Prince at default tolerances, continuing past events, recording every 10 ms.
    pub fn new(t_end: f64) -> ContinuousConfig {
        ContinuousConfig {
            t_end,
            method: Method::DormandPrince(Tolerances::default()),
            on_event: EventPolicy::Continue,
            record_interval: 0.01,
        }
    }
}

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
        }
    }
}

/// A finished run: its trace and its summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub trace: Trace,
    pub summary: Summary,
}

/// Why a run could not be carried out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimError {
    /// The controller refused at time t.
    Control { t: f64, error: ControlError },
    /// A setting is out of range; `requirement` says what it must satisfy.
    InvalidConfig {
        name: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// The run would need more of something than its documented limit allows.
    TooMuchWork {
        what: &'static str,
        needed: f64,
        limit: usize,
    },
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Control { t, error } => write!(f, "at t = {t}: {error}"),
            SimError::InvalidConfig {
                name,
                value,
                requirement,
            } => write!(
                f,
                "{name} = {value} is out of range; it must satisfy {requirement}"
            ),
            SimError::TooMuchWork {
                what,
                needed,
                limit,
            } => write!(
                f,
                "the run would need {needed:.3e} {what}, more than {limit}, the limit; shorten the horizon or lengthen the step"
            ),
        }
    }
}

impl std::error::Error for SimError {}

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

/// The closed loop at one instant, as a recorder sees it.
struct Instant<'a, const N: usize> {
    t: f64,
    x: &'a SVector<f64, N>,
    u: f64,
    /// The command applied.
    uc: f64,
    /// The command the law asked for.
    uc_requested: f64,
    out: &'a LawOutput<N>,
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

/// Records and summarises a run, step by step.
struct Recorder<const N: usize> {
    trace: Trace,
    summary: SummaryBuilder,
    input_bounds: (f64, f64),
    output_inside: bool,
    last_record: f64,
}

impl<const N: usize> Recorder<N> {
    fn new<P: Plant<N>>(input_bounds: (f64, f64)) -> Recorder<N> {
        Recorder {
            trace: Trace {
                state_names: P::STATE_NAMES.iter().map(|s| s.to_string()).collect(),
                records: Vec::new(),
            },
            summary: SummaryBuilder::new(input_bounds),
            input_bounds,
            output_inside: true,
            last_record: f64::NEG_INFINITY,
        }
    }

    /// Observes one instant; records it if `record`. Returns the output-bound event, if any.
    fn observe(&mut self, now: Instant<'_, N>, record: bool) -> Option<Event> {
        let Instant {
            t,
            x,
            u,
            uc,
            uc_requested,
            out,
        } = now;
        let y = x[0];
        let error = y - out.yd;
        let margins = out.output_bounds.map(|(lo, hi)| (hi - y, y - lo));
        self.summary.observe(t, u, uc, error, margins);
        if record {
            self.last_record = t;
            self.trace.records.push(Record {
                t,
                x: x.iter().copied().collect(),
                yd: out.yd,
                u,
                uc,
                uc_requested,
                error,
                v: out.v,
                v_dot: out.v_dot,
                phi: out.phi.iter().copied().collect(),
                eta: out.eta.iter().copied().collect(),
                margins,
                bounds: out.output_bounds,
            });
        }
        let (lo, hi) = out.output_bounds?;
        let inside = y > lo && y < hi;
        let crossed = self.output_inside && !inside;
        self.output_inside = inside;
        crossed.then_some(Event::OutputBoundCrossed {
            t,
            y,
            bound: if y >= hi { hi } else { lo },
        })
    }

    /// The input-bound crossing between two consecutive states of u, at an interpolated time.
    fn input_crossing(&self, t0: f64, u0: f64, t1: f64, u1: f64) -> Option<Event> {
        let (lo, hi) = self.input_bounds;
        [hi, lo].into_iter().find_map(|bound| {
            let before = u0 - bound;
            let after = u1 - bound;
            (before.signum() != after.signum() || after == 0.0).then(|| {
                let fraction = if u1 != u0 {
                    (bound - u0) / (u1 - u0)
                } else {
                    1.0
                };
                Event::InputBoundCrossed {
                    t: t0 + fraction.clamp(0.0, 1.0) * (t1 - t0),
                    u: u1,
                    bound,
                }
            })
        })
    }

    fn event(&mut self, event: Event) {
        self.summary.event(event);
    }

    fn finish(self, clamps: Option<crate::controller::ClampStats>) -> Run {
        Run {
            trace: self.trace,
            summary: self.summary.finish(clamps),
        }
    }
}

/// Simulates the continuous-time closed loop from (x0, u0) on [0, t_end].
///
/// Events (u crossing a bound, where h(u) = 0 and u_c is singular; the output leaving its
/// bounds; the integration stalling) are recorded with their times in the summary. A stall
/// always ends the run; other events end it under [`EventPolicy::Stop`].
pub fn simulate_continuous<L: Law<N>, const N: usize>(
    law: &L,
    x0: SVector<f64, N>,
    u0: f64,
    config: &ContinuousConfig,
) -> Result<Run, SimError> {
    positive("t_end", config.t_end)?;
    positive("record_interval", config.record_interval)?;
    within(
        "records",
        config.t_end / config.record_interval,
        MAX_RECORDS,
    )?;
    match config.method {
        Method::DormandPrince(tolerances) => {
            tolerances.validate().map_err(|e| {
                integration_failure(e).unwrap_or(SimError::InvalidConfig {
                    name: "tolerances",
                    value: f64::NAN,
                    requirement: "valid tolerances",
                })
            })?;
            let max_step = tolerances.max_step.min(config.record_interval);
            within(
                "integrator steps",
                config.t_end / max_step,
                crate::integrate::MAX_STEPS,
            )?;
        }
        Method::Rk4 { step } => {
            positive("step", step)?;
            within("RK4 steps", config.t_end / step, MAX_SAMPLES)?;
        }
    }
    crate::domain::input(law.actuator(), u0)
        .map_err(|error| SimError::Control { t: 0.0, error })?;
    law.check_feasibility(&x0, config.t_end)
        .map_err(|error| SimError::Control {
            t: feasibility_time(&error),
            error,
        })?;
    let p = *law.actuator().params();
    let mut recorder = Recorder::<N>::new::<L::Plant>((p.u_min, p.u_max));
    // The law's first refusal since the last accepted step: a refused stage is a rejected
    // trial step, and if the integrator cannot get past it that refusal is the stall's
    // cause. Later refusals in the same attempt are its echoes (a NaN stage state, say).
    let last_refusal: std::cell::Cell<Option<ControlError>> = std::cell::Cell::new(None);
    let rhs = |t: f64, z: &[f64], dz: &mut [f64]| {
        let x = SVector::<f64, N>::from_column_slice(&z[..N]);
        let u = z[N];
        match law.evaluate(t, &x, u) {
            Ok(out) => {
                dz[..N].copy_from_slice(law.plant().vector_field(&x, u).as_slice());
                dz[N] = law.actuator().rate(u, out.uc);
            }
            Err(error) => {
                if last_refusal.get().is_none() {
                    last_refusal.set(Some(error));
                }
                dz.fill(f64::NAN);
            }
        }
    };
    let mut z: Vec<f64> = x0.iter().copied().chain([u0]).collect();
    let first = law
        .evaluate(0.0, &x0, u0)
        .map_err(|error| SimError::Control { t: 0.0, error })?;
    recorder.observe(
        Instant {
            t: 0.0,
            x: &x0,
            u: u0,
            uc: first.uc,
            uc_requested: first.uc,
            out: &first,
        },
        true,
    );
    let mut previous = (0.0, u0);
    let mut on_step = |t: f64, z: &[f64], recorder: &mut Recorder<N>| -> Result<bool, SimError> {
        last_refusal.set(None);
        let x = SVector::<f64, N>::from_column_slice(&z[..N]);
        let u = z[N];
        let out = law
            .evaluate(t, &x, u)
            .map_err(|error| SimError::Control { t, error })?;
        let record =
            t - recorder.last_record >= config.record_interval - 1e-12 || t >= config.t_end;
        let mut events = Vec::new();
        events.extend(recorder.input_crossing(previous.0, previous.1, t, u));
        events.extend(recorder.observe(
            Instant {
                t,
                x: &x,
                u,
                uc: out.uc,
                uc_requested: out.uc,
                out: &out,
            },
            record,
        ));
        previous = (t, u);
        let any = !events.is_empty();
        for e in events {
            recorder.event(e);
        }
        Ok(!(any && config.on_event == EventPolicy::Stop))
    };
    match config.method {
        Method::DormandPrince(tolerances) => {
            let tolerances = Tolerances {
                max_step: tolerances.max_step.min(config.record_interval),
                ..tolerances
            };
            let mut step_error = None;
            let result =
                dormand_prince(
                    rhs,
                    0.0,
                    config.t_end,
                    &mut z,
                    &tolerances,
                    |t, z| match on_step(t, z, &mut recorder) {
                        Ok(go_on) => go_on,
                        Err(e) => {
                            step_error = Some(e);
                            false
                        }
                    },
                );
            if let Some(e) = step_error {
                return Err(e);
            }
            match result {
                Ok(_) => {}
                Err(IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t }) => {
                    recorder.event(Event::Singular {
                        t,
                        cause: last_refusal.get(),
                    });
                }
                Err(other) => {
                    if let Some(error) = integration_failure(other) {
                        return Err(error);
                    }
                }
            }
        }
        Method::Rk4 { step } => {
            // Checked against MAX_SAMPLES above, so the count fits.
            let steps = sample_count(config.t_end, step) as usize;
            for i in 0..steps {
                let t = i as f64 * step;
                let h = if i + 1 == steps {
                    config.t_end - t
                } else {
                    step
                };
                rk4_step(rhs, t, &mut z, h);
                if z.iter().any(|v| !v.is_finite()) {
                    recorder.event(Event::Singular {
                        t: t + h,
                        cause: last_refusal.get(),
                    });
                    break;
                }
                if !on_step(t + h, &z, &mut recorder)? {
                    break;
                }
            }
        }
    }
    Ok(recorder.finish(None))
}

/// Simulates the sampled-data loop on exactly [0, t_end]: the controller reads x every Ts and
/// holds its input, and the plant is integrated with Dormand–Prince between samples. When
/// t_end is not a whole number of periods the last interval is shorter; Ts > t_end is an
/// error. The controller is reset first ([`SampledController::reset`]), so a reused
/// controller runs exactly as a new one would.
pub fn simulate_sampled<L: Law<N>, const N: usize>(
    controller: &mut SampledController<L, N>,
    x0: SVector<f64, N>,
    config: &SampledConfig,
) -> Result<Run, SimError> {
    positive("t_end", config.t_end)?;
    let period = controller.period();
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
    config.plant_tolerances.validate().map_err(|e| {
        integration_failure(e).unwrap_or(SimError::InvalidConfig {
            name: "plant_tolerances",
            value: f64::NAN,
            requirement: "valid tolerances",
        })
    })?;
    let samples = sample_count(config.t_end, period);
    within("samples", samples, MAX_SAMPLES)?;
    within("records", samples / config.record_every as f64, MAX_RECORDS)?;
    // Checked against MAX_SAMPLES, so the count fits.
    let samples = samples as usize;
    let tolerances = Tolerances {
        max_step: config.plant_tolerances.max_step.min(period),
        min_step: config.plant_tolerances.min_step.min(period),
        ..config.plant_tolerances
    };
    controller.reset();
    controller
        .law()
        .check_feasibility(&x0, config.t_end)
        .map_err(|error| SimError::Control {
            t: feasibility_time(&error),
            error,
        })?;
    let actuator = *controller.law().actuator();
    let p = *actuator.params();
    let mut recorder = Recorder::<N>::new::<L::Plant>((p.u_min, p.u_max));
    let mut clamped_run = ClampedStretch::default();
    let mut x = x0;
    // The physical actuator's state, in the coordinate that keeps every stage inside
    // Theorem 1's interval; the filter semantics keeps u inside the controller instead.
    let bounded = BoundedInput::new(&actuator, controller.xi());
    let mut w = match config.actuator {
        ActuatorSemantics::Physical => bounded
            .coordinate(controller.u())
            .map_err(|error| SimError::Control { t: 0.0, error })?,
        ActuatorSemantics::Filter => 0.0,
    };
    for k in 0..samples {
        let t = k as f64 * period;
        let t_next = if k + 1 == samples {
            config.t_end
        } else {
            (k + 1) as f64 * period
        };
        let sample = match config.actuator {
            ActuatorSemantics::Physical => controller.command(t, &x, bounded.input(w)),
            ActuatorSemantics::Filter => controller.step_for(t, &x, (t_next - t).min(period)),
        };
        let out = match sample {
            Ok(out) => out,
            // The output can leave its bounds between samples; the sample that finds it
            // outside (the controller's own domain check) records the violation and ends the
            // run, since the barrier law is undefined there.
            Err(ControlError::OutputOutOfBounds { t, y, y_lo, y_hi }) => {
                recorder.event(Event::OutputBoundCrossed {
                    t,
                    y,
                    bound: if y >= y_hi { y_hi } else { y_lo },
                });
                recorder.summary.observe_margin(y_hi - y, y - y_lo);
                clamped_run.close(&mut recorder, t, config.clamp_event_samples);
                return Ok(recorder.finish(Some(controller.stats())));
            }
            Err(error) => return Err(SimError::Control { t, error }),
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
            uc: out.uc,
            uc_requested: out.uc_requested,
            out: &out.signals,
        };
        if let Some(e) = recorder.observe(now, k % config.record_every == 0) {
            recorder.event(e);
        }
        let plant = controller.law().plant();
        let (u, uc) = (out.u, out.uc);
        let integrated = match config.actuator {
            // The plant and the actuator together, the actuator in its bounded coordinate.
            ActuatorSemantics::Physical => {
                let mut z: Vec<f64> = x.iter().copied().chain([w]).collect();
                let result = dormand_prince(
                    |_, z, dz| {
                        let x = SVector::<f64, N>::from_column_slice(&z[..N]);
                        let u = bounded.input(z[N]);
                        dz[..N].copy_from_slice(plant.vector_field(&x, u).as_slice());
                        dz[N] = bounded.rate(&actuator, z[N], uc);
                    },
                    t,
                    t_next,
                    &mut z,
                    &tolerances,
                    |_, _| true,
                );
                x = SVector::from_column_slice(&z[..N]);
                w = z[N];
                result
            }
            // The plant alone, with the filter's u held.
            ActuatorSemantics::Filter => {
                let mut z: Vec<f64> = x.iter().copied().collect();
                let result = dormand_prince(
                    |_, z, dz| {
                        let x = SVector::<f64, N>::from_column_slice(z);
                        dz.copy_from_slice(plant.vector_field(&x, u).as_slice());
                    },
                    t,
                    t_next,
                    &mut z,
                    &tolerances,
                    |_, _| true,
                );
                x = SVector::from_column_slice(&z);
                result
            }
        };
        match integrated {
            Ok(_) => {}
            Err(IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t }) => {
                recorder.event(Event::Singular { t, cause: None });
                clamped_run.close(&mut recorder, t, config.clamp_event_samples);
                return Ok(recorder.finish(Some(controller.stats())));
            }
            Err(other) => {
                if let Some(error) = integration_failure(other) {
                    return Err(error);
                }
            }
        }
    }
    // The state at the end, with the input the controller would apply next.
    let t = config.t_end;
    clamped_run.close(&mut recorder, t, config.clamp_event_samples);
    let u = match config.actuator {
        ActuatorSemantics::Physical => bounded.input(w),
        ActuatorSemantics::Filter => controller.u(),
    };
    let out = controller
        .law()
        .evaluate(t, &x, u)
        .map_err(|error| SimError::Control { t, error })?;
    let applied = out.uc.clamp(-controller.xi(), controller.xi());
    if let Some(e) = recorder.observe(
        Instant {
            t,
            x: &x,
            u,
            uc: applied,
            uc_requested: out.uc,
            out: &out,
        },
        true,
    ) {
        recorder.event(e);
    }
    Ok(recorder.finish(Some(controller.stats())))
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
