//! backstep: provably input- and output-bounded backstepping controllers for strict-feedback
//! plants, generated at compile time.
//!
//! Annotate a struct whose `f64` fields are the plant's parameters:
//!
//! ```
//! #[backstep::plant(
//!     x1 = a * x1.powi(2) + x2,
//!     x2 = b * x1 * x2 - c * x1 + (1.0 + x1.powi(2)) * u,
//!     input = u,
//! )]
//! pub struct Paper { pub a: f64, pub b: f64, pub c: f64 }
//!
//! use backstep::prelude::*;
//! let plant = Paper { a: 0.1, b: 0.1, c: 0.2 };
//! let actuator = ActuatorParams { u_min: -0.5, u_max: 0.75, p1: 100.0, p2: 0.1 };
//! let x = SVector::<f64, 2>::new(0.1, 0.0);
//! let s = plant.tracking(LawInputs {
//!     x: &x,
//!     u: 0.0,
//!     reference: &[0.2, 0.3, 0.0, -0.3], // y_d and its derivatives
//!     gains: &[2.0, 2.0, 2.0],
//!     actuator: &actuator,
//! });
//! // The design's own prediction of V' is -sum k_i phi_i^2 - k_3 rho^2 <= 0.
//! assert!(s.v_dot <= 0.0);
//! ```
//!
//! The attribute also reads a TOML spec: `#[backstep::plant(spec = "specs/paper.toml")]`.
#![cfg_attr(not(feature = "std"), no_std)]

pub use backstep_macros::plant;

/// The path generated code names the runtime by (`::backstep::runtime`); users have every
/// item of it at the facade's root, one path each.
#[doc(hidden)]
pub use backstep_runtime as runtime;

pub use backstep_runtime::{
    Actuator, ActuatorParams, Adaptation, Adaptive, AdaptiveConstrainedLaw, AdaptiveTrackingLaw,
    At, Backstepping, Barrier, BarrierInputs, BlockBarrier, BlockConstrainedLaw, BlockInputs,
    BlockPlant, BlockSignals, BlockTrackingLaw, BoundedInput, ClampStats, CommandSample, Constant,
    ConstrainedController, ConstrainedLaw, ConstrainedSignals, ControlError, Controller,
    ControllerOutput, EstimateInputs, Estimates, EstimatesAt, Estimation, FloatArray, Interval,
    LawInputs, MAX_ESTIMATES, Margins, OutputBounds, Plant, Polynomial, Real, Reference,
    SampleOutput, SampledController, Sampling, SingleBarrier, SingleInputs, Sinusoid, SmoothStep,
    Sum, TrackingController, TrackingLaw, TrackingSignals, domain, nalgebra,
};

/// Closed-loop simulation, its integrators, traces and figures (with the `std` feature).
#[cfg(feature = "std")]
pub use backstep_runtime::{integrate, plot, sim, trace};

/// The traits a user calls methods through, the structs their methods take, and the vector
/// type of states.
pub mod prelude {
    pub use backstep_runtime::nalgebra::SVector;
    pub use backstep_runtime::{
        ActuatorParams, AdaptiveConstrainedLaw, AdaptiveTrackingLaw, At, BarrierInputs,
        BlockConstrainedLaw, BlockPlant, BlockTrackingLaw, ConstrainedLaw, Controller,
        EstimateInputs, FloatArray, LawInputs, Plant, Real, Reference, TrackingLaw,
    };
}
