//! insta snapshots of the formatted generated code of every hand-written spec and the small
//! chains (`common::SNAPSHOT_STEMS`).
//!
//! Review a change with `cargo insta review` (or `INSTA_UPDATE=always cargo test --test
//! snapshots` and read the diff of `tests/snapshots/`); see docs/verification.md.

mod common;

#[test]
fn generated_code_of_every_spec() {
    for stem in common::SNAPSHOT_STEMS {
        let code = backstep_design::expand_to_string(&common::design(stem))
            .expect("generated code parses");
        insta::assert_snapshot!(format!("expand_{stem}"), code);
    }
}

/// An adaptive spec's code: the known laws, then both adaptive laws (tuning functions) and
/// their command entry points, for a reviewer to read beside `docs/adaptive.md`.
#[test]
fn generated_code_of_an_adaptive_spec() {
    let code = backstep_design::expand_to_string(&common::design("paper_adaptive"))
        .expect("generated code parses");
    insta::assert_snapshot!("expand_paper_adaptive", code);
}

#[test]
fn generation_is_deterministic() {
    for stem in common::SPEC_STEMS {
        let first = backstep_design::expand_to_string(&common::design(stem)).expect("parses");
        let second = backstep_design::expand_to_string(&common::design(stem)).expect("parses");
        assert_eq!(first, second, "{stem}: two expansions differ");
    }
}

/// The paper's plant generated in single precision (`float = "f32"`): the same schedule as
/// the f64 code, over `f32`, its constants f32 literals and its math the f32 functions.
#[test]
fn generated_f32_code_of_the_paper_plant() {
    let path = common::root().join("specs/paper.toml");
    let text = std::fs::read_to_string(&path).expect("the paper's spec");
    let design =
        backstep_design::design_from_toml(&format!("float = \"f32\"\n{text}"), "specs/paper.toml")
            .expect("designs");
    let code = backstep_design::expand_to_string(&design).expect("generated code parses");
    insta::assert_snapshot!("expand_paper_f32", code);
}

/// The C of the paper's plant (`backstep expand --lang c`), header and source, in both float
/// types: the C a firmware engineer reviews, held byte for byte like the Rust.
#[test]
fn generated_c_of_the_paper_plant() {
    let path = common::root().join("specs/paper.toml");
    let text = std::fs::read_to_string(&path).expect("the paper's spec");
    for (float, prefix) in [("f64", ""), ("f32", "float = \"f32\"\n")] {
        let design =
            backstep_design::design_from_toml(&format!("{prefix}{text}"), "specs/paper.toml")
                .expect("designs");
        // The right-hand sides as the spec writes them, as `backstep expand` puts them in
        // the header's comment.
        let spec: toml::Table = toml::from_str(&text).expect("TOML");
        let dynamics = spec["states"]
            .as_array()
            .expect("states")
            .iter()
            .map(|s| {
                let s = s.as_str().expect("a name");
                format!("{s}' = {}", spec["dynamics"][s].as_str().expect("a string"))
            })
            .collect();
        let header = backstep_design::CHeader {
            dynamics,
            version: "0.1.0".to_owned(),
        };
        let files = backstep_design::expand_to_c(&design, &header);
        insta::assert_snapshot!(format!("c_paper_{float}_header"), files.header);
        insta::assert_snapshot!(format!("c_paper_{float}_source"), files.source);
    }
}
