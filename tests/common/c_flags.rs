//! The C compiler's flags every test of generated C builds with: C99, and every warning a
//! strict firmware build turns on, as an error (shared by `c_backend.rs` and `c_block.rs`).

#![allow(dead_code)]

/// C99 and the warnings, each an error, then the optimization level the tests build at.
pub const STRICT: [&str; 10] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wdouble-promotion",
    "-Wfloat-conversion",
    "-Wconversion",
    "-Wshadow",
    "-Werror",
    "-O2",
];

/// The strict flags for a source of `lines` lines: at -O0 past 20,000 lines, the size of the
/// sixth-order adaptive laws (75,000 lines), on which gcc -O1 and -O2 spend four minutes and
/// more; the warnings are the front end's either way.
pub fn strict_for(lines: usize) -> Vec<&'static str> {
    STRICT
        .iter()
        .map(|&flag| {
            if flag == "-O2" && lines > 20_000 {
                "-O0"
            } else {
                flag
            }
        })
        .collect()
}
