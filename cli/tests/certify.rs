//! `backstep certify`: soundness (random points of every certified box inside the bound, and
//! of its boundary above the invariant level, for every spec and both laws), refutation with its witnesses, tightness, bad tables refused
//! with their keys, and the command's files.

mod common;

use backstep_eval::{Batch, Enclosure, Input};
use backstep_runtime::Reference;
use backstep_studio::{CertifyTable as Certify, Outcome, Scenario, Silent, Status};
use common::points::{assert_level_sound, uniform};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scenario of `spec` (a path from the repository's root) with the given tables.
fn scenario(spec: &str, order: usize, bounds: bool, certify: &str) -> Scenario {
    let spec = root().join(spec);
    let gains = vec!["2.0"; order + 1].join(", ");
    let x0 = vec!["0.0"; order].join(", ");
    let bounds = if bounds {
        "[bounds]\ndelta = 1.0\nlower = { kind = \"constant\", value = -1.0 }\nupper = { kind = \"constant\", value = 1.0 }\n"
    } else {
        ""
    };
    let text = format!(
        "spec = \"{}\"\ngains = [{gains}]\nx0 = [[{x0}]]\nu0 = 0.0\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n[reference]\nkind = \"sinusoid\"\noffset = 0.05\namplitude = 0.05\nfrequency = 1.0\nphase = 0.0\n\n{bounds}\n[run]\nt_end = 5.0\nsemantics = \"continuous\"\n\n[certify]\n{certify}\n",
        spec.display()
    );
    Scenario::from_toml(&text, &root().join("scenarios/certify-test.toml"))
        .unwrap_or_else(|e| panic!("{spec:?}: {e}\n{text}"))
}

fn run(scenario: &Scenario) -> Outcome {
    let config = Certify::from_scenario(scenario).unwrap_or_else(|e| panic!("{e}"));
    backstep_studio::certify_scenario(scenario, &config, &Silent, None).expect("certifies")
}

/// u_c at `count` random points of the operating box, by the batch evaluator (every point
/// checked by the runtime's rules), with the barrier law's points kept to the margin.
fn commands_at_random_points(scenario: &Scenario, config: &Certify, count: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let region = &config.region;
    let mut points = Vec::with_capacity(count);
    while points.len() < count {
        let p: Vec<f64> = region
            .sides()
            .iter()
            .map(|&e| uniform(&mut rng, e))
            .collect();
        let (y, t) = (p[0], p[scenario.order() + 1]);
        if let Some(b) = scenario.bounds() {
            let m = config.output_margin;
            if !(b.lower.value(t) + m <= y && y <= b.upper.value(t) - m) {
                continue;
            }
        }
        points.push(p);
    }
    let values = common::points::evaluate_at(scenario, &points);
    (0..count)
        .map(|p| values.get(p, "u_c", 0).expect("u_c"))
        .collect()
}

fn assert_sound(scenario: &Scenario, outcome: &Outcome, count: usize) -> f64 {
    let certificate = &outcome.certificate;
    assert_eq!(
        certificate.status,
        Status::Certified,
        "{:?}",
        certificate.boxes
    );
    let [lo, hi] = certificate.uc_bound.expect("a bound");
    let config = Certify::from_scenario(scenario).expect("the table");
    let commands = commands_at_random_points(scenario, &config, count);
    for (i, &u_c) in commands.iter().enumerate() {
        assert!(
            lo <= u_c && u_c <= hi,
            "point {i}: u_c = {u_c} outside [{lo}, {hi}]"
        );
    }
    commands.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

// One test per law, so that the harness runs the two side by side: together they are the
// longest part of the CLI's suite.
#[test]
fn every_spec_certifies_its_tracking_law_near_the_origin_with_random_points_inside_the_bound() {
    every_spec_certifies_around_the_origin(false);
}

#[test]
fn every_spec_certifies_its_barrier_law_near_the_origin_with_random_points_inside_the_bound() {
    every_spec_certifies_around_the_origin(true);
}

/// Each spec's law (the barrier law if `bounds`) certifies over a small box around the
/// origin, and random points of it keep u_c inside the bound and V on its boundary above
/// the level.
fn every_spec_certifies_around_the_origin(bounds: bool) {
    // An adaptive spec's known laws are its base spec's exactly (`specs/*_adaptive.toml` are
    // their base specs with parameters listed as unknown), and certify does not prove the
    // adaptive laws yet (issue 32), so they add nothing here but time.
    let mut specs: Vec<PathBuf> = std::fs::read_dir(root().join("specs"))
        .expect("specs")
        .map(|e| e.expect("entry").path())
        // The files only: `specs/block/` holds the plants of several inputs, which
        // `certify` does not take yet (`cli/tests/block.rs` holds it to saying so).
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| {
            !p.file_stem()
                .is_some_and(|s| s.to_string_lossy().ends_with("_adaptive"))
        })
        .collect();
    specs.sort();
    for spec in specs {
        let relative = format!(
            "specs/{}",
            spec.file_name().and_then(|n| n.to_str()).expect("name")
        );
        let text = std::fs::read_to_string(&spec).expect("spec");
        let design = backstep_design::design_from_toml(&text, &relative).expect("designs");
        let n = design.model().order();
        let x = vec!["[-0.02, 0.02]"; n].join(", ");
        let s = scenario(
            &relative,
            n,
            bounds,
            &format!(
                "x = [{x}]\nu = [-0.05, 0.05]\nt = [0.0, 1.0]\nmax_boxes = 2000\ninvariant_boxes = 300"
            ),
        );
        let outcome = run(&s);
        let largest = assert_sound(&s, &outcome, 100_000);
        if bounds {
            // The barrier bound within 3 times the command seen (docs/certify.md's target).
            let [lo, hi] = outcome.certificate.uc_bound.expect("a bound");
            let [a, b] = outcome.certificate.uc_seen.expect("the command seen");
            let seen = a.abs().max(b.abs()).max(largest);
            let ratio = lo.abs().max(hi.abs()) / seen;
            // Measured at this budget: 1.02 to 2.7 for every spec up to chain11; chain12's
            // 14-dimensional box 3.97 (3.62 at twice the budget). Where it stays loose the
            // certificate names the box that attains the bound, and the command seen there.
            let attained =
                (outcome.certificate.uc_bound_attained.as_ref()).expect("the bound's boxes named");
            assert_eq!([attained.lower.bound, attained.upper.bound], [lo, hi]);
            assert!(
                ratio <= 3.0 || (n >= 12 && attained.upper.seen.is_some()),
                "{relative}: the barrier bound is {ratio:.2} times the command seen"
            );
        }
        let config = Certify::from_scenario(&s).expect("the table");
        let (level, _) = assert_level_sound(&s, &config, &outcome, 100_000);
        // The reference lies outside these boxes for t in [0, 1], so V is bounded away
        // from 0 on their boundaries: a level of 0 would be sound and say nothing.
        assert!(level > 0.0, "{relative}: level {level}");
    }
}

#[test]
fn the_paper_plants_box_certifies_and_1e5_points_stay_inside_a_tight_bound() {
    // The tracking law over a box around C1-C3, u in Theorem 1's interval for xi = 1000. (The
    // barrier law certifies only over small boxes so far: the every-spec test above.)
    let (file, certify) = (
        "scenarios/paper_tracking.toml",
        "x = [[-0.5, 1.5], [-1.0, 1.0]]",
    );
    {
        let mut text = std::fs::read_to_string(root().join(file)).expect("scenario");
        text.push_str(&format!("\n[certify]\n{certify}\n"));
        let s = Scenario::from_toml(&text, &root().join(file)).expect("validates");
        let outcome = run(&s);
        let largest = assert_sound(&s, &outcome, 100_000);
        let config = Certify::from_scenario(&s).expect("the table");
        let searched = largest.max(largest_on_a_grid(&s, &config));
        let [lo, hi] = outcome.certificate.uc_bound.expect("a bound");
        let factor = lo.abs().max(hi.abs()) / searched;
        // The README states the factor; the bound is never below what the points reach.
        assert!(
            (1.0..1.1).contains(&factor),
            "{file}: the bound is {factor:.3} times the largest |u_c| found"
        );
    }
}

/// The largest |u_c| on a grid of the box with u at the ends of its range, where the command
/// peaks (it grows as 1/h(u)): a search independent of the certification's.
fn largest_on_a_grid(scenario: &Scenario, config: &Certify) -> f64 {
    let n = scenario.order();
    assert_eq!(n, 2, "a grid for the paper plant");
    let steps = 41;
    let at = |e: Enclosure, i: usize| e.lo + (e.hi - e.lo) * i as f64 / (steps - 1) as f64;
    let mut largest = 0.0f64;
    let (x_box, u_box, t_box) = (
        config.region.states(),
        config.region.input(0),
        config.region.time(),
    );
    for &u in &[u_box.lo, u_box.hi] {
        for it in 0..11 {
            let t = t_box.lo + (t_box.hi - t_box.lo) * it as f64 / 10.0;
            let mut x = Vec::new();
            for i in 0..steps {
                for j in 0..steps {
                    let p = [at(x_box[0], i), at(x_box[1], j)];
                    if let Some(b) = scenario.bounds() {
                        let m = config.output_margin;
                        if !(b.lower.value(t) + m <= p[0] && p[0] <= b.upper.value(t) - m) {
                            continue;
                        }
                    }
                    x.extend(p);
                }
            }
            let points = x.len() / 2;
            let jet = |signal: &dyn Reference| -> Vec<f64> {
                (0..n + 2).map(|k| signal.derivative(t, k)).collect()
            };
            let y_d = jet(scenario.reference());
            let (lo, hi, delta) = match scenario.bounds() {
                Some(b) => (jet(&b.lower), jet(&b.upper), vec![b.delta]),
                None => (vec![], vec![], vec![]),
            };
            fn shared(v: &[f64]) -> Input<'_> {
                if v.is_empty() {
                    Input::none()
                } else {
                    Input::shared(v)
                }
            }
            let a = scenario.actuator();
            let batch = Batch {
                points,
                x: Input::per_point(&x),
                u: Input::shared(std::slice::from_ref(&u)),
                y_d: Input::shared(&y_d),
                lo: shared(&lo),
                hi: shared(&hi),
                k: Input::shared(scenario.gains()),
                p1: Input::shared(std::slice::from_ref(&a.p1)),
                p2: Input::shared(std::slice::from_ref(&a.p2)),
                u_min: Input::shared(std::slice::from_ref(&a.u_min)),
                u_max: Input::shared(std::slice::from_ref(&a.u_max)),
                delta: shared(&delta),
                theta_hat: Input::none(),
                adaptation: Input::none(),
            };
            let law = scenario.law();
            let values = scenario
                .tapes()
                .evaluate_batch(law, &batch, scenario.params())
                .expect("a certified box");
            for p in 0..points {
                largest = largest.max(values.get(p, "u_c", 0).expect("u_c").abs());
            }
        }
    }
    largest
}

/// A plant whose input gain is `gain`, as a spec file in `dir`.
fn gain_spec(dir: &Path, gain: &str) -> String {
    plant_spec(dir, "0.0", gain)
}

/// A plant x1' = x2, x2' = drift + gain u, as a spec file in `dir`.
fn plant_spec(dir: &Path, drift: &str, gain: &str) -> String {
    let text = format!(
        "name = \"Gain\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\n[dynamics]\nx1 = \"x2\"\nx2 = \"{drift} + ({gain}) * u\"\n"
    );
    let name: u64 = text
        .bytes()
        .fold(17, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
    let path = dir.join(format!("plant-{name:x}.toml"));
    std::fs::write(&path, text).expect("write");
    path.display().to_string()
}

fn gain_scenario(spec: &str, x1: &str) -> Scenario {
    let text = format!(
        "spec = \"{spec}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.5, 0.0]]\nu0 = 0.0\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n[reference]\nkind = \"constant\"\nvalue = 0.5\n\n[run]\nt_end = 5.0\nsemantics = \"continuous\"\n\n[certify]\nx = [{x1}, [-0.5, 0.5]]\nu = [-0.2, 0.2]\n"
    );
    Scenario::from_toml(&text, &root().join("scenarios/gain.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_gain_that_vanishes_is_refuted_with_points_around_its_zero() {
    let dir = tempfile::tempdir().expect("a directory");
    let spec = gain_spec(dir.path(), "x1 - 0.3");
    let refuted = run(&gain_scenario(&spec, "[-1.0, 1.0]"));
    assert_eq!(refuted.certificate.status, Status::Refuted);
    let c = refuted
        .certificate
        .counterexample
        .as_ref()
        .expect("a counterexample");
    assert_eq!(c.signal, "g_2");
    assert_eq!(c.points.len(), 2);
    let (a, b) = (&c.points[0], &c.points[1]);
    let (ga, gb) = (a.value.expect("g"), b.value.expect("g"));
    assert!(ga * gb < 0.0, "g_2 = {ga} and {gb} have one sign");
    for p in [a, b] {
        assert!(
            (p.x[0] - 0.3).abs() < 1e-6,
            "x1 = {} is not around 0.3",
            p.x[0]
        );
    }
    let certified = run(&gain_scenario(&spec, "[0.5, 1.0]"));
    assert_eq!(certified.certificate.status, Status::Certified);
    assert_sound(&gain_scenario(&spec, "[0.5, 1.0]"), &certified, 10_000);
}

#[test]
fn a_plant_whose_code_fails_on_part_of_the_box_is_refuted_at_once() {
    // Domains, an overflow, in f_2 and in g_2, each failing on a part of the box of positive
    // volume: the first box is refuted with a point where the law fails, checked by the
    // batch evaluator, which refuses it too.
    let dir = tempfile::tempdir().expect("a directory");
    let cases = [
        ("x1.sqrt()", "1.0", "[-0.1, 1.0]"),
        ("x1.ln()", "1.0", "[-0.5, 1.0]"),
        ("x1.powf(1.5)", "1.0", "[-0.2, 1.0]"),
        ("(1000.0 * x1).exp()", "1.0", "[0.0, 1.0]"),
        ("0.0", "x1.sqrt() + 1.0", "[-0.1, 1.0]"),
        ("0.0", "(800.0 * x1).exp()", "[0.0, 1.0]"),
        ("x1 / (x1 - 2.0).sqrt()", "1.0", "[0.0, 3.0]"),
    ];
    for (drift, gain, x1) in cases {
        let spec = plant_spec(dir.path(), drift, gain);
        let s = gain_scenario(&spec, x1);
        let outcome = run(&s);
        let case = format!("f_2 = {drift}, g_2 = {gain} on x1 in {x1}");
        assert_eq!(outcome.certificate.status, Status::Refuted, "{case}");
        let b = outcome.certificate.boxes;
        assert!(b.certified + b.refuted + b.undecided <= 16, "{case}: {b:?}");
        let c = outcome
            .certificate
            .counterexample
            .as_ref()
            .expect("a witness");
        let p = &c.points[0];
        let mut point = p.x.clone();
        point.extend([p.u, p.t]);
        let refused = common::points::try_evaluate_at(&s, &[point]);
        assert!(
            refused.is_err(),
            "{case}: the law is fine at the witness {p:?}"
        );
    }
    // A pole (1/(x1 - 0.3) in f_2 or in g_2) makes the law undefined on a set of no volume,
    // which no centre or corner of a box hits: the boxes around it stay undecided, and the
    // climb of |u_c| (or |g_2|) along their sides reaches the float x1 = 0.3, where
    // x1 - 0.3 is exactly 0: refuted there, with that witness, which the batch evaluator
    // refuses too.
    for (drift, gain) in [("1.0 / (x1 - 0.3)", "1.0"), ("0.0", "1.0 / (x1 - 0.3)")] {
        let spec = plant_spec(dir.path(), drift, gain);
        let mut s = gain_scenario(&spec, "[-1.0, 1.0]");
        s = Scenario::from_toml(
            &s.text()
                .replace("u = [-0.2, 0.2]", "u = [-0.2, 0.2]\nmax_boxes = 20000"),
            s.path(),
        )
        .expect("validates");
        let outcome = run(&s);
        let case = format!("{drift}, {gain}");
        assert_eq!(outcome.certificate.status, Status::Refuted, "{case}");
        let c = outcome
            .certificate
            .counterexample
            .as_ref()
            .expect("a witness");
        let p = &c.points[0];
        assert_eq!(
            p.x[0], 0.3,
            "{case}: the witness is the pole's float: {p:?}"
        );
        let mut point = p.x.clone();
        point.extend([p.u, p.t]);
        assert!(
            common::points::try_evaluate_at(&s, &[point]).is_err(),
            "{case}"
        );
        assert!(outcome.certificate.undecided_volume < 1e-6, "{case}");
        // The boxes left undecided around it are said: their hull holds the pole.
        if let Some(undecided) = &outcome.certificate.undecided {
            let [lo, hi] = undecided.hull.x[0];
            assert!(lo <= 0.3 && 0.3 <= hi, "{case}: hull {lo}..{hi}");
            assert!(undecided.volume < 1e-6, "{case}");
        }
    }
}

#[test]
fn undecided_boxes_say_where_they_are_and_what_u_c_reaches() {
    // tan(x1) in f_2 near pi/2: no float makes tan infinite, so no point refutes the law, and
    // the work limit ends the search with boxes undecided near x1 = pi/2: the certificate
    // names their hull, their volume and the largest |u_c| seen in them.
    let dir = tempfile::tempdir().expect("a directory");
    let spec = plant_spec(dir.path(), "x1.tan()", "1.0");
    let mut s = gain_scenario(&spec, "[1.0, 1.6]");
    s = Scenario::from_toml(
        &s.text()
            .replace("u = [-0.2, 0.2]", "u = [-0.2, 0.2]\nmax_boxes = 3000"),
        s.path(),
    )
    .expect("validates");
    let outcome = run(&s);
    let certificate = &outcome.certificate;
    assert_eq!(certificate.status, Status::Undecided, "{certificate:?}");
    let undecided = certificate
        .undecided
        .as_ref()
        .expect("the undecided boxes said");
    let [lo, hi] = undecided.hull.x[0];
    let pole = std::f64::consts::FRAC_PI_2;
    assert!(lo <= pole && pole <= hi, "the hull {lo}..{hi} holds pi/2");
    assert!(
        lo >= 1.0 && hi <= 1.6,
        "the hull is inside the box: {lo}..{hi}"
    );
    assert_eq!(undecided.volume, certificate.undecided_volume);
    assert!(undecided.volume > 0.0 && undecided.volume < 1.0);
    let seen = undecided
        .uc_abs_max_seen
        .expect("u_c finite somewhere in them");
    assert!(seen > 1e3, "|u_c| near the pole is large: {seen}");
    // The table says it in one line.
    let table = backstep_studio::certificate_table(&s, certificate);
    assert!(table.contains("undecided boxes: within x1 in ["), "{table}");
    assert!(
        table.contains("the largest |u_c| seen in them is"),
        "{table}"
    );
}

#[test]
fn a_cosine_gain_certifies_on_its_positive_range_only() {
    let dir = tempfile::tempdir().expect("a directory");
    let spec = gain_spec(dir.path(), "x1.cos()");
    let inside = run(&gain_scenario(&spec, "[-1.0, 1.0]"));
    assert_eq!(inside.certificate.status, Status::Certified);
    assert_sound(&gain_scenario(&spec, "[-1.0, 1.0]"), &inside, 10_000);
    let outside = run(&gain_scenario(&spec, "[-2.0, 2.0]"));
    assert_eq!(outside.certificate.status, Status::Refuted);
    let c = outside
        .certificate
        .counterexample
        .as_ref()
        .expect("a counterexample");
    assert_eq!(c.signal, "g_2");
    assert!(
        c.points
            .iter()
            .all(|p| (p.x[0].abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-6)
    );
}

#[test]
fn a_bad_table_is_refused_with_its_key_and_line() {
    let base =
        std::fs::read_to_string(root().join("scenarios/paper_tracking.toml")).expect("scenario");
    for (table, key) in [
        ("x = [[1.0, -1.0], [-1.0, 1.0]]", "certify.x[0]"),
        ("x = [[-1.0, 1.0]]", "certify.x"),
        ("x = [[-1.0, nan], [-1.0, 1.0]]", "certify.x[0]"),
        ("x = [[-1.0, 1.0], [-1.0]]", "certify.x[1]"),
        (
            "x = [[-1.0, 1.0], [-1.0, 1.0]]\nmax_boxes = 0",
            "certify.max_boxes",
        ),
        (
            "x = [[-1.0, 1.0], [-1.0, 1.0]]\noutput_margin = 0.1",
            "certify.output_margin",
        ),
        (
            "x = [[-1.0, 1.0], [-1.0, 1.0]]\nt = [2.0, 1.0]",
            "certify.t",
        ),
        ("x = [[-1.0, 1.0], [-1.0, 1.0]]\nsize = 3", "size"),
    ] {
        let text = format!("{base}\n[certify]\n{table}\n");
        let s = Scenario::from_toml(&text, &root().join("scenarios/paper_tracking.toml"))
            .expect("the scenario validates");
        let error = Certify::from_scenario(&s).expect_err(table).to_string();
        assert!(
            error.contains(key) && error.contains("line"),
            "{table}: {error}"
        );
    }
    // A barrier box whose output lies outside the bounds.
    let bounded = std::fs::read_to_string(root().join("scenarios/paper_constant_bounds.toml"))
        .expect("scenario");
    let text = format!("{bounded}\n[certify]\nx = [[5.0, 6.0], [-1.0, 1.0]]\n");
    let s = Scenario::from_toml(&text, &root().join("scenarios/paper_constant_bounds.toml"))
        .expect("validates");
    let error = Certify::from_scenario(&s).expect_err("outside").to_string();
    assert!(
        error.contains("certify.x") && error.contains("outside the bounds"),
        "{error}"
    );
    // Continuous semantics has no Theorem 1 interval to default u to.
    let continuous = base.replace("semantics = \"sampled\"", "semantics = \"continuous\"");
    let text = format!("{continuous}\n[certify]\nx = [[-1.0, 1.0], [-1.0, 1.0]]\n");
    let s = Scenario::from_toml(&text, &root().join("scenarios/paper_tracking.toml"))
        .expect("validates");
    assert!(
        Certify::from_scenario(&s)
            .expect_err("no u")
            .to_string()
            .contains("certify.u")
    );
}

#[test]
fn the_command_writes_the_certificate_and_the_figure() {
    let dir = tempfile::tempdir().expect("a directory");
    let mut text =
        std::fs::read_to_string(root().join("scenarios/paper_tracking.toml")).expect("scenario");
    text = text.replace(
        "spec = \"../specs/paper.toml\"",
        &format!("spec = \"{}\"", root().join("specs/paper.toml").display()),
    );
    text.push_str("\n[certify]\nx = [[-0.5, 1.5], [-1.0, 1.0]]\nmax_boxes = 2000\n");
    let path = dir.path().join("box.toml");
    std::fs::write(&path, text).expect("write");
    let out = dir.path().join("out");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_backstep"))
        .args([
            "certify",
            path.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
            "--plane",
            "x1,u",
        ])
        .output()
        .expect("runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("certified") && stdout.contains("u_c in"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("certificate.json")).expect("json"))
            .expect("parses");
    for key in [
        "scenario",
        "law",
        "status",
        "box",
        "uc_bound",
        "xi",
        "clamp_free",
        "boxes",
        "undecided_volume",
        "counterexample",
        "invariant",
    ] {
        assert!(json.get(key).is_some(), "certificate.json lacks {key}");
    }
    assert_eq!(json["status"], "certified");
    let invariant = &json["invariant"];
    for key in [
        "status",
        "level",
        "lyapunov",
        "semantics",
        "t",
        "boundary_min_seen",
        "runs",
    ] {
        assert!(invariant.get(key).is_some(), "the invariant lacks {key}");
    }
    assert_eq!(invariant["lyapunov"], "V");
    assert_eq!(invariant["semantics"], "sampled");
    let runs = invariant["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3);
    for (run, name) in runs.iter().zip(["C1", "C2", "C3"]) {
        assert_eq!(run["name"], name);
        for key in ["x0", "u0", "v0", "inside"] {
            assert!(run.get(key).is_some(), "a run lacks {key}");
        }
    }
    assert!(
        stdout.contains("invariant set: starts in the box with V <")
            && stdout.contains("a claim of the continuous loop"),
        "{stdout}"
    );
    let figure = std::fs::read_to_string(out.join("invariant.svg")).expect("invariant.svg");
    assert!(
        figure.contains("<svg") && figure.contains("C1") && figure.contains("the certified box")
    );
    let svg = std::fs::read_to_string(out.join("boxes.svg")).expect("svg");
    let labels: Vec<&str> = svg.lines().map(str::trim).collect();
    assert!(
        svg.contains("<svg")
            && labels.contains(&"certified")
            && labels.contains(&"u")
            && labels.contains(&"x1")
    );
    // A bad --plane writes nothing.
    let refused = std::process::Command::new(env!("CARGO_BIN_EXE_backstep"))
        .args([
            "certify",
            path.to_str().expect("utf-8"),
            "--out",
            dir.path().join("no").to_str().expect("utf-8"),
            "--plane",
            "x1,x9",
        ])
        .output()
        .expect("runs");
    assert!(
        !refused.status.success() && String::from_utf8_lossy(&refused.stderr).contains("--plane")
    );
    assert!(!dir.path().join("no").exists());
}

/// `backstep certify` on a scenario whose spec asks for f32: certified in f64 intervals, with
/// the f32 code's rounding bound in the certificate and the table; an f64 spec's certificate
/// has `"f32": null`; `simulate` still refuses the f32 scenario.
#[test]
fn the_command_bounds_an_f32_laws_rounding() {
    let dir = tempfile::tempdir().expect("a directory");
    let spec = std::fs::read_to_string(root().join("specs/paper.toml")).expect("spec");
    std::fs::write(
        dir.path().join("paper32.toml"),
        format!("float = \"f32\"\n{spec}"),
    )
    .expect("write");
    let text =
        std::fs::read_to_string(root().join("scenarios/paper_tracking.toml")).expect("scenario");
    let certify = "\n[certify]\nx = [[-0.5, 1.5], [-1.0, 1.0]]\nmax_boxes = 4000\n";
    let f32_text = text.replace("../specs/paper.toml", "paper32.toml") + certify;
    let f64_text = text.replace(
        "../specs/paper.toml",
        root().join("specs/paper.toml").to_str().expect("utf-8"),
    ) + certify;
    let run = |name: &str, text: &str, command: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).expect("write");
        let out = dir.path().join(format!("{name}-out"));
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_backstep"))
            .args([command, path.to_str().expect("utf-8"), "--out"])
            .arg(&out)
            .output()
            .expect("runs");
        (output, out)
    };
    let (output, out) = run("box32.toml", &f32_text, "certify");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("f32 law: |u_c(f32) - u_c| <="), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("certificate.json")).expect("json"))
            .expect("parses");
    assert_eq!(json["status"], "certified");
    let f32 = &json["f32"];
    assert_eq!(f32["unit_roundoff"], f64::from(f32::EPSILON) / 2.0);
    assert_eq!(f32["in_range"], true);
    let bound = f32["uc_error_bound"].as_f64().expect("a finite bound");
    // u_c reaches 4,500 on this box, where h(u) is 2e-5: the bound is far above 2^-24 of it
    // (b^2 - u^2 loses bits), but far below the command itself.
    assert!(bound > 4500.0 * 6e-8 && bound < 100.0, "{bound}");
    let (output, out) = run("box64.toml", &f64_text, "certify");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("certificate.json")).expect("json"))
            .expect("parses");
    assert!(json["f32"].is_null());
    let (output, out) = run("sim32.toml", &f32_text, "simulate");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("backstep certify` takes it"));
    assert!(!out.exists());
}

#[test]
fn a_sweep_with_the_certified_constraint_refuses_the_designs_that_do_not_certify() {
    let dir = tempfile::tempdir().expect("a directory");
    let spec = dir.path().join("shifted.toml");
    std::fs::write(
        &spec,
        "name = \"Shifted\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\n[params]\na = 0.3\n\n[dynamics]\nx1 = \"x2\"\nx2 = \"(x1 - a) * u\"\n",
    )
    .expect("write");
    let text = format!(
        "spec = \"{}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.8, 0.0]]\nu0 = 0.0\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n[reference]\nkind = \"constant\"\nvalue = 0.8\n\n[run]\nt_end = 0.5\nsemantics = \"continuous\"\n\n[certify]\nx = [[0.5, 1.0], [-0.5, 0.5]]\nu = [-0.2, 0.2]\n\n[explore]\nsampling = \"grid\"\nobjective = \"iae\"\n\n[explore.vary]\n\"params.a\" = {{ values = [0.3, 0.7] }}\n\n[explore.constraints]\ncertified = true\n",
        spec.display()
    );
    let s = Scenario::from_toml(&text, &dir.path().join("sweep.toml")).expect("validates");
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
    assert!(
        rows[0]
            .reason
            .as_deref()
            .is_none_or(|r| !r.contains("certified")),
        "{:?}",
        rows[0].reason
    );
    assert!(!rows[1].feasible);
    assert!(
        rows[1]
            .reason
            .as_deref()
            .is_some_and(|r| r.contains("not certified")),
        "{:?}",
        rows[1].reason
    );
    // Without a [certify] table the constraint is refused with its key.
    let bare = text.replace(
        "[certify]\nx = [[0.5, 1.0], [-0.5, 0.5]]\nu = [-0.2, 0.2]\n",
        "",
    );
    let s = Scenario::from_toml(&bare, &dir.path().join("sweep.toml")).expect("validates");
    let error = backstep_studio::Explore::from_scenario(&s)
        .expect_err("no box")
        .to_string();
    assert!(error.contains("explore.constraints.certified"), "{error}");
}

/// The pendulum of issue 45 (om' = -9.81 sin th - 0.4 om + (2 + cos th) tau, the barrier law
/// with bounds [-0.5, 0.9] and a margin of 0.05, a sinusoidal reference over 10 s), a plant
/// no other test has: the certificate names the boxes that attain `uc_bound`'s ends and the
/// command seen there, and the table says it where the bound is loose. Each named box is
/// inside the region, its enclosure's end is the bound's, the command seen there is inside
/// the bound, and random points of the box keep u_c inside the bound (the bound is sound
/// there, by an evaluator apart from the certification's).
#[test]
fn a_loose_command_bound_names_the_box_that_attains_it() {
    let dir = tempfile::tempdir().expect("a directory");
    let spec = dir.path().join("pendulum.toml");
    std::fs::write(
        &spec,
        "name = \"Pendulum\"\nstates = [\"th\", \"om\"]\ninput = \"tau\"\n\n[dynamics]\nth = \"om\"\nom = \"-9.81 * th.sin() - 0.4 * om + (2.0 + th.cos()) * tau\"\n",
    )
    .expect("the spec");
    let text = format!(
        "spec = \"{}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.1, 0.0]]\nu0 = 0.0\n\n[actuator]\nu_min = -3.0\nu_max = 4.0\np1 = 50.0\np2 = 0.1\n\n[reference]\nkind = \"sinusoid\"\noffset = 0.2\namplitude = 0.3\nfrequency = 0.5\nphase = 0.0\n\n[bounds]\ndelta = 1.0\nlower = {{ kind = \"constant\", value = -0.5 }}\nupper = {{ kind = \"constant\", value = 0.9 }}\n\n[run]\nt_end = 10.0\nsemantics = \"continuous\"\n\n[certify]\nx = [[-0.4, 0.8], [-1.0, 1.0]]\nu = [-2.5, 3.5]\noutput_margin = 0.05\ninvariant_boxes = 1000\n",
        spec.display()
    );
    let scenario = Scenario::from_toml(&text, &dir.path().join("pendulum_scenario.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let outcome = run(&scenario);
    let certificate = &outcome.certificate;
    assert_eq!(certificate.status, Status::Certified, "{certificate:?}");
    let [lo, hi] = certificate.uc_bound.expect("a bound");
    let [seen_lo, seen_hi] = certificate.uc_seen.expect("the command seen");
    let attained = certificate
        .uc_bound_attained
        .as_ref()
        .expect("where the bound is attained");
    assert_eq!(attained.lower.bound, lo);
    assert_eq!(attained.upper.bound, hi);
    let config = Certify::from_scenario(&scenario).expect("the table");
    let whole = config.region.sides();
    let mut rng = ChaCha8Rng::seed_from_u64(45);
    for at in [&attained.lower, &attained.upper] {
        let sides: Vec<[f64; 2]> = (at.region.x.iter().copied())
            .chain([at.region.u, at.region.t])
            .collect();
        for (side, whole) in sides.iter().zip(whole) {
            assert!(
                whole.lo <= side[0] && side[1] <= whole.hi,
                "{side:?} inside {whole:?}"
            );
        }
        let [a, b] = at.seen.expect("the command seen in the box");
        assert!(lo <= a && b <= hi, "seen [{a}, {b}] inside [{lo}, {hi}]");
        assert!(seen_lo <= a && b <= seen_hi, "and inside uc_seen");
        // Points of the box inside the margin: u_c inside the certified bound.
        let mut points = Vec::new();
        while points.len() < 2_000 {
            let p: Vec<f64> = (sides.iter())
                .map(|&[lo, hi]| uniform(&mut rng, Enclosure { lo, hi }))
                .collect();
            if (-0.45..=0.85).contains(&p[0]) {
                points.push(p);
            }
        }
        let values = common::points::evaluate_at(&scenario, &points);
        for p in 0..points.len() {
            let u_c = values.get(p, "u_c", 0).expect("u_c");
            assert!(lo <= u_c && u_c <= hi, "u_c = {u_c} outside [{lo}, {hi}]");
        }
    }
    // The split rule keeps this bound within 3 times the command seen, so the table says
    // nothing more; a certificate whose command seen were a tenth says where it is attained.
    let table = backstep_studio::certificate_table(&scenario, certificate);
    assert!(!table.contains("u_c's bound is"), "{table}");
    let mut loose = certificate.clone();
    loose.uc_seen = Some([seen_lo / 10.0, seen_hi / 10.0]);
    let table = backstep_studio::certificate_table(&scenario, &loose);
    let end = if hi.abs() >= lo.abs() { hi } else { lo };
    assert!(table.contains("u_c's bound is"), "{table}");
    assert!(
        table.contains(&format!("end {end:.4e} is reached in th in [")),
        "{table}"
    );
    assert!(table.contains("u_c seen there in ["), "{table}");
}

/// A barrier scenario of `dynamics` (x1' and x2' of states x1, x2 and input u) with constant
/// bounds [lo, hi], a margin, a sinusoid over `t_end`, and the box's sides.
fn barrier_scenario(dir: &Path, dynamics: [&str; 2], bounds: [f64; 2], certify: &str) -> Scenario {
    let [f1, f2] = dynamics;
    let spec = dir.join(format!("plant-{}.toml", f1.len() * 31 + f2.len()));
    std::fs::write(
        &spec,
        format!("name = \"Fresh\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\n[dynamics]\nx1 = \"{f1}\"\nx2 = \"{f2}\"\n"),
    )
    .expect("the spec");
    let [lo, hi] = bounds;
    let text = format!(
        "spec = \"{}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.1, 0.0]]\nu0 = 0.0\n\n[actuator]\nu_min = -3.0\nu_max = 3.0\np1 = 50.0\np2 = 0.1\n\n[reference]\nkind = \"sinusoid\"\noffset = 0.2\namplitude = 0.25\nfrequency = 0.4\nphase = 0.0\n\n[bounds]\ndelta = 1.0\nlower = {{ kind = \"constant\", value = {lo} }}\nupper = {{ kind = \"constant\", value = {hi} }}\n\n[run]\nt_end = 12.0\nsemantics = \"continuous\"\n\n[certify]\n{certify}\ninvariant_boxes = 1000\n",
        spec.display()
    );
    Scenario::from_toml(&text, &dir.join("fresh.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The barrier law's command bound within 3 times the largest |u_c| seen, on plants no
/// other test has (a state-dependent g_i each, margins of 0.05 or less, a reference over
/// 12 s), and on the pendulum of issue 45; each bound sound at random points of the box.
#[test]
fn barrier_command_bounds_are_within_three_times_the_command_seen_on_fresh_plants() {
    let dir = tempfile::tempdir().expect("a directory");
    let cases = [
        (
            [
                "x2",
                "-x1 * x1 * x1 - 0.5 * x2 + (1.5 + 0.5 * x1.sin()) * u",
            ],
            [-0.4, 0.8],
            "x = [[-0.35, 0.75], [-1.0, 1.0]]\nu = [-2.0, 2.0]\noutput_margin = 0.05",
        ),
        (
            [
                "0.5 * x1.sin() + (1.0 + 0.2 * x1 * x1) * x2",
                "-x2 + (2.0 + x2.cos()) * u",
            ],
            [-0.5, 0.9],
            "x = [[-0.47, 0.87], [-1.0, 1.0]]\nu = [-2.0, 2.0]\noutput_margin = 0.03",
        ),
        (
            ["x2", "0.2 * x1 * x2 - x1 + (1.0 + 0.5 * x1 * x1) * u"],
            [-0.3, 0.7],
            "x = [[-0.26, 0.66], [-0.8, 0.8]]\nu = [-2.5, 2.5]\noutput_margin = 0.04",
        ),
        (
            ["x2", "-9.81 * x1.sin() - 0.4 * x2 + (2.0 + x1.cos()) * u"],
            [-0.5, 0.9],
            "x = [[-0.4, 0.8], [-1.0, 1.0]]\nu = [-2.5, 2.5]\noutput_margin = 0.05",
        ),
    ];
    for (dynamics, bounds, certify) in cases {
        let scenario = barrier_scenario(dir.path(), dynamics, bounds, certify);
        let outcome = run(&scenario);
        let largest_at_points = assert_sound(&scenario, &outcome, 20_000);
        let certificate = &outcome.certificate;
        let [lo, hi] = certificate.uc_bound.expect("a bound");
        let [seen_lo, seen_hi] = certificate.uc_seen.expect("the command seen");
        // The command seen: at the tightening's points and at the random ones.
        let seen = seen_lo.abs().max(seen_hi.abs()).max(largest_at_points);
        let bound = lo.abs().max(hi.abs());
        assert!(
            bound <= 3.0 * seen,
            "{dynamics:?}: the bound {bound} is {} times the command seen {seen}",
            bound / seen
        );
    }
}

/// Every shipped scenario with a `[certify]` table certifies, with an invariant level, and
/// its command bound holds every command the scenario's own runs ask for while they are
/// inside the box: the interval proof against the simulation.
#[test]
fn every_shipped_certify_table_certifies_and_bounds_its_runs_commands() {
    let mut shipped: Vec<PathBuf> = std::fs::read_dir(root().join("scenarios"))
        .expect("scenarios")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            std::fs::read_to_string(p).is_ok_and(|text| text.lines().any(|l| l == "[certify]"))
        })
        .collect();
    shipped.sort();
    assert!(
        !shipped.is_empty(),
        "a shipped scenario has a [certify] table"
    );
    for path in shipped {
        let shown = path.display().to_string();
        let scenario = Scenario::load_for(&path, backstep_studio::Purpose::Certify)
            .unwrap_or_else(|e| panic!("{e}"));
        let table = Certify::from_scenario(&scenario).unwrap_or_else(|e| panic!("{e}"));
        let outcome = backstep_studio::certify_scenario(&scenario, &table, &Silent, None)
            .unwrap_or_else(|e| panic!("{shown}: {e}"));
        let certificate = &outcome.certificate;
        assert_eq!(certificate.status, Status::Certified, "{shown}");
        // A level, which may be 0 (the barrier box's is: docs/certify.md).
        assert!(
            certificate
                .invariant
                .level
                .is_some_and(|level| level >= 0.0),
            "{shown}: {:?}",
            certificate.invariant.level
        );
        let [lo, hi] = certificate.uc_bound.expect("a command bound");
        let region = &certificate.region;
        let simulation = backstep_studio::simulate(&scenario, &Silent).expect("it runs");
        let mut inside = 0;
        for record in simulation.runs.iter().flat_map(|r| &r.run.trace.records) {
            let within = |v: f64, [a, b]: [f64; 2]| a <= v && v <= b;
            let in_box = (record.x.iter().zip(&region.x)).all(|(&x, &side)| within(x, side))
                && within(record.u, region.u)
                && within(record.t, region.t);
            if in_box {
                inside += 1;
                assert!(
                    within(record.u_c_requested, [lo, hi]),
                    "{shown}: u_c = {} at t = {} outside the bound [{lo}, {hi}]",
                    record.u_c_requested,
                    record.t
                );
            }
        }
        assert!(
            inside > 1000,
            "{shown}: the runs pass through the box ({inside} records)"
        );
    }
}
