//! The backends: each prints a design's schedules in one language, in a file of its own.
//!
//! Every backend reads the same [`Schedule`](crate::Schedule)s (`crate::schedule`) and prints
//! them through the one printer (`printer.rs`, generic over each language's `Syntax`), so the
//! functions of every language compute the same operations in the same order, with the same
//! parentheses, and `--stats` counts what each prints.

mod bodies;
mod c;
mod format;
mod parallel;
mod printer;
mod rust;

pub use c::{CFiles, CHeader, files as c_files, snake_name};
pub use format::formatted;
pub use parallel::with_threads;
pub use rust::{FallbackShape, fallback_impls, impls, standalone};
