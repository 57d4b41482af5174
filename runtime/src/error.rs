//! The runtime's typed errors.

use crate::real::Real;
use core::fmt;

/// Why the controller or the actuator model refused to go on.
///
/// The values are in the float type of the law that refused, so that an `f32` controller
/// reports without computing in `f64`; [`ControlError::widen`] gives the `f64` error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlError<T = f64> {
    /// A constant is out of its range; `requirement` says what it must satisfy.
    InvalidParameter {
        name: &'static str,
        value: T,
        requirement: &'static str,
    },
    /// A gain k_{index+1} is not a finite number greater than 0.
    InvalidGain { index: usize, value: T },
    /// g_{index+1}(x) is zero or not finite: the law divides by it.
    SingularInputGain { index: usize, value: T },
    /// A block plant's G_{level+1}(x) (docs/mimo.md) is singular or nearly so: its
    /// reciprocal condition number (smallest over largest singular value) is below the
    /// threshold, or an entry is not finite (NaN then). The law solves with it.
    SingularInputMatrix {
        level: usize,
        reciprocal_condition: T,
    },
    /// A signal of the law came out NaN or infinite (`index` within a vector signal).
    NonFiniteSignal {
        signal: &'static str,
        index: Option<usize>,
        value: T,
    },
    /// A state component is NaN or infinite.
    NonFiniteState { index: usize, value: T },
    /// The reference (or an output bound) or one of its derivatives is NaN or infinite.
    NonFiniteReference { order: usize, t: T, value: T },
    /// The command is NaN or infinite.
    NonFiniteCommand { u_c: T },
    /// h(u) <= 0: the continuous-time law is singular (u at or beyond a bound).
    SaturationReached { u: T, h: T },
    /// The actuator state is not strictly inside (u_min, u_max).
    ActuatorOutOfBounds { u: T, u_min: T, u_max: T },
    /// The output bounds and the reference do not satisfy y_lo < y_d < y_hi at t.
    InfeasibleReference { t: T, y_lo: T, y_d: T, y_hi: T },
    /// The output is not strictly inside its bounds at t, where the barrier law is undefined.
    OutputOutOfBounds { t: T, y_lo: T, y: T, y_hi: T },
    /// An adaptation gain gamma_{index+1} is not a finite number >= 0.
    InvalidAdaptationGain { index: usize, value: T },
    /// An estimate theta_hat_{index+1} is NaN or infinite.
    NonFiniteEstimate { index: usize, value: T },
}

impl<T: Real> fmt::Display for ControlError<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::InvalidParameter {
                name,
                value,
                requirement,
            } => {
                write!(
                    f,
                    "{name} = {value} is out of range; it must satisfy {requirement}"
                )
            }
            ControlError::InvalidGain { index, value } => write!(
                f,
                "gain k_{} = {value} must be a finite number greater than 0",
                index + 1
            ),
            ControlError::SingularInputGain { index, value } => write!(
                f,
                "g_{}(x) = {value} at this state: the law divides by it, so it is singular here; start from a state where every g_i is non-zero",
                index + 1
            ),
            ControlError::NonFiniteSignal {
                signal,
                index,
                value,
            } => match index {
                Some(i) => write!(
                    f,
                    "the law's {signal}_{} is {value} at this point; it is outside the law's numeric range",
                    i + 1
                ),
                None => write!(
                    f,
                    "the law's {signal} is {value} at this point; it is outside the law's numeric range"
                ),
            },
            ControlError::NonFiniteState { index, value } => {
                write!(
                    f,
                    "state x{} is {value}; the controller needs a finite state",
                    index + 1
                )
            }
            ControlError::NonFiniteReference { order, t, value } => {
                write!(
                    f,
                    "derivative {order} of the reference at t = {t} is {value}; references must be finite"
                )
            }
            ControlError::NonFiniteCommand { u_c } => {
                write!(f, "the command u_c is {u_c}; it must be finite")
            }
            ControlError::SingularInputMatrix { .. } => self.fmt_block(f),
            ControlError::SaturationReached { u, h } => write!(
                f,
                "h(u) = {h} at u = {u}: the continuous-time law is singular at the actuator bounds; use the sampled-data controller, whose clamped command keeps u inside"
            ),
            ControlError::ActuatorOutOfBounds { u, u_min, u_max } => {
                write!(
                    f,
                    "the actuator state u = {u} is not inside ({u_min}, {u_max})"
                )
            }
            ControlError::InfeasibleReference { t, y_lo, y_d, y_hi } => write!(
                f,
                "infeasible at t = {t}: the design needs y_lo < y_d < y_hi, but y_lo = {y_lo}, y_d = {y_d}, y_hi = {y_hi}; move the reference or the bounds"
            ),
            ControlError::OutputOutOfBounds { t, y_lo, y, y_hi } => write!(
                f,
                "at t = {t} the output y = {y} is not inside ({y_lo}, {y_hi}); the barrier law needs y_lo < y < y_hi (at t = 0 too)"
            ),
            ControlError::InvalidAdaptationGain { .. } | ControlError::NonFiniteEstimate { .. } => {
                self.fmt_adaptation(f)
            }
        }
    }
}

impl<T: Real> ControlError<T> {
    /// The block laws' own errors, in words.
    fn fmt_block(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::SingularInputMatrix {
                level,
                reciprocal_condition,
            } => write!(
                f,
                "G_{}(x) is singular at this state (its reciprocal condition number is {reciprocal_condition}): the law solves with it; start from, and keep to, states where every G_i is regular",
                level + 1
            ),
            _ => Ok(()),
        }
    }

    /// The adaptive laws' errors, in words.
    fn fmt_adaptation(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::InvalidAdaptationGain { index, value } => write!(
                f,
                "adaptation gain gamma_{} = {value} must be a finite number >= 0 (0 holds that estimate)",
                index + 1
            ),
            ControlError::NonFiniteEstimate { index, value } => write!(
                f,
                "the estimate theta_hat_{} is {value}; the adaptive law needs finite estimates",
                index + 1
            ),
            _ => Ok(()),
        }
    }
}

impl<T: Real> core::error::Error for ControlError<T> {}

impl<T: Real> ControlError<T> {
    /// The same error with its values in `f64`, exactly.
    pub fn widen(self) -> ControlError {
        use ControlError as E;
        let w = T::to_f64;
        match self {
            E::InvalidParameter {
                name,
                value,
                requirement,
            } => E::InvalidParameter {
                name,
                value: w(value),
                requirement,
            },
            E::InvalidGain { index, value } => E::InvalidGain {
                index,
                value: w(value),
            },
            E::InvalidAdaptationGain { index, value } => E::InvalidAdaptationGain {
                index,
                value: w(value),
            },
            E::NonFiniteEstimate { index, value } => E::NonFiniteEstimate {
                index,
                value: w(value),
            },
            E::SingularInputGain { index, value } => E::SingularInputGain {
                index,
                value: w(value),
            },
            E::SingularInputMatrix {
                level,
                reciprocal_condition,
            } => E::SingularInputMatrix {
                level,
                reciprocal_condition: w(reciprocal_condition),
            },
            E::NonFiniteSignal {
                signal,
                index,
                value,
            } => E::NonFiniteSignal {
                signal,
                index,
                value: w(value),
            },
            E::NonFiniteState { index, value } => E::NonFiniteState {
                index,
                value: w(value),
            },
            E::NonFiniteReference { order, t, value } => E::NonFiniteReference {
                order,
                t: w(t),
                value: w(value),
            },
            E::NonFiniteCommand { u_c } => E::NonFiniteCommand { u_c: w(u_c) },
            E::SaturationReached { u, h } => E::SaturationReached { u: w(u), h: w(h) },
            E::ActuatorOutOfBounds { u, u_min, u_max } => E::ActuatorOutOfBounds {
                u: w(u),
                u_min: w(u_min),
                u_max: w(u_max),
            },
            E::InfeasibleReference { t, y_lo, y_d, y_hi } => E::InfeasibleReference {
                t: w(t),
                y_lo: w(y_lo),
                y_d: w(y_d),
                y_hi: w(y_hi),
            },
            E::OutputOutOfBounds { t, y_lo, y, y_hi } => E::OutputOutOfBounds {
                t: w(t),
                y_lo: w(y_lo),
                y: w(y),
                y_hi: w(y_hi),
            },
        }
    }
}
