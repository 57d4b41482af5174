//! The binary of a source FMU for this platform: the C compiler the `cc` crate finds (or
//! `$CC`), run on `fmu.c` in a scratch directory, with hidden visibility so that the library
//! exports the standard's functions alone.

use crate::{FmiVersion, FmuError};
use std::path::Path;
use std::process::Command;

/// Where the binary goes inside the FMU, and its file name's ending, for this platform; `None`
/// where the standard names no folder for it.
pub(crate) fn platform(version: FmiVersion) -> Option<(&'static str, &'static str)> {
    let (os, arch) = (std::env::consts::OS, std::env::consts::ARCH);
    let extension = match os {
        "linux" => "so",
        "macos" => "dylib",
        "windows" => "dll",
        _ => return None,
    };
    let folder = match (version, os, arch) {
        (FmiVersion::Two, "linux", "x86_64") => "linux64",
        (FmiVersion::Two, "macos", "x86_64" | "aarch64") => "darwin64",
        (FmiVersion::Two, "windows", "x86_64") => "win64",
        (FmiVersion::Three, "linux", "x86_64") => "x86_64-linux",
        (FmiVersion::Three, "linux", "aarch64") => "aarch64-linux",
        (FmiVersion::Three, "macos", "x86_64") => "x86_64-darwin",
        (FmiVersion::Three, "macos", "aarch64") => "aarch64-darwin",
        (FmiVersion::Three, "windows", "x86_64") => "x86_64-windows",
        _ => return None,
    };
    Some((folder, extension))
}

/// The flags every build uses: C99, position-independent, optimised, hidden by default. The
/// FMI headers come from `include`.
fn flags(include: &Path) -> Vec<String> {
    [
        "-std=c99",
        "-O2",
        "-fPIC",
        "-shared",
        "-fvisibility=hidden",
        "-Wall",
        "-Wextra",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .chain([format!("-I{}", include.display())])
    .collect()
}

/// Compiles `sources/fmu.c` (in `dir`, with the law's C beside it) into `output`.
pub(crate) fn shared_library(dir: &Path, include: &Path, output: &Path) -> Result<(), FmuError> {
    let target = env!("BACKSTEP_FMU_TARGET");
    let compiler = cc::Build::new()
        .cargo_metadata(false)
        .cargo_warnings(false)
        .target(target)
        .host(target)
        .opt_level(2)
        .try_get_compiler()
        .map_err(|e| FmuError::NoCompiler { why: e.to_string() })?;
    if compiler.is_like_msvc() {
        return Err(FmuError::NoCompiler {
            why: "the C compiler found is MSVC, whose flags this export does not speak; write the sources alone (--sources-only) and build them with the FMU's buildDescription".to_owned(),
        });
    }
    let mut command = Command::new(compiler.path());
    command
        .current_dir(dir)
        .args(flags(include))
        .arg("-o")
        .arg(output)
        .arg("fmu.c")
        .arg("-lm");
    let result = command.output().map_err(|e| FmuError::NoCompiler {
        why: format!("{} could not be run: {e}", compiler.path().display()),
    })?;
    if !result.status.success() {
        return Err(FmuError::Compile {
            compiler: compiler.path().display().to_string(),
            output: String::from_utf8_lossy(&result.stderr).into_owned(),
        });
    }
    Ok(())
}
