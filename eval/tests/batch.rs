//! The batch evaluator against the CasADi fixtures, point for point, on both the native code
//! and the interpreter; and a batch with bad points refused whole, every bad point named.

use backstep_design::{LawKind, design_from_toml};
use backstep_eval::{
    Batch, BatchError, BatchValues, Evaluation, Input, Point, SignalValues, Tapes,
};
use serde::Deserialize;
use std::path::Path;

/// The tolerance of every fixture test: each signal to 1e-10 relative.
const TOLERANCE: f64 = 1e-10;

#[derive(Deserialize)]
struct Fixture {
    spec: String,
    points: Vec<Entry>,
    constrained_points: Vec<Entry>,
}

#[derive(Deserialize)]
struct Entry {
    point: Point,
    #[serde(alias = "constrained")]
    tracking: SignalValues,
}

/// A batch's flat arrays, each point's row after the last.
#[derive(Default)]
struct Columns {
    x: Vec<f64>,
    u: Vec<f64>,
    y_d: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    k: Vec<f64>,
    p1: Vec<f64>,
    p2: Vec<f64>,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
    delta: Vec<f64>,
    /// An adaptive spec's estimates and gains, one row every point shares.
    theta_hat: Vec<f64>,
    adaptation: Vec<f64>,
}

impl Columns {
    fn of(points: &[&Point], constrained: bool) -> Columns {
        let mut c = Columns::default();
        for p in points {
            c.x.extend(&p.x);
            c.u.push(p.u);
            c.y_d.extend(&p.y_d);
            c.k.extend(&p.k);
            c.p1.push(p.p1);
            c.p2.push(p.p2);
            c.u_min.push(p.u_min);
            c.u_max.push(p.u_max);
            if constrained {
                c.lo.extend(&p.lo);
                c.hi.extend(&p.hi);
                c.delta.push(p.delta.unwrap_or(f64::NAN));
            }
        }
        c
    }

    fn batch(&self) -> Batch<'_> {
        fn input(values: &[f64]) -> Input<'_> {
            if values.is_empty() {
                Input::none()
            } else {
                Input::per_point(values)
            }
        }
        Batch {
            points: self.u.len(),
            x: input(&self.x),
            u: input(&self.u),
            y_d: input(&self.y_d),
            lo: input(&self.lo),
            hi: input(&self.hi),
            k: input(&self.k),
            p1: input(&self.p1),
            p2: input(&self.p2),
            u_min: input(&self.u_min),
            u_max: input(&self.u_max),
            delta: input(&self.delta),
            theta_hat: shared(&self.theta_hat),
            adaptation: shared(&self.adaptation),
        }
    }
}

fn shared(values: &[f64]) -> Input<'_> {
    if values.is_empty() {
        Input::none()
    } else {
        Input::shared(values)
    }
}

fn close(what: &str, got: f64, want: f64) {
    let scale = got.abs().max(want.abs());
    assert!(
        got.is_finite() && (got - want).abs() <= TOLERANCE * scale,
        "{what}: got {got:e}, want {want:e}"
    );
}

fn check_point(what: &str, values: &BatchValues, p: usize, n: usize, want: &SignalValues) {
    let value = |name: &str, i: usize| values.get(p, name, i).expect("a signal of the batch");
    for (name, want) in [
        ("phi", &want.phi),
        ("eta", &want.eta),
        ("eta_dot", &want.eta_dot),
    ] {
        for (i, &w) in want.iter().enumerate().take(n) {
            close(&format!("{what} point {p} {name}[{i}]"), value(name, i), w);
        }
    }
    for (name, want) in [
        ("rho", want.rho),
        ("u_c", want.u_c),
        ("v", want.v),
        ("v_dot", want.v_dot),
    ] {
        close(&format!("{what} point {p} {name}"), value(name, 0), want);
    }
}

fn fixtures() -> Vec<Fixture> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/casadi");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("the fixtures directory")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    assert!(
        paths.len() >= 10,
        "the fixtures are missing from {}",
        dir.display()
    );
    paths
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).expect("read")).expect("json"))
        .collect()
}

#[test]
fn every_fixture_point_of_every_spec_in_one_batch_per_law() {
    for fixture in fixtures() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(&fixture.spec);
        let text = std::fs::read_to_string(&path).expect("the spec");
        let design = design_from_toml(&text, &fixture.spec).expect("designs");
        let n = design.model().order();
        let parameters: Vec<f64> = design
            .model()
            .params()
            .iter()
            .map(|p| {
                p.default
                    .expect("fixture specs give every parameter a value")
            })
            .collect();
        for evaluation in [Evaluation::Native, Evaluation::Interpreted] {
            let tapes = Tapes::with_evaluation(&design, evaluation);
            for (law, entries) in [
                (LawKind::Tracking, &fixture.points),
                (LawKind::Constrained, &fixture.constrained_points),
            ] {
                let points: Vec<&Point> = entries.iter().map(|e| &e.point).collect();
                let mut columns = Columns::of(&points, law == LawKind::Constrained);
                // An adaptive spec's batch is its adaptive law: at Gamma = 0 and the nominal
                // estimates, the known law these points hold (to 1e-12, tests/adaptive.rs).
                let unknowns = design.model().unknown();
                columns.theta_hat = unknowns.iter().map(|&i| parameters[i]).collect();
                columns.adaptation = vec![0.0; unknowns.len()];
                let values = tapes
                    .evaluate_batch(law, &columns.batch(), &parameters)
                    .unwrap_or_else(|e| panic!("{} {law:?}: {e}", fixture.spec));
                let what = format!("{} {law:?} {evaluation:?}", fixture.spec);
                for (p, entry) in entries.iter().enumerate() {
                    check_point(&what, &values, p, n, &entry.tracking);
                }
            }
        }
    }
}

/// The paper's design and its tapes.
fn paper() -> (backstep_design::Design, Tapes) {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/paper.toml"))
            .expect("the spec");
    let design = design_from_toml(&text, "paper.toml").expect("designs");
    let tapes = Tapes::compile(&design);
    (design, tapes)
}

#[test]
fn a_batch_with_bad_points_names_each_and_returns_no_values() {
    let fixture = fixtures()
        .into_iter()
        .find(|f| f.spec.ends_with("paper.toml"))
        .expect("the paper fixture");
    let (design, tapes) = paper();
    let parameters: Vec<f64> = design
        .model()
        .params()
        .iter()
        .map(|p| p.default.unwrap_or(0.0))
        .collect();
    let mut points: Vec<Point> = fixture.points.iter().map(|e| e.point.clone()).collect();
    points[1].u = points[1].u_max + 1.0; // outside (u_min, u_max)
    points[3].x[0] = f64::NAN;
    points[4].k[0] = -1.0;
    let refs: Vec<&Point> = points.iter().collect();
    let columns = Columns::of(&refs, false);
    match tapes.evaluate_batch(LawKind::Tracking, &columns.batch(), &parameters) {
        Err(BatchError::Points { points: bad, total }) => {
            assert_eq!(total, points.len());
            let indices: Vec<usize> = bad.iter().map(|(i, _)| *i).collect();
            assert_eq!(indices, [1, 3, 4]);
            // Each reason is the interpreter's for the same point.
            for (i, error) in &bad {
                let want = points[*i]
                    .check_domain(&design, false)
                    .expect_err("a bad point");
                assert_eq!(error.to_string(), want.to_string());
            }
        }
        other => panic!("expected the bad points, got {other:?}"),
    }
    // A short array is refused before any point runs, naming the array.
    let mut short = Columns::of(&refs, false);
    short.k.pop();
    let error = tapes
        .evaluate_batch(LawKind::Tracking, &short.batch(), &parameters)
        .expect_err("a short k");
    assert!(error.to_string().starts_with("`k` holds"), "{error}");
    // The values' own buffer too, for a caller that gives one (Python's NumPy array): one
    // row short is refused, and nothing is evaluated.
    let good = Columns::of(&refs[..1], false);
    let mut out = vec![f64::NAN; tapes.batch_width() - 1];
    let error = tapes
        .evaluate_batch_into(LawKind::Tracking, &good.batch(), &parameters, &mut out)
        .expect_err("a short buffer");
    assert!(error.to_string().starts_with("`out` holds"), "{error}");
    assert!(out.iter().all(|v| v.is_nan()), "nothing is written");
}

#[test]
fn a_shared_row_is_the_same_row_given_per_point() {
    let (design, tapes) = paper();
    let x = [0.1, -0.2, 0.3, 0.05, -0.25, 0.2];
    let u = [0.1, -0.2, 0.3];
    let k = [2.0, 3.0, 1.5];
    let y_d = [0.2, 0.3, 0.0, -0.3];
    let repeat =
        |row: &[f64]| -> Vec<f64> { row.iter().copied().cycle().take(3 * row.len()).collect() };
    let (k3, y_d3) = (repeat(&k), repeat(&y_d));
    let (p1, p2, lo, hi) = (
        repeat(&[100.0]),
        repeat(&[0.1]),
        repeat(&[-0.5]),
        repeat(&[0.75]),
    );
    let per_point = Batch {
        points: 3,
        x: Input::per_point(&x),
        u: Input::per_point(&u),
        y_d: Input::per_point(&y_d3),
        lo: Input::none(),
        hi: Input::none(),
        k: Input::per_point(&k3),
        p1: Input::per_point(&p1),
        p2: Input::per_point(&p2),
        u_min: Input::per_point(&lo),
        u_max: Input::per_point(&hi),
        delta: Input::none(),
        theta_hat: Input::none(),
        adaptation: Input::none(),
    };
    let shared = Batch {
        y_d: Input::shared(&y_d),
        k: Input::shared(&k),
        p1: Input::shared(&[100.0]),
        p2: Input::shared(&[0.1]),
        u_min: Input::shared(&[-0.5]),
        u_max: Input::shared(&[0.75]),
        ..per_point
    };
    let run = |batch: &Batch<'_>| {
        tapes
            .evaluate_batch(LawKind::Tracking, batch, &[0.1])
            .expect("good points")
    };
    let (a, b) = (run(&per_point), run(&shared));
    assert_eq!(a, b);
    assert_eq!(a.values.len(), 3 * a.width());
    // And each point is the interpreter's.
    for p in 0..3 {
        let point = Point {
            x: x[2 * p..2 * p + 2].to_vec(),
            u: u[p],
            y_d: y_d.to_vec(),
            lo: vec![],
            hi: vec![],
            k: k.to_vec(),
            p1: 100.0,
            p2: 0.1,
            u_min: -0.5,
            u_max: 0.75,
            delta: None,
            theta_hat: None,
            adaptation: None,
        };
        let want =
            backstep_eval::evaluate_signals(&design, LawKind::Tracking, &point).expect("evaluates");
        check_point("shared", &a, p, 2, &want);
    }
}

/// The shared inputs are checked once a batch, and a point still fails with the error it
/// fails with alone: with bad shared gains, a point whose state is not finite is named for
/// its state (checked first), the others for the gains; with a bad shared actuator, every
/// point for the actuator.
#[test]
fn shared_inputs_checked_once_give_each_point_its_own_first_error() {
    let (design, tapes) = paper();
    let x = [0.1, -0.2, f64::NAN, 0.05, -0.25, 0.2];
    let u = [0.1, -0.2, 0.3];
    let y_d = [0.2, 0.3, 0.0, -0.3];
    let point = |p: usize, k: [f64; 3], u_max: f64| Point {
        x: x[2 * p..2 * p + 2].to_vec(),
        u: u[p],
        y_d: y_d.to_vec(),
        lo: vec![],
        hi: vec![],
        k: k.to_vec(),
        p1: 100.0,
        p2: 0.1,
        u_min: -0.5,
        u_max,
        delta: None,
        theta_hat: None,
        adaptation: None,
    };
    for (k, u_max) in [([2.0, -1.0, 1.5], 0.75), ([2.0, 3.0, 1.5], -0.75)] {
        let batch = Batch {
            points: 3,
            x: Input::per_point(&x),
            u: Input::per_point(&u),
            y_d: Input::shared(&y_d),
            lo: Input::none(),
            hi: Input::none(),
            k: Input::shared(&k),
            p1: Input::shared(&[100.0]),
            p2: Input::shared(&[0.1]),
            u_min: Input::shared(&[-0.5]),
            u_max: Input::shared(std::slice::from_ref(&u_max)),
            delta: Input::none(),
            theta_hat: Input::none(),
            adaptation: Input::none(),
        };
        let Err(BatchError::Points { points: bad, .. }) =
            tapes.evaluate_batch(LawKind::Tracking, &batch, &[0.1])
        else {
            panic!("every point is bad");
        };
        assert_eq!(bad.len(), 3);
        for (p, error) in &bad {
            let alone = point(*p, k, u_max)
                .check_domain(&design, false)
                .expect_err("a bad point");
            assert_eq!(error.to_string(), alone.to_string(), "point {p}");
        }
        let messages: Vec<String> = bad.iter().map(|(_, e)| e.to_string()).collect();
        let distinct: std::collections::BTreeSet<_> = messages.iter().collect();
        assert_eq!(
            distinct.len(),
            if u_max > 0.0 { 2 } else { 1 },
            "{messages:?}"
        );
    }
}

#[test]
fn a_batch_cut_across_threads_is_each_point_alone_and_names_bad_points_in_order() {
    let fixture = fixtures()
        .into_iter()
        .find(|f| f.spec.ends_with("sixth_order.toml"))
        .expect("the sixth-order fixture");
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(&fixture.spec);
    let design =
        design_from_toml(&std::fs::read_to_string(path).expect("spec"), "six").expect("designs");
    let tapes = Tapes::compile(&design);
    let parameters: Vec<f64> = design
        .model()
        .params()
        .iter()
        .map(|p| p.default.unwrap_or(0.0))
        .collect();
    let few: Vec<&Point> = fixture.points.iter().map(|e| &e.point).collect();
    let many: Vec<&Point> = few.iter().copied().cycle().take(20_011).collect();
    let alone = tapes
        .evaluate_batch(
            LawKind::Tracking,
            &Columns::of(&few, false).batch(),
            &parameters,
        )
        .expect("good points");
    let together = tapes
        .evaluate_batch(
            LawKind::Tracking,
            &Columns::of(&many, false).batch(),
            &parameters,
        )
        .expect("good points");
    let width = alone.width();
    for p in 0..many.len() {
        let q = p % few.len();
        assert_eq!(
            together.values[p * width..(p + 1) * width],
            alone.values[q * width..(q + 1) * width],
            "point {p}"
        );
    }
    let mut columns = Columns::of(&many, false);
    for p in [5, 15_000, 20_010] {
        columns.u[p] = f64::NAN;
    }
    match tapes.evaluate_batch(LawKind::Tracking, &columns.batch(), &parameters) {
        Err(BatchError::Points { points, total }) => {
            assert_eq!(total, many.len());
            assert_eq!(
                points.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
                [5, 15_000, 20_010]
            );
        }
        other => panic!("expected the bad points, got {other:?}"),
    }
}
