//! The `paper` example follows its output contract (summary.json, CSVs, figures), and
//! `backstep simulate` on the same scenario files gives the same figures.
//!
//! The test runs the example and the CLI's binary as `cargo test --workspace` built them. It
//! asks cargo for their paths with `cargo build --workspace` (the same packages, so the same
//! features for every dependency): `cargo run --example paper` or `cargo run -p backstep-cli`
//! would resolve one package's features and rebuild much of the tree for them, Cranelift and
//! nalgebra among it, before running anything (the test took 150 s of a CI run that way, 3 s
//! this way). The example runs once, its output shared by both tests (it simulates sixteen
//! runs, the longest part).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The two programs under test, built in the tests' profile.
struct Executables {
    /// `paper/examples/paper.rs`.
    paper: PathBuf,
    /// The CLI, `backstep`.
    cli: PathBuf,
}

/// Builds (in fact finds: `cargo test --workspace` built them) the example and the CLI, and
/// returns their paths from cargo's own report of its artifacts.
fn executables() -> &'static Executables {
    static EXECUTABLES: OnceLock<Executables> = OnceLock::new();
    EXECUTABLES.get_or_init(|| {
        let mut cargo = Command::new(env!("CARGO"));
        cargo.args([
            "build",
            "--quiet",
            "--workspace",
            "--example",
            "paper",
            "--bin",
            "backstep",
            "--message-format=json-render-diagnostics",
        ]);
        if !cfg!(debug_assertions) {
            cargo.arg("--release");
        }
        let output = cargo
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("cargo runs");
        assert!(
            output.status.success(),
            "cargo build: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let executable = |name: &str, kind: &str| -> PathBuf {
            String::from_utf8_lossy(&output.stdout)
                .lines()
                .filter_map(|line| serde_json::from_str::<Value>(line).ok())
                .filter(|message| message["reason"] == "compiler-artifact")
                .find(|artifact| {
                    artifact["target"]["name"] == name && artifact["target"]["kind"][0] == kind
                })
                .and_then(|artifact| artifact["executable"].as_str().map(PathBuf::from))
                .unwrap_or_else(|| panic!("cargo reports the {kind} {name}'s executable"))
        };
        Executables {
            paper: executable("paper", "example"),
            cli: executable("backstep", "bin"),
        }
    })
}

/// The example's output directory (in cargo's directory for the tests' files), written
/// afresh once by whichever test asks first.
fn example_output() -> &'static Path {
    static OUTPUT: OnceLock<PathBuf> = OnceLock::new();
    OUTPUT.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-example");
        let _ = std::fs::remove_dir_all(&dir);
        run(
            &executables().paper,
            &["--out", dir.to_str().expect("utf-8 path")],
        );
        dir
    })
}

/// Runs `program` with `args` from the repository's root (where the scenario files are),
/// and checks that it succeeds.
fn run(program: &Path, args: &[&str]) {
    let output = Command::new(program)
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap_or_else(|e| panic!("{} runs: {e}", program.display()));
    assert!(
        output.status.success(),
        "{} {args:?}: {}",
        program.display(),
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn the_paper_example_writes_its_contract() {
    let out = example_output();
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let runs = summary.as_array().expect("an array of runs");
    let mut keys_expected = vec![
        "scenario",
        "semantics",
        "u_lowest",
        "u_highest",
        "u_c_lowest",
        "u_c_highest",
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
        for key in [
            "u_lowest",
            "u_highest",
            "u_c_lowest",
            "u_c_highest",
            "err_final",
        ] {
            assert!(run[key].is_number(), "{scenario} {semantics}: {key}");
        }
        for (old, new) in [
            ("u_min", "u_lowest"),
            ("u_max", "u_highest"),
            ("uc_min", "u_c_lowest"),
            ("uc_max", "u_c_highest"),
        ] {
            assert_eq!(
                run[old], run[new],
                "{scenario} {semantics}: {old} is {new}'s old name"
            );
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

/// `backstep simulate` runs the scenario files on a plant it evaluates at run time; the
/// example runs them on the generated plant. Each figure of the example's summary must come
/// out of `simulate` to 1e-9 (in fact bit for bit: the same floats in the same order).
#[test]
fn simulate_gives_the_paper_examples_figures() {
    let dir = tempfile::tempdir().expect("temp dir");
    let example = example_output();
    let read = |path: &std::path::Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(path).expect("summary")).expect("JSON")
    };
    let entries = read(&example.join("summary.json"));
    let mut compared = 0;
    for file in [
        "paper_tracking",
        "paper_varying_bounds",
        "paper_constant_bounds",
    ] {
        for semantics in ["continuous", "sampled"] {
            let out = dir.path().join(format!("{file}_{semantics}"));
            let scenario = format!("scenarios/{file}.toml");
            run(
                &executables().cli,
                &[
                    "simulate",
                    &scenario,
                    "--semantics",
                    semantics,
                    "--quiet",
                    "--out",
                    out.to_str().expect("utf-8"),
                ],
            );
            let summary = read(&out.join("summary.json"));
            assert_eq!(summary["semantics"], semantics);
            for run in summary["runs"].as_array().expect("runs") {
                let name = run["name"].as_str().expect("name");
                let entry = entries
                    .as_array()
                    .expect("entries")
                    .iter()
                    .find(|e| e["scenario"] == name && e["semantics"] == semantics)
                    .unwrap_or_else(|| panic!("the example has {name} {semantics}"));
                for key in [
                    "u_lowest",
                    "u_highest",
                    "u_c_lowest",
                    "u_c_highest",
                    "err_final",
                    "min_output_margin",
                ] {
                    let (got, want) = (&run[key], &entry[key]);
                    match (got.as_f64(), want.as_f64()) {
                        (Some(got), Some(want)) => assert!(
                            (got - want).abs() <= 1e-9 * want.abs().max(1e-300),
                            "{name} {semantics} {key}: simulate {got}, example {want}"
                        ),
                        _ => assert_eq!(got, want, "{name} {semantics} {key}"),
                    }
                }
                assert_eq!(run["u_within_bounds"], entry["u_within_bounds"]);
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 16, "every run of the study");
}
