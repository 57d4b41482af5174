//! The generated Rust laws against backstep's generated C (gcc -O2) and CasADi's generated C
//! (gcc -O3): u_c of both laws of paper, sixth_order and chain8, each timed over the same
//! fixed set of points, the spec's CasADi fixture points, all of them per iteration.
//!
//!     taskset -c 1 cargo bench -p backstep-bench
//!
//! Every side times its call and nothing else: each point's arguments are laid out and
//! checked before the timed loop (`CasadiLaw::prepare`, `GeneratedC::arguments`), and each
//! result goes to `black_box`, not into a sum whose additions would chain the calls. The
//! guard: an empty C function with CasADi's interface, called through the same path, costs
//! the harness's time per call; what that exceeds the same function called from a loop in C
//! (the least any caller pays) is reported and must stay under 1 ns, or the bench stops.
//!
//! After criterion's groups, the bench times every case again in interleaved passes (Rust,
//! C, CasADi, Rust, ...; the fastest quartile of 400 passes each) and prints the markdown
//! table docs/performance.md shows, with the machine and the date.

use backstep::prelude::*;
use backstep_bench::{
    BENCH_SPECS, CArguments, CasadiCall, CasadiLaw, Chain8, GeneratedC, HARNESS_EMPTY, Paper,
    RustArguments, SixthOrder,
};
use backstep_design::LawKind;
use criterion::Criterion;
use std::hint::black_box;
use std::time::Instant;

/// The harness's largest allowed cost per call: above it, its own time would be a visible
/// part of the smallest law's figure.
const GUARD_NS: f64 = 1.0;

/// One timed side: a pass over every point.
type Side = Box<dyn FnMut()>;

/// One law of one spec, every side's calls prepared.
struct Case {
    name: String,
    points: usize,
    rust: Side,
    c: Side,
    casadi: Side,
}

/// The calls of one law of one spec, on all three sides.
fn case<P, const N: usize, const J: usize, const K: usize>(
    stem: &str,
    plant: P,
    law: LawKind,
) -> Case
where
    P: TrackingLaw<N, Jet = [f64; J], Gains = [f64; K]> + ConstrainedLaw<N> + 'static,
{
    let name = match law {
        LawKind::Tracking => "tracking",
        LawKind::Constrained => "constrained",
    };
    let points = backstep_bench::fixture_points(stem, law);
    let rust: Vec<RustArguments<N, J, K>> = points.iter().map(RustArguments::new).collect();
    let mut casadi = CasadiLaw::new(&format!("{stem}_{name}_uc")).unwrap_or_else(|e| panic!("{e}"));
    let casadi_calls: Vec<CasadiCall> = points
        .iter()
        .map(|p| casadi.prepare(p).unwrap_or_else(|e| panic!("{e}")))
        .collect();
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
    Case {
        name: format!("{stem}, {name}"),
        points: points.len(),
        rust: Box::new(move || {
            for arguments in &rust {
                black_box(black_box(arguments).command(&plant, law));
            }
        }),
        c: Box::new(move || {
            for arguments in &c_arguments {
                black_box(
                    generated
                        .command(black_box(arguments), constrained)
                        .unwrap_or(f64::NAN),
                );
            }
        }),
        casadi: Box::new(move || {
            for call in &casadi_calls {
                black_box(casadi.evaluate(black_box(call)).unwrap_or(f64::NAN));
            }
        }),
    }
}

/// Every benchmarked case, in the table's order.
fn cases() -> Vec<Case> {
    debug_assert_eq!(BENCH_SPECS, ["paper", "sixth_order", "chain8"]);
    let mut cases = Vec::new();
    for law in [LawKind::Tracking, LawKind::Constrained] {
        cases.push(case("paper", Paper::SPEC_DEFAULTS, law));
    }
    for law in [LawKind::Tracking, LawKind::Constrained] {
        cases.push(case("sixth_order", SixthOrder::SPEC_DEFAULTS, law));
    }
    for law in [LawKind::Tracking, LawKind::Constrained] {
        cases.push(case("chain8", Chain8, law));
    }
    cases
}

/// The harness guard's calls: the empty function on the paper tracking law's points, through
/// the bench's path (a loop in Rust) and from a loop in C, the floor of any caller.
fn empty_calls() -> (usize, Side, Side) {
    let points = backstep_bench::fixture_points("paper", LawKind::Tracking);
    let mut empty = CasadiLaw::new(HARNESS_EMPTY).unwrap_or_else(|e| panic!("{e}"));
    let batch = empty
        .prepare_batch(&points)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut in_c = CasadiLaw::new(HARNESS_EMPTY).unwrap_or_else(|e| panic!("{e}"));
    let c_batch = in_c
        .prepare_batch(&points)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut out = vec![0.0; points.len()];
    let rust_path = Box::new(move || {
        for call in batch.calls() {
            black_box(empty.evaluate(black_box(call)).unwrap_or(f64::NAN));
        }
    });
    let c_loop = Box::new(move || {
        in_c.evaluate_in_c(black_box(&c_batch), &mut out).ok();
        black_box(&mut out);
    });
    (points.len(), rust_path, c_loop)
}

/// Criterion's groups: each case's three sides, and the guard.
fn criterion_groups(c: &mut Criterion, cases: &mut [Case]) {
    let (points, mut rust_path, mut c_loop) = empty_calls();
    let mut group = c.benchmark_group(format!("harness guard, {points} points"));
    group.bench_function("empty C function, the bench's path", |b| {
        b.iter(&mut rust_path)
    });
    group.bench_function("empty C function, a loop in C", |b| b.iter(&mut c_loop));
    group.finish();
    for case in cases {
        let mut group = c.benchmark_group(format!("{} u_c, {} points", case.name, case.points));
        group.bench_function("generated Rust", |b| b.iter(&mut case.rust));
        group.bench_function("generated C", |b| b.iter(&mut case.c));
        group.bench_function("CasADi C", |b| b.iter(&mut case.casadi));
        group.finish();
    }
}

/// Nanoseconds per call of each side, passes interleaved so drift in the machine's speed
/// falls on all alike: the mean of the fastest quarter of `PASSES` passes, each pass enough
/// repetitions of every point to last about 20 µs.
fn interleaved(sides: &mut [&mut Side], points: usize) -> Vec<f64> {
    const PASSES: usize = 400;
    let repetitions: Vec<usize> = sides
        .iter_mut()
        .map(|run| {
            let start = Instant::now();
            for _ in 0..64 {
                run();
            }
            let once = start.elapsed().as_secs_f64() / 64.0;
            ((20e-6 / once.max(1e-9)) as usize).clamp(1, 10_000)
        })
        .collect();
    let mut samples = vec![Vec::with_capacity(PASSES); sides.len()];
    for _ in 0..PASSES {
        for ((run, &reps), samples) in sides.iter_mut().zip(&repetitions).zip(&mut samples) {
            let start = Instant::now();
            for _ in 0..reps {
                run();
            }
            let per_call = start.elapsed().as_secs_f64() * 1e9 / (reps * points) as f64;
            samples.push(per_call);
        }
    }
    samples
        .into_iter()
        .map(|mut s| {
            s.sort_by(f64::total_cmp);
            let quarter = &s[..PASSES / 4];
            quarter.iter().sum::<f64>() / quarter.len() as f64
        })
        .collect()
}

/// The machine, as /proc/cpuinfo names it, with its cores (all of them, not the one the
/// bench is pinned to).
fn machine() -> String {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = text
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("an unknown CPU", str::trim);
    let cores = text.lines().filter(|l| l.starts_with("processor")).count();
    format!("{cpu}, {cores} cores")
}

/// The guard, timed like the table: what the bench's path costs a call beyond what a loop in C
/// pays to call the same empty function. It fails the bench when that shows.
fn guard() -> (f64, f64) {
    let (points, mut rust_path, mut c_loop) = empty_calls();
    let ns = interleaved(&mut [&mut rust_path, &mut c_loop], points);
    let (path, floor) = (ns[0], ns[1]);
    assert!(
        path - floor < GUARD_NS,
        "the bench's path costs {path:.2} ns a call to an empty C function, {:.2} ns over a \
         loop in C ({floor:.2} ns), past the {GUARD_NS} ns guard: the figures would not be \
         fair to CasADi",
        path - floor
    );
    (path, floor)
}

/// The table of docs/performance.md, measured in interleaved passes.
fn table(cases: &mut [Case]) {
    let (path, floor) = guard();
    let date = std::process::Command::new("date")
        .arg("+%Y-%m-%d")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map_or_else(|| "today".to_owned(), |d| d.trim().to_owned());
    println!();
    println!(
        "Measured on {}, {date}, by `taskset -c 1 cargo bench -p backstep-bench`; \
         ns per call, the fastest quarter of 400 interleaved passes. The guard: an empty C \
         function with CasADi's interface costs {path:.2} ns a call through the bench's path \
         and {floor:.2} ns from a loop in C, so the harness adds {:.2} ns.",
        machine(),
        path - floor
    );
    println!();
    println!(
        "| law | generated Rust | generated C (gcc -O2) | CasADi C (gcc -O3) | Rust vs CasADi |"
    );
    println!("|---|---:|---:|---:|---:|");
    for case in cases {
        let mut sides = [&mut case.rust, &mut case.c, &mut case.casadi];
        let ns = interleaved(&mut sides, case.points);
        let show = |t: f64| {
            if t < 100.0 {
                format!("{t:.1} ns")
            } else {
                format!("{t:.0} ns")
            }
        };
        println!(
            "| {} | {} | {} | {} | **{:.2}x** |",
            case.name,
            show(ns[0]),
            show(ns[1]),
            show(ns[2]),
            ns[2] / ns[0]
        );
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    let mut cases = cases();
    criterion_groups(&mut criterion, &mut cases);
    criterion.final_summary();
    // `cargo test --benches` runs the bench once as a test: the table is a measurement, for
    // `cargo bench` only.
    if std::env::args().any(|a| a == "--bench") {
        table(&mut cases);
    }
}
