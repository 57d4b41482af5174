//! The C of the block plants (docs/mimo.md): every signal of both laws at the CasADi fixtures'
//! points (an independent derivation, tests/casadi/block.py) to 1e-10, under gcc's strictest
//! warnings; the command alone equal to the whole law's; the sampled step's clamp; and each
//! refusal with its status, writing nothing; the f32 C within its rounding bound of the f64
//! law, on the host and on an emulated Cortex-M4F.

use backstep_design::{CHeader, design_from_toml};
use serde_json::Value;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

#[path = "common/c_flags.rs"]
mod c_flags;
use c_flags::STRICT;
#[path = "common/cortex_m4.rs"]
mod cortex_m4;
use cortex_m4::{
    assert_single_precision, cortex_m4_image, cortex_m4_requested, cortex_m4_run, tool,
};

const SPECS: [&str; 3] = ["arm2", "ship3", "coupled2"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_owned()
}

/// A harness reading one point a line (a law's tag, then the point's numbers in the
/// parameters' order) and printing the status and every signal, or (tag 2) the sampled step.
fn harness(p: &str) -> String {
    let up = p.to_uppercase();
    format!(
        r#"#include "{p}.h"
#include <stddef.h>
#include <stdio.h>

static int read(double *v, int n) {{
    int i;
    for (i = 0; i < n; ++i) {{
        if (scanf("%lf", &v[i]) != 1) {{
            return 0;
        }}
    }}
    return 1;
}}

static void print(const double *v, int n) {{
    int i;
    for (i = 0; i < n; ++i) {{
        printf(" %.17g", v[i]);
    }}
}}

int main(void) {{
    int tag;
#if {up}_PARAM_COUNT > 0
    const double params[{up}_PARAM_COUNT] = {up}_DEFAULT_PARAMS;
#else
    const double *params = NULL;
#endif
    while (scanf("%d", &tag) == 1) {{
        double x[{up}_STATES], u[{up}_INPUTS], y_d[{up}_INPUTS * {up}_JET_LEN], y_lo[{up}_INPUTS * {up}_JET_LEN];
        double y_hi[{up}_INPUTS * {up}_JET_LEN], k[{up}_GAIN_COUNT], a[4 * {up}_INPUTS], delta[{up}_INPUTS], u_c[{up}_INPUTS];
        {p}_actuator actuator[{up}_INPUTS];
        int j, status;
        if (!read(x, {up}_STATES) || !read(u, {up}_INPUTS) || !read(y_d, {up}_INPUTS * {up}_JET_LEN)
            || !read(k, {up}_GAIN_COUNT) || !read(a, 4 * {up}_INPUTS)) {{
            return 2;
        }}
        if (tag == 1 && (!read(y_lo, {up}_INPUTS * {up}_JET_LEN) || !read(y_hi, {up}_INPUTS * {up}_JET_LEN) || !read(delta, {up}_INPUTS))) {{
            return 2;
        }}
        for (j = 0; j < {up}_INPUTS; ++j) {{
            actuator[j].u_min = a[4 * j];
            actuator[j].u_max = a[4 * j + 1];
            actuator[j].p1 = a[4 * j + 2];
            actuator[j].p2 = a[4 * j + 3];
        }}
        for (j = 0; j < {up}_INPUTS; ++j) {{
            u_c[j] = -12345.0;
        }}
        if (tag == 0) {{
            {p}_tracking_signals out;
            status = {p}_tracking(x, u, y_d, k, params, actuator, &out);
            printf("%d", status);
            if (status == {up}_OK) {{
                print(out.phi, {up}_STATES); print(out.eta, {up}_STATES); print(out.eta_dot, {up}_STATES);
                print(out.rho, {up}_INPUTS); print(out.u_c, {up}_INPUTS); print(&out.v, 1); print(&out.v_dot, 1);
            }}
            printf(" | %d", {p}_tracking_command(x, u, y_d, k, params, actuator, u_c));
            print(u_c, {up}_INPUTS);
        }} else if (tag == 1) {{
            {p}_constrained_signals out;
            status = {p}_constrained(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, &out);
            printf("%d", status);
            if (status == {up}_OK) {{
                print(out.phi, {up}_STATES); print(out.eta, {up}_STATES); print(out.eta_dot, {up}_STATES);
                print(out.rho, {up}_INPUTS); print(out.u_c, {up}_INPUTS); print(&out.w, 1); print(&out.w_dot, 1);
            }}
            printf(" | %d", {p}_constrained_command(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, u_c));
            print(u_c, {up}_INPUTS);
        }} else {{
            {p}_sample sample;
            double xi[{up}_INPUTS];
            for (j = 0; j < {up}_INPUTS; ++j) {{
                xi[j] = 1.0;
            }}
            status = {p}_sampled_step(x, u, y_d, k, params, actuator, xi, &sample);
            printf("%d", status);
            for (j = 0; j < {up}_INPUTS; ++j) {{
                printf(" %.17g %d", sample.u_c[j], sample.clamped[j]);
            }}
        }}
        printf("\n");
    }}
    return 0;
}}
"#
    )
}

/// The spec's C and the harness, compiled with the strict flags.
fn build(stem: &str, dir: &Path) -> PathBuf {
    build_spec(&root().join(format!("specs/block/{stem}.toml")), dir)
}

fn build_spec(path: &Path, dir: &Path) -> PathBuf {
    let stem = path.display();
    let text = std::fs::read_to_string(path).expect("the spec reads");
    let design = design_from_toml(&text, &path.display().to_string()).expect("the spec designs");
    let header = CHeader {
        dynamics: vec![],
        version: "test".to_owned(),
    };
    let files = backstep_design::expand_to_c(&design, &header).expect("a block plant prints as C");
    std::fs::write(dir.join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.join(&files.source_name), &files.source).expect("source");
    let prefix = files.header_name.trim_end_matches(".h").to_owned();
    std::fs::write(dir.join("harness.c"), harness(&prefix)).expect("harness");
    host_build(&stem.to_string(), &files, dir)
}

fn run(program: &Path, lines: &str) -> Vec<String> {
    let mut child = Command::new(program)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the harness runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(lines.as_bytes())
        .expect("the points are written");
    let output = child.wait_with_output().expect("the harness ends");
    assert!(output.status.success(), "the harness failed");
    String::from_utf8(output.stdout)
        .expect("utf-8")
        .lines()
        .map(str::to_owned)
        .collect()
}

fn numbers(value: &Value) -> Vec<f64> {
    match value {
        Value::Array(items) => items.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().expect("a float")],
        other => panic!("not a number: {other}"),
    }
}

/// A fixture point as the harness reads it, after its tag.
fn line(tag: u8, point: &Value) -> String {
    let mut line = format!("{tag}");
    let mut push = |values: Vec<f64>| {
        for v in values {
            let _ = write!(line, " {v:e}");
        }
    };
    push(numbers(&point["x"]));
    push(numbers(&point["u"]));
    push(numbers(&point["yd"]));
    push(numbers(&point["k"]));
    let channels = point["u"].as_array().expect("u").len();
    let actuator: Vec<f64> = (0..channels)
        .flat_map(|j| {
            ["umin", "umax", "p1", "p2"].map(|key| point[key][j].as_f64().expect("a constant"))
        })
        .collect();
    push(actuator);
    if tag == 1 {
        // An unbounded output's bounds are null: NaN here, which its law must not read.
        let jet = point["yd"][0].as_array().expect("a jet").len();
        for side in ["lo", "hi"] {
            for bound in point[side].as_array().expect("bounds") {
                push(match bound {
                    Value::Null => vec![f64::NAN; jet],
                    jet => numbers(jet),
                });
            }
        }
        // And its delta, NaN likewise.
        let free = |j: usize| point["lo"][j].is_null();
        let delta = numbers(&point["delta"]).into_iter().enumerate();
        push(
            delta
                .map(|(j, d)| if free(j) { f64::NAN } else { d })
                .collect(),
        );
    }
    line.push('\n');
    line
}

fn parse(text: &str) -> Vec<f64> {
    text.split_whitespace()
        .map(|v| v.parse().expect("a float"))
        .collect()
}

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-10 * (1.0 + want.abs())
}

/// The block fixtures with outputs left unbounded, each with its spec and its `unbounded`.
const UNBOUNDED: [(&str, &str, &str); 2] = [
    ("arm2_q2_unbounded", "arm2", r#"["q2"]"#),
    ("ship3_y_psi_unbounded", "ship3", r#"["y", "psi"]"#),
];

/// Spec `stem` with `unbounded` after its `input` line, written into `dir`.
fn spec_with_unbounded(stem: &str, unbounded: &str, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join(format!("specs/block/{stem}.toml")))
        .expect("the spec reads");
    let edited: Vec<String> = (text.lines())
        .flat_map(|line| {
            let extra = line
                .starts_with("input =")
                .then(|| format!("unbounded = {unbounded}"));
            std::iter::once(line.to_owned()).chain(extra)
        })
        .collect();
    let path = dir.join(format!("{stem}.toml"));
    std::fs::write(&path, edited.join("\n")).expect("the spec is written");
    path
}

#[test]
fn the_block_c_meets_the_casadi_fixtures_under_the_strictest_warnings() {
    let shipped = SPECS.map(|stem| (stem, None));
    let unbounded = UNBOUNDED.map(|(fixture, stem, outputs)| (fixture, Some((stem, outputs))));
    for (stem, edit) in shipped.into_iter().chain(unbounded) {
        let dir = tempfile::tempdir().expect("a scratch directory");
        let program = match edit {
            None => build(stem, dir.path()),
            Some((spec, outputs)) => {
                let path = spec_with_unbounded(spec, outputs, dir.path());
                build_spec(&path, dir.path())
            }
        };
        let path = root().join(format!("tests/casadi/block/{stem}.json"));
        let fixture: Value =
            serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
        for (tag, law) in [(0u8, "tracking"), (1, "constrained")] {
            let entries = fixture[format!("{law}_points")].as_array().expect("points");
            let input: String = entries.iter().map(|e| line(tag, &e["point"])).collect();
            for (entry, out) in entries.iter().zip(run(&program, &input)) {
                let (whole, command) = out.split_once(" | ").expect("two answers");
                let values = parse(whole);
                assert_eq!(values[0], 0.0, "{stem} {law}: status {whole}");
                let want = &entry[law];
                let mut expected = Vec::new();
                for key in ["phi", "eta", "eta_dot", "rho", "uc"] {
                    expected.extend(numbers(&want[key]));
                }
                expected.extend([
                    want["v"].as_f64().expect("v"),
                    want["v_dot"].as_f64().expect("v_dot"),
                ]);
                assert_eq!(
                    values.len() - 1,
                    expected.len(),
                    "{stem} {law}: the signals"
                );
                for (got, want) in values[1..].iter().zip(&expected) {
                    assert!(
                        close(*got, *want),
                        "{stem} {law}: {got} against CasADi's {want}\n{whole}"
                    );
                }
                let command = parse(command);
                assert_eq!(command[0], 0.0, "{stem} {law}: the command's status");
                let u_c = numbers(&want["uc"]);
                for (got, want) in command[1..].iter().zip(&u_c) {
                    assert!(
                        close(*got, *want),
                        "{stem} {law}: the command {got} against {want}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_block_c_refuses_outside_its_domain_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let program = build("arm2", dir.path());
    let path = root().join("tests/casadi/block/arm2.json");
    let fixture: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    let tracking = fixture["tracking_points"][0]["point"].clone();
    let constrained = fixture["constrained_points"][0]["point"].clone();
    let with = |point: &Value, key: &str, index: usize, value: f64| {
        let mut point = point.clone();
        point[key][index] = Value::from(value);
        point
    };
    let umax = tracking["umax"][1].as_f64().expect("u_max");
    let hi = constrained["hi"][1][0].as_f64().expect("y_hi");
    let no_delta = with(&constrained, "delta", 1, 0.0);
    let cases = [
        (
            line(0, &with(&tracking, "u", 1, umax)),
            2,
            "u_2 at its bound",
        ),
        (line(0, &with(&tracking, "p1", 0, 0.0)), 1, "p1 = 0"),
        // JSON has no NaN: a sentinel, printed as C reads a NaN.
        (
            line(0, &with(&tracking, "x", 2, 12345.5)).replace("1.23455e4", "nan"),
            4,
            "a NaN state",
        ),
        (
            line(1, &with(&constrained, "x", 1, hi)),
            5,
            "y_2 at its upper bound",
        ),
        (line(1, &no_delta), 1, "delta_2 = 0"),
    ];
    for (input, status, what) in cases {
        let out = run(&program, &input);
        let (whole, command) = out[0].split_once(" | ").expect("two answers");
        assert_eq!(whole.trim(), status.to_string(), "{what}: the law's status");
        let command: Vec<&str> = command.split_whitespace().collect();
        assert_eq!(
            command[0],
            status.to_string(),
            "{what}: the command's status"
        );
        assert!(
            command[1..].iter().all(|v| *v == "-12345"),
            "{what}: u_c is left alone: {command:?}"
        );
    }
}

#[test]
fn the_block_sampled_step_clamps_each_command_to_its_own_bound() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let program = build("arm2", dir.path());
    let path = root().join("tests/casadi/block/arm2.json");
    let fixture: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    let entries = fixture["tracking_points"].as_array().expect("points");
    let input: String = entries
        .iter()
        .map(|e| line(0, &e["point"]).replacen('0', "2", 1))
        .collect();
    for (entry, out) in entries.iter().zip(run(&program, &input)) {
        let values: Vec<f64> = parse(&out);
        assert_eq!(values[0], 0.0, "{out}");
        for (j, want) in numbers(&entry["tracking"]["uc"]).iter().enumerate() {
            let (applied, clamped) = (values[1 + 2 * j], values[2 + 2 * j]);
            // xi = 1 for every input in the harness.
            assert!(
                close(applied, want.clamp(-1.0, 1.0)),
                "{applied} against {want}"
            );
            assert_eq!(clamped == 1.0, want.abs() > 1.0, "{out}");
        }
    }
}

/// A G(x) singular at a point (det G = 1 + x2): the law's solve meets a zero pivot there,
/// and the C says so rather than return a non-finite command.
#[test]
fn the_block_c_refuses_a_singular_input_gain() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let spec = dir.path().join("skew.toml");
    std::fs::write(
        &spec,
        "name = \"Skew\"\nstates = [[\"x1\", \"x2\"]]\ninput = [\"u1\", \"u2\"]\n[dynamics]\nx1 = \"(1.0 + x2) * u1 + u2\"\nx2 = \"u2\"\n",
    )
    .expect("the spec writes");
    let program = build_spec(&spec, dir.path());
    // x, u, y_d (2 outputs x 3), k (2 levels x 2 channels), two actuators.
    let point =
        |x2: f64| format!("0 0.1 {x2} 0 0 0.2 0.3 0 0.1 -0.2 0 2 2 2 2 -1 1 10 0.1 -1 1 10 0.1\n");
    let out = run(&program, &(point(-1.0) + &point(-0.5)));
    let (whole, command) = out[0].split_once(" | ").expect("two answers");
    assert_eq!(whole.trim(), "3", "singular at x2 = -1: {}", out[0]);
    assert!(command.starts_with('3'), "{command}");
    let (whole, _) = out[1].split_once(" | ").expect("two answers");
    assert!(whole.starts_with("0 "), "regular at x2 = -0.5: {whole}");
}

/// The f32 C of every block spec compiles clean under the strict flags (-Wdouble-promotion
/// among them: no double arithmetic slips in).
#[test]
fn the_f32_block_c_compiles_clean() {
    for stem in SPECS {
        let dir = tempfile::tempdir().expect("a scratch directory");
        let path = root().join(format!("specs/block/{stem}.toml"));
        let text = std::fs::read_to_string(&path).expect("the spec reads");
        let text = text.replacen("\nstates", "\nfloat = \"f32\"\nstates", 1);
        let design =
            design_from_toml(&text, &path.display().to_string()).expect("the spec designs");
        let header = CHeader {
            dynamics: vec![],
            version: "test".to_owned(),
        };
        let files = backstep_design::expand_to_c(&design, &header).expect("prints as C");
        assert!(
            files.header.contains("typedef struct { float u_min"),
            "{stem}: f32"
        );
        std::fs::write(dir.path().join(&files.header_name), &files.header).expect("header");
        std::fs::write(dir.path().join(&files.source_name), &files.source).expect("source");
        let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
        let output = Command::new(compiler)
            .current_dir(dir.path())
            .args(STRICT)
            .args(["-c", &files.source_name, "-o", "law.o"])
            .output()
            .expect("the C compiler runs");
        assert!(
            output.status.success(),
            "{stem} (f32):\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
}

/// The f32 C of a block spec and a harness with `points` compiled in (the emulated target
/// has no terminal), written into `dir`: the files, and the harness's prefix.
fn f32_sources(stem: &str, points: &[String], dir: &Path) -> (backstep_design::CFiles, String) {
    let path = root().join(format!("specs/block/{stem}.toml"));
    let text = std::fs::read_to_string(&path).expect("the spec reads");
    let text = text.replacen("\nstates", "\nfloat = \"f32\"\nstates", 1);
    let design = design_from_toml(&text, &path.display().to_string()).expect("the spec designs");
    let header = CHeader {
        dynamics: vec![],
        version: "test".to_owned(),
    };
    let files = backstep_design::expand_to_c(&design, &header).expect("prints as C");
    std::fs::write(dir.join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.join(&files.source_name), &files.source).expect("source");
    let prefix = files.header_name.trim_end_matches(".h").to_owned();
    std::fs::write(dir.join("harness.c"), f32_harness(&prefix, points)).expect("harness");
    (files, prefix)
}

/// A harness of a block law's f32 C over points compiled in: for each, the whole law's
/// status and u_c, then the command's (`status u_c.. | status u_c..`).
fn f32_harness(p: &str, points: &[String]) -> String {
    let up = p.to_uppercase();
    let numbers: Vec<&str> = points.iter().flat_map(|l| l.split_whitespace()).collect();
    format!(
        r#"#include "{p}.h"
#include <stddef.h>
#include <stdio.h>

static const double inputs[] = {{ {numbers} }};
static size_t cursor = 0;

static int read(float *v, int n) {{
    int i;
    for (i = 0; i < n; ++i) {{
        if (cursor == sizeof inputs / sizeof inputs[0]) {{
            return 0;
        }}
        v[i] = (float)inputs[cursor++];
    }}
    return 1;
}}

static void print(const float *v, int n) {{
    int i;
    for (i = 0; i < n; ++i) {{
        printf(" %.9g", (double)v[i]);
    }}
}}

int main(void) {{
    float tag;
#if {up}_PARAM_COUNT > 0
    const float params[{up}_PARAM_COUNT] = {up}_DEFAULT_PARAMS;
#else
    const float *params = NULL;
#endif
    while (read(&tag, 1)) {{
        float x[{up}_STATES], u[{up}_INPUTS], y_d[{up}_INPUTS * {up}_JET_LEN], y_lo[{up}_INPUTS * {up}_JET_LEN];
        float y_hi[{up}_INPUTS * {up}_JET_LEN], k[{up}_GAIN_COUNT], a[4 * {up}_INPUTS], delta[{up}_INPUTS], u_c[{up}_INPUTS];
        {p}_actuator actuator[{up}_INPUTS];
        int j, status;
        if (!read(x, {up}_STATES) || !read(u, {up}_INPUTS) || !read(y_d, {up}_INPUTS * {up}_JET_LEN)
            || !read(k, {up}_GAIN_COUNT) || !read(a, 4 * {up}_INPUTS)) {{
            return 2;
        }}
        if (tag > 0.5f && (!read(y_lo, {up}_INPUTS * {up}_JET_LEN) || !read(y_hi, {up}_INPUTS * {up}_JET_LEN) || !read(delta, {up}_INPUTS))) {{
            return 2;
        }}
        for (j = 0; j < {up}_INPUTS; ++j) {{
            actuator[j].u_min = a[4 * j];
            actuator[j].u_max = a[4 * j + 1];
            actuator[j].p1 = a[4 * j + 2];
            actuator[j].p2 = a[4 * j + 3];
        }}
        if (tag < 0.5f) {{
            {p}_tracking_signals out;
            status = {p}_tracking(x, u, y_d, k, params, actuator, &out);
            printf("%d", status);
            print(out.u_c, {up}_INPUTS);
            printf(" | %d", {p}_tracking_command(x, u, y_d, k, params, actuator, u_c));
        }} else {{
            {p}_constrained_signals out;
            status = {p}_constrained(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, &out);
            printf("%d", status);
            print(out.u_c, {up}_INPUTS);
            printf(" | %d", {p}_constrained_command(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, u_c));
        }}
        print(u_c, {up}_INPUTS);
        printf("\n");
    }}
    return 0;
}}
"#,
        numbers = numbers.join(", ")
    )
}

/// One fixture point of a block spec, with its law's tag (0 tracking, 1 barrier).
struct F32Point {
    tag: u8,
    point: backstep_eval::BlockPoint,
    line: String,
}

/// Every point of a block spec's fixture, in both laws.
fn f32_points(stem: &str) -> Vec<F32Point> {
    let path = root().join(format!("tests/casadi/block/{stem}.json"));
    let fixture: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    [(0u8, "tracking"), (1, "constrained")]
        .into_iter()
        .flat_map(|(tag, law)| {
            let entries = fixture[format!("{law}_points")]
                .as_array()
                .expect("points")
                .clone();
            entries.into_iter().map(move |e| F32Point {
                tag,
                point: serde_json::from_value(e["point"].clone()).expect("an eval point"),
                line: line(tag, &e["point"]),
            })
        })
        .collect()
}

/// Each input's u_c of the f64 law at a point, its rounding bound for the law's f32
/// computation (the running error analysis of the tape the C is printed from, on inputs
/// rounded to f32, `Tape::rounding_bounds`), and whether the f64 computation passes f32's
/// range on the way (where the f32 C refuses as non-finite).
fn f64_command_and_bound(
    design: &backstep_design::Design,
    p: &F32Point,
) -> (Vec<f64>, Vec<f64>, bool) {
    let law = match p.tag {
        0 => backstep_design::LawKind::Tracking,
        _ => backstep_design::LawKind::Constrained,
    };
    let tape = backstep_eval::Tape::compile(design, law);
    let mut registers = tape.registers();
    tape.run(&mut registers, |var| {
        p.point.leaf(design, var).expect("every leaf has a value")
    });
    let bounds = tape.rounding_bounds(&registers, f64::from(f32::EPSILON) / 2.0);
    let past_f32 = (registers.values().iter()).any(|v| v.abs() > f64::from(f32::MAX));
    let (values, bounds) = (tape.signals().iter().enumerate())
        .filter(|(_, s)| matches!(s, backstep_design::Signal::Uc(_)))
        .map(|(i, _)| (tape.output(&registers, i), tape.output_of(&bounds, i)))
        .unzip();
    (values, bounds, past_f32)
}

/// The f32 answers against the f64 law: every u_c within its rounding bound, the command
/// equal to the whole law's u_c bit for bit; the points past f32's range refused as
/// non-finite. Returns each answer's u_c.
fn compare_f32(stem: &str, where_: &str, points: &[F32Point], out: &[String]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(root().join(format!("specs/block/{stem}.toml")))
        .expect("the spec reads");
    let design = design_from_toml(&text, stem).expect("the spec designs");
    assert_eq!(
        out.len(),
        points.len(),
        "{stem} {where_}: one answer a point"
    );
    let mut answers = Vec::new();
    for (i, (p, answer)) in points.iter().zip(out).enumerate() {
        let what = format!("{stem} {where_} point {i} (law {})", p.tag);
        let (whole, command) = answer.split_once(" | ").expect("two answers");
        let (whole, command) = (parse(whole), parse(command));
        let (want, bound, past_f32) = f64_command_and_bound(&design, p);
        if past_f32 {
            assert_eq!(
                whole[0], 4.0,
                "{what}: past f32's range, refused as non-finite"
            );
            answers.push(Vec::new());
            continue;
        }
        assert_eq!((whole[0], command[0]), (0.0, 0.0), "{what}: the statuses");
        for (j, ((got, w), b)) in whole[1..].iter().zip(&want).zip(&bound).enumerate() {
            assert!(
                (got - w).abs() <= 1.01 * b,
                "{what}: u_c_{} = {got:e} in f32, {w:e} in f64, beyond the rounding bound {b:e}",
                j + 1
            );
        }
        assert_eq!(
            whole[1..],
            command[1..],
            "{what}: the command is the law's u_c"
        );
        answers.push(whole[1..].to_vec());
    }
    answers
}

/// The sources in `dir` (f64 or f32) and their harness, built for the host under the strict
/// flags: every warning an error.
fn host_build(stem: &str, files: &backstep_design::CFiles, dir: &Path) -> PathBuf {
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let output = Command::new(compiler)
        .current_dir(dir)
        .args(STRICT)
        .args([&files.source_name, "harness.c", "-lm", "-o", "harness"])
        .output()
        .expect("the C compiler runs");
    assert!(
        output.status.success(),
        "{stem}'s C ({}) does not compile clean:\n{}",
        files.source_name,
        String::from_utf8_lossy(&output.stderr)
    );
    dir.join("harness")
}

/// The f32 C of every block spec on the host: each u_c within the f32 rounding bound of the
/// f64 law at every CasADi fixture point, in both laws.
#[test]
fn the_f32_block_c_is_within_its_rounding_bound_of_the_f64_law() {
    for stem in SPECS {
        let dir = tempfile::tempdir().expect("a scratch directory");
        let points = f32_points(stem);
        let lines: Vec<String> = points.iter().map(|p| p.line.clone()).collect();
        let (files, _) = f32_sources(stem, &lines, dir.path());
        let out = run(&host_build(stem, &files, dir.path()), "");
        compare_f32(stem, "host", &points, &out);
    }
}

/// The f32 C of every block spec built for a Cortex-M4F and run on QEMU's mps2-an386: each
/// u_c within the f32 rounding bound of the f64 law, as on the host (newlib's sinf and cosf
/// round otherwise than glibc's, so the two differ by ulps, which the bound covers; the
/// largest difference is reported), and no law function computes in double.
#[test]
fn the_f32_block_c_runs_on_an_emulated_cortex_m4f_as_on_the_host() {
    if !cortex_m4_requested() {
        return;
    }
    for stem in SPECS {
        let dir = tempfile::tempdir().expect("a scratch directory");
        let points = f32_points(stem);
        let lines: Vec<String> = points.iter().map(|p| p.line.clone()).collect();
        let (files, prefix) = f32_sources(stem, &lines, dir.path());
        let host = host_build(stem, &files, dir.path());
        let on_host = compare_f32(stem, "host", &points, &run(&host, ""));
        let elf = cortex_m4_image(dir.path(), &files, "harness.c", &prefix);
        let emulated: Vec<String> = cortex_m4_run(&elf).lines().map(str::to_owned).collect();
        let on_target = compare_f32(stem, "cortex-m4f", &points, &emulated);
        let largest = (on_host.iter().zip(&on_target))
            .flat_map(|(h, t)| h.iter().zip(t))
            .map(|(h, t)| ((*h as f32).to_bits() as i64 - (*t as f32).to_bits() as i64).abs())
            .max()
            .unwrap_or(0);
        eprintln!(
            "cortex-m4f {stem}: u_c within the rounding bound at every point; at most {largest} ulps from the host's"
        );
        let disassembly = tool("arm-none-eabi-objdump", &["-d".as_ref(), elf.as_os_str()]);
        assert_single_precision(stem, &prefix, &disassembly, 4);
    }
}
