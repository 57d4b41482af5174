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

/// Every gain k_1..k_{n+1} finite and > 0: with a gain <= 0 the predicted V' can be positive.
pub fn gains(gains: &[f64]) -> Result<(), ControlError> {
    match gains
        .iter()
        .enumerate()
        .find(|(_, k)| !(k.is_finite() && **k > 0.0))
    {
        Some((index, &value)) => Err(ControlError::InvalidGain { index, value }),
        None => Ok(()),
    }
}

/// delta > 0, the barrier design's margin in kbar.
pub fn delta(delta: f64) -> Result<(), ControlError> {
    if delta.is_finite() && delta > 0.0 {
        Ok(())
    } else {
        Err(ControlError::InvalidParameter {
            name: "delta",
            value: delta,
            requirement: "delta > 0",
        })
    }
}

/// u strictly inside (u_min, u_max), where h(u) > 0 and the command is finite.
pub fn input(actuator: &Actuator, u: f64) -> Result<(), ControlError> {
    let p = actuator.params();
    if !u.is_finite() {
        return Err(ControlError::ActuatorOutOfBounds {
            u,
            u_min: p.u_min,
            u_max: p.u_max,
        });
    }
    let h = actuator.h(u);
    if h > 0.0 {
        Ok(())
    } else {
        Err(ControlError::SaturationReached { u, h })
    }
}

/// Every component of the state finite.
pub fn state(x: &[f64]) -> Result<(), ControlError> {
    match x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ControlError::NonFiniteState { index, value }),
        None => Ok(()),
    }
}

/// Every g_i(x) finite and non-zero: the law divides by each, and a zero g_i means x_{i+1}
/// (or u) cannot drive x_i at this state.
pub fn input_gains(g: &[f64]) -> Result<(), ControlError> {
    match g
        .iter()
        .enumerate()
        .find(|(_, g)| !(g.is_finite() && **g != 0.0))
    {
        Some((index, &value)) => Err(ControlError::SingularInputGain { index, value }),
        None => Ok(()),
    }
}

/// y_lo < y_d < y_hi at t: the barrier design needs the reference inside its bounds.
pub fn reference_inside(t: f64, y_lo: f64, y_d: f64, y_hi: f64) -> Result<(), ControlError> {
    if y_lo < y_d && y_d < y_hi {
        Ok(())
    } else {
        Err(ControlError::InfeasibleReference { t, y_lo, y_d, y_hi })
    }
}

/// y_lo < y < y_hi at t: the barrier function W is defined only inside the bounds.
pub fn output_inside(t: f64, y_lo: f64, y: f64, y_hi: f64) -> Result<(), ControlError> {
    if y_lo < y && y < y_hi {
        Ok(())
    } else {
        Err(ControlError::OutputOutOfBounds { t, y_lo, y, y_hi })
    }
}

/// Every value of a signal finite; `index` counts from 0 within a vector signal.
pub fn finite(signal: &'static str, values: &[f64]) -> Result<(), ControlError> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ControlError::NonFiniteSignal {
            signal,
            index: (values.len() > 1).then_some(index),
            value,
        }),
        None => Ok(()),
    }
}
