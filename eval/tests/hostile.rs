//! Hostile specs as property tests: expressions of great depth and size from the supported
//! grammar, exponents and literals at and past the limits, random spec values and random
//! `eval` points, through both front doors (the TOML file and the attribute's tokens).
//!
//! Every case ends in a clear error or in a design whose vector field agrees with an
//! independent oracle: the right-hand side evaluated directly as the Rust expression it is.
//! Set `BACKSTEP_HOSTILE_CASES` for a longer run (the default keeps `cargo test` quick).

use backstep_design::LawKind;
use backstep_design::internals::{Var, parse_attribute};
use backstep_design::{Design, design_from_spec, design_from_toml, expand_to_string, limits};
use backstep_eval::{self as interp, Point, PointError};
use proc_macro2::TokenStream;
use proptest::prelude::*;
use std::collections::BTreeMap;

fn cases(default: u32) -> u32 {
    std::env::var("BACKSTEP_HOSTILE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// An exponent for `powi`: small ones, and ones at and past the limit and the i32 range.
fn exponent() -> impl Strategy<Value = i64> {
    prop_oneof![
        4 => -4i64..6,
        1 => prop::sample::select(vec![
            1023, 1024, 1025, -1024, -1025, 2147483647, -2147483647, -2147483648, 4294967296,
        ]),
    ]
}

/// A smooth expression over `vars`, the parameter `a` and constants, with powers near the
/// limits. Functions defined everywhere keep most points in the domain.
fn smooth(vars: &'static [&'static str]) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        prop::sample::select(vars.to_vec()).prop_map(str::to_owned),
        Just("a".to_owned()),
        prop::sample::select(vec!["0.5", "2.0", "1.0", "3", "0.25"]).prop_map(str::to_owned),
    ];
    leaf.prop_recursive(5, 32, 2, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*"]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| format!("({a}) / (2.0 + ({b}).sin())")),
            inner.clone().prop_map(|a| format!("-({a})")),
            (
                inner.clone(),
                prop::sample::select(vec!["sin", "cos", "tanh", "exp"])
            )
                .prop_map(|(a, f)| format!("({a}).{f}()")),
            (inner.clone(), exponent()).prop_map(|(a, k)| format!("({a}).powi({k})")),
            (inner.clone(), exponent(), exponent())
                .prop_map(|(a, j, k)| format!("({a}).powi({j}).powi({k})")),
        ]
    })
}

/// A size or depth near a limit, so both sides of it are tried.
fn around(limit: usize) -> impl Strategy<Value = usize> {
    (limit - limit / 8)..(limit + limit / 8)
}

/// One way to make an expression huge: nesting, a method chain, a flat sum, a long literal.
fn huge(base: String) -> impl Strategy<Value = (String, bool)> {
    let nest = {
        let base = base.clone();
        around(limits::MAX_NESTING).prop_map(move |n| {
            (
                format!("{}{base}{}", "(".repeat(n), ")".repeat(n)),
                n + 1 > limits::MAX_NESTING,
            )
        })
    };
    let chain = {
        let base = base.clone();
        around(limits::MAX_CHAIN).prop_map(move |n| {
            (
                format!("({base}){}", ".tanh()".repeat(n)),
                n > limits::MAX_CHAIN,
            )
        })
    };
    // Each term `0.5 * x1 +` is four tokens.
    let sum = {
        let base = base.clone();
        around(limits::MAX_RHS_TOKENS / 4).prop_map(move |n| {
            let terms = vec!["0.5 * x1"; n].join(" + ");
            let tokens = 4 * n + 1;
            (
                format!("{terms} + ({base})"),
                tokens > limits::MAX_RHS_TOKENS,
            )
        })
    };
    let literal = around(limits::MAX_LITERAL_CHARS).prop_map(move |digits| {
        let literal = format!("1.{}", "2".repeat(digits - 2));
        let over = literal.len() > limits::MAX_LITERAL_CHARS;
        (format!("{literal} * ({base})"), over)
    });
    prop_oneof![nest, chain, sum, literal]
}

/// The spec file of a second-order strict-feedback plant with these f_1, f_2.
fn spec_text(f1: &str, f2: &str) -> String {
    format!(
        "name = \"P\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[params]\na = 0.5\n[dynamics]\nx1 = \"{f1} + (1.5 + x1.sin()) * x2\"\nx2 = \"{f2} + u\"\n"
    )
}

/// The same plant through the attribute's front door.
fn attribute_design(f1: &str, f2: &str) -> Result<Design, String> {
    let args: TokenStream = format!("x1 = {f1} + (1.5 + x1.sin()) * x2, x2 = {f2} + u, input = u")
        .parse()
        .map_err(|e| format!("does not lex: {e}"))?;
    let item: syn::ItemStruct = syn::parse_quote!(
        struct P {
            a: f64,
        }
    );
    let parsed = parse_attribute(args, &item, None).map_err(|e| e.to_string())?;
    design_from_spec(&parsed.spec).map_err(|e| e.to_string())
}

/// The oracle: a right-hand side evaluated as the Rust expression it is, with f64 semantics,
/// independent of lowering, the DAG and its folding. It returns the value and a bound on
/// its forward rounding error (a unit roundoff per operation, propagated by each
/// operation's derivative), so that the comparison allows for ill-conditioning, such as
/// cos of a large power, and nothing more.
fn oracle(expr: &syn::Expr, values: &BTreeMap<&str, f64>) -> (f64, f64) {
    use syn::{BinOp, Expr, Lit, UnOp};
    const EPS: f64 = f64::EPSILON;
    let rounded = |v: f64, propagated: f64| (v, propagated + EPS * v.abs());
    match expr {
        Expr::Lit(lit) => match &lit.lit {
            Lit::Float(f) => (f.base10_parse().expect("a float"), 0.0),
            Lit::Int(i) => (i.base10_parse().expect("an integer"), 0.0),
            other => panic!("unexpected literal {}", quote::quote!(#other)),
        },
        Expr::Path(p) => (
            values[p.path.get_ident().expect("a name").to_string().as_str()],
            0.0,
        ),
        Expr::Paren(p) => oracle(&p.expr, values),
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => {
            let (v, e) = oracle(&u.expr, values);
            (-v, e)
        }
        Expr::Binary(b) => {
            let ((l, el), (r, er)) = (oracle(&b.left, values), oracle(&b.right, values));
            match b.op {
                BinOp::Add(_) => rounded(l + r, el + er),
                BinOp::Sub(_) => rounded(l - r, el + er),
                BinOp::Mul(_) => rounded(l * r, l.abs() * er + r.abs() * el + el * er),
                BinOp::Div(_) => {
                    rounded(l / r, (el + (l / r).abs() * er) / (r.abs() - er).max(0.0))
                }
                other => panic!("unexpected operator {}", quote::quote!(#other)),
            }
        }
        Expr::MethodCall(call) => {
            let (x, e) = oracle(&call.receiver, values);
            match call.method.to_string().as_str() {
                "powi" => {
                    let k: i32 = match call.args.first() {
                        Some(syn::Expr::Lit(l)) => match &l.lit {
                            Lit::Int(i) => i.base10_parse().expect("i32"),
                            _ => panic!("powi literal"),
                        },
                        Some(syn::Expr::Unary(u)) => match &*u.expr {
                            syn::Expr::Lit(l) => match &l.lit {
                                Lit::Int(i) => -i.base10_parse::<i32>().expect("i32"),
                                _ => panic!("powi literal"),
                            },
                            _ => panic!("powi literal"),
                        },
                        _ => panic!("powi takes a literal"),
                    };
                    let v = x.powi(k);
                    // powi multiplies about 2 log2 |k| times; the DAG may fold powers of
                    // powers into one, rounded differently.
                    let steps = 2.0 * f64::from(k.unsigned_abs().max(2)).log2();
                    let slope = f64::from(k).abs() * (v / x).abs();
                    (v, slope * e + steps * EPS * v.abs())
                }
                "sin" => rounded(x.sin(), e),
                "cos" => rounded(x.cos(), e),
                "tanh" => rounded(x.tanh(), e),
                "exp" => rounded(x.exp(), x.exp() * e),
                other => panic!("unexpected method {other}"),
            }
        }
        other => panic!("unexpected expression {}", quote::quote!(#other)),
    }
}

/// The design's vector field at (x1, x2, u) against the oracle, where the oracle is finite
/// and of moderate size (beyond that, rounding of folded powers legitimately differs).
fn check_against_oracle(design: &Design, text: &str, x: [f64; 2], u: f64) -> Result<(), String> {
    let model = design.model();
    let dx = interp::evaluate(model.graph(), model.rhs(), |v| match v {
        Var::State(i) => Some(x[i]),
        Var::Input(_) => Some(u),
        Var::Param(0) => Some(0.5),
        _ => None,
    })
    .map_err(|e| format!("unbound leaf {e:?}"))?;
    let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    let values = BTreeMap::from([("x1", x[0]), ("x2", x[1]), ("u", u), ("a", 0.5)]);
    for (i, key) in ["x1", "x2"].iter().enumerate() {
        let rhs = table["dynamics"][key].as_str().ok_or("a string")?;
        let expr: syn::Expr = syn::parse_str(rhs).map_err(|e| e.to_string())?;
        let (want, bound) = oracle(&expr, &values);
        if !want.is_finite() || !bound.is_finite() || want.abs() > 1e100 {
            continue;
        }
        let got = dx[i];
        // The design's own rounding is of the same order as the oracle's bound; 64 times
        // the bound leaves room for both and for the order of operations to differ.
        let tolerance = 64.0 * bound + 1e-300;
        if got.is_nan() || (got - want).abs() > tolerance {
            return Err(format!(
                "{key}' = {got} from the design but {want} from the oracle"
            ));
        }
    }
    Ok(())
}

/// The tracking law at a point inside the domain answers with finite numbers or refuses.
fn check_law_answers(design: &Design, x: [f64; 2]) -> Result<(), String> {
    let point = Point {
        x: x.to_vec(),
        u: 0.1,
        y_d: vec![0.2, 0.3, 0.0, -0.3],
        lo: Vec::new(),
        hi: Vec::new(),
        k: vec![2.0; 3],
        p1: 100.0,
        p2: 0.1,
        u_min: -0.5,
        u_max: 0.75,
        delta: None,
        theta_hat: None,
        adaptation: None,
    };
    point.check(design, false).map_err(|e| e.to_string())?;
    let answer = point
        .check_domain(design, false)
        .and_then(|()| interp::evaluate_signals(design, LawKind::Tracking, &point));
    match answer {
        Ok(values) => {
            let all = values
                .phi
                .iter()
                .chain(&values.eta)
                .chain(&values.eta_dot)
                .chain([&values.rho, &values.u_c, &values.v, &values.v_dot]);
            for v in all {
                if !v.is_finite() {
                    return Err(format!("an answer with {v}"));
                }
            }
            Ok(())
        }
        Err(PointError::Domain(_)) => Ok(()),
        Err(other) => Err(format!("not a domain error: {other}")),
    }
}

/// Runs both front doors on one plant and checks what the issue asks of every case.
fn run_case(f1: &str, f2: &str, over_a_limit: bool, x: [f64; 2]) -> Result<(), TestCaseError> {
    limits::with_design_stack(|| {
        let text = spec_text(f1, f2);
        let from_file = design_from_toml(&text, "hostile.toml");
        let from_tokens = attribute_design(f1, f2);
        match (&from_file, &from_tokens) {
            (Ok(_), Ok(_)) | (Err(_), Err(_)) => {}
            _ => {
                return Err(TestCaseError::fail(format!(
                    "the front doors disagree: file {:?}, attribute {:?}",
                    from_file.as_ref().err().map(ToString::to_string),
                    from_tokens.as_ref().err()
                )));
            }
        }
        match from_file {
            Ok(design) => {
                prop_assert!(!over_a_limit, "a spec over a limit designed");
                check_against_oracle(&design, &text, x, 0.1).map_err(TestCaseError::fail)?;
                check_law_answers(&design, x).map_err(TestCaseError::fail)?;
                prop_assert!(expand_to_string(&design).is_ok());
            }
            Err(error) => {
                let message = error.to_string();
                prop_assert!(message.starts_with("hostile.toml: "), "{message}");
                prop_assert!(!message.contains("internal"), "{message}");
                if over_a_limit {
                    prop_assert!(message.contains("limit"), "{message}");
                }
            }
        }
        Ok(())
    })
}

fn state() -> impl Strategy<Value = [f64; 2]> {
    [-1.5f64..1.5, -1.5f64..1.5]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(96)))]

    /// Random smooth plants with powers near the limits: a design that agrees with the
    /// oracle and answers finitely, or a clear error.
    #[test]
    fn smooth_plants_design_correctly_or_are_refused(
        f1 in smooth(&["x1"]),
        f2 in smooth(&["x1", "x2"]),
        x in state(),
    ) {
        run_case(&f1, &f2, false, x)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(24)))]

    /// Huge and deep right-hand sides on both sides of each limit: over it, an error that
    /// names the limit; under it, a correct design. Never a crash.
    #[test]
    fn huge_right_hand_sides_stop_at_their_limits(
        (f1, over) in smooth(&["x1"]).prop_flat_map(huge),
        x in state(),
    ) {
        run_case(&f1, "x1 * x2", over, x)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(256)))]

    /// Random top-level values: every gamma, r and parameter value is either in its
    /// documented range and designs, or refused with the key named.
    #[test]
    fn random_spec_values_are_validated(
        gamma in prop_oneof![Just("1e-300".to_owned()), Just("nan".to_owned()), Just("inf".to_owned()), (-10.0f64..100.0).prop_map(|g| format!("{g:?}"))],
        r in prop_oneof![Just("4294967295".to_owned()), Just("1073741824".to_owned()), Just("-1".to_owned()), (0i64..40).prop_map(|r| r.to_string()), Just("2.5".to_owned())],
        a in prop_oneof![Just("nan".to_owned()), Just("-inf".to_owned()), Just("1e308".to_owned()), (-5.0f64..5.0).prop_map(|a| format!("{a:?}"))],
    ) {
        let text = format!(
            "name = \"P\"\nstates = [\"x1\"]\ninput = \"u\"\ngamma = {gamma}\nr = {r}\n[params]\na = {a}\n[dynamics]\nx1 = \"a * x1 + u\"\n"
        );
        let gamma_ok = gamma.parse::<f64>().is_ok_and(|g| (0.5..=64.0).contains(&g));
        let r_ok = r.parse::<i64>().is_ok_and(|r| (1..=32).contains(&r));
        let a_ok = a.parse::<f64>().is_ok_and(f64::is_finite);
        match limits::with_design_stack(|| design_from_toml(&text, "values.toml")) {
            Ok(design) => {
                prop_assert!(gamma_ok && r_ok && a_ok, "accepted gamma {gamma}, r {r}, a {a}");
                prop_assert_eq!(design.model().barrier_order(), r.parse::<u32>().expect("r"));
            }
            Err(error) => {
                let message = backstep_design::error_lines(&error).join("\n");
                prop_assert!(!(gamma_ok && r_ok && a_ok), "refused valid values: {message}");
                prop_assert!(message.starts_with("values.toml: "), "{message}");
                // Every bad value is named, in one report.
                if !gamma_ok { prop_assert!(message.contains("`gamma`"), "{message}"); }
                if !r_ok { prop_assert!(message.contains("`r`"), "{message}"); }
                if !a_ok { prop_assert!(message.contains("`a`"), "{message}"); }
            }
        }
    }
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0f64..2.0,
        1 => prop::sample::select(vec![0.0, -0.0, 1e308, -1e308, 1e-320, 0.75, -0.5]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(512)))]

    /// Random `eval` points on the paper plant, in both modes: finite answers or errors,
    /// never NaN, and an answer only inside the domain.
    #[test]
    fn random_points_get_finite_answers_or_errors(
        x in prop::collection::vec(value(), 1..4),
        u in value(),
        y_d in prop::collection::vec(value(), 3..6),
        k in prop::collection::vec(value(), 2..5),
        actuator in [value(), value(), value(), value()],
        bounds in [value(), value()],
        delta in value(),
        constrained in any::<bool>(),
    ) {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/paper.toml")).expect("the paper spec");
        let design = design_from_toml(&text, "paper.toml").expect("designs");
        let jet = |v: f64| { let mut j = vec![0.0; y_d.len()]; j[0] = v; j };
        let point = Point {
            x, u, y_d: y_d.clone(), lo: jet(bounds[0]), hi: jet(bounds[1]), k,
            p1: actuator[0], p2: actuator[1], u_min: actuator[2], u_max: actuator[3],
            delta: Some(delta),
            theta_hat: None,
            adaptation: None,
        };
        let law = if constrained { LawKind::Constrained } else { LawKind::Tracking };
        let answer = point.check(&design, constrained)
            .and_then(|()| point.check_domain(&design, constrained))
            .and_then(|()| interp::evaluate_signals(&design, law, &point));
        if let Ok(values) = answer {
            prop_assert!(point.u_min < 0.0 && point.u_max > 0.0 && point.p1 > 0.0 && point.p2 > 0.0);
            prop_assert!(point.u > point.u_min && point.u < point.u_max);
            prop_assert!(point.k.iter().all(|&k| k > 0.0));
            if constrained {
                prop_assert!(bounds[0] < point.x[0] && point.x[0] < bounds[1]);
                prop_assert!(bounds[0] < point.y_d[0] && point.y_d[0] < bounds[1] && delta > 0.0);
            }
            let all = values.phi.iter().chain(&values.eta).chain(&values.eta_dot)
                .chain([&values.rho, &values.u_c, &values.v, &values.v_dot]);
            for v in all {
                prop_assert!(v.is_finite());
            }
        }
    }
}

#[test]
fn a_design_that_outgrows_the_node_limit_says_how_far_it_got() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../specs/sixth_order.toml"
    ))
    .expect("the sixth-order spec");
    let spec =
        backstep_design::Spec::from_toml(&text, "sixth_order.toml", proc_macro2::Span::call_site())
            .expect("parses");
    let mut model = backstep_design::Model::from_spec(&spec).expect("checks");
    let limit = model.graph().len() + 300;
    model.graph_mut().set_node_limit(limit);
    match Design::new(model) {
        Err(backstep_design::DesignError::TooLarge {
            step,
            order,
            limit: reported,
            estimate,
            law,
            ..
        }) => {
            assert_eq!(reported, limit);
            assert_eq!(order, 6);
            assert!((1..=6).contains(&step), "step {step}");
            assert_eq!(law, "tracking");
            assert!(
                estimate > limit as f64,
                "the estimate {estimate} exceeds the limit"
            );
        }
        other => panic!(
            "expected the design to stop at its node limit, got {:?}",
            other.err()
        ),
    }
    // The message says what to do.
    let message = backstep_design::DesignError::TooLarge {
        plant: "P".into(),
        law: "tracking",
        step: 3,
        order: 6,
        limit: 10,
        estimate: 1e9,
    }
    .to_string();
    assert!(message.contains("reduce the order"), "{message}");
}

#[test]
fn constants_near_the_range_of_f64_design_correctly() {
    // Found by the property tests: 2^1023 is finite, but the design's derivatives multiply
    // it by 2 (and (2 x2)^1023 by 1023). Folding those products into one constant overflowed
    // to infinity; now they stay nested and the law is computed in the order written. Each
    // designs, and agrees with the oracle.
    for (f1, f2) in [
        (
            "x1",
            "((2.0).powi(1023).powi(1)) / (2.0 + ((3) / (2.0 + (x2).sin())).sin())",
        ),
        ("x1", "((x2 + x2)).powi(1023)"),
        ("(((a + a)).powi(-2).powi(1023)).sin()", "x1"),
    ] {
        let text = spec_text(f1, f2);
        let design = limits::with_design_stack(|| design_from_toml(&text, "hostile.toml"))
            .unwrap_or_else(|e| panic!("{f1}, {f2}: {e}"));
        for x in [[0.0, 0.0], [0.3, -0.2], [0.1, 0.05]] {
            check_against_oracle(&design, &text, x, 0.1).unwrap_or_else(|e| panic!("{f2}: {e}"));
        }
    }
}

/// A power whose exponent folds to 2^20 (1024 twice): Taylor mode's derivatives of a^p go
/// through p a^(p-1) one order at a time, never down p - 1, p - 2, …, so the design finishes
/// (or refuses) instead of recursing a million levels deep. Proptest found the descent.
#[test]
fn folded_powers_design_without_a_deep_recursion() {
    for f1 in [
        "(x1).powi(1024).powi(1024)",
        "(x1 + 0.5).powi(1024).powi(-1024)",
    ] {
        run_case(f1, "x1 * x2", false, [0.3, -0.2]).unwrap_or_else(|e| panic!("{f1}: {e}"));
    }
}
