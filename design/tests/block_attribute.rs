//! The attribute's block form (`levels`, a list of inputs, `mass` with `mass_level`): each
//! refusal of docs/mimo.md, and the plant it reads (the spans are `tests/ui/block_*.rs`'s).

use backstep_design::internals::parse_attribute;
use proc_macro2::TokenStream;

/// Every message the attribute and the design report for `args` on a plant struct.
fn messages(args: TokenStream) -> Vec<String> {
    let item: syn::ItemStruct = syn::parse_quote!(
        pub struct Pair {
            pub a: f64,
        }
    );
    let result = parse_attribute(args, &item, None)
        .and_then(|parsed| backstep_design::design_from_spec(&parsed.spec).map(|_| ()));
    match result {
        Ok(()) => Vec::new(),
        Err(error) => error.into_iter().map(|e| e.to_string()).collect(),
    }
}

fn refused(args: TokenStream, wanted: &[&str]) {
    let all = messages(args.clone()).join("\n");
    assert!(!all.is_empty(), "refused: {args}");
    for want in wanted {
        assert!(all.contains(want), "wanted {want:?} in:\n{all}");
    }
}

const DYNAMICS: &str =
    "x1 = a * x1.sin() + w1 + 0.5 * w2, x2 = -0.3 * w1 + w2, w1 = u1, w2 = x1 * u2";

fn with(keys: &str) -> TokenStream {
    format!("{keys}, {DYNAMICS}").parse().expect("tokens")
}

#[test]
fn the_block_form_designs() {
    assert_eq!(
        messages(with("levels = [[x1, x2], [w1, w2]], input = [u1, u2]")),
        Vec::<String>::new()
    );
    let mass = "levels = [[x1, x2], [w1, w2]], input = [u1, u2], mass = [[2.0, a], [a, 3.0]], mass_level = 2";
    assert_eq!(messages(with(mass)), Vec::<String>::new());
    let free = "levels = [[x1, x2], [w1, w2]], input = [u1, u2], unbounded = [x2]";
    assert_eq!(messages(with(free)), Vec::<String>::new());
}

#[test]
fn every_block_refusal_of_the_attribute() {
    refused(
        with("levels = [[x1, x2], [w1]], input = [u1, u2]"),
        &["level 2 has 1 states but level 1 has 2"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2, u3]"),
        &["3 inputs are named, but each level has 2 states"],
    );
    refused(
        with("input = [u1, u2]"),
        &["lists its states level by level"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], states = [x1, x2, w1, w2], input = [u1, u2]"),
        &["give the states once"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2], mass = [[1.0, 0.0], [0.0, 1.0]]"),
        &["`mass` needs `mass_level`"],
    );
    refused(
        with(
            "levels = [[x1, x2], [w1, w2]], input = [u1, u2], mass = [[1.0, 0.0], [0.0, 1.0]], mass_level = 3",
        ),
        &["names no level of the plant, which has 2"],
    );
    refused(
        with(
            "levels = [[x1, x2], [w1, w2]], input = [u1, u2], mass = [[1.0, 0.0]], mass_level = 2",
        ),
        &["a mass matrix is square"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2], unbounded = x2"),
        &["`unbounded` takes a list of output names"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2], unbounded = [w2]"),
        &[
            "`w2` is a state of a later level, not an output",
            "`x1`, `x2`",
        ],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2], unbounded = [x2, x1]"),
        &["every output is listed"],
    );
    refused(
        "x1 = x2, x2 = u, input = u, unbounded = [x1]"
            .parse()
            .expect("tokens"),
        &["a plant of one input has one output"],
    );
    refused(
        with("levels = [[x1, x2], [w1, w2]], input = [u1, u2], unknown = [a]"),
        &["the adaptive laws take one input"],
    );
    refused(
        "levels = [[x1, x2], [w1, w2]], input = [u1, u2], x1 = u1 + w1, x2 = w2, w1 = u1, w2 = u2"
            .parse()
            .expect("tokens"),
        &["depend on the input u1", "block strict-feedback"],
    );
    refused(
        "levels = [[x1, x2], [w1, w2]], input = [u1, u2], x1 = w1 + w2, x2 = w1 + w2, w1 = u1, w2 = u2"
            .parse()
            .expect("tokens"),
        &["G_1 is identically singular"],
    );
}
