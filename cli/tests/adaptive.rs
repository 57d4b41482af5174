//! Adaptive scenarios through the CLI and the studio: `simulate` writes the estimates
//! (columns, summary, table), `[adaptation]` is checked with its key and line, the knobs
//! `adaptation.<name>` reach it, and `certify`'s `theta_hat` and `theta` are checked with
//! their keys (certify's proofs over the estimates are in `adaptive_certify.rs`).

mod common;

use backstep_studio::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root")
        .to_owned()
}

/// `scenarios/paper_adaptive.toml`, 2 s long, with each `(from, to)` replaced once,
/// written beside copies of the specs so its `spec` path resolves.
fn adaptive_case(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let root = workspace();
    std::fs::create_dir_all(dir.join("specs")).expect("dir");
    for spec in ["paper.toml", "paper_adaptive.toml"] {
        std::fs::copy(root.join("specs").join(spec), dir.join("specs").join(spec)).expect("spec");
    }
    let text = std::fs::read_to_string(root.join("scenarios/paper_adaptive.toml")).expect("it");
    let mut text = text
        .replace("../specs/", "specs/")
        .replacen("t_end = 40.0", "t_end = 2.0", 1);
    for (from, to) in edits {
        assert!(text.contains(from), "the scenario has `{from}`");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join("case.toml");
    std::fs::write(&path, text).expect("written");
    path
}

/// The adaptation's gains line, which the top-level `gains` does not match.
const ADAPTATION_GAINS: &str = "gains = [5.0, 5.0, 5.0]";

#[test]
fn simulate_writes_the_estimates_of_an_adaptive_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    adaptive_case(dir.path(), &[]);
    let output = common::run_in(dir.path(), &["simulate", "case.toml", "--out", "out"], "");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("theta_hat(T): a = "),
        "the table's estimates: {stdout}"
    );
    let csv = std::fs::read_to_string(dir.path().join("out/C1.csv")).expect("C1.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let estimates = ["theta_hat_a", "theta_hat_b", "theta_hat_c"].map(column);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    let first = &rows[0];
    assert_eq!(
        estimates.map(|i| first[i]),
        [0.1, 0.1, 0.2],
        "they start at [params]"
    );
    let last = rows.last().expect("rows");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let entries = summary["runs"][0]["estimates"]
        .as_array()
        .expect("estimates");
    let names: Vec<&str> = entries
        .iter()
        .map(|e| e["name"].as_str().expect("a name"))
        .collect();
    assert_eq!(names, ["a", "b", "c"]);
    for (entry, (&i, truth)) in entries.iter().zip(estimates.iter().zip([0.3, -0.2, 1.0])) {
        assert_eq!(
            entry["final"].as_f64(),
            Some(last[i]),
            "the last record's estimate"
        );
        assert_eq!(entry["true"].as_f64(), Some(truth), "[truth]'s value");
        assert!(last[i] != first[i], "{entry}: the estimate moved");
    }
    let figure = std::fs::read_to_string(dir.path().join("out/figure.svg")).expect("figure");
    for name in ["a", "b", "c"] {
        assert!(
            figure.contains(&format!("estimate of {name}")),
            "a panel for {name}"
        );
        assert!(figure.contains(&format!("true {name}")), "its true value");
    }
}

/// `simulate` refuses the edited scenario naming every needle, and writes nothing.
fn refused(edits: &[(&str, &str)], needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    adaptive_case(dir.path(), edits);
    let output = common::run_in(dir.path(), &["simulate", "case.toml", "--out", "out"], "");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{edits:?} was accepted");
    for needle in needles {
        assert!(stderr.contains(needle), "`{needle}` in: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !dir.path().join("out").exists(),
        "nothing written for {edits:?}"
    );
}

#[test]
fn a_bad_adaptation_table_is_refused_with_its_key_and_line() {
    let table = "\n[adaptation]\n";
    refused(
        &[(ADAPTATION_GAINS, "gains = [5.0, 5.0]")],
        &[
            "`adaptation.gains`",
            "2 gains for 3 unknowns (`a`, `b`, `c`)",
            "line 21",
        ],
    );
    refused(
        &[(ADAPTATION_GAINS, "gains = [5.0, -1.0, 5.0]")],
        &["`adaptation.gains`", "gamma_2 = -1", ">= 0"],
    );
    refused(
        &[(
            ADAPTATION_GAINS,
            "gains = [5.0, 5.0, 5.0]\ninitial = [0.1, nan, 0.2]",
        )],
        &["`adaptation.initial`", "theta_hat_2 is NaN"],
    );
    refused(
        &[(ADAPTATION_GAINS, "gains = [5.0, 5.0, 5.0]\ninitial = [0.1]")],
        &["`adaptation.initial`", "1 initial estimates for 3 unknowns"],
    );
    refused(
        &[(ADAPTATION_GAINS, "gains = [5.0, 5.0, 5.0]\nrate = 2")],
        &["unknown field `rate`"],
    );
    refused(
        &[(table, "\n[adaptation_off]\n"), (ADAPTATION_GAINS, "")],
        &["unknown field `adaptation_off`"],
    );
    refused(
        &[(
            ADAPTATION_GAINS,
            "gains = [5.0, 5.0, 5.0]\nprojection = [[0.0, 1.0]]",
        )],
        &["`adaptation.projection`", "1 intervals for 3 unknowns"],
    );
    refused(
        &[(
            ADAPTATION_GAINS,
            "gains = [5.0, 5.0, 5.0]\nprojection = [[0.2, 1.0], [-1.0, 1.0], [0.0, 2.0]]",
        )],
        &[
            "`adaptation.projection`",
            "`a`'s initial estimate 0.1 is outside its interval [0.2, 1]",
        ],
    );
    refused(
        &[(
            ADAPTATION_GAINS,
            "gains = [5.0, 5.0, 5.0]\nprojection = [[0.0, 1.0], [1.0, -1.0], [0.0, 2.0]]",
        )],
        &["`adaptation.projection`", "`b`'s interval [1, -1]"],
    );
    // A spec with unknowns needs the table; one without refuses it.
    let missing: &[(&str, &str)] = &[(table, "\n"), (ADAPTATION_GAINS, "")];
    refused(
        missing,
        &[
            "`adaptation`",
            "the spec estimates `a`, `b`, `c`",
            "add an [adaptation] table",
        ],
    );
    refused(
        &[(
            "spec = \"specs/paper_adaptive.toml\"",
            "spec = \"specs/paper.toml\"",
        )],
        &["`adaptation`", "the spec lists no unknown parameters"],
    );
}

#[test]
fn the_adaptation_gains_are_knobs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = adaptive_case(dir.path(), &[]);
    let scenario = Scenario::load(&path).expect("it loads");
    let names = backstep_studio::Sweepable::knob_names(&scenario);
    assert!(
        names.contains("adaptation.a, adaptation.b, adaptation.c"),
        "{names}"
    );
    let tuned = backstep_studio::Sweepable::with_named_knobs(
        &scenario,
        &[("adaptation.b".to_owned(), 0.25)],
    )
    .expect("a valid gain");
    let gains = &tuned.adaptation().expect("adaptive").gains;
    assert_eq!(gains, &[5.0, 0.25, 5.0]);
    let error = backstep_studio::Sweepable::with_named_knobs(
        &scenario,
        &[("adaptation.c".to_owned(), -2.0)],
    )
    .expect_err("a negative gain");
    let message = error.to_string();
    assert!(
        message.contains("`adaptation.gains`") && message.contains("gamma_3"),
        "{message}"
    );
}

#[test]
fn certify_checks_the_estimates_box_and_the_truths_with_their_keys() {
    let run = |edits: &[(&str, &str)], certify: &str, needles: &[&str]| {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut edits = edits.to_vec();
        let table = format!("xi = 1000.0\n\n[certify]\n{certify}");
        edits.push(("xi = 1000.0", &table));
        adaptive_case(dir.path(), &edits);
        let output = common::run_in(dir.path(), &["certify", "case.toml", "--out", "out"], "");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{certify} was certified");
        for needle in needles {
            assert!(stderr.contains(needle), "`{needle}` in: {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!dir.path().join("out").exists(), "nothing written");
    };
    let x = "x = [[-0.1, 0.1], [-0.1, 0.1]]";
    let estimates = "theta_hat = [[0.0, 0.5], [-0.5, 0.5], [0.0, 2.0]]";
    run(
        &[],
        x,
        &[
            "`certify.theta_hat`",
            "estimates a, b, c",
            "theta_hat = [[lo, hi], …]",
        ],
    );
    run(
        &[],
        &format!("{x}\ntheta_hat = [[0.0, 0.5], [-0.5, 0.5]]"),
        &["`certify.theta_hat`", "2 intervals for 3 unknowns"],
    );
    run(
        &[],
        &format!("{x}\ntheta_hat = [[0.0, 0.5], [0.5, -0.5], [0.0, 2.0]]"),
        &["`certify.theta_hat[1]`", "inverted"],
    );
    run(
        &[],
        &format!("{x}\n{estimates}\ntheta = [[0.2, 0.4], [-0.3, -0.1]]"),
        &["`certify.theta`", "2 intervals for 3 unknowns"],
    );
    run(
        &[],
        &format!("{x}\n{estimates}\ntheta = [[0.2, 0.4], [-0.3, nan], [0.9, 1.1]]"),
        &["`certify.theta[1]`", "not two finite numbers"],
    );
    run(
        &[(ADAPTATION_GAINS, "gains = [5.0, 0.0, 5.0]")],
        &format!("{x}\n{estimates}"),
        &["`adaptation.gains[1]`", "b's is 0", "positive gain"],
    );
}
