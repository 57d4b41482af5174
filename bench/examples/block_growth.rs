//! Rewrites docs/block_growth.csv: the operations of the block laws' u_c against the number
//! of inputs (docs/performance.md).
//!
//!     cargo run --release -p backstep-bench --example block_growth

fn main() -> std::process::ExitCode {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/block_growth.csv");
    let rows = match backstep_bench::block_growth::measure() {
        Ok(rows) => rows,
        Err(error) => {
            eprintln!("error: {error}");
            return std::process::ExitCode::FAILURE;
        }
    };
    if let Err(error) = std::fs::write(&path, backstep_bench::block_growth::to_csv(&rows)) {
        eprintln!("error: cannot write {}: {error}", path.display());
        return std::process::ExitCode::FAILURE;
    }
    print!("{}", backstep_bench::block_growth::to_csv(&rows));
    println!("wrote {}", path.display());
    std::process::ExitCode::SUCCESS
}
