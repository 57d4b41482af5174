//! insta snapshots of the formatted generated code of every spec.
//!
//! Review a change with `cargo insta review` (or `INSTA_UPDATE=always cargo test --test
//! snapshots` and read the diff of `tests/snapshots/`); see the README.

mod common;

#[test]
fn generated_code_of_every_spec() {
    for stem in common::SPEC_STEMS {
        let code = backstep_design::expand_to_string(&common::design(stem))
            .expect("generated code parses");
        insta::assert_snapshot!(format!("expand_{stem}"), code);
    }
}

#[test]
fn generation_is_deterministic() {
    for stem in common::SPEC_STEMS {
        let first = backstep_design::expand_to_string(&common::design(stem)).expect("parses");
        let second = backstep_design::expand_to_string(&common::design(stem)).expect("parses");
        assert_eq!(first, second, "{stem}: two expansions differ");
    }
}
