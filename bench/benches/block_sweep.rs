//! A block plant's sweep against single-input sweeps, per sample: a candidate's runs as a
//! sweep runs them (`Sweepable::run_outcomes`: no trace, the summary and the settling
//! time), in interleaved passes of one binary, each the fastest pass.
//!
//!     cargo bench -p backstep-bench --bench block_sweep
//!
//! The arm (`scenarios/arm_tracking_explore.toml`: 2 levels of 2 channels, 4 states, two
//! runs of 10 s at Ts = 1 ms) against the paper's plant (order 2, as many levels;
//! `scenarios/paper_tracking_explore.toml`, three runs of 20 s) and `specs/chain4.toml`
//! (order 4, as many states; a scenario of the arm's horizon, sampling and actuator, written
//! here), all in sampled time with the physical actuator.

use backstep_studio::{AnyScenario, Sweepable};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Interleaved passes; each scenario's time is its fastest pass.
const PASSES: usize = 7;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A single-input scenario of order 4 on the arm's horizon, sampling and actuator.
fn chain4() -> AnyScenario {
    let text = format!(
        r#"spec = {:?}
gains = [2.0, 2.0, 2.0, 2.0, 2.0]
x0 = [[0.0, 0.0, 0.0, 0.0], [0.3, 0.0, 0.0, 0.0]]

[actuator]
u_min = -40.0
u_max = 40.0
p1 = 100.0
p2 = 0.01

[reference]
kind = "sinusoid"
offset = 0.3
amplitude = 0.4
frequency = 0.5
phase = 0.0

[run]
t_end = 10.0
semantics = "sampled"
ts = 0.001
xi = 2000.0
"#,
        root().join("specs/chain4.toml").display().to_string()
    );
    let path = root().join("scenarios/chain4_bench.toml");
    AnyScenario::from_toml_for(&text, &path, backstep_studio::Purpose::Run)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn shipped(stem: &str) -> AnyScenario {
    AnyScenario::load(&root().join(format!("scenarios/{stem}.toml")))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The samples a candidate's runs take.
fn samples(scenario: &AnyScenario) -> f64 {
    let (runs, run) = match scenario {
        AnyScenario::Single(s) => (s.runs().len(), s.run()),
        AnyScenario::Block(s) => (s.runs().len(), s.run()),
    };
    let ts = run.sampling.expect("a sampled scenario").period;
    runs as f64 * (run.t_end / ts).round()
}

fn main() {
    let cases = [
        (
            "the arm (block, 2 levels x 2 channels)",
            shipped("arm_tracking_explore"),
        ),
        (
            "the paper's plant (order 2)",
            shipped("paper_tracking_explore"),
        ),
        ("chain4 (order 4)", chain4()),
    ];
    for (name, scenario) in &cases {
        let outcomes = scenario.run_outcomes(0.02).expect("the runs");
        assert!(
            outcomes.iter().all(|o| o.stopped.is_none()),
            "{name}: every run reaches t_end"
        );
    }
    let mut best = [f64::INFINITY; 3];
    for _ in 0..PASSES {
        for (slot, (_, scenario)) in best.iter_mut().zip(&cases) {
            let start = Instant::now();
            black_box(scenario.run_outcomes(0.02).expect("the runs"));
            *slot = slot.min(start.elapsed().as_secs_f64() / samples(scenario));
        }
    }
    println!(
        "\na candidate's runs (no trace), ns per sample, the fastest of {PASSES} interleaved passes:\n"
    );
    println!("| scenario | ns per sample | the arm against it |\n|---|---:|---:|");
    for ((name, _), seconds) in cases.iter().zip(best) {
        println!(
            "| {name} | {:.1} | {:.2}x |",
            seconds * 1e9,
            best[0] / seconds
        );
    }
}
