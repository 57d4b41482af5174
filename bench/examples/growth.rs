//! Rewrites docs/growth.csv and docs/growth.svg: operations of u_c against the order on the
//! chain family, for each derivative strategy and for CasADi (its counts come from the
//! committed fixtures, so no Python is needed).
//!
//!     cargo run --release -p backstep-bench --example growth

use std::path::Path;

fn main() -> std::process::ExitCode {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs");
    let rows = match backstep_bench::growth::measure() {
        Ok(rows) => rows,
        Err(error) => {
            eprintln!("error: {error}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let csv = docs.join("growth.csv");
    let svg = docs.join("growth.svg");
    let written = std::fs::create_dir_all(&docs)
        .and_then(|()| std::fs::write(&csv, backstep_bench::growth::to_csv(&rows)));
    if let Err(error) = written {
        eprintln!("error: cannot write {}: {error}", csv.display());
        return std::process::ExitCode::FAILURE;
    }
    if let Err(error) = backstep_bench::growth::plot(&rows, &svg) {
        eprintln!("error: {error}");
        return std::process::ExitCode::FAILURE;
    }
    println!("wrote {} and {}", csv.display(), svg.display());
    std::process::ExitCode::SUCCESS
}
