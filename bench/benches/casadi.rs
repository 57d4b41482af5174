//! The generated Rust laws against backstep's generated C and CasADi's generated C (both gcc
//! -O3, as the Rust is opt-level 3): u_c of both laws of paper, sixth_order and chain8, each
//! timed over the same fixed set of points, the spec's CasADi fixture points cycled to 4,096,
//! all of them per iteration.
//!
//!     taskset -c 1 cargo bench -p backstep-bench
//!
//! Every side times its call and nothing else: each point's arguments are laid out and
//! checked before the timed loop (`CasadiLaw::prepare_batch`, `GeneratedC::batch`), and
//! each result goes to `black_box` or an array, not into a sum whose additions would chain
//! the calls. Each language's code is called from a loop in its language, as its users call
//! it: the Rust laws from a loop in Rust, the plant behind `black_box` as the C's parameters
//! are behind a pointer (so neither loop hoists the parameters' work out of its calls);
//! CasADi's functions and backstep's C from loops in C (bench/c/harness.c,
//! bench/c/generated_loop.c). A loop in Rust calling the C measured 2 to 6 ns a call more,
//! a fifth of the smallest law.
//! The guard: an empty C function with CasADi's interface, called through the same loop,
//! costs the harness's time per call, which is reported and must stay under a tenth of the
//! fastest CasADi law's time, or the bench stops.
//!
//! After criterion's groups, the bench times every case again in interleaved passes (Rust,
//! C, CasADi, Rust, ...; the fastest quartile of 400 passes each) and prints the markdown
//! table docs/performance.md shows, with the machine and the date.

use backstep::prelude::*;
use backstep_bench::{
    BENCH_SPECS, CArguments, CasadiLaw, Chain8, GeneratedC, HARNESS_EMPTY, Paper, RustArguments,
    SixthOrder,
};
use backstep_design::LawKind;
use criterion::Criterion;
use std::hint::black_box;
use std::time::Instant;

/// The harness's largest allowed cost per call, as a share of the fastest CasADi law's time:
/// above it, its own time would be a visible part of that figure. (The issue asks for 1 ns;
/// on this project's 2.25 GHz EPYC a call of an empty function from a loop in C costs 1.6 ns,
/// 3.6 cycles, whatever the harness, so the guard is this share, which 1 ns was of the
/// paper's 9.6 ns on the Xeon.)
const GUARD_SHARE: f64 = 0.1;

/// The points of one pass: the spec's fixture points, cycled to this many, so a pass's own
/// fixed cost (a closure call, an FFI call into the C loop) is spread too thin to show.
const PASS_POINTS: usize = 4096;

/// A law's fixture points, cycled to [`PASS_POINTS`].
fn timed_points(stem: &str, law: LawKind) -> Vec<backstep_eval::Point> {
    let fixture = backstep_bench::fixture_points(stem, law);
    fixture.iter().cycle().take(PASS_POINTS).cloned().collect()
}

/// One timed side: a pass over every point.
type Side = Box<dyn FnMut()>;

/// One law of one spec, every side's calls prepared.
struct Case {
    name: String,
    points: usize,
    rust: Side,
    /// The C's checked entry point (the domain checks, then the command).
    c: Side,
    /// The C's unchecked entry point, like with like against the Rust command.
    c_unchecked: Side,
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
    let points = timed_points(stem, law);
    let rust: Vec<RustArguments<N, J, K>> = (points.iter())
        .map(|p| RustArguments::new(p).expect("the law's sizes"))
        .collect();
    let mut casadi = CasadiLaw::new(&format!("{stem}_{name}_uc")).unwrap_or_else(|e| panic!("{e}"));
    let casadi_batch = casadi
        .prepare_batch(&points)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut casadi_out = vec![0.0; points.len()];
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
    // The checked and the unchecked C read the same prepared arguments, from a loop in C.
    let c_batch = std::rc::Rc::new(
        generated
            .batch(c_arguments)
            .unwrap_or_else(|e| panic!("{e}")),
    );
    let unchecked_batch = std::rc::Rc::clone(&c_batch);
    let mut c_out = vec![0.0; points.len()];
    let mut unchecked_out = vec![0.0; points.len()];
    Case {
        name: format!("{stem}, {name}"),
        points: points.len(),
        rust: Box::new(move || {
            for arguments in &rust {
                black_box(black_box(arguments).command(black_box(&plant), law));
            }
        }),
        c: Box::new(move || {
            generated
                .evaluate_in_c(black_box(&c_batch), constrained, true, &mut c_out)
                .ok();
            black_box(&mut c_out);
        }),
        c_unchecked: Box::new(move || {
            generated
                .evaluate_in_c(
                    black_box(&unchecked_batch),
                    constrained,
                    false,
                    &mut unchecked_out,
                )
                .ok();
            black_box(&mut unchecked_out);
        }),
        casadi: Box::new(move || {
            casadi
                .evaluate_in_c(black_box(&casadi_batch), &mut casadi_out)
                .ok();
            black_box(&mut casadi_out);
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
/// the path the CasADi laws are timed through (a loop in C over prepared calls).
fn empty_calls() -> (usize, Side) {
    let points = timed_points("paper", LawKind::Tracking);
    let mut empty = CasadiLaw::new(HARNESS_EMPTY).unwrap_or_else(|e| panic!("{e}"));
    let batch = empty
        .prepare_batch(&points)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut out = vec![0.0; points.len()];
    let run = Box::new(move || {
        empty.evaluate_in_c(black_box(&batch), &mut out).ok();
        black_box(&mut out);
    });
    (points.len(), run)
}

/// Criterion's groups: each case's three sides, and the guard.
fn criterion_groups(c: &mut Criterion, cases: &mut [Case]) {
    let (points, mut empty) = empty_calls();
    let mut group = c.benchmark_group(format!("harness guard, {points} points"));
    group.bench_function("empty C function, CasADi's path", |b| b.iter(&mut empty));
    group.finish();
    for case in cases {
        let mut group = c.benchmark_group(format!("{} u_c, {} points", case.name, case.points));
        group.bench_function("generated Rust", |b| b.iter(&mut case.rust));
        group.bench_function("generated C", |b| b.iter(&mut case.c));
        group.bench_function("generated C, unchecked", |b| b.iter(&mut case.c_unchecked));
        group.bench_function("CasADi C", |b| b.iter(&mut case.casadi));
        group.finish();
    }
}

/// Nanoseconds per call of each side, passes interleaved so drift in the machine's speed
/// falls on all alike: the mean of the fastest quarter of `PASSES` passes, each pass enough
/// repetitions of every point to last about 200 µs.
fn interleaved(sides: &mut [&mut Side], points: usize) -> Vec<f64> {
    const PASSES: usize = 400;
    let repetitions: Vec<usize> = sides
        .iter_mut()
        .map(|run| {
            let start = Instant::now();
            for _ in 0..8 {
                run();
            }
            let once = start.elapsed().as_secs_f64() / 8.0;
            ((200e-6 / once.max(1e-9)) as usize).clamp(1, 10_000)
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

/// The guard, timed like the table: the harness's cost per call, the empty function through
/// CasADi's path. It fails the bench when that is a visible part of the fastest CasADi law.
fn guard(fastest_casadi: f64) -> f64 {
    let (points, mut empty) = empty_calls();
    let per_call = interleaved(&mut [&mut empty], points)[0];
    assert!(
        per_call < GUARD_SHARE * fastest_casadi,
        "the harness costs {per_call:.2} ns a call (an empty C function through CasADi's path), \
         {:.0}% of the fastest CasADi law's {fastest_casadi:.1} ns, past the guard's {:.0}%: the \
         figures would not be fair to CasADi",
        100.0 * per_call / fastest_casadi,
        100.0 * GUARD_SHARE
    );
    per_call
}

/// The table of docs/performance.md, measured in interleaved passes.
fn table(cases: &mut [Case]) {
    let rows: Vec<(String, Vec<f64>)> = cases
        .iter_mut()
        .map(|case| {
            let mut sides = [
                &mut case.rust,
                &mut case.c_unchecked,
                &mut case.c,
                &mut case.casadi,
            ];
            (case.name.clone(), interleaved(&mut sides, case.points))
        })
        .collect();
    let fastest_casadi = rows
        .iter()
        .map(|(_, ns)| ns[3])
        .fold(f64::INFINITY, f64::min);
    let harness = guard(fastest_casadi);
    let date = std::process::Command::new("date")
        .arg("+%Y-%m-%d")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map_or_else(|| "today".to_owned(), |d| d.trim().to_owned());
    println!();
    println!(
        "Measured on {}, {date}, by `taskset -c 1 cargo bench -p backstep-bench`; ns per \
         call over {PASS_POINTS} points, the fastest quarter of 400 interleaved passes; CasADi's \
         C called from a loop in C over prepared arguments. The guard: an empty C function \
         with CasADi's interface costs {harness:.2} ns a call through the same loop.",
        machine()
    );
    println!();
    println!(
        "| law | generated Rust | generated C, unchecked (gcc -O3) | C vs Rust | generated C, checked | CasADi C (gcc -O3) | Rust vs CasADi |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let show = |t: f64| {
        if t < 100.0 {
            format!("{t:.1} ns")
        } else {
            format!("{t:.0} ns")
        }
    };
    for (name, ns) in rows {
        println!(
            "| {name} | {} | {} | {:.2}x | {} | {} | **{:.2}x** |",
            show(ns[0]),
            show(ns[1]),
            ns[1] / ns[0],
            show(ns[2]),
            show(ns[3]),
            ns[3] / ns[0]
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
