//! The FMUs through a second importer, the `fmi` crate: a closed loop of the controller FMU
//! and the plant FMU, stepped at the sample period, is `backstep simulate`'s sampled run of
//! the same scenario at every sample (the studio's, in process), for both FMI versions.
//! Built with `--features fmi-crate` (CI does; the crate's bindings need libclang).

#![cfg(feature = "fmi-crate")]

mod support;

use backstep_fmu::{FmiVersion, FmuRole};
use backstep_studio::{Silent, simulate};
use support::cosimulation;

/// Agreement to 1e-9, relative above 1: u_c is divided by h(u), which near the actuator's
/// bound is small and scales both runs' rounding alike.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

/// The loop of the scenario's two FMUs against its simulated first run.
fn agrees(name: &str, edit: impl Fn(String) -> String) {
    let scenario = support::scenario(name, edit);
    let simulation = simulate(&scenario, &Silent).expect("the scenario simulates");
    let records = &simulation.runs[0].run.trace.records;
    let dir = tempfile::tempdir().expect("a scratch directory");
    for version in [FmiVersion::Two, FmiVersion::Three] {
        let controller = support::export(&scenario, dir.path(), version, FmuRole::Controller);
        let plant = support::export(&scenario, dir.path(), version, FmuRole::Plant);
        // The last record is the run's end, after the last sample's step.
        let steps = records.len() - 1;
        let run =
            cosimulation::run(&controller, &plant, steps).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(run.rows.len(), steps);
        for (row, record) in run.rows.iter().zip(records) {
            let mut expected = vec![record.t];
            expected.extend(&record.x);
            expected.extend([record.u, record.u_c]);
            assert_eq!(
                row.len(),
                expected.len(),
                "{name}: the columns t, x, u, u_c"
            );
            assert_eq!(row[0], expected[0], "{name}: the sample times are k Ts");
            for (got, want) in row.iter().zip(&expected) {
                assert!(
                    close(*got, *want),
                    "{name} (FMI {}): at t = {}: {row:?} against {expected:?}",
                    version.number(),
                    row[0]
                );
            }
        }
    }
}

#[test]
fn the_papers_tracking_loop_of_two_fmus_is_the_simulated_one() {
    agrees("paper_tracking", |text| text);
}

#[test]
fn the_barrier_loop_of_two_fmus_is_the_simulated_one() {
    agrees("paper_varying_bounds", |text| text);
}

#[test]
fn the_adaptive_loop_of_two_fmus_is_the_simulated_one() {
    agrees("paper_adaptive", |text| text);
}

#[test]
fn the_filter_semantics_loop_of_two_fmus_is_the_simulated_one() {
    agrees("paper_adaptive", |text| {
        text.replace(
            "semantics = \"sampled\"",
            "semantics = \"sampled\"\nactuator = \"filter\"",
        )
    });
}
