//! The closed loop of a block plant (several inputs, docs/mimo.md), its sizes read at run
//! time: the block controller and its domain, the continuous and the sampled loop, and what
//! a run records of every output and every input.
//!
//! A single-input loop (`sim`) is instantiated at its order; a block plant's sizes (levels
//! times inputs) would multiply those instantiations, so this loop takes them from its law
//! ([`BlockLoopPlant::sizes`]) and works on slices. It is the same loop, input by input: the
//! actuator model u_j' = p1_j h_j(u_j) u_c_j - p1_j p2_j u_j, the clamp |u_c_j| <= xi_j of
//! the sampled controller, and both actuator semantics ([`ActuatorSemantics`]).

use crate::actuator::{Actuator, BoundedInput, HeldCommand};
pub use crate::block::{BlockLoopLaw, BlockLoopPlant, BlockPoint, BlockSizes};
use crate::controller::{FEASIBILITY_STEP, MAX_FEASIBILITY_POINTS};
use crate::domain;
use crate::error::ControlError;
use crate::integrate::{IntegrationError, Stages, Tolerances, landing_stage_times};
use crate::law::Interval;
use crate::reference::Reference;
use crate::sim::{ActuatorSemantics, MAX_RECORDS, MAX_SAMPLES, SimError, sample_count};
use std::cell::RefCell;

/// A refusal of the block controller, with the output or input it concerns (`None` for the
/// state as a whole).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelError {
    pub channel: Option<usize>,
    pub error: ControlError,
}

impl ChannelError {
    fn of(channel: usize, error: ControlError) -> ChannelError {
        ChannelError {
            channel: Some(channel),
            error,
        }
    }

    fn whole(error: ControlError) -> ChannelError {
        ChannelError {
            channel: None,
            error,
        }
    }
}

/// Each output's bounds, for the barrier law: `None` for an unbounded output.
pub type BoundSignals<R> = Vec<Option<[R; 2]>>;

/// The block controller: a law, a reference per output, for the barrier law the bounds of
/// each bounded output, and an actuator per input, with the law's domain checked at every
/// evaluation.
pub struct BlockController<'a, R> {
    law: &'a dyn BlockLoopLaw,
    references: Vec<R>,
    bounds: Option<BoundSignals<R>>,
    actuators: Vec<Actuator>,
    /// The references' and bounds' jets, every channel's, filled at each evaluation: kept
    /// here so that a loop's every sample allocates nothing.
    jets: RefCell<Jets>,
}

/// Each output's jet of its reference and, where bounded, of its bounds, channel by channel.
struct Jets {
    y_d: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// What the block controller computes at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockCommand {
    pub u_c: Vec<f64>,
    /// V (or W).
    pub v: f64,
    /// Each output's reference.
    pub y_d: Vec<f64>,
    /// Each output's (y_lo, y_hi), where the barrier law bounds it.
    pub bounds: Vec<Option<Interval>>,
}

impl<'a, R: Reference> BlockController<'a, R> {
    /// A controller of `law`; the sizes of the lists are the law's, and the bounds are given
    /// exactly for the barrier law, one entry per output, `Some` where the law bounds it.
    pub fn new(
        law: &'a dyn BlockLoopLaw,
        references: Vec<R>,
        bounds: Option<BoundSignals<R>>,
        actuators: Vec<Actuator>,
    ) -> Result<BlockController<'a, R>, ControlError> {
        let m = law.sizes().inputs;
        let sizes_agree = references.len() == m
            && actuators.len() == m
            && bounds.is_some() == law.is_barrier()
            && bounds.as_ref().is_none_or(|b| {
                b.len() == m
                    && (b.iter().map(Option::is_some)).eq((0..m).map(|j| law.is_bounded(j)))
            });
        if !sizes_agree {
            return Err(ControlError::InvalidParameter {
                name: "block controller",
                value: m as f64,
                requirement: "a reference and an actuator per input, and bounds for exactly the barrier law's bounded outputs",
            });
        }
        let entries = m * law.sizes().jet();
        Ok(BlockController {
            law,
            references,
            bounds,
            actuators,
            jets: RefCell::new(Jets {
                y_d: vec![0.0; entries],
                lower: vec![f64::NAN; entries],
                upper: vec![f64::NAN; entries],
            }),
        })
    }

    pub fn law(&self) -> &dyn BlockLoopLaw {
        self.law
    }

    pub fn actuators(&self) -> &[Actuator] {
        &self.actuators
    }

    /// The law at (t, x, u), its domain checked: a finite state, each u_j strictly inside
    /// its actuator's bounds, finite references and bounds, each bounded output strictly
    /// inside its bounds, every G_i regular (the law's check), a finite command and V.
    pub fn command(&self, t: f64, x: &[f64], u: &[f64]) -> Result<BlockCommand, ChannelError> {
        let mut command = BlockCommand::default();
        self.command_into(t, x, u, &mut command)?;
        Ok(command)
    }

    /// [`BlockController::command`] into `out`, whose lists keep their storage: a loop
    /// passes the same one at every sample and allocates nothing.
    pub fn command_into(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        out: &mut BlockCommand,
    ) -> Result<(), ChannelError> {
        let sizes = self.law.sizes();
        let (m, jet) = (sizes.inputs, sizes.jet());
        if x.len() != sizes.states() || u.len() != m {
            return Err(ChannelError::whole(ControlError::InvalidParameter {
                name: "x and u",
                value: x.len() as f64,
                requirement: "a value per state and one per input, the law's sizes",
            }));
        }
        // The domain's rules are `domain`'s, as for one input, channel by channel.
        domain::state(x).map_err(ChannelError::whole)?;
        for (j, (actuator, &u)) in self.actuators.iter().zip(u).enumerate() {
            domain::input(actuator, u).map_err(|e| ChannelError::of(j, e))?;
        }
        let mut jets = self.jets.borrow_mut();
        let Jets { y_d, lower, upper } = &mut *jets;
        out.bounds.clear();
        out.bounds.resize(m, None);
        for j in 0..m {
            let slot = j * jet..(j + 1) * jet;
            fill_finite(&self.references[j], t, &mut y_d[slot.clone()])
                .map_err(|e| ChannelError::of(j, e))?;
            let Some([lo, hi]) = self.bounds.as_ref().and_then(|b| b[j].as_ref()) else {
                continue;
            };
            fill_finite(lo, t, &mut lower[slot.clone()]).map_err(|e| ChannelError::of(j, e))?;
            fill_finite(hi, t, &mut upper[slot.clone()]).map_err(|e| ChannelError::of(j, e))?;
            let between = Interval {
                lo: lower[slot.start],
                hi: upper[slot.start],
            };
            domain::reference_inside(t, y_d[slot.start], between)
                .and_then(|()| domain::output_inside(t, x[j], between))
                .map_err(|e| ChannelError::of(j, e))?;
            out.bounds[j] = Some(between);
        }
        let point = BlockPoint {
            x,
            u,
            y_d,
            lower,
            upper,
        };
        out.u_c.clear();
        out.u_c.resize(m, 0.0);
        let v = (self.law)
            .command(&point, &mut out.u_c)
            .map_err(ChannelError::whole)?;
        if let Some((j, &u_c)) = out.u_c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ChannelError::of(j, ControlError::NonFiniteCommand { u_c }));
        }
        if !v.is_finite() {
            return Err(ChannelError::whole(ControlError::NonFiniteSignal {
                signal: "v",
                index: None,
                value: v,
            }));
        }
        out.v = v;
        out.y_d.clear();
        out.y_d.extend((0..m).map(|j| y_d[j * jet]));
        Ok(())
    }

    /// The barrier law's feasibility on [0, t_end]: y_lo < y_d < y_hi for every bounded
    /// output, on the single-input controller's grid (every millisecond, at most
    /// `MAX_FEASIBILITY_POINTS`).
    pub fn check_horizon(&self, t_end: f64) -> Result<(), ChannelError> {
        let Some(bounds) = &self.bounds else {
            return Ok(());
        };
        let step = FEASIBILITY_STEP;
        let steps = (t_end / step).ceil().max(1.0);
        if steps.is_nan() || steps > MAX_FEASIBILITY_POINTS as f64 {
            return Err(ChannelError::whole(ControlError::InvalidParameter {
                name: "feasibility step",
                value: step,
                requirement: "t_end / step <= 10^7 grid points",
            }));
        }
        for i in 0..=steps as usize {
            let t = (i as f64 * step).min(t_end);
            for (j, pair) in bounds.iter().enumerate() {
                let Some([lo, hi]) = pair else { continue };
                let between = Interval {
                    lo: lo.value(t),
                    hi: hi.value(t),
                };
                domain::reference_inside(t, self.references[j].value(t), between)
                    .map_err(|e| ChannelError::of(j, e))?;
            }
        }
        Ok(())
    }
}

/// A signal's jet at t, every entry finite.
fn fill_finite<R: Reference>(signal: &R, t: f64, jet: &mut [f64]) -> Result<(), ControlError> {
    signal.fill_jet(t, jet);
    match jet.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((order, &value)) => Err(ControlError::NonFiniteReference { order, t, value }),
        None => Ok(()),
    }
}

/// One recorded instant of a block run.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockRecord {
    pub t: f64,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    /// The commands applied (clamped, in the sampled loop).
    pub u_c: Vec<f64>,
    /// The commands the law asked for.
    pub u_c_requested: Vec<f64>,
    pub y_d: Vec<f64>,
    pub bounds: Vec<Option<Interval>>,
    pub v: f64,
}

/// Something a block run detected, with the output or input it concerns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockEvent {
    /// The output's index for an output's event, the input's for an input's; `None` for
    /// the loop as a whole.
    pub channel: Option<usize>,
    pub event: crate::trace::Event,
}

/// One output's figures over a run.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSummary {
    /// The integral of |y_j - y_dj| (trapezoidal, over every observed instant).
    pub iae: f64,
    /// The integral of (y_j - y_dj)^2 (trapezoidal, over every observed instant).
    pub ise: f64,
    pub max_abs_error: f64,
    /// |y_j - y_dj| at the end.
    pub err_final: f64,
    /// The smallest of y_hi - y and y - y_lo, where the output is bounded.
    pub min_margin: Option<f64>,
    /// The last recorded instant with |y_j - y_dj| outside the run's settling band (0 when
    /// it never leaves it); `None` when the run asks for no settling time.
    pub settling_time: Option<f64>,
}

/// One input's figures over a run.
#[derive(Clone, Debug, PartialEq)]
pub struct InputSummary {
    pub u_lowest: f64,
    pub u_highest: f64,
    pub u_c_lowest: f64,
    pub u_c_highest: f64,
    /// Whether u_j stayed strictly inside (u_min_j, u_max_j) at every observed instant.
    pub within_bounds: bool,
    /// The samples whose command was clamped to |u_c_j| <= xi_j (sampled runs).
    pub clamped_samples: Option<u64>,
}

/// A block run's summary, over every observed instant (every sample, or every accepted
/// integrator step), not only the recorded ones.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockSummary {
    pub outputs: Vec<OutputSummary>,
    pub inputs: Vec<InputSummary>,
    pub t_final: f64,
    pub samples: Option<u64>,
    pub events: Vec<BlockEvent>,
}

/// A finished block run: its summary and its trace.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockRun {
    pub summary: BlockSummary,
    pub records: Vec<BlockRecord>,
}

/// Accumulates a block run's summary and trace.
struct BlockRecorder {
    summary: BlockSummary,
    records: Vec<BlockRecord>,
    bounds: Vec<Interval>,
    /// The last instant observed, and each output's error there (`errors`, kept with the
    /// storage of the current ones, `scratch`, so that an instant allocates nothing).
    previous: Option<f64>,
    errors: Vec<f64>,
    scratch: Vec<f64>,
    trace: bool,
    settling_band: Option<f64>,
}

/// One observed instant of a block run, borrowed from the loop: the state, the inputs,
/// the controller's command (as requested) and the commands applied (clamped, in the
/// sampled loop).
struct BlockInstant<'a> {
    t: f64,
    x: &'a [f64],
    u: &'a [f64],
    command: &'a BlockCommand,
    applied: &'a [f64],
}

impl BlockInstant<'_> {
    fn record(&self) -> BlockRecord {
        BlockRecord {
            t: self.t,
            x: self.x.to_vec(),
            u: self.u.to_vec(),
            u_c: self.applied.to_vec(),
            u_c_requested: self.command.u_c.clone(),
            y_d: self.command.y_d.clone(),
            bounds: self.command.bounds.clone(),
            v: self.command.v,
        }
    }
}

impl BlockRecorder {
    fn new(actuators: &[Actuator], outputs: usize, config: &BlockRunConfig) -> BlockRecorder {
        let clamps = config.sampling.is_some();
        let input = InputSummary {
            u_lowest: f64::INFINITY,
            u_highest: f64::NEG_INFINITY,
            u_c_lowest: f64::INFINITY,
            u_c_highest: f64::NEG_INFINITY,
            within_bounds: true,
            clamped_samples: clamps.then_some(0),
        };
        BlockRecorder {
            summary: BlockSummary {
                outputs: vec![
                    OutputSummary {
                        iae: 0.0,
                        ise: 0.0,
                        max_abs_error: 0.0,
                        err_final: f64::NAN,
                        min_margin: None,
                        settling_time: config.settling_band.map(|_| 0.0),
                    };
                    outputs
                ],
                inputs: vec![input; actuators.len()],
                t_final: 0.0,
                samples: clamps.then_some(0),
                events: Vec::new(),
            },
            records: Vec::new(),
            bounds: actuators.iter().map(|a| a.params().bounds()).collect(),
            previous: None,
            errors: Vec::with_capacity(outputs),
            scratch: Vec::with_capacity(outputs),
            trace: config.trace,
            settling_band: config.settling_band,
        }
    }

    /// Counts an instant in the summary, and keeps it in the trace if `keep`.
    fn observe(&mut self, now: &BlockInstant<'_>, clamped: &[bool], keep: bool) {
        let s = &mut self.summary;
        let command = now.command;
        self.scratch.clear();
        (self.scratch).extend((command.y_d.iter().enumerate()).map(|(j, y_d)| now.x[j] - y_d));
        let (errors, e0) = (&self.scratch, &self.errors);
        for (j, out) in s.outputs.iter_mut().enumerate() {
            let e = errors[j].abs();
            out.max_abs_error = out.max_abs_error.max(e);
            out.err_final = e;
            if let Some(t0) = self.previous
                && now.t > t0
            {
                out.iae += 0.5 * (now.t - t0) * (e0[j].abs() + e);
                out.ise += 0.5 * (now.t - t0) * (e0[j] * e0[j] + e * e);
            }
            // The settling time is read at the recorded instants, as a trace would show.
            if keep
                && let Some(band) = self.settling_band
                && e > band
            {
                out.settling_time = Some(now.t);
            }
            if let Some(Interval { lo, hi }) = command.bounds[j] {
                let margin = (hi - now.x[j]).min(now.x[j] - lo);
                out.min_margin = Some(out.min_margin.map_or(margin, |m: f64| m.min(margin)));
            }
        }
        for (j, input) in s.inputs.iter_mut().enumerate() {
            let (u, u_c) = (now.u[j], now.applied[j]);
            input.u_lowest = input.u_lowest.min(u);
            input.u_highest = input.u_highest.max(u);
            input.u_c_lowest = input.u_c_lowest.min(u_c);
            input.u_c_highest = input.u_c_highest.max(u_c);
            let Interval { lo, hi } = self.bounds[j];
            if !(u > lo && u < hi) {
                input.within_bounds = false;
            }
            if let Some(count) = input.clamped_samples.as_mut() {
                *count += u64::from(clamped[j]);
            }
        }
        if let Some(samples) = s.samples.as_mut() {
            *samples += 1;
        }
        s.t_final = now.t;
        self.previous = Some(now.t);
        std::mem::swap(&mut self.errors, &mut self.scratch);
        if keep && self.trace {
            self.records.push(now.record());
        }
    }

    fn event(&mut self, channel: Option<usize>, event: crate::trace::Event) {
        self.summary.events.push(BlockEvent { channel, event });
    }

    /// A refusal of the law after the run started, as its last event.
    fn refused(&mut self, t: f64, refusal: ChannelError) {
        use crate::trace::Event;
        let event = match refusal.error {
            ControlError::OutputOutOfBounds { t, y, y_lo, y_hi } => {
                Event::output_crossed(t, y, Interval { lo: y_lo, hi: y_hi })
            }
            error => Event::Refused { t, error },
        };
        self.event(refusal.channel, event);
    }

    fn finish(self) -> BlockRun {
        BlockRun {
            summary: self.summary,
            records: self.records,
        }
    }
}

/// Settings of a block run, continuous or sampled.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockRunConfig {
    pub t_end: f64,
    pub tolerances: Tolerances,
    /// The sampled loop's period and each input's command bound xi_j; `None`: the continuous
    /// loop.
    pub sampling: Option<(f64, Vec<f64>)>,
    /// What the sampled loop's held commands drive.
    pub actuator: ActuatorSemantics,
    /// A sampled run keeps every this many samples in its trace; a continuous one every
    /// accepted step (whose length `tolerances.max_step` bounds).
    pub record_every: usize,
    /// Keep the trace (a sweep's candidate keeps only the summary).
    pub trace: bool,
    /// The band each |y_j - y_dj| settles into, for the outputs' settling times; `None`:
    /// none.
    pub settling_band: Option<f64>,
}

impl BlockRunConfig {
    fn check(&self, inputs: usize) -> Result<(), SimError> {
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return Err(invalid("t_end", self.t_end, "t_end > 0"));
        }
        self.tolerances.validate().map_err(|e| match e {
            IntegrationError::InvalidTolerance {
                name,
                value,
                requirement,
            } => invalid(name, value, requirement),
            _ => invalid("tolerances", f64::NAN, "valid tolerances"),
        })?;
        if self.record_every == 0 {
            return Err(invalid("record_every", 0.0, "record_every >= 1"));
        }
        if let Some(band) = self.settling_band
            && !(band.is_finite() && band > 0.0)
        {
            return Err(invalid("settling_band", band, "settling_band > 0"));
        }
        // A continuous run records each accepted step, each at most `max_step` long: at
        // least t_end / max_step records, refused past the limit before any work.
        let records = self.t_end / self.tolerances.max_step;
        if self.sampling.is_none() && self.trace && records > MAX_RECORDS as f64 {
            return Err(SimError::TooMuchWork {
                what: "records",
                needed: records,
                limit: MAX_RECORDS,
            });
        }
        if let Some((period, xi)) = &self.sampling {
            if !(period.is_finite() && *period > 0.0 && *period <= self.t_end) {
                return Err(invalid("Ts", *period, "0 < Ts <= t_end"));
            }
            if xi.len() != inputs {
                return Err(invalid("xi", xi.len() as f64, "one xi per input"));
            }
            if let Some(&bad) = xi.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(invalid("xi", bad, "xi > 0 for every input"));
            }
            let samples = sample_count(self.t_end, *period);
            if samples > MAX_SAMPLES as f64 {
                return Err(SimError::TooMuchWork {
                    what: "samples",
                    needed: samples,
                    limit: MAX_SAMPLES,
                });
            }
            if samples / self.record_every as f64 > MAX_RECORDS as f64 {
                return Err(SimError::TooMuchWork {
                    what: "records",
                    needed: samples / self.record_every as f64,
                    limit: MAX_RECORDS,
                });
            }
        }
        Ok(())
    }
}

fn invalid(name: &'static str, value: f64, requirement: &'static str) -> SimError {
    SimError::InvalidConfig {
        name,
        value,
        requirement,
    }
}

/// Runs the block loop from (x0, u0): the continuous loop (the law at every integrator
/// stage, each actuator's ODE integrated with the plant) or, with `config.sampling`, the
/// sampled one (the law every Ts, each command clamped to |u_c_j| <= xi_j and held).
/// `truth` is the simulated plant (the law's own, or another for a model mismatch).
///
/// The start is checked first (the horizon's feasibility and the law's domain at (0, x0,
/// u0)), and a refusal there is the run's error; a refusal later ends the run as its last
/// event.
pub fn simulate_block<R: Reference>(
    controller: &BlockController<'_, R>,
    truth: &dyn BlockLoopPlant,
    x0: &[f64],
    u0: &[f64],
    config: &BlockRunConfig,
) -> Result<BlockRun, SimError> {
    let sizes = controller.law.sizes();
    if truth.sizes() != sizes || x0.len() != sizes.states() || u0.len() != sizes.inputs {
        return Err(invalid(
            "x0",
            x0.len() as f64,
            "the plant's states and inputs, each of the law's sizes",
        ));
    }
    config.check(sizes.inputs)?;
    let start = |refusal: ChannelError| SimError::Control {
        t: 0.0,
        error: refusal.error,
    };
    controller.check_horizon(config.t_end).map_err(start)?;
    controller.command(0.0, x0, u0).map_err(start)?;
    match &config.sampling {
        None => Ok(continuous(controller, truth, x0, u0, config)),
        Some((period, xi)) => sampled(controller, truth, (x0, u0), (*period, xi), config),
    }
}

/// The continuous loop over z = [x; u] by Dormand–Prince: a stage the law refuses gets a
/// NaN rate, so the step is retried shorter, and a stall is the run's last event.
fn continuous<R: Reference>(
    controller: &BlockController<'_, R>,
    truth: &dyn BlockLoopPlant,
    x0: &[f64],
    u0: &[f64],
    config: &BlockRunConfig,
) -> BlockRun {
    let n = x0.len();
    let actuators = controller.actuators();
    let mut recorder = BlockRecorder::new(actuators, u0.len(), config);
    let mut z: Vec<f64> = x0.iter().chain(u0).copied().collect();
    let last_refusal = std::cell::Cell::new(None);
    let mut command = BlockCommand::default();
    let field = |t: f64, z: &[f64], dz: &mut [f64]| {
        let (x, u) = z.split_at(n);
        match controller.command_into(t, x, u, &mut command) {
            Ok(()) => {
                truth.vector_field(x, u, &mut dz[..n]);
                for (j, actuator) in actuators.iter().enumerate() {
                    dz[n + j] = actuator.rate(u[j], command.u_c[j]);
                }
            }
            Err(refusal) => {
                last_refusal.set(Some(refusal));
                dz.fill(f64::NAN);
            }
        }
    };
    let observe = |t: f64, z: &[f64], recorder: &mut BlockRecorder| {
        let (x, u) = z.split_at(n);
        match controller.command(t, x, u) {
            Ok(command) => {
                let applied = &command.u_c;
                let now = BlockInstant {
                    t,
                    x,
                    u,
                    command: &command,
                    applied,
                };
                recorder.observe(&now, &[], true);
                true
            }
            Err(refusal) => {
                recorder.refused(t, refusal);
                false
            }
        }
    };
    observe(0.0, &z, &mut recorder);
    let tolerances = config.tolerances;
    let mut stages = Stages::new(z.len());
    let result = stages.dormand_prince(field, 0.0, config.t_end, &mut z, &tolerances, |t, z| {
        observe(t, z, &mut recorder)
    });
    if let Err(IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t }) = result {
        let cause = last_refusal.get().map(|r| r.error);
        let channel = last_refusal.get().and_then(|r| r.channel);
        recorder.event(channel, crate::trace::Event::Singular { t, cause });
    } else if let Err(IntegrationError::TooManySteps { t }) = result {
        recorder.event(None, crate::trace::Event::Singular { t, cause: None });
    }
    recorder.finish()
}

/// Each input's physical actuator between samples: its exact flow under the held command
/// (gamma = 2), or its bounded coordinate integrated with the plant (any other gamma).
struct HeldInputs {
    closed_form: bool,
    bounded: Vec<BoundedInput>,
    /// Each input's bounded coordinate, where the actuators are integrated with the plant.
    w: Vec<f64>,
}

/// What the sampled loop carries from one sample to the next: the plant's state, the
/// actuators' (and their coordinates), and the integrator's storage.
struct SampledPlant<'a> {
    truth: &'a dyn BlockLoopPlant,
    actuators: &'a [Actuator],
    semantics: ActuatorSemantics,
    x: Vec<f64>,
    u: Vec<f64>,
    held: HeldInputs,
    stages: Stages,
    /// The plant's tolerances, their step limits fitted to Ts.
    tolerances: Tolerances,
    /// Each input's exact flow over the sample, its values at the integrator's stages and
    /// the inputs the plant's field reads at a stage: storage kept across samples.
    flows: Vec<HeldCommand>,
    stage_inputs: Vec<[f64; 7]>,
    inputs: Vec<f64>,
}

/// Why a sample's move to the next one stopped: the integration, or an actuator's step.
enum Stopped {
    Integration(IntegrationError),
    Refused(ChannelError),
}

impl<'a> SampledPlant<'a> {
    fn new(
        (truth, actuators): (&'a dyn BlockLoopPlant, &'a [Actuator]),
        (x0, u0): (&[f64], &[f64]),
        (period, xi): (f64, &[f64]),
        config: &BlockRunConfig,
    ) -> Result<SampledPlant<'a>, SimError> {
        let mut held = HeldInputs {
            closed_form: actuators.iter().all(HeldCommand::applies_to),
            bounded: (actuators.iter().zip(xi))
                .map(|(a, &xi)| BoundedInput::new(a, xi))
                .collect(),
            w: Vec::new(),
        };
        let coupled = config.actuator == ActuatorSemantics::Physical && !held.closed_form;
        if coupled {
            // u0 must lie inside Theorem 1's interval of xi_j, which every sample keeps it in.
            for (bounded, &u) in held.bounded.iter().zip(u0) {
                let w =
                    (bounded.coordinate(u)).map_err(|error| SimError::Control { t: 0.0, error })?;
                held.w.push(w);
            }
        }
        let (n, m) = (x0.len(), u0.len());
        Ok(SampledPlant {
            truth,
            actuators,
            semantics: config.actuator,
            x: x0.to_vec(),
            u: u0.to_vec(),
            held,
            stages: Stages::new(if coupled { n + m } else { n }),
            tolerances: Tolerances {
                max_step: config.tolerances.max_step.min(period),
                min_step: config.tolerances.min_step.min(period),
                ..config.tolerances
            },
            flows: Vec::with_capacity(m),
            stage_inputs: Vec::with_capacity(m),
            inputs: vec![0.0; m],
        })
    }

    /// Moves the plant and the actuators over [t, t_next] under the held commands.
    fn advance(&mut self, (t, t_next): (f64, f64), applied: &[f64]) -> Result<(), Stopped> {
        let SampledPlant {
            truth,
            actuators,
            x,
            u,
            held,
            stages,
            tolerances,
            flows,
            stage_inputs,
            inputs,
            ..
        } = self;
        let interval = (t, t_next);
        let moved = match self.semantics {
            ActuatorSemantics::Filter => {
                let result = hold(stages, *truth, x, interval, u, tolerances);
                for (j, actuator) in actuators.iter().enumerate() {
                    u[j] = (actuator.step(u[j], applied[j], t_next - t))
                        .map_err(|error| Stopped::Refused(ChannelError::of(j, error)))?;
                }
                result
            }
            ActuatorSemantics::Physical if held.closed_form => {
                // Every actuator has the closed form (gamma = 2), so each flow exists.
                flows.clear();
                flows.extend((0..u.len()).filter_map(|j| {
                    let interval = held.bounded[j].interval();
                    HeldCommand::new(&actuators[j], interval, u[j], applied[j])
                }));
                debug_assert_eq!(flows.len(), u.len(), "a flow per input");
                stage_inputs.clear();
                stage_inputs.extend(flows.iter().map(|f| f.at_dormand_prince_stages(t_next - t)));
                let result = flow(
                    stages,
                    *truth,
                    (x, u),
                    interval,
                    (flows, stage_inputs, inputs),
                    tolerances,
                );
                // u at t_next, as the last stage saw it: where the next sample starts.
                for (u, inputs) in u.iter_mut().zip(stage_inputs.iter()) {
                    *u = inputs[6];
                }
                result
            }
            ActuatorSemantics::Physical => coupled_step(
                stages,
                (*truth, held, actuators),
                (x, u),
                interval,
                applied,
                tolerances,
            ),
        };
        moved.map(|_| ()).map_err(Stopped::Integration)
    }
}

/// Each command clamped to |u_c_j| <= xi_j into `applied`, and which were into `clamped`.
fn clamp_commands(requested: &[f64], xi: &[f64], applied: &mut Vec<f64>, clamped: &mut Vec<bool>) {
    applied.clear();
    applied.extend((requested.iter().zip(xi)).map(|(c, &xi)| c.clamp(-xi, xi)));
    clamped.clear();
    clamped.extend((requested.iter().zip(applied.iter())).map(|(r, a)| r != a));
}

/// The sampled loop: at each sample the law at (t_k, x, u), each command clamped and held,
/// then the plant (and the physical actuators) moved to the next sample.
fn sampled<R: Reference>(
    controller: &BlockController<'_, R>,
    truth: &dyn BlockLoopPlant,
    start: (&[f64], &[f64]),
    (period, xi): (f64, &[f64]),
    config: &BlockRunConfig,
) -> Result<BlockRun, SimError> {
    let actuators = controller.actuators();
    let mut recorder = BlockRecorder::new(actuators, start.1.len(), config);
    let mut plant = SampledPlant::new((truth, actuators), start, (period, xi), config)?;
    let samples = sample_count(config.t_end, period) as usize;
    // Every sample's command, clamped commands and clamps, in storage kept across samples.
    let mut command = BlockCommand::default();
    let (mut applied, mut clamped) = (Vec::new(), Vec::new());
    for k in 0..samples {
        let t = k as f64 * period;
        let t_next = if k + 1 == samples {
            config.t_end
        } else {
            (k + 1) as f64 * period
        };
        if let Err(refusal) = controller.command_into(t, &plant.x, &plant.u, &mut command) {
            recorder.refused(t, refusal);
            return Ok(recorder.finish());
        }
        clamp_commands(&command.u_c, xi, &mut applied, &mut clamped);
        let now = BlockInstant {
            t,
            x: &plant.x,
            u: &plant.u,
            command: &command,
            applied: &applied,
        };
        recorder.observe(&now, &clamped, k % config.record_every == 0);
        match plant.advance((t, t_next), &applied) {
            Ok(()) => {}
            Err(Stopped::Refused(refusal)) => {
                recorder.refused(t_next, refusal);
                return Ok(recorder.finish());
            }
            Err(Stopped::Integration(
                IntegrationError::Stalled { t, .. } | IntegrationError::NonFinite { t },
            )) => {
                recorder.event(None, crate::trace::Event::Singular { t, cause: None });
                return Ok(recorder.finish());
            }
            Err(Stopped::Integration(IntegrationError::TooManySteps { .. })) => {
                return Err(SimError::TooMuchWork {
                    what: "integrator steps in one sample",
                    needed: crate::integrate::MAX_STEPS as f64,
                    limit: crate::integrate::MAX_STEPS,
                });
            }
            Err(Stopped::Integration(IntegrationError::InvalidTolerance {
                name,
                value,
                requirement,
            })) => return Err(invalid(name, value, requirement)),
        }
    }
    // The end is recorded and counted in the figures, but it is no sample.
    if controller
        .command_into(config.t_end, &plant.x, &plant.u, &mut command)
        .is_ok()
    {
        clamp_commands(&command.u_c, xi, &mut applied, &mut clamped);
        let now = BlockInstant {
            t: config.t_end,
            x: &plant.x,
            u: &plant.u,
            command: &command,
            applied: &applied,
        };
        let samples = recorder.summary.samples;
        clamped.fill(false);
        recorder.observe(&now, &clamped, true);
        recorder.summary.samples = samples;
    }
    Ok(recorder.finish())
}

/// The plant over an interval with u held (the filter's).
fn hold(
    stages: &mut Stages,
    truth: &dyn BlockLoopPlant,
    x: &mut [f64],
    (t, t_next): (f64, f64),
    u: &[f64],
    tolerances: &Tolerances,
) -> Result<f64, IntegrationError> {
    let field = |_: f64, x: &[f64], dx: &mut [f64]| truth.vector_field(x, u, dx);
    stages.dormand_prince(field, t, t_next, x, tolerances, |_, _| true)
}

/// The plant over an interval against each actuator's exact flow, its values at the
/// integrator's stages computed once (`stage_inputs`). The field at the sample's start is
/// the last sample's at its end (the same x, and each u where its last flow left it), so
/// the integrator carries that stage over when every flow starts where u is.
fn flow(
    stages: &mut Stages,
    truth: &dyn BlockLoopPlant,
    (x, u): (&mut [f64], &[f64]),
    (t, t_next): (f64, f64),
    (flows, stage_inputs, inputs): (&[HeldCommand], &[[f64; 7]], &mut [f64]),
    tolerances: &Tolerances,
) -> Result<f64, IntegrationError> {
    let after = (flows.iter().zip(u)).all(|(flow, &u)| flow.start() == u);
    let times = landing_stage_times(t, t_next);
    let field = |s: f64, x: &[f64], dx: &mut [f64]| {
        match times.iter().position(|&time| time == s) {
            Some(stage) => {
                for (u, at) in inputs.iter_mut().zip(stage_inputs) {
                    *u = at[stage];
                }
            }
            None => {
                for (u, flow) in inputs.iter_mut().zip(flows) {
                    *u = flow.at(s - t);
                }
            }
        }
        truth.vector_field(x, inputs, dx);
    };
    if after {
        stages.dormand_prince_after(field, t, t_next, x, tolerances, |_, _| true)
    } else {
        stages.dormand_prince(field, t, t_next, x, tolerances, |_, _| true)
    }
}

/// The plant and each actuator's bounded coordinate over an interval, integrated together.
fn coupled_step(
    stages: &mut Stages,
    (truth, held, actuators): (&dyn BlockLoopPlant, &mut HeldInputs, &[Actuator]),
    (x, u): (&mut [f64], &mut [f64]),
    (t, t_next): (f64, f64),
    u_c: &[f64],
    tolerances: &Tolerances,
) -> Result<f64, IntegrationError> {
    let n = x.len();
    let mut z: Vec<f64> = x.iter().chain(&held.w).copied().collect();
    let mut inputs = vec![0.0; u.len()];
    let field = |_: f64, z: &[f64], dz: &mut [f64]| {
        let (x, w) = z.split_at(n);
        for j in 0..w.len() {
            let (u, rate) = held.bounded[j].input_and_rate(&actuators[j], w[j], u_c[j]);
            inputs[j] = u;
            dz[n + j] = rate;
        }
        truth.vector_field(x, &inputs, &mut dz[..n]);
    };
    let result = stages.dormand_prince(field, t, t_next, &mut z, tolerances, |_, _| true);
    x.copy_from_slice(&z[..n]);
    held.w.copy_from_slice(&z[n..]);
    for (j, u) in u.iter_mut().enumerate() {
        *u = held.bounded[j].input(held.w[j]);
    }
    result
}

/// A generated block law (`#[backstep::plant]` on a block spec) with its settings, as the
/// block loop evaluates it: `S` states, `M` inputs, jets of `K` = levels + 2 and `G` gains,
/// spelled out because stable Rust cannot compute them. The generated code has no function
/// of G_i, so a singular G_i shows here as a non-finite command, which the controller
/// refuses; a plant on tapes names the matrix instead.
#[derive(Clone, Debug)]
pub struct GeneratedBlockLaw<P, const S: usize, const M: usize, const K: usize, const G: usize> {
    pub plant: P,
    pub gains: [f64; G],
    pub actuators: [crate::law::ActuatorParams; M],
    /// Each output's delta, for the barrier law; `None`: the tracking law.
    pub delta: Option<[f64; M]>,
}

impl<P, const S: usize, const M: usize, const K: usize, const G: usize> BlockLoopPlant
    for GeneratedBlockLaw<P, S, M, K, G>
where
    P: crate::block::BlockPlant<S, M>,
{
    fn sizes(&self) -> BlockSizes {
        BlockSizes {
            levels: K - 2,
            inputs: M,
        }
    }

    fn vector_field(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let x = nalgebra::SVector::<f64, S>::from_column_slice(x);
        let u = nalgebra::SVector::<f64, M>::from_column_slice(u);
        dx.copy_from_slice(self.plant.vector_field(&x, &u).as_slice());
    }
}

impl<P, const S: usize, const M: usize, const K: usize, const G: usize> BlockLoopLaw
    for GeneratedBlockLaw<P, S, M, K, G>
where
    P: crate::block::BlockConstrainedLaw<S, M, Jet = [[f64; K]; M], Gains = [f64; G]>,
{
    fn is_barrier(&self) -> bool {
        self.delta.is_some()
    }

    fn is_bounded(&self, j: usize) -> bool {
        self.plant.bounded_outputs()[j]
    }

    fn command(&self, point: &BlockPoint<'_>, u_c: &mut [f64]) -> Result<f64, ControlError> {
        let jets = |flat: &[f64]| -> [[f64; K]; M] {
            core::array::from_fn(|j| core::array::from_fn(|k| flat[j * K + k]))
        };
        let x = nalgebra::SVector::<f64, S>::from_column_slice(point.x);
        let u = nalgebra::SVector::<f64, M>::from_column_slice(point.u);
        let reference = jets(point.y_d);
        let inputs = crate::law::LawInputs {
            x: &x,
            u: &u,
            reference: &reference,
            gains: &self.gains,
            actuator: &self.actuators,
        };
        let signals = match self.delta {
            None => self.plant.tracking(inputs),
            Some(delta) => {
                let bounds = crate::law::OutputBounds {
                    lower: jets(point.lower),
                    upper: jets(point.upper),
                };
                let barrier = crate::law::BarrierInputs {
                    bounds: &bounds,
                    delta,
                };
                self.plant.constrained(inputs, barrier)
            }
        };
        u_c.copy_from_slice(signals.u_c.as_slice());
        Ok(signals.v)
    }
}
