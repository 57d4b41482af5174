//! The block plants' closed loop (several inputs, docs/mimo.md): the runtime's block loop
//! against an integrator of this test's own, the scenario's runs (on tapes) against the
//! generated Rust's through the runtime, and every input kept strictly inside its bounds by
//! the sampled loop. A module of `block_generated.rs`, whose generated arm it runs (one test
//! binary fewer to link).

use super::Arm2;
use backstep::prelude::*;
use backstep::runtime::block_loop::{
    BlockController, BlockRun, BlockRunConfig, GeneratedBlockLaw, simulate_block,
};
use backstep::runtime::integrate::Tolerances;
use backstep::runtime::sim::ActuatorSemantics;
use backstep::runtime::{ActuatorParams, LawInputs, Sinusoid};
use backstep_studio::{AnyScenario, BlockScenario, Silent};

/// The spec's values (specs/block/arm2.toml).
const ARM: Arm2 = Arm2 {
    p1: 1.6666666666666667,
    p2: 0.3333333333333333,
    p3: 0.5,
    p4: 1.5,
    p5: 0.5,
    grav: 9.81,
    b: 0.1,
};

const GAINS: [f64; 6] = [4.0, 3.0, 4.0, 3.0, 2.0, 2.0];

fn actuators() -> [ActuatorParams; 2] {
    [
        ActuatorParams {
            u_min: -40.0,
            u_max: 40.0,
            p1: 100.0,
            p2: 0.01,
        },
        ActuatorParams {
            u_min: -15.0,
            u_max: 15.0,
            p1: 100.0,
            p2: 0.01,
        },
    ]
}

fn references() -> Vec<Sinusoid> {
    vec![
        Sinusoid {
            offset: 0.3,
            amplitude: 0.4,
            frequency: 0.5,
            phase: 0.0,
        },
        Sinusoid {
            offset: -0.2,
            amplitude: 0.5,
            frequency: 0.8,
            phase: 1.0,
        },
    ]
}

/// The arm in mass-matrix form, written out here (Spong, Hutchinson and Vidyasagar, ch. 7):
/// M(q) w' = tau - C(q, w) w - g(q) - b w, solved by Cramer's rule.
fn arm_by_hand(a: &Arm2, q: [f64; 2], w: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
    let c2 = q[1].cos();
    let s2 = q[1].sin();
    let m11 = a.p1 + 2.0 * a.p3 * c2;
    let m12 = a.p2 + a.p3 * c2;
    let m22 = a.p2;
    let h = a.p3 * s2;
    let gravity1 = a.p4 * a.grav * q[0].cos() + a.p5 * a.grav * (q[0] + q[1]).cos();
    let gravity2 = a.p5 * a.grav * (q[0] + q[1]).cos();
    let r1 = tau[0] + h * (2.0 * w[0] * w[1] + w[1] * w[1]) - gravity1 - a.b * w[0];
    let r2 = tau[1] - h * w[0] * w[0] - gravity2 - a.b * w[1];
    let det = m11 * m22 - m12 * m12;
    [(r1 * m22 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det]
}

/// h(u) of the smooth saturation model with gamma = 2 (docs/math.md).
fn h(u: f64, a: &ActuatorParams) -> f64 {
    let bound = if u > 0.0 { a.u_max } else { a.u_min };
    1.0 - (u / bound) * (u / bound)
}

/// The generated law's u_c at (t, z), z = [q, w, u], against the test's references.
fn law_command(t: f64, z: &[f64; 6]) -> [f64; 2] {
    let (acts, refs) = (actuators(), references());
    let jet: [[f64; 4]; 2] =
        std::array::from_fn(|j| std::array::from_fn(|k| refs[j].derivative(t, k)));
    let x = backstep::runtime::nalgebra::SVector::<f64, 4>::from_column_slice(&z[..4]);
    let u = backstep::runtime::nalgebra::SVector::<f64, 2>::from_column_slice(&z[4..]);
    let inputs = LawInputs {
        x: &x,
        u: &u,
        reference: &jet,
        gains: &GAINS,
        actuator: &acts,
    };
    let u_c = ARM.tracking_command(inputs);
    [u_c[0], u_c[1]]
}

/// z' under the commands u_c: the plant by hand, each actuator's ODE by hand.
fn rates(z: &[f64; 6], u_c: [f64; 2]) -> [f64; 6] {
    let acts = actuators();
    let dw = arm_by_hand(&ARM, [z[0], z[1]], [z[2], z[3]], [z[4], z[5]]);
    let rate =
        |j: usize| acts[j].p1 * h(z[4 + j], &acts[j]) * u_c[j] - acts[j].p1 * acts[j].p2 * z[4 + j];
    [z[2], z[3], dw[0], dw[1], rate(0), rate(1)]
}

/// One classical RK4 step of z' = field(t, z).
fn rk4(field: impl Fn(f64, &[f64; 6]) -> [f64; 6], t: f64, z: &[f64; 6], dt: f64) -> [f64; 6] {
    let add = |z: &[f64; 6], k: &[f64; 6], s: f64| -> [f64; 6] {
        std::array::from_fn(|i| z[i] + s * k[i])
    };
    let k1 = field(t, z);
    let k2 = field(t + 0.5 * dt, &add(z, &k1, 0.5 * dt));
    let k3 = field(t + 0.5 * dt, &add(z, &k2, 0.5 * dt));
    let k4 = field(t + dt, &add(z, &k3, dt));
    std::array::from_fn(|i| z[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The continuous closed loop z = [q, w, u] integrated by classical RK4 at a fixed step:
/// the generated law's u_c, the plant by hand, each actuator's ODE by hand.
fn by_hand(x0: [f64; 4], u0: [f64; 2], t_end: f64, steps: usize) -> [f64; 6] {
    let field = |t: f64, z: &[f64; 6]| rates(z, law_command(t, z));
    let mut z = [x0[0], x0[1], x0[2], x0[3], u0[0], u0[1]];
    let dt = t_end / steps as f64;
    for i in 0..steps {
        z = rk4(field, i as f64 * dt, &z, dt);
    }
    z
}

/// A run to `t_end` at tight tolerances (rtol 1e-11, atol 1e-13), the physical actuators,
/// every instant recorded: what the runtime's loop is held to the test's integration at.
fn tight_run(t_end: f64, sampling: Option<(f64, Vec<f64>)>) -> BlockRunConfig {
    BlockRunConfig {
        t_end,
        tolerances: Tolerances {
            rtol: 1e-11,
            atol: 1e-13,
            ..Tolerances::default()
        },
        sampling,
        actuator: ActuatorSemantics::Physical,
        record_every: 1,
        trace: true,
        settling_band: None,
    }
}

/// The sampled closed loop by hand: at each sample t_k the generated law's u_c at (t_k, z),
/// each clamped to |u_c_j| <= xi_j and held, and z = [q, w, u] moved to the next sample by
/// classical RK4 in `substeps` fixed steps (the plant by hand, each actuator's ODE by hand).
/// Returns the state at the end and the samples at which some command was clamped.
fn by_hand_sampled(
    (x0, u0): ([f64; 4], [f64; 2]),
    (t_end, ts, xi): (f64, f64, f64),
    substeps: usize,
) -> ([f64; 6], usize) {
    let mut z = [x0[0], x0[1], x0[2], x0[3], u0[0], u0[1]];
    let samples = (t_end / ts).round() as usize;
    let dt = ts / substeps as f64;
    let mut clamped = 0;
    for k in 0..samples {
        let requested = law_command(k as f64 * ts, &z);
        let held = requested.map(|c| c.clamp(-xi, xi));
        clamped += usize::from(held != requested);
        for _ in 0..substeps {
            z = rk4(|_, z| rates(z, held), 0.0, &z, dt);
        }
    }
    (z, clamped)
}

/// The runtime's sampled block loop of the generated arm (each command clamped and held,
/// the physical actuators' exact flows, the integrator's first stage carried across
/// samples) is the sampled loop by hand, to 1e-6 in every state and input at the end, with
/// commands clamped on the way.
#[test]
fn the_arms_sampled_loop_is_the_mass_matrix_plant_sampled_by_hand() {
    let law = generated(None);
    let controller =
        BlockController::new(&law, references(), None, actuator_models()).expect("a controller");
    let (t_end, ts, xi) = (1.0, 0.001, 0.6);
    let config = tight_run(t_end, Some((ts, vec![xi, xi])));
    let (x0, u0) = ([0.1, -0.2, 0.0, 0.3], [19.0, 4.0]);
    let run = simulate_block(&controller, &law, &x0, &u0, &config).expect("runs");
    assert!(run.summary.events.is_empty(), "{:?}", run.summary.events);
    let last = run.records.last().expect("records");
    assert_eq!(last.t, t_end);
    let (expected, clamped) = by_hand_sampled((x0, u0), (t_end, ts, xi), 20);
    let got: Vec<f64> = last.x.iter().chain(&last.u).copied().collect();
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert!(
            (g - e).abs() <= 1e-6 * (1.0 + e.abs()),
            "component {i}: the block loop {g}, by hand {e}"
        );
    }
    let runtime_clamped = (run.summary.inputs.iter())
        .map(|i| i.clamped_samples.expect("sampled"))
        .max()
        .expect("inputs");
    assert!(
        clamped > 0 && runtime_clamped > 0,
        "the clamp acts: {clamped}"
    );
}

fn generated(delta: Option<[f64; 2]>) -> GeneratedBlockLaw<Arm2, 4, 2, 4, 6> {
    GeneratedBlockLaw {
        plant: ARM,
        gains: GAINS,
        actuators: actuators(),
        delta,
    }
}

fn actuator_models() -> Vec<backstep::runtime::Actuator> {
    (actuators().iter())
        .map(|&a| backstep::runtime::Actuator::new(a, 2.0).expect("a valid actuator"))
        .collect()
}

/// The runtime's continuous block loop of the generated arm is the mass-matrix plant
/// integrated by this test's own RK4, to 1e-6 in every state and input at the end.
#[test]
fn the_arms_continuous_loop_is_the_mass_matrix_plant_integrated_directly() {
    let law = generated(None);
    let controller =
        BlockController::new(&law, references(), None, actuator_models()).expect("a controller");
    let config = tight_run(2.0, None);
    let (x0, u0) = ([0.1, -0.2, 0.0, 0.3], [19.0, 4.0]);
    let run = simulate_block(&controller, &law, &x0, &u0, &config).expect("runs");
    assert!(run.summary.events.is_empty(), "{:?}", run.summary.events);
    let last = run.records.last().expect("records");
    assert_eq!(last.t, 2.0);
    let expected = by_hand(x0, u0, 2.0, 40_000);
    let got: Vec<f64> = last.x.iter().chain(&last.u).copied().collect();
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert!(
            (g - e).abs() <= 1e-6 * (1.0 + e.abs()),
            "component {i}: the block loop {g}, by hand {e}"
        );
    }
    // And the loop moved: the arm tracks, so the state is far from where it started.
    assert!((got[0] - x0[0]).abs() > 0.05, "{got:?}");
}

fn scenario(stem: &str) -> BlockScenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{stem}.toml"));
    match AnyScenario::load(&path).expect("a shipped scenario") {
        AnyScenario::Block(block) => block,
        AnyScenario::Single(_) => panic!("{stem} is a block plant's scenario"),
    }
}

/// Two runs agree record by record, to `tolerance` relative.
fn assert_runs_agree(a: &BlockRun, b: &BlockRun, tolerance: f64, what: &str) {
    assert_eq!(a.records.len(), b.records.len(), "{what}: records");
    for (ra, rb) in a.records.iter().zip(&b.records) {
        assert_eq!(ra.t, rb.t, "{what}");
        let pairs =
            (ra.x.iter().chain(&ra.u).chain(&ra.u_c)).zip(rb.x.iter().chain(&rb.u).chain(&rb.u_c));
        for (va, vb) in pairs {
            assert!(
                (va - vb).abs() <= tolerance * (1.0 + vb.abs()),
                "{what} at t = {}: {va} against {vb}",
                ra.t
            );
        }
    }
}

/// The shipped arm scenarios (both laws), run as `backstep simulate` runs them (the law on
/// tapes), equal the generated Rust law run through the runtime's block loop.
#[test]
fn the_arm_scenarios_runs_are_the_generated_laws_through_the_runtime() {
    for (stem, barrier) in [("arm_tracking", false), ("arm_barrier", true)] {
        let scenario = scenario(stem);
        let simulation = backstep_studio::simulate_block(&scenario, &Silent).expect("simulates");
        let gains: [f64; 6] = scenario.gains().try_into().expect("six gains");
        let acts: [ActuatorParams; 2] = scenario.actuators().try_into().expect("two");
        let bounds = scenario.bounds().map(|b| b.outputs.clone());
        let delta = scenario.bounds().map(|b| [b.delta[0], b.delta[1]]);
        assert_eq!(delta.is_some(), barrier, "{stem}");
        let runs = |plant: Arm2| {
            let law: GeneratedBlockLaw<_, 4, 2, 4, 6> = GeneratedBlockLaw {
                plant,
                gains,
                actuators: acts,
                delta,
            };
            let models = scenario.actuator_models().expect("models");
            let controller =
                BlockController::new(&law, scenario.references().to_vec(), bounds.clone(), models)
                    .expect("a controller");
            let config = backstep_studio::block_config(&scenario, Default::default());
            (scenario.runs().iter())
                .map(|(_, x0)| {
                    simulate_block(&controller, &law, x0, scenario.u0(), &config).expect("runs")
                })
                .collect::<Vec<_>>()
        };
        // The barrier scenario's spec leaves q2 unbounded: its generated law is arm2's with
        // that key, which the attribute's spec file gives.
        let runtime = if barrier {
            runs_unbounded(&scenario)
        } else {
            runs(ARM)
        };
        for (tape, generated) in simulation.runs.iter().zip(&runtime) {
            assert_runs_agree(&tape.run, generated, 1e-9, &format!("{stem}/{}", tape.name));
        }
    }
}

#[backstep::plant(spec = "specs/block/variants/arm2_q2_unbounded.toml")]
#[derive(Clone, Copy)]
pub struct Arm2FreeElbow {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub p4: f64,
    pub p5: f64,
    pub grav: f64,
    pub b: f64,
}

/// The barrier scenario's runs through the generated law of its own spec.
fn runs_unbounded(scenario: &BlockScenario) -> Vec<BlockRun> {
    let plant = Arm2FreeElbow {
        p1: ARM.p1,
        p2: ARM.p2,
        p3: ARM.p3,
        p4: ARM.p4,
        p5: ARM.p5,
        grav: ARM.grav,
        b: ARM.b,
    };
    assert_eq!(plant.bounded_outputs(), [true, false]);
    let b = scenario.bounds().expect("the barrier law");
    let law: GeneratedBlockLaw<_, 4, 2, 4, 6> = GeneratedBlockLaw {
        plant,
        gains: scenario.gains().try_into().expect("six gains"),
        actuators: scenario.actuators().try_into().expect("two"),
        delta: Some([b.delta[0], b.delta[1]]),
    };
    let models = scenario.actuator_models().expect("models");
    let controller = BlockController::new(
        &law,
        scenario.references().to_vec(),
        Some(b.outputs.clone()),
        models,
    )
    .expect("a controller");
    let config = backstep_studio::block_config(scenario, Default::default());
    (scenario.runs().iter())
        .map(|(_, x0)| simulate_block(&controller, &law, x0, scenario.u0(), &config).expect("runs"))
        .collect()
}

/// The sampled loop keeps every input strictly inside its actuator's bounds, at every
/// sample of every shipped block scenario, in both actuator semantics, clamped or not; and
/// the barrier law keeps the bounded output inside its bounds.
#[test]
fn the_sampled_loop_keeps_every_input_strictly_inside_its_bounds() {
    for stem in ["arm_tracking", "arm_barrier", "ship_heading"] {
        for semantics in [ActuatorSemantics::Physical, ActuatorSemantics::Filter] {
            let scenario = scenario(stem).with_actuator_semantics(semantics);
            let simulation =
                backstep_studio::simulate_block(&scenario, &Silent).expect("simulates");
            for result in &simulation.runs {
                let what = format!("{stem} ({semantics:?})/{}", result.name);
                let s = &result.run.summary;
                assert_eq!(s.t_final, scenario.run().t_end, "{what}: {:?}", s.events);
                for (j, input) in s.inputs.iter().enumerate() {
                    let bounds = scenario.actuators()[j].bounds();
                    assert!(input.within_bounds, "{what}: input {j}");
                    assert!(
                        bounds.lo < input.u_lowest && input.u_highest < bounds.hi,
                        "{what}: input {j} in [{}, {}]",
                        input.u_lowest,
                        input.u_highest
                    );
                }
                for (j, output) in s.outputs.iter().enumerate() {
                    if let Some(margin) = output.min_margin {
                        assert!(margin > 0.0, "{what}: output {j}'s margin {margin}");
                    }
                }
            }
        }
    }
    // The ship's thrust saturates: its commands are clamped, and still no input leaves.
    let ship = backstep_studio::simulate_block(&scenario("ship_heading"), &Silent).expect("runs");
    let clamped: u64 = (ship.runs.iter())
        .flat_map(|r| {
            r.run
                .summary
                .inputs
                .iter()
                .filter_map(|i| i.clamped_samples)
        })
        .sum();
    assert!(clamped > 0, "the ship's scenario clamps its commands");
}

/// The arm with a free elbow is arm2.toml with `unbounded = ["q2"]`, line for line.
#[test]
fn the_free_elbow_spec_is_the_arm_with_one_key_more() {
    let read = |path: &str| {
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
            .expect("a spec")
    };
    let code = |text: &str| -> Vec<String> {
        (text.lines())
            .filter(|l| !l.starts_with('#') && !l.starts_with("unbounded"))
            .map(str::to_owned)
            .collect()
    };
    let variant = read("specs/block/variants/arm2_q2_unbounded.toml");
    assert_eq!(code(&variant), code(&read("specs/block/arm2.toml")));
    assert!(variant.lines().any(|l| l == "unbounded = [\"q2\"]"));
}

/// The controller refuses a state or an input of the wrong length, never indexes past it.
#[test]
fn the_block_controller_refuses_a_point_of_the_wrong_sizes() {
    let law = generated(None);
    let controller =
        BlockController::new(&law, references(), None, actuator_models()).expect("a controller");
    for (x, u) in [
        (&[0.0; 3][..], &[0.0; 2][..]),
        (&[0.0; 4][..], &[0.0; 1][..]),
    ] {
        let refusal = controller.command(0.0, x, u).expect_err("the wrong sizes");
        assert!(
            refusal.error.to_string().contains("x and u"),
            "{}",
            refusal.error
        );
    }
    assert!(controller.command(0.0, &[0.0; 4], &[19.0, 4.0]).is_ok());
}

/// A run past the record limit is refused before any work, never a hang or an exhausted
/// memory: the continuous loop's records, and the sampled loop's samples.
#[test]
fn a_block_run_past_its_limits_is_refused_before_it_starts() {
    let law = generated(None);
    let controller =
        BlockController::new(&law, references(), None, actuator_models()).expect("a controller");
    let (x0, u0) = ([0.0; 4], [19.0, 4.0]);
    let mut config = BlockRunConfig {
        t_end: 1e9,
        tolerances: Tolerances::default(),
        sampling: None,
        actuator: ActuatorSemantics::Physical,
        record_every: 1,
        trace: true,
        settling_band: None,
    };
    let too_much = |config: &BlockRunConfig| {
        let error = simulate_block(&controller, &law, &x0, &u0, config).expect_err("refused");
        assert!(error.to_string().contains("more than"), "{error}");
    };
    too_much(&config);
    config.sampling = Some((1e-3, vec![10.0, 10.0]));
    too_much(&config);
    config.t_end = 1.0;
    config.sampling = Some((1e-3, vec![10.0]));
    let error = simulate_block(&controller, &law, &x0, &u0, &config).expect_err("one xi");
    assert!(error.to_string().contains("xi"), "{error}");
}

/// A block run's summary over every sample (each output's IAE and ISE, its settling time
/// into a band) is its trace's, recomputed here from the recorded samples by the trapezoid
/// rule, when the trace keeps every sample.
#[test]
fn a_block_runs_error_integrals_and_settling_times_are_its_traces() {
    let scenario = scenario("arm_tracking");
    let band = 0.01;
    let recording = backstep::runtime::sim::Recording {
        trace: true,
        settling_band: Some(band),
    };
    let mut config = backstep_studio::block_config(&scenario, recording);
    config.record_every = 1;
    let law = backstep_studio::block_law(&scenario).expect("the law");
    let controller = BlockController::new(
        &law,
        scenario.references().to_vec(),
        None,
        scenario.actuator_models().expect("models"),
    )
    .expect("a controller");
    let truth =
        backstep_eval::BlockTapePlant::new(scenario.tapes().clone(), scenario.truth().to_vec())
            .expect("the plant");
    for (name, x0) in scenario.runs() {
        let run = simulate_block(&controller, &truth, x0, scenario.u0(), &config).expect("runs");
        for (j, output) in run.summary.outputs.iter().enumerate() {
            let errors: Vec<(f64, f64)> = (run.records.iter())
                .map(|r| (r.t, r.x[j] - r.y_d[j]))
                .collect();
            let (mut iae, mut ise) = (0.0, 0.0);
            for pair in errors.windows(2) {
                let ((t0, e0), (t1, e1)) = (pair[0], pair[1]);
                iae += 0.5 * (t1 - t0) * (e0.abs() + e1.abs());
                ise += 0.5 * (t1 - t0) * (e0 * e0 + e1 * e1);
            }
            let settled = (errors.iter().rev())
                .find(|(_, e)| e.abs() > band)
                .map_or(0.0, |(t, _)| *t);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
            assert!(
                close(output.iae, iae),
                "{name}/{j}: IAE {} against {iae}",
                output.iae
            );
            assert!(
                close(output.ise, ise),
                "{name}/{j}: ISE {} against {ise}",
                output.ise
            );
            assert_eq!(output.settling_time, Some(settled), "{name}/{j}");
            assert!(
                settled > 0.0 && settled < config.t_end,
                "{name}/{j}: it settles"
            );
        }
    }
}
