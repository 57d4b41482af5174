//! The block laws' operation counts (docs/block_growth.csv) are current, and they grow
//! polynomially in m, not exponentially: the design solves by elimination (m^3 per solve),
//! so from m = 3 to m = 6 the count may grow by at most 2^4, where a cofactor inverse
//! (m!) would grow by 120.

use backstep_bench::block_growth::{measure, to_csv};

#[test]
fn the_committed_block_growth_data_is_current() {
    let rows = measure().expect("measures");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/block_growth.csv");
    let committed = std::fs::read_to_string(&path).expect("docs/block_growth.csv is committed");
    assert_eq!(
        to_csv(&rows),
        committed,
        "docs/block_growth.csv is stale: run cargo run --release -p backstep-bench --example block_growth"
    );
}

#[test]
fn the_block_laws_grow_polynomially_in_the_inputs() {
    let rows = measure().expect("measures");
    let at = |m: usize| {
        rows.iter()
            .find(|r| r.plant == format!("dense{m}"))
            .expect("row")
    };
    for (law, count) in [
        ("tracking", (at(3).tracking, at(6).tracking)),
        ("constrained", (at(3).constrained, at(6).constrained)),
    ] {
        let (three, six) = count;
        assert!(six > three, "{law}: more inputs, more operations");
        assert!(
            six <= 16 * three,
            "{law}: {three} operations at m = 3 but {six} at m = 6"
        );
    }
}
