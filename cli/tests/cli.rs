//! The `backstep` command's contracts: `expand`, `expand --stats`, `eval`, and its errors.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn backstep(args: &[&str], stdin: &str) -> Output {
    common::run_in(&root(), args, stdin)
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).expect("utf-8")
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).expect("utf-8")
}

/// A CasADi fixture of `tests/casadi/`.
fn casadi_fixture(stem: &str) -> Value {
    let path = root().join(format!("tests/casadi/{stem}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json")
}

/// A result field as numbers: a vector's entries, or a scalar alone.
fn numbers(value: &Value) -> Vec<f64> {
    match value {
        Value::Array(a) => a.iter().map(|v| v.as_f64().expect("number")).collect(),
        v => vec![v.as_f64().expect("number")],
    }
}

/// Runs `eval` on the fixture's points and checks each result against the fixture's
/// values to 1e-10 relative. `points` are the fixture's points as sent.
fn assert_eval_matches(stem: &str, mode: &str, points: Vec<Value>, expected: Vec<&Value>) {
    let out = backstep(
        &["eval", &format!("specs/{stem}.toml"), "--mode", mode],
        &Value::Array(points).to_string(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let results: Value = serde_json::from_str(&stdout(&out)).expect("eval prints JSON");
    let results = results.as_array().expect("an array");
    assert_eq!(results.len(), expected.len(), "one result per point");
    for (i, (got, want)) in results.iter().zip(expected).enumerate() {
        let mut keys: Vec<&str> = got
            .as_object()
            .expect("object")
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort();
        // An adaptive spec's results add the update law.
        let mut contract = vec!["eta", "eta_dot", "phi", "rho", "uc", "v", "v_dot"];
        if want.get("theta_hat_dot").is_some() {
            contract.push("theta_hat_dot");
            contract.sort_unstable();
        }
        assert_eq!(keys, contract, "the result contract");
        for key in keys {
            let (g, w) = (numbers(&got[key]), numbers(&want[key]));
            assert_eq!(g.len(), w.len(), "{stem} point {i} {key}");
            for (g, w) in g.iter().zip(&w) {
                assert!(
                    (g - w).abs() <= 1e-10 * g.abs().max(w.abs()),
                    "{stem} {mode} point {i} {key}: {g} vs {w}"
                );
            }
        }
    }
}

#[test]
fn expand_prints_formatted_rust_for_the_plant() {
    let out = backstep(&["expand", "specs/paper.toml"], "");
    assert!(out.status.success(), "{}", stderr(&out));
    let code = stdout(&out);
    let file: syn::File = syn::parse_str(&code).expect("expand prints valid Rust");
    assert!(
        file.items.len() >= 4,
        "struct, Default, Plant and TrackingLaw"
    );
    assert!(code.contains("impl ::backstep::runtime::Plant<2> for Paper"));
    assert!(code.contains("impl ::backstep::runtime::TrackingLaw<2> for Paper"));
    assert_eq!(
        code,
        prettyplease::unparse(&file),
        "the output is prettyplease-formatted"
    );
}

/// An adaptive spec's `--stats` adds both adaptive laws, with the update law's rows, and
/// each adaptive law costs more than its known twin (it holds it, plus the tuning terms).
#[test]
fn expand_stats_of_an_adaptive_spec_reports_the_adaptive_laws() {
    let out = backstep(&["expand", "specs/paper_adaptive.toml", "--stats"], "");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let sections: Vec<&str> = text.split("\n\n").collect();
    let whole = |title: &str| -> usize {
        let section = sections
            .iter()
            .find(|s| s.starts_with(&format!("{title}\n")))
            .unwrap_or_else(|| panic!("no section `{title}` in\n{text}"));
        let line = section
            .lines()
            .find(|l| l.starts_with("(whole law)"))
            .expect("a total");
        line.split_whitespace()
            .nth(2)
            .and_then(|n| n.parse().ok())
            .expect("a count")
    };
    for law in ["tracking", "constrained"] {
        let known = whole(&format!("{law} law"));
        let adaptive = whole(&format!("adaptive {law} law"));
        assert!(
            adaptive > known,
            "{law}: adaptive {adaptive}, known {known}"
        );
        let section = sections
            .iter()
            .find(|s| s.starts_with(&format!("adaptive {law} law\n")))
            .expect("the section");
        for k in 1..=3 {
            assert!(
                section
                    .lines()
                    .any(|l| l.starts_with(&format!("theta_hat_dot_{k} "))),
                "no theta_hat_dot_{k} in\n{section}"
            );
        }
    }
}

#[test]
fn expand_stats_reports_every_signal() {
    let out = backstep(&["expand", "specs/paper.toml", "--stats"], "");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    for signal in [
        "phi_1",
        "phi_2",
        "eta_1",
        "eta_2",
        "eta_dot_1",
        "eta_dot_2",
        "rho",
        "h",
        "u_c",
        "v",
        "v_dot",
    ] {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(signal))
            .unwrap_or_else(|| panic!("no line for {signal} in\n{text}"));
        // The row is the signal, its operations, and its cost in multiplications.
        let mut columns = line.split_whitespace().skip(1);
        let count: usize = columns
            .next()
            .and_then(|n| n.parse().ok())
            .expect("a count");
        let cost: f64 = columns.next().and_then(|n| n.parse().ok()).expect("a cost");
        assert!(cost >= count as f64, "{signal}: a cost below its count");
        assert!(
            count > 0 || signal == "phi_1",
            "{signal} has {count} operations"
        );
    }
}

/// `eval` against the CasADi fixture: the contract's fields, to 1e-10 relative.
#[test]
fn eval_tracking_matches_the_casadi_fixture() {
    for stem in ["paper", "first_order", "fourth_order"] {
        let fixture = casadi_fixture(stem);
        let fixture_points = fixture["points"].as_array().expect("points");
        let mut points: Vec<Value> = fixture_points.iter().map(|p| p["point"].clone()).collect();
        // The constrained fields are accepted and ignored in tracking mode.
        let n = points[0]["x"].as_array().expect("x").len();
        for p in &mut points {
            p["lo"] = serde_json::json!(vec![-1.0; n + 2]);
            p["hi"] = serde_json::json!(vec![1.0; n + 2]);
            p["delta"] = serde_json::json!(1.0);
        }
        assert_eval_matches(
            stem,
            "tracking",
            points,
            fixture_points.iter().map(|p| &p["tracking"]).collect(),
        );
    }
}

/// `eval` of an adaptive spec: each point's theta_hat and Gamma in, theta_hat' out, both
/// laws held to CasADi's derivation of the tuning functions.
#[test]
fn eval_of_an_adaptive_spec_matches_the_casadi_fixture() {
    for stem in [
        "first_order_adaptive",
        "paper_adaptive",
        "sixth_order_adaptive",
    ] {
        let fixture = casadi_fixture(stem);
        for (mode, key, law) in [
            ("tracking", "adaptive_points", "tracking"),
            ("constrained", "adaptive_constrained_points", "constrained"),
        ] {
            let fixture_points = fixture[key].as_array().expect("adaptive points");
            let points: Vec<Value> = fixture_points.iter().map(|p| p["point"].clone()).collect();
            assert!(points.iter().all(|p| p.get("adaptation").is_some()));
            assert_eval_matches(
                stem,
                mode,
                points,
                fixture_points.iter().map(|p| &p[law]).collect(),
            );
        }
    }
}

/// An adaptive point's estimates and gains are checked where they enter: Gamma is
/// required and >= 0, each vector has one entry per unknown, and a spec without unknowns
/// refuses both.
#[test]
fn eval_checks_the_estimates_and_the_adaptation_gains() {
    let point = |extra: &str| {
        format!(
            r#"[{{"x": [0.1, 0.0], "u": 0.1, "yd": [0, 0, 0, 0], "k": [1, 1, 1], "p1": 1, "p2": 1, "umin": -1, "umax": 1{extra}}}]"#
        )
    };
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "paper_adaptive",
            "",
            &["point 0", "needs `adaptation`", "3 values >= 0"],
        ),
        (
            "paper_adaptive",
            r#", "adaptation": [1, -1, 0]"#,
            &["point 0", "adaptation gain gamma_2 = -1", ">= 0"],
        ),
        (
            "paper_adaptive",
            r#", "adaptation": [1, 1]"#,
            &["`adaptation` has 2 entries", "needs 3"],
        ),
        (
            "paper_adaptive",
            r#", "adaptation": [1, 1, 1], "theta_hat": [0.1]"#,
            &["`theta_hat` has 1 entries", "needs 3"],
        ),
        (
            "paper",
            r#", "adaptation": [1]"#,
            &["lists no unknown parameters", "`adaptation`"],
        ),
        (
            "paper",
            r#", "theta_hat": [0.1]"#,
            &["lists no unknown parameters", "`theta_hat`"],
        ),
    ];
    for (stem, extra, needles) in cases {
        let out = backstep(&["eval", &format!("specs/{stem}.toml")], &point(extra));
        assert!(!out.status.success(), "{stem} {extra}");
        assert!(out.stdout.is_empty(), "a refused batch prints no results");
        let err = stderr(&out);
        for needle in *needles {
            assert!(
                err.contains(needle),
                "{stem} {extra}: expected `{needle}` in: {err}"
            );
        }
    }
    // theta_hat defaults to the nominal values: the same answer as giving them.
    let given = backstep(
        &["eval", "specs/paper_adaptive.toml"],
        &point(r#", "adaptation": [0.5, 1, 2], "theta_hat": [0.1, 0.1, 0.2]"#),
    );
    let defaulted = backstep(
        &["eval", "specs/paper_adaptive.toml"],
        &point(r#", "adaptation": [0.5, 1, 2]"#),
    );
    assert!(given.status.success() && defaulted.status.success());
    assert_eq!(stdout(&given), stdout(&defaulted));
}

/// Writes a spec with `unknown` and the given `[params]` and `[dynamics]` and returns what
/// `expand` says.
fn unknown_error(unknown: &str, params: &str, dynamics: &str) -> String {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        format!("name = \"Bad\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\nunknown = {unknown}\n[params]\n{params}\n[dynamics]\n{dynamics}\n"),
    )
    .expect("written");
    let out = backstep(&["expand", path.to_str().expect("utf-8 path")], "");
    assert!(!out.status.success(), "a bad spec must fail: {unknown}");
    assert!(out.stdout.is_empty(), "no code is printed for a bad spec");
    stderr(&out)
}

#[test]
fn each_mistake_in_unknown_is_an_error_naming_the_key_and_its_line() {
    let linear = "x1 = \"a * x1 + x2\"\nx2 = \"b * x2 + u\"";
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            r#"["q"]"#,
            "a = 1.0",
            linear,
            &[
                "`unknown` (line 4)",
                "`q` is not a parameter",
                "the parameters are a",
            ],
        ),
        (
            r#"["a", "a"]"#,
            "a = 1.0\nb = 2.0",
            linear,
            &["`unknown` (line 4)", "`a` is listed twice"],
        ),
        (
            r#"["a"]"#,
            "a = 1.0",
            "x1 = \"a * a * x1 + x2\"\nx2 = \"u\"",
            &[
                "`unknown` (line 4)",
                "not linear in the unknowns",
                "depends on `a`",
            ],
        ),
        (
            r#"["a", "b"]"#,
            "a = 1.0\nb = 2.0",
            "x1 = \"a * b * x1 + x2\"\nx2 = \"u\"",
            &["not linear in the unknowns", "`b`"],
        ),
        (
            r#"["a"]"#,
            "a = 1.0",
            "x1 = \"(1.0 + a) * x2\"\nx2 = \"u\"",
            &["`a` enters g_1", "divides by g_i"],
        ),
        (
            r#"["a"]"#,
            "a = 1.0",
            "x1 = \"x1 + x2\"\nx2 = \"x1.sin() + (2.0 + a.cos()) * u\"",
            &["`a` enters g_2"],
        ),
        (
            r#"["a", "b", "c", "d", "e", "f", "g", "h", "i"]"#,
            "a = 1.0\nb = 1.0\nc = 1.0\nd = 1.0\ne = 1.0\nf = 1.0\ng = 1.0\nh = 1.0\ni = 1.0",
            linear,
            &["9 unknown parameters are listed, more than 8, the limit"],
        ),
        (r#"["1a"]"#, "a = 1.0", linear, &["`unknown[0]` (line 4)"]),
        (
            r#"["c"]"#,
            "a = 1.0\nb = 2.0\nc = 3.0",
            linear,
            &[
                "`unknown` (line 4)",
                "`c` appears in no equation of the dynamics",
                "remove it from `unknown`",
            ],
        ),
    ];
    for (unknown, params, dynamics, needles) in cases {
        let err = unknown_error(unknown, params, dynamics);
        assert!(
            err.contains("bad.toml"),
            "the message names the file: {err}"
        );
        for needle in *needles {
            assert!(
                err.contains(needle),
                "{unknown}: expected `{needle}` in: {err}"
            );
        }
    }
}

#[test]
fn eval_rejects_a_point_of_the_wrong_size_naming_it() {
    let point = r#"[{"x": [0.1], "u": 0.0, "yd": [0, 0, 0, 0], "k": [1, 1, 1], "p1": 1, "p2": 1, "umin": -1, "umax": 1}]"#;
    let out = backstep(&["eval", "specs/paper.toml", "--mode", "tracking"], point);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("point 0") && err.contains("`x` has 1 entries"),
        "{err}"
    );
}

#[test]
fn eval_rejects_input_that_is_not_json() {
    let out = backstep(
        &["eval", "specs/paper.toml", "--mode", "tracking"],
        "not json",
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("not a JSON array of points"));
}

#[test]
fn a_missing_spec_file_is_named() {
    let out = backstep(&["expand", "specs/none.toml"], "");
    assert!(!out.status.success());
    assert!(stderr(&out).contains("cannot read specs/none.toml"));
}

/// Writes a spec with the given `[dynamics]` (and states) and returns what `expand` says.
fn expand_error(states: &str, dynamics: &str) -> String {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        format!("name = \"Bad\"\nstates = {states}\ninput = \"u\"\n[params]\na = 1.0\n[dynamics]\n{dynamics}\n"),
    )
    .expect("written");
    let out = backstep(&["expand", path.to_str().expect("utf-8 path")], "");
    assert!(!out.status.success(), "a bad spec must fail: {dynamics}");
    assert!(out.stdout.is_empty(), "no code is printed for a bad spec");
    stderr(&out)
}

#[test]
fn each_spec_mistake_is_an_error_naming_the_state_and_the_culprit() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            r#"["x1", "x2"]"#,
            r#"x1 = "x2""#,
            &["state x2 has no dynamics"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"q * x1 + x2\"\nx2 = \"u\"",
            &["dynamics of x1", "unknown identifier `q`"],
        ),
        (
            r#"["x1", "x2", "x3"]"#,
            "x1 = \"x3 + x2\"\nx2 = \"x3\"\nx3 = \"u\"",
            &["dynamics of x1", "state x3"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x2 + u\"\nx2 = \"u\"",
            &["dynamics of x1", "the input u"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x2.powi(2)\"\nx2 = \"u\"",
            &["dynamics of x1", "not affine in x2"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x1.sin()\"\nx2 = \"u\"",
            &["dynamics of x1", "g_1 is identically zero"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x2 +\"\nx2 = \"u\"",
            &["dynamics of x1", "not a valid Rust expression"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x1.abs() + x2\"\nx2 = \"u\"",
            &["dynamics of x1", "`abs` is not smooth"],
        ),
        (
            r#"["x1"]"#,
            "x1 = \"u\"\nx9 = \"u\"",
            &["`x9` has dynamics but is not a state"],
        ),
        (
            r#"["x1", "x2"]"#,
            "x1 = \"x2 + x1 / 0.0\"\nx2 = \"u\"",
            &["dynamics of x1", "evaluates to inf"],
        ),
    ];
    for (states, dynamics, needles) in cases {
        let err = expand_error(states, dynamics);
        assert!(err.starts_with("error: "), "{err}");
        assert!(
            err.contains("bad.toml"),
            "the message names the file: {err}"
        );
        for needle in *needles {
            assert!(err.contains(needle), "expected `{needle}` in: {err}");
        }
    }
}

#[test]
fn a_spec_that_is_not_toml_is_reported_with_its_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("broken.toml");
    std::fs::write(&path, "name = \"P\"\nstates = [\"x1\"\n").expect("written");
    let out = backstep(&["expand", path.to_str().expect("utf-8")], "");
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("not a valid spec file") && err.contains("line"),
        "{err}"
    );
}

/// `eval --mode constrained` against the CasADi constrained fixture: `v` is W, `v_dot` is W'.
#[test]
fn eval_constrained_matches_the_casadi_fixture() {
    for stem in ["paper", "third_order"] {
        let fixture = casadi_fixture(stem);
        let fixture_points = fixture["constrained_points"]
            .as_array()
            .expect("constrained points");
        let points: Vec<Value> = fixture_points.iter().map(|p| p["point"].clone()).collect();
        assert_eval_matches(
            stem,
            "constrained",
            points,
            fixture_points.iter().map(|p| &p["constrained"]).collect(),
        );
    }
}

#[test]
fn eval_constrained_needs_the_bounds_and_delta() {
    let point = r#"[{"x": [0.1, 0], "u": 0.0, "yd": [0, 0, 0, 0], "k": [1, 1, 1], "p1": 1, "p2": 1, "umin": -1, "umax": 1}]"#;
    let out = backstep(
        &["eval", "specs/paper.toml", "--mode", "constrained"],
        point,
    );
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("point 0") && err.contains("`lo`"), "{err}");
    let point = r#"[{"x": [0.1, 0], "u": 0.0, "yd": [0, 0, 0, 0], "lo": [-1, 0, 0, 0], "hi": [1, 0, 0, 0], "k": [1, 1, 1], "p1": 1, "p2": 1, "umin": -1, "umax": 1}]"#;
    let out = backstep(
        &["eval", "specs/paper.toml", "--mode", "constrained"],
        point,
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("`delta`"), "{}", stderr(&out));
}

#[test]
fn a_barrier_exponent_below_the_papers_condition_is_noted() {
    let out = backstep(&["expand", "specs/fourth_order.toml", "--stats"], "");
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("2r >= n does not hold"),
        "{}",
        stderr(&out)
    );
    let out = backstep(&["expand", "specs/paper.toml", "--stats"], "");
    assert!(
        stderr(&out).is_empty(),
        "no note when 2r >= n: {}",
        stderr(&out)
    );
    assert!(stdout(&out).contains("constrained law"));
}

/// `eval` without `--mode` evaluates the tracking law, as the library does.
#[test]
fn eval_defaults_to_the_tracking_law() {
    let fixture = casadi_fixture("paper");
    let points: Vec<Value> = fixture["points"]
        .as_array()
        .expect("points")
        .iter()
        .map(|p| p["point"].clone())
        .collect();
    let input = Value::Array(points).to_string();
    let plain = backstep(&["eval", "specs/paper.toml"], &input);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let tracking = backstep(&["eval", "specs/paper.toml", "--mode", "tracking"], &input);
    assert!(tracking.status.success(), "{}", stderr(&tracking));
    assert_eq!(stdout(&plain), stdout(&tracking));
    assert!(stdout(&plain).starts_with("[{"), "{}", stdout(&plain));
}

/// `expand --lang c` writes the header and the source into `--out`, and refuses a bad spec,
/// an unknown float type, an `--out` that is a file, or a missing `--out`, writing nothing.
#[test]
fn expand_lang_c_writes_two_files_or_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("c");
    let output = backstep(
        &[
            "expand",
            "specs/paper.toml",
            "--lang",
            "c",
            "--float",
            "f32",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        "",
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let header = std::fs::read_to_string(out.join("paper.h")).expect("paper.h");
    assert!(header.contains("x1' = a * x1.powi(2) + x2"), "{header}");
    assert!(header.contains("Float type: float."), "{header}");
    assert!(out.join("paper.c").is_file());
    let names: Vec<String> = std::fs::read_dir(&out)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "no staging left behind: {names:?}");

    let file = dir.path().join("a-file");
    std::fs::write(&file, "").expect("file");
    let broken = dir.path().join("broken.toml");
    std::fs::write(
        &broken,
        "name = \"P\"\nstates = [\"x1\"]\ninput = \"u\"\n[dynamics]\nx1 = \"abs(x1) * u\"\n",
    )
    .expect("spec");
    let fresh = dir.path().join("fresh");
    for (args, needle) in [
        (
            vec![
                "expand",
                "specs/paper.toml",
                "--lang",
                "c",
                "--out",
                file.to_str().expect("utf-8"),
            ],
            "is a file",
        ),
        (
            vec![
                "expand",
                "specs/paper.toml",
                "--lang",
                "c",
                "--float",
                "f16",
                "--out",
                fresh.to_str().expect("utf-8"),
            ],
            "f16",
        ),
        (vec!["expand", "specs/paper.toml", "--lang", "c"], "--out"),
        (
            vec![
                "expand",
                broken.to_str().expect("utf-8"),
                "--lang",
                "c",
                "--out",
                fresh.to_str().expect("utf-8"),
            ],
            "broken.toml",
        ),
    ] {
        let output = backstep(&args, "");
        assert!(!output.status.success(), "{args:?} was accepted");
        assert!(
            stderr(&output).contains(needle),
            "{args:?}: {}",
            stderr(&output)
        );
        assert!(!fresh.exists(), "{args:?} wrote something");
    }
}
