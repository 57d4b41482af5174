//! `backstep fmu`: the FMU written where `--out` says (or the default), what it says it wrote,
//! the sources alone with `--sources-only`, and every refusal writing nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn backstep(args: &[&str]) -> Output {
    common::run_in(&root(), args, "")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8(bytes.to_vec()).expect("utf-8")
}

/// A scenario of `spec` (a path under the repository) with a constant reference, x0 and
/// `[run]` as given, written into `dir` as `name`.
fn scenario_file(dir: &Path, name: &str, spec: &str, x0: &str, run: &str) -> PathBuf {
    let path = dir.join(name);
    let spec = root().join(spec);
    std::fs::write(
        &path,
        format!(
            "spec = \"{}\"\ngains = [2.0, 2.0, 2.0]\nx0 = [{x0}]\n[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n[reference]\nkind = \"constant\"\nvalue = 0.2\n[run]\n{run}\n",
            spec.display()
        ),
    )
    .expect("the scenario writes");
    path
}

/// `backstep fmu` of a scenario that must be refused: the message says `needle`, and no FMU
/// is written.
fn refused(scenario: &Path, needle: &str) {
    let out = scenario.with_extension("fmu");
    let output = backstep(&[
        "fmu",
        &scenario.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!output.status.success());
    let said = text(&output.stderr);
    assert!(said.contains(needle), "{said}");
    assert!(!out.exists());
}

#[test]
fn fmu_writes_the_controller_and_the_plant_for_both_versions() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    for fmi in ["2", "3"] {
        for plant in [false, true] {
            let out = dir.path().join(format!("fmi{fmi}_{plant}.fmu"));
            let out_arg = out.display().to_string();
            let mut args = vec![
                "fmu",
                "scenarios/paper_tracking.toml",
                "--fmi",
                fmi,
                "--out",
                &out_arg,
            ];
            if plant {
                args.push("--plant");
            }
            let output = backstep(&args);
            assert!(output.status.success(), "{}", text(&output.stderr));
            let said = text(&output.stdout);
            let role = if plant {
                "paper_plant"
            } else {
                "paper_controller"
            };
            assert!(
                said.contains(&format!("FMI {fmi}.0, model identifier {role}")),
                "{said}"
            );
            assert!(
                std::fs::metadata(&out).is_ok_and(|m| m.len() > 1000),
                "{said}"
            );
        }
    }
}

#[test]
fn fmu_writes_the_sources_alone_when_asked() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let out = dir.path().join("sources.fmu");
    let output = backstep(&[
        "fmu",
        "scenarios/paper_adaptive.toml",
        "--sources-only",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        text(&output.stdout).contains("4 files, sources only"),
        "{}",
        text(&output.stdout)
    );
}

#[test]
fn fmu_refuses_a_version_the_standard_has_not() {
    let output = backstep(&["fmu", "scenarios/paper_tracking.toml", "--fmi", "4"]);
    assert!(!output.status.success());
    assert!(
        text(&output.stderr).contains("--fmi"),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn fmu_refuses_a_scenario_without_its_sample_period_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let run = "t_end = 1.0\nsemantics = \"continuous\"";
    let scenario = scenario_file(
        dir.path(),
        "continuous.toml",
        "specs/paper.toml",
        "[0.0, 0.0]",
        run,
    );
    refused(
        &scenario,
        "continuous.toml: the FMU is the sampled controller and needs its sample period and command bound: give [run] ts and xi",
    );
}

#[test]
fn fmu_refuses_a_block_plants_scenario_with_what_is_built() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let run = "t_end = 1.0\nsemantics = \"sampled\"\nts = 0.001\nxi = 10.0";
    let scenario = scenario_file(
        dir.path(),
        "arm.toml",
        "specs/block/arm2.toml",
        "[0.0, 0.0, 0.0, 0.0]",
        run,
    );
    refused(
        &scenario,
        "`backstep simulate`, `explore` and `tune` take it",
    );
}
