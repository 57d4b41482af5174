//! The tapes over boxes, against the tapes at points: every register's value at points of a
//! box lies in its natural and its centred enclosure, the centred form beats the dependency
//! problem where its closed form says, and the rounding bound over a box is never below the
//! bound at its points (and equals it on a box that is a point).

use backstep_design::internals::Var;
use backstep_design::{Design, LawKind, design_from_toml};
use backstep_eval::{BoxLeaf, Enclosed, Enclosure, Point, Tape};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
struct Fixture {
    spec: String,
    points: Vec<Entry>,
    constrained_points: Vec<Entry>,
}

#[derive(Deserialize)]
struct Entry {
    point: Point,
}

/// The specs tried: the paper's plant, a third-order, the sixth-order and a chain.
const STEMS: &[&str] = &["paper", "third_order", "sixth_order", "chain4"];

fn fixture(stem: &str) -> (Design, Fixture) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join(format!("tests/casadi/{stem}.json")))
        .expect("the fixture");
    let fixture: Fixture = serde_json::from_str(&text).expect("json");
    let spec = std::fs::read_to_string(root.join(&fixture.spec)).expect("the spec");
    let design = design_from_toml(&spec, &fixture.spec).expect("designs");
    (design, fixture)
}

/// A point of the unit cube: the i-th of Roberts' R_d sequence.
fn spread(i: usize, d: usize) -> Vec<f64> {
    let phi = (0..64).fold(2.0f64, |x, _| (1.0 + x).powf(1.0 / (d as f64 + 1.0)));
    (1..=d)
        .map(|k| (0.5 + (i as f64 + 1.0) * phi.powi(-(k as i32))).fract())
        .collect()
}

/// A box around a fixture point: each state within `w` of its value, u within `w` times
/// the room to its nearer bound; every other leaf fixed at the point's value.
struct Around<'a> {
    design: &'a Design,
    point: &'a Point,
    sides: Vec<Enclosure>,
}

impl<'a> Around<'a> {
    fn new(design: &'a Design, point: &'a Point, w: f64) -> Around<'a> {
        let mut sides: Vec<Enclosure> = point
            .x
            .iter()
            .map(|&x| Enclosure::new(x - w, x + w))
            .collect();
        let room = (point.u_max - point.u).min(point.u - point.u_min);
        sides.push(Enclosure::new(point.u - w * room, point.u + w * room));
        Around {
            design,
            point,
            sides,
        }
    }

    fn n(&self) -> usize {
        self.point.x.len()
    }

    /// A leaf's value at the box's point `p` (x_1..x_n, u).
    fn at(&self, p: &[f64], var: Var) -> f64 {
        match var {
            Var::State(i) => p[i],
            Var::Input(_) => p[self.n()],
            other => self.point.leaf(self.design, other).expect("bound"),
        }
    }

    fn over(&self, var: Var) -> Enclosure {
        match var {
            Var::State(i) => self.sides[i],
            Var::Input(_) => self.sides[self.n()],
            other => Enclosure::point(self.point.leaf(self.design, other).expect("bound")),
        }
    }

    fn natural(&self, tape: &Tape) -> Enclosed {
        tape.enclose(|var| self.over(var))
    }

    fn centred(&self, tape: &Tape) -> Enclosed {
        let d = self.sides.len();
        let centre: Vec<f64> = self.sides.iter().map(|e| e.midpoint()).collect();
        let offsets: Vec<Enclosure> = self
            .sides
            .iter()
            .zip(&centre)
            .map(|(&e, &c)| e - Enclosure::point(c))
            .collect();
        let zero = Enclosure::point(0.0);
        tape.enclose_centred(&offsets, |var| {
            let mut gradient = vec![zero; d];
            match var {
                Var::State(i) => gradient[i] = Enclosure::point(1.0),
                Var::Input(_) => gradient[self.n()] = Enclosure::point(1.0),
                _ => {}
            }
            BoxLeaf {
                over: self.over(var),
                centre: Enclosure::point(self.at(&centre, var)),
                gradient,
            }
        })
    }

    fn sample(&self, i: usize) -> Vec<f64> {
        spread(i, self.sides.len())
            .iter()
            .zip(&self.sides)
            .map(|(s, e)| e.lo + s * (e.hi - e.lo))
            .collect()
    }
}

fn each_box(mut check: impl FnMut(&str, &Design, LawKind, &Around<'_>, &Tape)) {
    for stem in STEMS {
        let (design, fixture) = fixture(stem);
        for (law, entries) in [
            (LawKind::Tracking, &fixture.points),
            (LawKind::Constrained, &fixture.constrained_points),
        ] {
            let tape = Tape::compile(&design, law);
            for entry in entries.iter().take(4) {
                for w in [1e-4, 1e-2] {
                    let around = Around::new(&design, &entry.point, w);
                    check(stem, &design, law, &around, &tape);
                }
            }
        }
    }
}

#[test]
fn every_register_at_points_of_a_box_lies_in_both_enclosures() {
    each_box(|stem, _, law, around, tape| {
        let natural = around.natural(tape);
        let centred = around.centred(tape);
        let mut registers = tape.registers();
        for i in 0..200 {
            let p = around.sample(i);
            tape.run(&mut registers, |var| around.at(&p, var));
            for (r, &value) in registers.values().iter().enumerate() {
                if !value.is_finite() {
                    continue; // an untaken branch's division by 0, say
                }
                for (form, enclosed) in [("natural", &natural), ("centred", &centred)] {
                    let e = enclosed.values[r];
                    assert!(
                        e.contains(value),
                        "{stem} {law:?} {form}: register {r} = {value:e} at {p:?} outside [{:e}, {:e}]",
                        e.lo,
                        e.hi
                    );
                }
            }
        }
        // The centred enclosures are the natural ones intersected with the mean-value form.
        for (c, n) in centred.values.iter().zip(&natural.values) {
            assert!(
                n.lo <= c.lo && c.hi <= n.hi,
                "{stem} {law:?}: {c:?} not in {n:?}"
            );
        }
    });
}

#[test]
fn the_centred_form_beats_the_dependency_problem() {
    // g = 1 + x1 - x1^2 over x1 in [0.4, 0.6]: the true range is [1.24, 1.25]; the natural
    // form pays for x1's two occurrences apart, [1.04, 1.44]; the centred form,
    // g(0.5) + (1 - 2 X)(X - 0.5) = 1.25 + [-0.2, 0.2] [-0.1, 0.1], gives [1.23, 1.27].
    let spec = "name = \"Dependent\"\nstates = [\"x1\"]\ninput = \"u\"\n\n[dynamics]\nx1 = \"(1.0 + x1 - x1.powi(2)) * u\"\n";
    let design = design_from_toml(spec, "dependent.toml").expect("designs");
    let plant = Tape::plant(&design);
    let x = Enclosure::new(0.4, 0.6);
    let leaf = |var: Var| match var {
        Var::State(0) => x,
        _ => Enclosure::point(0.0),
    };
    let natural = plant.enclosed_output(&plant.enclose(leaf), 1);
    let centred = plant.enclose_centred(&[x - Enclosure::point(0.5)], |var| BoxLeaf {
        over: leaf(var),
        centre: match var {
            Var::State(0) => Enclosure::point(0.5),
            _ => Enclosure::point(0.0),
        },
        gradient: vec![Enclosure::point(if var == Var::State(0) {
            1.0
        } else {
            0.0
        })],
    });
    let centred = plant.enclosed_output(&centred, 1);
    let close = |got: f64, want: f64| (got - want).abs() <= 1e-12;
    assert!(
        close(natural.lo, 1.04) && close(natural.hi, 1.44),
        "{natural:?}"
    );
    assert!(
        close(centred.lo, 1.23) && close(centred.hi, 1.27),
        "{centred:?}"
    );
    assert!(centred.lo <= 1.24 && 1.25 <= centred.hi);
}

#[test]
fn the_rounding_bound_over_a_box_holds_the_bound_at_its_points() {
    let unit = f64::from(f32::EPSILON) / 2.0;
    each_box(|stem, _, law, around, tape| {
        let natural = around.natural(tape);
        if !natural.issues.is_empty() {
            return;
        }
        let over = tape.rounding_bounds_over(&natural, unit);
        let mut registers = tape.registers();
        for i in 0..100 {
            let p = around.sample(i);
            tape.run(&mut registers, |var| around.at(&p, var));
            let at = tape.rounding_bounds(&registers, unit);
            for (r, (&a, &o)) in at.iter().zip(&over).enumerate() {
                if natural.live[r] && a.is_finite() {
                    assert!(
                        a <= o,
                        "{stem} {law:?}: register {r}'s bound {a:e} at {p:?} above {o:e} over the box"
                    );
                }
            }
        }
    });
}

#[test]
fn on_a_box_that_is_a_point_the_rounding_bound_is_the_one_at_the_point() {
    let unit = f64::from(f32::EPSILON) / 2.0;
    for stem in STEMS {
        let (design, fixture) = fixture(stem);
        let tape = Tape::compile(&design, LawKind::Tracking);
        for entry in fixture.points.iter().take(4) {
            let around = Around::new(&design, &entry.point, 0.0);
            let natural = around.natural(&tape);
            let over = tape.rounding_bounds_over(&natural, unit);
            let mut registers = tape.registers();
            let centre = around.sample(0);
            tape.run(&mut registers, |var| around.at(&centre, var));
            let at = tape.rounding_bounds(&registers, unit);
            for (r, (&a, &o)) in at.iter().zip(&over).enumerate() {
                if natural.live[r] && a.is_finite() && a > 0.0 {
                    // Equal but for the enclosures' own rounding, an ulp or so per operation.
                    assert!(
                        a <= o && o <= a * (1.0 + 1e-9),
                        "{stem}: register {r}: {o:e} over the point box, {a:e} at the point"
                    );
                }
            }
        }
    }
}

#[test]
fn a_box_where_u_is_positive_encloses_h_by_its_positive_branch() {
    // u_c over u in [0, 0.1] of the paper's tracking law, the rest at a point: assuming u > 0
    // the Select on u takes h(u)'s u_max branch, so the enclosure holds u_c at every u in
    // (0, 0.1] (the point u = 0 is the other branch's) and loses the hull of u_max^2 and
    // u_min^2 that the undecided Select pays.
    let spec =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/paper.toml"))
            .expect("spec");
    let design = design_from_toml(&spec, "paper.toml").expect("designs");
    let tape = Tape::compile(&design, LawKind::Tracking);
    let uc = tape
        .signals()
        .iter()
        .position(|&s| s == backstep_design::Signal::Uc(0))
        .expect("u_c");
    let value = |var: Var, u: f64| match var {
        Var::State(0) => 0.1,
        Var::State(1) => 0.05,
        Var::Input(_) => u,
        Var::Param(_) => 0.1,
        Var::Ref(0, 0) => 0.2,
        Var::Ref(..) => 0.0,
        Var::Gain(_) => 2.0,
        Var::Actuator(c, _) => match c {
            backstep_design::internals::ActuatorConst::P1 => 100.0,
            backstep_design::internals::ActuatorConst::P2 => 0.1,
            backstep_design::internals::ActuatorConst::UMin => -0.5,
            backstep_design::internals::ActuatorConst::UMax => 0.75,
        },
        _ => 0.0,
    };
    let leaf = |var: Var| match var {
        Var::Input(_) => Enclosure::new(0.0, 0.1),
        other => Enclosure::point(value(other, 0.0)),
    };
    let undecided = tape.enclosed_output(&tape.enclose(leaf), uc);
    let assumed = tape.enclosed_output(&tape.enclose_assuming(leaf, Some(Var::Input(0))), uc);
    assert!(
        assumed.width() < 0.5 * undecided.width(),
        "{assumed:?} against {undecided:?}"
    );
    let mut registers = tape.registers();
    for i in 1..=1000 {
        let u = 0.1 * f64::from(i) / 1000.0;
        tape.run(&mut registers, |var| value(var, u));
        let u_c = tape.output(&registers, uc);
        assert!(
            assumed.contains(u_c),
            "u = {u}: u_c = {u_c} outside {assumed:?}"
        );
    }
    for u in [f64::MIN_POSITIVE, 1e-300, 5e-324] {
        tape.run(&mut registers, |var| value(var, u));
        assert!(assumed.contains(tape.output(&registers, uc)), "u = {u}");
    }
}
