//! The runtime of backstep: a `no_std` core for what generated laws and deployed controllers need,
//! with simulation, traces, CSV and plots behind the `std` feature.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod law;
pub mod math;

pub use law::{ActuatorParams, FloatArray, Plant, TrackingLaw, TrackingSignals};
pub use nalgebra;
