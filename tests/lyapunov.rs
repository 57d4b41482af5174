//! The exact Lyapunov identity of the math note as a property test, and proof that it has teeth.
//!
//! V' = -sum k_i phi_i^2 - k_{n+1} rho^2 must hold at every state, reference and gain, not
//! only near equilibrium. V' is measured two ways that never use the design's eta':
//! dual numbers on V through the interpreter, and central differences on the generated code.

mod common;

use backstep::prelude::*;
use backstep_design::LawKind;
use backstep_design::internals::{Graph, Id, Var};
use backstep_design::{
    ChainRule, ForwardTangent, JetForm, MissingRate, TaylorMode, TimeDerivative, VectorField,
};
use backstep_design::{Design, Model};
use backstep_eval::lyapunov_check;
use backstep_eval::{Point, evaluate_known_signals};
use proptest::prelude::*;

/// A point of the design's domain for an order-n plant: |u| inside its bounds.
fn point_strategy(n: usize) -> impl Strategy<Value = Point> {
    (
        prop::collection::vec(-0.8..0.8f64, n),
        -0.95..0.95f64,
        prop::collection::vec(-1.0..1.0f64, n + 2),
        prop::collection::vec(0.2..4.0f64, n + 1),
        (1.0..100.0f64, 0.05..1.0f64, -1.5..-0.3f64, 0.3..1.5f64),
    )
        .prop_map(|(x, fraction, y_d, k, (p1, p2, u_min, u_max))| Point {
            x,
            u: if fraction > 0.0 {
                fraction * u_max
            } else {
                -fraction * u_min
            },
            y_d,
            lo: Vec::new(),
            hi: Vec::new(),
            k,
            p1,
            p2,
            u_min,
            u_max,
            delta: None,
            theta_hat: None,
            adaptation: None,
        })
}

/// A feasible point of the barrier design: y_lo < y_d < y_hi, y_lo < y < y_hi, with phi_1
/// on either side of 0 (`side` in (-1, 1) places y between the bounds).
fn feasible_strategy(n: usize) -> impl Strategy<Value = Point> {
    (
        point_strategy(n),
        (0.2..1.5f64, 0.2..1.5f64, -0.95..0.95f64, 0.1..2.0f64),
        prop::collection::vec(-0.5..0.5f64, n + 1),
        prop::collection::vec(-0.5..0.5f64, n + 1),
    )
        .prop_map(
            |(mut point, (alpha, beta, side, delta), lo_rates, hi_rates)| {
                let y_d = point.y_d[0];
                point.lo = std::iter::once(y_d - alpha).chain(lo_rates).collect();
                point.hi = std::iter::once(y_d + beta).chain(hi_rates).collect();
                point.x[0] = y_d
                    + if side > 0.0 {
                        side * beta
                    } else {
                        side * alpha
                    };
                point.delta = Some(delta);
                point
            },
        )
}

/// The design of a spec, made once per test thread: the property tests below evaluate
/// hundreds of points of each. (A design holds proc-macro2 identifiers, which are not Send.)
fn designed(stem: &str) -> std::rc::Rc<Design> {
    thread_local! {
        static DESIGNS: std::cell::RefCell<std::collections::BTreeMap<String, std::rc::Rc<Design>>> =
            std::cell::RefCell::default();
    }
    DESIGNS.with(|designs| {
        designs
            .borrow_mut()
            .entry(stem.to_owned())
            .or_insert_with(|| std::rc::Rc::new(common::design(stem)))
            .clone()
    })
}

fn assert_identity(design: &Design, point: &Point) -> Result<(), TestCaseError> {
    assert_identity_of(design, LawKind::Tracking, point)
}

fn assert_barrier_identity(design: &Design, point: &Point) -> Result<(), TestCaseError> {
    assert_identity_of(design, LawKind::Constrained, point)
}

fn assert_identity_of(design: &Design, law: LawKind, point: &Point) -> Result<(), TestCaseError> {
    let check =
        lyapunov_check(design, law, point).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let error = (check.measured - check.predicted).abs();
    prop_assert!(
        error <= 1e-9 * check.scale.max(1e-12),
        "V' measured {:e}, predicted {:e}, error {error:e}, scale {:e}",
        check.measured,
        check.predicted,
        check.scale
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn identity_holds_for_the_paper_plant(point in point_strategy(2)) {
        assert_identity(&designed("paper"), &point)?;
    }

    #[test]
    fn identity_holds_for_first_order(point in point_strategy(1)) {
        assert_identity(&designed("first_order"), &point)?;
    }

    #[test]
    fn identity_holds_for_third_order(point in point_strategy(3)) {
        assert_identity(&designed("third_order"), &point)?;
    }

    #[test]
    fn identity_holds_for_fourth_order(point in point_strategy(4)) {
        assert_identity(&designed("fourth_order"), &point)?;
    }

    #[test]
    fn identity_holds_for_sixth_order(point in point_strategy(6)) {
        assert_identity(&designed("sixth_order"), &point)?;
    }

    #[test]
    fn barrier_identity_holds_for_the_paper_plant(point in feasible_strategy(2)) {
        assert_barrier_identity(&designed("paper"), &point)?;
    }

    #[test]
    fn barrier_identity_holds_for_first_order(point in feasible_strategy(1)) {
        assert_barrier_identity(&designed("first_order"), &point)?;
    }

    #[test]
    fn barrier_identity_holds_for_third_order(point in feasible_strategy(3)) {
        assert_barrier_identity(&designed("third_order"), &point)?;
    }

    #[test]
    fn barrier_identity_holds_for_fourth_order(point in feasible_strategy(4)) {
        assert_barrier_identity(&designed("fourth_order"), &point)?;
    }

    #[test]
    fn barrier_identity_holds_for_sixth_order(point in feasible_strategy(6)) {
        assert_barrier_identity(&designed("sixth_order"), &point)?;
    }
}

/// The branch point phi_1 = 0 itself, where the two branches must agree.
#[test]
fn barrier_identity_holds_on_the_branch_point() {
    for stem in common::SPEC_STEMS {
        let design = designed(stem);
        for fp in &common::fixture(stem).constrained_points {
            assert_barrier_identity(&design, &fp.point).unwrap_or_else(|e| panic!("{stem}: {e}"));
        }
    }
}

/// Central differences of the generated code's V along the closed loop: a second oracle,
/// on the emitted code rather than the interpreter.
#[test]
fn generated_v_rate_matches_central_differences() {
    for_each_plant!(|plant, stem| {
        for (i, fp) in common::fixture(stem).points.iter().enumerate() {
            let p = &fp.point;
            let actuator = common::actuator(p);
            let k = common::array(&p.k);
            let x = SVector::from_column_slice(&p.x);
            let s = plant.tracking(LawInputs {
                x: &x,
                u: p.u,
                reference: &common::array(&p.y_d),
                gains: &k,
                actuator: &actuator,
            });
            let x_rate = plant.vector_field(&x, p.u);
            let u_rate = p.p1 * s.backstepping.h * s.backstepping.u_c - p.p1 * p.p2 * p.u;
            let v_at = |e: f64| {
                let jet: Vec<f64> = (0..p.y_d.len())
                    .map(|j| p.y_d[j] + e * p.y_d.get(j + 1).copied().unwrap_or(0.0))
                    .collect();
                plant
                    .tracking(LawInputs {
                        x: &(x + x_rate * e),
                        u: p.u + e * u_rate,
                        reference: &common::array(&jet),
                        gains: &k,
                        actuator: &actuator,
                    })
                    .v
            };
            let e = 1e-5;
            let measured = (v_at(e) - v_at(-e)) / (2.0 * e);
            let scale = s.v_dot.abs() + (s.backstepping.rho * u_rate).abs() + 1.0;
            assert!(
                (measured - s.v_dot).abs() <= 1e-6 * scale,
                "{stem} point {i}: central difference {measured:e}, predicted {:e}",
                s.v_dot
            );
        }
    });
}

/// The chain rule with one term left out: a deliberately wrong derivative.
struct DroppingTerm(Var);

impl TimeDerivative for DroppingTerm {
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let mut terms = Vec::new();
        for var in graph.vars_of(expr) {
            if VectorField::is_constant(var) || var == self.0 {
                continue;
            }
            let rate = field.rate(var).ok_or(MissingRate(var))?;
            let partial = graph.partial(expr, var);
            terms.push(graph.mul(partial, rate));
        }
        Ok(graph.add_all(&terms))
    }
}

fn design_with(stem: &str, strategy: &mut dyn TimeDerivative) -> Design {
    let path = common::root().join("specs").join(format!("{stem}.toml"));
    let text = std::fs::read_to_string(path).expect("spec reads");
    let spec = backstep_design::Spec::from_toml(&text, stem, proc_macro2::Span::call_site())
        .expect("spec parses");
    Design::with_strategy(Model::from_spec(&spec).expect("spec is valid"), strategy)
        .expect("design runs")
}

#[test]
fn the_identity_catches_a_dropped_chain_rule_term() {
    let point = &common::fixture("paper").points[0].point;
    for dropped in [
        Var::State(0),
        Var::State(1),
        Var::Ref(0, 0),
        Var::Ref(0, 1),
        Var::Ref(0, 2),
    ] {
        let design = design_with("paper", &mut DroppingTerm(dropped));
        let check =
            lyapunov_check(&design, backstep_design::LawKind::Tracking, point).expect("evaluates");
        assert!(
            (check.measured - check.predicted).abs() > 1e-6 * check.scale,
            "dropping the {dropped:?} term went unnoticed: {check:?}"
        );
    }
}

#[test]
fn the_barrier_identity_catches_a_dropped_bound_rate() {
    let point = &common::fixture("paper").constrained_points[1].point;
    for dropped in [
        Var::Upper(0, 0),
        Var::Upper(0, 1),
        Var::Lower(0, 0),
        Var::Lower(0, 1),
    ] {
        let design = design_with("paper", &mut DroppingTerm(dropped));
        let check = lyapunov_check(&design, backstep_design::LawKind::Constrained, point)
            .expect("evaluates");
        assert!(
            (check.measured - check.predicted).abs() > 1e-6 * check.scale,
            "dropping the {dropped:?} term went unnoticed: {check:?}"
        );
    }
}

/// The symbolic chain rule, the simplest strategy, against the default design. Its code grows
/// fastest with the order, so the larger chains are left to the fixtures.
#[test]
fn chain_rule_and_the_default_design_agree() {
    for stem in common::SNAPSHOT_STEMS {
        let tangent = designed(stem);
        let chain = design_with(stem, &mut ChainRule);
        for (i, fp) in common::fixture(stem).points.iter().enumerate() {
            let a = evaluate_known_signals(&tangent, backstep_design::LawKind::Tracking, &fp.point)
                .expect("evaluates");
            let b = evaluate_known_signals(&chain, backstep_design::LawKind::Tracking, &fp.point)
                .expect("evaluates");
            common::assert_signals_close(
                &format!("{stem} point {i}: chain rule vs tangent"),
                &b,
                &a,
                1e-10,
            );
        }
    }
}

/// A strategy whose derivatives depend on delta, which the tracking law does not take.
struct LeakingDelta;

impl TimeDerivative for LeakingDelta {
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        _expr: Id,
        _field: &VectorField,
    ) -> Result<Id, MissingRate> {
        Ok(graph.var(Var::Delta(0)))
    }
}

#[test]
fn a_design_whose_law_needs_an_input_it_does_not_take_is_refused() {
    let path = common::root().join("specs/paper.toml");
    let text = std::fs::read_to_string(path).expect("spec reads");
    let spec = backstep_design::Spec::from_toml(&text, "paper", proc_macro2::Span::call_site())
        .expect("spec parses");
    let error = Design::with_strategy(Model::from_spec(&spec).expect("valid"), &mut LeakingDelta)
        .expect_err("refused");
    assert!(
        error
            .to_string()
            .contains("the tracking law depends on Delta"),
        "{error}"
    );
}

/// Every strategy alone is held by the same oracles: both laws of every spec, designed with
/// forward tangents only and with Taylor mode only in each form of its jets, meet the CasADi
/// fixtures and the exact Lyapunov identity at every fixture point.
#[test]
fn each_strategy_alone_meets_the_casadi_fixtures_and_the_identity() {
    for stem in common::SPEC_STEMS {
        let fixture = common::fixture(stem);
        for (name, design) in [
            (
                "forward tangent",
                design_with(stem, &mut ForwardTangent::default()),
            ),
            (
                "Taylor mode, derivatives",
                design_with(stem, &mut TaylorMode::new(JetForm::Derivatives)),
            ),
            (
                "Taylor mode, coefficients",
                design_with(stem, &mut TaylorMode::new(JetForm::Coefficients)),
            ),
        ] {
            for (i, fp) in fixture.points.iter().enumerate() {
                let got = evaluate_known_signals(&design, LawKind::Tracking, &fp.point)
                    .expect("evaluates");
                common::assert_signals_close(
                    &format!("{stem} point {i} ({name}, tracking)"),
                    &got,
                    &fp.tracking,
                    1e-10,
                );
                assert_identity_of(&design, LawKind::Tracking, &fp.point)
                    .unwrap_or_else(|e| panic!("{stem} point {i} ({name}): {e}"));
            }
            for (i, fp) in fixture.constrained_points.iter().enumerate() {
                let got = evaluate_known_signals(&design, LawKind::Constrained, &fp.point)
                    .expect("evaluates");
                common::assert_signals_close(
                    &format!("{stem} point {i} ({name}, constrained)"),
                    &got,
                    &fp.constrained,
                    1e-10,
                );
                assert_identity_of(&design, LawKind::Constrained, &fp.point)
                    .unwrap_or_else(|e| panic!("{stem} point {i} ({name}): {e}"));
            }
        }
    }
}

/// The generator emits, for each law, the strategy that costs least by the cost model: the
/// default design's cost is the least of the two forms' costs; never above forward
/// tangents'.
#[test]
fn each_law_takes_the_strategy_that_costs_least() {
    let cost = |design: &Design, law| backstep_design::law_schedule(design, law).total_cost();
    let count =
        |design: &Design, law| backstep_design::law_schedule(design, law).total_operations();
    for stem in common::SPEC_STEMS {
        let derivatives = design_with(stem, &mut TaylorMode::new(JetForm::Derivatives));
        let coefficients = design_with(stem, &mut TaylorMode::new(JetForm::Coefficients));
        let forward = design_with(stem, &mut ForwardTangent::default());
        for law in [LawKind::Tracking, LawKind::Constrained] {
            let chosen = cost(&designed(stem), law);
            let best = cost(&derivatives, law).min(cost(&coefficients, law));
            assert_eq!(chosen, best, "{stem} {law:?}");
            assert!(chosen <= cost(&forward, law), "{stem} {law:?}");
        }
    }
    // Taylor mode pays off where derivatives of high order are needed: the sixth-order
    // constrained law is 40% smaller with it (about 1000 operations against 1736).
    let sixth = |design: &Design| count(design, LawKind::Constrained);
    let (forward, taylor) = (
        design_with("sixth_order", &mut ForwardTangent::default()),
        designed("sixth_order"),
    );
    assert!(
        10 * sixth(&taylor) < 6 * sixth(&forward),
        "{} vs {}",
        sixth(&taylor),
        sixth(&forward)
    );
    // The paper's tracking law divides by g_2, by p1 (b^2 - u^2) for u_c and by b^2 for h:
    // u/b and the quotient by h(u) are gone.
    let paper = backstep_design::law_schedule(&designed("paper"), LawKind::Tracking);
    let divisions = paper
        .steps()
        .iter()
        .filter_map(|step| match &step.value {
            backstep_design::StepValue::Node { code, .. } => Some(code),
            _ => None,
        })
        .map(count_divisions)
        .sum::<usize>();
    assert_eq!(
        divisions, 3,
        "1/g_2, b^2 / (p1 (b^2 - u^2)) and h = (b^2 - u^2) / b^2"
    );
}

/// The divisions of a code tree.
fn count_divisions(code: &backstep_design::Code) -> usize {
    use backstep_design::Code;
    match code {
        Code::Local(_) | Code::Literal(_) => 0,
        Code::Div(a, b) => 1 + count_divisions(a) + count_divisions(b),
        Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) => {
            count_divisions(a) + count_divisions(b)
        }
        Code::Neg(a) | Code::Func(_, a) | Code::Powi(a, _) | Code::Powf(a, _) => count_divisions(a),
        Code::Select(c, a, b) => count_divisions(c) + count_divisions(a) + count_divisions(b),
    }
}
