//! The law's domain, checked in one place: the controllers, the simulations, the interpreter
//! and `backstep eval` all refuse the same points with the same typed errors.
//!
//! A point is in the domain when the gains are positive, the actuator constants valid
//! ([`Actuator::new`]), u strictly inside (u_min, u_max) so that h(u) > 0, every g_i(x)
//! finite and non-zero (the law divides by each), and, for the barrier law, delta > 0 and
//! y_lo < y_d < y_hi and y_lo < y < y_hi. Inside the domain every signal should be finite;
//! [`finite`] checks that it is, so a law never answers with NaN.

use crate::actuator::Actuator;
use crate::error::ControlError;
use crate::law::Interval;
use crate::real::Real;

/// Every gain k_1..k_{n+1} finite and > 0: with a gain <= 0 the predicted V' can be positive.
pub fn gains<T: Real>(gains: &[T]) -> Result<(), ControlError<T>> {
    match gains
        .iter()
        .enumerate()
        .find(|(_, k)| !(k.is_finite() && **k > T::ZERO))
    {
        Some((index, &value)) => Err(ControlError::InvalidGain { index, value }),
        None => Ok(()),
    }
}

/// Every adaptation gain gamma_1..gamma_p finite and >= 0 (Gamma = 0 holds theta_hat: the
/// law with known parameters at theta_hat).
pub fn adaptation_gains<T: Real>(gains: &[T]) -> Result<(), ControlError<T>> {
    match gains
        .iter()
        .enumerate()
        .find(|(_, gamma)| !(gamma.is_finite() && **gamma >= T::ZERO))
    {
        Some((index, &value)) => Err(ControlError::InvalidAdaptationGain { index, value }),
        None => Ok(()),
    }
}

/// Every estimate theta_hat_1..theta_hat_p finite.
pub fn estimates<T: Real>(theta_hat: &[T]) -> Result<(), ControlError<T>> {
    match theta_hat.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ControlError::NonFiniteEstimate { index, value }),
        None => Ok(()),
    }
}

/// delta > 0, the barrier design's margin in kbar.
pub fn delta<T: Real>(delta: T) -> Result<(), ControlError<T>> {
    if delta.is_finite() && delta > T::ZERO {
        Ok(())
    } else {
        Err(ControlError::InvalidParameter {
            name: "delta",
            value: delta,
            requirement: "delta > 0",
        })
    }
}

/// u strictly inside (u_min, u_max), compared exactly, where h(u) > 0. The generated C's
/// check is the same comparison (`U_OUTSIDE_BOUNDS`), so the two refuse the same points;
/// neither rounds h(u) to decide. Where u is inside but so close to a bound that the law's
/// arithmetic overflows, both compute the same law, and both refuse its non-finite command.
pub fn input<T: Real>(actuator: &Actuator<T>, u: T) -> Result<(), ControlError<T>> {
    let p = actuator.params();
    if !u.is_finite() {
        return Err(ControlError::ActuatorOutOfBounds {
            u,
            u_min: p.u_min,
            u_max: p.u_max,
        });
    }
    if p.u_min < u && u < p.u_max {
        Ok(())
    } else {
        Err(ControlError::SaturationReached {
            u,
            h: actuator.h(u),
        })
    }
}

/// Every component of the state finite.
pub fn state<T: Real>(x: &[T]) -> Result<(), ControlError<T>> {
    match x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ControlError::NonFiniteState { index, value }),
        None => Ok(()),
    }
}

/// Every g_i(x) finite and non-zero: the law divides by each, and a zero g_i means x_{i+1}
/// (or u) cannot drive x_i at this state.
pub fn input_gains<T: Real>(g: &[T]) -> Result<(), ControlError<T>> {
    match g
        .iter()
        .enumerate()
        .find(|(_, g)| !(g.is_finite() && **g != T::ZERO))
    {
        Some((index, &value)) => Err(ControlError::SingularInputGain { index, value }),
        None => Ok(()),
    }
}

/// y_lo < y_d < y_hi at t: the barrier design needs the reference inside its bounds.
pub fn reference_inside<T: Real>(t: T, y_d: T, bounds: Interval<T>) -> Result<(), ControlError<T>> {
    if bounds.contains_strictly(y_d) {
        Ok(())
    } else {
        let Interval { lo: y_lo, hi: y_hi } = bounds;
        Err(ControlError::InfeasibleReference { t, y_lo, y_d, y_hi })
    }
}

/// y_lo < y < y_hi at t: the barrier function W is defined only inside the bounds.
pub fn output_inside<T: Real>(t: T, y: T, bounds: Interval<T>) -> Result<(), ControlError<T>> {
    if bounds.contains_strictly(y) {
        Ok(())
    } else {
        let Interval { lo: y_lo, hi: y_hi } = bounds;
        Err(ControlError::OutputOutOfBounds { t, y_lo, y, y_hi })
    }
}

/// Every value of a signal finite; `index` counts from 0 within a vector signal.
pub fn finite<T: Real>(signal: &'static str, values: &[T]) -> Result<(), ControlError<T>> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ControlError::NonFiniteSignal {
            signal,
            index: (values.len() > 1).then_some(index),
            value,
        }),
        None => Ok(()),
    }
}
