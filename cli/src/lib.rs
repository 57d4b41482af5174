//! The library behind the `backstep` command: scenario files, the closed-loop runs they
//! describe, and the files a run writes.
//!
//! A scenario is read and validated once ([`scenario`]), its runs go through the runtime's
//! controllers and simulations on a plant evaluated at run time ([`simulate`]), and the
//! results are written together or not at all ([`report`]).

pub mod certify;
pub mod error;
pub mod explore;
pub mod knob;
pub mod progress;
pub mod report;
pub mod scenario;
pub mod simulate;
pub mod stats;
pub mod sweep;
pub mod tune;
