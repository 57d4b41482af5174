//! A sweep's cost per sample against its floor: one law evaluation plus the plant's flow over
//! Ts, each measured on the states of the same runs, in interleaved passes of one binary.
//!
//! `cargo bench -p backstep-bench --bench sweep` on `scenarios/paper_tracking_explore.toml`
//! (its three runs of 20 s at Ts = 1 ms, the physical actuator) and the barrier law's
//! `scenarios/paper_bounds_explore.toml` (two runs), the sweep's candidate at the
//! scenario's own gains. The floor's parts are timed on the states of those runs, as the
//! sweep's loop meets them: the law's command through the tape (`TapePlant`) at every
//! recorded sample, and from each the next samples' actuator flow at the integrator's
//! stages (`HeldCommand`) with the plant's Dormand–Prince step against it (its first stage
//! carried over, as the loop does).

use backstep::prelude::*;
use backstep::runtime::integrate::{Stages, Tolerances, landing_stage_times};
use backstep::runtime::{
    Actuator, ConstrainedLaw, HeldCommand, OutputBounds, Reference, TrackingLaw,
};
use backstep::sim::Recording;
use backstep_eval::TapePlant;
use backstep_studio::{Scenario, Silent, simulate, simulate_recording};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Interleaved passes; each part's time is its fastest pass.
const PASSES: usize = 15;

/// The samples stepped from each recorded one: the trace records every 10th.
const CHAIN: usize = 10;

/// One sample's inputs, from a traced run of the scenario.
struct Sample {
    t: f64,
    x: SVector<f64, 2>,
    u: f64,
    u_c: f64,
}

fn main() {
    for stem in ["paper_tracking_explore", "paper_bounds_explore"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{stem}.toml"));
        let scenario = Scenario::load(&path).expect("the scenario loads");
        let (best, counts) = measure(&scenario);
        print_table(stem, &best, counts);
    }
}

/// Each part's fastest time per sample, and the samples the run and the parts take.
fn measure(scenario: &Scenario) -> ([f64; 5], (f64, usize)) {
    let samples = samples_of(scenario);
    let plant = TapePlant::<2, 4, 3>::new(scenario.tapes().clone(), scenario.params().to_vec())
        .expect("the paper plant");
    let ts = scenario.run().sampling.expect("a sampled scenario").period;
    let recording = Recording {
        trace: false,
        settling_band: Some(0.02),
    };
    let parts: [&dyn Fn(); 5] = [
        &|| {
            black_box(simulate_recording(scenario, &Silent, recording).expect("runs"));
        },
        &|| law(&plant, scenario, &samples),
        &|| jets(scenario, &samples),
        &|| flows(scenario, &samples, ts),
        &|| steps(&plant, scenario, &samples, ts),
    ];
    // The run's samples, and those the trace recorded, which the parts are timed on.
    let run_samples = scenario.runs().len() as f64 * (scenario.run().t_end / ts).round();
    let recorded = samples.len() as f64;
    let counts = [
        run_samples,
        recorded,
        recorded,
        recorded,
        recorded * CHAIN as f64,
    ];
    let mut best = [f64::INFINITY; 5];
    for _ in 0..PASSES {
        for ((slot, part), count) in best.iter_mut().zip(&parts).zip(counts) {
            let start = Instant::now();
            part();
            *slot = slot.min(start.elapsed().as_secs_f64() / count);
        }
    }
    (best, (run_samples, samples.len()))
}

/// Every sample of the scenario's runs: the state, u and the command the loop applied.
fn samples_of(scenario: &Scenario) -> Vec<Sample> {
    let simulation = simulate(scenario, &Silent).expect("the scenario runs");
    let records = simulation
        .runs
        .iter()
        .flat_map(|run| &run.run.trace.records);
    records
        .map(|r| Sample {
            t: r.t,
            x: SVector::from_column_slice(&r.x),
            u: r.u,
            u_c: r.u_c,
        })
        .collect()
}

/// The law's command at each recorded sample, its signals' jets taken once: the tracking
/// law's, or the barrier law's with the scenario's bounds.
fn law(plant: &TapePlant<2, 4, 3>, scenario: &Scenario, samples: &[Sample]) {
    let gains = [
        scenario.gains()[0],
        scenario.gains()[1],
        scenario.gains()[2],
    ];
    let actuator = scenario.actuator();
    let jet = jet_at(scenario.reference(), 0.0);
    match scenario.bounds() {
        None => {
            for s in samples {
                black_box(plant.tracking_command(LawInputs {
                    x: black_box(&s.x),
                    u: s.u,
                    reference: &jet,
                    gains: &gains,
                    actuator: &actuator,
                }));
            }
        }
        Some(b) => {
            let bounds = OutputBounds {
                lower: jet_at(&b.lower, 0.0),
                upper: jet_at(&b.upper, 0.0),
            };
            for s in samples {
                let x = black_box(&s.x);
                let command = plant.constrained_command(
                    LawInputs {
                        x,
                        u: s.u,
                        reference: &jet,
                        gains: &gains,
                        actuator: &actuator,
                    },
                    BarrierInputs {
                        bounds: &bounds,
                        delta: b.delta,
                    },
                );
                black_box(command);
            }
        }
    }
}

fn jet_at(signal: &impl Reference, t: f64) -> [f64; 4] {
    let mut jet = [0.0; 4];
    signal.fill_jet(t, &mut jet);
    jet
}

fn jets(scenario: &Scenario, samples: &[Sample]) {
    let mut jet = [0.0; 4];
    for s in samples {
        scenario.reference().fill_jet(black_box(s.t), &mut jet);
        black_box(&jet);
    }
}

fn actuator_of(scenario: &Scenario) -> (Actuator, backstep::runtime::law::Interval) {
    let actuator = Actuator::new(scenario.actuator(), 2.0).expect("valid");
    let xi = scenario.run().sampled_xi().expect("a sampled scenario");
    (actuator, actuator.theorem1_interval(xi))
}

fn flows(scenario: &Scenario, samples: &[Sample], ts: f64) {
    let (actuator, interval) = actuator_of(scenario);
    for s in samples {
        let flow = HeldCommand::new(&actuator, interval, black_box(s.u), s.u_c).expect("gamma 2");
        black_box(flow.at_dormand_prince_stages(ts));
    }
}

/// The sweep loop's integration without its law: from each recorded sample, the next
/// [`CHAIN`] samples with its command held, each the actuator's flow at the stages and the
/// plant's step against it, its first stage carried over from the sample before.
fn steps(plant: &TapePlant<2, 4, 3>, scenario: &Scenario, samples: &[Sample], ts: f64) {
    let (actuator, interval) = actuator_of(scenario);
    let tolerances = Tolerances {
        max_step: ts,
        ..scenario.run().tolerances
    };
    let mut stages = Stages::<[f64; 2]>::fixed();
    for s in samples {
        let (mut z, mut u) = ([s.x[0], s.x[1]], s.u);
        for j in 0..CHAIN {
            let (t, t_next) = (s.t + j as f64 * ts, s.t + (j + 1) as f64 * ts);
            let flow = HeldCommand::new(&actuator, interval, u, s.u_c).expect("gamma 2");
            let inputs = flow.at_dormand_prince_stages(t_next - t);
            let times = landing_stage_times(t, t_next);
            let field = |time: f64, z: &[f64], dz: &mut [f64]| {
                let u = match times.iter().position(|&node| node == time) {
                    Some(stage) => inputs[stage],
                    None => flow.at(time - t),
                };
                plant.vector_field_into(z, u, dz);
            };
            let step =
                stages.dormand_prince_after(field, t, t_next, &mut z, &tolerances, |_, _| true);
            black_box(step.expect("the plant steps"));
            u = inputs[6];
        }
        black_box(z);
    }
}

fn print_table(stem: &str, best: &[f64; 5], (run, recorded): (f64, usize)) {
    let ns = best.map(|b| b * 1e9);
    let floor = ns[1] + ns[4];
    println!(
        "\nscenarios/{stem}.toml: ns per sample, the run over its {run} samples, the parts over \
         the {recorded} its trace records (every 10th), the fastest of {PASSES} interleaved \
         passes:\n"
    );
    let names = [
        "a sweep's run (no trace)",
        "the law's command (tape, native)",
        "the reference's jet",
        "the actuator's flow at the stages",
        "the flow and the plant's step, as the loop steps",
    ];
    println!("| part | ns per sample |\n|---|---:|");
    for (name, value) in names.iter().zip(ns) {
        println!("| {name} | {value:.1} |");
    }
    println!("| floor: the law, the flow and the plant's step | {floor:.1} |");
    println!(
        "| the rest: the reference, checks, metrics, bookkeeping | {:.1} |",
        ns[0] - floor
    );
    println!(
        "| of the flow and step, the plant's step alone | {:.1} |",
        ns[4] - ns[3]
    );
    println!("\nthe run against its floor: {:.2}x", ns[0] / floor);
}
