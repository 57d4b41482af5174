//! The committed growth data (docs/growth.csv) is what the design gives now, so the figure of
//! docs/performance.md cannot go stale; regenerate it with `cargo run --release -p backstep-bench
//! --example growth`.

#[test]
fn the_committed_growth_data_is_current() {
    let rows = backstep_bench::growth::measure().expect("measures");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/growth.csv");
    let committed = std::fs::read_to_string(&path).expect("docs/growth.csv is committed");
    assert_eq!(
        backstep_bench::growth::to_csv(&rows),
        committed,
        "docs/growth.csv is stale: run cargo run --release -p backstep-bench --example growth"
    );
}
