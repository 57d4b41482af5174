//! The `paper` example follows its output contract (summary.json, CSVs, figures).
//!
//! The test runs the example through cargo (already built by `cargo test --workspace`, so
//! this is quick), in the profile the tests were built with.

use serde_json::Value;
use std::process::Command;

#[test]
fn the_paper_example_writes_its_contract() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path();
    let mut cargo = Command::new(env!("CARGO"));
    cargo.args(["run", "--quiet", "--example", "paper"]);
    if !cfg!(debug_assertions) {
        cargo.arg("--release");
    }
    let status = cargo
        .args(["--", "--out", out.to_str().expect("utf-8 path")])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs the example");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let runs = summary.as_array().expect("an array of runs");
    let mut keys_expected = vec![
        "scenario",
        "semantics",
        "u_min",
        "u_max",
        "uc_min",
        "uc_max",
        "err_final",
        "u_within_bounds",
        "min_output_margin",
    ];
    keys_expected.sort();
    let mut seen = Vec::new();
    for run in runs {
        let object = run.as_object().expect("a run is an object");
        let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
        keys.sort();
        assert_eq!(keys, keys_expected, "the contract's keys, exactly");
        let scenario = run["scenario"].as_str().expect("scenario");
        let semantics = run["semantics"].as_str().expect("semantics");
        assert!(semantics == "continuous" || semantics == "sampled");
        for key in ["u_min", "u_max", "uc_min", "uc_max", "err_final"] {
            assert!(run[key].is_number(), "{scenario} {semantics}: {key}");
        }
        assert!(run["u_within_bounds"].is_boolean());
        let tracking = scenario.starts_with('C');
        assert_eq!(
            run["min_output_margin"].is_null(),
            tracking,
            "{scenario}: margins only for constrained runs"
        );
        if semantics == "sampled" {
            assert_eq!(
                run["u_within_bounds"],
                Value::Bool(true),
                "{scenario}: the sampled controller keeps u inside"
            );
        }
        assert!(out.join(format!("{scenario}_{semantics}.csv")).is_file());
        seen.push(format!("{scenario}/{semantics}"));
    }
    assert_eq!(runs.len(), 16, "eight scenarios in two semantics");
    for scenario in ["C1", "C2", "C3", "I1", "I2", "I3", "S1", "S2"] {
        for semantics in ["continuous", "sampled"] {
            assert!(
                seen.contains(&format!("{scenario}/{semantics}")),
                "missing {scenario} {semantics}"
            );
        }
    }
    for run in runs.iter().filter(|r| !r["min_output_margin"].is_null()) {
        let margin = run["min_output_margin"].as_f64().expect("a number");
        assert!(
            margin > 0.0,
            "{}: the output left its bounds (margin {margin})",
            run["scenario"]
        );
    }
    for (figure, labels) in [
        ("tracking.svg", ["C1", "C3"]),
        ("time_varying_bounds.svg", ["I1", "I3"]),
        ("constant_bounds.svg", ["S1", "S2"]),
    ] {
        let svg = std::fs::read_to_string(out.join(figure)).expect("figure");
        assert!(svg.starts_with("<svg"), "{figure}");
        for label in labels.into_iter().chain(["continuous", "sampled"]) {
            assert!(svg.contains(label), "{figure} names {label}");
        }
    }
}
