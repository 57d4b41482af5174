//! Bad specs give errors, never panics: random right-hand sides through the whole pipeline.

use proptest::prelude::*;

/// Tokens a user might type, valid and not, in any order.
fn token() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "x1",
        "x2",
        "x3",
        "u",
        "a",
        "q",
        "+",
        "-",
        "*",
        "/",
        "(",
        ")",
        "1.0",
        "0.0",
        "2",
        "-1",
        ".powi(2)",
        ".powi(-3)",
        ".powf(1.5)",
        ".powf(a)",
        ".sqrt()",
        ".ln()",
        ".exp()",
        ".sin()",
        ".tanh()",
        ".abs()",
        ".max(1.0)",
        "%",
        "==",
        "&&",
        "x1.foo()",
        "1e308",
        "1e-320",
        "f(x1)",
        "[x1]",
        "\"s\"",
        "'c'",
        "if",
        "{",
        "}",
    ])
}

fn expression() -> impl Strategy<Value = String> {
    prop::collection::vec(token(), 1..12).prop_map(|tokens| tokens.join(" "))
}

/// Syntactically valid expressions over the spec grammar, with some names and methods that
/// the checks must reject: these reach lowering, the structure checks, the design and emission.
fn valid_syntax() -> impl Strategy<Value = String> {
    grammar(
        vec![
            "x1", "x2", "x3", "u", "a", "q", "1.0", "0.5", "2.0", "-1.0", "0.0",
        ],
        vec!["sin", "cos", "tanh", "exp", "sqrt", "ln", "tan", "abs"],
    )
}

/// Only known names, smooth functions defined everywhere, and non-zero constants: most of
/// these plants pass every check.
fn well_formed() -> impl Strategy<Value = String> {
    grammar(
        vec!["x1", "x2", "x3", "u", "a", "1.0", "0.5", "2.0", "-1.0"],
        vec!["sin", "cos", "tanh", "exp"],
    )
}

fn grammar(
    leaves: Vec<&'static str>,
    functions: Vec<&'static str>,
) -> impl Strategy<Value = String> {
    let leaf = prop::sample::select(leaves).prop_map(str::to_owned);
    leaf.prop_recursive(4, 24, 2, move |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*", "/"]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
            inner.clone().prop_map(|a| format!("-({a})")),
            (inner.clone(), prop::sample::select(functions.clone()))
                .prop_map(|(a, f)| format!("({a}).{f}()")),
            (inner.clone(), 1i32..4).prop_map(|(a, k)| format!("({a}).powi({k})")),
            inner.prop_map(|a| format!("({a}).powf(1.5)")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn random_valid_syntax_never_panics(x1 in valid_syntax(), x2 in valid_syntax(), x3 in valid_syntax()) {
        let spec = format!(
            "name = \"P\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninput = \"u\"\n[params]\na = 0.5\n[dynamics]\nx1 = {x1:?}\nx2 = {x2:?}\nx3 = {x3:?}\n"
        );
        if let Ok(design) = backstep_design::design_from_toml(&spec, "random.toml") {
            prop_assert!(backstep_design::expand_to_string(&design).is_ok());
        }
    }

    /// The same grammar, with x_{i+1} added to each right-hand side, so that many of the
    /// plants are strict-feedback and the whole design and emission run on them.
    #[test]
    fn random_strict_feedback_plants_design_and_emit(f1 in well_formed(), f2 in well_formed(), f3 in well_formed()) {
        let spec = format!(
            "name = \"P\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninput = \"u\"\n[params]\na = 0.5\n[dynamics]\nx1 = \"{} + x2\"\nx2 = \"{} + x3\"\nx3 = \"{} + u\"\n",
            f1.replace('u', "x1").replace("x2", "x1").replace("x3", "x1"),
            f2.replace('u', "x2").replace("x3", "x2"),
            f3.replace('u', "x3"),
        );
        match backstep_design::design_from_toml(&spec, "random.toml") {
            Ok(design) => prop_assert!(backstep_design::expand_to_string(&design).is_ok()),
            Err(error) => prop_assert!(error.to_string().starts_with("random.toml: ")),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn random_dynamics_never_panic(x1 in expression(), x2 in expression(), x3 in expression()) {
        let spec = format!(
            "name = \"P\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninput = \"u\"\n[params]\na = 0.5\n[dynamics]\nx1 = {x1:?}\nx2 = {x2:?}\nx3 = {x3:?}\n"
        );
        match backstep_design::design_from_toml(&spec, "random.toml") {
            Ok(design) => {
                // A design that passes the checks also emits and formats.
                prop_assert!(backstep_design::expand_to_string(&design).is_ok());
            }
            Err(error) => {
                let message = error.to_string();
                prop_assert!(message.starts_with("random.toml: "), "errors name the file: {message}");
            }
        }
    }
}
