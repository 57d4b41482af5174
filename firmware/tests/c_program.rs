//! The firmware library as C firmware sees it: its staticlib, built as a bare-metal build is
//! (`--profile firmware --features bare-metal`), linked into a C program that runs the paper's
//! C1; its machine code, checked for any f64 arithmetic in what a step can reach; and its
//! header, checked against the library.

use backstep::prelude::*;
use backstep::sim::{ActuatorSemantics, SampledConfig, simulate_sampled_with_plant};
use backstep_firmware::{BackstepOutput, code};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

#[backstep::plant(spec = "../specs/paper.toml")]
pub struct Paper64 {
    pub a: f64,
}

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Where these tests build and write, inside the workspace's target directory.
fn scratch() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("backstep-firmware")
}

/// The staticlib as a firmware build makes it: built once per test run, in a target directory
/// of its own, so that the build does not wait on the one `cargo test` holds.
fn staticlib() -> &'static Path {
    static LIBRARY: OnceLock<PathBuf> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        let target_dir = scratch().join("target");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
        let status = Command::new(cargo)
            .args([
                "build",
                "--quiet",
                "-p",
                "backstep-firmware",
                "--profile",
                "firmware",
                "--features",
                "bare-metal",
                "--target-dir",
            ])
            .arg(&target_dir)
            .current_dir(manifest_dir())
            .status()
            .expect("cargo runs");
        assert!(status.success(), "the firmware build failed");
        let library = target_dir.join("firmware/libbackstep_firmware.a");
        assert!(library.exists(), "no {}", library.display());
        library
    })
}

/// The C program of `tests/c/c1.c`, compiled with the cc crate's compiler for the target and
/// linked with the staticlib.
fn c_program() -> PathBuf {
    let target = env!("BACKSTEP_FIRMWARE_TARGET");
    let compiler = cc::Build::new()
        .target(target)
        .host(target)
        .opt_level(2)
        .cargo_metadata(false)
        .try_get_compiler()
        .expect("a C compiler for the target");
    let out = scratch().join("c1");
    std::fs::create_dir_all(scratch()).expect("scratch directory");
    let status = compiler
        .to_command()
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(manifest_dir().join("include"))
        .arg(manifest_dir().join("tests/c/c1.c"))
        .arg(staticlib())
        // Core is precompiled for unwinding on hosted targets; nothing here unwinds (the
        // library aborts on a panic), and the sections that name the personality go unused.
        .args(["-lm", "-Wl,--gc-sections", "-o"])
        .arg(&out)
        .status()
        .expect("the C compiler runs");
    assert!(status.success(), "the C program does not compile or link");
    out
}

/// The C program's lines, split into words, by their first word.
fn run_c_program(samples: u32) -> BTreeMap<String, Vec<Vec<String>>> {
    let output = Command::new(c_program())
        .arg(samples.to_string())
        .output()
        .expect("the C program runs");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "the C program failed ({:?}):\n{stdout}",
        output.status
    );
    let mut lines: BTreeMap<String, Vec<Vec<String>>> = BTreeMap::new();
    for line in stdout.lines() {
        let words: Vec<String> = line.split_whitespace().map(str::to_owned).collect();
        if let Some(first) = words.first() {
            lines.entry(first.clone()).or_default().push(words);
        }
    }
    lines
}

/// `key value key value …` after the first word, as numbers.
fn fields(words: &[String]) -> BTreeMap<String, f64> {
    words[1..]
        .chunks(2)
        .map(|pair| {
            let value = pair[1].parse().unwrap_or_else(|_| panic!("{pair:?}"));
            (pair[0].clone(), value)
        })
        .collect()
}

/// Five seconds of C1 through the C interface: every step succeeds, u stays strictly inside
/// (-0.5, 0.75), and the run is the one the Rust simulation of the same f32 controller on the
/// spec's f64 plant gives, within what two integrators of the plant differ by.
#[test]
fn a_c_program_runs_c1_through_the_library() {
    let samples = 5000;
    let lines = run_c_program(samples);
    let summary = fields(&lines["summary"][0]);
    assert_eq!(summary["samples"], f64::from(samples));
    assert!(summary["u_lowest"] > -0.5 && summary["u_highest"] < 0.75);

    let mut controller = backstep_firmware::new_controller().expect("valid");
    let config = SampledConfig {
        actuator: ActuatorSemantics::Filter,
        record_every: 100,
        ..SampledConfig::new(f64::from(samples) * 1e-3)
    };
    let run = simulate_sampled_with_plant(
        &mut controller,
        &Paper64 { a: 0.1 },
        SVector::from([0.0, 0.0]),
        &config,
    )
    .expect("runs");
    let c_rows = &lines["row"];
    assert_eq!(c_rows.len(), run.trace.records.len() - 1, "a row per 0.1 s");
    let mut largest_gap: f64 = 0.0;
    for (row, record) in c_rows.iter().zip(&run.trace.records) {
        let c = fields(row);
        // The simulation samples at the controller's own Ts, 1e-3 rounded to f32, which is
        // 5e-8 of itself longer than the C program's 1 ms: 2.5e-7 s apart after 5 s.
        assert!(
            (c["t"] - record.t).abs() < 1e-6,
            "{} vs {}",
            c["t"],
            record.t
        );
        largest_gap = largest_gap.max((c["x1"] - record.x[0]).abs());
        largest_gap = largest_gap.max((c["u"] - record.u).abs());
    }
    // RK4 at 0.1 ms in C and Dormand–Prince at its default tolerance in Rust agree to about
    // 1e-8 on the plant; the f32 controller reads states rounded alike from both.
    eprintln!("largest difference of x1 or u between the C and Rust runs: {largest_gap:e}");
    assert!(
        largest_gap < 1e-5,
        "C and Rust runs differ by {largest_gap}"
    );
}

/// The header's codes and struct are the library's: each `#define` against the constant of
/// `code`, and the struct's size and offsets as the C compiler lays them out.
#[test]
fn the_header_agrees_with_the_library() {
    let header = std::fs::read_to_string(manifest_dir().join("include/backstep_firmware.h"))
        .expect("the header");
    let defined: BTreeMap<&str, &str> = header
        .lines()
        .filter_map(|line| line.strip_prefix("#define BACKSTEP_"))
        .filter_map(|rest| rest.split_once(' '))
        .collect();
    let codes = [
        ("OK", code::OK),
        ("INVALID_PARAMETER", code::INVALID_PARAMETER),
        ("INVALID_GAIN", code::INVALID_GAIN),
        ("SINGULAR_INPUT_GAIN", code::SINGULAR_INPUT_GAIN),
        ("NON_FINITE_SIGNAL", code::NON_FINITE_SIGNAL),
        ("NON_FINITE_STATE", code::NON_FINITE_STATE),
        ("NON_FINITE_REFERENCE", code::NON_FINITE_REFERENCE),
        ("NON_FINITE_COMMAND", code::NON_FINITE_COMMAND),
        ("SATURATION_REACHED", code::SATURATION_REACHED),
        ("ACTUATOR_OUT_OF_BOUNDS", code::ACTUATOR_OUT_OF_BOUNDS),
        ("INFEASIBLE_REFERENCE", code::INFEASIBLE_REFERENCE),
        ("OUTPUT_OUT_OF_BOUNDS", code::OUTPUT_OUT_OF_BOUNDS),
        ("NULL_POINTER", code::NULL_POINTER),
        ("BUSY", code::BUSY),
        ("SAMPLE_OUT_OF_ORDER", code::SAMPLE_OUT_OF_ORDER),
        ("HORIZON_EXCEEDED", code::HORIZON_EXCEEDED),
    ];
    for (name, value) in codes {
        assert_eq!(
            defined.get(name).map(|v| v.trim()),
            Some(value.to_string().as_str()),
            "BACKSTEP_{name}"
        );
    }
    assert_eq!(
        defined.get("MAX_SAMPLE").map(|v| v.trim()),
        Some(format!("{}u", backstep_firmware::MAX_SAMPLE).as_str())
    );
    assert_eq!(
        defined
            .get("PERIOD")
            .and_then(|v| v.trim().trim_end_matches('f').parse::<f32>().ok()),
        Some(backstep_firmware::PERIOD)
    );
    assert!(header.contains(
        "int32_t backstep_control_step(const float state[2], uint32_t sample, backstep_output *out);"
    ));
    let lines = run_c_program(1);
    let layout = fields(&lines["layout"][0]);
    assert_eq!(layout["size"], std::mem::size_of::<BackstepOutput>() as f64);
    for (field, offset) in [
        ("u", std::mem::offset_of!(BackstepOutput, u)),
        ("u_c", std::mem::offset_of!(BackstepOutput, u_c)),
        (
            "u_c_requested",
            std::mem::offset_of!(BackstepOutput, u_c_requested),
        ),
        ("clamped", std::mem::offset_of!(BackstepOutput, clamped)),
    ] {
        assert_eq!(layout[field], offset as f64, "offset of {field}");
    }
}

/// The functions of a disassembly, each with its instructions and the symbols it refers to.
struct Disassembly {
    functions: BTreeMap<String, (Vec<String>, BTreeSet<String>)>,
}

impl Disassembly {
    fn of(library: &Path) -> Disassembly {
        let output = Command::new("objdump")
            .args(["-dr", "--no-show-raw-insn"])
            .arg(library)
            .output()
            .expect("objdump runs (binutils)");
        assert!(output.status.success(), "objdump failed");
        let text = String::from_utf8_lossy(&output.stdout);
        let mut functions: BTreeMap<String, (Vec<String>, BTreeSet<String>)> = BTreeMap::new();
        let mut current: Option<String> = None;
        for line in text.lines() {
            let trimmed = line.trim();
            if let Some(name) = line
                .strip_suffix(">:")
                .and_then(|l| l.split_once(" <"))
                .map(|(_, name)| name.to_owned())
            {
                functions.entry(name.clone()).or_default();
                current = Some(name);
                continue;
            }
            let Some(name) = &current else { continue };
            let entry = functions.get_mut(name).expect("entered");
            // Relocations name what an instruction refers to; `call addr <symbol>` too.
            if let Some((_, target)) = trimmed.split_once("R_X86_64_") {
                if let Some(symbol) = target.split_whitespace().nth(1) {
                    let symbol = symbol.split(['+', '-']).next().unwrap_or(symbol);
                    entry.1.insert(symbol.to_owned());
                }
            } else if let Some((_, instruction)) = trimmed.split_once(":\t") {
                if let Some(symbol) = instruction
                    .split_once('<')
                    .and_then(|(_, rest)| rest.split_once('>'))
                    .map(|(symbol, _)| symbol.split(['+', '-']).next().unwrap_or(symbol))
                {
                    entry.1.insert(symbol.to_owned());
                }
                entry.0.push(instruction.to_owned());
            }
        }
        Disassembly { functions }
    }

    /// Every function reachable from `root` through direct references.
    fn reachable(&self, root: &str) -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut queue = VecDeque::from([root.to_owned()]);
        while let Some(name) = queue.pop_front() {
            if !self.functions.contains_key(&name) || !seen.insert(name.clone()) {
                continue;
            }
            queue.extend(self.functions[&name].1.iter().cloned());
        }
        seen
    }
}

/// An x86-64 instruction that computes in f64: scalar or packed double arithmetic, a
/// comparison of doubles, or a conversion to or from double. (Moves are not arithmetic.)
fn is_double_precision(instruction: &str) -> bool {
    let mnemonic = instruction.split_whitespace().next().unwrap_or("");
    let mnemonic = mnemonic.strip_prefix('v').unwrap_or(mnemonic);
    let arithmetic = [
        "add", "sub", "mul", "div", "sqrt", "min", "max", "round", "and", "andn", "or", "xor",
    ]
    .iter()
    .any(|op| mnemonic == format!("{op}sd") || mnemonic == format!("{op}pd"));
    let fused = mnemonic.starts_with("fmadd") || mnemonic.starts_with("fmsub");
    let compare = matches!(mnemonic, "comisd" | "ucomisd" | "cmpsd" | "cmppd");
    let convert =
        mnemonic.starts_with("cvt") && (mnemonic.contains("sd") || mnemonic.contains("pd"));
    let x87 = mnemonic.starts_with('f') && !fused && mnemonic != "fence";
    arithmetic || (fused && mnemonic.ends_with('d')) || compare || convert || x87
}

/// Nothing a step can reach computes in f64: the machine code of `backstep_control_step` and
/// of every function it refers to, in the firmware build, has no double-precision instruction.
#[test]
fn a_step_computes_in_single_precision_only() {
    let disassembly = Disassembly::of(staticlib());
    let reachable = disassembly.reachable("backstep_control_step");
    assert!(
        reachable.len() > 1,
        "the step refers to nothing: {reachable:?}"
    );
    let mut single = 0;
    for name in &reachable {
        for instruction in &disassembly.functions[name].0 {
            assert!(
                !is_double_precision(instruction),
                "`{name}` computes in f64: {instruction}"
            );
            let mnemonic = instruction.split_whitespace().next().unwrap_or("");
            single += usize::from(mnemonic.ends_with("ss") && !mnemonic.starts_with("mov"));
        }
    }
    // The check would pass on code that computed nothing; it must find the f32 law.
    assert!(single > 100, "only {single} single-precision instructions");
}

/// Every refusal is a code and leaves the output alone: a NaN state, a skipped sample, a
/// sample before any run, null pointers, and an index past the exact horizon. After a
/// refusal the run goes on from the sample it refused.
#[test]
fn refusals_are_codes_and_leave_the_output_alone() {
    use backstep_firmware::backstep_control_step as step;
    let untouched = BackstepOutput {
        u: 42.0,
        ..BackstepOutput::default()
    };
    let mut out = untouched;
    // Only this test calls the library's static controller in this process.
    assert_eq!(
        step(Some(&[0.0, 0.0]), 7, Some(&mut out)),
        code::SAMPLE_OUT_OF_ORDER
    );
    assert_eq!(step(None, 0, Some(&mut out)), code::NULL_POINTER);
    assert_eq!(step(Some(&[0.0, 0.0]), 0, None), code::NULL_POINTER);
    assert_eq!(
        step(Some(&[f32::NAN, 0.0]), 0, Some(&mut out)),
        code::NON_FINITE_STATE
    );
    assert_eq!(
        step(Some(&[0.0, f32::INFINITY]), 0, Some(&mut out)),
        code::NON_FINITE_STATE
    );
    assert_eq!(out, untouched);
    assert_eq!(step(Some(&[0.0, 0.0]), 0, Some(&mut out)), code::OK);
    assert!(out.u > -0.5 && out.u < 0.75);
    assert_eq!(
        step(Some(&[0.0, 0.0]), 2, Some(&mut out)),
        code::SAMPLE_OUT_OF_ORDER
    );
    assert_eq!(step(Some(&[0.0, 0.0]), 1, Some(&mut out)), code::OK);
    assert_eq!(
        step(
            Some(&[0.0, 0.0]),
            backstep_firmware::MAX_SAMPLE + 1,
            Some(&mut out)
        ),
        code::HORIZON_EXCEEDED
    );
}
