//! Compiles the two C sides of the benchmark: CasADi's generated C of the benchmarked laws
//! (tests/casadi/c/laws.c, written by tests/casadi/generate.py and committed) at -O3, as a
//! user of CasADi would, with the harness's empty function of the same interface (c/harness.c,
//! the bench's guard); and backstep's own C of the same specs (`backstep expand --lang c`,
//! printed here from the specs by the design crate) at -O3 too, with the loop in C that calls
//! it (c/generated_loop.c), as harness.c's loop calls CasADi's.
//!
//! Both with `-fno-math-errno`, like with like: Rust's `sqrt` and `ln` never set errno, and
//! neither C side reads it. Without it gcc must treat every math call as writing errno, and
//! the paper's barrier law (a `sqrt` and a `log`) took 48 ns a call at -O2 where it takes 35
//! (docs/c.md).

use std::path::PathBuf;

/// The specs whose laws the benchmark times.
const SPECS: [&str; 3] = ["paper", "sixth_order", "chain8"];

fn main() {
    let source = "../tests/casadi/c/laws.c";
    let block_source = "../tests/casadi/c/block_laws.c";
    let harness = "c/harness.c";
    println!("cargo::rerun-if-changed={source}");
    println!("cargo::rerun-if-changed={block_source}");
    println!("cargo::rerun-if-changed={harness}");
    cc::Build::new()
        .file(source)
        .file(block_source)
        .file(harness)
        .opt_level(3)
        .flag("-fno-math-errno")
        // CasADi's code declares every function's work arguments, used or not.
        .flag_if_supported("-Wno-unused-parameter")
        .warnings(false)
        .compile("casadi_laws");

    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut generated = cc::Build::new();
    for stem in SPECS {
        let path = format!("../specs/{stem}.toml");
        println!("cargo::rerun-if-changed={path}");
        let text = std::fs::read_to_string(&path).expect("the spec is committed");
        let design = backstep_design::design_from_toml(&text, &path).expect("the spec designs");
        let files = backstep_design::expand_to_c(&design, &backstep_design::CHeader::default())
            .expect("a single-input design prints as C");
        std::fs::write(out.join(&files.header_name), &files.header).expect("header written");
        std::fs::write(out.join(&files.source_name), &files.source).expect("source written");
        generated.file(out.join(&files.source_name));
    }
    let generated_loop = "c/generated_loop.c";
    println!("cargo::rerun-if-changed={generated_loop}");
    generated
        .file(generated_loop)
        .include(&out)
        .opt_level(3)
        .flag("-std=c99")
        .flag("-fno-math-errno")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("generated_c_laws");
    // The C calls the platform's math library (exp, log, pow, and sin and cos past 2^20 pi/2).
    println!("cargo::rustc-link-lib=m");
}
