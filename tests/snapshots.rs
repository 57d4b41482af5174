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

/// A block plant's code (several inputs, docs/mimo.md): the arm in mass-matrix form, its
/// solves with their run-time pivots, for a reviewer to read beside `docs/mimo.md`, in Rust
/// and in C; and the block specs' Rust and C printed the same on 1, 2 and 8 threads.
#[test]
fn generated_code_of_a_block_spec() {
    let design = |stem: &str| {
        let path = common::root().join(format!("specs/block/{stem}.toml"));
        let text = std::fs::read_to_string(&path).expect("spec");
        backstep_design::design_from_toml(&text, &format!("specs/block/{stem}.toml"))
            .expect("designs")
    };
    let code = backstep_design::expand_to_string(&design("arm2")).expect("generated code parses");
    insta::assert_snapshot!("expand_block_arm2", code);
    let header = backstep_design::CHeader {
        dynamics: Vec::new(),
        version: "0.1.0".to_owned(),
    };
    let c = backstep_design::expand_to_c(&design("arm2"), &header).expect("prints as C");
    insta::assert_snapshot!("c_block_arm2_header", c.header);
    insta::assert_snapshot!("c_block_arm2_source", c.source);
    let both = |stem: &str| {
        let rust = backstep_design::expand_to_string(&design(stem)).expect("parses");
        let c = backstep_design::expand_to_c(&design(stem), &header).expect("prints as C");
        (rust, c.header, c.source)
    };
    for stem in ["arm2", "ship3", "coupled2"] {
        let first = backstep_design::internals::with_threads(1, || both(stem));
        for threads in [2, 8] {
            let again = backstep_design::internals::with_threads(threads, || both(stem));
            assert!(
                again == first,
                "{stem}: {threads} threads print differently"
            );
        }
    }
}

#[test]
fn generation_is_deterministic() {
    // The backends schedule a design's functions on every core, so a machine of another
    // size prints them on another number of threads, in another interleaving: each spec is
    // designed twice, and printed (the Rust and the C) on 1 thread, then on 2 and 8, and
    // every output must be the first's.
    let header = backstep_design::CHeader {
        dynamics: Vec::new(),
        version: "0.1.0".to_owned(),
    };
    let expand = |design: &backstep_design::Design, threads: usize| {
        backstep_design::internals::with_threads(threads, || {
            let rust = backstep_design::expand_to_string(design).expect("parses");
            let c = backstep_design::expand_to_c(design, &header).expect("prints as C");
            (rust, c.header, c.source)
        })
    };
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        let first = expand(&design, 1);
        assert!(
            expand(&common::design(stem), 1) == first,
            "{stem}: two designs print differently"
        );
        for threads in [2, 8] {
            assert!(
                expand(&design, threads) == first,
                "{stem}: the expansion on {threads} threads differs from the one on 1"
            );
        }
    }
}

/// `backstep expand` splices each body's text into the items prettyplease formats
/// (`emit::format`): its output must be prettyplease's of the whole file, byte for byte, the
/// oracle being the expansion's tokens parsed and formatted whole. Every spec, in both float
/// types, and a plant whose long names make long statements: those, and the conditionals of
/// every law's actuator terms, go through prettyplease at the body's depth.
#[test]
fn expand_formats_as_prettyplease_does() {
    let long_names = r#"
        name = "LongNames"
        states = ["position_of_the_cart_in_metres", "velocity_of_the_cart_in_metres_a_second"]
        input = "force_on_the_cart_in_newtons"
        [params]
        coefficient_of_viscous_friction_of_the_cart = 0.25
        coefficient_of_the_spring_restoring_the_cart = 1.5
        [dynamics]
        position_of_the_cart_in_metres = "velocity_of_the_cart_in_metres_a_second"
        velocity_of_the_cart_in_metres_a_second = "-coefficient_of_viscous_friction_of_the_cart * velocity_of_the_cart_in_metres_a_second.tanh() - coefficient_of_the_spring_restoring_the_cart * position_of_the_cart_in_metres.sin() * (1.0 + position_of_the_cart_in_metres.powi(2)) + force_on_the_cart_in_newtons"
    "#;
    let mut specs: Vec<(String, String)> = common::SPEC_STEMS
        .iter()
        .map(|stem| {
            let path = common::root().join("specs").join(format!("{stem}.toml"));
            let text = std::fs::read_to_string(&path).expect("a spec");
            (format!("specs/{stem}.toml"), text)
        })
        .collect();
    specs.push(("long_names.toml".into(), long_names.into()));
    let mut slow_statements = 0;
    for (path, text) in &specs {
        for prefix in ["", "float = \"f32\"\n"] {
            let design = backstep_design::design_from_toml(&format!("{prefix}{text}"), path)
                .unwrap_or_else(|e| panic!("{path}: {e}"));
            let spliced = backstep_design::expand_to_string(&design).expect("formats");
            let whole =
                backstep_design::format_tokens(backstep_design::internals::standalone(&design))
                    .expect("parses");
            assert!(
                spliced == whole,
                "{path} {prefix}: the spliced code is not prettyplease's"
            );
            slow_statements += whole
                .lines()
                .filter(|l| l.starts_with("        let ") && (l.len() > 89 || l.contains('{')))
                .count();
        }
    }
    // The long plant's statements are long and its conditionals many: the other path ran.
    assert!(
        slow_statements > 100,
        "{slow_statements} statements took the formatter's path"
    );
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
        let files = backstep_design::expand_to_c(&design, &header).expect("prints as C");
        insta::assert_snapshot!(format!("c_paper_{float}_header"), files.header);
        insta::assert_snapshot!(format!("c_paper_{float}_source"), files.source);
    }
}
