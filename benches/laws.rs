//! Benchmarks: the paper plant's generated law, and 20 s closed-loop runs in each semantics.

use backstep::prelude::*;
use backstep::sim::{
    ActuatorSemantics, ContinuousConfig, SampledConfig, simulate_continuous, simulate_sampled,
};
use backstep::{OutputBounds, SampledController, Sampling, Sinusoid, TrackingController};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

#[backstep::plant(spec = "specs/paper.toml")]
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
            plant.tracking(
                black_box(&x),
                black_box(0.1),
                black_box(&jet),
                black_box(&gains),
                black_box(&ACTUATOR),
            )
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
                black_box(&x),
                black_box(0.1),
                black_box(&jet),
                black_box(&OutputBounds { lower, upper }),
                black_box(&gains),
                black_box(1.0),
                black_box(&ACTUATOR),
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

#[backstep::plant(spec = "specs/sixth_order.toml")]
#[derive(Clone, Copy)]
pub struct SixthOrder {
    pub a: f64,
}

/// One evaluation of a law through the run-time tape against the generated code, for the
/// paper's plant and the sixth-order spec, at the same point (issue 9: within 3x).
fn tape_against_generated(c: &mut Criterion) {
    use backstep_design::internals::dag::{ActuatorConst, Var};
    use backstep_design::{LawKind, Tape};
    fn leaf(var: Var, x: &[f64], a: f64) -> f64 {
        match var {
            Var::State(i) => x[i],
            Var::Input => 0.1,
            Var::Param(_) => a,
            Var::Ref(0) => 0.2,
            Var::Ref(1) => 0.3,
            Var::Ref(_) => 0.0,
            Var::Gain(_) => 2.0,
            Var::Actuator(ActuatorConst::P1) => ACTUATOR.p1,
            Var::Actuator(ActuatorConst::P2) => ACTUATOR.p2,
            Var::Actuator(ActuatorConst::UMin) => ACTUATOR.u_min,
            Var::Actuator(ActuatorConst::UMax) => ACTUATOR.u_max,
            Var::Lower(_) | Var::Upper(_) | Var::Delta => 0.0,
        }
    }
    let mut group = c.benchmark_group("one tracking-law evaluation");
    for (stem, n) in [("paper", 2usize), ("sixth_order", 6)] {
        let text = std::fs::read_to_string(format!("specs/{stem}.toml")).expect("spec");
        let design = backstep_design::design_from_toml(&text, stem).expect("designs");
        let tape = Tape::compile(&design, LawKind::Tracking);
        let x: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0)).collect();
        let a = if stem == "paper" { 0.1 } else { 0.3 };
        let mut registers = tape.registers();
        group.bench_function(format!("{stem}: tape"), |b| {
            b.iter(|| {
                tape.run(&mut registers, |var| leaf(var, black_box(&x), a));
                black_box(registers[registers.len() - 1])
            })
        });
    }
    let gains3 = [2.0; 3];
    let paper = Paper::SPEC_DEFAULTS;
    let x2 = SVector::from([0.1, 0.2]);
    group.bench_function("paper: generated", |b| {
        b.iter(|| {
            paper.tracking(
                black_box(&x2),
                black_box(0.1),
                black_box(&[0.2, 0.3, 0.0, 0.0]),
                black_box(&gains3),
                black_box(&ACTUATOR),
            )
        })
    });
    let sixth = SixthOrder::SPEC_DEFAULTS;
    let x6 = SVector::from([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    let jet8 = [0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let gains7 = [2.0; 7];
    group.bench_function("sixth_order: generated", |b| {
        b.iter(|| {
            sixth.tracking(
                black_box(&x6),
                black_box(0.1),
                black_box(&jet8),
                black_box(&gains7),
                black_box(&ACTUATOR),
            )
        })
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
