//! The C compiler's flags every test of generated C builds with: C99, and every warning a
//! strict firmware build turns on, as an error (shared by `c_backend.rs` and `c_block.rs`).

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
