//! u_c of both laws of the two-link arm (a block plant of two inputs, docs/mimo.md): the
//! generated Rust (its command-only entry point) against CasADi's generated C of the same
//! law (tests/casadi/c/block_laws.c, its common subexpression elimination on), over the
//! block fixture's points, one call per point on each side, the arguments laid out before
//! the timed loop. `bench/tests/agree.rs` holds the two sides equal at these points.
//!
//!     cargo bench -p backstep-bench --bench block

use backstep_bench::{Arm2, BlockArguments, CasadiBlockLaw, block_fixture_points};
use backstep_design::LawKind;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn arm(c: &mut Criterion) {
    let arm = Arm2::SPEC_DEFAULTS;
    for law in LawKind::ALL {
        let points = block_fixture_points("arm2", law);
        let arguments: Vec<BlockArguments<4, 2, 4, 6>> = (points.iter())
            .map(|p| BlockArguments::new(p).expect("the arm's sizes"))
            .collect();
        let mut casadi = CasadiBlockLaw::new(&format!("arm2_{}_uc", law.name()))
            .unwrap_or_else(|e| panic!("{e}"));
        let calls: Vec<_> = points
            .iter()
            .map(|p| casadi.prepare(p).unwrap_or_else(|e| panic!("{e}")))
            .collect();
        let mut group = c.benchmark_group(format!("arm2 {law} u_c, {} points", points.len()));
        group.bench_function("generated Rust", |b| {
            b.iter(|| {
                for a in &arguments {
                    black_box(black_box(a).command(&arm, law));
                }
            });
        });
        let mut out = [0.0; 2];
        group.bench_function("CasADi C", |b| {
            b.iter(|| {
                for call in &calls {
                    casadi
                        .evaluate(black_box(call), &mut out)
                        .unwrap_or_else(|e| panic!("{e}"));
                    black_box(&out);
                }
            });
        });
        group.finish();
    }
}

criterion_group!(benches, arm);
criterion_main!(benches);
