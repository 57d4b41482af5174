//! The generated code and the interpreter against the independent CasADi fixtures.

mod common;

use backstep_design::LawKind;
use backstep_eval::{evaluate_known_signals, evaluate_signals};

/// The tolerance the issue sets: every signal to 1e-10 relative.
const TOLERANCE: f64 = 1e-10;

#[test]
fn every_spec_has_a_fixture_and_a_generated_plant() {
    let mut stems: Vec<String> = std::fs::read_dir(common::root().join("specs"))
        .expect("specs/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    stems.sort();
    let mut listed = common::SPEC_STEMS.to_vec();
    listed.sort_unstable();
    assert_eq!(
        stems, listed,
        "add the new spec to tests/common/mod.rs and regenerate the fixtures"
    );
    for stem in common::SPEC_STEMS {
        let fixture = common::fixture(stem);
        assert_eq!(fixture.spec, format!("specs/{stem}.toml"));
        assert!(fixture.generator.starts_with("casadi "));
        assert!(fixture.points.len() >= 10, "{stem}: too few fixture points");
        assert!(
            fixture.constrained_points.len() >= 10,
            "{stem}: too few constrained fixture points"
        );
        // Both sides of the barrier's branch, and the branch point itself, are covered.
        let side = |p: &backstep_eval::Point| (p.x[0] - p.y_d[0]).partial_cmp(&0.0);
        for want in [
            std::cmp::Ordering::Less,
            std::cmp::Ordering::Equal,
            std::cmp::Ordering::Greater,
        ] {
            assert!(
                fixture
                    .constrained_points
                    .iter()
                    .any(|fp| side(&fp.point) == Some(want)),
                "{stem}: no point with phi_1 {want:?} 0"
            );
        }
    }
}

#[test]
fn generated_laws_match_casadi() {
    for_each_plant!(|plant, stem| {
        common::assert_generated_laws_match_fixture(&plant, stem, TOLERANCE);
    });
}

#[test]
fn interpreter_matches_casadi() {
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        for (i, fp) in common::fixture(stem).points.iter().enumerate() {
            // An adaptive spec's `points` are its known law's, at the nominal values.
            if !design.is_adaptive() {
                fp.point
                    .check(&design, false)
                    .expect("fixture point fits the design");
            }
            let got = evaluate_known_signals(&design, LawKind::Tracking, &fp.point)
                .expect("interpreter evaluates");
            common::assert_signals_close(
                &format!("{stem} point {i} (interpreter)"),
                &got,
                &fp.tracking,
                TOLERANCE,
            );
        }
    }
}

#[test]
fn interpreter_matches_casadi_in_the_constrained_mode() {
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        for (i, fp) in common::fixture(stem).constrained_points.iter().enumerate() {
            if !design.is_adaptive() {
                fp.point
                    .check(&design, true)
                    .expect("fixture point fits the design");
            }
            let got = evaluate_known_signals(&design, LawKind::Constrained, &fp.point)
                .expect("interpreter evaluates");
            common::assert_signals_close(
                &format!("{stem} constrained point {i} (interpreter)"),
                &got,
                &fp.constrained,
                TOLERANCE,
            );
        }
    }
}

/// The adaptive laws (tuning functions) against CasADi's derivation from adaptive.md's
/// formulas, every signal and theta_hat' to 1e-10, both laws, at points with Gamma > 0 and
/// with one estimate held (Gamma_1 = 0).
#[test]
fn the_adaptive_laws_match_casadi() {
    let mut adaptive_specs = 0;
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        let fixture = common::fixture(stem);
        assert_eq!(
            design.is_adaptive(),
            !fixture.adaptive_points.is_empty(),
            "{stem}: an adaptive spec's fixture has adaptive points, and only its"
        );
        if !design.is_adaptive() {
            continue;
        }
        adaptive_specs += 1;
        assert!(
            fixture.adaptive_points.len() >= 10 && fixture.adaptive_constrained_points.len() >= 10
        );
        let points = fixture
            .adaptive_points
            .iter()
            .map(|fp| (LawKind::Tracking, &fp.point, &fp.tracking))
            .chain(
                fixture
                    .adaptive_constrained_points
                    .iter()
                    .map(|fp| (LawKind::Constrained, &fp.point, &fp.constrained)),
            );
        for (i, (law, point, want)) in points.enumerate() {
            point
                .check(&design, law == LawKind::Constrained)
                .and_then(|()| point.check_domain(&design, law == LawKind::Constrained))
                .expect("fixture point fits the design");
            let got = evaluate_signals(&design, law, point).expect("interpreter evaluates");
            let what = format!("{stem} adaptive {law} point {i}");
            common::assert_signals_close(&what, &got, want, TOLERANCE);
            let (got, want) = (
                got.theta_hat_dot.expect("an adaptive law's update"),
                want.theta_hat_dot.clone().expect("the fixture's update"),
            );
            assert_eq!(got.len(), want.len(), "{what}");
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (g - w).abs() <= TOLERANCE * w.abs().max(1.0),
                    "{what}: theta_hat_dot_{} = {g:e}, CasADi {w:e}",
                    k + 1
                );
            }
        }
    }
    assert!(adaptive_specs >= 1, "no adaptive spec in specs/");
}

/// The targets are the paper plant's counts (73 and 183, which the fixture
/// generator reproduces); every spec is held to CasADi's count in both modes.
#[test]
fn uc_needs_no_more_operations_than_casadi_after_cse() {
    let count =
        |body: backstep_design::Schedule| body.operations_of("u_c").expect("u_c is reported");
    for stem in common::SPEC_STEMS {
        let design = common::design(stem);
        let fixture = common::fixture(stem);
        let tracking = count(backstep_design::law_schedule(
            &design,
            backstep_design::LawKind::Tracking,
        ));
        let constrained = count(backstep_design::law_schedule(
            &design,
            backstep_design::LawKind::Constrained,
        ));
        assert!(
            tracking <= fixture.casadi_uc_operations,
            "{stem}: tracking u_c takes {tracking}, CasADi {}",
            fixture.casadi_uc_operations
        );
        assert!(
            constrained <= fixture.casadi_constrained_uc_operations,
            "{stem}: constrained u_c takes {constrained}, CasADi {}",
            fixture.casadi_constrained_uc_operations
        );
    }
    assert_eq!(
        common::fixture("paper").casadi_uc_operations,
        73,
        "the issue's CasADi figure for tracking"
    );
    assert_eq!(
        common::fixture("paper").casadi_constrained_uc_operations,
        183,
        "the issue's CasADi figure for the barrier law"
    );
}
