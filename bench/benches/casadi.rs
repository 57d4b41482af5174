//! The generated Rust laws against CasADi's generated C (gcc -O3), u_c of both laws of paper,
//! sixth_order and chain8, each timed over the same fixed set of points: the spec's CasADi
//! fixture points, all of them per iteration.
//!
//!     cargo bench -p backstep-bench

use backstep::prelude::*;
use backstep_bench::{
    BENCH_SPECS, CArguments, CasadiInputs, CasadiLaw, Chain8, GeneratedC, Paper, RustArguments,
    SixthOrder,
};
use backstep_design::LawKind;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// Times one law of one spec on both sides, as a criterion group of two functions.
fn compare<P, const N: usize, const J: usize, const K: usize>(
    c: &mut Criterion,
    stem: &str,
    plant: &P,
    law: LawKind,
) where
    P: TrackingLaw<N, Jet = [f64; J], Gains = [f64; K]> + ConstrainedLaw<N>,
{
    let name = match law {
        LawKind::Tracking => "tracking",
        LawKind::Constrained => "constrained",
    };
    let points = backstep_bench::fixture_points(stem, law);
    let rust: Vec<RustArguments<N, J, K>> = points.iter().map(RustArguments::new).collect();
    let casadi_inputs: Vec<CasadiInputs> = points.iter().map(CasadiInputs::new).collect();
    let mut casadi = CasadiLaw::new(&format!("{stem}_{name}_uc")).unwrap_or_else(|e| panic!("{e}"));
    let generated = GeneratedC::new(stem).unwrap_or_else(|e| panic!("{e}"));
    let params = backstep_bench::spec_parameters(stem);
    let c_arguments: Vec<CArguments> = points
        .iter()
        .map(|p| {
            generated
                .arguments(p, &params)
                .unwrap_or_else(|e| panic!("{e}"))
        })
        .collect();
    let constrained = law == LawKind::Constrained;
    let mut group = c.benchmark_group(format!("{stem} {name} u_c, {} points", points.len()));
    group.bench_function("generated Rust", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for arguments in &rust {
                sum += black_box(arguments).command(plant, law);
            }
            sum
        })
    });
    group.bench_function("generated C", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for arguments in &c_arguments {
                sum += generated
                    .command(black_box(arguments), constrained)
                    .expect("evaluates");
            }
            sum
        })
    });
    group.bench_function("CasADi C", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for inputs in &casadi_inputs {
                sum += casadi.evaluate(black_box(inputs)).expect("evaluates");
            }
            sum
        })
    });
    group.finish();
}

fn side_by_side(c: &mut Criterion) {
    debug_assert_eq!(BENCH_SPECS, ["paper", "sixth_order", "chain8"]);
    for law in [LawKind::Tracking, LawKind::Constrained] {
        compare(c, "paper", &Paper::SPEC_DEFAULTS, law);
        compare(c, "sixth_order", &SixthOrder::SPEC_DEFAULTS, law);
        compare(c, "chain8", &Chain8, law);
    }
}

criterion_group!(benches, side_by_side);
criterion_main!(benches);
