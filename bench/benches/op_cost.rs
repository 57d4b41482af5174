//! What each kind of operation of the emitted code costs on this host, relative to a
//! multiplication: the measurement behind the design's cost model (design/src/schedule/cost.rs).
//!
//!     taskset -c 1 cargo bench -p backstep-bench --bench op_cost
//!
//! Each operation is timed two ways over the runtime's own `math` (what generated code
//! calls): as a chain, each result the next one's operand (its latency, what a law's
//! critical path pays), and as eight independent chains (its throughput, what a core that
//! overlaps a law's independent work pays). The weight of an operation is the mean of
//! its two ratios to a multiplication's, which is what the table prints and the cost model
//! commits.

use backstep::runtime::math;
use std::hint::black_box;
use std::time::Instant;

/// The steps of one timed run, and the runs of which the fastest counts.
const STEPS: usize = 100_000;
const RUNS: usize = 15;

/// Nanoseconds per step of `chains` independent chains of `x = 0.5 + op(x) · 1e-300`: the
/// tiny product keeps x at 0.5 (inside every function's domain) while each step still
/// waits for the last. One chain times the operation's latency, eight its throughput; the
/// same run with the identity for `op` is the baseline to subtract.
fn chains<F: Fn(f64) -> f64, const K: usize>(op: F) -> f64 {
    let tiny = black_box(1e-300);
    let mut best = f64::INFINITY;
    for _ in 0..RUNS {
        let mut x = [black_box(0.5); K];
        let start = Instant::now();
        for _ in 0..STEPS {
            for x in &mut x {
                *x = 0.5 + op(*x) * tiny;
            }
        }
        black_box(x);
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / (STEPS * K) as f64);
    }
    best
}

/// An operation's latency and throughput, in ns, its baseline subtracted.
fn measure<F: Fn(f64) -> f64 + Copy>(op: F) -> (f64, f64) {
    let latency = chains::<_, 1>(op) - chains::<_, 1>(|x| x);
    let throughput = chains::<_, 8>(op) - chains::<_, 8>(|x| x);
    (latency.max(0.0), throughput.max(0.0))
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let c = black_box(1.000_001);
    let measured: Vec<(&str, (f64, f64))> = vec![
        ("add", measure(|x| x + c)),
        ("mul", measure(|x| x * c)),
        ("div", measure(|x| c / x)),
        ("powi 2", measure(|x| math::powi(x, 2))),
        ("powi 3", measure(|x| math::powi(x, 3))),
        ("powf", measure(|x| math::powf(x, c))),
        ("sqrt", measure(math::sqrt)),
        ("exp", measure(math::exp)),
        ("ln", measure(math::ln)),
        ("sin", measure(math::sin)),
        ("cos", measure(math::cos)),
        ("tan", measure(math::tan)),
        ("tanh", measure(math::tanh)),
    ];
    let (_, (mul_latency, mul_throughput)) = measured[1];
    println!("| operation | latency | throughput | weight (x a multiplication) |");
    println!("|---|---:|---:|---:|");
    for (name, (latency, throughput)) in measured {
        let weight = 0.5 * (latency / mul_latency + throughput / mul_throughput);
        println!("| {name} | {latency:.2} ns | {throughput:.2} ns | {weight:.1} |");
    }
}
