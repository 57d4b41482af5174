//! A firmware-shaped library: one sampled controller of the paper's plant, in single precision,
//! in static storage, behind a C interface (`include/backstep_firmware.h`).
//!
//! The controller is the paper's tracking design C1–C3 (`specs/paper.toml` generated with
//! `float = "f32"`, gains 2, y_d = 0.2 + 0.3 sin t, Ts = 1 ms, xi = 1000) in the filter
//! semantics: at each sample it reads the state, computes u_c, clamps it to |u_c| <= xi and
//! advances its own actuator model u with the bound-preserving step; u is what the firmware
//! applies until the next sample. Every number is an f32, and nothing in a step computes in
//! f64 (`tests/single_precision.rs` checks the machine code).
//!
//! Time is the sample index, an integer, and t_k = k Ts is formed afresh at each sample, so it
//! does not drift as a sum t += Ts would: its error is one rounding, 2^-24 t.
#![no_std]

// Built without `bare-metal` (`cargo build --release -p backstep-firmware`, a library for the
// host), std is linked: it brings the panic handler and the unwinding a release profile
// asks for, neither of which a no_std library can have. The bare-metal build has its own
// handler and `panic = "abort"` (the `firmware` profile). The code itself uses core only.
#[cfg(not(feature = "bare-metal"))]
extern crate std;

use backstep::{
    ActuatorParams, CommandSample, ControlError, SampledController, Sampling, Sinusoid,
    TrackingController,
};

#[backstep::plant(spec = "../specs/paper.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct Paper {
    pub a: f32,
}

/// The sample period Ts, in seconds.
pub const PERIOD: f32 = 1e-3;
/// The command bound xi.
pub const XI: f32 = 1000.0;
/// The gains k_1, k_2, k_3.
pub const GAINS: [f32; 3] = [2.0; 3];
/// The paper's actuator: u in (-0.5, 0.75), p1 = 100, p2 = 0.1.
pub const ACTUATOR: ActuatorParams<f32> = ActuatorParams {
    u_min: -0.5,
    u_max: 0.75,
    p1: 100.0,
    p2: 0.1,
};
/// The reference y_d = 0.2 + 0.3 sin t.
pub const REFERENCE: Sinusoid<f32> = Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};

/// The controller the library holds.
pub type PaperController = SampledController<TrackingController<Paper, Sinusoid<f32>, 2, f32>, 2>;

/// The codes `backstep_control_step` returns: 0 for a command, a positive code for a refusal.
/// The header defines the same values (`tests/header.rs` checks that it does).
pub mod code {
    pub const OK: i32 = 0;
    pub const INVALID_PARAMETER: i32 = 1;
    pub const INVALID_GAIN: i32 = 2;
    pub const SINGULAR_INPUT_GAIN: i32 = 3;
    pub const NON_FINITE_SIGNAL: i32 = 4;
    pub const NON_FINITE_STATE: i32 = 5;
    pub const NON_FINITE_REFERENCE: i32 = 6;
    pub const NON_FINITE_COMMAND: i32 = 7;
    pub const SATURATION_REACHED: i32 = 8;
    pub const ACTUATOR_OUT_OF_BOUNDS: i32 = 9;
    pub const INFEASIBLE_REFERENCE: i32 = 10;
    pub const OUTPUT_OUT_OF_BOUNDS: i32 = 11;
    /// A pointer argument is null.
    pub const NULL_POINTER: i32 = 100;
    /// Another call is inside a step (an interrupt that preempted one, say).
    pub const BUSY: i32 = 101;
    /// The sample index is not the one after the last step's, or no run started at 0.
    pub const SAMPLE_OUT_OF_ORDER: i32 = 102;
    /// The sample's time k Ts is past the horizon f32 keeps exact: k > 2^24.
    pub const HORIZON_EXCEEDED: i32 = 103;
}

/// The code of a refusal of the law.
pub fn code_of(error: &ControlError<f32>) -> i32 {
    match error {
        ControlError::InvalidParameter { .. } => code::INVALID_PARAMETER,
        ControlError::InvalidGain { .. } => code::INVALID_GAIN,
        ControlError::SingularInputGain { .. } | ControlError::SingularInputMatrix { .. } => {
            code::SINGULAR_INPUT_GAIN
        }
        ControlError::NonFiniteSignal { .. } => code::NON_FINITE_SIGNAL,
        ControlError::NonFiniteState { .. } => code::NON_FINITE_STATE,
        ControlError::NonFiniteReference { .. } => code::NON_FINITE_REFERENCE,
        ControlError::NonFiniteCommand { .. } => code::NON_FINITE_COMMAND,
        ControlError::SaturationReached { .. } => code::SATURATION_REACHED,
        ControlError::ActuatorOutOfBounds { .. } => code::ACTUATOR_OUT_OF_BOUNDS,
        ControlError::InfeasibleReference { .. } => code::INFEASIBLE_REFERENCE,
        ControlError::OutputOutOfBounds { .. } => code::OUTPUT_OUT_OF_BOUNDS,
        // The firmware's law knows its plant, so it never meets these; were it adaptive,
        // Gamma is a gain and theta_hat a part of the controller's state.
        ControlError::InvalidAdaptationGain { .. } => code::INVALID_GAIN,
        ControlError::NonFiniteEstimate { .. } => code::NON_FINITE_STATE,
    }
}

/// What one step gives the firmware, as C sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BackstepOutput {
    /// The input to apply until the next sample: the actuator model's state, always strictly
    /// inside (u_min, u_max).
    pub u: f32,
    /// The command after clamping to |u_c| <= xi.
    pub u_c: f32,
    /// The command the law asked for.
    pub u_c_requested: f32,
    /// 1 when the command was clamped at this sample, else 0.
    pub clamped: u8,
}

impl From<&CommandSample<f32>> for BackstepOutput {
    fn from(sample: &CommandSample<f32>) -> BackstepOutput {
        BackstepOutput {
            u: sample.u,
            u_c: sample.u_c,
            u_c_requested: sample.u_c_requested,
            clamped: u8::from(sample.clamped),
        }
    }
}

/// The paper's controller, from rest (u = 0).
pub fn new_controller() -> Result<PaperController, ControlError<f32>> {
    let law = TrackingController::new(Paper::SPEC_DEFAULTS, REFERENCE, GAINS, ACTUATOR)?;
    SampledController::new(
        law,
        Sampling {
            period: PERIOD,
            xi: XI,
        },
    )
}

/// A run in progress: the controller and the sample index it expects next.
pub struct Run {
    controller: PaperController,
    next_sample: u32,
}

/// The largest sample index whose time k Ts is formed exactly: k as f32 is exact to 2^24.
pub const MAX_SAMPLE: u32 = 1 << 24;

/// One step of `run` (none before the first): sample 0 starts a new run from rest, and every
/// other sample must follow the previous one, since the actuator model advances by Ts per step.
pub fn step(run: &mut Option<Run>, x: [f32; 2], sample: u32) -> Result<BackstepOutput, i32> {
    if sample > MAX_SAMPLE {
        return Err(code::HORIZON_EXCEEDED);
    }
    if sample == 0 {
        let controller = new_controller().map_err(|e| code_of(&e))?;
        *run = Some(Run {
            controller,
            next_sample: 0,
        });
    }
    let Some(active) = run.as_mut().filter(|r| r.next_sample == sample) else {
        return Err(code::SAMPLE_OUT_OF_ORDER);
    };
    // In range, so exact: t_k = k Ts with one rounding, not a sum that drifts.
    #[allow(clippy::cast_precision_loss)]
    let t = sample as f32 * PERIOD;
    // The command-only path: the law computes u_c and nothing else it does not need.
    let out = active
        .controller
        .step_command(t, &backstep::nalgebra::SVector::from(x))
        .map_err(|e| code_of(&e))?;
    active.next_sample = sample + 1;
    Ok(BackstepOutput::from(&out))
}

/// The one controller, in static storage. A spin lock, never held across a wait: a step that
/// finds it taken (an interrupt that preempted a step) returns `BUSY` instead of spinning.
static RUN: spin::Mutex<Option<Run>> = spin::Mutex::new(None);

/// The C entry point: `state` is x1, x2; `sample` is k, the sample's index (0 starts a run);
/// the output is written to `out` when the code is 0 (`OK`) and left alone otherwise.
///
/// The pointers arrive as `Option<&…>`, which has the layout of a nullable C pointer, so a
/// null is a `None` and nothing here dereferences a raw pointer.
// SAFETY: `no_mangle` is an unsafe attribute because two symbols of one name would clash at
// link time; `backstep_control_step` is prefixed with the library's name and defined once.
#[allow(unsafe_code)]
#[unsafe(no_mangle)]
pub extern "C" fn backstep_control_step(
    state: Option<&[f32; 2]>,
    sample: u32,
    out: Option<&mut BackstepOutput>,
) -> i32 {
    let (Some(state), Some(out)) = (state, out) else {
        return code::NULL_POINTER;
    };
    let Some(mut run) = RUN.try_lock() else {
        return code::BUSY;
    };
    match step(&mut run, *state, sample) {
        Ok(output) => {
            *out = output;
            code::OK
        }
        Err(code) => code,
    }
}

/// The panic handler of a bare-metal build: every refusal is an error code, so a panic is a
/// bug; it aborts, as `panic = "abort"` does, through the C library's `abort` (newlib's on
/// an MCU, where it traps to the debugger or a reset).
#[cfg(feature = "bare-metal")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    #[allow(unsafe_code)]
    // SAFETY: `abort` takes nothing and never returns; every C library the firmware links
    // (newlib, a hosted libc) defines it.
    unsafe {
        unsafe extern "C" {
            fn abort() -> !;
        }
        abort()
    }
}
