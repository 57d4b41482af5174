//! Controllers over a generated law: the continuous-time law for analysis, and the
//! sampled-data controller that keeps the input bound in discrete time.

use crate::actuator::Actuator;
use crate::domain;
use crate::error::ControlError;
use crate::law::{
    ActuatorParams, Backstepping, BarrierInputs, ConstrainedLaw, ConstrainedSignals, Estimates,
    Estimation, FloatArray, Interval, LawInputs, MAX_ESTIMATES, OutputBounds, Plant, SingleBarrier,
    SingleInputs, TrackingLaw, TrackingSignals,
};
use crate::real::Real;
use crate::reference::Reference;
use nalgebra::SVector;

/// The signals every controller reports at one instant, whatever its law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerOutput<const N: usize, T = f64> {
    pub backstepping: Backstepping<N, T>,
    /// The Lyapunov function (V, or W for the barrier design).
    pub v: T,
    /// Its derivative as the design predicts it.
    pub v_dot: T,
    /// y_d at this instant.
    pub y_d: T,
    /// [y_lo, y_hi] at this instant, for a law with output bounds.
    pub output_bounds: Option<Interval<T>>,
}

/// u_c at one instant with what a run's summary reads beside it: y_d, and the output
/// bounds for a law with them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandSummary<T = f64> {
    pub u_c: T,
    pub y_d: T,
    pub output_bounds: Option<Interval<T>>,
}

impl<const N: usize, T: Real> ControllerOutput<N, T> {
    /// The output of a light evaluation: u_c, y_d and the bounds, every other signal NaN
    /// (a run that records no trace reads none of them).
    pub fn summary_only(summary: CommandSummary<T>) -> Self {
        let unset = SVector::repeat(T::NAN);
        ControllerOutput {
            backstepping: Backstepping {
                phi: unset,
                eta: unset,
                eta_dot: unset,
                rho: T::NAN,
                h: T::NAN,
                u_c: summary.u_c,
            },
            v: T::NAN,
            v_dot: T::NAN,
            y_d: summary.y_d,
            output_bounds: summary.output_bounds,
        }
    }

    /// The tracking law's signals at reference value `y_d`.
    pub fn tracking(s: TrackingSignals<N, T>, y_d: T) -> Self {
        ControllerOutput {
            backstepping: s.backstepping,
            v: s.v,
            v_dot: s.v_dot,
            y_d,
            output_bounds: None,
        }
    }

    /// The same signals in `f64`, exactly.
    pub fn widen(&self) -> ControllerOutput<N> {
        ControllerOutput {
            backstepping: self.backstepping.widen(),
            v: self.v.to_f64(),
            v_dot: self.v_dot.to_f64(),
            y_d: self.y_d.to_f64(),
            output_bounds: self.output_bounds.map(|b| b.widen()),
        }
    }
}

/// An adaptive controller's update law: Gamma's diagonal (a gain per unknown, each finite and
/// >= 0, where 0 holds that estimate) and the estimates' start theta_hat(0), checked together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptation<T = f64> {
    gains: Estimates<T>,
    initial: Estimates<T>,
    /// The box the estimates are projected onto, when the user gives one.
    projection: Option<(Estimates<T>, Estimates<T>)>,
}

impl<T: Real> Adaptation<T> {
    /// One gain and one initial estimate per unknown, 1 to [`MAX_ESTIMATES`] of them.
    pub fn new(gains: &[T], initial: &[T]) -> Result<Self, ControlError<T>> {
        if gains.len() != initial.len() || gains.is_empty() || gains.len() > MAX_ESTIMATES {
            return Err(ControlError::InvalidParameter {
                name: "adaptation",
                value: T::from_count(gains.len()),
                requirement: crate::law::ESTIMATES_REQUIREMENT,
            });
        }
        domain::adaptation_gains(gains)?;
        domain::estimates(initial)?;
        Ok(Adaptation {
            gains: Estimates::from_slice(gains),
            initial: Estimates::from_slice(initial),
            projection: None,
        })
    }

    /// Keeps every estimate in [lo_k, hi_k] (parameter projection): an option, never on by
    /// default. Each interval finite with lo <= hi, one per unknown, and theta_hat(0) inside
    /// it. The identity's V' <= its known right-hand side still holds with the projection as
    /// long as the true theta lies in the box (Krstic, Kanellakopoulos and Kokotovic, 1995,
    /// appendix E), and the estimates cannot drift away under noise or saturation.
    pub fn with_projection(mut self, lo: &[T], hi: &[T]) -> Result<Self, ControlError<T>> {
        let count = self.count();
        if lo.len() != count || hi.len() != count {
            return Err(ControlError::InvalidParameter {
                name: "projection",
                value: T::from_count(lo.len().max(hi.len())),
                requirement: "one interval per unknown",
            });
        }
        for (k, ((&lo, &hi), &start)) in lo.iter().zip(hi).zip(self.initial()).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(ControlError::InvalidParameter {
                    name: "projection",
                    value: T::from_count(k),
                    requirement: "each interval [lo, hi] finite, lo <= hi (value: its index)",
                });
            }
            if !(lo <= start && start <= hi) {
                return Err(ControlError::InvalidParameter {
                    name: "projection",
                    value: start,
                    requirement: "each initial estimate inside its interval",
                });
            }
        }
        self.projection = Some((Estimates::from_slice(lo), Estimates::from_slice(hi)));
        Ok(self)
    }

    /// The projection's box, `(lo, hi)`, when there is one.
    pub fn projection(&self) -> Option<(&[T], &[T])> {
        self.projection
            .as_ref()
            .map(|(lo, hi)| (lo.as_slice(), hi.as_slice()))
    }

    /// The estimates moved back into the box (the sampled controller's projection, after
    /// each interval's step); nothing without one.
    pub fn project(&self, theta_hat: &mut [T]) {
        if let Some((lo, hi)) = self.projection() {
            for ((theta, &lo), &hi) in theta_hat.iter_mut().zip(lo).zip(hi) {
                *theta = theta.clamp(lo, hi);
            }
        }
    }

    /// theta_hat' with every component that would leave the box at its boundary set to 0
    /// (the continuous-time projection operator for a box); nothing without one.
    pub fn project_rate(&self, theta_hat: &[T], theta_hat_dot: &mut [T]) {
        if let Some((lo, hi)) = self.projection() {
            let bounds = lo.iter().zip(hi);
            for ((rate, &theta), (&lo, &hi)) in theta_hat_dot.iter_mut().zip(theta_hat).zip(bounds)
            {
                if (theta >= hi && *rate > T::ZERO) || (theta <= lo && *rate < T::ZERO) {
                    *rate = T::ZERO;
                }
            }
        }
    }

    /// Gamma's diagonal.
    pub fn gains(&self) -> &[T] {
        self.gains.as_slice()
    }

    /// theta_hat(0).
    pub fn initial(&self) -> &[T] {
        self.initial.as_slice()
    }

    /// The number of unknowns.
    pub fn count(&self) -> usize {
        self.gains.len()
    }
}

/// Where a controller evaluates its law: the time, the plant's state and the actuator's
/// output, and, for an adaptive law, the estimates it is evaluated at with room for their
/// rates.
#[derive(Debug)]
pub struct At<'a, const N: usize, T = f64> {
    pub t: T,
    pub x: &'a SVector<T, N>,
    pub u: T,
    /// theta_hat and room for theta_hat'; `None` evaluates an adaptive law at its
    /// adaptation's initial estimates (their rates dropped), and a known law as it is.
    pub estimates: Option<EstimatesAt<'a, T>>,
}

/// The estimates an adaptive law is evaluated at, and where theta_hat' is written: each as
/// long as the adaptation's count (empty for a known law).
#[derive(Debug)]
pub struct EstimatesAt<'a, T = f64> {
    pub theta_hat: &'a [T],
    pub theta_hat_dot: &'a mut [T],
}

impl<'a, const N: usize, T: Real> At<'a, N, T> {
    /// (t, x, u), at the initial estimates of an adaptive law.
    pub fn new(t: T, x: &'a SVector<T, N>, u: T) -> Self {
        At {
            t,
            x,
            u,
            estimates: None,
        }
    }

    /// The same point at the estimates `theta_hat`, theta_hat' written into `theta_hat_dot`.
    pub fn estimated(self, theta_hat: &'a [T], theta_hat_dot: &'a mut [T]) -> Self {
        At {
            estimates: Some(EstimatesAt {
                theta_hat,
                theta_hat_dot,
            }),
            ..self
        }
    }
}

/// A closed-loop law: what the controllers and the simulations need from a design.
///
/// `Float` is the type the law computes in; time, state and input come in that type. A law
/// is evaluated at an [`At`] (the estimates of an adaptive law in it) in two ways, each
/// unchecked or checked: every signal ([`Controller::output`]), or the command with what a
/// run's summary reads beside it ([`Controller::command_summary`], through the law's
/// command-only entry point).
pub trait Controller<const N: usize> {
    type Float: Real;
    type Plant: Plant<N, Self::Float>;
    fn plant(&self) -> &Self::Plant;
    fn actuator(&self) -> &Actuator<Self::Float>;
    /// Every signal at `at` for finite inputs, whatever h(u) is, with theta_hat' written.
    #[allow(clippy::type_complexity)]
    fn output(
        &self,
        at: At<'_, N, Self::Float>,
    ) -> Result<ControllerOutput<N, Self::Float>, ControlError<Self::Float>>;

    /// u_c at `at` with y_d and the output bounds, for finite inputs: what a deployed
    /// controller and a run that records no trace need. The controllers compute it through
    /// the law's command-only entry point (the same u_c, bit for bit, as
    /// [`Controller::output`]'s), reading y_d and the bounds off the jets the law takes;
    /// this default takes it from [`Controller::output`].
    fn command_summary(
        &self,
        at: At<'_, N, Self::Float>,
    ) -> Result<CommandSummary<Self::Float>, ControlError<Self::Float>> {
        let out = self.output(at)?;
        Ok(CommandSummary {
            u_c: out.backstepping.u_c,
            y_d: out.y_d,
            output_bounds: out.output_bounds,
        })
    }

    /// Checks the law's domain at (t, x) beyond finiteness; the barrier law needs the
    /// output strictly inside its bounds. Tracking laws have no such condition.
    fn check_domain(
        &self,
        t: Self::Float,
        x: &SVector<Self::Float, N>,
    ) -> Result<(), ControlError<Self::Float>> {
        let _ = (t, x);
        Ok(())
    }

    /// Checks, before a run from x0 on [0, t_end], what the design assumes of the reference
    /// and the initial state: the domain at (0, x0), then [`Controller::check_horizon`].
    /// Tracking laws assume nothing.
    fn check_feasibility(
        &self,
        x0: &SVector<Self::Float, N>,
        t_end: Self::Float,
    ) -> Result<(), ControlError<Self::Float>> {
        self.check_domain(Self::Float::ZERO, x0)?;
        self.check_horizon(t_end)
    }

    /// The part of [`Controller::check_feasibility`] that does not depend on x0: what the
    /// design assumes of the reference over [0, t_end]. Runs of one law from several
    /// initial states need it once.
    fn check_horizon(&self, t_end: Self::Float) -> Result<(), ControlError<Self::Float>> {
        let _ = t_end;
        Ok(())
    }

    /// The continuous-time law: an error once h(u) <= 0, where u_c is singular and
    /// Theorem 1's premise (u_c finite) fails, or outside the law's domain.
    #[allow(clippy::type_complexity)]
    fn checked_output(
        &self,
        at: At<'_, N, Self::Float>,
    ) -> Result<ControllerOutput<N, Self::Float>, ControlError<Self::Float>> {
        domain::input(self.actuator(), at.u)?;
        self.check_domain(at.t, at.x)?;
        self.output(at)
    }

    /// [`Controller::command_summary`] inside the law's domain, with the checks of
    /// [`Controller::checked_output`] in its order: the sampled controller's every sample.
    fn checked_command_summary(
        &self,
        at: At<'_, N, Self::Float>,
    ) -> Result<CommandSummary<Self::Float>, ControlError<Self::Float>> {
        domain::input(self.actuator(), at.u)?;
        self.check_domain(at.t, at.x)?;
        self.command_summary(at)
    }

    /// The adaptive law's update law and start, for a controller that estimates unknowns;
    /// `None` for a law of a known plant. A controller with one carries theta_hat as its
    /// state: the continuous run integrates it with the plant, and the sampled controller
    /// advances it over each interval with the sample's theta_hat' held.
    fn adaptation(&self) -> Option<&Adaptation<Self::Float>> {
        None
    }

    /// The name of unknown `k`, for the traces' columns.
    fn estimate_name(&self, k: usize) -> &str {
        let _ = k;
        ""
    }
}

/// Checks that every component of the state is finite, naming the first that is not.
pub fn check_state<T: Real, const N: usize>(x: &SVector<T, N>) -> Result<(), ControlError<T>> {
    domain::state(x.as_slice())
}

/// Every signal of a list finite, naming the first that is not.
fn check_signals<'a, T: Real + 'a>(
    signals: impl IntoIterator<Item = (&'static str, &'a [T])>,
) -> Result<(), ControlError<T>> {
    signals
        .into_iter()
        .try_for_each(|(name, values)| domain::finite(name, values))
}

/// Every signal of a tracking law finite, naming the first that is not.
fn check_tracking_signals<T: Real, const N: usize>(
    s: &TrackingSignals<N, T>,
) -> Result<(), ControlError<T>> {
    check_signals(s.named())
}

/// Every signal of a constrained law finite, naming the first that is not.
fn check_constrained_signals<T: Real, const N: usize>(
    s: &ConstrainedSignals<N, T>,
) -> Result<(), ControlError<T>> {
    check_signals(s.named())
}

/// A signal's jet [s, s', …] at t, every entry checked finite: the reference's, or a bound's.
fn checked_jet<T: Real, J: FloatArray<T>>(
    signal: &impl Reference<T>,
    t: T,
) -> Result<J, ControlError<T>> {
    finite_jet(jet_of(signal, t), t)
}

/// A signal's jet [s, s', …] at t, unchecked.
fn jet_of<T: Real, J: FloatArray<T>>(signal: &impl Reference<T>, t: T) -> J {
    let mut jet = J::filled(T::ZERO);
    signal.fill_jet(t, jet.as_mut());
    jet
}

/// The jet, when every entry is finite.
fn finite_jet<T: Real, J: FloatArray<T>>(jet: J, t: T) -> Result<J, ControlError<T>> {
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
pub fn check_input<T: Real>(actuator: &Actuator<T>, u: T) -> Result<(), ControlError<T>> {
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

/// A generated tracking law with its reference, gains and actuator, all validated; with an
/// [`Adaptation`], the adaptive law of a plant with unknowns.
#[derive(Clone, Debug)]
///
/// `T` is the float type the law computes in (the plant's); the reference is in it too.
pub struct TrackingController<P: TrackingLaw<N, T>, R, const N: usize, T: Real = f64> {
    plant: P,
    reference: R,
    gains: P::Gains,
    actuator: Actuator<T>,
    adaptation: Option<Adaptation<T>>,
}

impl<P: TrackingLaw<N, T>, R: Reference<T>, const N: usize, T: Real>
    TrackingController<P, R, N, T>
{
    /// Checks the gains (every k_i > 0) and the actuator (with the spec's gamma).
    pub fn new(
        plant: P,
        reference: R,
        gains: P::Gains,
        actuator: ActuatorParams<T>,
    ) -> Result<Self, ControlError<T>> {
        domain::gains(gains.as_ref())?;
        let actuator = Actuator::for_plant(&plant, actuator)?;
        Ok(TrackingController {
            plant,
            reference,
            gains,
            actuator,
            adaptation: None,
        })
    }

    /// The adaptive law, estimating the plant's unknowns with `adaptation`: the law must
    /// estimate as many unknowns ([`TrackingLaw::estimate_count`]) as it has gains.
    pub fn with_adaptation(mut self, adaptation: Adaptation<T>) -> Result<Self, ControlError<T>> {
        if self.plant.estimate_count() != adaptation.count() {
            return Err(ControlError::InvalidParameter {
                name: "adaptation",
                value: T::from_count(adaptation.count()),
                requirement: "one gain per unknown of the law (a law of a known plant takes none)",
            });
        }
        self.adaptation = Some(adaptation);
        Ok(self)
    }

    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The reference jet [y_d, …, y_d^(N+1)] at t, checked finite.
    pub fn jet(&self, t: T) -> Result<P::Jet, ControlError<T>> {
        checked_jet(&self.reference, t)
    }

    /// Every signal of the generated law at (t, x, u), with finite inputs, whatever h(u) is.
    /// A g_i(x) that vanishes, or any signal that comes out NaN or infinite, is an error. An
    /// adaptive law is evaluated at its initial estimates.
    pub fn signals(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
    ) -> Result<TrackingSignals<N, T>, ControlError<T>> {
        self.at_initial(|theta_hat, rates| self.estimated_signals(t, x, u, (theta_hat, rates)))
    }

    /// [`TrackingController::signals`] at the estimates theta_hat, with their rates
    /// theta_hat' written and checked finite.
    fn estimated_signals(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> Result<TrackingSignals<N, T>, ControlError<T>> {
        let jet = self.checked_inputs(t, x, u)?;
        domain::estimates(theta_hat)?;
        let signals = self.law_signals(x, u, &jet, (theta_hat, &mut *rates));
        check_tracking_signals(&signals)?;
        domain::finite("theta_hat_dot", rates)?;
        Ok(signals)
    }

    /// u_c alone at (t, x, u), through the law's command-only entry point, with the checks
    /// of [`TrackingController::signals`] on the inputs and u_c finite.
    pub fn command(&self, t: T, x: &SVector<T, N>, u: T) -> Result<T, ControlError<T>> {
        Ok(self.command_summary(At::new(t, x, u))?.u_c)
    }

    /// The command at checked inputs, with the estimates checked and their rates written;
    /// u_c and the rates checked finite.
    fn command_with(
        &self,
        x: &SVector<T, N>,
        u: T,
        jet: &P::Jet,
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> Result<T, ControlError<T>> {
        domain::estimates(theta_hat)?;
        let u_c = self.law_command(x, u, jet, (theta_hat, &mut *rates));
        domain::finite("u_c", &[u_c])?;
        domain::finite("theta_hat_dot", rates)?;
        Ok(u_c)
    }

    /// `f` at the estimates a run starts from, with room for their rates: the adaptation's,
    /// or none (and no copy) for a known plant's law.
    fn at_initial<V>(&self, f: impl FnOnce(&[T], &mut [T]) -> V) -> V {
        match &self.adaptation {
            None => f(&[], &mut []),
            Some(adaptation) => {
                let mut rates = adaptation.initial;
                f(adaptation.initial(), rates.as_mut_slice())
            }
        }
    }

    /// `f` at the estimates of an [`At`]: its own, or the initial ones where it has none.
    fn at_estimates<V>(
        &self,
        estimates: Option<EstimatesAt<'_, T>>,
        f: impl FnOnce((&[T], &mut [T])) -> V,
    ) -> V {
        match estimates {
            Some(e) => f((e.theta_hat, e.theta_hat_dot)),
            None => self.at_initial(|theta_hat, rates| f((theta_hat, rates))),
        }
    }

    /// The estimation of one evaluation at `theta_hat`, its rates written into `rates`.
    fn estimation<'a>(
        &'a self,
        theta_hat: &'a [T],
        rates: &'a mut [T],
    ) -> Option<Estimation<'a, T>> {
        self.adaptation.as_ref().map(|a| Estimation {
            theta_hat,
            adaptation: a.gains(),
            theta_hat_dot: rates,
        })
    }

    /// The law's inputs at (x, u) and the reference's jet: the controller's gains and
    /// actuator with them.
    fn law_inputs<'a>(
        &'a self,
        x: &'a SVector<T, N>,
        u: T,
        jet: &'a P::Jet,
    ) -> SingleInputs<'a, N, P::Jet, P::Gains, T> {
        LawInputs {
            x,
            u,
            reference: jet,
            gains: &self.gains,
            actuator: self.actuator.params(),
        }
    }

    /// Every signal of the law at checked inputs: the known law's, or the adaptive law's at
    /// the estimates, which are replaced by their rates.
    fn law_signals(
        &self,
        x: &SVector<T, N>,
        u: T,
        jet: &P::Jet,
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> TrackingSignals<N, T> {
        let inputs = self.law_inputs(x, u, jet);
        match self.estimation(theta_hat, rates) {
            None => self.plant.tracking(inputs),
            Some(e) => self.plant.estimated_tracking(inputs, e),
        }
    }

    /// u_c alone at checked inputs, as [`TrackingController::law_signals`].
    fn law_command(
        &self,
        x: &SVector<T, N>,
        u: T,
        jet: &P::Jet,
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> T {
        let inputs = self.law_inputs(x, u, jet);
        match self.estimation(theta_hat, rates) {
            None => self.plant.tracking_command(inputs),
            Some(e) => self.plant.estimated_tracking_command(inputs, e),
        }
    }

    /// The law's inputs at (t, x, u), checked: x and u finite, the reference jet finite, and
    /// every g_i(x) finite and non-zero.
    fn checked_inputs(&self, t: T, x: &SVector<T, N>, u: T) -> Result<P::Jet, ControlError<T>> {
        self.checked_inputs_with(t, x, u, jet_of(&self.reference, t))
    }

    /// [`TrackingController::checked_inputs`] with the reference's jet at t already taken.
    fn checked_inputs_with(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
        jet: P::Jet,
    ) -> Result<P::Jet, ControlError<T>> {
        check_state(x)?;
        check_input(&self.actuator, u)?;
        let jet = finite_jet(jet, t)?;
        domain::input_gains(self.plant.input_gain(x).as_slice())?;
        Ok(jet)
    }
}

impl<P: TrackingLaw<N, T>, R: Reference<T>, const N: usize, T: Real> Controller<N>
    for TrackingController<P, R, N, T>
{
    type Float = T;
    type Plant = P;

    fn plant(&self) -> &P {
        &self.plant
    }

    fn actuator(&self) -> &Actuator<T> {
        &self.actuator
    }

    fn output(&self, at: At<'_, N, T>) -> Result<ControllerOutput<N, T>, ControlError<T>> {
        let (t, x, u) = (at.t, at.x, at.u);
        let signals = self.at_estimates(at.estimates, |estimates| {
            self.estimated_signals(t, x, u, estimates)
        })?;
        Ok(ControllerOutput::tracking(signals, self.reference.value(t)))
    }

    fn command_summary(&self, at: At<'_, N, T>) -> Result<CommandSummary<T>, ControlError<T>> {
        let jet = self.checked_inputs(at.t, at.x, at.u)?;
        let u_c = self.at_estimates(at.estimates, |estimates| {
            self.command_with(at.x, at.u, &jet, estimates)
        })?;
        Ok(CommandSummary {
            u_c,
            y_d: jet.as_ref()[0],
            output_bounds: None,
        })
    }

    fn adaptation(&self) -> Option<&Adaptation<T>> {
        self.adaptation.as_ref()
    }

    fn estimate_name(&self, k: usize) -> &str {
        self.plant.estimate_name(k)
    }
}

/// The barrier law's own settings: the output bounds, as reference signals with their jets,
/// and delta > 0 of kbar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barrier<Lo, Hi, T = f64> {
    /// y_lo(t).
    pub lower: Lo,
    /// y_hi(t).
    pub upper: Hi,
    /// delta > 0 in kbar = sqrt((alpha'/alpha)^2 + (beta'/beta)^2 + delta).
    pub delta: T,
}

/// The most points the feasibility check samples over a horizon.
pub const MAX_FEASIBILITY_POINTS: usize = 10_000_000;

/// The step of the grid on which a barrier controller checks y_lo < y_d < y_hi over its
/// horizon, unless set (`ConstrainedController::with_feasibility_step`), in seconds.
pub const FEASIBILITY_STEP: f64 = 1e-3;

/// A generated constrained law (Problem 2) with its reference, output bounds, gains, delta
/// and actuator, all validated. The bounds are reference signals, so their jets come with them.
#[derive(Clone, Debug)]
pub struct ConstrainedController<P: ConstrainedLaw<N, T>, R, Lo, Hi, const N: usize, T: Real = f64>
{
    tracking: TrackingController<P, R, N, T>,
    lower: Lo,
    upper: Hi,
    delta: T,
    /// The grid on which `check_feasibility` checks y_lo < y_d < y_hi over the horizon.
    feasibility_step: T,
}

impl<
    P: ConstrainedLaw<N, T>,
    R: Reference<T>,
    Lo: Reference<T>,
    Hi: Reference<T>,
    const N: usize,
    T: Real,
> ConstrainedController<P, R, Lo, Hi, N, T>
{
    /// Checks the gains, the actuator and delta > 0. The feasibility of the bounds is checked
    /// before each run, by [`Controller::check_feasibility`]. The arguments are those of
    /// [`TrackingController::new`], and the barrier's own settings, named.
    pub fn new(
        plant: P,
        reference: R,
        gains: P::Gains,
        actuator: ActuatorParams<T>,
        barrier: Barrier<Lo, Hi, T>,
    ) -> Result<Self, ControlError<T>> {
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
            feasibility_step: T::from_f64(FEASIBILITY_STEP),
        })
    }

    /// The adaptive barrier law, as [`TrackingController::with_adaptation`].
    pub fn with_adaptation(mut self, adaptation: Adaptation<T>) -> Result<Self, ControlError<T>> {
        self.tracking = self.tracking.with_adaptation(adaptation)?;
        Ok(self)
    }

    /// Sets the grid step of the feasibility check over the horizon (default 1 ms). The check
    /// samples the signals; a violation narrower than the step can pass unseen.
    pub fn with_feasibility_step(mut self, step: T) -> Result<Self, ControlError<T>> {
        if !(step.is_finite() && step > T::ZERO) {
            return Err(ControlError::InvalidParameter {
                name: "feasibility step",
                value: step,
                requirement: "step > 0",
            });
        }
        self.feasibility_step = step;
        Ok(self)
    }

    pub fn delta(&self) -> T {
        self.delta
    }

    /// [y_lo(t), y_hi(t)].
    pub fn bounds(&self, t: T) -> Interval<T> {
        Interval {
            lo: self.lower.value(t),
            hi: self.upper.value(t),
        }
    }

    /// Every signal of the generated constrained law at (t, x, u), for finite inputs.
    pub fn signals(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
    ) -> Result<ConstrainedSignals<N, T>, ControlError<T>> {
        (self.tracking)
            .at_initial(|theta_hat, rates| self.estimated_signals(t, x, u, (theta_hat, rates)))
    }

    /// [`ConstrainedController::signals`] at the estimates theta_hat, with their rates
    /// theta_hat' written and checked finite.
    fn estimated_signals(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> Result<ConstrainedSignals<N, T>, ControlError<T>> {
        let (jet, bounds) = self.checked_inputs(t, x, u)?;
        domain::estimates(theta_hat)?;
        let signals = self.law_signals(x, u, (&jet, &bounds), (theta_hat, &mut *rates));
        check_constrained_signals(&signals)?;
        domain::finite("theta_hat_dot", rates)?;
        Ok(signals)
    }

    /// u_c alone at (t, x, u), through the law's command-only entry point, with the checks
    /// of [`ConstrainedController::signals`] on the inputs and u_c finite.
    pub fn command(&self, t: T, x: &SVector<T, N>, u: T) -> Result<T, ControlError<T>> {
        Ok(self.command_summary(At::new(t, x, u))?.u_c)
    }

    /// The command at checked inputs, as [`TrackingController::command_with`].
    fn command_with(
        &self,
        x: &SVector<T, N>,
        u: T,
        jets: (&P::Jet, &OutputBounds<P::Jet>),
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> Result<T, ControlError<T>> {
        domain::estimates(theta_hat)?;
        let u_c = self.law_command(x, u, jets, (theta_hat, &mut *rates));
        domain::finite("u_c", &[u_c])?;
        domain::finite("theta_hat_dot", rates)?;
        Ok(u_c)
    }

    /// The command summary at checked jets: u_c at the estimates of `at`, with y_d and the
    /// bounds read off the jets.
    fn summary_with(
        &self,
        at: At<'_, N, T>,
        (jet, bounds): (P::Jet, OutputBounds<P::Jet>),
    ) -> Result<CommandSummary<T>, ControlError<T>> {
        let u_c = (self.tracking).at_estimates(at.estimates, |estimates| {
            self.command_with(at.x, at.u, (&jet, &bounds), estimates)
        })?;
        Ok(CommandSummary {
            u_c,
            y_d: jet.as_ref()[0],
            output_bounds: Some(Interval {
                lo: bounds.lower.as_ref()[0],
                hi: bounds.upper.as_ref()[0],
            }),
        })
    }

    /// The barrier's inputs: the bounds' jets at this instant and the controller's delta.
    fn barrier_inputs<'a>(&self, bounds: &'a OutputBounds<P::Jet>) -> SingleBarrier<'a, P::Jet, T> {
        BarrierInputs {
            bounds,
            delta: self.delta,
        }
    }

    /// Every signal at checked inputs, as [`TrackingController::law_signals`].
    fn law_signals(
        &self,
        x: &SVector<T, N>,
        u: T,
        (jet, bounds): (&P::Jet, &OutputBounds<P::Jet>),
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> ConstrainedSignals<N, T> {
        let tracking = &self.tracking;
        let inputs = tracking.law_inputs(x, u, jet);
        let barrier = self.barrier_inputs(bounds);
        match tracking.estimation(theta_hat, rates) {
            None => (tracking.plant).constrained(inputs, barrier),
            Some(e) => (tracking.plant).estimated_constrained(inputs, barrier, e),
        }
    }

    /// u_c alone at checked inputs, as [`TrackingController::law_command`].
    fn law_command(
        &self,
        x: &SVector<T, N>,
        u: T,
        (jet, bounds): (&P::Jet, &OutputBounds<P::Jet>),
        (theta_hat, rates): (&[T], &mut [T]),
    ) -> T {
        let tracking = &self.tracking;
        let inputs = tracking.law_inputs(x, u, jet);
        let barrier = self.barrier_inputs(bounds);
        match tracking.estimation(theta_hat, rates) {
            None => (tracking.plant).constrained_command(inputs, barrier),
            Some(e) => (tracking.plant).estimated_constrained_command(inputs, barrier, e),
        }
    }

    /// The law's inputs at (t, x, u), checked: the tracking law's, and both bounds' jets
    /// finite.
    #[allow(clippy::type_complexity)]
    fn checked_inputs(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
    ) -> Result<(P::Jet, OutputBounds<P::Jet>), ControlError<T>> {
        self.checked_inputs_with(t, x, u, self.jets(t))
    }

    /// The reference's and the bounds' jets at t, unchecked.
    fn jets(&self, t: T) -> (P::Jet, OutputBounds<P::Jet>) {
        let bounds = OutputBounds {
            lower: jet_of(&self.lower, t),
            upper: jet_of(&self.upper, t),
        };
        (jet_of(&self.tracking.reference, t), bounds)
    }

    /// [`ConstrainedController::checked_inputs`] with the jets at t already taken.
    #[allow(clippy::type_complexity)]
    fn checked_inputs_with(
        &self,
        t: T,
        x: &SVector<T, N>,
        u: T,
        (jet, bounds): (P::Jet, OutputBounds<P::Jet>),
    ) -> Result<(P::Jet, OutputBounds<P::Jet>), ControlError<T>> {
        let jet = self.tracking.checked_inputs_with(t, x, u, jet)?;
        let lower = finite_jet(bounds.lower, t)?;
        let upper = finite_jet(bounds.upper, t)?;
        Ok((jet, OutputBounds { lower, upper }))
    }

    fn feasible_at(&self, t: T) -> Result<(), ControlError<T>> {
        let bounds = self.bounds(t);
        domain::reference_inside(t, self.tracking.reference.value(t), bounds)
    }

    /// [`Controller::check_domain`] on the reference's value and the bounds at t: y_d and
    /// then y strictly between them.
    fn check_domain_between(
        t: T,
        x: &SVector<T, N>,
        y_d: T,
        bounds: Interval<T>,
    ) -> Result<(), ControlError<T>> {
        domain::reference_inside(t, y_d, bounds)?;
        domain::output_inside(t, x[0], bounds)
    }
}

impl<
    P: ConstrainedLaw<N, T>,
    R: Reference<T>,
    Lo: Reference<T>,
    Hi: Reference<T>,
    const N: usize,
    T: Real,
> Controller<N> for ConstrainedController<P, R, Lo, Hi, N, T>
{
    type Float = T;
    type Plant = P;

    fn plant(&self) -> &P {
        &self.tracking.plant
    }

    fn actuator(&self) -> &Actuator<T> {
        &self.tracking.actuator
    }

    /// Outside the output bounds the values are not meaningful (W is undefined there); use
    /// [`Controller::checked_output`] for a checked evaluation.
    fn output(&self, at: At<'_, N, T>) -> Result<ControllerOutput<N, T>, ControlError<T>> {
        let (t, x, u) = (at.t, at.x, at.u);
        let s = (self.tracking).at_estimates(at.estimates, |estimates| {
            self.estimated_signals(t, x, u, estimates)
        })?;
        Ok(ControllerOutput {
            backstepping: s.backstepping,
            v: s.w,
            v_dot: s.w_dot,
            y_d: self.tracking.reference.value(t),
            output_bounds: Some(self.bounds(t)),
        })
    }

    fn command_summary(&self, at: At<'_, N, T>) -> Result<CommandSummary<T>, ControlError<T>> {
        let jets = self.checked_inputs(at.t, at.x, at.u)?;
        self.summary_with(at, jets)
    }

    fn checked_command_summary(
        &self,
        at: At<'_, N, T>,
    ) -> Result<CommandSummary<T>, ControlError<T>> {
        let (t, x, u) = (at.t, at.x, at.u);
        domain::input(&self.tracking.actuator, u)?;
        // Each signal once a sample: its value at t, which the domain checks read, is its
        // jet's first entry (bit for bit, `Reference::fill_jet`'s contract); the checks come
        // in the order of `check_domain` and then `checked_inputs`.
        let (jet, bounds) = self.jets(t);
        let values = Interval {
            lo: bounds.lower.as_ref()[0],
            hi: bounds.upper.as_ref()[0],
        };
        Self::check_domain_between(t, x, jet.as_ref()[0], values)?;
        let jets = self.checked_inputs_with(t, x, u, (jet, bounds))?;
        self.summary_with(at, jets)
    }

    fn adaptation(&self) -> Option<&Adaptation<T>> {
        self.tracking.adaptation.as_ref()
    }

    fn estimate_name(&self, k: usize) -> &str {
        self.tracking.plant.estimate_name(k)
    }

    fn check_domain(&self, t: T, x: &SVector<T, N>) -> Result<(), ControlError<T>> {
        let y_d = self.tracking.reference.value(t);
        Self::check_domain_between(t, x, y_d, self.bounds(t))
    }

    /// y_lo < y_d < y_hi on a grid over [0, t_end] (after y_lo(0) < y(0) < y_hi(0), which
    /// [`Controller::check_feasibility`] checks first).
    fn check_horizon(&self, t_end: T) -> Result<(), ControlError<T>> {
        // The count is taken in f64 (exact for any f32 too), so that an f32 horizon of many
        // steps is not miscounted; this check runs once, before a run, never in a step.
        let steps = libm::ceil(t_end.to_f64() / self.feasibility_step.to_f64()).max(1.0);
        // The grid's size is bounded, so a tiny step is refused, never a hang.
        if steps.is_nan() || steps > MAX_FEASIBILITY_POINTS as f64 {
            return Err(ControlError::InvalidParameter {
                name: "feasibility step",
                value: self.feasibility_step,
                requirement: "t_end / step <= 10^7 grid points",
            });
        }
        for i in 0..=steps as usize {
            self.feasible_at((T::from_count(i) * self.feasibility_step).min(t_end))?;
        }
        Ok(())
    }
}

/// What one sample of the sampled-data controller did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleOutput<const N: usize, T = f64> {
    /// The input to hold on the plant until the next sample.
    pub u: T,
    /// The command after clamping to |u_c| <= xi.
    pub u_c: T,
    /// The command the law asked for, before clamping.
    pub u_c_requested: T,
    /// Whether the command was clamped at this sample.
    pub clamped: bool,
    /// The law's signals at this sample.
    pub signals: ControllerOutput<N, T>,
}

impl<const N: usize, T: Real> SampleOutput<N, T> {
    /// The same sample in `f64`, exactly.
    pub fn widen(&self) -> SampleOutput<N> {
        SampleOutput {
            u: self.u.to_f64(),
            u_c: self.u_c.to_f64(),
            u_c_requested: self.u_c_requested.to_f64(),
            clamped: self.clamped,
            signals: self.signals.widen(),
        }
    }
}

/// What one sample of the command-only path did ([`SampledController::step_command`]):
/// [`SampleOutput`] without the law's other signals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandSample<T = f64> {
    /// The input to hold on the plant until the next sample.
    pub u: T,
    /// The command after clamping to |u_c| <= xi.
    pub u_c: T,
    /// The command the law asked for, before clamping.
    pub u_c_requested: T,
    /// Whether the command was clamped at this sample.
    pub clamped: bool,
}

/// Clamp statistics: nothing is clamped without being counted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClampStats<T = f64> {
    pub samples: u64,
    pub clamped: u64,
    /// The largest |u_c| the law asked for, before clamping.
    pub largest_requested: T,
}

impl<T: Real> ClampStats<T> {
    /// The same counts, with the largest request in `f64`.
    pub fn widen(&self) -> ClampStats {
        ClampStats {
            samples: self.samples,
            clamped: self.clamped,
            largest_requested: self.largest_requested.to_f64(),
        }
    }
}

/// How a sampled controller samples: its period Ts and its command bound xi, named, so that
/// neither can be passed for the other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling<T = f64> {
    /// The sample period Ts, in seconds.
    pub period: T,
    /// The command bound: every command is clamped to |u_c| <= xi.
    pub xi: T,
}

/// The deployable controller: at each sample it reads x, computes u_c and clamps it to
/// |u_c| <= xi; Theorem 1 then applies on every interval: u stays in [u~_min(xi), u~_max(xi)].
///
/// Two uses, one per sampled semantics: [`SampledController::command`] for a physical
/// actuator whose state u is measured with x (the command is held on the actuator), and
/// [`SampledController::step`] for a software filter, where the controller advances its own
/// actuator state with the bound-preserving backward-Euler step and holds that u on the plant.
///
/// It computes in its law's float type, `L::Float`: an `f32` law gives an `f32` controller,
/// whose every step is single precision.
#[derive(Clone, Debug)]
pub struct SampledController<L: Controller<N>, const N: usize> {
    law: L,
    period: L::Float,
    xi: L::Float,
    /// The actuator state a run starts from; [`SampledController::reset`] returns to it.
    u_initial: L::Float,
    u: L::Float,
    /// An adaptive law's estimates theta_hat, advanced over each interval with the sample's
    /// theta_hat' held (empty for a known plant's law).
    theta_hat: Estimates<L::Float>,
    stats: ClampStats<L::Float>,
}

/// The errors of a sampled controller over law `L`, in its float type.
type ErrorOf<L, const N: usize> = ControlError<<L as Controller<N>>::Float>;

impl<L: Controller<N>, const N: usize> SampledController<L, N> {
    /// A controller sampling every `sampling.period` seconds with command bound `sampling.xi`,
    /// starting at u = 0.
    pub fn new(law: L, sampling: Sampling<L::Float>) -> Result<Self, ErrorOf<L, N>> {
        let Sampling { period, xi } = sampling;
        let zero = L::Float::ZERO;
        if !(period.is_finite() && period > zero) {
            return Err(ControlError::InvalidParameter {
                name: "period",
                value: period,
                requirement: "Ts > 0",
            });
        }
        if !(xi.is_finite() && xi > zero) {
            return Err(ControlError::InvalidParameter {
                name: "xi",
                value: xi,
                requirement: "xi > 0",
            });
        }
        let theta_hat = initial_estimates(&law);
        Ok(SampledController {
            law,
            period,
            xi,
            u_initial: zero,
            u: zero,
            theta_hat,
            stats: ClampStats::default(),
        })
    }

    /// Starts runs from actuator state `u0` instead of 0; it must be strictly inside
    /// Theorem 1's interval for this xi, where the bound-preserving step keeps it.
    pub fn with_initial_input(mut self, u0: L::Float) -> Result<Self, ErrorOf<L, N>> {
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
        self.theta_hat = initial_estimates(&self.law);
        self.stats = ClampStats::default();
    }

    /// The estimates theta_hat the next sample computes with: an adaptive law's, empty
    /// for a known plant's.
    pub fn estimates(&self) -> &[L::Float] {
        self.theta_hat.as_slice()
    }

    pub fn law(&self) -> &L {
        &self.law
    }

    pub fn period(&self) -> L::Float {
        self.period
    }

    pub fn xi(&self) -> L::Float {
        self.xi
    }

    /// The actuator state, which is the input held on the plant.
    pub fn u(&self) -> L::Float {
        self.u
    }

    pub fn stats(&self) -> ClampStats<L::Float> {
        self.stats
    }

    /// Theorem 1's interval for this controller's xi.
    pub fn input_interval(&self) -> Interval<L::Float> {
        self.law.actuator().theorem1_interval(self.xi)
    }

    /// One sample at time t and state x. Returns the input to hold until t + Ts.
    ///
    /// The held input is the actuator state at the sample, the one the law was computed
    /// with; the actuator then advances to t + Ts with the clamped command held.
    #[allow(clippy::type_complexity)]
    pub fn step(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.step_for(t, x, self.period)
    }

    /// One sample whose interval is `dt` long, at most the period: the last interval of a
    /// horizon that is not a whole number of periods is shorter.
    #[allow(clippy::type_complexity)]
    pub fn step_for(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        dt: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.held_for(dt, |c| c.read(t, x, c.u, (dt, Reading::Signals)))
    }

    /// The command for a measured actuator state `u`: the law at (t, x, u), clamped to
    /// |u_c| <= xi and counted. The controller's own actuator state is left alone; this is the
    /// sample of the physical semantics, where u is the real actuator's, read with x. An
    /// adaptive law's estimates then advance over one period.
    #[allow(clippy::type_complexity)]
    pub fn command(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        u: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.command_for(t, x, u, self.period)
    }

    /// [`SampledController::command`] for an interval `dt` long (0 < dt <= Ts), over which
    /// an adaptive law's estimates advance: the last interval of a horizon that is not a
    /// whole number of periods is shorter.
    #[allow(clippy::type_complexity)]
    pub fn command_for(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        u: L::Float,
        dt: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.check_interval(dt)?;
        self.read(t, x, u, (dt, Reading::Signals))
    }

    /// [`SampledController::command`] through [`Controller::checked_command_summary`]: the
    /// same u_c, clamp and count, and of the law's signals only y_d and the bounds, for a
    /// run that records no trace.
    #[allow(clippy::type_complexity)]
    pub fn command_summary(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        u: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.command_summary_for(t, x, u, self.period)
    }

    /// [`SampledController::command_summary`] for an interval `dt` long, as
    /// [`SampledController::command_for`].
    #[allow(clippy::type_complexity)]
    pub fn command_summary_for(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        u: L::Float,
        dt: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.check_interval(dt)?;
        self.read(t, x, u, (dt, Reading::Summary))
    }

    /// [`SampledController::step_for`] through [`SampledController::command_summary`].
    #[allow(clippy::type_complexity)]
    pub fn step_summary_for(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        dt: L::Float,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.held_for(dt, |c| c.read(t, x, c.u, (dt, Reading::Summary)))
    }

    /// One sample's reading of the law at (t, x, u) and the controller's estimates, the
    /// command clamped and counted, then the estimates advanced over `dt` with theta_hat'
    /// held (the rule of the sampled adaptive controller: tau is held between samples, so
    /// theta_hat moves by Gamma tau dt, exactly the flow of the held update law), except
    /// after a clamped command, where they are held ([`SampledController::advance_estimates`]).
    #[allow(clippy::type_complexity)]
    fn read(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
        u: L::Float,
        (dt, reading): (L::Float, Reading),
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        if self.theta_hat.is_empty() {
            return self.read_known(At::new(t, x, u), reading);
        }
        let mut rates = self.theta_hat;
        let at = At::new(t, x, u).estimated(self.theta_hat.as_slice(), rates.as_mut_slice());
        let (requested, signals) = Self::read_law(&self.law, at, reading)?;
        let out = self.output(u, requested, signals)?;
        self.advance_estimates(rates.as_slice(), dt, out.clamped);
        Ok(out)
    }

    /// [`SampledController::read`] of a known plant's law, which has no estimates to carry:
    /// the sweep's hot path, kept free of the estimates' copies and updates.
    #[allow(clippy::type_complexity)]
    fn read_known(
        &mut self,
        at: At<'_, N, L::Float>,
        reading: Reading,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        let u = at.u;
        let (requested, signals) = Self::read_law(&self.law, at, reading)?;
        self.output(u, requested, signals)
    }

    /// The law at `at`, checked, as `reading` asks: u_c and the signals (every one, or a
    /// summary's).
    #[allow(clippy::type_complexity)]
    fn read_law(
        law: &L,
        at: At<'_, N, L::Float>,
        reading: Reading,
    ) -> Result<(L::Float, ControllerOutput<N, L::Float>), ErrorOf<L, N>> {
        Ok(match reading {
            Reading::Signals => {
                let signals = law.checked_output(at)?;
                (signals.backstepping.u_c, signals)
            }
            Reading::Summary => {
                let summary = law.checked_command_summary(at)?;
                (summary.u_c, ControllerOutput::summary_only(summary))
            }
        })
    }

    /// theta_hat += dt theta_hat', in the law's float type, unless the sample's command was
    /// clamped. The update law's Lyapunov argument assumes the plant gets the u_c it was
    /// computed with; a clamped sample applies another, and integrating theta_hat' through
    /// a stretch of them winds the estimates up (the paper's plant with bounds diverges so
    /// at Gamma = 0.1 from its C1 start). Holding them there is the conditional-integration
    /// anti-windup of adaptive control.
    fn advance_estimates(&mut self, rates: &[L::Float], dt: L::Float, clamped: bool) {
        if clamped {
            return;
        }
        for (theta, &rate) in self.theta_hat.as_mut_slice().iter_mut().zip(rates) {
            *theta += dt * rate;
        }
        if let Some(adaptation) = self.law.adaptation() {
            adaptation.project(self.theta_hat.as_mut_slice());
        }
    }

    /// 0 < dt <= Ts.
    fn check_interval(&self, dt: L::Float) -> Result<(), ErrorOf<L, N>> {
        if dt > L::Float::ZERO && dt <= self.period {
            Ok(())
        } else {
            Err(ControlError::InvalidParameter {
                name: "interval",
                value: dt,
                requirement: "0 < interval <= Ts",
            })
        }
    }

    /// A sample of the filter semantics over an interval of `dt` (0 < dt <= Ts): the sample
    /// `command` takes, then the controller's actuator advanced over dt with its u_c held.
    #[allow(clippy::type_complexity)]
    fn held_for(
        &mut self,
        dt: L::Float,
        command: impl FnOnce(&mut Self) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>>,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        self.check_interval(dt)?;
        let out = command(self)?;
        self.u = self.law.actuator().step(self.u, out.u_c, dt)?;
        Ok(out)
    }

    /// A sample's output: the requested u_c clamped and counted, with the law's signals.
    fn output(
        &mut self,
        u: L::Float,
        requested: L::Float,
        signals: ControllerOutput<N, L::Float>,
    ) -> Result<SampleOutput<N, L::Float>, ErrorOf<L, N>> {
        let CommandSample {
            u,
            u_c,
            u_c_requested,
            clamped,
        } = self.clamped(u, requested)?;
        Ok(SampleOutput {
            u,
            u_c,
            u_c_requested,
            clamped,
            signals,
        })
    }

    /// [`SampledController::step`] through the law's command-only entry point
    /// ([`Controller::checked_command_summary`]): the same u_c, bit for bit, without computing
    /// the law's other signals. This is the deployed loop's sample.
    pub fn step_command(
        &mut self,
        t: L::Float,
        x: &SVector<L::Float, N>,
    ) -> Result<CommandSample<L::Float>, ErrorOf<L, N>> {
        let mut rates = self.theta_hat;
        let at = At::new(t, x, self.u).estimated(self.theta_hat.as_slice(), rates.as_mut_slice());
        let requested = self.law.checked_command_summary(at)?.u_c;
        let sample = self.clamped(self.u, requested)?;
        self.u = self.law.actuator().step(self.u, sample.u_c, self.period)?;
        self.advance_estimates(rates.as_slice(), self.period, sample.clamped);
        Ok(sample)
    }

    /// The requested command clamped to |u_c| <= xi, and counted.
    fn clamped(
        &mut self,
        u: L::Float,
        requested: L::Float,
    ) -> Result<CommandSample<L::Float>, ErrorOf<L, N>> {
        if !requested.is_finite() {
            return Err(ControlError::NonFiniteCommand { u_c: requested });
        }
        let u_c = requested.clamp(-self.xi, self.xi);
        let clamped = u_c != requested;
        self.stats.samples += 1;
        self.stats.clamped += u64::from(clamped);
        self.stats.largest_requested = self.stats.largest_requested.max(requested.abs());
        Ok(CommandSample {
            u,
            u_c,
            u_c_requested: requested,
            clamped,
        })
    }
}

/// What a sample reads of the law: every signal (a traced run), or u_c with y_d and the
/// bounds (a run that keeps only its summary).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reading {
    Signals,
    Summary,
}

/// The estimates a controller starts from: its adaptation's, or none.
fn initial_estimates<L: Controller<N>, const N: usize>(law: &L) -> Estimates<L::Float> {
    law.adaptation()
        .map_or_else(Estimates::none, |a| Estimates::from_slice(a.initial()))
}
