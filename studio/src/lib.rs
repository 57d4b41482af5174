//! The workflows of backstep: scenario files, the closed-loop runs they describe and the
//! files those write, design sweeps and tuning, statistics of specs, and certification over
//! a scenario's operating box.
//!
//! A scenario is read and validated once ([`Scenario`]); its runs go through the runtime's
//! controllers and simulations on a plant evaluated at run time ([`simulate`]), and their
//! results are written together or not at all ([`write_simulation`]). A sweep ([`sweep`],
//! [`tune`]) varies the scenario's [`Knob`]s through [`Sweepable::with_knobs`], which holds
//! every value to the file's rules, for a single-input and a block plant alike. Long calls report to a [`Progress`] their caller gives;
//! the library never draws. Errors name the file, the key and its line, or the setting
//! (`budget`, `jobs`, `shard`), never a command-line flag.
//!
//! The command (`backstep`) and the Python package are thin layers over this crate.

mod block;
mod certify;
mod error;
mod explore;
mod files;
mod metrics;
mod progress;
mod report;
mod scenario;
mod simulate;
mod stats;
mod sweep;
mod sweepable;
mod tune;

pub use block::{
    BlockEventEntry, BlockRunResult, BlockRunSummary, BlockSimulation, BlockSummaryFile,
    InputEntry, OutputEntry, block_columns, block_config, block_figure, block_law,
    block_simulation_table, block_summary, simulate_block, simulate_block_recording,
    write_block_csv, write_block_simulation,
};
pub use certify::{
    CertificateFile, CertifyTable, certificate_table, certify_scenario, plane, write_certificate,
};
pub use error::{Error, MAX_POINT_ERRORS_SHOWN, MergeError, domain_report};
pub use explore::{
    Constraints, Draw, Explore, MAX_CANDIDATES, MAX_ROBUST_CASES, Objective,
    Purpose as ExplorePurpose, Range, Row, Varied,
};
pub use files::{Staged, write_whole};
pub use metrics::{InputMetrics, Metrics, OutputMetrics};
#[cfg(feature = "terminal")]
pub use progress::Terminal;
pub use progress::{Progress, Silent, Task};
pub use report::{
    EstimateEntry, EventEntry, Extremes, RunSummary, SUMMARY_FORMAT, SummaryFile, default_out,
    simulation_figure, simulation_table, summary, write_simulation,
};
pub use scenario::{
    AdaptationSettings, AnyScenario, BlockBounds, BlockScenario, Bounds, DEFAULT_RECORD_EVERY,
    Knob, MAX_RECORD_EVERY, MAX_RUNS, MAX_SCENARIO_BYTES, MAX_SIGNAL_DEPTH, MAX_SIGNAL_TERMS,
    Problems, Purpose, RunSettings, Scenario, ScenarioError, Semantics, Signal,
};
pub use simulate::{RunResult, Simulation, simulate, simulate_recording, simulate_with_plant};
pub use stats::{SpecStats, measure_spec, measure_spec_text, stats_table};
pub use sweep::{
    Manifest, MergeOptions, Merged, Partial, Shard, SweepOptions, Work, best, best_scenario,
    evaluate, merge, read_rows, sweep, sweep_rows, sweep_table,
};
pub use sweepable::{RunOutcome, Sweepable};
pub use tune::{MAX_BUDGET, TuneOptions, tune};

/// What a certification proves and how it is asked, re-exported from `backstep-certify`.
pub use backstep_certify::{
    BoxCounts, Certificate, Counterexample, Invariant, InvariantStatus, Outcome, Region,
    RoundingBound, StartPlacement, Status, WitnessPoint,
};
