//! The block laws (several inputs, docs/mimo.md) held to their oracles: the exact Lyapunov
//! identity at random points of every shipped block spec, both laws; the single-input law
//! through the block path (a 1 x 1 mass matrix); the domain's singular-matrix message.

use backstep_design::{Design, LawKind, design_from_toml};
use backstep_eval::{
    BlockPoint, PerChannel, Point, block_lyapunov_check, evaluate_block_signals, evaluate_signals,
};

/// A small deterministic generator (xorshift64*), so every run sees the same points.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

fn spec(name: &str) -> String {
    let path = format!("{}/../specs/block/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn design(name: &str) -> Design {
    design_from_toml(&spec(name), name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A shipped spec with `unbounded = [...]` (the outputs the barrier law leaves free) after
/// its `input` line.
fn design_with_unbounded(name: &str, unbounded: &[&str]) -> Design {
    let key = format!("unbounded = {unbounded:?}");
    let text: Vec<String> = spec(name)
        .lines()
        .flat_map(|line| {
            let extra = line.starts_with("input =").then(|| key.clone());
            std::iter::once(line.to_owned()).chain(extra)
        })
        .collect();
    design_from_toml(&text.join("\n"), name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The block fixtures of tests/casadi/block.py: each stem, its spec, and the outputs it
/// leaves unbounded (its `UNBOUNDED_VARIANTS`).
const FIXTURES: [(&str, &str, &[&str]); 6] = [
    ("arm2", "arm2", &[]),
    ("ship3", "ship3", &[]),
    ("coupled2", "coupled2", &[]),
    ("arm2_q2_unbounded", "arm2", &["q2"]),
    ("ship3_y_psi_unbounded", "ship3", &["y", "psi"]),
    ("coupled2_x1_unbounded", "coupled2", &["x1"]),
];

/// A random point of the law's domain: every output inside bounds around its reference.
fn random_point(design: &Design, rng: &mut Rng) -> BlockPoint {
    let shape = design.shape();
    let m = shape.inputs();
    let y_d: Vec<Vec<f64>> = (0..m)
        .map(|_| (0..shape.jet()).map(|_| rng.between(-1.0, 1.0)).collect())
        .collect();
    let mut x: Vec<f64> = (0..shape.states())
        .map(|_| rng.between(-1.5, 1.5))
        .collect();
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for j in 0..m {
        // The output within 0.8 of its reference, inside bounds 1 to 2 away from it.
        x[j] = y_d[j][0] + rng.between(-0.8, 0.8);
        let mut below: Vec<f64> = (0..shape.jet()).map(|_| rng.between(-0.3, 0.3)).collect();
        let mut above: Vec<f64> = (0..shape.jet()).map(|_| rng.between(-0.3, 0.3)).collect();
        below[0] = y_d[j][0] - rng.between(1.0, 2.0);
        above[0] = y_d[j][0] + rng.between(1.0, 2.0);
        // An unbounded output takes none (the draws are made all the same, so that a spec
        // with and without `unbounded` sees the same points).
        let bounded = design.model().is_bounded(j);
        lo.push(bounded.then_some(below));
        hi.push(bounded.then_some(above));
    }
    let each = |rng: &mut Rng, lo: f64, hi: f64| {
        PerChannel::Each((0..m).map(|_| rng.between(lo, hi)).collect())
    };
    BlockPoint {
        x,
        u: (0..m).map(|_| rng.between(-2.0, 2.0)).collect(),
        y_d,
        lo,
        hi,
        k: (0..shape.gain_levels())
            .map(|_| each(rng, 0.5, 4.0))
            .collect(),
        p1: each(rng, 0.5, 3.0),
        p2: each(rng, 0.0, 0.5),
        u_min: each(rng, -8.0, -4.0),
        u_max: each(rng, 4.0, 8.0),
        delta: Some(each(rng, 0.01, 1.0)),
    }
}

#[test]
fn every_shipped_block_spec_meets_the_lyapunov_identity_in_both_laws() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for (name, spec, unbounded) in FIXTURES {
        let design = design_with_unbounded(spec, unbounded);
        for law in LawKind::ALL {
            let constrained = law == LawKind::Constrained;
            let mut checked = 0;
            for _ in 0..200 {
                let point = random_point(&design, &mut rng);
                point
                    .check(&design, constrained)
                    .expect("the point fits the shape");
                if point.check_domain(&design, constrained).is_err() {
                    continue;
                }
                let check = block_lyapunov_check(&design, law, &point)
                    .unwrap_or_else(|e| panic!("{name} {law}: {e}"));
                let error = (check.measured - check.predicted).abs();
                assert!(
                    error <= 1e-10 * check.scale.max(1.0),
                    "{name} {law}: V' measured {} but predicted {} (scale {}) at {point:?}",
                    check.measured,
                    check.predicted,
                    check.scale
                );
                checked += 1;
            }
            assert!(
                checked >= 150,
                "{name} {law}: only {checked} points in the domain"
            );
        }
    }
}

/// The paper's plant with its second equation in mass-matrix form, M = 2: the same plant,
/// designed through the block path with m = 1.
const PAPER_WITH_MASS: &str = r#"
name = "PaperMass"
states = [["x1"], ["x2"]]
input = ["u"]

[params]
a = 0.1

[dynamics]
x1 = "a * x1.powi(2) + x2"
x2 = "2.0 * (0.1 * x1 * x2 - 0.2 * x1 + (1.0 + x1.powi(2)) * u)"

[mass]
level = 2
matrix = [["2.0"]]
"#;

#[test]
fn one_input_through_the_block_path_is_the_single_input_law() {
    let paper = format!("{}/../specs/paper.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&paper).expect("specs/paper.toml");
    let single = design_from_toml(&text, "paper.toml").expect("designs");
    let block = design_from_toml(PAPER_WITH_MASS, "paper_with_mass.toml").expect("designs");
    assert!(
        !block.model().is_single_input(),
        "the mass matrix takes the block path"
    );
    let mut rng = Rng(7);
    for law in LawKind::ALL {
        for _ in 0..100 {
            let point: BlockPoint = random_point(&block, &mut rng);
            let flat = |v: &PerChannel| match v {
                PerChannel::Every(x) => *x,
                PerChannel::Each(xs) => xs[0],
            };
            let scalar = Point {
                x: point.x.clone(),
                u: point.u[0],
                y_d: point.y_d[0].clone(),
                lo: point.lower_jets()[0].clone(),
                hi: point.upper_jets()[0].clone(),
                k: point.k.iter().map(flat).collect(),
                p1: flat(&point.p1),
                p2: flat(&point.p2),
                u_min: flat(&point.u_min),
                u_max: flat(&point.u_max),
                delta: point.delta.as_ref().map(flat),
                theta_hat: None,
                adaptation: None,
            };
            let want = evaluate_signals(&single, law, &scalar).expect("the single-input law");
            let got = evaluate_block_signals(&block, law, &point).expect("the block law");
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()));
            for (a, b) in [
                (want.u_c, got.u_c[0]),
                (want.rho, got.rho[0]),
                (want.v, got.v),
            ]
            .into_iter()
            .chain(
                want.eta_dot
                    .iter()
                    .copied()
                    .zip(got.eta_dot.iter().copied()),
            ) {
                assert!(close(a, b), "{law}: {a} (single-input) against {b} (block)");
            }
        }
    }
}

/// A body whose second rate reaches its angle through cos(theta): G_1 = diag(1, cos theta)
/// is singular at theta = pi/2.
const POLE: &str = r#"
name = "Pole"
states = [["phi", "theta"], ["p", "q"]]
input = ["t1", "t2"]

[dynamics]
phi = "p"
theta = "phi.sin() * 0.1 + theta.cos() * q"
p = "t1"
q = "t2"
"#;

#[test]
fn the_domain_names_the_singular_matrix_and_where() {
    let design = design_from_toml(POLE, "pole.toml").expect("designs");
    let mut point = random_point(&design, &mut Rng(3));
    point.x[1] = std::f64::consts::FRAC_PI_2;
    point.y_d[1][0] = 1.0;
    let error = point.check_domain(&design, false).expect_err("singular");
    let message = error.to_string();
    assert!(
        message.contains("G_1 is singular at theta = 1.5707963267948966"),
        "{message}"
    );
    assert!(message.contains("below 1e-10"), "{message}");
    point.x[1] = 1.0;
    point
        .check_domain(&design, false)
        .expect("regular at theta = 1");
}

/// The CasADi fixtures of the block laws (tests/casadi/block.py, the laws derived from
/// mimo.md in CasADi itself): every signal of both laws of every shipped block spec, held
/// by the interpreter to 1e-10.
#[test]
fn the_interpreter_meets_casadis_block_fixtures_to_1e_10() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/casadi/block");
    for (name, spec, unbounded) in FIXTURES {
        let text = std::fs::read_to_string(dir.join(format!("{name}.json")))
            .unwrap_or_else(|e| panic!("{name}: {e}; run python3 tests/casadi/block.py"));
        let fixture: serde_json::Value = serde_json::from_str(&text).expect("json");
        let listed: Vec<&str> = fixture["unbounded"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_str()).collect())
            .unwrap_or_default();
        assert_eq!(listed, unbounded, "{name}: the fixture's unbounded outputs");
        let design = design_with_unbounded(spec, unbounded);
        for law in LawKind::ALL {
            let points = fixture[format!("{}_points", law.name())]
                .as_array()
                .expect("points");
            assert!(points.len() >= 10, "{name} {law}: {} points", points.len());
            for entry in points {
                let point: BlockPoint =
                    serde_json::from_value(entry["point"].clone()).expect("a block point");
                let constrained = law == LawKind::Constrained;
                point.check(&design, constrained).expect("fits");
                point
                    .check_domain(&design, constrained)
                    .expect("in the domain");
                let got = evaluate_block_signals(&design, law, &point).expect("evaluates");
                let want: backstep_eval::BlockSignalValues =
                    serde_json::from_value(entry[law.name()].clone()).expect("values");
                let pairs = (got.phi.iter().zip(&want.phi))
                    .chain(got.eta.iter().zip(&want.eta))
                    .chain(got.eta_dot.iter().zip(&want.eta_dot))
                    .chain(got.rho.iter().zip(&want.rho))
                    .chain(got.u_c.iter().zip(&want.u_c))
                    .chain([(&got.v, &want.v), (&got.v_dot, &want.v_dot)]);
                for (a, b) in pairs {
                    assert!(
                        (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                        "{name} {law}: {a} against CasADi's {b}"
                    );
                }
                assert_eq!(got.u_c.len(), design.shape().inputs());
            }
        }
    }
}

/// The ship's rotation at psi = pi/2 has cos(psi) = 0 where elimination without pivoting
/// would take its first pivot: the law pivots at run time, so it is finite there and meets
/// the identity, in both laws.
#[test]
fn the_ships_law_is_defined_at_a_heading_of_a_quarter_turn() {
    let design = design("ship3");
    let mut rng = Rng(11);
    for law in LawKind::ALL {
        for psi in [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
        ] {
            let mut point = random_point(&design, &mut rng);
            point.x[2] = psi;
            point.y_d[2][0] = psi + 0.1;
            if let (Some(lo), Some(hi)) = (&mut point.lo[2], &mut point.hi[2]) {
                lo[0] = psi - 1.0;
                hi[0] = psi + 1.2;
            }
            let constrained = law == LawKind::Constrained;
            point
                .check_domain(&design, constrained)
                .expect("R(psi) is a rotation, regular");
            let values = evaluate_block_signals(&design, law, &point).expect("finite");
            assert!(
                values.u_c.iter().all(|u| u.is_finite()),
                "{law} at psi = {psi}"
            );
            let check = block_lyapunov_check(&design, law, &point).expect("evaluates");
            assert!(
                (check.measured - check.predicted).abs() <= 1e-10 * check.scale.max(1.0),
                "{law} at psi = {psi}: {check:?}"
            );
        }
    }
}

/// The barrier's delta is each output's own: a number is every output's, a list gives each
/// its value (and changes only that output's kbar), and a list of another length is refused
/// by name.
#[test]
fn delta_is_per_output() {
    let arm = design("arm2");
    let mut rng = Rng(11);
    let mut point = random_point(&arm, &mut rng);
    point.delta = Some(PerChannel::Every(0.5));
    let every = evaluate_block_signals(&arm, LawKind::Constrained, &point).expect("a number");
    point.delta = Some(PerChannel::Each(vec![0.5, 0.5]));
    let each = evaluate_block_signals(&arm, LawKind::Constrained, &point).expect("a list");
    assert_eq!(every, each, "a number is every output's delta");
    point.delta = Some(PerChannel::Each(vec![0.5, 1.5]));
    let other = evaluate_block_signals(&arm, LawKind::Constrained, &point).expect("a list");
    assert_ne!(other.u_c, each.u_c, "output 2's delta reaches the command");
    point.delta = Some(PerChannel::Each(vec![0.5]));
    let error = point.check(&arm, true).expect_err("one of two");
    assert!(error.to_string().contains("delta"), "{error}");
    point.delta = Some(PerChannel::Each(vec![0.5, -1.0]));
    let error = point.check_domain(&arm, true).expect_err("delta_2 < 0");
    assert!(error.to_string().contains("output q2"), "{error}");
}

/// The barrier law reads the bounds and delta of exactly the bounded outputs: no signal
/// has a leaf of an unbounded output's, and u_c has every bounded output's.
#[test]
fn an_unbounded_outputs_bounds_enter_no_law() {
    use backstep_design::Signal;
    use backstep_design::internals::Var;
    for (name, spec, unbounded) in FIXTURES.into_iter().filter(|f| !f.2.is_empty()) {
        let design = design_with_unbounded(spec, unbounded);
        let model = design.model();
        let graph = model.graph();
        let m = design.shape().inputs();
        let mut read = vec![false; m];
        for (signal, id) in design.signals(LawKind::Constrained) {
            for var in graph.vars_of(id) {
                if let Var::Lower(j, _) | Var::Upper(j, _) | Var::Delta(j) = var {
                    assert!(
                        model.is_bounded(j),
                        "{name}: {signal:?} reads {var:?} of an unbounded output"
                    );
                    read[j] |= matches!(signal, Signal::Uc(_));
                }
            }
        }
        for (j, read) in read.iter().enumerate() {
            assert_eq!(
                *read,
                model.is_bounded(j),
                "{name}: output {j}'s bounds in u_c"
            );
        }
        assert_eq!(model.unbounded().len(), unbounded.len(), "{name}");
    }
}

/// A batch of block points, each input a row per point, flat in the batch's layout: every
/// leaf read through the point's own `leaf`, the one reading of its fields.
struct Rows {
    x: Vec<f64>,
    u: Vec<f64>,
    y_d: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    k: Vec<f64>,
    actuator: [Vec<f64>; 4],
    delta: Vec<f64>,
}

fn rows(design: &Design, points: &[BlockPoint]) -> Rows {
    use backstep_design::internals::{ActuatorConst, Var};
    let shape = design.shape();
    let (m, jet) = (shape.inputs(), shape.jet());
    let mut r = Rows {
        x: vec![],
        u: vec![],
        y_d: vec![],
        lo: vec![],
        hi: vec![],
        k: vec![],
        actuator: Default::default(),
        delta: vec![],
    };
    for p in points {
        let leaf = |var| p.leaf(design, var).unwrap_or(f64::NAN);
        r.x.extend((0..shape.states()).map(|i| leaf(Var::State(i))));
        r.u.extend((0..m).map(|j| leaf(Var::Input(j))));
        for j in 0..m {
            r.y_d.extend((0..jet).map(|k| leaf(Var::Ref(j, k))));
            r.lo.extend((0..jet).map(|k| leaf(Var::Lower(j, k))));
            r.hi.extend((0..jet).map(|k| leaf(Var::Upper(j, k))));
        }
        r.k.extend((0..shape.gains()).map(|i| leaf(Var::Gain(i))));
        let constants = [
            ActuatorConst::P1,
            ActuatorConst::P2,
            ActuatorConst::UMin,
            ActuatorConst::UMax,
        ];
        for (row, constant) in r.actuator.iter_mut().zip(constants) {
            row.extend((0..m).map(|j| leaf(Var::Actuator(constant, j))));
        }
        r.delta.extend((0..m).map(|j| leaf(Var::Delta(j))));
    }
    r
}

/// The block laws in a batch (the Python package's `Design.eval`, on the law's tape with
/// native code) equal CasADi's at every fixture point of every shipped block spec, in both
/// laws, to 1e-10; and a point where a G_i is singular is refused, naming the matrix.
#[test]
fn a_batch_of_block_points_is_the_casadi_fixtures() {
    use backstep_eval::{Batch, Input, Tapes};
    for (name, spec, unbounded) in FIXTURES {
        let design = design_with_unbounded(spec, unbounded);
        let tapes = Tapes::compile(&design);
        let path = format!(
            "{}/../tests/casadi/block/{name}.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let fixture: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("a fixture"))
                .expect("JSON");
        let parameters: Vec<f64> = tapes
            .parameter_defaults()
            .iter()
            .map(|d| d.expect("a default"))
            .collect();
        for law in LawKind::ALL {
            let entries = fixture[format!("{}_points", law.name())]
                .as_array()
                .expect("points");
            let points: Vec<BlockPoint> = (entries.iter())
                .map(|e| serde_json::from_value(e["point"].clone()).expect("a point"))
                .collect();
            let r = rows(&design, &points);
            let constrained = law == LawKind::Constrained;
            fn barrier(values: &[f64], constrained: bool) -> Input<'_> {
                if constrained {
                    Input::per_point(values)
                } else {
                    Input::none()
                }
            }
            let batch = Batch {
                points: points.len(),
                x: Input::per_point(&r.x),
                u: Input::per_point(&r.u),
                y_d: Input::per_point(&r.y_d),
                lo: barrier(&r.lo, constrained),
                hi: barrier(&r.hi, constrained),
                k: Input::per_point(&r.k),
                p1: Input::per_point(&r.actuator[0]),
                p2: Input::per_point(&r.actuator[1]),
                u_min: Input::per_point(&r.actuator[2]),
                u_max: Input::per_point(&r.actuator[3]),
                delta: barrier(&r.delta, constrained),
                theta_hat: Input::none(),
                adaptation: Input::none(),
            };
            let values = tapes
                .evaluate_batch(law, &batch, &parameters)
                .unwrap_or_else(|e| panic!("{name} {law:?}: {e}"));
            for (p, entry) in entries.iter().enumerate() {
                let want = &entry[law.name()];
                for (signal, key) in [
                    ("phi", "phi"),
                    ("eta", "eta"),
                    ("eta_dot", "eta_dot"),
                    ("rho", "rho"),
                    ("u_c", "uc"),
                ] {
                    let expected: Vec<f64> = (want[key].as_array().expect("a list").iter())
                        .map(|v| v.as_f64().expect("a number"))
                        .collect();
                    for (i, w) in expected.iter().enumerate() {
                        let got = values.get(p, signal, i).expect("in the row");
                        assert!(
                            (got - w).abs() <= 1e-10 * (1.0 + w.abs()),
                            "{name} {law:?} point {p} {signal}[{i}]: {got} against CasADi's {w}"
                        );
                    }
                }
                for (signal, key) in [("v", "v"), ("v_dot", "v_dot")] {
                    let w = want[key].as_f64().expect("a number");
                    let got = values.get(p, signal, 0).expect("in the row");
                    assert!(
                        (got - w).abs() <= 1e-10 * (1.0 + w.abs()),
                        "{name} {law:?} point {p} {signal}"
                    );
                }
            }
        }
    }
    // The coupled plant's G_1 is singular where its determinant vanishes; a skew plant makes
    // one on purpose: det G = 1 + x2, singular at x2 = -1.
    let skew = design_from_toml(
        "name = \"Skew\"\nstates = [[\"x1\", \"x2\"]]\ninput = [\"u1\", \"u2\"]\n[dynamics]\nx1 = \"(1.0 + x2) * u1 + u2\"\nx2 = \"u2\"\n",
        "skew",
    )
    .expect("designs");
    let tapes = Tapes::compile(&skew);
    let x = [0.1, -1.0, 0.1, -0.5];
    let batch = Batch {
        points: 2,
        x: Input::per_point(&x),
        u: Input::shared(&[0.0, 0.0]),
        y_d: Input::shared(&[0.0; 6]),
        lo: Input::none(),
        hi: Input::none(),
        k: Input::shared(&[2.0; 4]),
        p1: Input::shared(&[10.0, 10.0]),
        p2: Input::shared(&[0.1, 0.1]),
        u_min: Input::shared(&[-1.0, -1.0]),
        u_max: Input::shared(&[1.0, 1.0]),
        delta: Input::none(),
        theta_hat: Input::none(),
        adaptation: Input::none(),
    };
    let error = tapes
        .evaluate_batch(LawKind::Tracking, &batch, &[])
        .expect_err("singular at point 0");
    let backstep_eval::BatchError::Points { points, total } = error else {
        panic!("a point's refusal: {error}");
    };
    assert_eq!((points.len(), points[0].0, total), (1, 0, 2), "{points:?}");
    let message = points[0].1.to_string();
    assert!(message.contains("G_1 is singular"), "{message}");
}

/// The reciprocal condition number's closed form (2 x 2) and stack form (3 x 3) are
/// nalgebra's general SVD's, on random matrices, nearly singular ones and singular ones.
#[test]
fn the_reciprocal_condition_numbers_small_forms_are_the_svds() {
    let mut rng = Rng(0x51f1_5e5e_d00d_f00d);
    for m in [1usize, 2, 3] {
        for case in 0..2000 {
            let mut entries: Vec<f64> = (0..m * m).map(|_| rng.between(-3.0, 3.0)).collect();
            if case % 4 == 1 && m > 1 {
                // A nearly singular one: the last row the first's multiple, plus a hair.
                let hair = 10f64.powi(-(case % 13));
                for c in 0..m {
                    entries[(m - 1) * m + c] = 2.0 * entries[c] + hair * rng.between(-1.0, 1.0);
                }
            }
            if case % 97 == 0 {
                entries.iter_mut().for_each(|e| *e = 0.0);
            }
            let svd = {
                let sigma = nalgebra::DMatrix::from_row_slice(m, m, &entries).singular_values();
                if sigma.max() == 0.0 {
                    0.0
                } else {
                    sigma.min() / sigma.max()
                }
            };
            let got = backstep_eval::reciprocal_condition(m, &entries);
            assert!(
                (got - svd).abs() <= 1e-12 + 1e-9 * svd,
                "{m} x {m} {entries:?}: {got} against the SVD's {svd}"
            );
        }
    }
    assert!(backstep_eval::reciprocal_condition(2, &[1.0, f64::NAN, 0.0, 1.0]).is_nan());
}
