//! Benchmark: designing and expanding specs, the sixth-order one above all (target: < 1 s).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn expand(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs");
    for stem in ["paper", "fourth_order", "sixth_order"] {
        let text = std::fs::read_to_string(root.join(format!("{stem}.toml"))).expect("spec reads");
        c.bench_function(&format!("design and expand {stem}"), |b| {
            b.iter(|| {
                let design =
                    backstep_design::design_from_toml(black_box(&text), stem).expect("valid");
                backstep_design::expand_to_string(&design).expect("formats")
            })
        });
    }
}

criterion_group!(benches, expand);
criterion_main!(benches);
