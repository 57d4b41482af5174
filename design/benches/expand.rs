//! Benchmark: designing and expanding specs, the sixth-order one, the performance issue's
//! 16th-order chain and the adaptive sixth-order law with two unknowns above all (target:
//! < 1 s each, every law).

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

/// The chain family of the performance issue: f_1 = 0.1 x1^2, f_i = 0.1 x1 x_i - 0.2 sin x_i
/// for i >= 2, g_i = 1 + 0.1 x_i^2.
fn chain(n: usize) -> String {
    let states: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut text = format!(
        "name = \"Chain\"\nstates = [{}]\ninput = \"u\"\n\n[dynamics]\n",
        states.join(", ")
    );
    for i in 1..=n {
        let next = if i == n {
            "u".to_owned()
        } else {
            format!("x{}", i + 1)
        };
        let drift = if i == 1 {
            "0.1 * x1.powi(2)".to_owned()
        } else {
            format!("0.1 * x1 * x{i} - 0.2 * x{i}.sin()")
        };
        text += &format!("x{i} = \"{drift} + (1.0 + 0.1 * x{i}.powi(2)) * {next}\"\n");
    }
    text
}

fn expand_chain(c: &mut Criterion) {
    let text = chain(16);
    let mut group = c.benchmark_group("design and expand chain16");
    group.sample_size(10);
    group.bench_function("both laws, both strategies", |b| {
        b.iter(|| {
            let design =
                backstep_design::design_from_toml(black_box(&text), "chain16").expect("valid");
            backstep_design::expand_to_string(&design).expect("formats")
        })
    });
    group.finish();
}

/// `specs/sixth_order_adaptive.toml`: its four laws, the adaptive two 75 times the known
/// ones' size. Formatted as `backstep expand` prints it, and as the attribute's tokens.
fn expand_adaptive(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs");
    let text = std::fs::read_to_string(root.join("sixth_order_adaptive.toml")).expect("spec reads");
    let mut group = c.benchmark_group("design and expand sixth_order_adaptive");
    group.sample_size(10);
    group.bench_function("formatted", |b| {
        b.iter(|| {
            let design =
                backstep_design::design_from_toml(black_box(&text), "adaptive").expect("valid");
            backstep_design::expand_to_string(&design).expect("formats")
        })
    });
    group.bench_function("the attribute's tokens", |b| {
        b.iter(|| {
            let design =
                backstep_design::design_from_toml(black_box(&text), "adaptive").expect("valid");
            backstep_design::internals::impls(&design)
        })
    });
    group.finish();
}

criterion_group!(benches, expand, expand_chain, expand_adaptive);
criterion_main!(benches);
