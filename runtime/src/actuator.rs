//! The smooth asymmetric saturation model of the actuator and its bound-preserving step.
//!
//! u' = p1 h(u) u_c - p1 p2 u, with h(u) = 1 - (u/u_max)^gamma for u > 0 and
//! 1 - (u/u_min)^gamma for u <= 0. The actuator is a state of the controller.

use crate::error::ControlError;
use crate::law::{ActuatorParams, Interval, Plant};
use crate::real::Real;

/// A validated actuator model: u_min < 0 < u_max, p1 > 0, p2 > 0, gamma > 0, all finite.
///
/// Only [`Actuator::new`] builds one, so every method may rely on those ranges. `T` is the
/// float type it computes in: a controller's actuator is in its law's type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuator<T = f64> {
    params: ActuatorParams<T>,
    gamma: T,
}

impl<T: Real> Actuator<T> {
    /// Checks the constants; the error names the first one out of range.
    pub fn new(params: ActuatorParams<T>, gamma: T) -> Result<Actuator<T>, ControlError<T>> {
        let zero = T::ZERO;
        let checks = [
            ("u_min", params.u_min, params.u_min < zero, "u_min < 0"),
            ("u_max", params.u_max, params.u_max > zero, "u_max > 0"),
            ("p1", params.p1, params.p1 > zero, "p1 > 0"),
            ("p2", params.p2, params.p2 > zero, "p2 > 0"),
            ("gamma", gamma, gamma > zero, "gamma > 0"),
        ];
        for (name, value, ok, requirement) in checks {
            if !(value.is_finite() && ok) {
                return Err(ControlError::InvalidParameter {
                    name,
                    value,
                    requirement,
                });
            }
        }
        Ok(Actuator { params, gamma })
    }

    /// The actuator of a plant: gamma is the plant's own ([`Plant::gamma`], the exponent
    /// baked into its generated h(u)), so the model the runtime steps and the one the law
    /// cancels cannot disagree. The controllers build theirs this way.
    pub fn for_plant<P: Plant<N, T>, const N: usize>(
        plant: &P,
        params: ActuatorParams<T>,
    ) -> Result<Actuator<T>, ControlError<T>> {
        Actuator::new(params, T::from_f64(plant.gamma()))
    }

    /// The same model in `f64`: the constants widened exactly.
    pub fn widen(&self) -> Actuator {
        Actuator {
            params: self.params.to(),
            gamma: self.gamma.to_f64(),
        }
    }

    pub fn params(&self) -> &ActuatorParams<T> {
        &self.params
    }

    pub fn gamma(&self) -> T {
        self.gamma
    }

    /// h(u): 1 at u = 0, 0 at either bound, negative outside them.
    pub fn h(&self, u: T) -> T {
        let bound = if u > T::ZERO {
            self.params.u_max
        } else {
            self.params.u_min
        };
        T::ONE - power(u / bound, self.gamma)
    }

    /// u' for a command u_c.
    pub fn rate(&self, u: T, u_c: T) -> T {
        let p = &self.params;
        p.p1 * self.h(u) * u_c - p.p1 * p.p2 * u
    }

    /// Theorem 1: for |u_c| <= xi, u stays in [u~_min, u~_max], where
    /// u~_b = b (xi / (xi + p2 |b|))^(1/gamma). The interval lies inside (u_min, u_max).
    ///
    /// The paper prints `xi + p2 u_min` for the lower bound; that sign typo would put the
    /// bound outside the interval, and the math note corrects it to `p2 |u_min|`.
    pub fn theorem1_interval(&self, xi: T) -> Interval<T> {
        let p = &self.params;
        let bound = |b: T| b * (xi / (xi + p.p2 * b.abs())).powf(T::ONE / self.gamma);
        Interval {
            lo: bound(p.u_min),
            hi: bound(p.u_max),
        }
    }

    /// Advances u over `dt` with the command held at `u_c`, by backward Euler:
    /// the root v of F(v) = v - u - dt (p1 h(v) u_c - p1 p2 v).
    ///
    /// Why it keeps the bounds: with xi = |u_c| and [lo, hi] = [min(u, u~_min(xi)),
    /// max(u, u~_max(xi))], the continuous rate is negative at hi and positive at lo
    /// (Theorem 1's interval is invariant), so F(lo) < 0 < F(hi) and a root lies in
    /// [lo, hi], which is inside (u_min, u_max). Bisection keeps that bracket. F need not be
    /// monotone on the whole of (u_min, u_max), which is why the bracket, not the whole
    /// interval, is searched: the root found is the one inside Theorem 1's interval.
    ///
    /// Backward Euler is first order in dt and stable for any p1 |u_c| dt.
    /// When u starts in [u~_min(xi), u~_max(xi)] it stays there. In `f32` the interval's
    /// ends are rounded too; the bracket is still closed under the residual's sign, and the
    /// result is rounded toward the interior when it lands on a bound.
    pub fn step(&self, u: T, u_c: T, dt: T) -> Result<T, ControlError<T>> {
        let p = &self.params;
        if !u_c.is_finite() {
            return Err(ControlError::NonFiniteCommand { u_c });
        }
        if !(dt.is_finite() && dt > T::ZERO) {
            return Err(ControlError::InvalidParameter {
                name: "dt",
                value: dt,
                requirement: "dt > 0",
            });
        }
        if !(u > p.u_min && u < p.u_max) {
            return Err(ControlError::ActuatorOutOfBounds {
                u,
                u_min: p.u_min,
                u_max: p.u_max,
            });
        }
        let Interval {
            lo: inner_lo,
            hi: inner_hi,
        } = self.theorem1_interval(u_c.abs());
        let residual = |v: T| v - u - dt * self.rate(v, u_c);
        let (mut lo, mut hi) = (u.min(inner_lo), u.max(inner_hi));
        // At the bracket's ends the residual has the signs the proof gives; an end where it
        // is zero is the root.
        if residual(lo) >= T::ZERO {
            return Ok(self.inside(lo));
        }
        if residual(hi) <= T::ZERO {
            return Ok(self.inside(hi));
        }
        // Bisection to the last bit: at most ~1100 halvings of an f64 interval (~280 of an
        // f32 one), and in practice about 60 (about 30), since each halving gains one bit.
        for _ in 0..2200 {
            let mid = lo + T::HALF * (hi - lo);
            if mid <= lo || mid >= hi {
                break;
            }
            if residual(mid) < T::ZERO {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(self.inside(lo + T::HALF * (hi - lo)))
    }

    /// The exact root is strictly inside (u_min, u_max); if it lies within half an ulp of a
    /// bound, the float nearest to it may be the bound itself. Rounding toward the interior
    /// keeps h(u) > 0 and u_c finite, which the math note asks us to guard.
    fn inside(&self, v: T) -> T {
        let p = &self.params;
        if v >= p.u_max {
            p.u_max.toward_zero()
        } else if v <= p.u_min {
            p.u_min.toward_zero()
        } else {
            v
        }
    }
}

/// The actuator's exact flow over a sample interval with the command held, for gamma = 2:
/// u(s) for s >= 0 after the sample, in closed form.
///
/// Why: with u_c held the actuator is a scalar autonomous ODE, independent of the plant, and
/// for gamma = 2 on each side of u = 0 it is a Riccati equation with constant coefficients,
/// u' = a u^2 + b u + c with a = -p1 u_c / beta^2, b = -p1 p2, c = p1 u_c (beta = u_max
/// above 0, u_min below). Its discriminant b^2 - 4ac = (p1 p2)^2 + 4 (p1 u_c / beta)^2 is
/// positive, so it has a stable equilibrium r = 2c / (sqrt(D) - b) (no cancellation) and
/// w = u - r solves the Bernoulli equation w' = lambda w + a w^2, lambda = -sqrt(D):
/// w(s) = w0 e^(lambda s) / (1 - (a w0 / lambda) (e^(lambda s) - 1)). u moves monotonically
/// toward r and crosses 0 at most once, where the side's bound changes and a second
/// segment, from u = 0, takes over (h is continuous there). The stiffness that makes an
/// explicit integrator crawl, |lambda| up to 1e5 per second, costs nothing here: the plant is
/// integrated against this u(t) alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldCommand {
    first: FlowSegment,
    /// When u reaches 0 and the second segment starts (infinite when it does not).
    crossing: f64,
    /// The segment from u = 0 on the other side; the first again when there is no crossing
    /// (never read then).
    second: FlowSegment,
    /// Theorem 1's interval for the command bound: the flow stays in it, and rounding is
    /// clamped back to it.
    interval: Interval,
}

/// One side's closed-form flow: u(s) = r + w0 (1 + m) / (1 - (a w0 / lambda) m), m = e^(lambda s) - 1,
/// evaluated as u0 + w0 (1 + a w0 / lambda) m / (1 - (a w0 / lambda) m), the same function
/// (u0 = r + w0) without the cancellation near s = 0, and exactly u0 at s = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FlowSegment {
    equilibrium: f64,
    u0: f64,
    w0: f64,
    a: f64,
    lambda: f64,
    /// a w0 / lambda and w0 (1 + a w0 / lambda), computed once: the flow is evaluated at
    /// every stage of every step.
    scale: f64,
    gain: f64,
}

impl FlowSegment {
    fn new(params: &ActuatorParams, bound: f64, u_c: f64, u0: f64) -> FlowSegment {
        let (p1, p2) = (params.p1, params.p2);
        let a = -p1 * u_c / (bound * bound);
        let (b, c) = (-p1 * p2, p1 * u_c);
        // root >= |b| > 0 (4ac <= 0), so root - b > 0. One division serves 1/(root - b) and
        // 1/root: the segment is built every sample, on the path from u_c to the plant.
        let root = (b * b - 4.0 * a * c).sqrt();
        let reciprocal = 1.0 / (root * (root - b));
        let equilibrium = 2.0 * c * root * reciprocal;
        let (w0, lambda) = (u0 - equilibrium, -root);
        // a w0 / lambda = -a w0 / root.
        let scale = -a * w0 * (root - b) * reciprocal;
        FlowSegment {
            equilibrium,
            u0,
            w0,
            a,
            lambda,
            scale,
            gain: w0 * (1.0 + scale),
        }
    }

    fn at(&self, s: f64) -> f64 {
        self.at_exponential(libm::expm1(self.lambda * s))
    }

    /// u where e^(lambda s) - 1 = m.
    fn at_exponential(&self, m: f64) -> f64 {
        self.u0 + self.gain * m / (1.0 - self.scale * m)
    }

    /// When u reaches 0, if it does: u(s) = 0 where e^(lambda s) - 1 = -u0 / (w0 (1 - a r / lambda)).
    fn zero_crossing(&self) -> f64 {
        let u0 = self.u0;
        let crosses = (u0 > 0.0 && self.equilibrium < 0.0) || (u0 < 0.0 && self.equilibrium > 0.0);
        if !crosses {
            return f64::INFINITY;
        }
        let m = -u0 / (self.w0 * (1.0 - self.a * self.equilibrium / self.lambda));
        if m > -1.0 && m < 0.0 {
            libm::log1p(m) / self.lambda
        } else {
            // Rounding put the crossing at the interval's start.
            0.0
        }
    }
}

impl HeldCommand {
    /// The flow from u0 with u_c held, for an actuator with gamma = 2; `None` for another
    /// gamma, which has no closed form. `interval` is Theorem 1's interval for a bound xi >=
    /// |u_c| (`Actuator::theorem1_interval`), which a run computes once: the flow stays in it.
    pub fn new(actuator: &Actuator, interval: Interval, u0: f64, u_c: f64) -> Option<HeldCommand> {
        if !HeldCommand::applies_to(actuator) {
            return None;
        }
        let p = actuator.params();
        // The side u is on, and at u = 0 the side it moves into.
        let above = u0 > 0.0 || (u0 == 0.0 && u_c > 0.0);
        let (this, other) = if above {
            (p.u_max, p.u_min)
        } else {
            (p.u_min, p.u_max)
        };
        let first = FlowSegment::new(p, this, u_c, u0);
        let crossing = first.zero_crossing();
        // Most flows stay on their side: the other side's segment only when u reaches 0.
        let second = if crossing.is_finite() {
            FlowSegment::new(p, other, u_c, 0.0)
        } else {
            first
        };
        Some(HeldCommand {
            first,
            crossing,
            second,
            interval,
        })
    }

    /// Whether the actuator's flow has this closed form: gamma = 2.
    pub fn applies_to(actuator: &Actuator) -> bool {
        actuator.gamma() == 2.0
    }

    /// u at the sample, `at(0.0)`: the flow's start, without its exponential.
    pub fn start(&self) -> f64 {
        let u = if 0.0 < self.crossing {
            self.first.u0
        } else {
            self.second.u0
        };
        u.clamp(self.interval.lo, self.interval.hi)
    }

    /// u at the times of one Dormand–Prince step of size h from the sample (the
    /// simulation's, `std` only: [`crate::integrate::NODES`], 0, h/5, 3h/10, 4h/5, 8h/9, h,
    /// h), within a few ulps of
    /// [`HeldCommand::at`] there, from two exponentials instead of five: with m(s) =
    /// e^(lambda s) - 1, m(a + b) = m(a) + m(b) + m(a) m(b) builds h/5, 3h/10, 4h/5 and h
    /// from m(h/10), and 8h/9 has its own. The sampled loop needs these every sample.
    /// The first entry is [`HeldCommand::start`], and the last two are equal.
    #[cfg(feature = "std")]
    pub fn at_dormand_prince_stages(&self, h: f64) -> [f64; 7] {
        let on_one_side = h < self.crossing;
        if !on_one_side {
            // The flow changes side within the step: each time on its own segment.
            return crate::integrate::NODES.map(|c| self.at(c * h));
        }
        let segment = &self.first;
        let compose = |a: f64, b: f64| a + b + a * b;
        let tenth = libm::expm1(segment.lambda * (h / 10.0));
        let fifth = compose(tenth, tenth);
        let three_tenths = compose(fifth, tenth);
        let two_fifths = compose(fifth, fifth);
        let four_fifths = compose(two_fifths, two_fifths);
        let whole = compose(four_fifths, fifth);
        let eight_ninths = libm::expm1(segment.lambda * (h * (8.0 / 9.0)));
        let at = |m: f64| {
            segment
                .at_exponential(m)
                .clamp(self.interval.lo, self.interval.hi)
        };
        [
            self.start(),
            at(fifth),
            at(three_tenths),
            at(four_fifths),
            at(eight_ninths),
            at(whole),
            at(whole),
        ]
    }

    /// u at `s` seconds after the sample.
    pub fn at(&self, s: f64) -> f64 {
        let u = if s < self.crossing {
            self.first.at(s)
        } else {
            self.second.at(s - self.crossing)
        };
        u.clamp(self.interval.lo, self.interval.hi)
    }
}

/// The coordinate in which the physical actuator is integrated between samples, so that no
/// integrator stage can leave Theorem 1's interval I = [u~_min(xi), u~_max(xi)].
///
/// Why a change of coordinates, and not a bound-preserving step: with u_c held, the actuator
/// is stiff (|du'/du| reaches p1 |u_c| |h'(u)|, 2.7e5 /s for the paper at xi = 1000), and an
/// explicit stage of the plant's integrator can overshoot a bound even when the exact flow
/// cannot. Integrating w with u = c + r tanh(w) instead, where c and r are I's centre and
/// half-width, maps every finite w, and so every stage, strictly inside I (inside its
/// closure once tanh rounds to ±1 far out, which is still strictly inside (u_min, u_max));
/// the plant and the actuator then share one adaptive, error-controlled integration, and
/// the error control sees the stiffness and shortens the step where it must.
/// w' = u' / (du/dw) = (p1 h(u) u_c - p1 p2 u) / (r sech^2(w)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundedInput {
    center: f64,
    radius: f64,
    /// The interval's ends as Theorem 1 gives them: `center ± radius` can round an ulp past
    /// them, so the inputs are clamped to these.
    lo: f64,
    hi: f64,
}

impl BoundedInput {
    /// The coordinate for commands |u_c| <= xi.
    pub fn new(actuator: &Actuator, xi: f64) -> BoundedInput {
        let Interval { lo, hi } = actuator.theorem1_interval(xi);
        BoundedInput {
            center: 0.5 * (lo + hi),
            radius: 0.5 * (hi - lo),
            lo,
            hi,
        }
    }

    /// The interval this coordinate maps onto: Theorem 1's, exactly.
    pub fn interval(&self) -> Interval {
        Interval {
            lo: self.lo,
            hi: self.hi,
        }
    }

    /// u for a coordinate w: always within the interval, for every finite w.
    pub fn input(&self, w: f64) -> f64 {
        self.input_at(w, libm::expm1(-2.0 * w.abs()))
    }

    /// u from w and m = e^(-2|w|) - 1: tanh w = sign(w) (-m / (2 + m)), within [-1, 1], so
    /// only rounding of the sum can stray, by an ulp, and the clamp takes it back.
    fn input_at(&self, w: f64, m: f64) -> f64 {
        let tanh = (-m / (2.0 + m)).copysign(w);
        (self.center + self.radius * tanh).clamp(self.lo, self.hi)
    }

    /// The coordinate of an input strictly inside the interval.
    pub fn coordinate(&self, u: f64) -> Result<f64, ControlError> {
        let Interval { lo, hi } = self.interval();
        if !(u > lo && u < hi) {
            return Err(ControlError::ActuatorOutOfBounds {
                u,
                u_min: lo,
                u_max: hi,
            });
        }
        Ok(libm::atanh((u - self.center) / self.radius))
    }

    /// w' for the command u_c held: u' divided by du/dw = r sech^2(w), with sech^2 written
    /// as 4 e^(-2|w|) / (1 + e^(-2|w|))^2 so that it neither overflows nor cancels.
    pub fn rate(&self, actuator: &Actuator, w: f64, u_c: f64) -> f64 {
        self.input_and_rate(actuator, w, u_c).1
    }

    /// u and w' together, from one exponential: with m = e^(-2|w|) - 1 (expm1, exact near
    /// w = 0), tanh|w| = -m / (2 + m) and sech^2 w = 4 (1 + m) / (2 + m)^2. A stage of the
    /// sampled loop needs both, and this is its costliest arithmetic.
    pub fn input_and_rate(&self, actuator: &Actuator, w: f64, u_c: f64) -> (f64, f64) {
        let m = libm::expm1(-2.0 * w.abs());
        let u = self.input_at(w, m);
        let sech_squared = 4.0 * (1.0 + m) / ((2.0 + m) * (2.0 + m));
        (u, actuator.rate(u, u_c) / (self.radius * sech_squared))
    }
}

/// x^gamma for the h(u) of every evaluation: by multiplications for gamma = 2 (the default,
/// and exactly x * x, as pow's result is), by pow otherwise.
fn power<T: Real>(x: T, gamma: T) -> T {
    if gamma == T::TWO {
        x * x
    } else {
        x.powf(gamma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Actuator {
        Actuator::new(
            ActuatorParams {
                u_min: -0.5,
                u_max: 0.75,
                p1: 100.0,
                p2: 0.1,
            },
            2.0,
        )
        .expect("valid")
    }

    #[test]
    fn h_is_one_at_zero_and_zero_at_the_bounds() {
        let a = paper();
        assert_eq!(a.h(0.0), 1.0);
        assert!(a.h(0.75).abs() < 1e-15);
        assert!(a.h(-0.5).abs() < 1e-15);
        assert!(a.h(0.8) < 0.0 && a.h(-0.6) < 0.0);
    }

    #[test]
    fn theorem1_interval_is_inside_the_bounds_and_invariant() {
        let a = paper();
        for xi in [0.1, 1.0, 10.0, 1000.0] {
            let Interval { lo, hi } = a.theorem1_interval(xi);
            assert!(
                -0.5 < lo && lo < 0.0 && 0.0 < hi && hi < 0.75,
                "xi {xi}: [{lo}, {hi}]"
            );
            // Invariance: at the upper end the rate is negative for every |u_c| <= xi, and
            // positive at the lower end.
            for u_c in [-xi, -0.5 * xi, 0.0, 0.5 * xi, xi] {
                assert!(
                    a.rate(hi, u_c) <= 0.0,
                    "xi {xi}, u_c {u_c}: rate at hi {}",
                    a.rate(hi, u_c)
                );
                assert!(
                    a.rate(lo, u_c) >= 0.0,
                    "xi {xi}, u_c {u_c}: rate at lo {}",
                    a.rate(lo, u_c)
                );
            }
        }
    }

    #[test]
    fn the_corrected_lower_bound_differs_from_the_printed_one() {
        // The printed formula, with xi + p2 u_min, would put the bound below u_min.
        let a = paper();
        let xi = 1.0;
        let printed = -0.5 * libm::pow(xi / (xi + 0.1 * -0.5), 0.5);
        assert!(printed < -0.5, "the typo leaves the interval: {printed}");
        assert!(a.theorem1_interval(xi).lo > -0.5);
    }

    #[test]
    fn invalid_constants_are_named() {
        let bad = ActuatorParams {
            u_min: 0.5,
            u_max: 0.75,
            p1: 100.0,
            p2: 0.1,
        };
        match Actuator::new(bad, 2.0) {
            Err(ControlError::InvalidParameter { name, .. }) => assert_eq!(name, "u_min"),
            other => panic!("expected u_min to be rejected, got {other:?}"),
        }
    }

    /// The closed-form flow against a fine RK4 integration of u' itself, for commands of
    /// both signs and sizes, from either side of 0 (so through the crossing), at times from
    /// inside the fast transient to past it.
    #[test]
    fn the_held_command_flow_is_the_actuator_ode_solution() {
        let a = paper();
        let xi = 1000.0;
        let interval = a.theorem1_interval(xi);
        for u0 in [-0.49, -0.2, -1e-3, 0.0, 1e-3, 0.3, 0.7] {
            for u_c in [-1000.0, -37.0, -0.5, 0.0, 0.5, 37.0, 1000.0] {
                let u0 = u0_inside(u0, interval);
                let flow = HeldCommand::new(&a, interval, u0, u_c).expect("gamma = 2");
                let steps = 200_000;
                let h = 1e-3 / f64::from(steps);
                let mut u = u0;
                for k in 1..=steps {
                    let k1 = a.rate(u, u_c);
                    let k2 = a.rate(u + 0.5 * h * k1, u_c);
                    let k3 = a.rate(u + 0.5 * h * k2, u_c);
                    let k4 = a.rate(u + h * k3, u_c);
                    u += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                    if k % 20_000 == 0 || k == 10 || k == 100 {
                        let s = f64::from(k) * h;
                        let exact = flow.at(s);
                        assert!(
                            (exact - u).abs() < 1e-12,
                            "u0 {u0}, u_c {u_c}, s {s}: closed form {exact}, RK4 {u}"
                        );
                    }
                }
            }
        }
    }

    /// The flow at a step's stages, from two exponentials, against the flow evaluated at
    /// each stage's time: within a few ulps of u (the composition rounds once a stage),
    /// exactly the start at the first, the end twice at the last, through the crossing too.
    #[test]
    #[cfg(feature = "std")]
    fn the_flow_at_a_steps_stages_is_the_flow_at_each_stage() {
        let a = paper();
        let interval = a.theorem1_interval(1000.0);
        let mut crossings = 0;
        for u0 in [-0.49, -0.2, -1e-3, 0.0, 1e-3, 0.3, 0.7] {
            for u_c in [-1000.0, -37.0, -0.5, 0.0, 0.5, 37.0, 1000.0] {
                for h in [1e-6, 1e-4, 1e-3, 1e-2] {
                    let u0 = u0_inside(u0, interval);
                    let flow = HeldCommand::new(&a, interval, u0, u_c).expect("gamma = 2");
                    crossings += usize::from(flow.crossing <= h);
                    let stages = flow.at_dormand_prince_stages(h);
                    assert_eq!(stages[0].to_bits(), flow.start().to_bits());
                    assert_eq!(flow.start().to_bits(), flow.at(0.0).to_bits());
                    assert_eq!(stages[5].to_bits(), stages[6].to_bits());
                    for (c, value) in crate::integrate::NODES.iter().zip(stages) {
                        let alone = flow.at(c * h);
                        assert!(
                            (value - alone).abs() <= 1e-15 * alone.abs().max(1e-3),
                            "u0 {u0}, u_c {u_c}, h {h}, node {c}: {value} against {alone}"
                        );
                    }
                }
            }
        }
        assert!(crossings > 0, "some flow crosses 0 within a step");
    }

    fn u0_inside(u0: f64, interval: Interval) -> f64 {
        u0.clamp(interval.lo, interval.hi)
    }

    #[test]
    fn a_huge_command_stops_just_inside_the_bound() {
        let a = paper();
        let u = a.step(0.0, 1e12, 1.0).expect("steps");
        assert!(u < 0.75 && u > 0.74, "{u}");
        assert!(a.h(u) > 0.0);
        let u = a.step(0.0, -1e12, 1.0).expect("steps");
        assert!(u > -0.5 && u < -0.49, "{u}");
    }
}
