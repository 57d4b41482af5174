//! `backstep simulate`: scenario files, the outputs' contract, model mismatch, and every kind
//! of bad scenario refused with its file and key, and nothing written.

mod common;

use backstep_studio::{Scenario, Semantics, Silent, simulate};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root")
        .to_owned()
}

/// The paper's tracking scenario with one piece of text replaced, written beside a copy of
/// the paper spec so that its `spec` path resolves.
fn scenario_file(dir: &Path, replace: &str, with: &str) -> PathBuf {
    let root = workspace();
    std::fs::create_dir_all(dir.join("specs")).expect("dir");
    std::fs::copy(root.join("specs/paper.toml"), dir.join("specs/paper.toml")).expect("spec");
    let text =
        std::fs::read_to_string(root.join("scenarios/paper_tracking.toml")).expect("scenario");
    let text = text.replace("../specs/paper.toml", "specs/paper.toml");
    assert!(text.contains(replace), "the scenario has `{replace}`");
    let text = text.replacen(replace, with, 1);
    let path = dir.join("case.toml");
    std::fs::write(&path, text).expect("written");
    path
}

/// A short continuous variant of the paper's tracking scenario, as text.
const SHORT: (&str, &str) = (
    "t_end = 20.0\nsemantics = \"sampled\"",
    "t_end = 2.0\nsemantics = \"sampled\"",
);

/// A scenario can be shared across threads (the explore issue runs candidates in parallel).
#[test]
fn a_scenario_is_send_and_sync() {
    fn shareable<T: Send + Sync>() {}
    shareable::<Scenario>();
}

#[test]
fn simulate_writes_its_contract() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = scenario_file(dir.path(), SHORT.0, SHORT.1);
    let out = dir.path().join("out");
    let output = common::run_in(
        dir.path(),
        &["simulate", file.to_str().expect("utf-8"), "--out", "out"],
        "",
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let table = String::from_utf8_lossy(&output.stdout);
    for name in ["C1", "C2", "C3"] {
        assert!(table.contains(name), "{table}");
        assert!(out.join(format!("{name}.csv")).is_file());
    }
    assert!(out.join("figure.svg").is_file());
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("json"))
            .expect("JSON");
    assert_eq!(summary["scenario"], "case");
    assert_eq!(summary["law"], "tracking");
    assert_eq!(summary["semantics"], "sampled");
    let runs = summary["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3);
    for (run, x0) in runs.iter().zip([[0.0, 0.0], [-0.35, 0.25], [1.25, -0.15]]) {
        assert_eq!(run["x0"], serde_json::json!(x0), "in file order");
        for key in [
            "u_lowest",
            "u_highest",
            "u_c_lowest",
            "u_c_highest",
            "err_final",
            "iae",
        ] {
            assert!(run[key].is_number(), "{key}");
        }
        // Format 2 keeps format 1's names of the extremes, the same values, for one version.
        assert_eq!(summary["format"], 2);
        for (old, new) in [
            ("u_min", "u_lowest"),
            ("u_max", "u_highest"),
            ("uc_min", "u_c_lowest"),
            ("uc_max", "u_c_highest"),
        ] {
            assert_eq!(run[old], run[new], "{old} is {new}'s old name");
        }
        assert!(
            run["u_lowest"].as_f64() <= run["u_highest"].as_f64()
                && run["u_lowest"].as_f64() > Some(-0.5)
                && run["u_highest"].as_f64() < Some(0.75),
            "u's extremes, inside the actuator's bounds (-0.5, 0.75): {run}"
        );
        assert!(run["min_output_margin"].is_null(), "tracking law: null");
        assert!(run["clamps"].is_u64(), "sampled: a count");
        assert!(run["events"].is_array());
        assert!(run["u_within_bounds"].as_bool().expect("bool"));
    }
    // Continuous time has no clamps.
    let output = common::run_in(
        dir.path(),
        &[
            "simulate",
            "case.toml",
            "--out",
            "cont",
            "--semantics",
            "continuous",
            "--quiet",
        ],
        "",
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(output.stdout.is_empty(), "--quiet prints nothing");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("cont/summary.json")).expect("json"),
    )
    .expect("JSON");
    assert_eq!(summary["semantics"], "continuous");
    assert!(summary["runs"][0]["clamps"].is_null());
    // The default directory is backstep-out/<stem>.
    let output = common::run_in(dir.path(), &["simulate", "case.toml", "--quiet"], "");
    assert!(output.status.success());
    assert!(dir.path().join("backstep-out/case/summary.json").is_file());
}

/// The scenario's figures against an oracle: IAE is the integral of |y - y_d|, which the
/// trapezoidal rule over the recorded trace approximates; err_final is the trace's last
/// error.
#[test]
fn the_summary_figures_agree_with_the_trace() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = scenario_file(dir.path(), SHORT.0, SHORT.1);
    let scenario = Scenario::load(&file).expect("valid");
    let simulation = simulate(&scenario, &Silent).expect("runs");
    for result in &simulation.runs {
        let records = &result.run.trace.records;
        let trapezoid: f64 = records
            .windows(2)
            .map(|w| 0.5 * (w[1].t - w[0].t) * (w[0].error.abs() + w[1].error.abs()))
            .sum();
        let s = &result.run.summary;
        // The trace holds every 10th sample: the coarser rule differs at O(h^2).
        assert!(
            (s.iae - trapezoid).abs() <= 1e-3 * s.iae,
            "{}: iae {} vs the trace's {trapezoid}",
            result.name,
            s.iae
        );
        let last = records.last().expect("records");
        assert_eq!(last.t, 2.0);
        assert_eq!(s.err_final, last.error.abs());
    }
}

/// `[truth]` changes only the simulated plant: equal values give the identical run, a 10%
/// mismatch gives a different run that still tracks. The law has no integral action, so
/// the mismatch leaves a residual error: without it |e| ends near 1e-13, with it about
/// 1e-3, against the reference's amplitude of 0.3. "Still tracks" is a residual within 2% of
/// that amplitude over the second half of the run.
#[test]
fn truth_changes_only_the_simulated_plant() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = |truth: &str| {
        let file = scenario_file(dir.path(), "u0 = 0.0\n", &format!("u0 = 0.0\n{truth}"));
        let scenario = Scenario::load(&file)
            .and_then(|s| s.with_semantics(Semantics::Continuous))
            .expect("valid");
        simulate(&scenario, &Silent).expect("runs")
    };
    let plain = run("");
    let same = run("[truth]\na = 0.1\n");
    let mismatched = run("[truth]\na = 0.11\n");
    for ((p, s), m) in plain.runs.iter().zip(&same.runs).zip(&mismatched.runs) {
        assert_eq!(
            p.run, s.run,
            "{}: [truth] at the design value changes nothing",
            p.name
        );
        assert_ne!(
            p.run.summary, m.run.summary,
            "{}: a mismatch changes the run",
            p.name
        );
        let residual = m
            .run
            .trace
            .records
            .iter()
            .filter(|r| r.t >= 10.0)
            .map(|r| r.error.abs())
            .fold(0.0, f64::max);
        assert!(
            residual < 6e-3,
            "{}: still tracks, |e| <= {residual}",
            m.name
        );
        assert!(
            m.run.summary.err_final > 1e3 * p.run.summary.err_final,
            "{}",
            m.name
        );
        let records = &m.run.trace.records;
        assert!(
            records
                .iter()
                .zip(&p.run.trace.records)
                .any(|(a, b)| a.x != b.x),
            "{}: the states differ",
            m.name
        );
    }
}

/// Runs `simulate` on a broken scenario: it must fail naming the file and every needle,
/// and write nothing.
fn refused(replace: &str, with: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    scenario_file(dir.path(), replace, with);
    let output = common::run_in(
        dir.path(),
        &["simulate", "case.toml", "--out", "out", "--quiet"],
        "",
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "`{with}` was accepted");
    assert!(stderr.contains("case.toml"), "the file is named: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "`{needle}` in: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !dir.path().join("out").exists(),
        "nothing written for `{with}`"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "no staging left behind");
}

#[test]
fn bad_scenarios_are_refused_naming_the_file_and_the_key() {
    refused(
        "u0 = 0.0",
        "u0 = 0.0\nspeed = 3",
        &["unknown field `speed`", "line 9"],
    );
    refused(
        "gains = [2.0, 2.0, 2.0]",
        "gains = [2.0, 2.0]",
        &["`gains`", "takes 3"],
    );
    // A value of the wrong type names its key, down to the item of an array.
    refused(
        "gains = [2.0, 2.0, 2.0]",
        "gains = [2.0, \"two\", 2.0]",
        &["case.toml: `gains[1]` (line ", "invalid type"],
    );
    refused(
        "t_end = 20.0",
        "t_end = \"long\"",
        &["case.toml: `run.t_end` (line ", "invalid type"],
    );
    refused(
        "gains = [2.0, 2.0, 2.0]",
        "gains = [2.0, -1.0, 2.0]",
        &["`gains`"],
    );
    refused(
        "[-0.35, 0.25]",
        "[-0.35, 0.25, 1.0]",
        &["`x0`", "initial state 1"],
    );
    refused(
        "kind = \"sinusoid\"",
        "kind = \"sawtooth\"",
        &["unknown variant `sawtooth`"],
    );
    refused(
        "phase = 0.0",
        "phase = 0.0\nperiod = 1.0",
        &["unknown field `period`"],
    );
    refused("ts = 0.001", "ts = 0.0", &["`run.ts`"]);
    refused("ts = 0.001", "ts = -1", &["`run.ts`"]);
    refused("ts = 0.001", "ts = 30.0", &["`run`", "longer than t_end"]);
    refused("xi = 1000.0", "xi = 0", &["`run.xi`"]);
    refused("t_end = 20.0", "t_end = 0.0", &["`run.t_end`"]);
    refused("t_end = 20.0", "t_end = -5", &["`run.t_end`"]);
    refused("xi = 1000.0", "", &["`run`", "ts and xi"]);
    refused("xi = 1000.0", "xi = 1000.0\nrtol = 0.0", &["`run.rtol`"]);
    refused("xi = 1000.0", "xi = 1000.0\natol = -1.0", &["`run.atol`"]);
    refused("t_end = 20.0", "t_end = 1e9", &["`run`", "limit"]);
    refused(
        "semantics = \"sampled\"",
        "semantics = \"discrete\"",
        &["unknown variant"],
    );
    refused("u_min = -0.5", "u_min = 0.5", &["`actuator`"]);
    refused("p1 = 100.0", "p1 = -1.0", &["`actuator`"]);
    refused("u0 = 0.0", "u0 = 0.9", &["`u0`"]);
    refused(
        "u0 = 0.0",
        "u0 = 0.0\n[truth]\nb = 1.0",
        &["`truth.b`", "`a`"],
    );
    refused(
        "u0 = 0.0",
        "u0 = 0.0\n[params]\na = nan",
        &["`params.a`", "finite"],
    );
    refused(
        "names = [\"C1\", \"C2\", \"C3\"]",
        "names = [\"C1\"]",
        &["`names`"],
    );
    refused(
        "names = [\"C1\", \"C2\", \"C3\"]",
        "names = [\"a/b\", \"C2\", \"C3\"]",
        &["`names`"],
    );
    refused(
        "x0 = [[0.0, 0.0], [-0.35, 0.25], [1.25, -0.15]]",
        "x0 = []",
        &["`x0`"],
    );
    refused(
        "spec = \"specs/paper.toml\"",
        "spec = \"missing.toml\"",
        &["`spec`", "cannot read"],
    );
    // Output bounds: infeasible at t = 0, on the horizon, and an initial output outside.
    let bounds = |lower: &str, upper: &str| {
        format!(
            "[bounds]\ndelta = 1.0\nlower = {{ kind = \"constant\", value = {lower} }}\nupper = {{ kind = \"constant\", value = {upper} }}\n\n[run]\n"
        )
    };
    refused("\n[run]\n", &bounds("-0.5", "0.1"), &["`bounds`", "t = 0"]);
    refused(
        "\n[run]\n",
        &bounds("-0.5", "0.45"),
        &["`bounds`", "t = 0.98"],
    );
    refused(
        "\n[run]\n",
        &bounds("-0.5", "0.6").replace("delta = 1.0", "delta = 0.0"),
        &["`bounds.delta`"],
    );
    // C3 starts at y = 1.25, above y_hi = 0.6.
    refused(
        "\n[run]\n",
        &bounds("-0.5", "0.6"),
        &["`x0`", "initial state 2 (C3)"],
    );
    refused(
        "[reference]\nkind = \"sinusoid\"",
        "[reference]\nkind = \"smooth_step\"\nfrom = 0.0\nto = 1.0\nstart = 1.0\nduration = 0.0\n[unused]\nkind = \"sinusoid\"",
        &["unknown field"],
    );
}

/// A spec with errors: its own messages, naming the spec file.
#[test]
fn a_spec_with_errors_is_reported_with_its_own_messages() {
    let dir = tempfile::tempdir().expect("temp dir");
    scenario_file(dir.path(), SHORT.0, SHORT.1);
    let spec = dir.path().join("specs/paper.toml");
    let text = std::fs::read_to_string(&spec).expect("spec");
    std::fs::write(&spec, text.replacen("\"0.1 * x1 * x2", "\"q * x1 * x2", 1)).expect("written");
    let output = common::run_in(dir.path(), &["simulate", "case.toml", "--out", "out"], "");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("case.toml") && stderr.contains("paper.toml"),
        "{stderr}"
    );
    assert!(stderr.contains("`q`"), "the spec's own message: {stderr}");
    assert!(!dir.path().join("out").exists());
}

/// A spec with `float = "f32"` is refused: the evaluator computes in f64, and simulating the
/// f32 controller as an f64 one would report on another controller.
#[test]
fn an_f32_spec_is_refused_with_what_to_do() {
    let dir = tempfile::tempdir().expect("temp dir");
    scenario_file(dir.path(), SHORT.0, SHORT.1);
    let spec = dir.path().join("specs/paper.toml");
    let text = std::fs::read_to_string(&spec).expect("spec");
    std::fs::write(&spec, format!("float = \"f32\"\n{text}")).expect("written");
    let output = common::run_in(dir.path(), &["simulate", "case.toml", "--out", "out"], "");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("case.toml") && stderr.contains("`spec`") && stderr.contains("f32"),
        "{stderr}"
    );
    assert!(!dir.path().join("out").exists());
}

/// Reference kinds: a set-point change (a constant plus a smooth step) and a polynomial
/// ramp, in a sum, are tracked; a smooth step too short for its derivatives is still a
/// valid signal.
#[test]
fn every_reference_kind_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let reference = "[reference]\nkind = \"sum\"\nterms = [\n  { kind = \"constant\", value = 0.1 },\n  { kind = \"smooth_step\", from = 0.0, to = 0.2, start = 2.0, duration = 3.0 },\n  { kind = \"polynomial\", coefficients = [0.0, 0.001] },\n]\n\n[unused]";
    let file = scenario_file(dir.path(), "[reference]", reference);
    let text = std::fs::read_to_string(&file).expect("text");
    // Drop the sinusoid's keys, now under a table that does not exist.
    let cut = text.find("[unused]").expect("marker");
    let rest = &text[cut..];
    let run_at = rest.find("[run]").expect("run table");
    let text =
        format!("{}{}", &text[..cut], &rest[run_at..]).replace("t_end = 20.0", "t_end = 10.0");
    std::fs::write(&file, text).expect("written");
    let scenario = Scenario::load(&file)
        .and_then(|s| s.with_semantics(Semantics::Continuous))
        .expect("valid");
    let simulation = simulate(&scenario, &Silent).expect("runs");
    for result in &simulation.runs {
        assert!(
            result.run.summary.err_final < 1e-3,
            "{}: {:?}",
            result.name,
            result.run.summary
        );
    }
}

/// `[run] rtol` and `atol` reach the integrator: a looser tolerance changes the run, by
/// about what it allows.
#[test]
fn tolerances_reach_the_integrator() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = |extra: &str| {
        let file = scenario_file(dir.path(), "xi = 1000.0", &format!("xi = 1000.0\n{extra}"));
        let scenario = Scenario::load(&file)
            .and_then(|s| s.with_semantics(Semantics::Continuous))
            .expect("valid");
        simulate(&scenario, &Silent).expect("runs")
    };
    let tight = run("");
    let loose = run("rtol = 1e-6\natol = 1e-9");
    for (t, l) in tight.runs.iter().zip(&loose.runs) {
        let (a, b) = (t.run.summary.iae, l.run.summary.iae);
        assert_ne!(a, b, "{}: the tolerance is used", t.name);
        assert!((a - b).abs() <= 1e-4 * a, "{}: {a} vs {b}", t.name);
    }
}

/// `[run] record_every`: 1 keeps every sample in the trace, and a count out of range is
/// refused naming the key.
#[test]
fn record_every_sets_the_traces_density_and_is_checked() {
    let dir = tempfile::tempdir().expect("temp dir");
    scenario_file(
        dir.path(),
        SHORT.0,
        &format!("{}\nrecord_every = 1", SHORT.1),
    );
    let output = common::run_in(
        dir.path(),
        &["simulate", "case.toml", "--out", "out", "--quiet"],
        "",
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("out/C1.csv")).expect("the trace");
    // A header, 2000 samples of 1 ms and the run's end.
    assert_eq!(csv.lines().count(), 1 + 2000 + 1);
    for bad in ["record_every = 0", "record_every = 1000001"] {
        refused(
            SHORT.0,
            &format!("{}\n{bad}", SHORT.1),
            &["`run.record_every`", "must be 1 to 1000000"],
        );
    }
    refused(
        "t_end = 20.0",
        "t_end = 2000.0\nrecord_every = 1",
        &["records, more than 1000000"],
    );
}
