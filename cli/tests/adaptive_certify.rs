//! `certify` of an adaptive law over a box of (x, u, t) and its estimates: the command's
//! bound held at random points by the batch evaluator, the invariant level held to V (its z
//! part from the evaluator, the estimates' part in closed form) at random points of every
//! face, the estimates' faces included, and the theorem itself: continuous adaptive runs from
//! starts below the level keep x, u and theta_hat in the box, for both laws.

mod common;

use backstep_eval::Enclosure;
use backstep_studio::{CertifyTable, InvariantStatus, Outcome, Scenario, Silent, Status};
use common::points::{assert_level_sound, evaluate_at, lyapunov_at, uniform};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The true a, b and c of the paper's plant (`scenarios/paper_adaptive.toml`); the spec's
/// nominal values are 0.1, 0.1 and 0.2.
const TRUTH: [f64; 3] = [0.3, -0.2, 1.0];

/// The estimates' box: every estimate within 0.1 of its true value.
const ESTIMATES: &str = "theta_hat = [[0.2, 0.4], [-0.3, -0.1], [0.9, 1.1]]";

/// `specs/paper_adaptive.toml` about the constant reference y_d = 0.1 (for the barrier law
/// with bounds [-0.2, 0.4]), in continuous semantics, one run from (x0, u0) with the
/// estimates starting at `initial`, and the box of `cli/tests/invariant.rs` with
/// [`ESTIMATES`].
fn scenario(barrier: bool, x0: &[f64], u0: f64, initial: &[f64]) -> Scenario {
    scenario_adapting(barrier, x0, u0, initial, "5.0, 5.0, 5.0")
}

/// [`scenario`] with Gamma's diagonal `gains`.
fn scenario_adapting(barrier: bool, x0: &[f64], u0: f64, initial: &[f64], gains: &str) -> Scenario {
    let spec = root().join("specs/paper_adaptive.toml");
    let list = |v: &[f64]| {
        let v: Vec<String> = v.iter().map(|v| format!("{v:e}")).collect();
        v.join(", ")
    };
    let (bounds, margin) = if barrier {
        (
            "[bounds]\ndelta = 1.0\nlower = { kind = \"constant\", value = -0.2 }\nupper = { kind = \"constant\", value = 0.4 }\n",
            "output_margin = 0.02\n",
        )
    } else {
        ("", "")
    };
    let text = format!(
        "spec = \"{}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [[{}]]\nu0 = {u0:e}\n\n[truth]\na = {}\nb = {}\nc = {}\n\n[adaptation]\ngains = [{gains}]\ninitial = [{}]\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n[reference]\nkind = \"constant\"\nvalue = 0.1\n\n{bounds}\n[run]\nt_end = 5.0\nsemantics = \"continuous\"\n\n[certify]\nx = [[-0.15, 0.35], [-0.3, 0.3]]\nu = [-0.2, 0.2]\n{ESTIMATES}\n{margin}",
        spec.display(),
        list(x0),
        TRUTH[0],
        TRUTH[1],
        TRUTH[2],
        list(initial),
    );
    Scenario::from_toml(&text, &root().join("scenarios/adaptive-certify-test.toml"))
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn certify(scenario: &Scenario) -> (CertifyTable, Outcome) {
    let table = CertifyTable::from_scenario(scenario).unwrap_or_else(|e| panic!("{e}"));
    let outcome =
        backstep_studio::certify_scenario(scenario, &table, &Silent, None).expect("certifies");
    (table, outcome)
}

/// The equilibrium's neighbourhood the probes and starts are drawn from: (x1, x2, u,
/// theta_hat) about y_d = 0.1 and the true values.
fn near_the_equilibrium(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let e = |c: f64, r: f64| Enclosure {
        lo: c - r,
        hi: c + r,
    };
    let mut p = vec![
        uniform(rng, e(0.1, 0.05)),
        uniform(rng, e(-0.003, 0.05)),
        uniform(rng, e(0.099, 0.05)),
        0.0,
    ];
    p.extend(TRUTH.iter().map(|&theta| uniform(rng, e(theta, 0.05))));
    p
}

#[test]
fn an_adaptive_law_certifies_over_its_estimates_box_with_a_sound_bound_and_level() {
    for barrier in [false, true] {
        let s = scenario(barrier, &[0.1, 0.0], 0.02, &TRUTH);
        let (table, outcome) = certify(&s);
        let certificate = &outcome.certificate;
        assert_eq!(certificate.status, Status::Certified, "barrier {barrier}");
        assert_eq!(certificate.region.theta_hat.len(), 3, "the estimates' box");
        // u_c at random points of the 7-dimensional box, by the batch evaluator, lies in
        // the certified bound.
        let [lo, hi] = certificate.uc_bound.expect("a bound");
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let points: Vec<Vec<f64>> = (0..10_000)
            .map(|_| {
                (table.region.sides().iter())
                    .map(|&e| uniform(&mut rng, e))
                    .collect()
            })
            .filter(|p: &Vec<f64>| !barrier || (-0.18..=0.38).contains(&p[0]))
            .collect();
        let values = evaluate_at(&s, &points);
        let mut largest = 0.0f64;
        for (k, p) in points.iter().enumerate() {
            let u_c = values.get(k, "u_c", 0).expect("u_c");
            assert!(
                lo <= u_c && u_c <= hi,
                "u_c = {u_c} outside [{lo}, {hi}] at {p:?}"
            );
            largest = largest.max(u_c.abs());
        }
        // The barrier law's bound within 3 times the command seen (docs/certify.md).
        if barrier {
            let [a, b] = certificate.uc_seen.expect("the command seen");
            let ratio = lo.abs().max(hi.abs()) / a.abs().max(b.abs()).max(largest);
            assert!(
                ratio <= 3.0,
                "the adaptive barrier bound is {ratio:.2} times"
            );
        }
        // The level is positive and below V at 10^5 random points of the boundary (every
        // face of x, u and the estimates). In seven dimensions those points find no V as
        // small as the search's (it found points of V about half the least random one's),
        // and the level is within 10% of the search's.
        let invariant = &certificate.invariant;
        assert_eq!(
            invariant.status,
            InvariantStatus::Certified,
            "barrier {barrier}"
        );
        let (level, least) = assert_level_sound(&s, &table, &outcome, 100_000);
        let seen = invariant.boundary_min_seen.expect("seen");
        assert!(
            level > 0.0 && level >= 0.9 * seen,
            "barrier {barrier}: level {level}, seen {seen}"
        );
        assert!(
            seen <= least,
            "barrier {barrier}: seen {seen}, least at random points {least}"
        );
        // The start is placed by its V at the truth: the evaluator's z part and the
        // estimates' part (0 here, the estimates starting at the truth).
        let start = vec![0.1, 0.0, 0.02, 0.0, TRUTH[0], TRUTH[1], TRUTH[2]];
        let v0 = lyapunov_at(&s, std::slice::from_ref(&start))[0];
        let placed = &invariant.runs[0];
        let v = placed.v0.expect("v0");
        assert!(
            (v - v0).abs() <= 1e-12 * v0.max(1e-300),
            "v0 {v} against {v0}"
        );
        assert_eq!(placed.inside, v0 < level, "v0 {v0}, level {level}");
    }
}

/// Starts (x0, u0, theta_hat(0)) in the box with V between a tenth of the level and the
/// level, V at the scenario's truth: the set's outer part, where leaving is nearest.
fn starts_below(s: &Scenario, level: f64, count: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut starts = Vec::new();
    for _ in 0..200 {
        let candidates: Vec<Vec<f64>> = (0..20_000)
            .map(|_| near_the_equilibrium(&mut rng))
            .collect();
        let values = lyapunov_at(s, &candidates);
        for (p, v) in candidates.into_iter().zip(values) {
            if (0.1 * level..level).contains(&v) && starts.len() < count {
                starts.push(p);
            }
        }
        if starts.len() == count {
            return starts;
        }
    }
    panic!("too few starts below the level {level}");
}

#[test]
fn adaptive_runs_from_starts_below_the_level_keep_the_state_and_estimates_in_the_box() {
    for barrier in [false, true] {
        let probe = scenario(barrier, &[0.1, 0.0], 0.02, &TRUTH);
        let (table, outcome) = certify(&probe);
        let level = outcome.certificate.invariant.level.expect("a level");
        assert!(level > 0.0);
        let region = &table.region;
        for start in starts_below(&probe, level, 16) {
            let (x0, u0, initial) = (&start[..2], start[2], &start[4..]);
            let s = scenario(barrier, x0, u0, initial);
            let simulation = backstep_studio::simulate(&s, &Silent).expect("runs");
            let run = &simulation.runs[0].run;
            let mut moved = 0.0f64;
            for r in &run.trace.records {
                let inside = (r.x.iter().zip(region.states())).all(|(v, e)| e.contains(*v))
                    && region.input(0).contains(r.u)
                    && (r.theta_hat.iter().zip(region.estimates())).all(|(v, e)| e.contains(*v));
                assert!(
                    inside,
                    "from {start:?}: left the box at t = {}: {:?}, u = {}, theta_hat = {:?}",
                    r.t, r.x, r.u, r.theta_hat
                );
                moved = (r.theta_hat.iter().zip(initial))
                    .map(|(a, b)| (a - b).abs())
                    .fold(moved, f64::max);
                if barrier {
                    assert!(
                        (-0.18..=0.38).contains(&r.x[0]),
                        "y left the band at {}",
                        r.t
                    );
                }
            }
            assert!(moved > 0.0, "the estimates adapt");
            let last = run.trace.records.last().expect("records").t;
            assert!((last - 5.0).abs() < 1e-9, "the run ended at {last}");
        }
    }
}

#[test]
fn a_zero_adaptation_gain_gets_the_law_certified_and_no_level() {
    // The table refuses a zero gain; a sweep's knob can still set one on the table of a
    // scenario that adapts. The law is certified over the box as before, and no level is
    // attempted, for V divides by the gain.
    let adapting = scenario(false, &[0.1, 0.0], 0.02, &TRUTH);
    let table = CertifyTable::from_scenario(&adapting).unwrap_or_else(|e| panic!("{e}"));
    let held = scenario_adapting(false, &[0.1, 0.0], 0.02, &TRUTH, "5.0, 0.0, 5.0");
    let outcome = backstep_studio::certify_scenario(&held, &table, &Silent, None).expect("runs");
    assert_eq!(outcome.certificate.status, Status::Certified);
    let invariant = &outcome.certificate.invariant;
    assert_eq!(invariant.status, InvariantStatus::NotAttempted);
    assert_eq!(invariant.level, None);
    assert!(!invariant.runs[0].inside);
}
