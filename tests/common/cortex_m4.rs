//! Building and running C on an emulated Cortex-M4F (QEMU's mps2-an386, the arm toolchain's
//! newlib with semihosting), shared by `c_backend.rs` and `c_block.rs`: the flags, the image,
//! the run, and the check that a law's machine code is single precision throughout.

#![allow(dead_code)]

use super::c_flags::strict_for;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The Cortex-M4F flags: Thumb-2, the single-precision FPU, its hard-float ABI.
pub const CORTEX_M4F: [&str; 4] = [
    "-mcpu=cortex-m4",
    "-mthumb",
    "-mfpu=fpv4-sp-d16",
    "-mfloat-abi=hard",
];

/// Whether this run uses the arm toolchain and QEMU: `BACKSTEP_CORTEX_M4=1`, as `.ci/run`
/// sets after installing them (Debian's gcc-arm-none-eabi, libnewlib-arm-none-eabi and
/// qemu-system-arm); a plain `cargo test` needs neither, and says it ran without them.
pub fn cortex_m4_requested() -> bool {
    let requested = std::env::var("BACKSTEP_CORTEX_M4").is_ok_and(|v| v == "1");
    if !requested {
        eprintln!(
            "the emulated Cortex-M4F test needs BACKSTEP_CORTEX_M4=1 and the arm toolchain and QEMU (.ci/run installs them); not run"
        );
    }
    requested
}

/// A tool's output, failing the test with its stderr when it fails.
pub fn tool(program: &str, args: &[&std::ffi::OsStr]) -> String {
    let output = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| {
            panic!("{program} runs ({e}); BACKSTEP_CORTEX_M4=1 needs it installed")
        });
    assert!(
        output.status.success(),
        "{program} failed:\n{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("utf-8")
}

/// The functions of a disassembly, by name, with their instructions.
fn functions(disassembly: &str) -> BTreeMap<String, Vec<String>> {
    let mut functions: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in disassembly.lines() {
        if let Some(name) = line
            .strip_suffix(">:")
            .and_then(|l| l.split_once(" <"))
            .map(|(_, name)| name.to_owned())
        {
            current = Some(name);
        } else if let Some(name) = &current
            && line.starts_with(' ')
            && line.contains(":\t")
        {
            functions
                .entry(name.clone())
                .or_default()
                .push(line.to_owned());
        }
    }
    functions
}

/// A design's C in `dir` with the harness `harness`, built for the emulated Cortex-M4F
/// (`tests/cortex_m4/`'s start-up and linker script, newlib's semihosting) under the strict
/// flags; the image.
pub fn cortex_m4_image(
    dir: &Path,
    files: &backstep_design::CFiles,
    harness: &str,
    prefix: &str,
) -> PathBuf {
    let support = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cortex_m4");
    let elf = dir.join(format!("{prefix}.elf"));
    let mut args: Vec<std::ffi::OsString> = (CORTEX_M4F.iter())
        .chain(&strict_for(files.source.lines().count()))
        .map(Into::into)
        .collect();
    args.extend([
        "--specs=rdimon.specs".into(),
        "-nostartfiles".into(),
        "-T".into(),
        support.join("mps2_an386.ld").into_os_string(),
        support.join("startup.c").into_os_string(),
        dir.join(&files.source_name).into_os_string(),
        dir.join(harness).into_os_string(),
        "-lm".into(),
        "-o".into(),
        elf.clone().into_os_string(),
    ]);
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    tool("arm-none-eabi-gcc", &args);
    elf
}

/// An image run on QEMU's mps2-an386, instruction-counted (`-icount shift=0`, so the same
/// every run): its semihosted output.
pub fn cortex_m4_run(elf: &Path) -> String {
    tool(
        "timeout",
        &[
            "300".as_ref(),
            "qemu-system-arm".as_ref(),
            "-M".as_ref(),
            "mps2-an386".as_ref(),
            "-nographic".as_ref(),
            "-icount".as_ref(),
            "shift=0".as_ref(),
            "-semihosting-config".as_ref(),
            "enable=on,target=native".as_ref(),
            "-kernel".as_ref(),
            elf.as_os_str(),
        ],
    )
}

/// At least `at_least` functions of the files' `prefix` are in the disassembled image, and
/// none holds a double-precision instruction or calls a double routine.
pub fn assert_single_precision(stem: &str, prefix: &str, disassembly: &str, at_least: usize) {
    let functions = functions(disassembly);
    let ours: Vec<(&String, &Vec<String>)> = (functions.iter())
        .filter(|(name, _)| name.starts_with(&format!("{prefix}_")))
        .collect();
    assert!(
        ours.len() >= at_least,
        "{stem}: the law functions are in the image"
    );
    let doubles = ["sin", "cos", "tan", "exp", "log", "pow", "sqrt", "tanh"];
    for (name, instructions) in &ours {
        for instruction in instructions.iter() {
            let calls_double = instruction.contains("<__aeabi_d")
                || (doubles.iter()).any(|f| instruction.contains(&format!("<{f}>")));
            assert!(
                !instruction.contains(".f64") && !calls_double,
                "{stem}: {name} computes in double: {instruction}"
            );
        }
    }
}
