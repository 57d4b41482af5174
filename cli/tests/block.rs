//! `backstep` on block plants (several inputs, docs/mimo.md): `eval`'s contract against the
//! CasADi fixtures, every refusal of a block spec with its key and line, and the commands
//! that do not take block plants yet saying so and writing nothing.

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

fn text(bytes: &[u8]) -> String {
    String::from_utf8(bytes.to_vec()).expect("utf-8")
}

/// The spec of a block fixture: the shipped file, with the fixture's `unbounded` outputs
/// (if any) added as the spec key, in a file of `dir`.
fn fixture_spec(fixture: &Value, dir: &Path) -> String {
    let shipped = fixture["spec"]
        .as_str()
        .expect("the fixture names its spec");
    let Some(unbounded) = fixture.get("unbounded") else {
        return shipped.to_owned();
    };
    let text = std::fs::read_to_string(root().join(shipped)).expect("spec");
    let path = dir.join(Path::new(shipped).file_name().expect("a file"));
    std::fs::write(&path, with_unbounded(&text, unbounded)).expect("spec");
    path.to_str().expect("utf-8").to_owned()
}

/// A spec's text with `unbounded = [...]` after its `input` line.
fn with_unbounded(text: &str, unbounded: &Value) -> String {
    let key = format!("unbounded = {unbounded}");
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let input = lines
        .iter()
        .position(|l| l.starts_with("input ="))
        .expect("an input line");
    lines.insert(input + 1, key);
    lines.join("\n") + "\n"
}

/// The block fixtures of tests/casadi/block.py: the shipped specs, and some with outputs
/// left unbounded.
const FIXTURES: [&str; 6] = [
    "arm2",
    "ship3",
    "coupled2",
    "arm2_q2_unbounded",
    "ship3_y_psi_unbounded",
    "coupled2_x1_unbounded",
];

#[test]
fn eval_of_a_block_plant_meets_the_casadi_fixtures() {
    let dir = tempfile::tempdir().expect("dir");
    for name in FIXTURES {
        let path = root().join(format!("tests/casadi/block/{name}.json"));
        let fixture: Value =
            serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
        let spec = fixture_spec(&fixture, dir.path());
        for (law, mode) in [("tracking", "tracking"), ("constrained", "constrained")] {
            let entries = fixture[format!("{law}_points")].as_array().expect("points");
            let points: Vec<Value> = entries.iter().map(|e| e["point"].clone()).collect();
            let input = serde_json::to_string(&points).expect("json");
            let output = backstep(&["eval", &spec, "--mode", mode], &input);
            assert!(
                output.status.success(),
                "{name} {law}: {}",
                text(&output.stderr)
            );
            let results: Vec<Value> = serde_json::from_slice(&output.stdout).expect("json out");
            assert_eq!(results.len(), entries.len());
            for (got, entry) in results.iter().zip(entries) {
                let want = &entry[law];
                for key in ["phi", "eta", "eta_dot", "rho", "uc", "v", "v_dot"] {
                    let flat = |v: &Value| match v {
                        Value::Array(a) => a.iter().map(|x| x.as_f64().expect("number")).collect(),
                        x => vec![x.as_f64().expect("number")],
                    };
                    let (a, b) = (flat(&got[key]), flat(&want[key]));
                    assert_eq!(a.len(), b.len(), "{name} {law} {key}");
                    for (a, b) in a.iter().zip(&b) {
                        assert!(
                            (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                            "{name} {law} {key}: {a} against {b}"
                        );
                    }
                }
                assert!(got["uc"].is_array() && got["rho"].is_array(), "{got}");
            }
        }
    }
}

/// A block spec with `edit` applied to the coupled pair, and what `backstep eval` says.
fn refusal(spec: &str) -> String {
    let dir = tempfile::tempdir().expect("dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, spec).expect("spec");
    let output = backstep(&["eval", path.to_str().expect("utf-8")], "[]");
    assert!(!output.status.success(), "refused: {spec}");
    assert!(output.stdout.is_empty(), "a refused command writes nothing");
    text(&output.stderr)
}

const PAIR: &str = r#"name = "Pair"
states = [["x1", "x2"], ["w1", "w2"]]
input = ["u1", "u2"]

[dynamics]
x1 = "x1.sin() + w1 + 0.5 * w2"
x2 = "-0.3 * w1 + w2"
w1 = "u1"
w2 = "x1 * u2"
"#;

#[test]
fn every_block_refusal_names_its_key_and_line() {
    let cases: &[(String, &[&str])] = &[
        (
            PAIR.replace(
                r#"[["x1", "x2"], ["w1", "w2"]]"#,
                r#"[["x1", "x2"], ["w1"]]"#,
            ),
            &[
                "`states` (line 2)",
                "level 2 has 1 states but level 1 has 2",
            ],
        ),
        (
            PAIR.replace(r#"["u1", "u2"]"#, r#"["u1", "u2", "u3"]"#),
            &[
                "`input` (line 3)",
                "3 inputs are named",
                "each level of `states` has 2",
            ],
        ),
        (
            PAIR.replace(
                r#"x1 = "x1.sin() + w1 + 0.5 * w2""#,
                r#"x1 = "u1 + w1 + 0.5 * w2""#,
            ),
            &[
                "[dynamics] `x1` (line 6)",
                "depend on the input u1",
                "block strict-feedback",
            ],
        ),
        (
            PAIR.replace(
                r#"x1 = "x1.sin() + w1 + 0.5 * w2""#,
                r#"x1 = "w1 * w2 + w1""#,
            ),
            &[
                "[dynamics] `x1` (line 6)",
                "not affine in w1 and w2 together",
            ],
        ),
        (
            PAIR.replace(r#"x2 = "-0.3 * w1 + w2""#, r#"x2 = "x1.cos()""#),
            &[
                "row 2 of G_1 ([dynamics], lines 6, 7) is identically zero",
                "x2 depend on none of w1, w2",
            ],
        ),
        (
            PAIR.replace(r#"x1 = "x1.sin() + w1 + 0.5 * w2""#, r#"x1 = "w1""#)
                .replace(r#"x2 = "-0.3 * w1 + w2""#, r#"x2 = "2.0 * w1""#),
            &["column 2 of G_1", "no equation of x1, x2 depends on w2"],
        ),
        (
            PAIR.replace(
                r#"x2 = "-0.3 * w1 + w2""#,
                r#"x2 = "x1.sin() + w1 + 0.5 * w2""#,
            ),
            &["G_1 ([dynamics], lines 6, 7) is identically singular"],
        ),
        (
            format!(
                "{PAIR}\n[mass]\nlevel = 3\nmatrix = [[\"1.0\", \"0.0\"], [\"0.0\", \"1.0\"]]\n"
            ),
            &[
                "`mass.level` (line 12)",
                "names no level of the plant, which has 2",
            ],
        ),
        (
            format!("{PAIR}\n[mass]\nlevel = 2\nmatrix = [[\"1.0\", \"0.0\"]]\n"),
            &["`mass.matrix` (line 13)", "a mass matrix is square"],
        ),
        (
            format!("{PAIR}\n[mass]\nlevel = 2\nmatrix = [[\"1.0\", \"x1\"], [\"1.0\", \"x1\"]]\n"),
            &["the mass matrix of level 2 (`mass` (line 12)) is identically singular"],
        ),
        (
            format!(
                "{PAIR}\n[mass]\nlevel = 1\nmatrix = [[\"1.0\", \"w1\"], [\"0.0\", \"1.0\"]]\n"
            ),
            &["`mass.matrix[0][1]`", "depends on w1 of level 2"],
        ),
        (
            PAIR.replace("[dynamics]", "unbounded = [\"w1\"]\n\n[dynamics]"),
            &[
                "`unbounded` (line 5)",
                "`w1` is a state of a later level, not an output",
                "`x1`, `x2`",
            ],
        ),
        (
            PAIR.replace("[dynamics]", "unbounded = [\"z\"]\n\n[dynamics]"),
            &["`unbounded` (line 5)", "`z` is not a state of the plant"],
        ),
        (
            PAIR.replace("[dynamics]", "unbounded = [\"x2\", \"x2\"]\n\n[dynamics]"),
            &["`unbounded` (line 5)", "`x2` is listed twice"],
        ),
        (
            PAIR.replace("[dynamics]", "unbounded = [\"x1\", \"x2\"]\n\n[dynamics]"),
            &[
                "`unbounded` (line 5)",
                "every output is listed",
                "keep at least one output bounded",
            ],
        ),
        (
            PAIR.replace("[dynamics]", "unbounded = \"x1\"\n\n[dynamics]"),
            &["unbounded", "line 5"],
        ),
        (
            PAIR.replace(
                "[dynamics]",
                "unknown = [\"a\"]\n[params]\na = 1.0\n\n[dynamics]",
            ),
            &[
                "`unknown` (line 5)",
                "the adaptive laws take one input",
                "later step",
            ],
        ),
        (
            PAIR.replace(
                r#"[["x1", "x2"], ["w1", "w2"]]"#,
                r#"[["a1", "a2", "a3", "a4", "a5", "a6", "a7"]]"#,
            )
            .replace(
                r#"["u1", "u2"]"#,
                r#"["b1", "b2", "b3", "b4", "b5", "b6", "b7"]"#,
            ),
            &["`states` (line 2)", "7 inputs, more than 6, the limit"],
        ),
    ];
    for (spec, wanted) in cases {
        let message = refusal(spec);
        for want in *wanted {
            assert!(
                message.contains(want),
                "wanted {want:?} in:\n{message}\nfor:\n{spec}"
            );
        }
        assert!(!message.contains("panicked"), "{message}");
    }
}

#[test]
fn a_single_input_spec_lists_no_unbounded_output() {
    let text = std::fs::read_to_string(root().join("specs/paper.toml")).expect("spec");
    let message = refusal(&with_unbounded(&text, &serde_json::json!(["x1"])));
    assert!(message.contains("`unbounded`"), "{message}");
    assert!(
        message.contains("a plant of one input has one output"),
        "{message}"
    );
}

/// An unbounded output's bounds are `null` in a point, and a bounded one's are a jet: each
/// mistake refused by its key, its output, and what to write.
#[test]
fn a_block_point_gives_bounds_to_exactly_the_bounded_outputs() {
    let dir = tempfile::tempdir().expect("dir");
    let path = dir.path().join("pair.toml");
    std::fs::write(
        &path,
        PAIR.replace("[dynamics]", "unbounded = [\"x2\"]\n\n[dynamics]"),
    )
    .expect("spec");
    let point = |lo: &str, hi: &str| {
        format!(
            r#"[{{"x":[0.1,0.2,0.1,0.2],"u":[0.1,0.2],"yd":[[0,0,0,0],[0,0,0,0]],"lo":{lo},"hi":{hi},"delta":0.5,"k":[1,1,1],"p1":2,"p2":0.1,"umin":-5,"umax":5}}]"#
        )
    };
    let jet = "[-1,0,0,0]";
    let eval = |lo: String, hi: String| {
        let spec = path.to_str().expect("utf-8");
        backstep(&["eval", spec, "--mode", "constrained"], &point(&lo, &hi))
    };
    let good = eval(format!("[{jet},null]"), "[[1,0,0,0],null]".to_owned());
    assert!(good.status.success(), "{}", text(&good.stderr));
    let results: Vec<Value> = serde_json::from_slice(&good.stdout).expect("json");
    assert_eq!(results[0]["uc"].as_array().map(Vec::len), Some(2));

    let given = eval(format!("[{jet},{jet}]"), "[[1,0,0,0],null]".to_owned());
    let message = text(&given.stderr);
    assert!(!given.status.success() && given.stdout.is_empty());
    assert!(message.contains("point 0"), "{message}");
    assert!(message.contains("`lo[1]` (output x2)"), "{message}");
    assert!(message.contains("write null"), "{message}");

    let missing = eval(format!("[{jet},null]"), "[null,null]".to_owned());
    let message = text(&missing.stderr);
    assert!(!missing.status.success() && missing.stdout.is_empty());
    assert!(message.contains("`hi[0]` (output x1)"), "{message}");
    assert!(message.contains("needs its jet"), "{message}");
}

#[test]
fn the_domain_of_a_block_point_names_the_singular_matrix() {
    let dir = tempfile::tempdir().expect("dir");
    let path = dir.path().join("pair.toml");
    std::fs::write(&path, PAIR).expect("spec");
    // G_2 = diag(1, x1) is singular at x1 = 0.
    let point = r#"[{"x":[0.0,0.5,0.1,0.2],"u":[0.1,0.2],"yd":[[0,0,0,0],[0,0,0,0]],"k":[1,1,1],"p1":2,"p2":0.1,"umin":-5,"umax":5}]"#;
    let output = backstep(&["eval", path.to_str().expect("utf-8")], point);
    assert!(!output.status.success());
    let message = text(&output.stderr);
    assert!(message.contains("point 0"), "{message}");
    assert!(message.contains("G_2 is singular at x1 = 0"), "{message}");
    assert!(output.stdout.is_empty());
}

#[test]
fn expand_prints_a_block_plants_rust_and_its_c() {
    let output = backstep(&["expand", "specs/block/arm2.toml"], "");
    assert!(output.status.success(), "{}", text(&output.stderr));
    let code = text(&output.stdout);
    for item in [
        "impl ::backstep::runtime::BlockPlant<4, 2> for Arm2",
        "impl ::backstep::runtime::BlockTrackingLaw<4, 2> for Arm2",
        "impl ::backstep::runtime::BlockConstrainedLaw<4, 2> for Arm2",
        "type Jet = [[::core::primitive::f64; 4]; 2];",
        "let tau2 = input[1];",
    ] {
        assert!(code.contains(item), "{item} in the expansion");
    }

    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("c");
    let output = backstep(
        &[
            "expand",
            "specs/block/arm2.toml",
            "--lang",
            "c",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        "",
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    let header = std::fs::read_to_string(out.join("arm2.h")).expect("the header");
    for item in [
        "#define ARM2_INPUTS 2",
        "int arm2_tracking_command(const double x[ARM2_STATES], const double u[ARM2_INPUTS], const double y_d[ARM2_INPUTS * ARM2_JET_LEN], const double k[ARM2_GAIN_COUNT], const double params[], const arm2_actuator actuator[ARM2_INPUTS], double u_c[ARM2_INPUTS]);",
        "int arm2_sampled_step(",
    ] {
        assert!(header.contains(item), "{item} in the header");
    }
    assert!(out.join("arm2.c").exists());

    let stats = backstep(&["expand", "specs/block/arm2.toml", "--stats"], "");
    assert!(stats.status.success(), "{}", text(&stats.stderr));
    let table = text(&stats.stdout);
    for row in ["u_c_1", "u_c_2", "rho_1", "eta_dot_4"] {
        assert!(table.contains(row), "{row} in:\n{table}");
    }
}

/// `backstep stats` takes a block plant: its order is its levels, its command's operations
/// every input's u_c's together, and its evaluator is timed.
#[test]
fn stats_takes_a_block_plant_its_command_every_inputs() {
    let output = backstep(&["stats", "specs/block/arm2.toml", "--json"], "");
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stats: Value = serde_json::from_str(&text(&output.stdout)).expect("JSON");
    let arm = &stats[0];
    assert_eq!(arm["order"], 2, "two levels of two states");
    assert!(
        arm["evaluator_ns"].as_f64().is_some_and(|ns| ns > 0.0),
        "{arm}"
    );
    let tracking = arm["tracking"]
        .as_array()
        .expect("the tracking law's signals");
    let each: Vec<u64> = (tracking.iter())
        .filter(|row| row[0].as_str().is_some_and(|name| name.starts_with("u_c_")))
        .map(|row| row[1].as_u64().expect("a count"))
        .collect();
    assert_eq!(each.len(), 2, "{tracking:?}");
    let table = backstep(&["stats", "specs/block/arm2.toml"], "");
    let line = (text(&table.stdout).lines())
        .find(|l| l.starts_with("specs/block/arm2.toml"))
        .map(str::to_owned)
        .expect("the arm's line");
    let sum: u64 = each.iter().sum();
    assert!(
        line.split_whitespace().any(|cell| cell == sum.to_string()),
        "{sum} in {line}"
    );
}

/// A block plant's scenario simulates: a table and summary.json per output and per input,
/// a CSV column per state, input, command and reference, and the figure; the workflows
/// not built for it yet refuse it, say what takes it and write nothing.
#[test]
fn a_block_scenario_simulates_and_the_workflows_not_built_for_it_refuse_it() {
    let dir = tempfile::tempdir().expect("dir");
    let scenario = dir.path().join("arm.toml");
    let spec = root().join("specs/block/arm2.toml");
    std::fs::write(
        &scenario,
        format!(
            "spec = {:?}\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.0, 0.0, 0.0, 0.0]]\nu0 = [19.6, 4.9]\n\n[actuator]\nu_min = -40.0\nu_max = 40.0\np1 = 100.0\np2 = 0.01\n\n[reference]\nkind = \"constant\"\nvalue = 0.1\n\n[run]\nt_end = 1.0\nsemantics = \"continuous\"\n",
            spec.display().to_string()
        ),
    )
    .expect("scenario");
    let path = scenario.to_str().expect("utf-8");
    let out = dir.path().join("out");
    let output = backstep(
        &["simulate", path, "--out", out.to_str().expect("utf-8")],
        "",
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    let table = text(&output.stdout);
    assert!(table.contains("tau2") && table.contains("q2"), "{table}");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    assert_eq!(summary["outputs"], serde_json::json!(["q1", "q2"]));
    assert_eq!(summary["inputs"], serde_json::json!(["tau1", "tau2"]));
    let run = &summary["runs"][0];
    assert_eq!(run["t_final"], 1.0);
    for j in 0..2 {
        assert!(run["outputs"][j]["iae"].as_f64().expect("IAE") > 0.0);
        assert_eq!(run["inputs"][j]["u_within_bounds"], true);
        assert!(
            run["inputs"][j]["clamps"].is_null(),
            "continuous time clamps nothing"
        );
    }
    let csv = std::fs::read_to_string(out.join("run1.csv")).expect("the run's CSV");
    assert_eq!(
        csv.lines().next(),
        Some(
            "t,q1,q2,w1,w2,u.tau1,uc.tau1,uc_requested.tau1,u.tau2,uc.tau2,uc_requested.tau2,yd.q1,yd.q2,lyapunov.v"
        )
    );
    let figure = std::fs::read_to_string(out.join("figure.svg")).expect("the figure");
    assert!(figure.contains("output q2") && figure.contains("input tau1"));
    let refused = dir.path().join("refused");
    let output = backstep(
        &["certify", path, "--out", refused.to_str().expect("utf-8")],
        "",
    );
    assert!(!output.status.success(), "certify refuses a block plant");
    let message = text(&output.stderr);
    assert!(
        message.contains("`backstep simulate`, `explore` and `tune` take it"),
        "{message}"
    );
    assert!(!refused.exists(), "a refused command writes nothing");
}

/// The arm's scenario of `arm_tracking.toml`, shortened to 1.5 s and sampled at 2 ms, with a
/// sweep of `count` candidates over `vary`, and `extra` after its constraints.
fn arm_sweep(dir: &Path, count: usize, vary: &str, extra: &str) -> PathBuf {
    let shipped = std::fs::read_to_string(root().join("scenarios/arm_tracking.toml"))
        .expect("the shipped scenario");
    let spec = root().join("specs/block/arm2.toml");
    let text = shipped
        .replace(
            "\"../specs/block/arm2.toml\"",
            &format!("{:?}", spec.display().to_string()),
        )
        .replace("t_end = 10.0", "t_end = 1.5")
        .replace("ts = 0.001", "ts = 0.002")
        + &format!(
            "\n[explore]\nsampling = \"lhs\"\ncount = {count}\nseed = 3\nobjective = \"iae\"\n\n[explore.vary]\n{vary}\n\n[explore.constraints]\nu_within_bounds = true\n{extra}\n"
        );
    let path = dir.join("arm_sweep.toml");
    std::fs::write(&path, text).expect("scenario");
    path
}

/// `backstep explore` of `scenario` into `out`, which it must do: `out`, for the reading.
fn explore_into(scenario: &Path, out: &Path) -> PathBuf {
    let output = backstep(
        &[
            "explore",
            scenario.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ],
        "",
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    out.to_owned()
}

/// A sweep's rows, as `results.jsonl` in `dir` holds them.
fn sweep_rows(dir: &Path) -> Vec<Value> {
    (std::fs::read_to_string(dir.join("results.jsonl")).expect("results.jsonl"))
        .lines()
        .map(|line| serde_json::from_str(line).expect("a row"))
        .collect()
}

/// The feasible row of the smallest objective.
fn best_row(rows: &[Value]) -> &Value {
    (rows.iter())
        .filter(|r| r["feasible"] == true)
        .min_by(|a, b| {
            let objective = |r: &Value| r["objective"].as_f64().expect("an objective");
            objective(a).total_cmp(&objective(b))
        })
        .expect("a feasible candidate")
}

/// A block plant's sweep: its shards merge into the unsharded sweep's rows, bit for bit,
/// and its best candidate's objective is the worst output's IAE over the runs that
/// `backstep simulate` of its `best.toml` reports; tune takes the same table.
#[test]
fn a_block_sweep_shards_merge_and_its_best_is_what_simulate_runs() {
    let dir = tempfile::tempdir().expect("dir");
    let vary = "\"k1.q1\" = { min = 1.0, max = 8.0, scale = \"log\" }\n\"k2.q2\" = { min = 1.0, max = 8.0 }\nk3 = { min = 1.0, max = 3.0 }\n\"xi.tau2\" = { min = 500.0, max = 2000.0 }";
    let scenario = arm_sweep(dir.path(), 6, vary, "");
    let path = scenario.to_str().expect("utf-8");
    let out = |name: &str| dir.path().join(name).to_str().expect("utf-8").to_owned();
    let run = |args: &[&str]| {
        let output = backstep(args, "");
        assert!(
            output.status.success(),
            "{args:?}: {}",
            text(&output.stderr)
        );
        text(&output.stdout)
    };
    run(&["explore", path, "--out", &out("whole")]);
    run(&["explore", path, "--shard", "0/2", "--out", &out("s0")]);
    run(&["explore", path, "--shard", "1/2", "--out", &out("s1")]);
    let merged = run(&[
        "explore",
        "merge",
        &out("s0"),
        &out("s1"),
        "--out",
        &out("merged"),
    ]);
    assert!(merged.contains("6 candidates"), "{merged}");
    let rows = |dir: &str| {
        std::fs::read_to_string(Path::new(dir).join("results.jsonl")).expect("results.jsonl")
    };
    assert_eq!(rows(&out("merged")), rows(&out("whole")));
    let rows = sweep_rows(Path::new(&out("whole")));
    assert_eq!(rows.len(), 6);
    let best = best_row(&rows);
    let best_toml = Path::new(&out("whole")).join("best.toml");
    run(&[
        "simulate",
        best_toml.to_str().expect("utf-8"),
        "--out",
        &out("best"),
    ]);
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(&out("best")).join("summary.json")).expect("summary"),
    )
    .expect("JSON");
    // Each output's IAE and each input's peak |u_c|, worst over the runs, are the row's own
    // for that channel; the row's IAE is the worst output's.
    let runs = summary["runs"].as_array().expect("runs");
    let worst = |list: &str, j: usize, figure: &dyn Fn(&Value) -> f64| {
        (runs.iter())
            .map(|r| figure(&r[list][j]))
            .fold(0.0, f64::max)
    };
    let number = |v: &Value| v.as_f64().expect("a number");
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    let mut worst_iae = 0.0f64;
    for (j, name) in ["q1", "q2"].into_iter().enumerate() {
        let iae = worst("outputs", j, &|o| number(&o["iae"]));
        let row = number(&best["metrics"]["outputs"][name]["iae"]);
        assert!(
            close(row, iae),
            "{name}: the row's {row} against simulate's {iae}"
        );
        worst_iae = worst_iae.max(iae);
    }
    let objective = number(&best["objective"]);
    assert!(
        close(objective, worst_iae),
        "the row's {objective} against simulate's {worst_iae}"
    );
    for (j, name) in ["tau1", "tau2"].into_iter().enumerate() {
        let peak = worst("inputs", j, &|i| {
            number(&i["u_c_lowest"])
                .abs()
                .max(number(&i["u_c_highest"]).abs())
        });
        assert_eq!(
            number(&best["metrics"]["inputs"][name]["peak_uc"]),
            peak,
            "{name}"
        );
    }
    let csv = std::fs::read_to_string(Path::new(&out("whole")).join("results.csv")).expect("csv");
    let header = csv.lines().next().expect("a header");
    assert!(
        header.contains(",iae.q1,")
            && header.contains(",clamps.tau2,")
            && header.ends_with(",reason"),
        "{header}"
    );
    let tuned = run(&["tune", path, "--budget", "4", "--out", &out("tune")]);
    assert!(tuned.contains("candidates"), "{tuned}");
    assert!(Path::new(&out("tune")).join("best.toml").exists());
}

/// A block sweep's mistakes, each refused naming its key and what to write, writing
/// nothing: a channel the plant does not have, a knob the law does not read, and a
/// certification a block plant cannot have yet.
#[test]
fn a_block_sweeps_mistakes_are_refused_by_their_keys() {
    let dir = tempfile::tempdir().expect("dir");
    for (vary, constraint, expected) in [
        (
            "\"k2.q9\" = { min = 1.0, max = 2.0 }",
            "",
            "no knob `k2.q9`; the knobs are k1, k1.q1, k1.q2",
        ),
        ("delta = { min = 1.0, max = 2.0 }", "", "no knob `delta`"),
        (
            "k1 = { min = 1.0, max = 2.0 }",
            "certified = true",
            "certify takes single-input plants today",
        ),
        (
            "k1 = { min = 1.0, max = 2.0 }",
            "OBJECTIVE iae.tau1",
            "`iae.tau1`: `tau1` is not an output of the plant; iae is an output's, of q1, q2",
        ),
        (
            "k1 = { min = 1.0, max = 2.0 }",
            "OBJECTIVE peak_uc.q1",
            "`peak_uc.q1`: `q1` is not an input of the plant; peak_uc is an input's, of tau1, tau2",
        ),
    ] {
        let scenario = match constraint.strip_prefix("OBJECTIVE ") {
            Some(objective) => {
                let path = arm_sweep(dir.path(), 2, vary, "");
                let text = std::fs::read_to_string(&path).expect("scenario").replace(
                    "objective = \"iae\"",
                    &format!("objective = \"{objective}\""),
                );
                std::fs::write(&path, text).expect("scenario");
                path
            }
            None => arm_sweep(dir.path(), 2, vary, constraint),
        };
        let refused = dir.path().join("refused");
        let output = backstep(
            &[
                "explore",
                scenario.to_str().expect("utf-8"),
                "--out",
                refused.to_str().expect("utf-8"),
            ],
            "",
        );
        assert!(!output.status.success(), "{vary}");
        let message = text(&output.stderr);
        assert!(message.contains(expected), "{vary}: {message}");
        assert!(!refused.exists(), "a refused command writes nothing");
    }
}

/// A block sweep's robust cases: a row's objective is the worst output's IAE over every run
/// against every simulated plant, which `backstep simulate` of its `best.toml` with each
/// case's `[truth]` reports.
#[test]
fn a_block_sweeps_robust_cases_are_the_worst_of_the_plants_simulate_runs() {
    let dir = tempfile::tempdir().expect("dir");
    let robust = "\n[explore.robust]\n\"truth.b\" = [0.05, 0.3]";
    let scenario = arm_sweep(dir.path(), 2, "k3 = { min = 1.0, max = 3.0 }", robust);
    let out = explore_into(&scenario, &dir.path().join("sweep"));
    let best_toml = std::fs::read_to_string(out.join("best.toml")).expect("best.toml");
    let rows = sweep_rows(&out);
    let best = best_row(&rows);
    let mut worst = 0.0f64;
    for b in ["0.05", "0.3"] {
        let case = dir.path().join(format!("case_{b}.toml"));
        std::fs::write(&case, format!("{best_toml}\n[truth]\nb = {b}\n")).expect("a case");
        let case_out = dir.path().join(format!("out_{b}"));
        let output = backstep(
            &[
                "simulate",
                case.to_str().expect("utf-8"),
                "--out",
                case_out.to_str().expect("utf-8"),
            ],
            "",
        );
        assert!(output.status.success(), "{}", text(&output.stderr));
        let summary: Value = serde_json::from_str(
            &std::fs::read_to_string(case_out.join("summary.json")).expect("summary"),
        )
        .expect("JSON");
        for run in summary["runs"].as_array().expect("runs") {
            for o in run["outputs"].as_array().expect("outputs") {
                worst = worst.max(o["iae"].as_f64().expect("IAE"));
            }
        }
    }
    let objective = best["objective"].as_f64().expect("objective");
    assert!(
        (objective - worst).abs() <= 1e-12 * worst,
        "the row's {objective} against the cases' worst {worst}"
    );
}

/// A block sweep's objective of one channel (`iae.q2`) is that output's IAE in every row,
/// and a single-input plant's objective takes no channel.
#[test]
fn a_block_sweeps_objective_may_be_one_channels() {
    let dir = tempfile::tempdir().expect("dir");
    let path = arm_sweep(dir.path(), 3, "k3 = { min = 1.0, max = 3.0 }", "");
    let written = std::fs::read_to_string(&path)
        .expect("scenario")
        .replace("objective = \"iae\"", "objective = \"iae.q2\"");
    std::fs::write(&path, written).expect("scenario");
    let out = explore_into(&path, &dir.path().join("sweep"));
    let rows = sweep_rows(&out);
    assert_eq!(rows.len(), 3);
    for row in &rows {
        let q2 = &row["metrics"]["outputs"]["q2"]["iae"];
        assert_eq!(&row["objective"], q2, "{row}");
        assert!(row["objective"].as_f64() <= row["metrics"]["iae"].as_f64());
    }
    let single = root().join("scenarios/paper_tracking_explore.toml");
    let written = std::fs::read_to_string(&single)
        .expect("scenario")
        .replace(
            "spec = \"../specs/paper.toml\"",
            &format!(
                "spec = {:?}",
                root().join("specs/paper.toml").display().to_string()
            ),
        )
        .replace("objective = \"iae\"", "objective = \"iae.x1\"");
    let single = dir.path().join("single.toml");
    std::fs::write(&single, written).expect("scenario");
    let output = backstep(&["explore", single.to_str().expect("utf-8")], "");
    assert!(!output.status.success());
    let message = text(&output.stderr);
    assert!(
        message.contains("`explore.objective`") && message.contains("give `iae`"),
        "{message}"
    );
}
