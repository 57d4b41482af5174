//! The runtime's typed errors.

use core::fmt;

/// Why the controller or the actuator model refused to go on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlError {
    /// A constant is out of its range; `requirement` says what it must satisfy.
    InvalidParameter {
        name: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// A gain k_{index+1} is not a finite number greater than 0.
    InvalidGain { index: usize, value: f64 },
    /// g_{index+1}(x) is zero or not finite: the law divides by it.
    SingularInputGain { index: usize, value: f64 },
    /// A signal of the law came out NaN or infinite (`index` within a vector signal).
    NonFiniteSignal {
        signal: &'static str,
        index: Option<usize>,
        value: f64,
    },
    /// A state component is NaN or infinite.
    NonFiniteState { index: usize, value: f64 },
    /// The reference (or an output bound) or one of its derivatives is NaN or infinite.
    NonFiniteReference { order: usize, t: f64, value: f64 },
    /// The command is NaN or infinite.
    NonFiniteCommand { u_c: f64 },
    /// h(u) <= 0: the continuous-time law is singular (u at or beyond a bound).
    SaturationReached { u: f64, h: f64 },
    /// The actuator state is not strictly inside (u_min, u_max).
    ActuatorOutOfBounds { u: f64, u_min: f64, u_max: f64 },
    /// The output bounds and the reference do not satisfy y_lo < y_d < y_hi at t.
    InfeasibleReference {
        t: f64,
        y_lo: f64,
        y_d: f64,
        y_hi: f64,
    },
    /// The output is not strictly inside its bounds at t, where the barrier law is undefined.
    OutputOutOfBounds {
        t: f64,
        y_lo: f64,
        y: f64,
        y_hi: f64,
    },
}

impl fmt::Display for ControlError {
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
        }
    }
}

impl core::error::Error for ControlError {}
