//! The adaptive laws (tuning functions, `shared/notes/adaptive.md`) against their oracles:
//! with Gamma = 0 they are the laws that know their plant at theta = theta_hat, and along the
//! closed loop whose plant has any other theta, V' obeys the exact identity.
//!
//! Every spec of `specs/` gets an adaptive variant: its parameters that enter the drifts
//! linearly (and no g_i) listed as `unknown`; the chain family, which has no parameters,
//! with its coefficients 0.1 (of x1 x_i) and 0.2 (of sin x_i) made parameters b and c.

mod common;

use backstep::{EstimateInputs, LawInputs};
use backstep_design::internals::{Id, Var};
use backstep_design::{Design, LawKind, Signal, design_from_toml};
use backstep_eval::{Point, adaptive_lyapunov_check, evaluate, evaluate_signals};

/// A small deterministic generator (splitmix64), so every run checks the same points.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A spec's text with `unknown` listed before its first table.
fn with_unknowns(text: &str, unknown: &[String]) -> String {
    let list: Vec<String> = unknown.iter().map(|name| format!("{name:?}")).collect();
    let line = format!("unknown = [{}]\n", list.join(", "));
    match text.find("\n[") {
        Some(at) => format!("{}\n{line}{}", &text[..at], &text[at..]),
        None => format!("{line}{text}"),
    }
}

/// The adaptive variant of a spec: its text and its unknowns.
fn adaptive_variant(stem: &str) -> (String, Vec<String>) {
    let path = common::root().join("specs").join(format!("{stem}.toml"));
    let mut text = std::fs::read_to_string(&path).expect("the spec is readable");
    if text.contains("\nunknown = ") {
        let design = design_from_toml(&text, stem).expect("the spec designs");
        let names = design
            .model()
            .unknown()
            .iter()
            .map(|&i| design.model().params()[i].name.to_string())
            .collect();
        return (text, names);
    }
    if !text.contains("[params]") {
        text = text
            .replace("0.1 * x1 * x", "b * x1 * x")
            .replace("0.2 * x", "c * x")
            .replace("[dynamics]", "[params]\nb = 0.1\nc = 0.2\n\n[dynamics]");
    }
    let table: toml::Table = toml::from_str(&text).expect("the spec is TOML");
    let params: Vec<String> = table
        .get("params")
        .and_then(|p| p.as_table())
        .map(|p| p.keys().cloned().collect())
        .unwrap_or_default();
    // Each parameter alone first: those the rules accept are the variant's unknowns.
    let unknown: Vec<String> = params
        .into_iter()
        .filter(|name| {
            design_from_toml(&with_unknowns(&text, std::slice::from_ref(name)), stem).is_ok()
        })
        .collect();
    assert!(!unknown.is_empty(), "{stem}: no parameter can be unknown");
    (with_unknowns(&text, &unknown), unknown)
}

fn adaptive_design(stem: &str) -> Design {
    let (text, _) = adaptive_variant(stem);
    let design = design_from_toml(&text, &format!("{stem} (adaptive)"))
        .unwrap_or_else(|e| panic!("{stem}: {e}"));
    assert!(design.is_adaptive());
    design
}

/// Every spec's stem, the adaptive ones included, but the chains above order 6, whose
/// adaptive variants (two unknowns) outgrow the graph's node limit from order 8 on and take
/// seconds from order 7 (docs/adaptive.md has the growth).
fn stems() -> Vec<&'static str> {
    let large = [
        "chain7", "chain8", "chain9", "chain10", "chain11", "chain12",
    ];
    common::SPEC_STEMS
        .iter()
        .copied()
        .filter(|stem| !large.contains(stem))
        .collect()
}

/// A point of the adaptive laws' domain, tracking or (with bounds) barrier, with theta_hat
/// off the nominal values and Gamma in [0.1, 3] / 4^(n-2). The tuning terms are polynomials
/// in Gamma of a degree that grows with the order: at order 6 and Gamma = 1 the virtual
/// controls reach 1e41 and u_c 1e127 at such points, beyond what any identity can be checked
/// on in f64, so the higher orders are checked at smaller gains.
fn random_point(rng: &mut Rng, design: &Design, barrier: bool) -> Point {
    let n = design.model().order();
    let p = design.unknown_count();
    let u_min = -rng.uniform(0.3, 1.5);
    let u_max = rng.uniform(0.3, 1.5);
    let side = rng.uniform(-0.9, 0.9);
    let nominal: Vec<f64> = design
        .model()
        .unknown()
        .iter()
        .map(|&i| design.model().params()[i].default.expect("a nominal value"))
        .collect();
    let mut point = Point {
        x: (0..n).map(|_| rng.uniform(-0.8, 0.8)).collect(),
        u: if side > 0.0 {
            side * u_max
        } else {
            -side * u_min
        },
        y_d: (0..n + 2).map(|_| rng.uniform(-1.0, 1.0)).collect(),
        lo: Vec::new(),
        hi: Vec::new(),
        k: (0..n + 1).map(|_| rng.uniform(0.5, 3.0)).collect(),
        p1: rng.uniform(1.0, 100.0),
        p2: rng.uniform(0.05, 1.0),
        u_min,
        u_max,
        delta: None,
        theta_hat: Some(
            nominal
                .iter()
                .map(|v| v * rng.uniform(0.5, 1.5) + rng.uniform(-0.1, 0.1))
                .collect(),
        ),
        adaptation: Some(
            (0..p)
                .map(|_| rng.uniform(0.1, 3.0) / 4f64.powi(n.saturating_sub(2) as i32))
                .collect(),
        ),
    };
    if barrier {
        let y_d = point.y_d[0];
        let (alpha, beta) = (rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.5));
        point.lo = std::iter::once(y_d - alpha)
            .chain((0..=n).map(|_| rng.uniform(-0.5, 0.5)))
            .collect();
        point.hi = std::iter::once(y_d + beta)
            .chain((0..=n).map(|_| rng.uniform(-0.5, 0.5)))
            .collect();
        let side = rng.uniform(-0.9, 0.9);
        point.x[0] = y_d
            + if side > 0.0 {
                side * beta
            } else {
                side * alpha
            };
        point.delta = Some(rng.uniform(0.1, 2.0));
    }
    point
}

/// The law that knows its plant, at params = theta_hat: its signals by the interpreter.
fn known_law_at_estimate(design: &Design, law: LawKind, point: &Point) -> Vec<(Signal, f64)> {
    let signals = design.signals(law);
    let ids: Vec<Id> = signals.iter().map(|(_, id)| *id).collect();
    let theta_hat = point.theta_hat.as_ref().expect("the point has estimates");
    let model = design.model();
    let values = evaluate(model.graph(), &ids, |var| match var {
        Var::Param(i) => match model.unknown().iter().position(|&index| index == i) {
            Some(k) => Some(theta_hat[k]),
            None => point.leaf(design, var),
        },
        other => point.leaf(design, other),
    })
    .expect("every leaf has a value");
    signals.iter().map(|(s, _)| *s).zip(values).collect()
}

#[test]
fn with_gamma_zero_the_adaptive_laws_are_the_known_laws_at_theta_hat_for_every_spec() {
    let mut rng = Rng(0x5eed_0001);
    for stem in stems() {
        let design = adaptive_design(stem);
        for law in LawKind::ALL {
            for _ in 0..16 {
                let mut point = random_point(&mut rng, &design, law == LawKind::Constrained);
                point.adaptation = Some(vec![0.0; design.unknown_count()]);
                let adaptive = evaluate_signals(&design, law, &point)
                    .unwrap_or_else(|e| panic!("{stem} {law}: {e}"));
                for k in 0..design.unknown_count() {
                    assert_eq!(adaptive.theta_hat_dot.as_ref().expect("adaptive")[k], 0.0);
                }
                let adaptive_signals = design.adaptive_signals(law);
                let adaptive_ids: Vec<Id> = adaptive_signals.iter().map(|(_, id)| *id).collect();
                let adaptive_values = evaluate(design.model().graph(), &adaptive_ids, |v| {
                    point.leaf(&design, v)
                })
                .expect("bound");
                let known = known_law_at_estimate(&design, law, &point);
                for ((signal, want), got) in known.iter().zip(&adaptive_values) {
                    let error = (got - want).abs();
                    assert!(
                        error <= 1e-12 * want.abs().max(1.0),
                        "{stem} {law} {signal:?}: adaptive {got:e}, known {want:e}, error {error:e}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_lyapunov_identity_holds_with_theta_away_from_theta_hat_for_every_spec_and_both_laws() {
    let mut rng = Rng(0x5eed_0002);
    for stem in stems() {
        let design = adaptive_design(stem);
        for law in LawKind::ALL {
            for _ in 0..24 {
                let point = random_point(&mut rng, &design, law == LawKind::Constrained);
                let theta: Vec<f64> = point
                    .theta_hat
                    .as_ref()
                    .expect("estimates")
                    .iter()
                    .map(|v| v * rng.uniform(-1.0, 3.0) + rng.uniform(-0.5, 0.5))
                    .collect();
                let check = adaptive_lyapunov_check(&design, law, &point, &theta)
                    .unwrap_or_else(|e| panic!("{stem} {law}: {e}"));
                let error = (check.measured - check.predicted).abs();
                assert!(
                    error <= 1e-9 * check.scale.max(1e-12),
                    "{stem} {law}: V' measured {:e}, predicted {:e}, error {error:e}, scale {:e}",
                    check.measured,
                    check.predicted,
                    check.scale
                );
            }
        }
    }
}

/// The oracle has teeth: with the estimate's part of V left out (which is also what a law
/// without the tuning terms would need to satisfy), the identity fails wherever theta is
/// away from theta_hat, by far more than its tolerance.
#[test]
fn the_identity_fails_when_the_estimate_part_is_dropped() {
    let mut rng = Rng(0x5eed_0003);
    let design = adaptive_design("paper_adaptive");
    let mut caught = 0;
    for law in LawKind::ALL {
        for _ in 0..32 {
            let point = random_point(&mut rng, &design, law == LawKind::Constrained);
            let theta_hat = point.theta_hat.clone().expect("estimates");
            let gains = point.adaptation.clone().expect("gains");
            let theta: Vec<f64> = theta_hat.iter().map(|v| v + 0.3).collect();
            let exact = adaptive_lyapunov_check(&design, law, &point, &theta).expect("check");
            let rates = evaluate_signals(&design, law, &point)
                .expect("in the domain")
                .theta_hat_dot
                .expect("adaptive");
            let estimate_part: f64 = (0..rates.len())
                .map(|k| -(theta[k] - theta_hat[k]) * rates[k] / gains[k])
                .sum();
            let without = exact.measured - estimate_part;
            if (without - exact.predicted).abs() > 1e-6 * exact.scale {
                caught += 1;
            }
        }
    }
    assert!(
        caught >= 60,
        "only {caught} of 64 points caught the dropped term"
    );
}

/// The generated adaptive laws of the adaptive specs.
mod generated {
    #[backstep::plant(spec = "specs/first_order_adaptive.toml")]
    #[derive(Clone, Copy, Debug)]
    pub struct FirstOrderAdaptive {
        pub a: f64,
        pub b: f64,
    }

    #[backstep::plant(spec = "specs/paper_adaptive.toml")]
    #[derive(Clone, Copy, Debug)]
    pub struct PaperAdaptive {
        pub a: f64,
        pub b: f64,
        pub c: f64,
    }

    #[backstep::plant(spec = "specs/third_order_adaptive.toml")]
    #[derive(Clone, Copy, Debug)]
    pub struct ThirdOrderAdaptive {
        pub a: f64,
        pub b: f64,
        pub c: f64,
    }

    #[backstep::plant(spec = "specs/sixth_order_adaptive.toml")]
    #[derive(Clone, Copy, Debug)]
    pub struct SixthOrderAdaptive {
        pub a: f64,
        pub b: f64,
    }
}

/// The generated adaptive laws against CasADi's fixtures: every signal and theta_hat' to
/// 1e-10, and the command entry points' u_c and theta_hat' the whole law's bit for bit.
fn assert_generated_adaptive_laws_match<P, const N: usize, const U: usize>(plant: &P, stem: &str)
where
    P: backstep::AdaptiveConstrainedLaw<N, U>,
{
    let fixture = common::fixture(stem);
    assert_eq!(
        plant.nominal_estimates().to_vec(),
        adaptive_design(stem)
            .model()
            .unknown()
            .iter()
            .map(|&i| adaptive_design(stem).model().params()[i]
                .default
                .expect("nominal"))
            .collect::<Vec<_>>()
    );
    let vector = |v: &backstep::runtime::nalgebra::SVector<f64, N>| v.as_slice().to_vec();
    let values = |s: &backstep::Backstepping<N>, v: f64, v_dot: f64, rates: &[f64; U]| {
        backstep_eval::SignalValues {
            phi: vector(&s.phi),
            eta: vector(&s.eta),
            eta_dot: vector(&s.eta_dot),
            rho: s.rho,
            u_c: s.u_c,
            v,
            v_dot,
            theta_hat_dot: Some(rates.to_vec()),
        }
    };
    for (i, fp) in fixture.adaptive_points.iter().enumerate() {
        let p = &fp.point;
        let theta_hat: [f64; U] = common::array(p.theta_hat.as_ref().expect("estimates"));
        let adaptation: [f64; U] = common::array(p.adaptation.as_ref().expect("gains"));
        let estimates = EstimateInputs {
            theta_hat: &theta_hat,
            adaptation: &adaptation,
        };
        let arguments = common::arguments::<P, N>(p);
        let s = plant.adaptive_tracking(arguments.inputs(), estimates);
        let got = values(&s.law.backstepping, s.law.v, s.law.v_dot, &s.theta_hat_dot);
        let what = format!("{stem} generated adaptive tracking point {i}");
        common::assert_signals_close(&what, &got, &fp.tracking, 1e-10);
        assert_rates_close(&what, &s.theta_hat_dot, &fp.tracking);
        let (u_c, rates) = plant.adaptive_tracking_command(arguments.inputs(), estimates);
        assert_eq!(
            u_c.to_bits(),
            s.law.backstepping.u_c.to_bits(),
            "{what}: the command"
        );
        assert_eq!(
            rates.map(f64::to_bits),
            s.theta_hat_dot.map(f64::to_bits),
            "{what}"
        );
    }
    for (i, fp) in fixture.adaptive_constrained_points.iter().enumerate() {
        let p = &fp.point;
        let theta_hat: [f64; U] = common::array(p.theta_hat.as_ref().expect("estimates"));
        let adaptation: [f64; U] = common::array(p.adaptation.as_ref().expect("gains"));
        let estimates = EstimateInputs {
            theta_hat: &theta_hat,
            adaptation: &adaptation,
        };
        assert!(p.delta.is_some(), "constrained points have delta");
        let arguments = common::arguments::<P, N>(p);
        let (inputs, barrier) = (arguments.inputs(), arguments.barrier());
        let s = plant.adaptive_constrained(inputs, barrier, estimates);
        let got = values(&s.law.backstepping, s.law.w, s.law.w_dot, &s.theta_hat_dot);
        let what = format!("{stem} generated adaptive constrained point {i}");
        common::assert_signals_close(&what, &got, &fp.constrained, 1e-10);
        assert_rates_close(&what, &s.theta_hat_dot, &fp.constrained);
        let (u_c, rates) = plant.adaptive_constrained_command(inputs, barrier, estimates);
        assert_eq!(
            u_c.to_bits(),
            s.law.backstepping.u_c.to_bits(),
            "{what}: the command"
        );
        assert_eq!(
            rates.map(f64::to_bits),
            s.theta_hat_dot.map(f64::to_bits),
            "{what}"
        );
    }
}

fn assert_rates_close(what: &str, got: &[f64], want: &backstep_eval::SignalValues) {
    let want = want
        .theta_hat_dot
        .as_ref()
        .expect("the fixture's update law");
    assert_eq!(got.len(), want.len(), "{what}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-10 * w.abs().max(1.0),
            "{what}: theta_hat_dot_{} = {g:e}, CasADi {w:e}",
            k + 1
        );
    }
}

#[test]
fn the_generated_adaptive_laws_match_casadi() {
    use generated::*;
    assert_generated_adaptive_laws_match(
        &FirstOrderAdaptive::SPEC_DEFAULTS,
        "first_order_adaptive",
    );
    assert_generated_adaptive_laws_match(&PaperAdaptive::SPEC_DEFAULTS, "paper_adaptive");
    assert_generated_adaptive_laws_match(
        &ThirdOrderAdaptive::SPEC_DEFAULTS,
        "third_order_adaptive",
    );
    assert_generated_adaptive_laws_match(
        &SixthOrderAdaptive::SPEC_DEFAULTS,
        "sixth_order_adaptive",
    );
    assert_eq!(
        backstep::AdaptiveTrackingLaw::unknown_names(&PaperAdaptive::SPEC_DEFAULTS),
        ["a", "b", "c"]
    );
}

/// The command's clamp xi, as every controller of the runtime applies it.
const XI: f64 = 1000.0;

/// The closed loop of the paper's plant whose coefficients are not the nominal ones, by an
/// RK4 of its own over (x, u, theta_hat): the true plant's vector field (the generated
/// plant at the true values), the actuator model u' = p1 h(u) u_c - p1 p2 u with u_c
/// clamped to xi, and the adaptive tracking law's u_c and theta_hat' at the estimates.
/// Returns the mean |y - y_d| over the last quarter and the final state (x1, x2, u,
/// theta_hat).
fn adaptive_run(truth: [f64; 3], adaptation: [f64; 3], horizon: f64) -> (f64, [f64; 6]) {
    use backstep::runtime::nalgebra::SVector;
    use backstep::{AdaptiveTrackingLaw, Plant};
    let nominal = generated::PaperAdaptive::SPEC_DEFAULTS;
    let true_plant = generated::PaperAdaptive {
        a: truth[0],
        b: truth[1],
        c: truth[2],
    };
    let actuator = common::ACTUATOR;
    let gains = [2.0; 3];
    let reference = |t: f64| {
        [
            0.2 + 0.3 * t.sin(),
            0.3 * t.cos(),
            -0.3 * t.sin(),
            -0.3 * t.cos(),
        ]
    };
    // The state (x1, x2, u, theta_hat) and its rate.
    let rate = |t: f64, s: &[f64; 6]| -> [f64; 6] {
        let x = SVector::<f64, 2>::new(s[0], s[1]);
        let theta_hat = [s[3], s[4], s[5]];
        let law = nominal.adaptive_tracking(
            LawInputs {
                x: &x,
                u: s[2],
                reference: &reference(t),
                gains: &gains,
                actuator: &actuator,
            },
            EstimateInputs {
                theta_hat: &theta_hat,
                adaptation: &adaptation,
            },
        );
        let dx = true_plant.vector_field(&x, s[2]);
        let b = &law.law.backstepping;
        let u_c = b.u_c.clamp(-XI, XI);
        let du = actuator.p1 * b.h * u_c - actuator.p1 * actuator.p2 * s[2];
        let r = law.theta_hat_dot;
        [dx[0], dx[1], du, r[0], r[1], r[2]]
    };
    let dt = 1e-3;
    let steps = (horizon / dt).round() as usize;
    let mut s = [0.2, 0.0, 0.0, nominal.a, nominal.b, nominal.c];
    let (mut sum, mut count) = (0.0, 0usize);
    for step in 0..steps {
        let t = step as f64 * dt;
        let add = |s: &[f64; 6], k: &[f64; 6], h: f64| std::array::from_fn(|i| s[i] + h * k[i]);
        let k1 = rate(t, &s);
        let k2 = rate(t + dt / 2.0, &add(&s, &k1, dt / 2.0));
        let k3 = rate(t + dt / 2.0, &add(&s, &k2, dt / 2.0));
        let k4 = rate(t + dt, &add(&s, &k3, dt));
        s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        assert!(
            s.iter().all(|v| v.is_finite()),
            "the loop is finite at t = {t}"
        );
        assert!(
            actuator.u_min < s[2] && s[2] < actuator.u_max,
            "u = {} inside its bounds at t = {t}",
            s[2]
        );
        let t = t + dt;
        if t > 0.75 * horizon {
            sum += (s[0] - reference(t)[0]).abs();
            count += 1;
        }
    }
    (sum / count as f64, s)
}

/// With the paper's coefficients far from their nominal values (a, b, c at 3, -2 and 5
/// times them), the adaptive tracking law tracks at least 5 times better over the last
/// quarter of a 40 s run than the same law with Gamma = 0 (the known law at the nominal
/// values): measured 15 times. The estimates need not converge (one sinusoid excites
/// little), and b does not.
#[test]
fn adaptation_beats_the_nominal_law_on_a_plant_far_from_its_nominal_values() {
    let truth = [0.3, -0.2, 1.0];
    let (held, _) = adaptive_run(truth, [0.0; 3], 40.0);
    let (adapted, state) = adaptive_run(truth, [2.0; 3], 40.0);
    let estimates = &state[3..];
    assert!(
        adapted * 5.0 <= held,
        "mean |y - y_d| over the last quarter: adaptive {adapted:e}, nominal {held:e}; estimates {estimates:?}"
    );
    assert!(
        (estimates[2] - truth[2]).abs() < 0.2,
        "c's estimate {estimates:?}"
    );
}

/// The runtime's adaptive controller, as `backstep simulate` runs it (the studio, on the
/// spec's tapes: theta_hat integrated with the plant by Dormand-Prince), against this
/// file's own RK4 of the closed loop with the generated law: from x0 = (0.2, 0) over 10 s
/// with Gamma = 2 (where neither loop's command is clamped, so they are the same loop),
/// the same state, actuator and estimates at the end, and the same error over the last
/// quarter. Then the scenario shipped in `scenarios/` in its own (sampled) semantics: the
/// adaptive loop's last-quarter error at least 5 times below Gamma = 0's.
#[test]
fn the_runtimes_adaptive_loop_matches_an_independent_integration() {
    use backstep_studio::{Scenario, Silent, simulate};
    let truth = [0.3, -0.2, 1.0];
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_adaptive.toml");
    let text = std::fs::read_to_string(&path).expect("the shipped adaptive scenario");
    let continuous = text
        .replace(
            "x0 = [[0.0, 0.0], [-0.35, 0.25], [1.25, -0.15]]",
            "x0 = [[0.2, 0.0]]",
        )
        .replace("names = [\"C1\", \"C2\", \"C3\"]", "names = [\"C0\"]")
        .replace("t_end = 40.0", "t_end = 10.0")
        .replace("gains = [5.0, 5.0, 5.0]", "gains = [2.0, 2.0, 2.0]")
        .replace("semantics = \"sampled\"", "semantics = \"continuous\"");
    let scenario = Scenario::from_toml(&continuous, &path).expect("the variant loads");
    let simulation = simulate(&scenario, &Silent).expect("it runs");
    assert_eq!(
        simulation.runs.len(),
        1,
        "the variant runs from x0 = (0.2, 0) alone"
    );
    let run = &simulation.runs[0].run;
    let last = run.trace.records.last().expect("a trace");
    let (own_error, own) = adaptive_run(truth, [2.0; 3], 10.0);
    let runtime = [
        last.x[0],
        last.x[1],
        last.u,
        last.theta_hat[0],
        last.theta_hat[1],
        last.theta_hat[2],
    ];
    assert!(
        (last.t - 10.0).abs() < 1e-12 && run.summary.events.is_empty(),
        "{:?}",
        run.summary.events
    );
    for (i, (got, want)) in runtime.iter().zip(&own).enumerate() {
        assert!(
            (got - want).abs() <= 1e-6 * want.abs().max(1.0),
            "state {i} at t = 10: runtime {got}, own RK4 {want}"
        );
    }
    let quarter: Vec<f64> = (run.trace.records.iter())
        .filter(|r| r.t > 7.5)
        .map(|r| r.error.abs())
        .collect();
    let mean = quarter.iter().sum::<f64>() / quarter.len() as f64;
    assert!(
        (mean - own_error).abs() <= 0.02 * own_error,
        "last quarter: runtime {mean:e}, own {own_error:e}"
    );

    let shipped = Scenario::load(&path).expect("the shipped scenario loads");
    let held_text = {
        let at = text.find("\n[adaptation]").expect("an [adaptation] table");
        let (head, tail) = text.split_at(at);
        format!(
            "{head}{}",
            tail.replacen("gains = [5.0, 5.0, 5.0]", "gains = [0.0, 0.0, 0.0]", 1)
        )
    };
    let held = Scenario::from_toml(&held_text, &path).expect("Gamma = 0 loads");
    let last_quarter = |scenario: &Scenario| -> Vec<f64> {
        let simulation = simulate(scenario, &Silent).expect("it runs");
        (simulation.runs.iter())
            .map(|r| {
                let records: Vec<f64> = (r.run.trace.records.iter())
                    .filter(|rec| rec.t > 30.0)
                    .map(|rec| rec.error.abs())
                    .collect();
                records.iter().sum::<f64>() / records.len() as f64
            })
            .collect()
    };
    let (adapted, nominal) = (last_quarter(&shipped), last_quarter(&held));
    for (a, n) in adapted.iter().zip(&nominal) {
        assert!(
            a * 5.0 <= *n,
            "last quarter's mean |y - y_d|: adaptive {a:e}, Gamma = 0 {n:e}"
        );
    }
}

/// The adaptive barrier law in the runtime's sampled loop (`scenarios/paper_adaptive_bounds.toml`,
/// the same mismatched plant, the estimates projected onto a box): every run keeps y strictly
/// inside its bounds to the end, and tracks at least 5 times better over the last quarter
/// than Gamma = 0, the known barrier law at the nominal values, which keeps y inside too.
/// Without the projection, the estimates wander while S2's command is clamped and its y
/// crosses y_hi: the option is what keeps that run inside.
#[test]
fn the_adaptive_barrier_law_keeps_the_bounds_and_beats_the_nominal_law() {
    use backstep_studio::{Scenario, Silent, simulate};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/paper_adaptive_bounds.toml");
    let text = std::fs::read_to_string(&path).expect("the shipped scenario");
    let at = text.find("\n[adaptation]").expect("an [adaptation] table");
    let (head, tail) = text.split_at(at);
    let held = format!(
        "{head}{}",
        tail.replacen("gains = [0.5, 0.5, 0.5]", "gains = [0.0, 0.0, 0.0]", 1)
    );
    assert_ne!(held, text, "the variant holds the estimates");
    let runs = |scenario: Scenario| {
        let simulation = simulate(&scenario, &Silent).expect("it runs");
        assert_eq!(simulation.runs.len(), 5);
        (simulation.runs.into_iter())
            .map(|r| {
                let s = &r.run.summary;
                let what = format!("{} with Gamma {:?}", r.name, scenario.adaptation());
                assert!(s.t_final == 40.0, "{what} ran to the end: {:?}", s.events);
                let margin = s.min_output_margin.expect("a bounded run");
                assert!(margin > 0.0, "{what}: y stayed inside, margin {margin}");
                let quarter: Vec<f64> = (r.run.trace.records.iter())
                    .filter(|rec| rec.t > 30.0)
                    .map(|rec| rec.error.abs())
                    .collect();
                quarter.iter().sum::<f64>() / quarter.len() as f64
            })
            .collect::<Vec<f64>>()
    };
    let adapted = runs(Scenario::load(&path).expect("it loads"));
    let nominal = runs(Scenario::from_toml(&held, &path).expect("Gamma = 0 loads"));
    let unprojected = text.replace("projection = [[0.0, 0.6], [-0.5, 0.5], [0.0, 2.0]]", "");
    assert_ne!(unprojected, text, "the variant drops the projection");
    let scenario = Scenario::from_toml(&unprojected, &path).expect("it loads");
    let simulation = simulate(&scenario, &Silent).expect("it runs");
    let s2 = &simulation.runs[1];
    assert_eq!(s2.name, "S2");
    let crossed = (s2.run.summary.events.iter())
        .any(|e| matches!(e, backstep::trace::Event::OutputBoundCrossed { .. }));
    assert!(
        crossed,
        "without the projection S2 crosses: {:?}",
        s2.run.summary.events
    );
    for (a, n) in adapted.iter().zip(&nominal) {
        assert!(
            a * 5.0 <= *n,
            "last quarter's mean |y - y_d|: adaptive {a:e}, Gamma = 0 {n:e}"
        );
    }
}

/// The sampled adaptive controller's rule: a sample computes u_c and theta_hat' at the
/// estimates it holds, which then advance by Ts theta_hat' (the update law held over the
/// interval), except after a clamped command, where they are held. theta_hat' comes from
/// the interpreter (`evaluate_signals`), an evaluator of the design of its own.
#[test]
fn the_sampled_controller_advances_its_estimates_by_the_held_update_law() {
    use backstep::runtime::nalgebra::SVector;
    use backstep::{
        Adaptation, Controller, SampledController, Sampling, Sinusoid, TrackingController,
    };
    use backstep_eval::{TapePlant, Tapes};
    let design = common::design("paper_adaptive");
    let tapes = std::sync::Arc::new(Tapes::compile(&design));
    let reference = Sinusoid {
        offset: 0.2,
        amplitude: 0.3,
        frequency: 1.0,
        phase: 0.0,
    };
    let (theta_hat, gamma) = ([0.15, 0.05, 0.3], [1.0, 2.0, 3.0]);
    let (t, x, u) = (0.3, SVector::<f64, 2>::new(0.1, 0.05), 0.1);
    let controller = |xi: f64| {
        let plant = TapePlant::<2, 4, 3>::new(tapes.clone(), vec![0.1, 0.1, 0.2]).expect("fits");
        let law = TrackingController::new(plant, reference, [2.0; 3], common::ACTUATOR)
            .and_then(|law| law.with_adaptation(Adaptation::new(&gamma, &theta_hat)?))
            .expect("a valid adaptive law");
        assert_eq!(law.adaptation().map(Adaptation::count), Some(3));
        SampledController::new(law, Sampling { period: 1e-3, xi }).expect("valid sampling")
    };
    let jet = |t: f64| {
        vec![
            0.2 + 0.3 * f64::sin(t),
            0.3 * t.cos(),
            -0.3 * t.sin(),
            -0.3 * t.cos(),
        ]
    };
    let point = Point {
        x: vec![x[0], x[1]],
        u,
        y_d: jet(t),
        lo: vec![],
        hi: vec![],
        k: vec![2.0; 3],
        p1: common::ACTUATOR.p1,
        p2: common::ACTUATOR.p2,
        u_min: common::ACTUATOR.u_min,
        u_max: common::ACTUATOR.u_max,
        delta: None,
        theta_hat: Some(theta_hat.to_vec()),
        adaptation: Some(gamma.to_vec()),
    };
    let want = evaluate_signals(&design, LawKind::Tracking, &point).expect("in the domain");
    let rates = want.theta_hat_dot.clone().expect("an update law");

    let mut free = controller(1000.0);
    assert_eq!(free.estimates(), &theta_hat, "the estimates it starts from");
    let sample = free.command(t, &x, u).expect("a sample");
    assert!(!sample.clamped);
    assert!((sample.u_c - want.u_c).abs() <= 1e-12 * want.u_c.abs().max(1.0));
    for k in 0..3 {
        let advanced = theta_hat[k] + 1e-3 * rates[k];
        let got = free.estimates()[k];
        assert!(
            (got - advanced).abs() <= 1e-15 * advanced.abs().max(1.0),
            "theta_hat_{k}: {got} against {advanced}"
        );
        assert!(got != theta_hat[k], "the estimate moved");
    }
    free.reset();
    assert_eq!(
        free.estimates(),
        &theta_hat,
        "reset returns to theta_hat(0)"
    );

    let mut clamped = controller(want.u_c.abs() / 2.0);
    let sample = clamped.command(t, &x, u).expect("a sample");
    assert!(sample.clamped);
    assert_eq!(
        clamped.estimates(),
        &theta_hat,
        "held after a clamped command"
    );

    // The projection: each estimate whose step would leave its interval ends on its edge.
    let adaptation = Adaptation::new(&gamma, &theta_hat).expect("valid");
    let edges: Vec<f64> = (0..3).map(|k| theta_hat[k] + 0.5e-3 * rates[k]).collect();
    let (lo, hi): (Vec<f64>, Vec<f64>) = (0..3)
        .map(|k| {
            if rates[k] > 0.0 {
                (-1.0, edges[k])
            } else {
                (edges[k], 1.0)
            }
        })
        .unzip();
    let projected = adaptation
        .with_projection(&lo, &hi)
        .expect("a box around theta_hat(0)");
    let plant = TapePlant::<2, 4, 3>::new(tapes.clone(), vec![0.1, 0.1, 0.2]).expect("fits");
    let law = TrackingController::new(plant, reference, [2.0; 3], common::ACTUATOR)
        .and_then(|law| law.with_adaptation(projected))
        .expect("valid");
    let sampling = Sampling {
        period: 1e-3,
        xi: 1000.0,
    };
    let mut boxed = SampledController::new(law, sampling).expect("valid");
    boxed.command(t, &x, u).expect("a sample");
    assert_eq!(
        boxed.estimates(),
        &edges[..],
        "each estimate stopped at its edge"
    );
    let outside = Adaptation::new(&gamma, &theta_hat)
        .and_then(|a| a.with_projection(&[0.2, -1.0, -1.0], &[1.0, 1.0, 1.0]));
    assert!(outside.is_err(), "theta_hat(0) = 0.15 is outside [0.2, 1]");
}

/// The generated adaptive law runs in the runtime's adaptive controllers as the tapes do: a
/// sampled controller over the generated `PaperAdaptive` and one over its spec's
/// `TapePlant`, stepped 2,000 times along the same states, give the same commands and
/// estimates bit for bit, in both laws.
#[test]
fn the_generated_adaptive_law_runs_in_the_runtimes_adaptive_controllers() {
    use backstep::runtime::nalgebra::SVector;
    use backstep::{
        Adaptation, Barrier, Constant, ConstrainedController, ConstrainedLaw, Controller,
        SampledController, Sampling, Sinusoid, TrackingController, TrackingLaw,
    };
    use backstep_eval::{TapePlant, Tapes};
    let tapes = std::sync::Arc::new(Tapes::compile(&common::design("paper_adaptive")));
    let tape = TapePlant::<2, 4, 3>::new(tapes, vec![0.1, 0.1, 0.2]).expect("fits");
    let generated = generated::PaperAdaptive::SPEC_DEFAULTS;
    assert_eq!(generated.estimate_count(), 3);
    assert_eq!(generated.estimate_name(1), "b");
    let reference = Sinusoid {
        offset: 0.2,
        amplitude: 0.3,
        frequency: 1.0,
        phase: 0.0,
    };
    let adaptation = Adaptation::new(&[1.0, 2.0, 3.0], &[0.15, 0.05, 0.3]).expect("valid");
    let sampling = Sampling {
        period: 1e-3,
        xi: 1000.0,
    };
    let barrier = Barrier {
        lower: Constant(-0.5),
        upper: Constant(0.6),
        delta: 1.0,
    };
    fn run<L: Controller<2, Float = f64>>(law: L, sampling: Sampling) -> Vec<u64> {
        let mut controller = SampledController::new(law, sampling).expect("valid");
        let mut bits = Vec::new();
        for k in 0..2000 {
            let t = f64::from(k) * 1e-3;
            let x = SVector::<f64, 2>::new(0.3 * (2.0 * t).sin(), 0.1 * t.cos());
            let sample = controller.step(t, &x).expect("a sample");
            bits.push(sample.u_c.to_bits());
            bits.extend(controller.estimates().iter().map(|v| v.to_bits()));
        }
        assert_ne!(
            controller.estimates(),
            &[0.15, 0.05, 0.3],
            "the estimates moved"
        );
        bits
    }
    fn tracking<P: TrackingLaw<2, Jet = [f64; 4], Gains = [f64; 3]>>(
        plant: P,
        reference: Sinusoid,
        adaptation: Adaptation,
    ) -> TrackingController<P, Sinusoid, 2> {
        TrackingController::new(plant, reference, [2.0; 3], common::ACTUATOR)
            .and_then(|law| law.with_adaptation(adaptation))
            .expect("valid")
    }
    fn constrained<P: ConstrainedLaw<2, Jet = [f64; 4], Gains = [f64; 3]>>(
        plant: P,
        reference: Sinusoid,
        adaptation: Adaptation,
        barrier: Barrier<Constant, Constant>,
    ) -> ConstrainedController<P, Sinusoid, Constant, Constant, 2> {
        ConstrainedController::new(plant, reference, [2.0; 3], common::ACTUATOR, barrier)
            .and_then(|law| law.with_adaptation(adaptation))
            .expect("valid")
    }
    let own = run(tracking(generated, reference, adaptation), sampling);
    assert_eq!(
        own,
        run(tracking(tape.clone(), reference, adaptation), sampling)
    );
    let own = run(
        constrained(generated, reference, adaptation, barrier),
        sampling,
    );
    assert_eq!(
        own,
        run(constrained(tape, reference, adaptation, barrier), sampling)
    );
}

/// The projection in continuous time: with c's estimate boxed in [0.2, 0.5] (its true value
/// 1.0 outside), the estimate climbs to the box's edge and stays on it, while the other
/// estimates move freely. The rate is zeroed once the edge is reached, so the step that
/// reaches it may pass it by that step's motion (measured: 6e-8); 1e-6 bounds it.
#[test]
fn the_continuous_projection_keeps_an_estimate_in_its_box() {
    use backstep_studio::{Scenario, Silent, simulate};
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_adaptive.toml");
    let text = std::fs::read_to_string(&path).expect("the shipped adaptive scenario");
    let boxed = text
        .replace("t_end = 40.0", "t_end = 20.0")
        .replace("semantics = \"sampled\"", "semantics = \"continuous\"")
        .replace(
            "gains = [5.0, 5.0, 5.0]",
            "gains = [2.0, 2.0, 2.0]\nprojection = [[-1.0, 1.0], [-1.0, 1.0], [0.2, 0.5]]",
        );
    assert_ne!(boxed, text);
    let scenario = Scenario::from_toml(&boxed, &path).expect("the variant loads");
    let simulation = simulate(&scenario, &Silent).expect("it runs");
    let run = &simulation.runs[0].run;
    let c: Vec<f64> = run.trace.records.iter().map(|r| r.theta_hat[2]).collect();
    let (lowest, highest) = (c.iter().copied())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
            (lo.min(c), hi.max(c))
        });
    assert!(
        lowest >= 0.2 - 1e-6 && highest <= 0.5 + 1e-6,
        "c stays in its box: [{lowest}, {highest}]"
    );
    assert!(
        (c[c.len() - 1] - 0.5).abs() < 1e-6,
        "c ends on its edge: {}",
        c[c.len() - 1]
    );
    let a: Vec<f64> = run.trace.records.iter().map(|r| r.theta_hat[0]).collect();
    assert!(a[a.len() - 1] != a[0], "a moves");
}
