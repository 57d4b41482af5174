//! Compiles CasADi's generated C of the benchmarked laws (tests/casadi/c/laws.c, written by
//! tests/casadi/generate.py and committed) at -O3, as a user of CasADi would.

fn main() {
    let source = "../tests/casadi/c/laws.c";
    println!("cargo::rerun-if-changed={source}");
    cc::Build::new()
        .file(source)
        .opt_level(3)
        // CasADi's code declares every function's work arguments, used or not.
        .flag_if_supported("-Wno-unused-parameter")
        .warnings(false)
        .compile("casadi_laws");
    // The C calls the platform's math library (sin, log, pow, ...).
    println!("cargo::rustc-link-lib=m");
}
