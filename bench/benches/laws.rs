//! Benchmarks: the paper plant's generated law, and 20 s closed-loop runs in each semantics.

use backstep::prelude::*;
use backstep::sim::{
    ActuatorSemantics, ContinuousConfig, SampledConfig, simulate_continuous, simulate_sampled,
};
use backstep::{
    OutputBounds, SampledController, Sampling, SingleBarrier, SingleInputs, Sinusoid,
    TrackingController,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

#[backstep::plant(spec = "../specs/paper.toml")]
#[derive(Clone, Copy)]
pub struct Paper {
    pub a: f64,
}

const ACTUATOR: ActuatorParams = ActuatorParams {
    u_min: -0.5,
    u_max: 0.75,
    p1: 100.0,
    p2: 0.1,
};
const REFERENCE: Sinusoid = Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};

fn law_evaluation(c: &mut Criterion) {
    let plant = Paper::SPEC_DEFAULTS;
    let x = SVector::from([0.3, -0.1]);
    let jet = [0.2, 0.3, 0.0, -0.3];
    let gains = [2.0; 3];
    c.bench_function("paper tracking law", |b| {
        b.iter(|| {
            plant.tracking(LawInputs {
                x: black_box(&x),
                u: black_box(0.1),
                reference: black_box(&jet),
                gains: black_box(&gains),
                actuator: black_box(&ACTUATOR),
            })
        })
    });
}

fn closed_loop(c: &mut Criterion) {
    let law = TrackingController::new(Paper::SPEC_DEFAULTS, REFERENCE, [2.0; 3], ACTUATOR)
        .expect("valid");
    let x0 = SVector::from([0.0, 0.0]);
    let mut group = c.benchmark_group("paper C1, 20 s");
    group.sample_size(10);
    group.bench_function("continuous (Dormand-Prince)", |b| {
        b.iter(|| simulate_continuous(&law, x0, 0.0, &ContinuousConfig::new(20.0)).expect("runs"))
    });
    for (name, actuator) in [
        (
            "sampled, physical actuator (Ts = 1 ms)",
            ActuatorSemantics::Physical,
        ),
        ("sampled, filter (Ts = 1 ms)", ActuatorSemantics::Filter),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut controller = SampledController::new(
                    law.clone(),
                    Sampling {
                        period: 1e-3,
                        xi: 1000.0,
                    },
                )
                .expect("valid");
                let config = SampledConfig {
                    actuator,
                    ..SampledConfig::new(20.0)
                };
                simulate_sampled(&mut controller, x0, &config).expect("runs")
            })
        });
    }
    group.finish();
}

fn constrained_law_evaluation(c: &mut Criterion) {
    let plant = Paper::SPEC_DEFAULTS;
    let x = SVector::from([0.3, -0.1]);
    let jet = [0.2, 0.3, 0.0, -0.3];
    let lower = [-0.5, 0.4, 0.0, -0.4];
    let upper = [0.7, 0.0, -0.1, 0.0];
    let gains = [2.0; 3];
    c.bench_function("paper constrained law", |b| {
        b.iter(|| {
            plant.constrained(
                LawInputs {
                    x: black_box(&x),
                    u: black_box(0.1),
                    reference: black_box(&jet),
                    gains: black_box(&gains),
                    actuator: black_box(&ACTUATOR),
                },
                BarrierInputs {
                    bounds: black_box(&OutputBounds { lower, upper }),
                    delta: black_box(1.0),
                },
            )
        })
    });
}

/// Whether `mul_add` belongs in generated code: the generated laws are chains of multiplies and
/// adds, so this times the same chain (a Horner evaluation, 32 fused steps) written both ways,
/// on the target the crate is built for. Without FMA in the target's features (the default
/// x86-64 baseline, most microcontrollers) `mul_add` is a call to a software or dispatched
/// `fma`; with `-C target-cpu=native` on an FMA machine it is one instruction.
fn multiply_add(c: &mut Criterion) {
    let coefficients: [f64; 32] = core::array::from_fn(|i| 1.0 / (i as f64 + 1.0));
    let mut group = c.benchmark_group("multiply-add chain of 32");
    group.bench_function("a * x + b", |b| {
        b.iter(|| {
            let x = black_box(0.7);
            coefficients.iter().fold(0.0, |acc, &k| acc * x + k)
        })
    });
    group.bench_function("a.mul_add(x, b)", |b| {
        b.iter(|| {
            let x = black_box(0.7);
            coefficients
                .iter()
                .fold(0.0f64, |acc, &k| acc.mul_add(x, k))
        })
    });
    group.finish();
}

#[backstep::plant(spec = "../specs/sixth_order.toml")]
#[derive(Clone, Copy)]
pub struct SixthOrder {
    pub a: f64,
}

/// One evaluation of each law, through the run-time `TapePlant` that `backstep simulate`
/// uses (native code, and the interpreter it falls back to) and through the generated code,
/// for the paper's plant and the sixth-order spec, at the same point (issue 9's target:
/// within 3x).
fn tape_against_generated(c: &mut Criterion) {
    let paper = Paper::SPEC_DEFAULTS;
    compare_laws(c, "paper", &paper, [0.1, 0.2]);
    let sixth = SixthOrder::SPEC_DEFAULTS;
    compare_laws(c, "sixth_order", &sixth, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
}

/// The tape plant of `stem` against `generated`, both laws.
fn compare_laws<P, const N: usize, const J: usize, const G: usize>(
    c: &mut Criterion,
    stem: &str,
    generated: &P,
    x: [f64; N],
) where
    P: ConstrainedLaw<N, Jet = [f64; J], Gains = [f64; G]>,
{
    use backstep_eval::{Evaluation, TapePlant, Tapes};
    let text = std::fs::read_to_string(format!("specs/{stem}.toml")).expect("spec");
    let design = backstep_design::design_from_toml(&text, stem).expect("designs");
    let plant = |evaluation| {
        let tapes = std::sync::Arc::new(Tapes::with_evaluation(&design, evaluation));
        assert_eq!(tapes.evaluation(), evaluation);
        let parameters = tapes
            .parameter_defaults()
            .iter()
            .map(|p| p.expect("default"))
            .collect();
        TapePlant::<N, J, G>::new(tapes, parameters).expect("sizes fit")
    };
    let (tape, interpreted) = (plant(Evaluation::Native), plant(Evaluation::Interpreted));
    let x = SVector::from(x);
    let mut jet = [0.0; J];
    jet[..2].copy_from_slice(&[0.2, 0.3]);
    let (mut lower, mut upper) = ([0.0; J], [0.0; J]);
    (lower[0], upper[0]) = (-0.5, 0.6);
    let bounds = OutputBounds { lower, upper };
    let gains = [2.0; G];
    let mut group = c.benchmark_group(format!("one law evaluation, {stem}"));
    // Each call takes its inputs through `black_box`, so that none of them is a constant
    // the optimizer could fold into the law.
    let inputs = LawInputs {
        x: &x,
        u: 0.1,
        reference: &jet,
        gains: &gains,
        actuator: &ACTUATOR,
    };
    let barrier = BarrierInputs {
        bounds: &bounds,
        delta: 1.0,
    };
    fn tracking<L: TrackingLaw<N>, const N: usize>(
        law: &L,
        inputs: SingleInputs<'_, N, L::Jet, L::Gains>,
    ) -> f64 {
        law.tracking(black_box(inputs)).backstepping.u_c
    }
    group.bench_function("tracking: generated", |b| {
        b.iter(|| tracking(generated, inputs))
    });
    group.bench_function("tracking: tape, native", |b| {
        b.iter(|| tracking(&tape, inputs))
    });
    group.bench_function("tracking: tape, interpreted", |b| {
        b.iter(|| tracking(&interpreted, inputs))
    });
    fn constrained<L: ConstrainedLaw<N>, const N: usize>(
        law: &L,
        inputs: SingleInputs<'_, N, L::Jet, L::Gains>,
        barrier: SingleBarrier<'_, L::Jet>,
    ) -> f64 {
        black_box(law)
            .constrained(black_box(inputs), black_box(barrier))
            .backstepping
            .u_c
    }
    group.bench_function("constrained: generated", |b| {
        b.iter(|| constrained(generated, inputs, barrier))
    });
    // The whole law (every signal kept, so none is dead code) against the command-only
    // entry point (u_c and what it needs), as deployed code calls them.
    group.bench_function("tracking: generated, every signal", |b| {
        b.iter(|| black_box(generated.tracking(black_box(inputs))))
    });
    group.bench_function("tracking: generated, command only", |b| {
        b.iter(|| black_box(generated.tracking_command(black_box(inputs))))
    });
    group.bench_function("constrained: generated, every signal", |b| {
        b.iter(|| black_box(generated.constrained(black_box(inputs), black_box(barrier))))
    });
    group.bench_function("constrained: generated, command only", |b| {
        b.iter(|| black_box(generated.constrained_command(black_box(inputs), black_box(barrier))))
    });
    group.bench_function("constrained: tape, native", |b| {
        b.iter(|| constrained(&tape, inputs, barrier))
    });
    group.bench_function("constrained: tape, interpreted", |b| {
        b.iter(|| constrained(&interpreted, inputs, barrier))
    });
    group.finish();
}

criterion_group!(
    benches,
    law_evaluation,
    constrained_law_evaluation,
    closed_loop,
    multiply_add,
    tape_against_generated
);
criterion_main!(benches);
