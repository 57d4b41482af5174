//! `backstep certify`'s invariant set: tight on the paper plant's boxes, the theorem itself
//! (continuous runs from starts below the level stay in the box), a box that cannot hold a
//! level set, and the starts placed right. (Its soundness at random points of every spec's
//! boundary is held with the every-spec certification, in `certify.rs`.)

mod common;

use backstep_eval::Enclosure;
use backstep_studio::{CertifyTable, InvariantStatus, Outcome, Scenario, Silent, Status};
use common::points::{assert_level_sound, lyapunov_at, uniform};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The tables of a scenario of the paper plant (or of `spec`) apart from its runs.
struct Setup<'a> {
    spec: &'a str,
    order: usize,
    reference: &'a str,
    bounds: Option<(f64, f64)>,
    t_end: f64,
    certify: &'a str,
}

/// The scenario of `setup` with one run per start, all from `u0`.
fn scenario(setup: &Setup<'_>, starts: &[Vec<f64>], u0: f64) -> Scenario {
    let spec = root().join(setup.spec);
    let gains = vec!["2.0"; setup.order + 1].join(", ");
    let x0: Vec<String> = starts
        .iter()
        .map(|x| {
            let values: Vec<String> = x.iter().map(|v| format!("{v:e}")).collect();
            format!("[{}]", values.join(", "))
        })
        .collect();
    let bounds = match setup.bounds {
        Some((lo, hi)) => format!(
            "[bounds]\ndelta = 1.0\nlower = {{ kind = \"constant\", value = {lo} }}\nupper = {{ kind = \"constant\", value = {hi} }}\n"
        ),
        None => String::new(),
    };
    let text = format!(
        "spec = \"{}\"\ngains = [{gains}]\nx0 = [{}]\nu0 = {u0:e}\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n[reference]\n{}\n\n{bounds}\n[run]\nt_end = {}\nsemantics = \"continuous\"\n\n[certify]\n{}\n",
        spec.display(),
        x0.join(", "),
        setup.reference,
        setup.t_end,
        setup.certify,
    );
    Scenario::from_toml(&text, &root().join("scenarios/invariant-test.toml"))
        .unwrap_or_else(|e| panic!("{}: {e}\n{text}", setup.spec))
}

fn certify(scenario: &Scenario) -> (CertifyTable, Outcome) {
    let table = CertifyTable::from_scenario(scenario).unwrap_or_else(|e| panic!("{e}"));
    let outcome =
        backstep_studio::certify_scenario(scenario, &table, &Silent, None).expect("certifies");
    (table, outcome)
}

/// The paper plant about a constant reference, y_d = 0.1, with the box around it.
fn constant_reference(bounds: Option<(f64, f64)>) -> Setup<'static> {
    Setup {
        spec: "specs/paper.toml",
        order: 2,
        reference: "kind = \"constant\"\nvalue = 0.1",
        bounds,
        t_end: 5.0,
        certify: if bounds.is_some() {
            "x = [[-0.15, 0.35], [-0.3, 0.3]]\nu = [-0.2, 0.2]\noutput_margin = 0.02"
        } else {
            "x = [[-0.15, 0.35], [-0.3, 0.3]]\nu = [-0.2, 0.2]"
        },
    }
}

#[test]
fn the_level_is_within_half_of_the_boundarys_least_v_on_the_paper_boxes() {
    // The paper's tracking box around C1-C3 (t in [0, 20], u in Theorem 1's interval), and
    // the box about a constant reference for both laws.
    let mut text =
        std::fs::read_to_string(root().join("scenarios/paper_tracking.toml")).expect("scenario");
    text.push_str("\n[certify]\nx = [[-0.5, 1.5], [-1.0, 1.0]]\n");
    let paper = Scenario::from_toml(&text, &root().join("scenarios/paper_tracking.toml"))
        .expect("validates");
    let cases = [
        ("paper tracking", paper),
        (
            "constant reference",
            scenario(&constant_reference(None), &[vec![0.1, 0.0]], 0.02),
        ),
        (
            "constant reference, barrier",
            scenario(
                &constant_reference(Some((-0.2, 0.4))),
                &[vec![0.1, 0.0]],
                0.02,
            ),
        ),
    ];
    for (name, s) in cases {
        let (table, outcome) = certify(&s);
        let invariant = &outcome.certificate.invariant;
        assert_eq!(invariant.status, InvariantStatus::Certified, "{name}");
        let (level, least) = assert_level_sound(&s, &table, &outcome, 100_000);
        let seen = invariant.boundary_min_seen.expect("seen");
        // docs/certify.md gives these ratios.
        assert!(
            level >= 0.5 * seen,
            "{name}: level {level}, boundary min seen {seen}"
        );
        assert!(
            level >= 0.5 * least,
            "{name}: level {level}, least V at random points {least}"
        );
    }
}

/// Starts at t = 0 in the box with V below the level: the equilibrium of the constant
/// reference perturbed at random, kept where V is between a tenth of the level and the
/// level (the set's outer part, where leaving would be nearest).
fn starts_below(s: &Scenario, level: f64, count: usize) -> Vec<(Vec<f64>, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut starts = Vec::new();
    let mut tries = 0;
    while starts.len() < count {
        tries += 1;
        assert!(tries < 200, "too few starts below the level");
        let candidates: Vec<Vec<f64>> = (0..20_000)
            .map(|_| {
                let e = |c: f64, r: f64| Enclosure {
                    lo: c - r,
                    hi: c + r,
                };
                vec![
                    uniform(&mut rng, e(0.1, 0.05)),
                    uniform(&mut rng, e(-0.001, 0.05)),
                    uniform(&mut rng, e(0.0198, 0.05)),
                    0.0,
                ]
            })
            .collect();
        let values = lyapunov_at(s, &candidates);
        for (p, v) in candidates.iter().zip(values) {
            if (0.1 * level..level).contains(&v) && starts.len() < count {
                starts.push((p[..2].to_vec(), p[2]));
            }
        }
    }
    starts
}

#[test]
fn continuous_runs_from_starts_below_the_level_stay_in_the_box() {
    for bounds in [None, Some((-0.2, 0.4))] {
        let setup = constant_reference(bounds);
        let probe = scenario(&setup, &[vec![0.1, 0.0]], 0.02);
        let (table, outcome) = certify(&probe);
        let level = outcome.certificate.invariant.level.expect("a level");
        assert!(level > 0.0);
        let region = &table.region;
        for (x0, u0) in starts_below(&probe, level, 24) {
            let s = scenario(&setup, std::slice::from_ref(&x0), u0);
            let simulation = backstep_studio::simulate(&s, &Silent).expect("runs");
            let run = &simulation.runs[0].run;
            for r in run.trace.records.iter() {
                let inside = r.x.iter().zip(region.states()).all(|(v, e)| e.contains(*v))
                    && region.input(0).contains(r.u);
                assert!(
                    inside,
                    "from {x0:?}, u0 = {u0}: left the box at t = {}: {:?}, u = {}",
                    r.t, r.x, r.u
                );
                if let Some(b) = r.bounds {
                    let m = table.output_margin;
                    assert!(
                        b.lo + m <= r.x[0] && r.x[0] <= b.hi - m,
                        "the output left the band at t = {}",
                        r.t
                    );
                }
            }
            let last = run.trace.records.iter().last().expect("records").t;
            assert!((last - 5.0).abs() < 1e-9, "the run ended at {last}");
        }
    }
}

#[test]
fn a_box_the_reference_crosses_has_a_level_no_start_beats() {
    // y_d = 0.2 + 0.3 sin t crosses x1 in [-0.05, 0.05] and leaves it: at t = 0 it is at
    // 0.2, so V >= phi_1^2 / 2 >= 0.011 in the whole box, and a level below the boundary's
    // least V, which the reference's crossing makes small, is beaten by no start, though
    // the starts lie in the box.
    let setup = Setup {
        spec: "specs/paper.toml",
        order: 2,
        reference: "kind = \"sinusoid\"\noffset = 0.2\namplitude = 0.3\nfrequency = 1.0\nphase = 0.0",
        bounds: None,
        t_end: 20.0,
        certify: "x = [[-0.05, 0.05], [-0.2, 0.2]]\nu = [-0.1, 0.1]",
    };
    let s = scenario(&setup, &[vec![0.0, 0.0], vec![0.01, -0.01]], 0.0);
    let (_, outcome) = certify(&s);
    assert_eq!(outcome.certificate.status, Status::Certified);
    let invariant = &outcome.certificate.invariant;
    assert_eq!(invariant.status, InvariantStatus::Certified);
    let level = invariant.level.expect("a level");
    for run in &invariant.runs {
        let v0 = run.v0.expect("finite at the start");
        assert!(
            !run.inside && v0 >= level,
            "{}: v0 {v0}, level {level}",
            run.name
        );
    }
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let region = CertifyTable::from_scenario(&s).expect("the table").region;
    let points: Vec<Vec<f64>> = (0..10_000)
        .map(|_| {
            let mut p: Vec<f64> = region
                .sides()
                .iter()
                .map(|&e| uniform(&mut rng, e))
                .collect();
            p[3] = 0.0;
            p
        })
        .collect();
    let least = lyapunov_at(&s, &points)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    assert!(
        least >= level,
        "V = {least} at t = 0 in the box, below the level {level}"
    );
}

#[test]
fn a_start_is_inside_exactly_when_it_is_in_the_box_below_the_level() {
    let setup = constant_reference(None);
    let starts = [
        vec![0.1, 0.0],
        vec![0.1, -0.001],
        vec![0.2, 0.1],
        vec![0.5, 0.0],
    ];
    let s = scenario(&setup, &starts, 0.0198);
    let (table, outcome) = certify(&s);
    let invariant = &outcome.certificate.invariant;
    let level = invariant.level.expect("a level");
    let points: Vec<Vec<f64>> = starts
        .iter()
        .map(|x| vec![x[0], x[1], 0.0198, 0.0])
        .collect();
    let values = lyapunov_at(&s, &points);
    for ((run, p), v) in invariant.runs.iter().zip(&points).zip(values) {
        let in_box = p
            .iter()
            .zip(table.region.sides())
            .all(|(v, e)| e.contains(*v));
        assert_eq!(
            run.v0.map(|v0| (v0 - v).abs() <= 1e-12 * v.abs().max(1.0)),
            Some(true)
        );
        assert_eq!(
            run.inside,
            in_box && v < level,
            "{}: v0 {v}, level {level}",
            run.name
        );
    }
    assert!(invariant.runs[1].inside && !invariant.runs[3].inside);
}

#[test]
fn a_sweep_with_inside_invariant_keeps_the_designs_whose_set_holds_every_start() {
    // About the constant reference with k1 = 2, the start A = (0.1, 0) is inside the set; with
    // k1 = 8 the virtual control is steeper, the boundary's least V far smaller, and A is not.
    let setup = constant_reference(None);
    let base = scenario(&setup, &[vec![0.1, 0.0]], 0.02);
    let text = format!(
        "{}\n[explore]\nsampling = \"grid\"\nobjective = \"iae\"\n\n[explore.vary]\nk1 = {{ values = [2.0, 8.0] }}\n\n[explore.constraints]\ninside_invariant = true\n",
        base.text()
    );
    let s = Scenario::from_toml(&text, base.path()).expect("validates");
    let explore = backstep_studio::Explore::from_scenario(&s).expect("the table");
    let rows = backstep_studio::sweep_rows(
        &s,
        &explore,
        backstep_studio::Shard::WHOLE,
        &backstep_studio::Work {
            jobs: Some(1),
            ..backstep_studio::Work::quiet()
        },
    )
    .expect("rows");
    assert_eq!(rows.len(), 2);
    assert!(rows[0].feasible, "{:?}", rows[0].reason);
    assert!(!rows[1].feasible);
    let reason = rows[1].reason.as_deref().unwrap_or_default();
    assert!(
        reason.contains("not inside the invariant set") && reason.contains("run1"),
        "{reason}"
    );
    // Without a [certify] table the constraint is refused with its key.
    let bare = text.replace(&format!("[certify]\n{}\n", setup.certify), "");
    assert_ne!(bare, text);
    let s = Scenario::from_toml(&bare, base.path()).expect("validates");
    let error = backstep_studio::Explore::from_scenario(&s)
        .expect_err("no box")
        .to_string();
    assert!(
        error.contains("explore.constraints.inside_invariant"),
        "{error}"
    );
}

#[test]
fn the_command_bound_is_within_its_targets_of_the_command_seen() {
    // docs/certify.md's targets: a tracking law's bound within 1.5 times the largest |u_c|
    // the tightening saw, a barrier law's within 3 times; and the bound holds u_c at 10^4
    // random points of the box (the batch evaluator's).
    for (bounds, target) in [(None, 1.5), (Some((-0.2, 0.4)), 3.0)] {
        let s = scenario(&constant_reference(bounds), &[vec![0.1, 0.0]], 0.02);
        let (table, outcome) = certify(&s);
        let c = &outcome.certificate;
        let ([lo, hi], [seen_lo, seen_hi]) = (c.uc_bound.expect("bound"), c.uc_seen.expect("seen"));
        let ratio = lo.abs().max(hi.abs()) / seen_lo.abs().max(seen_hi.abs());
        assert!(
            (1.0..target).contains(&ratio),
            "{bounds:?}: bound {ratio:.3} times the command seen"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let points: Vec<Vec<f64>> = (0..10_000)
            .filter_map(|_| {
                let p: Vec<f64> = table
                    .region
                    .sides()
                    .iter()
                    .map(|&e| uniform(&mut rng, e))
                    .collect();
                let m = table.output_margin;
                let kept = bounds.is_none_or(|(y_lo, y_hi)| y_lo + m <= p[0] && p[0] <= y_hi - m);
                kept.then_some(p)
            })
            .collect();
        let values = common::points::evaluate_at(&s, &points);
        for (i, p) in points.iter().enumerate() {
            let u_c = values.get(i, "u_c", 0).expect("u_c");
            assert!(
                lo <= u_c && u_c <= hi,
                "u_c = {u_c} at {p:?} outside [{lo}, {hi}]"
            );
        }
    }
}
