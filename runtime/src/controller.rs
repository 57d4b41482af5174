//! Controllers over a generated law: the continuous-time law for analysis, and the
//! sampled-data controller that keeps the input bound in discrete time.

use crate::actuator::Actuator;
use crate::domain;
use crate::error::ControlError;
use crate::law::{
    ActuatorParams, Backstepping, ConstrainedLaw, ConstrainedSignals, FloatArray, Interval,
    OutputBounds, Plant, TrackingLaw, TrackingSignals,
};
use crate::reference::Reference;
use nalgebra::SVector;

/// The signals every controller reports at one instant, whatever its law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerOutput<const N: usize> {
    pub backstepping: Backstepping<N>,
    /// The Lyapunov function (V, or W for the barrier design).
    pub v: f64,
    /// Its derivative as the design predicts it.
    pub v_dot: f64,
    /// y_d at this instant.
    pub y_d: f64,
    /// [y_lo, y_hi] at this instant, for a law with output bounds.
    pub output_bounds: Option<Interval>,
}

impl<const N: usize> ControllerOutput<N> {
    /// The tracking law's signals at reference value `y_d`.
    pub fn tracking(s: TrackingSignals<N>, y_d: f64) -> Self {
        ControllerOutput {
            backstepping: s.backstepping,
            v: s.v,
            v_dot: s.v_dot,
            y_d,
            output_bounds: None,
        }
    }
}

/// A closed-loop law: what the controllers and the simulations need from a design.
pub trait Controller<const N: usize> {
    type Plant: Plant<N>;
    fn plant(&self) -> &Self::Plant;
    fn actuator(&self) -> &Actuator;
    /// Every signal at (t, x, u) for finite inputs, whatever h(u) is.
    fn output(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<ControllerOutput<N>, ControlError>;

    /// Checks the law's domain at (t, x) beyond finiteness; the barrier law needs the
    /// output strictly inside its bounds. Tracking laws have no such condition.
    fn check_domain(&self, t: f64, x: &SVector<f64, N>) -> Result<(), ControlError> {
        let _ = (t, x);
        Ok(())
    }

    /// Checks, before a run from x0 on [0, t_end], what the design assumes of the reference
    /// and the initial state. Tracking laws assume nothing.
    fn check_feasibility(&self, x0: &SVector<f64, N>, t_end: f64) -> Result<(), ControlError> {
        let _ = (x0, t_end);
        Ok(())
    }

    /// The continuous-time law: an error once h(u) <= 0, where u_c is singular and
    /// Theorem 1's premise (u_c finite) fails, or outside the law's domain.
    fn checked_output(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<ControllerOutput<N>, ControlError> {
        domain::input(self.actuator(), u)?;
        self.check_domain(t, x)?;
        self.output(t, x, u)
    }
}

/// Checks that every component of the state is finite, naming the first that is not.
pub fn check_state<const N: usize>(x: &SVector<f64, N>) -> Result<(), ControlError> {
    domain::state(x.as_slice())
}

/// Every backstepping signal finite, naming the first that is not.
fn check_backstepping<const N: usize>(s: &Backstepping<N>) -> Result<(), ControlError> {
    domain::finite("phi", s.phi.as_slice())?;
    domain::finite("eta", s.eta.as_slice())?;
    domain::finite("eta_dot", s.eta_dot.as_slice())?;
    for (name, value) in [("rho", s.rho), ("h", s.h), ("u_c", s.u_c)] {
        domain::finite(name, &[value])?;
    }
    Ok(())
}

/// Every signal of a tracking law finite, naming the first that is not.
fn check_tracking_signals<const N: usize>(s: &TrackingSignals<N>) -> Result<(), ControlError> {
    check_backstepping(&s.backstepping)?;
    domain::finite("v", &[s.v])?;
    domain::finite("v_dot", &[s.v_dot])
}

/// Every signal of a constrained law finite, naming the first that is not.
fn check_constrained_signals<const N: usize>(
    s: &ConstrainedSignals<N>,
) -> Result<(), ControlError> {
    check_backstepping(&s.backstepping)?;
    for (name, value) in [
        ("w", s.w),
        ("w_dot", s.w_dot),
        ("zeta", s.zeta),
        ("kbar", s.kbar),
    ] {
        domain::finite(name, &[value])?;
    }
    Ok(())
}

/// A signal's jet [s, s', …] at t, every entry checked finite: the reference's, or a bound's.
fn checked_jet<J: FloatArray>(signal: &impl Reference, t: f64) -> Result<J, ControlError> {
    let mut jet = J::filled(0.0);
    signal.fill_jet(t, jet.as_mut());
    match jet
        .as_ref()
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        Some((order, &value)) => Err(ControlError::NonFiniteReference { order, t, value }),
        None => Ok(jet),
    }
}

/// Checks that an actuator state is a number (its range is the caller's business).
pub fn check_input(actuator: &Actuator, u: f64) -> Result<(), ControlError> {
    if u.is_finite() {
        Ok(())
    } else {
        let p = actuator.params();
        Err(ControlError::ActuatorOutOfBounds {
            u,
            u_min: p.u_min,
            u_max: p.u_max,
        })
    }
}

/// A generated tracking law with its reference, gains and actuator, all validated.
#[derive(Clone, Debug)]
pub struct TrackingController<P: TrackingLaw<N>, R, const N: usize> {
    plant: P,
    reference: R,
    gains: P::Gains,
    actuator: Actuator,
}

impl<P: TrackingLaw<N>, R: Reference, const N: usize> TrackingController<P, R, N> {
    /// Checks the gains (every k_i > 0) and the actuator (with the spec's gamma).
    pub fn new(
        plant: P,
        reference: R,
        gains: P::Gains,
        actuator: ActuatorParams,
    ) -> Result<Self, ControlError> {
        domain::gains(gains.as_ref())?;
        let actuator = Actuator::for_plant(&plant, actuator)?;
        Ok(TrackingController {
            plant,
            reference,
            gains,
            actuator,
        })
    }

    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The reference jet [y_d, …, y_d^(N+1)] at t, checked finite.
    pub fn jet(&self, t: f64) -> Result<P::Jet, ControlError> {
        checked_jet(&self.reference, t)
    }

    /// Every signal of the generated law at (t, x, u), with finite inputs, whatever h(u) is.
    /// A g_i(x) that vanishes, or any signal that comes out NaN or infinite, is an error.
    pub fn signals(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<TrackingSignals<N>, ControlError> {
        check_state(x)?;
        check_input(&self.actuator, u)?;
        let jet = self.jet(t)?;
        domain::input_gains(self.plant.input_gain(x).as_slice())?;
        let signals = self
            .plant
            .tracking(x, u, &jet, &self.gains, self.actuator.params());
        check_tracking_signals(&signals)?;
        Ok(signals)
    }
}

impl<P: TrackingLaw<N>, R: Reference, const N: usize> Controller<N>
    for TrackingController<P, R, N>
{
    type Plant = P;

    fn plant(&self) -> &P {
        &self.plant
    }

    fn actuator(&self) -> &Actuator {
        &self.actuator
    }

    fn output(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<ControllerOutput<N>, ControlError> {
        let signals = self.signals(t, x, u)?;
        Ok(ControllerOutput::tracking(signals, self.reference.value(t)))
    }
}

/// The barrier law's own settings: the output bounds, as reference signals with their jets,
/// and delta > 0 of kbar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barrier<Lo, Hi> {
    /// y_lo(t).
    pub lower: Lo,
    /// y_hi(t).
    pub upper: Hi,
    /// delta > 0 in kbar = sqrt((alpha'/alpha)^2 + (beta'/beta)^2 + delta).
    pub delta: f64,
}

/// The most points the feasibility check samples over a horizon.
pub const MAX_FEASIBILITY_POINTS: usize = 10_000_000;

/// A generated constrained law (Problem 2) with its reference, output bounds, gains, delta
/// and actuator, all validated. The bounds are reference signals, so their jets come with them.
#[derive(Clone, Debug)]
pub struct ConstrainedController<P: ConstrainedLaw<N>, R, Lo, Hi, const N: usize> {
    tracking: TrackingController<P, R, N>,
    lower: Lo,
    upper: Hi,
    delta: f64,
    /// The grid on which `check_feasibility` checks y_lo < y_d < y_hi over the horizon.
    feasibility_step: f64,
}

impl<P: ConstrainedLaw<N>, R: Reference, Lo: Reference, Hi: Reference, const N: usize>
    ConstrainedController<P, R, Lo, Hi, N>
{
    /// Checks the gains, the actuator and delta > 0. The feasibility of the bounds is checked
    /// before each run, by [`Controller::check_feasibility`]. The arguments are those of
    /// [`TrackingController::new`], and the barrier's own settings, named.
    pub fn new(
        plant: P,
        reference: R,
        gains: P::Gains,
        actuator: ActuatorParams,
        barrier: Barrier<Lo, Hi>,
    ) -> Result<Self, ControlError> {
        let Barrier {
            lower,
            upper,
            delta,
        } = barrier;
        domain::delta(delta)?;
        let tracking = TrackingController::new(plant, reference, gains, actuator)?;
        Ok(ConstrainedController {
            tracking,
            lower,
            upper,
            delta,
            feasibility_step: 1e-3,
        })
    }

    /// Sets the grid step of the feasibility check over the horizon (default 1 ms). The check
    /// samples the signals; a violation narrower than the step can pass unseen.
    pub fn with_feasibility_step(mut self, step: f64) -> Result<Self, ControlError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "feasibility step",
                value: step,
                requirement: "step > 0",
            });
        }
        self.feasibility_step = step;
        Ok(self)
    }

    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// [y_lo(t), y_hi(t)].
    pub fn bounds(&self, t: f64) -> Interval {
        Interval {
            lo: self.lower.value(t),
            hi: self.upper.value(t),
        }
    }

    /// Every signal of the generated constrained law at (t, x, u), for finite inputs.
    pub fn signals(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<ConstrainedSignals<N>, ControlError> {
        let tracking = &self.tracking;
        check_state(x)?;
        check_input(&tracking.actuator, u)?;
        let jet = tracking.jet(t)?;
        let lower = checked_jet(&self.lower, t)?;
        let upper = checked_jet(&self.upper, t)?;
        domain::input_gains(tracking.plant.input_gain(x).as_slice())?;
        let signals = tracking.plant.constrained(
            x,
            u,
            &jet,
            &OutputBounds { lower, upper },
            &tracking.gains,
            self.delta,
            tracking.actuator.params(),
        );
        check_constrained_signals(&signals)?;
        Ok(signals)
    }

    fn feasible_at(&self, t: f64) -> Result<(), ControlError> {
        let bounds = self.bounds(t);
        domain::reference_inside(t, bounds.lo, self.tracking.reference.value(t), bounds.hi)
    }
}

impl<P: ConstrainedLaw<N>, R: Reference, Lo: Reference, Hi: Reference, const N: usize> Controller<N>
    for ConstrainedController<P, R, Lo, Hi, N>
{
    type Plant = P;

    fn plant(&self) -> &P {
        &self.tracking.plant
    }

    fn actuator(&self) -> &Actuator {
        &self.tracking.actuator
    }

    /// Outside the output bounds the values are not meaningful (W is undefined there); use
    /// [`Controller::checked_output`] for a checked evaluation.
    fn output(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<ControllerOutput<N>, ControlError> {
        let s = self.signals(t, x, u)?;
        Ok(ControllerOutput {
            backstepping: s.backstepping,
            v: s.w,
            v_dot: s.w_dot,
            y_d: self.tracking.reference.value(t),
            output_bounds: Some(self.bounds(t)),
        })
    }

    fn check_domain(&self, t: f64, x: &SVector<f64, N>) -> Result<(), ControlError> {
        self.feasible_at(t)?;
        let bounds = self.bounds(t);
        domain::output_inside(t, bounds.lo, x[0], bounds.hi)
    }

    /// y_lo(0) < y(0) < y_hi(0), and y_lo < y_d < y_hi on a grid over [0, t_end].
    fn check_feasibility(&self, x0: &SVector<f64, N>, t_end: f64) -> Result<(), ControlError> {
        self.check_domain(0.0, x0)?;
        let steps = libm::ceil(t_end / self.feasibility_step).max(1.0);
        // The grid's size is bounded, so a tiny step is refused, never a hang.
        if steps.is_nan() || steps > MAX_FEASIBILITY_POINTS as f64 {
            return Err(ControlError::InvalidParameter {
                name: "feasibility step",
                value: self.feasibility_step,
                requirement: "t_end / step <= 10^7 grid points",
            });
        }
        for i in 0..=steps as usize {
            self.feasible_at((i as f64 * self.feasibility_step).min(t_end))?;
        }
        Ok(())
    }
}

/// What one sample of the sampled-data controller did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleOutput<const N: usize> {
    /// The input to hold on the plant until the next sample.
    pub u: f64,
    /// The command after clamping to |u_c| <= xi.
    pub u_c: f64,
    /// The command the law asked for, before clamping.
    pub u_c_requested: f64,
    /// Whether the command was clamped at this sample.
    pub clamped: bool,
    /// The law's signals at this sample.
    pub signals: ControllerOutput<N>,
}

/// Clamp statistics: nothing is clamped without being counted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClampStats {
    pub samples: u64,
    pub clamped: u64,
    /// The largest |u_c| the law asked for, before clamping.
    pub largest_requested: f64,
}

/// How a sampled controller samples: its period Ts and its command bound xi, named, so that
/// neither can be passed for the other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// The sample period Ts, in seconds.
    pub period: f64,
    /// The command bound: every command is clamped to |u_c| <= xi.
    pub xi: f64,
}

/// The deployable controller: at each sample it reads x, computes u_c and clamps it to
/// |u_c| <= xi; Theorem 1 then applies on every interval: u stays in [u~_min(xi), u~_max(xi)].
///
/// Two uses, one per sampled semantics: [`SampledController::command`] for a physical
/// actuator whose state u is measured with x (the command is held on the actuator), and
/// [`SampledController::step`] for a software filter, where the controller advances its own
/// actuator state with the bound-preserving backward-Euler step and holds that u on the plant.
#[derive(Clone, Debug)]
pub struct SampledController<L, const N: usize> {
    law: L,
    period: f64,
    xi: f64,
    /// The actuator state a run starts from; [`SampledController::reset`] returns to it.
    u_initial: f64,
    u: f64,
    stats: ClampStats,
}

impl<L: Controller<N>, const N: usize> SampledController<L, N> {
    /// A controller sampling every `sampling.period` seconds with command bound `sampling.xi`,
    /// starting at u = 0.
    pub fn new(law: L, sampling: Sampling) -> Result<Self, ControlError> {
        let Sampling { period, xi } = sampling;
        if !(period.is_finite() && period > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "period",
                value: period,
                requirement: "Ts > 0",
            });
        }
        if !(xi.is_finite() && xi > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "xi",
                value: xi,
                requirement: "xi > 0",
            });
        }
        Ok(SampledController {
            law,
            period,
            xi,
            u_initial: 0.0,
            u: 0.0,
            stats: ClampStats::default(),
        })
    }

    /// Starts runs from actuator state `u0` instead of 0; it must be strictly inside
    /// Theorem 1's interval for this xi, where the bound-preserving step keeps it.
    pub fn with_initial_input(mut self, u0: f64) -> Result<Self, ControlError> {
        let Interval { lo, hi } = self.input_interval();
        if !(u0 >= lo && u0 <= hi) {
            return Err(ControlError::ActuatorOutOfBounds {
                u: u0,
                u_min: lo,
                u_max: hi,
            });
        }
        self.u_initial = u0;
        self.u = u0;
        Ok(self)
    }

    /// Returns to the initial actuator state and clears the clamp statistics, so that each
    /// run starts from the same controller, however many ran before.
    pub fn reset(&mut self) {
        self.u = self.u_initial;
        self.stats = ClampStats::default();
    }

    pub fn law(&self) -> &L {
        &self.law
    }

    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn xi(&self) -> f64 {
        self.xi
    }

    /// The actuator state, which is the input held on the plant.
    pub fn u(&self) -> f64 {
        self.u
    }

    pub fn stats(&self) -> ClampStats {
        self.stats
    }

    /// Theorem 1's interval for this controller's xi.
    pub fn input_interval(&self) -> Interval {
        self.law.actuator().theorem1_interval(self.xi)
    }

    /// One sample at time t and state x. Returns the input to hold until t + Ts.
    ///
    /// The held input is the actuator state at the sample, the one the law was computed
    /// with; the actuator then advances to t + Ts with the clamped command held.
    pub fn step(&mut self, t: f64, x: &SVector<f64, N>) -> Result<SampleOutput<N>, ControlError> {
        self.step_for(t, x, self.period)
    }

    /// One sample whose interval is `dt` long, at most the period: the last interval of a
    /// horizon that is not a whole number of periods is shorter.
    pub fn step_for(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        dt: f64,
    ) -> Result<SampleOutput<N>, ControlError> {
        if !(dt > 0.0 && dt <= self.period) {
            return Err(ControlError::InvalidParameter {
                name: "interval",
                value: dt,
                requirement: "0 < interval <= Ts",
            });
        }
        let out = self.command(t, x, self.u)?;
        self.u = self.law.actuator().step(self.u, out.u_c, dt)?;
        Ok(out)
    }

    /// The command for a measured actuator state `u`: the law at (t, x, u), clamped to
    /// |u_c| <= xi and counted. The controller's own actuator state is left alone; this is the
    /// sample of the physical semantics, where u is the real actuator's, read with x.
    pub fn command(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        u: f64,
    ) -> Result<SampleOutput<N>, ControlError> {
        let signals = self.law.checked_output(t, x, u)?;
        let requested = signals.backstepping.u_c;
        if !requested.is_finite() {
            return Err(ControlError::NonFiniteCommand { u_c: requested });
        }
        let u_c = requested.clamp(-self.xi, self.xi);
        let clamped = u_c != requested;
        self.stats.samples += 1;
        self.stats.clamped += u64::from(clamped);
        self.stats.largest_requested = self.stats.largest_requested.max(requested.abs());
        Ok(SampleOutput {
            u,
            u_c,
            u_c_requested: requested,
            clamped,
            signals,
        })
    }
}
