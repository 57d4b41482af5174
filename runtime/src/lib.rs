//! The runtime of backstep: a `no_std` core for what generated laws and deployed controllers need,
//! with simulation, traces, CSV and plots behind the `std` feature.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod actuator;
pub mod block;
pub mod controller;
pub mod domain;
pub mod error;
pub mod law;
/// The float functions generated code calls, through libm: for generated code only.
#[doc(hidden)]
pub mod math;
pub mod real;
pub mod reference;

#[cfg(feature = "std")]
pub mod block_loop;
#[cfg(feature = "std")]
pub mod integrate;
#[cfg(feature = "std")]
pub mod plot;
#[cfg(feature = "std")]
pub mod sim;
#[cfg(feature = "std")]
pub mod trace;

pub use actuator::{Actuator, BoundedInput, HeldCommand};
pub use block::{BlockBarrier, BlockConstrainedLaw, BlockPlant, BlockSignals, BlockTrackingLaw};
pub use controller::{
    Adaptation, At, Barrier, ClampStats, CommandSample, ConstrainedController, Controller,
    ControllerOutput, EstimatesAt, SampleOutput, SampledController, Sampling, TrackingController,
};
pub use error::ControlError;
pub use law::{
    ActuatorParams, Adaptive, AdaptiveConstrainedLaw, AdaptiveTrackingLaw, Backstepping,
    BarrierInputs, BlockInputs, ConstrainedLaw, ConstrainedSignals, EstimateInputs, Estimates,
    Estimation, FloatArray, Interval, LawInputs, MAX_ESTIMATES, Margins, OutputBounds, Plant,
    SingleBarrier, SingleInputs, TrackingLaw, TrackingSignals,
};
pub use nalgebra;
pub use real::Real;
pub use reference::{Constant, Polynomial, Reference, Sinusoid, SmoothStep, Sum};
