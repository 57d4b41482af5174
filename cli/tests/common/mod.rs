//! Shared by the CLI's tests: running the `backstep` binary, and points of certified boxes.
#![allow(dead_code)]

pub mod points;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs `backstep` in `dir` with `args`, writing `stdin` to it, and waits for it.
pub fn run_in(dir: &Path, args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_backstep"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("backstep starts");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes())
        .expect("stdin written");
    child.wait_with_output().expect("backstep finishes")
}
