//! The run-time evaluator: a design computed without a Rust build.
//!
//! Eight things, all reading the designs and schedules of `backstep-design`:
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
//!   [`with_order!`] to bind a run-time order to the traits' const generics;
//! - [`BlockTapePlant`] and [`BlockTapeLaw`]: a block plant and its law on tapes, the
//!   runtime's block loop's plant and law (sizes at run time, no dispatch);
//! - [`PointArguments`] and [`BlockPointArguments`]: a point in the law traits' argument
//!   types, what a generated law or a `TapePlant` is called with at it.
//!
//! The CLI, and every tool that runs a spec read at run time, stands on this crate.

mod arguments;
mod batch;
mod block;
mod block_batch;
mod block_tape;
mod dynamic;
mod interp;
mod interval;
#[cfg(feature = "jit")]
mod jit;
mod tape;
mod verify;

pub use arguments::{BlockPointArguments, PointArguments};
pub use batch::{BATCH_SIGNALS, Batch, BatchError, BatchValues, Entries, Input};
pub use block::{
    BlockPoint, BlockSignalValues, MIN_RECIPROCAL_CONDITION, PerChannel, block_lyapunov_check,
    evaluate_block_signals, reciprocal_condition,
};
pub use block_tape::{BlockLawSettings, BlockTapeError, BlockTapeLaw, BlockTapePlant};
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

#[cfg(test)]
mod tests {
    /// The runtime holds a law's estimates in fixed storage of `MAX_ESTIMATES`, and the
    /// compiler accepts up to `MAX_UNKNOWNS` unknowns: the two crates cannot name each
    /// other's constant (the compiler never depends on the runtime), so this crate, which
    /// reads both, holds them equal.
    #[test]
    fn the_runtimes_estimate_storage_is_the_specs_limit_on_unknowns() {
        assert_eq!(
            backstep_runtime::MAX_ESTIMATES,
            backstep_design::limits::MAX_UNKNOWNS
        );
    }
}
