//! The C backend on the host: the C of every spec, in both float types, compiles clean under
//! the strictest warnings firmware engineers use, and computes what the generated Rust does
//! at every CasADi fixture point (its floats are the run-time tape's, bit for bit, as
//! `tests/tape.rs` holds): f64 within 1e-10 relative, f32 within the running rounding bound
//! of the f32 computation. The command-only functions give the whole law's u_c bit for bit,
//! and so do the unchecked ones wherever the point passes `<p>_check_point`; the domain checks
//! refuse with their codes, alone and in the checked functions, which then write nothing.

mod common;

use backstep_design::{CHeader, Design, FloatType, LawKind, Spec, design_from_spec};
use backstep_eval::{Point, Tape};
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "common/c_flags.rs"]
mod c_flags;
use c_flags::{STRICT, strict_for};
#[path = "common/cortex_m4.rs"]
mod cortex_m4;
use cortex_m4::{
    CORTEX_M4F, assert_single_precision, cortex_m4_image, cortex_m4_requested, cortex_m4_run, tool,
};

/// f32's unit roundoff.
const UNIT: f64 = 1.0 / 16_777_216.0;

fn design_in(stem: &str, float: FloatType) -> Design {
    let path = common::root().join("specs").join(format!("{stem}.toml"));
    let text = std::fs::read_to_string(&path).expect("spec");
    let mut spec =
        Spec::from_toml(&text, stem, proc_macro2::Span::call_site()).expect("the spec reads");
    spec.float = Some(float);
    design_from_spec(&spec).expect("the spec designs")
}

/// Where a harness reads its points.
enum Points<'a> {
    /// Standard input, a line per point.
    Stdin,
    /// Compiled in, for a target without a terminal (the emulated Cortex-M4F).
    Embedded(&'a [String]),
}

/// A harness that reads points and prints, for each, both laws' status and every signal
/// (or the command's u_c and the whole law's, for the bit-for-bit check).
fn harness(prefix: &str, float: FloatType, points: &Points<'_>) -> String {
    let upper = prefix.to_ascii_uppercase();
    let t = match float {
        FloatType::F64 => "double",
        FloatType::F32 => "float",
    };
    let next = reader(points);
    format!(
        r#"#include "{prefix}.h"
#include <stddef.h>
#include <stdio.h>

{next}

static int read_all({t} *values, int count) {{
    int i;
    for (i = 0; i < count; ++i) {{
        double v;
        if (!next(&v)) {{
            return 0;
        }}
        values[i] = ({t})v;
    }}
    return 1;
}}

static void print_all(const {t} *values, size_t count) {{
    size_t i;
    for (i = 0; i < count; ++i) {{
        printf(" %.17g", (double)values[i]);
    }}
}}

int main(void) {{
    {t} x[{upper}_ORDER], y_d[{upper}_JET_LEN], y_lo[{upper}_JET_LEN], y_hi[{upper}_JET_LEN];
    {t} k[{upper}_GAIN_COUNT], params[{upper}_PARAM_COUNT + 1], scalars[6];
    {prefix}_actuator actuator;
    while (read_all(x, {upper}_ORDER) && read_all(scalars, 6) && read_all(y_d, {upper}_JET_LEN)
           && read_all(y_lo, {upper}_JET_LEN) && read_all(y_hi, {upper}_JET_LEN)
           && read_all(k, {upper}_GAIN_COUNT) && read_all(params, {upper}_PARAM_COUNT)) {{
        {prefix}_tracking_signals tracking;
        {prefix}_constrained_signals constrained;
        {t} command = ({t})-12345.0;
        {t} constrained_command = ({t})-12345.0;
        int status;
        actuator.u_min = scalars[2];
        actuator.u_max = scalars[3];
        actuator.p1 = scalars[4];
        actuator.p2 = scalars[5];
        status = {prefix}_tracking(x, scalars[0], y_d, k, params, &actuator, &tracking);
        printf("tracking %d", status);
        if (status == {upper}_OK) {{
            print_all((const {t} *)&tracking, sizeof tracking / sizeof({t}));
        }}
        status = {prefix}_tracking_command(x, scalars[0], y_d, k, params, &actuator, &command);
        printf("\ncommand %d %.17g\n", status, (double)command);
        status = {prefix}_check_point(x, scalars[0], y_d, k, params, &actuator);
        {prefix}_tracking_command_unchecked(x, scalars[0], y_d, k, params, &actuator, &command);
        printf("unchecked %d %.17g\n", status, (double)command);
        status = {prefix}_constrained(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &constrained);
        printf("constrained %d", status);
        if (status == {upper}_OK) {{
            print_all((const {t} *)&constrained, sizeof constrained / sizeof({t}));
        }}
        status = {prefix}_constrained_command(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &constrained_command);
        printf("\nconstrained_command %d %.17g\n", status, (double)constrained_command);
        status = {prefix}_check_constrained_point(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator);
        {prefix}_constrained_command_unchecked(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &constrained_command);
        printf("constrained_unchecked %d %.17g\n", status, (double)constrained_command);
    }}
    return 0;
}}
"#
    )
}

/// A harness's `next(double *v)`, which reads the next number of its points: from standard
/// input, or from the points compiled in.
fn reader(points: &Points<'_>) -> String {
    match points {
        Points::Stdin => {
            "static int next(double *v) {\n    return scanf(\"%lf\", v) == 1;\n}".to_owned()
        }
        Points::Embedded(lines) => {
            let numbers: Vec<&str> = lines.iter().flat_map(|l| l.split_whitespace()).collect();
            format!(
                "static const double inputs[] = {{ {} }};\nstatic size_t cursor = 0;\nstatic int next(double *v) {{\n    if (cursor == sizeof inputs / sizeof inputs[0]) {{\n        return 0;\n    }}\n    *v = inputs[cursor++];\n    return 1;\n}}",
                numbers.join(", ")
            )
        }
    }
}

/// Writes a design's C and the harness into `dir`, compiles them with the strict flags and
/// returns the program.
fn build(design: &Design, float: FloatType, dir: &Path) -> PathBuf {
    let files = backstep_design::expand_to_c(
        design,
        &CHeader {
            dynamics: vec![],
            version: "test".to_owned(),
        },
    )
    .expect("a single-input design prints as C");
    std::fs::write(dir.join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.join(&files.source_name), &files.source).expect("source");
    let prefix = files.header_name.trim_end_matches(".h");
    std::fs::write(
        dir.join("harness.c"),
        harness(prefix, float, &Points::Stdin),
    )
    .expect("harness");
    compile(dir, &files, "harness", &format!("{prefix} ({float:?})"))
}

/// Compiles `files` with the harness `<harness>.c` beside them in `dir` under the strict
/// flags, failing the test with gcc's messages where they do not compile clean.
fn compile(dir: &Path, files: &backstep_design::CFiles, harness: &str, what: &str) -> PathBuf {
    let sources = [
        dir.join(&files.source_name),
        dir.join(format!("{harness}.c")),
    ];
    let flags = strict_for(files.source.lines().count());
    compile_sources(&sources, &flags, &dir.join(harness), what)
}

/// Compiles and links `sources` with `flags` into `program`, failing the test with gcc's
/// messages where they do not compile clean.
fn compile_sources(sources: &[PathBuf], flags: &[&str], program: &Path, what: &str) -> PathBuf {
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let output = Command::new(&compiler)
        .args(flags)
        .args(sources)
        .arg("-lm")
        .arg("-o")
        .arg(program)
        .output()
        .expect("the C compiler runs");
    assert!(
        output.status.success(),
        "{what} does not compile clean:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    program.to_path_buf()
}

/// A point as the harness reads it: x, u, delta, the actuator, the jets, the gains, the
/// parameters.
fn point_line(design: &Design, point: &Point) -> String {
    let jet = design.jet_len();
    let or_reference = |v: &[f64], offset: f64| -> Vec<f64> {
        if v.is_empty() {
            point.y_d.iter().map(|y| y + offset).collect()
        } else {
            v.to_vec()
        }
    };
    let mut values: Vec<f64> = point.x.clone();
    values.extend([
        point.u,
        point.delta.unwrap_or(0.1),
        point.u_min,
        point.u_max,
        point.p1,
        point.p2,
    ]);
    values.extend(&point.y_d);
    values.extend(or_reference(&point.lo, -10.0).iter().take(jet));
    values.extend(or_reference(&point.hi, 10.0).iter().take(jet));
    values.extend(&point.k);
    values.extend(
        design
            .model()
            .params()
            .iter()
            .map(|p| p.default.unwrap_or(0.0)),
    );
    let cells: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
    cells.join(" ")
}

/// The harness's answers: per point, each law's status and values, each command's, and
/// each law's domain check with its unchecked command.
struct Answer {
    tracking: (i32, Vec<f64>),
    command: (i32, f64),
    unchecked: (i32, f64),
    constrained: (i32, Vec<f64>),
    constrained_command: (i32, f64),
    constrained_unchecked: (i32, f64),
}

fn run(program: &Path, lines: &[String]) -> Vec<Answer> {
    parse(&run_text(program, lines))
}

/// A harness's output: six lines per point; lines starting with `#` are reports.
fn parse(text: &str) -> Vec<Answer> {
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().collect())
        .collect();
    let status = |row: &[&str]| -> i32 { row[1].parse().expect("a status") };
    let numbers = |row: &[&str]| -> Vec<f64> {
        row[2..]
            .iter()
            .map(|v| v.parse().expect("a number"))
            .collect()
    };
    rows.chunks(6)
        .map(|chunk| Answer {
            tracking: (status(&chunk[0]), numbers(&chunk[0])),
            command: (status(&chunk[1]), numbers(&chunk[1])[0]),
            unchecked: (status(&chunk[2]), numbers(&chunk[2])[0]),
            constrained: (status(&chunk[3]), numbers(&chunk[3])),
            constrained_command: (status(&chunk[4]), numbers(&chunk[4])[0]),
            constrained_unchecked: (status(&chunk[5]), numbers(&chunk[5])[0]),
        })
        .collect()
}

/// The tape's outputs (the generated Rust's floats) at a point, their rounding bounds for
/// the same computation in f32, and the largest magnitude any step takes.
fn rust_law(design: &Design, law: LawKind, point: &Point) -> (Vec<f64>, Vec<f64>, f64) {
    let tape = Tape::compile(design, law);
    let mut registers = tape.registers();
    tape.run(&mut registers, |var| {
        point.leaf(design, var).expect("every leaf has a value")
    });
    let bounds = tape.rounding_bounds(&registers, UNIT);
    let largest = registers
        .values()
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let (values, bounds) = (0..tape.output_count())
        .map(|i| (tape.output(&registers, i), tape.output_of(&bounds, i)))
        .unzip();
    (values, bounds, largest)
}

/// Both laws of one spec in one float type, at every fixture point; how many points took
/// an f32 computation past f32's range.
fn check_spec(stem: &str, float: FloatType) -> usize {
    let design = design_in(stem, float);
    let fixture = common::fixture(stem);
    let dir = tempfile::tempdir().expect("temp dir");
    let program = build(&design, float, dir.path());
    let points = fixture_points(&fixture);
    let lines: Vec<String> = points.iter().map(|(p, _)| point_line(&design, p)).collect();
    let answers = run(&program, &lines);
    compare(stem, float, &design, &points, &answers)
}

/// The fixture's points, each with the law it is a point of.
fn fixture_points(fixture: &common::Fixture) -> Vec<(&Point, LawKind)> {
    fixture
        .points
        .iter()
        .map(|p| (&p.point, LawKind::Tracking))
        .chain(
            fixture
                .constrained_points
                .iter()
                .map(|p| (&p.point, LawKind::Constrained)),
        )
        .collect()
}

/// The C's answers at the points against the generated Rust in f64; how many points took
/// an f32 computation past f32's range.
fn compare(
    stem: &str,
    float: FloatType,
    design: &Design,
    points: &[(&Point, LawKind)],
    answers: &[Answer],
) -> usize {
    let design_f64 = common::design(stem);
    assert_eq!(answers.len(), points.len(), "{stem}: one answer per point");
    let mut beyond_f32 = 0;
    for (i, ((point, law), answer)) in points.iter().zip(answers).enumerate() {
        let ((status, got), (command_status, command), unchecked) = match law {
            LawKind::Tracking => (&answer.tracking, answer.command, answer.unchecked),
            LawKind::Constrained => (
                &answer.constrained,
                answer.constrained_command,
                answer.constrained_unchecked,
            ),
        };
        let what = format!("{stem} {float:?} {law:?} point {i}");
        // The unchecked command computes what the checked one does, bit for bit, wherever the
        // point passes its check (a value past f32's range is the checked command's refusal,
        // not the check's).
        assert_eq!(
            unchecked.0, 0,
            "{what}: a fixture point passes the domain check"
        );
        if command_status == 0 {
            assert_eq!(
                unchecked.1.to_bits(),
                command.to_bits(),
                "{what}: the unchecked command is the checked one's u_c"
            );
        }
        let (want, bound, largest) = rust_law(&design_f64, *law, point);
        // In f32 a high-order law can pass f32's range on the way (the f64 computation shows
        // where); the C law then refuses as non-finite, and says so, never answering NaN.
        // The command computes u_c's part of the law only, which may stay in range.
        let u_c_index = 3 * design.model().order() + 2;
        if float == FloatType::F32 && largest > f64::from(f32::MAX) {
            assert_eq!(*status, 4, "{what}: past f32's range");
            match command_status {
                4 => {}
                0 => assert!(
                    (command - want[u_c_index]).abs() <= 1.01 * bound[u_c_index],
                    "{what}: the command {command:e} against {:e}",
                    want[u_c_index]
                ),
                other => panic!("{what}: the command refused with {other}"),
            }
            beyond_f32 += 1;
            continue;
        }
        assert_eq!(*status, 0, "{what}: refused");
        assert_eq!(command_status, 0, "{what}: the command refused");
        assert_eq!(got.len(), want.len(), "{what}: every signal");
        for (j, ((g, w), b)) in got.iter().zip(&want).zip(&bound).enumerate() {
            match float {
                FloatType::F64 => {
                    common::assert_close(&format!("{what} signal {j}"), *g, *w, 1e-10)
                }
                FloatType::F32 => assert!(
                    g.is_finite() && (g - w).abs() <= 1.01 * b,
                    "{what} signal {j}: f32 C {g:e}, f64 Rust {w:e}, beyond the rounding bound {b:e}"
                ),
            }
        }
        // u_c is the table's third signal after the three vectors: rho, h, u_c.
        let u_c = got[u_c_index];
        assert_eq!(
            command.to_bits(),
            u_c.to_bits(),
            "{what}: the command is the law's u_c"
        );
    }
    beyond_f32
}

/// The specs whose known laws these tests hold: all but the adaptive ones, whose known laws
/// are their base specs' exactly (`specs/*_adaptive.toml` list a base spec's parameters as
/// unknown) and whose C `the_c_adaptive_laws_agree_with_the_design` compiles and runs.
fn known_stems() -> impl Iterator<Item = &'static str> {
    common::SPEC_STEMS
        .iter()
        .copied()
        .filter(|stem| !stem.ends_with("_adaptive"))
}

#[test]
fn the_c_of_every_spec_in_f64_agrees_with_the_generated_rust() {
    for stem in known_stems() {
        assert_eq!(check_spec(stem, FloatType::F64), 0);
    }
}

#[test]
fn the_c_of_every_spec_in_f32_agrees_within_the_rounding_bound() {
    let mut beyond = Vec::new();
    for stem in known_stems() {
        let count = check_spec(stem, FloatType::F32);
        if count > 0 {
            beyond.push((stem, count));
        }
    }
    // Only the highest orders meet f32's range, and not at most points.
    for (stem, count) in &beyond {
        assert!(
            ["chain10", "chain11", "chain12"].contains(stem) && *count <= 12,
            "{stem}: {count} points past f32's range"
        );
    }
}

/// Points outside the domain get their codes, and nothing is written.
#[test]
fn the_c_laws_refuse_outside_the_domain_and_write_nothing() {
    let design = common::design("paper");
    let dir = tempfile::tempdir().expect("temp dir");
    let program = build(&design, FloatType::F64, dir.path());
    let fixture = common::fixture("paper");
    let good = fixture.constrained_points[0].point.clone();
    let with = |change: &dyn Fn(&mut Point)| {
        let mut p = good.clone();
        change(&mut p);
        point_line(&design, &p)
    };
    let lines = vec![
        with(&|p| p.u = p.u_max),          // u at its bound: 2
        with(&|p| p.x[1] = f64::NAN),      // a NaN state: 4
        with(&|p| p.k[0] = 0.0),           // a gain <= 0: 1
        with(&|p| p.x[0] = p.hi[0] + 1.0), // y above its bound (barrier only): 5
        with(&|p| p.delta = Some(-1.0)),   // delta <= 0 (barrier only): 1
    ];
    let answers = run(&program, &lines);
    let codes: Vec<(i32, i32, i32, i32)> = answers
        .iter()
        .map(|a| {
            (
                a.tracking.0,
                a.command.0,
                a.constrained.0,
                a.constrained_command.0,
            )
        })
        .collect();
    assert_eq!(
        codes,
        [
            (2, 2, 2, 2),
            (4, 4, 4, 4),
            (1, 1, 1, 1),
            (0, 0, 5, 5),
            (0, 0, 1, 1)
        ]
    );
    // The domain checks alone give the checked functions' codes.
    let checks: Vec<(i32, i32)> = answers
        .iter()
        .map(|a| (a.unchecked.0, a.constrained_unchecked.0))
        .collect();
    assert_eq!(checks, [(2, 2), (4, 4), (1, 1), (0, 5), (0, 1)]);
    for (i, answer) in answers.iter().enumerate() {
        if answer.command.0 != 0 {
            assert_eq!(answer.command.1, -12345.0, "line {i}: *u_c untouched");
        }
        if answer.constrained_command.0 != 0 {
            assert_eq!(
                answer.constrained_command.1, -12345.0,
                "line {i}: *u_c untouched"
            );
        }
    }
}

/// The runtime and the generated C refuse the same u at the actuator's bounds, by one rule
/// (u strictly inside (u_min, u_max), compared exactly), with the matching status: the
/// runtime's `SaturationReached` for the C's U_OUTSIDE_BOUNDS (2); and where u is inside but
/// the law's arithmetic overflows next to a bound, both compute the same law and both
/// refuse its non-finite values (the C's NON_FINITE, 4). Every u within a few ulps of both
/// bounds, and a spread across and beyond the interval, for three exponents gamma (2, where
/// the runtime's h(u) multiplies; 3 and 0.5, where it calls powf).
#[test]
fn the_c_and_the_runtime_refuse_the_same_inputs_at_the_actuators_bounds() {
    let path = common::root().join("specs/paper.toml");
    let text = std::fs::read_to_string(&path).expect("spec");
    let fixture = common::fixture("paper");
    let good = fixture.constrained_points[0].point.clone();
    for gamma in ["2.0", "3.0", "0.5"] {
        let spec_text = format!("gamma = {gamma}\n{text}");
        let spec = Spec::from_toml(&spec_text, "paper.toml", proc_macro2::Span::call_site())
            .expect("the spec reads");
        let design = design_from_spec(&spec).expect("the spec designs");
        let dir = tempfile::tempdir().expect("temp dir");
        let program = build(&design, FloatType::F64, dir.path());
        let mut inputs = Vec::new();
        for bound in [good.u_min, good.u_max] {
            let (mut below, mut above) = (bound, bound);
            inputs.push(bound);
            for _ in 0..4 {
                below = below.next_down();
                above = above.next_up();
                inputs.extend([below, above]);
            }
        }
        inputs.extend(
            (0..=40)
                .map(|i| 1.2 * good.u_min + f64::from(i) / 40.0 * 1.2 * (good.u_max - good.u_min)),
        );
        let points: Vec<Point> = (inputs.iter())
            .map(|&u| Point { u, ..good.clone() })
            .collect();
        let lines: Vec<String> = points.iter().map(|p| point_line(&design, p)).collect();
        let answers = run(&program, &lines);
        let runtime_status = |law: LawKind, point: &Point| -> i32 {
            // `backstep eval`'s path: the runtime's domain, then the law, every value finite.
            let checked = point.check_domain(&design, law == LawKind::Constrained);
            match checked.and_then(|()| backstep_eval::evaluate_signals(&design, law, point)) {
                Ok(_) => 0,
                Err(backstep_eval::PointError::Domain(
                    backstep::ControlError::SaturationReached { .. }
                    | backstep::ControlError::ActuatorOutOfBounds { .. },
                )) => 2,
                Err(backstep_eval::PointError::Domain(
                    backstep::ControlError::NonFiniteSignal { .. },
                )) => 4,
                Err(other) => panic!("gamma {gamma}, u = {:e}: {other}", point.u),
            }
        };
        for (point, answer) in points.iter().zip(&answers) {
            let inside = good.u_min < point.u && point.u < good.u_max;
            let c = (answer.tracking.0, answer.constrained.0);
            let runtime = (
                runtime_status(LawKind::Tracking, point),
                runtime_status(LawKind::Constrained, point),
            );
            assert_eq!(
                runtime, c,
                "gamma {gamma}, u = {:e}: the runtime's status (left) and the C's (right)",
                point.u
            );
            assert_eq!(c.0 == 2, !inside, "gamma {gamma}, u = {:e}", point.u);
        }
    }
}

/// The same spec gives the same files, byte for byte.
#[test]
fn the_c_files_are_deterministic() {
    let header = CHeader::default();
    let a = backstep_design::expand_to_c(&common::design("sixth_order"), &header)
        .expect("a single-input design prints as C");
    let b = backstep_design::expand_to_c(&common::design("sixth_order"), &header)
        .expect("a single-input design prints as C");
    assert_eq!(a, b);
}

/// The f32 C of the paper plant and `sixth_order`, built for a Cortex-M4F and run on QEMU's
/// mps2-an386: every law at every fixture point agrees with the generated Rust within the f32
/// rounding bound, as on the host; no law function holds a double-precision instruction or
/// calls a double routine; each law's code size and its instructions per evaluation (counted
/// by QEMU's `-icount`, so the same every run) are reported.
#[test]
fn the_f32_c_runs_on_an_emulated_cortex_m4f_as_on_the_host() {
    if !cortex_m4_requested() {
        return;
    }
    for stem in ["paper", "sixth_order"] {
        let design = design_in(stem, FloatType::F32);
        let fixture = common::fixture(stem);
        let points = fixture_points(&fixture);
        let lines: Vec<String> = points.iter().map(|(p, _)| point_line(&design, p)).collect();
        let dir = tempfile::tempdir().expect("temp dir");
        let files = backstep_design::expand_to_c(&design, &CHeader::default())
            .expect("a single-input design prints as C");
        std::fs::write(dir.path().join(&files.header_name), &files.header).expect("header");
        std::fs::write(dir.path().join(&files.source_name), &files.source).expect("source");
        let prefix = files.header_name.trim_end_matches(".h").to_owned();
        let harness_text = harness(&prefix, FloatType::F32, &Points::Embedded(&lines))
            .replace("    return 0;\n}\n", &timing(&prefix))
            .replace(
                "int main(void) {",
                "/* 1000 instructions, for the count's calibration. */\n__attribute__((noinline)) static int calibration(void) {\n    __asm__ volatile(\".rept 1000\\n nop\\n .endr\");\n    return 0;\n}\n\nint main(void) {",
            );
        std::fs::write(dir.path().join("harness.c"), harness_text).expect("harness");
        let elf = cortex_m4_image(dir.path(), &files, "harness.c", &prefix);
        let output = cortex_m4_run(&elf);
        let answers = parse(&output);
        compare(stem, FloatType::F32, &design, &points, &answers);

        // The machine code: single precision only in every function the files define.
        let disassembly = tool("arm-none-eabi-objdump", &["-d".as_ref(), elf.as_os_str()]);
        assert_single_precision(stem, &prefix, &disassembly, 8);

        // Sizes and instruction counts, for docs/c.md.
        let sizes = tool(
            "arm-none-eabi-nm",
            &["-S".as_ref(), "--size-sort".as_ref(), elf.as_os_str()],
        );
        for line in sizes.lines().filter(|l| l.contains(&format!(" {prefix}_"))) {
            let fields: Vec<&str> = line.split_whitespace().collect();
            if let [_, size, _, name] = fields[..] {
                let bytes = u64::from_str_radix(size, 16).expect("a hex size");
                eprintln!("cortex-m4f {name}: {bytes} bytes");
            }
        }
        // `# ticks NAME RUNS TICKS`. Under `-icount shift=0` QEMU's clock advances one
        // nanosecond per instruction, so SysTick's ticks count instructions, at a rate the
        // calibration (1000 nops a run) measures.
        let ticks: Vec<(String, f64)> = output
            .lines()
            .filter(|l| l.starts_with("# ticks"))
            .map(|line| {
                let fields: Vec<&str> = line.split_whitespace().collect();
                let runs: f64 = fields[3].parse().expect("runs");
                let ticks: f64 = fields[4].parse().expect("ticks");
                (fields[2].to_owned(), ticks / runs)
            })
            .collect();
        let per_tick = match ticks.first() {
            Some((name, calibration)) if name == "calibration" && *calibration > 0.0 => {
                1000.0 / calibration
            }
            _ => panic!("{stem}: no calibration in {output}"),
        };
        for (name, per_call) in &ticks[1..] {
            let instructions = per_call * per_tick;
            assert!(
                instructions > 10.0,
                "{stem}: {name}: {instructions} is not a count"
            );
            eprintln!("cortex-m4f {prefix}_{name}: {instructions:.0} instructions per call");
        }
    }
}

/// A harness's end on the Cortex-M4F: each command and whole law timed by SysTick over many
/// calls at the first point, reported as `# ticks NAME RUNS TICKS`.
fn timing(prefix: &str) -> String {
    let upper = prefix.to_ascii_uppercase();
    format!(
        r##"    {{
        volatile unsigned int *const csr = (volatile unsigned int *)0xE000E010u;
        volatile unsigned int *const rvr = (volatile unsigned int *)0xE000E014u;
        volatile unsigned int *const cvr = (volatile unsigned int *)0xE000E018u;
        {prefix}_tracking_signals tracking;
        {prefix}_constrained_signals constrained;
        float u_c;
        unsigned int start, end;
        int i;
        cursor = 0;
        (void)(read_all(x, {upper}_ORDER) && read_all(scalars, 6) && read_all(y_d, {upper}_JET_LEN)
               && read_all(y_lo, {upper}_JET_LEN) && read_all(y_hi, {upper}_JET_LEN)
               && read_all(k, {upper}_GAIN_COUNT) && read_all(params, {upper}_PARAM_COUNT));
        actuator.u_min = scalars[2];
        actuator.u_max = scalars[3];
        actuator.p1 = scalars[4];
        actuator.p2 = scalars[5];
        *rvr = 0xFFFFFFu;
        *cvr = 0u;
        *csr = 5u; /* enabled, the processor's clock, no interrupt */
#define BACKSTEP_TIME(NAME, CALL) \
        start = *cvr; \
        for (i = 0; i < 200; ++i) {{ (void)(CALL); }} \
        end = *cvr; \
        printf("# ticks %s 200 %u\n", NAME, (start - end) & 0xFFFFFFu);
        /* The calibration: 200 runs of 1000 nops, 200 * 1000 instructions and the loop's few. */
        BACKSTEP_TIME("calibration", calibration())
        BACKSTEP_TIME("tracking_command", {prefix}_tracking_command(x, scalars[0], y_d, k, params, &actuator, &u_c))
        BACKSTEP_TIME("tracking_command_unchecked", ({prefix}_tracking_command_unchecked(x, scalars[0], y_d, k, params, &actuator, &u_c), 0))
        BACKSTEP_TIME("check_point", {prefix}_check_point(x, scalars[0], y_d, k, params, &actuator))
        BACKSTEP_TIME("tracking", {prefix}_tracking(x, scalars[0], y_d, k, params, &actuator, &tracking))
        BACKSTEP_TIME("constrained_command", {prefix}_constrained_command(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &u_c))
        BACKSTEP_TIME("constrained_command_unchecked", ({prefix}_constrained_command_unchecked(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &u_c), 0))
        BACKSTEP_TIME("constrained", {prefix}_constrained(x, scalars[0], y_d, y_lo, y_hi, k, scalars[1], params, &actuator, &constrained))
    }}
    return 0;
}}
"##
    )
}

#[backstep::plant(spec = "specs/paper.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct Paper32 {
    pub a: f32,
}

/// C1 for 5 s on the emulated Cortex-M4F (`tests/cortex_m4/c1.c`: the f32 sampled step of the
/// generated C against its own RK4 model of the plant and the actuator) against the Rust
/// simulation of the f32 controller in the physical semantics: the states within 1e-5 every
/// 0.5 s.
#[test]
fn the_paper_closed_loop_on_the_emulated_cortex_m4f_follows_the_rust_simulation() {
    use backstep::prelude::*;
    use backstep::sim::{ActuatorSemantics, SampledConfig, simulate_sampled_with_plant};
    use backstep::{Sampling, Sinusoid, TrackingController};
    if !cortex_m4_requested() {
        return;
    }
    let support = common::root().join("tests/cortex_m4");
    let design = design_in("paper", FloatType::F32);
    let dir = tempfile::tempdir().expect("temp dir");
    let files = backstep_design::expand_to_c(&design, &CHeader::default())
        .expect("a single-input design prints as C");
    std::fs::write(dir.path().join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.path().join(&files.source_name), &files.source).expect("source");
    let elf = dir.path().join("c1.elf");
    let mut args: Vec<std::ffi::OsString> =
        CORTEX_M4F.iter().chain(&STRICT).map(Into::into).collect();
    args.extend([
        "--specs=rdimon.specs".into(),
        "-nostartfiles".into(),
        "-I".into(),
        dir.path().as_os_str().to_owned(),
        "-T".into(),
        support.join("mps2_an386.ld").into_os_string(),
        support.join("startup.c").into_os_string(),
        dir.path().join(&files.source_name).into_os_string(),
        support.join("c1.c").into_os_string(),
        "-lm".into(),
        "-o".into(),
        elf.clone().into_os_string(),
    ]);
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    tool("arm-none-eabi-gcc", &args);
    let output = tool(
        "timeout",
        &[
            "300".as_ref(),
            "qemu-system-arm".as_ref(),
            "-M".as_ref(),
            "mps2-an386".as_ref(),
            "-nographic".as_ref(),
            "-semihosting-config".as_ref(),
            "enable=on,target=native".as_ref(),
            "-kernel".as_ref(),
            elf.as_os_str(),
        ],
    );
    let emulated: Vec<[f64; 4]> = output
        .lines()
        .filter_map(|l| l.strip_prefix("# state "))
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|v| v.parse().expect("a number"))
                .collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    assert_eq!(emulated.len(), 10, "a state every 0.5 s: {output}");

    // The same run in Rust: the f32 controller of the generated Rust on the f64 plant.
    let law = TrackingController::new(
        Paper32::SPEC_DEFAULTS,
        Sinusoid::<f32> {
            offset: 0.2,
            amplitude: 0.3,
            frequency: 1.0,
            phase: 0.0,
        },
        [2.0; 3],
        common::ACTUATOR.to(),
    )
    .expect("valid");
    let mut controller = backstep::SampledController::new(
        law,
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid");
    let config = SampledConfig {
        actuator: ActuatorSemantics::Physical,
        record_every: 1,
        ..SampledConfig::new(5.0)
    };
    let run = simulate_sampled_with_plant(
        &mut controller,
        &common::Paper::SPEC_DEFAULTS,
        SVector::from([0.0, 0.0]),
        &config,
    )
    .expect("runs");
    let mut largest: f64 = 0.0;
    for [t, x1, x2, u] in emulated {
        // Sample k's record (its time is the controller's, rounded to f32).
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let index = (t * 1e3).round() as usize;
        let record = &run.trace.records[index];
        assert!(
            (record.t - t).abs() < 1e-6,
            "record {index} is at t = {}",
            record.t
        );
        for (name, emulated, rust) in [
            ("x1", x1, record.x[0]),
            ("x2", x2, record.x[1]),
            ("u", u, record.u),
        ] {
            assert!(
                (emulated - rust).abs() <= 1e-5,
                "t = {t}: {name} {emulated} on the Cortex-M4F, {rust} in Rust"
            );
            largest = largest.max((emulated - rust).abs());
        }
    }
    eprintln!("cortex-m4f C1: the largest difference from the Rust run is {largest:e}");
}

/// A harness for the adaptive laws in a float type: per point, the line of [`point_line`]
/// then theta_hat and Gamma; printed, for each adaptive law, its status with every signal and
/// theta_hat', its checked command (u_c, theta_hat') and its check with the unchecked command.
fn adaptive_harness(prefix: &str, float: FloatType, points: &Points<'_>) -> String {
    let up = prefix.to_ascii_uppercase();
    let t = match float {
        FloatType::F64 => "double",
        FloatType::F32 => "float",
    };
    let next = reader(points);
    format!(
        r#"#include "{prefix}.h"
#include <stddef.h>
#include <stdio.h>

{next}

static int read_all({t} *values, int count) {{
    int i;
    for (i = 0; i < count; ++i) {{
        double v;
        if (!next(&v)) {{
            return 0;
        }}
        values[i] = ({t})v;
    }}
    return 1;
}}

static void print_all(const {t} *values, size_t count) {{
    size_t i;
    for (i = 0; i < count; ++i) {{
        printf(" %.17g", (double)values[i]);
    }}
}}

int main(void) {{
    {t} x[{up}_ORDER], y_d[{up}_JET_LEN], y_lo[{up}_JET_LEN], y_hi[{up}_JET_LEN];
    {t} k[{up}_GAIN_COUNT], params[{up}_PARAM_COUNT + 1], s[6];
    {t} theta_hat[{up}_UNKNOWN_COUNT], adaptation[{up}_UNKNOWN_COUNT], rates[{up}_UNKNOWN_COUNT];
    {prefix}_actuator actuator;
    while (read_all(x, {up}_ORDER) && read_all(s, 6) && read_all(y_d, {up}_JET_LEN)
           && read_all(y_lo, {up}_JET_LEN) && read_all(y_hi, {up}_JET_LEN)
           && read_all(k, {up}_GAIN_COUNT) && read_all(params, {up}_PARAM_COUNT)
           && read_all(theta_hat, {up}_UNKNOWN_COUNT) && read_all(adaptation, {up}_UNKNOWN_COUNT)) {{
        {prefix}_tracking_signals tracking;
        {prefix}_constrained_signals constrained;
        {t} u_c = ({t})-12345.0;
        int status;
        actuator.u_min = s[2];
        actuator.u_max = s[3];
        actuator.p1 = s[4];
        actuator.p2 = s[5];
        status = {prefix}_adaptive_tracking(x, s[0], theta_hat, y_d, k, adaptation, params, &actuator, &tracking, rates);
        printf("tracking %d", status);
        if (status == {up}_OK) {{
            print_all((const {t} *)&tracking, sizeof tracking / sizeof({t}));
            print_all(rates, {up}_UNKNOWN_COUNT);
        }}
        u_c = ({t})-12345.0;
        status = {prefix}_adaptive_tracking_command(x, s[0], theta_hat, y_d, k, adaptation, params, &actuator, &u_c, rates);
        printf("\ncommand %d %.17g", status, (double)u_c);
        print_all(rates, {up}_UNKNOWN_COUNT);
        status = {prefix}_check_adaptive_point(x, s[0], theta_hat, y_d, k, adaptation, params, &actuator);
        {prefix}_adaptive_tracking_command_unchecked(x, s[0], theta_hat, y_d, k, adaptation, params, &actuator, &u_c, rates);
        printf("\nunchecked %d %.17g", status, (double)u_c);
        print_all(rates, {up}_UNKNOWN_COUNT);
        status = {prefix}_adaptive_constrained(x, s[0], theta_hat, y_d, y_lo, y_hi, k, adaptation, s[1], params, &actuator, &constrained, rates);
        printf("\nconstrained %d", status);
        if (status == {up}_OK) {{
            print_all((const {t} *)&constrained, sizeof constrained / sizeof({t}));
            print_all(rates, {up}_UNKNOWN_COUNT);
        }}
        u_c = ({t})-12345.0;
        status = {prefix}_adaptive_constrained_command(x, s[0], theta_hat, y_d, y_lo, y_hi, k, adaptation, s[1], params, &actuator, &u_c, rates);
        printf("\nconstrained_command %d %.17g", status, (double)u_c);
        print_all(rates, {up}_UNKNOWN_COUNT);
        status = {prefix}_check_adaptive_constrained_point(x, s[0], theta_hat, y_d, y_lo, y_hi, k, adaptation, s[1], params, &actuator);
        {prefix}_adaptive_constrained_command_unchecked(x, s[0], theta_hat, y_d, y_lo, y_hi, k, adaptation, s[1], params, &actuator, &u_c, rates);
        printf("\nconstrained_unchecked %d %.17g", status, (double)u_c);
        print_all(rates, {up}_UNKNOWN_COUNT);
        printf("\n");
    }}
    return 0;
}}
"#
    )
}

/// The adaptive specs, whose C the adaptive tests hold.
fn adaptive_stems() -> Vec<&'static str> {
    let stems: Vec<&str> = (common::SPEC_STEMS.iter().copied())
        .filter(|stem| stem.ends_with("_adaptive"))
        .collect();
    assert!(stems.len() >= 4);
    stems
}

/// The CasADi fixture's adaptive points of a spec, each with its law.
fn adaptive_points(fixture: &common::Fixture) -> Vec<(&Point, LawKind)> {
    (fixture.adaptive_points.iter())
        .map(|p| (&p.point, LawKind::Tracking))
        .chain(
            (fixture.adaptive_constrained_points.iter()).map(|p| (&p.point, LawKind::Constrained)),
        )
        .collect()
}

/// An adaptive law at a point by its tape in f64 (the design's, which `tests/adaptive.rs`
/// holds to CasADi): every signal and theta_hat', each value's first-order f32 rounding
/// bound, and the largest magnitude on the way.
fn adaptive_rust_law(design: &Design, law: LawKind, point: &Point) -> (Vec<f64>, Vec<f64>, f64) {
    let tape = Tape::adaptive(design, law);
    let mut registers = tape.registers();
    tape.run(&mut registers, |var| {
        point.leaf(design, var).expect("every leaf has a value")
    });
    let bounds = tape.rounding_bounds(&registers, UNIT);
    let largest = (registers.values().iter()).fold(0.0f64, |m, v| m.max(v.abs()));
    let (values, bounds) = (0..tape.output_count())
        .map(|i| (tape.output(&registers, i), tape.output_of(&bounds, i)))
        .unzip();
    (values, bounds, largest)
}

/// The adaptive harness's output at the points against the design in f64: each law's
/// status 0 and every value within 1e-10 relative (f64) or within the f32 rounding bound
/// (f32; a point whose f64 computation passes f32's range is refused as non-finite); each
/// command, checked and unchecked, the whole law's u_c and theta_hat' bit for bit. Returns
/// the rows, six a point.
fn compare_adaptive<'t>(
    what: &str,
    float: FloatType,
    design: &Design,
    points: &[(&Point, LawKind)],
    text: &'t str,
) -> Vec<Vec<&'t str>> {
    let rows: Vec<Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert!(rows.len() >= 6 * points.len(), "{what}: six lines a point");
    for (i, ((point, law), chunk)) in points.iter().zip(rows.chunks(6)).enumerate() {
        let what = format!("{what} {float:?} adaptive {law} point {i}");
        let offset = if *law == LawKind::Tracking { 0 } else { 3 };
        let [whole, command, unchecked] = [0, 1, 2].map(|j| &chunk[offset + j]);
        let numbers = |row: &[&str]| -> Vec<f64> {
            (row[2..].iter())
                .map(|v| v.parse().expect("a number"))
                .collect()
        };
        let (want, bound, largest) = adaptive_rust_law(design, *law, point);
        if float == FloatType::F32 && largest > f64::from(f32::MAX) {
            assert_eq!(whole[1], "4", "{what}: past f32's range");
            continue;
        }
        assert_eq!(
            [whole[1], command[1], unchecked[1]],
            ["0", "0", "0"],
            "{what}"
        );
        let got = numbers(whole);
        assert_eq!(got.len(), want.len(), "{what}: every signal and theta_hat'");
        let signals = design.adaptive_signals(*law);
        for (j, ((g, w), b)) in got.iter().zip(&want).zip(&bound).enumerate() {
            let name = format!("{what} {:?}", signals[j].0);
            match float {
                FloatType::F64 => common::assert_close(&name, *g, *w, 1e-10),
                FloatType::F32 => assert!(
                    g.is_finite() && (g - w).abs() <= 1.01 * b,
                    "{name}: f32 C {g:e}, f64 {w:e}, beyond the rounding bound {b:e}"
                ),
            }
        }
        // The command's u_c and rates are the whole law's, bit for bit.
        let p = design.unknown_count();
        let u_c_at = (signals.iter())
            .position(|(s, _)| *s == backstep_design::Signal::Uc(0))
            .expect("u_c");
        let mut expected = vec![got[u_c_at]];
        expected.extend(&got[got.len() - p..]);
        for row in [command, unchecked] {
            let bits: Vec<u64> = numbers(row).iter().map(|v| v.to_bits()).collect();
            let want: Vec<u64> = expected.iter().map(|v| v.to_bits()).collect();
            assert_eq!(bits, want, "{what}: {}", row[0]);
        }
    }
    rows
}

/// Writes a design's C and the adaptive harness into `dir`; the C files and the harness's
/// prefix.
fn write_adaptive(
    design: &Design,
    float: FloatType,
    points: &Points<'_>,
    dir: &Path,
) -> (backstep_design::CFiles, String) {
    let files = backstep_design::expand_to_c(design, &CHeader::default())
        .expect("a single-input design prints as C");
    std::fs::write(dir.join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.join(&files.source_name), &files.source).expect("source");
    let prefix = files.header_name.trim_end_matches(".h").to_owned();
    let harness = adaptive_harness(&prefix, float, points);
    std::fs::write(dir.join("adaptive.c"), harness).expect("harness");
    (files, prefix)
}

/// The C of every adaptive spec, in both float types, under the strict flags: its adaptive
/// laws at the CasADi fixture's adaptive points agree with the design's (the generated
/// Rust's, which `tests/adaptive.rs` holds to CasADi), in f64 to 1e-10 relative and in f32
/// within the rounding bound, every signal and theta_hat'; each command gives the whole
/// law's u_c and theta_hat' bit for bit, the unchecked one too; a point outside the domain
/// gets its code.
#[test]
fn the_c_adaptive_laws_agree_with_the_design() {
    for stem in adaptive_stems() {
        let design = common::design(stem);
        assert!(design.is_adaptive());
        let fixture = common::fixture(stem);
        let points = adaptive_points(&fixture);
        let mut bad = points[0].0.clone();
        bad.adaptation.as_mut().expect("gains")[0] = -1.0;
        let mut lines: Vec<String> = (points.iter())
            .map(|(p, _)| adaptive_line(&design, p))
            .collect();
        lines.push(adaptive_line(&design, &bad));
        for float in [FloatType::F64, FloatType::F32] {
            let dir = tempfile::tempdir().expect("temp dir");
            let (files, _) =
                write_adaptive(&design_in(stem, float), float, &Points::Stdin, dir.path());
            let what = format!("{stem}'s {float:?} adaptive C");
            let program = compile(dir.path(), &files, "adaptive", &what);
            let text = run_text(&program, &lines);
            let rows = compare_adaptive(stem, float, &design, &points, &text);
            assert_eq!(rows.len(), 6 * lines.len(), "{stem}: six lines a point");
            // A negative adaptation gain: every checked function refuses with 1 and writes
            // nothing.
            let last = &rows[rows.len() - 6..];
            for row in (last.iter()).filter(|r| !r[0].ends_with("unchecked")) {
                assert_eq!(row[1], "1", "{stem}: {} of a negative gain", row[0]);
                if row[0].ends_with("command") {
                    assert_eq!(row[2], "-12345", "{stem}: {} wrote u_c", row[0]);
                }
            }
            assert_eq!(
                [last[2][1], last[5][1]],
                ["1", "1"],
                "{stem}: the checks alone"
            );
        }
    }
}

/// The f32 adaptive C of `paper_adaptive` and `third_order_adaptive`, built for a Cortex-M4F
/// and run on QEMU's mps2-an386 with the fixture's adaptive points compiled in: every
/// adaptive law agrees with the design within the f32 rounding bound, as the host's build of
/// the same harness does (their lines alike are counted); no law function holds a
/// double-precision instruction or calls a double routine. (`sixth_order_adaptive`'s 75,000
/// lines are held on the host alone: gcc at -O0 for the emulator's image and QEMU's run would
/// add minutes to every CI run.)
#[test]
fn the_f32_adaptive_c_runs_on_an_emulated_cortex_m4f_as_on_the_host() {
    if !cortex_m4_requested() {
        return;
    }
    for stem in ["paper_adaptive", "third_order_adaptive"] {
        let design = common::design(stem);
        let fixture = common::fixture(stem);
        let points = adaptive_points(&fixture);
        let lines: Vec<String> = (points.iter())
            .map(|(p, _)| adaptive_line(&design, p))
            .collect();
        let dir = tempfile::tempdir().expect("temp dir");
        let f32_design = design_in(stem, FloatType::F32);
        let embedded = Points::Embedded(&lines);
        let (files, prefix) = write_adaptive(&f32_design, FloatType::F32, &embedded, dir.path());
        let elf = cortex_m4_image(dir.path(), &files, "adaptive.c", &prefix);
        let emulated = cortex_m4_run(&elf);
        let rows = compare_adaptive(stem, FloatType::F32, &design, &points, &emulated);
        assert_eq!(rows.len(), 6 * lines.len(), "{stem}: six lines a point");
        // The host's build of the same harness holds to the same bound; the two differ only
        // where their libm's single-precision functions round differently (newlib's and
        // glibc's sinf, tanhf), so the lines alike are counted, not required.
        let host = compile(dir.path(), &files, "adaptive", stem);
        let on_host = run_text(&host, &[]);
        compare_adaptive(stem, FloatType::F32, &design, &points, &on_host);
        let alike = (emulated.lines().zip(on_host.lines()))
            .filter(|(a, b)| a == b)
            .count();
        eprintln!(
            "cortex-m4f {stem}: {alike} of {} lines as on the host",
            emulated.lines().count()
        );
        let disassembly = tool("arm-none-eabi-objdump", &["-d".as_ref(), elf.as_os_str()]);
        assert_single_precision(stem, &prefix, &disassembly, 4);
    }
}

/// A point's line for the adaptive harness.
fn adaptive_line(design: &Design, point: &Point) -> String {
    let mut line = point_line(design, point);
    for values in [&point.theta_hat, &point.adaptation] {
        for v in values.as_ref().expect("an adaptive point") {
            line.push_str(&format!(" {v:e}"));
        }
    }
    line
}

/// A harness's standard output for the given lines of input.
fn run_text(program: &Path, lines: &[String]) -> String {
    use std::io::Write;
    let mut child = Command::new(program)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("the harness runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(lines.join("\n").as_bytes())
        .expect("points written");
    let output = child.wait_with_output().expect("the harness ends");
    assert!(output.status.success());
    String::from_utf8(output.stdout).expect("utf-8")
}

/// Arguments for the f64 C's own sine and cosine: zeros, a subnormal, the tiny range where
/// they round to x and 1, every branch of the argument reduction (each multiple of pi/2 up
/// to 9pi/4, the values next to them that reduction cancels on, the medium range), the
/// largest medium arguments, and past 2^20 pi/2 where the helper calls the platform's.
fn sine_arguments() -> Vec<f64> {
    let mut xs = vec![
        0.0, -0.0, 5e-324, 1e-300, 1e-10, 1.4e-8, 1.5e-8, 0.5, 0.785, 0.786,
    ];
    for k in 1..=40 {
        let multiple = f64::from(k) * std::f64::consts::FRAC_PI_2;
        for x in [multiple, multiple * (1.0 + 1e-9), multiple * (1.0 - 1e-9)] {
            let next = f64::from_bits(x.to_bits() + 1);
            let previous = f64::from_bits(x.to_bits() - 1);
            xs.extend([x, next, previous, -x]);
        }
    }
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    for scale in [1.0, 10.0, 1e3, 1e5, 1.6e6] {
        for _ in 0..400 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            #[allow(clippy::cast_precision_loss)]
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            xs.push(scale * (2.0 * unit - 1.0));
        }
    }
    xs.extend([1_647_099.0, 1_647_100.0, 1e7, -3e9, 1e22, 1e300, f64::MAX]);
    xs
}

/// The f64 C's `<p>_sin_cos`, `<p>_sin` and `<p>_cos` (static, so the harness includes the
/// source) against the runtime's `sin_cos`, which the generated Rust calls: bit for bit
/// below 2^20 pi/2, within one ulp above, where the C calls the platform's functions; NaN
/// for an infinity and a NaN.
#[test]
fn the_f64_c_sine_and_cosine_are_the_runtimes_bits() {
    let design = design_in("sixth_order", FloatType::F64);
    let files = backstep_design::expand_to_c(&design, &CHeader::default())
        .expect("a single-input design prints as C");
    let prefix = files.header_name.trim_end_matches(".h").to_owned();
    for helper in ["sin_cos", "sin", "cos"] {
        assert!(
            files
                .source
                .contains(&format!("{prefix}_{helper}(double x")),
            "sixth_order's C defines {prefix}_{helper}"
        );
    }
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join(&files.header_name), &files.header).expect("header");
    std::fs::write(dir.path().join(&files.source_name), &files.source).expect("source");
    let mut xs = sine_arguments();
    xs.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
    let literals: Vec<String> = xs
        .iter()
        .map(|x| format!("{:#018x}ULL", x.to_bits()))
        .collect();
    let harness = format!(
        "#include \"{source}\"\n#include <stdio.h>\n\nstatic const unsigned long long arguments[{n}] = {{{list}}};\n\n\
         static unsigned long long bits_of(double x) {{\n    union {{ double d; unsigned long long u; }} b;\n    b.d = x;\n    return b.u;\n}}\n\n\
         int main(void) {{\n    int i;\n    for (i = 0; i < {n}; i++) {{\n        union {{ unsigned long long u; double d; }} x;\n        double s, c;\n        x.u = arguments[i];\n        {p}_sin_cos(x.d, &s, &c);\n        printf(\"%llx %llx %llx %llx\\n\", bits_of(s), bits_of(c), bits_of({p}_sin(x.d)), bits_of({p}_cos(x.d)));\n    }}\n    return 0;\n}}\n",
        source = files.source_name,
        n = xs.len(),
        list = literals.join(", "),
        p = prefix,
    );
    std::fs::write(dir.path().join("sines.c"), harness).expect("harness");
    let program = compile_sources(
        &[dir.path().join("sines.c")],
        &STRICT,
        &dir.path().join("sines"),
        "the sine harness",
    );
    let output = Command::new(&program).output().expect("the harness runs");
    let text = String::from_utf8(output.stdout).expect("text");
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), xs.len(), "a row per argument");
    let medium = 1_647_099.0;
    for (x, row) in xs.iter().zip(rows) {
        let got: Vec<f64> = (row.split(' '))
            .map(|h| f64::from_bits(u64::from_str_radix(h, 16).expect("hex bits")))
            .collect();
        let (sin, cos) = backstep::runtime::math::sin_cos(*x);
        for (what, value, want) in [
            ("sin_cos's sine", got[0], sin),
            ("sin_cos's cosine", got[1], cos),
            ("sin", got[2], sin),
            ("cos", got[3], cos),
        ] {
            if !x.is_finite() {
                assert!(value.is_nan(), "{what}({x}) = {value}, not NaN");
            } else if x.abs() < medium {
                assert_eq!(
                    value.to_bits(),
                    want.to_bits(),
                    "{what}({x:e}): C {value:e}, Rust {want:e}"
                );
            } else {
                let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
                assert!(
                    (value - want).abs() <= ulp,
                    "{what}({x:e}): C {value:e}, Rust {want:e}"
                );
            }
        }
    }
}
