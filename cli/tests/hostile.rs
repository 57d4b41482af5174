//! The CLI against hostile input: every category of the hostile-input issue ends in a clear
//! error that names the culprit and a non-zero exit, never a crash, a hang or NaN.

mod common;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn backstep(dir: &Path, args: &[&str], stdin: &str) -> Output {
    common::run_in(dir, args, stdin)
}

/// A two-state spec with `x1`'s right-hand side and extra top-level lines.
fn spec(rhs1: &str, extra: &str) -> String {
    format!(
        "name = \"P\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n{extra}\n[dynamics]\nx1 = \"{rhs1}\"\nx2 = \"u\"\n"
    )
}

/// Runs `expand` on a spec text and returns (exit success, stderr).
fn expand(text: &str) -> (bool, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("p.toml"), text).expect("spec written");
    let out = backstep(dir.path(), &["expand", "p.toml"], "");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts that a spec is refused with a message containing every one of `needles`, and that
/// the process neither panicked nor overflowed its stack.
fn refused(text: &str, needles: &[&str]) {
    let (ok, err) = expand(text);
    assert!(!ok, "accepted; stderr: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("overflow"),
        "crashed: {err}"
    );
    assert!(err.contains("p.toml"), "the message names the file: {err}");
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` missing from: {err}");
    }
}

#[test]
fn deep_or_large_expressions_are_refused_at_a_documented_limit() {
    // The examples: 3,600 parentheses, 2,250 chained calls, a flat sum of 20,000.
    let parens = format!("{}x1{} + x2", "(".repeat(3600), ")".repeat(3600));
    refused(&spec(&parens, ""), &["x1", "128 deep"]);
    let chain = format!("x1{} + x2", ".sin()".repeat(2250));
    refused(&spec(&chain, ""), &["x1", "128 method calls"]);
    let sum = format!("{} + x2", vec!["x1"; 20_000].join(" + "));
    refused(&spec(&sum, ""), &["x1", "10000 tokens"]);
    let minus = format!("{}x1 + x2", "- ".repeat(3000));
    refused(&spec(&minus, ""), &["x1", "operators in a row"]);
}

#[test]
fn an_expression_just_within_the_limits_designs() {
    // 120 parentheses, 100 chained calls and a sum of 2,000 terms: deep, but allowed.
    let deep = format!(
        "{}x1{} + {} + x1{} + x2",
        "(".repeat(120),
        ")".repeat(120),
        (0..2000)
            .map(|i| format!("{}.0 * x1", i % 7 + 1))
            .collect::<Vec<_>>()
            .join(" + "),
        ".tanh()".repeat(100)
    );
    let (ok, err) = expand(&spec(&deep, ""));
    assert!(ok, "{err}");
}

#[test]
fn a_design_too_large_is_refused_by_its_order() {
    let n = 200;
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut text = format!(
        "name = \"C\"\nstates = [{}]\ninput = \"u\"\n[dynamics]\n",
        states.join(", ")
    );
    for i in 1..n {
        text.push_str(&format!("x{i} = \"x{}\"\n", i + 1));
    }
    text.push_str(&format!("x{n} = \"u\"\n"));
    refused(&text, &["200 states", "32"]);
}

#[test]
fn out_of_range_integers_are_refused_not_wrapped() {
    refused(
        &spec("x1 + x2", "r = 4294967295"),
        &["`r`", "line 4", "1 to 32"],
    );
    refused(&spec("x1 + x2", "r = 1073741824"), &["`r`", "1 to 32"]);
    refused(&spec("x1 + x2", "r = 1.5"), &["`r`"]);
    refused(&spec("x1.powi(-2147483647) + x2", ""), &["x1", "1024"]);
    refused(&spec("x1.powi(-2147483648) + x2", ""), &["x1", "1024"]);
    refused(&spec("x1.powi(-2).powi(1073741824) + x2", ""), &["1024"]);
}

#[test]
fn non_finite_or_out_of_range_values_are_refused() {
    refused(
        &spec("a * x1 + x2", "[params]\na = nan"),
        &["`a`", "line 5", "finite"],
    );
    refused(
        &spec("a * x1 + x2", "[params]\na = inf"),
        &["`a`", "finite"],
    );
    refused(
        &spec("x1 + x2", "gamma = 1e-300"),
        &["gamma = 1e-300", "[0.5, 64]"],
    );
    refused(&spec("x1 + x2", "gamma = nan"), &["gamma"]);
}

#[test]
fn names_that_cannot_be_rust_names_are_refused_with_the_reason() {
    let keyword = "name = \"P\"\nstates = [\"type\", \"x2\"]\ninput = \"u\"\n[dynamics]\ntype = \"x2\"\nx2 = \"u\"\n";
    refused(keyword, &["`type` is a Rust keyword"]);
    for word in ["self", "Self", "crate", "super"] {
        let text = format!(
            "name = \"P\"\nstates = [\"x1\"]\ninput = \"{word}\"\n[dynamics]\nx1 = \"{word}\"\n"
        );
        refused(&text, &[&format!("`{word}`")]);
    }
    for name in ["f64", "Default", "Option"] {
        let text = format!(
            "name = \"{name}\"\nstates = [\"x1\"]\ninput = \"u\"\n[dynamics]\nx1 = \"u\"\n"
        );
        refused(&text, &["`name`", "type the generated code uses"]);
    }
    refused(
        &spec(&format!("1.{} * x1 + x2", "0".repeat(5000)), ""),
        &["literal", "64"],
    );
}

/// Runs `eval` with one point on the paper spec and returns (success, stdout, stderr).
fn eval_paper(mode: &str, points: &str) -> (bool, String, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = backstep(&root, &["eval", "specs/paper.toml", "--mode", mode], points);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A paper-plant point with one field replaced.
fn point(field: &str, value: &str) -> String {
    let mut fields = vec![
        ("x", "[0.1, 0.0]"),
        ("u", "0.0"),
        ("yd", "[0.2, 0.3, 0.0, -0.3]"),
        ("lo", "[-0.5, 0.0, 0.0, 0.0]"),
        ("hi", "[0.6, 0.0, 0.0, 0.0]"),
        ("delta", "1.0"),
        ("k", "[2.0, 2.0, 2.0]"),
        ("p1", "100.0"),
        ("p2", "0.1"),
        ("umin", "-0.5"),
        ("umax", "0.75"),
    ];
    for entry in &mut fields {
        if entry.0 == field {
            entry.1 = value;
        }
    }
    let body: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    format!("{{{}}}", body.join(", "))
}

#[test]
fn eval_refuses_every_point_outside_the_domain_by_its_index() {
    let good = point("u", "0.0");
    let cases: [(&str, &str, &str, &str); 13] = [
        ("tracking", "u", "0.75", "h(u)"),
        ("tracking", "u", "-0.9", "h(u)"),
        ("tracking", "umin", "0.5", "u_min"),
        ("tracking", "umax", "-0.1", "u_max"),
        ("tracking", "p1", "0.0", "p1"),
        ("tracking", "p2", "-0.1", "p2"),
        ("tracking", "k", "[2.0, -2.0, 2.0]", "k_2"),
        ("tracking", "x", "[1e100, 0.0]", "numeric range"),
        ("tracking", "x", "[1e308, 0.0]", "g_2"),
        ("constrained", "x", "[0.7, 0.0]", "y_lo < y < y_hi"),
        (
            "constrained",
            "hi",
            "[-0.6, 0.0, 0.0, 0.0]",
            "y_lo < y_d < y_hi",
        ),
        (
            "constrained",
            "yd",
            "[0.65, 0.3, 0.0, -0.3]",
            "y_lo < y_d < y_hi",
        ),
        ("constrained", "delta", "0.0", "delta"),
    ];
    for (mode, field, value, culprit) in cases {
        let points = format!("[{good}, {}]", point(field, value));
        let (ok, out, err) = eval_paper(mode, &points);
        assert!(!ok, "{mode} {field} = {value} accepted: {out}");
        assert!(out.is_empty(), "nothing is written: {out}");
        assert!(
            err.contains("point 1:") && !err.contains("point 0:"),
            "names the bad point only: {err}"
        );
        assert!(
            err.contains(culprit),
            "{field} = {value}: `{culprit}` missing from {err}"
        );
        assert!(err.contains("1 of 2 points"), "{err}");
    }
    // The good point alone is answered, with finite numbers.
    let (ok, out, err) = eval_paper("tracking", &format!("[{good}]"));
    assert!(ok, "{err}");
    assert!(!out.contains("null") && !out.contains("NaN"), "{out}");
}

#[test]
fn eval_refuses_a_point_where_an_input_gain_vanishes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = "name = \"S\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"x1 * x2\"\nx2 = \"u\"\n";
    std::fs::write(dir.path().join("s.toml"), text).expect("spec written");
    let at = |x1: &str| {
        format!(
            "[{{\"x\": [{x1}, 0.0], \"u\": 0.0, \"yd\": [0.2, 0.3, 0.0, -0.3], \"k\": [2.0, 2.0, 2.0], \"p1\": 100.0, \"p2\": 0.1, \"umin\": -0.5, \"umax\": 0.75}}]"
        )
    };
    let out = backstep(
        dir.path(),
        &["eval", "s.toml", "--mode", "tracking"],
        &at("0.0"),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("point 0: ") && err.contains("g_1"),
        "{err}"
    );
    let out = backstep(
        dir.path(),
        &["eval", "s.toml", "--mode", "tracking"],
        &at("0.5"),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_closed_pipe_ends_expand_quietly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut child = Command::new(env!("CARGO_BIN_EXE_backstep"))
        .args(["expand", "specs/sixth_order.toml"])
        .current_dir(&root)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("backstep starts");
    // Read one byte, then close the pipe while the command still has most of its output.
    let mut stdout = child.stdout.take().expect("stdout");
    let mut first = [0u8; 1];
    stdout.read_exact(&mut first).expect("some output");
    drop(stdout);
    let out = child.wait_with_output().expect("finishes");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {err}", out.status);
    assert!(!err.contains("panicked") && !err.contains("error"), "{err}");
}
