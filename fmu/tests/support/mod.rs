//! What the FMU tests share: the repository's scenarios, loaded to record every sample, and
//! their FMUs exported into a scratch directory.

#![allow(dead_code)]

#[cfg(feature = "fmi-crate")]
pub mod cosimulation;

use backstep_fmu::{FmiVersion, FmuOptions, FmuRole, export_fmu};
use backstep_studio::Scenario;
use std::path::{Path, PathBuf};

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scenario of `scenarios/`, its trace keeping every sample, with `edit` applied to its text.
pub fn scenario(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let path = root().join("scenarios").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).expect("the scenario reads");
    let text = edit(text.replace("[run]\n", "[run]\nrecord_every = 1\n"));
    Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Whether the scenario of `scenarios/` is a block plant's (several inputs).
pub fn is_block(name: &str) -> bool {
    let path = root().join("scenarios").join(format!("{name}.toml"));
    matches!(
        backstep_studio::AnyScenario::load(&path),
        Ok(backstep_studio::AnyScenario::Block(_))
    )
}

/// The scenario's FMU of `role` in `dir`.
pub fn export(scenario: &Scenario, dir: &Path, version: FmiVersion, role: FmuRole) -> PathBuf {
    let name = format!("{}_{role:?}_{}.fmu", scenario.stem(), version.number());
    let out = dir.join(name);
    let options = FmuOptions {
        version,
        role,
        sources_only: false,
    };
    export_fmu(scenario, &options, &out).unwrap_or_else(|e| panic!("{}: {e}", scenario.stem()));
    out
}
