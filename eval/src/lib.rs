//! The run-time evaluator: a design computed without a Rust build.
//!
//! Six things, all reading the designs and schedules of `backstep-design`:
//! - the interpreter ([`evaluate_signals`]): the DAG at a point, over f64 or dual numbers,
//!   the `eval` contract's [`Point`] and [`SignalValues`];
//! - the Lyapunov oracle ([`lyapunov_check`]): V' along the closed loop by dual numbers;
//! - the tape ([`Tape`]): a function's [`Schedule`](backstep_design::Schedule) as flat
//!   register instructions that compute the generated code's floats, and (feature `jit`)
//!   its native code by Cranelift;
//! - [`Tapes::evaluate_batch`]: a law at many points at once, on its tape, every point
//!   checked as the interpreter's are;
//! - [`Tape::enclose`]: a tape over a box in interval arithmetic with outward rounding
//!   ([`Enclosure`]), for `backstep certify`;
//! - [`TapePlant`]: the runtime's `Plant`, `TrackingLaw` and `ConstrainedLaw` on tapes, with
//!   [`with_order!`] to bind a run-time order to the traits' const generics.
//!
//! The CLI, and every tool that runs a spec read at run time, stands on this crate.

mod batch;
mod dynamic;
mod interp;
mod interval;
#[cfg(feature = "jit")]
mod jit;
mod tape;
mod verify;

pub use batch::{BATCH_SIGNALS, Batch, BatchError, BatchValues, Entries, Input};
pub use dynamic::{Evaluation, MAX_DYNAMIC_ORDER, TapePlant, TapePlantError, Tapes};
pub use interp::{
    Dual, Point, PointError, Scalar, SignalValues, Unbound, evaluate, evaluate_known_signals,
    evaluate_signals, rounding_error_bounds,
};
pub use interval::{BoxLeaf, Enclosed, Enclosure, FUNCTION_ULPS, Issue};
#[cfg(feature = "jit")]
pub use jit::{JitError, JitFunction};
pub use tape::{Registers, Tape, TapeKind};
pub use verify::{LyapunovCheck, adaptive_lyapunov_check, lyapunov_check};
