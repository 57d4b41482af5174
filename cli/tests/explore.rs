//! `backstep explore`: the row contract, determinism across `--jobs`, shards and their merge,
//! `--resume`, `best.toml` reproducing its row, worst-case aggregation over robust cases, and
//! bad `[explore]` tables refused with their key.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

/// A short sweep of the paper's tracking scenario (continuous time, 5 s), with `extra`
/// appended to its `[explore]` table's head and `vary` as its knobs.
fn sweep_file(dir: &Path, head: &str, vary: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("root");
    let spec = root.join("specs/paper.toml");
    let text = format!(
        r#"spec = "{}"
gains = [2.0, 2.0, 2.0]
x0 = [[0.0, 0.0], [-0.35, 0.25]]
names = ["C1", "C2"]

[actuator]
u_min = -0.5
u_max = 0.75
p1 = 100.0
p2 = 0.1

[reference]
kind = "sinusoid"
offset = 0.2
amplitude = 0.3
frequency = 1.0

[run]
t_end = 5.0
semantics = "continuous"

[explore]
{head}

[explore.vary]
{vary}
"#,
        spec.display()
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).expect("written");
    path
}

const RANDOM: &str = "sampling = \"random\"\ncount = 6\nseed = 7\nobjective = \"iae\"";
const KNOBS: &str = "k1 = { min = 0.5, max = 8.0, scale = \"log\" }\nk3 = { values = [1.0, 4.0] }";

fn explore(dir: &Path, args: &[&str]) -> std::process::Output {
    let mut all = vec!["explore"];
    all.extend_from_slice(args);
    common::run_in(dir, &all, "")
}

fn ok(output: &std::process::Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

fn rows(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .expect("results.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON row"))
        .collect()
}

#[test]
fn rows_are_the_contract_and_do_not_depend_on_jobs() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), RANDOM, KNOBS);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "one", "--jobs", "1", "--quiet"],
    ));
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "two", "--jobs", "2", "--quiet"],
    ));
    let one = std::fs::read(dir.path().join("one/results.jsonl")).expect("rows");
    let two = std::fs::read(dir.path().join("two/results.jsonl")).expect("rows");
    assert_eq!(
        one, two,
        "the rows, by index, are the same whatever --jobs is"
    );
    let rows = rows(&dir.path().join("one"));
    assert_eq!(rows.len(), 6);
    for (i, row) in rows.iter().enumerate() {
        let mut keys: Vec<&str> = row
            .as_object()
            .expect("object")
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort();
        assert_eq!(
            keys,
            [
                "feasible",
                "index",
                "knobs",
                "metrics",
                "objective",
                "reason"
            ]
        );
        assert_eq!(row["index"], i);
        let knobs = row["knobs"].as_object().expect("knobs");
        assert_eq!(
            knobs.keys().collect::<Vec<_>>(),
            ["k1", "k3"],
            "named as in vary"
        );
        let k1 = knobs["k1"].as_f64().expect("k1");
        assert!((0.5..=8.0).contains(&k1));
        assert!([1.0, 4.0].contains(&knobs["k3"].as_f64().expect("k3")));
        assert_eq!(
            row["objective"], row["metrics"]["iae"],
            "the objective is the worst IAE"
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("one/results.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 7, "a header and a row per candidate");
}

/// `best.toml` is a scenario `simulate` runs, and its worst IAE is the row's objective.
#[test]
fn best_toml_reproduces_its_row() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), RANDOM, KNOBS);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "out", "--quiet"],
    ));
    let rows = rows(&dir.path().join("out"));
    let best = rows
        .iter()
        .filter(|r| r["feasible"] == true)
        .min_by(|a, b| {
            a["objective"]
                .as_f64()
                .partial_cmp(&b["objective"].as_f64())
                .expect("order")
        })
        .expect("a feasible row");
    let text = std::fs::read_to_string(dir.path().join("out/best.toml")).expect("best.toml");
    assert!(!text.contains("[explore"), "no [explore] table");
    ok(&common::run_in(
        dir.path(),
        &["simulate", "out/best.toml", "--out", "again", "--quiet"],
        "",
    ));
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("again/summary.json")).expect("summary"),
    )
    .expect("JSON");
    let worst = summary["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| r["iae"].as_f64().expect("iae"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(
        worst,
        best["objective"].as_f64().expect("objective"),
        "exactly"
    );
}

#[test]
fn shards_merge_into_the_unsharded_sweep_and_resume_skips_done_rows() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), RANDOM, KNOBS);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "all", "--quiet"],
    ));
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "s0", "--shard", "0/2", "--quiet"],
    ));
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "s1", "--shard", "1/2", "--quiet"],
    ));
    assert_eq!(rows(&dir.path().join("s0")).len(), 3, "indices 0, 2, 4");
    ok(&explore(
        dir.path(),
        &["merge", "s0", "s1", "--out", "merged"],
    ));
    for file in ["results.jsonl", "results.csv", "best.toml"] {
        assert_eq!(
            std::fs::read(dir.path().join("merged").join(file)).expect("merged"),
            std::fs::read(dir.path().join("all").join(file)).expect("unsharded"),
            "{file}, row for row"
        );
    }
    // A sweep killed after two rows, the third cut mid-line: --resume completes it.
    let all = std::fs::read_to_string(dir.path().join("all/results.jsonl")).expect("rows");
    let lines: Vec<&str> = all.lines().collect();
    std::fs::create_dir_all(dir.path().join("killed")).expect("dir");
    std::fs::copy(
        dir.path().join("all/sweep.json"),
        dir.path().join("killed/sweep.json"),
    )
    .expect("copy");
    let partial = format!("{}\n{}\n{}", lines[0], lines[1], &lines[2][..20]);
    std::fs::write(dir.path().join("killed/results.jsonl"), partial).expect("written");
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "killed", "--resume", "--quiet"],
    ));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("killed/results.jsonl")).expect("rows"),
        all
    );
    // Merging shards of different scenarios is refused.
    let other = tempfile::tempdir().expect("temp dir");
    sweep_file(other.path(), &RANDOM.replace("seed = 7", "seed = 8"), KNOBS);
    ok(&explore(
        other.path(),
        &["sweep.toml", "--out", "s1", "--shard", "1/2", "--quiet"],
    ));
    let s1 = other.path().join("s1");
    let output = explore(
        dir.path(),
        &["merge", "s0", s1.to_str().expect("utf-8"), "--out", "bad"],
    );
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("another scenario"));
}

/// Every candidate runs against each robust case; its metrics are the worst over them, so a
/// sweep with robust cases is at least as bad, metric by metric, as the nominal one.
#[test]
fn metrics_are_the_worst_case_over_robust_cases() {
    let dir = tempfile::tempdir().expect("temp dir");
    let grid = "sampling = \"grid\"\nobjective = \"iae\"";
    let knobs = "k1 = { values = [1.0, 3.0] }";
    sweep_file(dir.path(), grid, knobs);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "nominal", "--quiet"],
    ));
    for value in ["0.08", "0.12"] {
        let robust = format!("{grid}\n\n[explore.robust]\n\"truth.a\" = [{value}]");
        sweep_file(dir.path(), &robust, knobs);
        ok(&explore(
            dir.path(),
            &["sweep.toml", "--out", &format!("case{value}"), "--quiet"],
        ));
    }
    let robust = format!("{grid}\n\n[explore.robust]\n\"truth.a\" = [0.08, 0.1, 0.12]");
    sweep_file(dir.path(), &robust, knobs);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "robust", "--quiet"],
    ));
    let nominal = rows(&dir.path().join("nominal"));
    let low = rows(&dir.path().join("case0.08"));
    let high = rows(&dir.path().join("case0.12"));
    let robust = rows(&dir.path().join("robust"));
    for i in 0..2 {
        for metric in ["iae", "ise", "err_final", "peak_uc"] {
            let worst = [&nominal, &low, &high]
                .iter()
                .map(|rows| rows[i]["metrics"][metric].as_f64().expect("metric"))
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(
                robust[i]["metrics"][metric].as_f64(),
                Some(worst),
                "{metric} of {i}"
            );
        }
    }
}

fn refused(head: &str, vary: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), head, vary);
    let output = explore(dir.path(), &["sweep.toml", "--out", "out", "--quiet"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "accepted: {head} / {vary}");
    for needle in needles {
        assert!(stderr.contains(needle), "`{needle}` in: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_explore_tables_are_refused_naming_the_key() {
    refused(
        RANDOM,
        "k9 = { min = 1.0, max = 2.0 }",
        &["`explore.vary.k9`", "k1, k2, k3, p1, p2, ts, xi, params.a"],
    );
    refused(
        RANDOM,
        "k1 = { min = 3.0, max = 2.0 }",
        &["`explore.vary.k1`", "min <= max"],
    );
    refused(
        RANDOM,
        "k1 = { values = [] }",
        &["`explore.vary.k1`", "non-empty"],
    );
    refused(
        RANDOM,
        "k1 = { min = 0.0, max = 2.0, scale = \"log\" }",
        &["`explore.vary.k1`", "min > 0"],
    );
    refused(
        "sampling = \"grid\"\nobjective = \"iae\"",
        "k1 = { min = 1.0, max = 2.0 }",
        &["steps"],
    );
    refused(
        &RANDOM.replace("count = 6", "count = 0"),
        KNOBS,
        &["`explore.count`"],
    );
    refused(
        &RANDOM.replace("objective = \"iae\"", "objective = \"overshoot\""),
        KNOBS,
        &["`explore.objective`", "no objective `overshoot`"],
    );
    refused(
        &format!("{RANDOM}\n\n[explore.constraints]\nmax_overshoot = 1"),
        KNOBS,
        &["unknown field `max_overshoot`"],
    );
    refused(
        &format!("{RANDOM}\n\n[explore.robust]\n\"truth.b\" = [1.0]"),
        KNOBS,
        &["truth.a"],
    );
    refused(
        RANDOM,
        "k1 = { min = 1.0, max = 2.0, step = 3 }",
        &["unknown field `step`"],
    );
    // A shard outside its range.
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), RANDOM, KNOBS);
    let output = explore(dir.path(), &["sweep.toml", "--shard", "2/2", "--quiet"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--shard"));
}

/// A knob that takes a candidate out of the law's domain makes an infeasible row with its
/// reason; the sweep goes on.
#[test]
fn a_candidate_outside_the_domain_is_an_infeasible_row() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(
        dir.path(),
        "sampling = \"grid\"\nobjective = \"iae\"",
        "p2 = { values = [-1.0, 0.1] }",
    );
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "out", "--quiet"],
    ));
    let rows = rows(&dir.path().join("out"));
    assert_eq!(rows[0]["feasible"], false);
    assert!(
        rows[0]["reason"]
            .as_str()
            .expect("a reason")
            .contains("actuator")
    );
    assert!(rows[0]["objective"].is_null());
    assert_eq!(rows[1]["feasible"], true);
}

/// `backstep stats` puts specs of different order side by side; its counts are those of
/// `expand --stats`, and the evaluator's cost is measured.
#[test]
fn stats_compares_orders() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("root");
    let output = common::run_in(
        root,
        &[
            "stats",
            "specs/paper.toml",
            "specs/third_order.toml",
            "--json",
        ],
        "",
    );
    ok(&output);
    let stats: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let stats = stats.as_array().expect("one object per spec");
    assert_eq!(stats.len(), 2);
    assert_eq!(stats[0]["order"], 2);
    assert_eq!(stats[1]["order"], 3);
    for s in stats {
        let expand = common::run_in(
            root,
            &["expand", s["spec"].as_str().expect("spec"), "--stats"],
            "",
        );
        let text = String::from_utf8_lossy(&expand.stdout);
        let u_c = s["tracking"]
            .as_array()
            .expect("signals")
            .iter()
            .find(|pair| pair[0] == "u_c")
            .expect("u_c")[1]
            .as_u64()
            .expect("a count");
        let line = text
            .lines()
            .find(|l| l.starts_with("u_c "))
            .expect("u_c row");
        // The row is the signal, its operations, and its cost.
        assert_eq!(
            line.split_whitespace().nth(1),
            Some(u_c.to_string().as_str()),
            "{line} vs {u_c}"
        );
        assert!(s["evaluator_ns"].as_f64().expect("measured") > 0.0);
        assert!(s["generated_lines"].as_u64().expect("lines") > 100);
    }
    let table = common::run_in(
        root,
        &["stats", "specs/paper.toml", "specs/sixth_order.toml"],
        "",
    );
    ok(&table);
    assert!(String::from_utf8_lossy(&table.stdout).contains("eta_dot_6"));
}

/// `backstep tune` starts from the file's own values, spends at most its budget, never ends
/// worse than it started, writes the sweep's files, and is deterministic.
#[test]
fn tune_improves_on_the_start_within_its_budget() {
    let dir = tempfile::tempdir().expect("temp dir");
    let knobs = "k1 = { min = 0.5, max = 8.0, scale = \"log\" }\nk2 = { min = 0.5, max = 8.0, scale = \"log\" }";
    sweep_file(dir.path(), RANDOM, knobs);
    for out in ["a", "b"] {
        ok(&common::run_in(
            dir.path(),
            &[
                "tune",
                "sweep.toml",
                "--budget",
                "10",
                "--out",
                out,
                "--quiet",
            ],
            "",
        ));
    }
    assert_eq!(
        std::fs::read(dir.path().join("a/results.jsonl")).expect("rows"),
        std::fs::read(dir.path().join("b/results.jsonl")).expect("rows"),
        "deterministic"
    );
    let rows = rows(&dir.path().join("a"));
    assert!(
        !rows.is_empty() && rows.len() <= 10,
        "{} evaluations",
        rows.len()
    );
    assert_eq!(
        rows[0]["knobs"]["k1"], 2.0,
        "the search starts at the file's gains"
    );
    assert_eq!(rows[0]["knobs"]["k2"], 2.0);
    let start = rows[0]["objective"].as_f64().expect("objective");
    let best = rows
        .iter()
        .filter(|r| r["feasible"] == true)
        .filter_map(|r| r["objective"].as_f64())
        .fold(f64::INFINITY, f64::min);
    assert!(best <= start);
    for file in ["best.toml", "results.csv", "pareto.svg", "best.svg"] {
        assert!(dir.path().join("a").join(file).is_file(), "{file}");
    }
    let output = common::run_in(dir.path(), &["tune", "sweep.toml", "--budget", "0"], "");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--budget"));
}

/// Shards 0 and 1 of three are not the sweep: merge refuses, naming shard 2 and the
/// candidates it holds, and writes nothing; `--allow-partial` merges them and says so; a
/// shard cut short is refused too; a shard given twice is harmless.
#[test]
fn a_merge_that_lacks_a_shard_is_refused_unless_partial() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(dir.path(), RANDOM, KNOBS);
    ok(&explore(
        dir.path(),
        &["sweep.toml", "--out", "all", "--quiet"],
    ));
    for k in 0..3 {
        ok(&explore(
            dir.path(),
            &[
                "sweep.toml",
                "--out",
                &format!("s{k}"),
                "--shard",
                &format!("{k}/3"),
                "--quiet",
            ],
        ));
    }
    // Six candidates in three shards: two each.
    let output = explore(dir.path(), &["merge", "s0", "s1", "--out", "m"]);
    assert!(!output.status.success(), "an incomplete merge is refused");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("shard 2/3 is missing (2 candidates)"),
        "{stderr}"
    );
    assert!(stderr.contains("--allow-partial"), "{stderr}");
    assert!(
        !dir.path().join("m").exists(),
        "a refused merge writes nothing"
    );

    let output = explore(
        dir.path(),
        &["merge", "s0", "s1", "s1", "--out", "m", "--allow-partial"],
    );
    ok(&output);
    assert!(
        String::from_utf8_lossy(&output.stdout)
            .contains("partial: shards 0, 1 of 3 (4 of 6 candidates)"),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("m/sweep.json")).expect("sweep.json"),
    )
    .expect("JSON");
    assert_eq!(
        manifest["partial"],
        serde_json::json!({"of": 3, "shards": [0, 1], "rows": 4})
    );
    let indices: Vec<u64> = rows(&dir.path().join("m"))
        .iter()
        .map(|r| r["index"].as_u64().expect("index"))
        .collect();
    assert_eq!(indices, [0, 1, 3, 4], "the rows of shards 0 and 1");

    // Every shard, one of them twice: exactly the unsharded sweep, and not partial.
    ok(&explore(
        dir.path(),
        &["merge", "s0", "s1", "s2", "s2", "--out", "whole"],
    ));
    assert_eq!(
        std::fs::read(dir.path().join("whole/results.jsonl")).expect("merged"),
        std::fs::read(dir.path().join("all/results.jsonl")).expect("unsharded"),
    );
    let manifest = std::fs::read_to_string(dir.path().join("whole/sweep.json")).expect("json");
    assert!(!manifest.contains("partial"), "{manifest}");

    // A shard killed after one of its two rows: refused, with what to do.
    let s2 = dir.path().join("s2/results.jsonl");
    let first = std::fs::read_to_string(&s2)
        .expect("rows")
        .lines()
        .next()
        .expect("a row")
        .to_owned();
    std::fs::write(&s2, format!("{first}\n")).expect("written");
    let output = explore(dir.path(), &["merge", "s0", "s1", "s2", "--out", "cut"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("shard 2/3 holds 1 of its 2 candidates") && stderr.contains("--resume"),
        "{stderr}"
    );
    assert!(!dir.path().join("cut").exists());
}

/// An `[explore]` table written for tuning (no sampling, no count) tunes; a sweep of the
/// same file says that it needs `sampling`, naming the key.
#[test]
fn tune_needs_no_sampling_and_explore_says_it_does() {
    let dir = tempfile::tempdir().expect("temp dir");
    sweep_file(
        dir.path(),
        "objective = \"iae\"",
        "k1 = { min = 0.5, max = 8.0 }",
    );
    let output = common::run_in(
        dir.path(),
        &[
            "tune",
            "sweep.toml",
            "--budget",
            "3",
            "--out",
            "t",
            "--quiet",
        ],
        "",
    );
    ok(&output);
    assert_eq!(rows(&dir.path().join("t")).len(), 3);
    let output = explore(dir.path(), &["sweep.toml", "--out", "e", "--quiet"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("sweep.toml: `explore.sampling` (line ")
            && stderr.contains("a sweep needs sampling"),
        "{stderr}"
    );
    assert!(!dir.path().join("e").exists());
}

/// A value of the wrong type names its key and line, as every other message does.
#[test]
fn a_wrong_type_names_its_key() {
    let dir = tempfile::tempdir().expect("temp dir");
    let head = "sampling = \"random\"\ncount = nan\nobjective = \"iae\"";
    sweep_file(dir.path(), head, KNOBS);
    let text = std::fs::read_to_string(dir.path().join("sweep.toml")).expect("text");
    let line = 1 + text
        .lines()
        .position(|l| l == "count = nan")
        .expect("the line");
    let output = explore(dir.path(), &["sweep.toml", "--out", "e", "--quiet"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!(
            "sweep.toml: `explore.count` (line {line}): invalid type"
        )),
        "{stderr}"
    );
    // A knob's field, in an inline table, is named by its whole path.
    sweep_file(dir.path(), RANDOM, "k1 = { min = \"low\", max = 8.0 }");
    let output = explore(dir.path(), &["sweep.toml", "--out", "e", "--quiet"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("`explore.vary.k1.min` (line "), "{stderr}");
}

/// `stats` sizes its columns from their content: with a spec path longer than the old
/// column, every row's figures still start where the header's do.
#[test]
fn stats_aligns_its_table_for_long_paths() {
    let dir = tempfile::tempdir().expect("temp dir");
    let deep = dir
        .path()
        .join("a/rather/long/directory/for/the/specs/of/this/project");
    std::fs::create_dir_all(&deep).expect("dirs");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("root");
    std::fs::copy(
        root.join("specs/paper.toml"),
        deep.join("the_paper_plant.toml"),
    )
    .expect("copy");
    let long = deep.join("the_paper_plant.toml");
    let short = root.join("specs/third_order.toml");
    let output = common::run_in(
        dir.path(),
        &[
            "stats",
            long.to_str().expect("utf-8"),
            short.to_str().expect("utf-8"),
        ],
        "",
    );
    ok(&output);
    let text = String::from_utf8_lossy(&output.stdout);
    let lines: Vec<&str> = text.lines().collect();
    let end_of_order = |line: &str, order: &str| line.find(order).map(|i| i + order.len());
    let header = end_of_order(lines[0], "order").expect("header");
    assert_eq!(end_of_order(lines[1], "    2 "), Some(header + 1), "{text}");
    assert_eq!(end_of_order(lines[2], "    3 "), Some(header + 1), "{text}");
    // The per-signal table: every row as long as its header.
    let start = lines
        .iter()
        .position(|l| l.starts_with("signal"))
        .expect("signal table");
    for line in &lines[start + 1..] {
        assert_eq!(line.len(), lines[start].len(), "{line:?} in\n{text}");
    }
}
