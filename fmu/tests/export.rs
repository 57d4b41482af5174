//! The export itself: one scenario gives one file, the sources compile clean under the
//! strictest warnings for every scenario of the repository, and every refusal writes nothing.

mod support;

use backstep_fmu::{FmiVersion, FmuError, FmuOptions, FmuRole, export_fmu};
use backstep_studio::Scenario;
use std::io::Read;
use std::path::Path;
use std::process::Command;

/// The C backend's strict flags (tests/c_backend.rs), and the ones a firmware team adds.
const STRICT: [&str; 11] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wdouble-promotion",
    "-Wfloat-conversion",
    "-Wconversion",
    "-Wshadow",
    "-Wmissing-prototypes",
    "-Werror",
    "-O2",
];

fn options(version: FmiVersion, role: FmuRole, sources_only: bool) -> FmuOptions {
    FmuOptions {
        version,
        role,
        sources_only,
    }
}

/// The archive's files, by name.
fn entries(fmu: &Path) -> Vec<(String, Vec<u8>)> {
    let file = std::fs::File::open(fmu).expect("the FMU opens");
    let mut archive = zip::ZipArchive::new(file).expect("the FMU is a zip archive");
    (0..archive.len())
        .map(|i| {
            let mut entry = archive.by_index(i).expect("an entry reads");
            let mut bytes = Vec::new();
            entry
                .read_to_end(&mut bytes)
                .expect("an entry's bytes read");
            (entry.name().expect("a name").to_string(), bytes)
        })
        .collect()
}

#[test]
fn one_scenario_gives_one_fmu_byte_for_byte() {
    let scenario = support::scenario("paper_adaptive_bounds", |t| t);
    let dir = tempfile::tempdir().expect("a scratch directory");
    for version in [FmiVersion::Two, FmiVersion::Three] {
        for role in [FmuRole::Controller, FmuRole::Plant] {
            let (a, b) = (dir.path().join("a.fmu"), dir.path().join("b.fmu"));
            export_fmu(&scenario, &options(version, role, false), &a).expect("exports");
            export_fmu(&scenario, &options(version, role, false), &b).expect("exports");
            assert_eq!(
                std::fs::read(&a).ok(),
                std::fs::read(&b).ok(),
                "{version:?} {role:?}"
            );
        }
    }
}

#[test]
fn an_fmu_holds_its_description_sources_and_binary() {
    let scenario = support::scenario("paper_tracking", |t| t);
    let dir = tempfile::tempdir().expect("a scratch directory");
    let out = dir.path().join("law.fmu");
    let exported = export_fmu(
        &scenario,
        &options(FmiVersion::Three, FmuRole::Controller, false),
        &out,
    )
    .expect("exports");
    let names: Vec<String> = entries(&out).into_iter().map(|(name, _)| name).collect();
    assert_eq!(names, exported.files);
    for wanted in [
        "modelDescription.xml",
        "sources/fmu.c",
        "sources/paper.c",
        "sources/paper.h",
        "sources/buildDescription.xml",
    ] {
        assert!(names.iter().any(|n| n == wanted), "{wanted} in {names:?}");
    }
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("binaries/") && n.ends_with("/paper_controller.so")),
        "{names:?}"
    );
    let sources_only = dir.path().join("sources.fmu");
    export_fmu(
        &scenario,
        &options(FmiVersion::Two, FmuRole::Controller, true),
        &sources_only,
    )
    .expect("exports");
    let names: Vec<String> = entries(&sources_only)
        .into_iter()
        .map(|(name, _)| name)
        .collect();
    assert!(
        !names.iter().any(|n| n.starts_with("binaries/")),
        "{names:?}"
    );
    assert!(names.iter().any(|n| n == "sources/fmu.c"), "{names:?}");
}

/// Every scenario of the repository, in both semantics, both versions and both roles:
/// `fmu.c` compiles under the strict flags with every warning an error.
#[test]
fn the_sources_compile_clean_under_the_strictest_warnings() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let include = support::root().join("fmu/include");
    let scenarios = std::fs::read_dir(support::root().join("scenarios")).expect("scenarios/ lists");
    let mut compiled = 0;
    let mut distinct = std::collections::HashSet::new();
    for entry in scenarios {
        let path = entry.expect("an entry").path();
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_owned();
        // A block plant's scenario has no FMU yet; the export refuses it (its own test).
        if support::is_block(&stem) {
            continue;
        }
        for filter in [false, true] {
            let scenario = support::scenario(&stem, |text| {
                if filter {
                    text.replace(
                        "semantics = \"sampled\"",
                        "semantics = \"sampled\"\nactuator = \"filter\"",
                    )
                } else {
                    text
                }
            });
            for version in [FmiVersion::Two, FmiVersion::Three] {
                for role in [FmuRole::Controller, FmuRole::Plant] {
                    let out = dir.path().join("sources.fmu");
                    export_fmu(&scenario, &options(version, role, true), &out).expect("exports");
                    let sources = dir.path().join("sources");
                    let files: Vec<(String, Vec<u8>)> = (entries(&out).into_iter())
                        .filter_map(|(name, bytes)| {
                            Some((name.strip_prefix("sources/")?.to_owned(), bytes))
                        })
                        .collect();
                    // A scenario that differs from another only in tables the FMU does not
                    // read (`[explore]`, `[certify]`) has its sources but for its name and its
                    // GUID (a hash of its text): the same C, compiled once.
                    let unnamed: Vec<(String, String)> = (files.iter())
                        .map(|(name, bytes)| {
                            let text = String::from_utf8_lossy(bytes);
                            let kept: Vec<&str> = (text.lines())
                                .filter(|line| !line.to_ascii_lowercase().contains("guid"))
                                .collect();
                            (name.clone(), kept.join("\n").replace(&stem, "<scenario>"))
                        })
                        .collect();
                    if !distinct.insert(unnamed) {
                        continue;
                    }
                    let _ = std::fs::remove_dir_all(&sources);
                    std::fs::create_dir_all(&sources).expect("a sources directory");
                    for (file, bytes) in files {
                        std::fs::write(sources.join(file), bytes).expect("a source writes");
                    }
                    let result = Command::new("cc")
                        .current_dir(&sources)
                        .args(STRICT)
                        .arg(format!("-I{}", include.display()))
                        .args(["-c", "fmu.c", "-o", "fmu.o"])
                        .output()
                        .expect("cc runs");
                    assert!(
                        result.status.success(),
                        "{stem} (filter: {filter}, {version:?}, {role:?}):\n{}",
                        String::from_utf8_lossy(&result.stderr)
                    );
                    compiled += 1;
                }
            }
        }
    }
    // The seven of the ten single-input scenarios whose sources are distinct (the two
    // `_certify` copies and a sweep's scenario are their bases' C), each in its eight
    // configurations.
    assert!(
        compiled >= 7 * 2 * 2 * 2,
        "{compiled} configurations compiled"
    );
}

/// A scenario from `text`, its spec the repository's paper plant.
fn scenario_from(text: &str) -> Result<Scenario, String> {
    let path = support::root().join("scenarios/inline.toml");
    Scenario::from_toml(text, &path).map_err(|e| e.to_string())
}

const CONTINUOUS: &str = r#"
spec = "../specs/paper.toml"
gains = [2.0, 2.0, 2.0]
x0 = [[0.0, 0.0]]
[actuator]
u_min = -0.5
u_max = 0.75
p1 = 100.0
p2 = 0.1
[reference]
kind = "constant"
value = 0.2
[run]
t_end = 1.0
semantics = "continuous"
"#;

#[test]
fn a_scenario_without_its_sample_period_is_refused_and_nothing_is_written() {
    let scenario = scenario_from(CONTINUOUS).expect("the scenario reads");
    let dir = tempfile::tempdir().expect("a scratch directory");
    let out = dir.path().join("law.fmu");
    std::fs::write(&out, b"what was there").expect("a file writes");
    let error = export_fmu(
        &scenario,
        &options(FmiVersion::Two, FmuRole::Controller, false),
        &out,
    )
    .expect_err("no ts or xi");
    assert!(matches!(error, FmuError::NotSampled), "{error}");
    assert!(error.to_string().contains("[run] ts and xi"), "{error}");
    assert_eq!(
        std::fs::read(&out).ok().as_deref(),
        Some(&b"what was there"[..])
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).map(Iterator::count).ok(),
        Some(1),
        "no stray file"
    );
}

#[test]
fn a_directory_as_the_fmu_is_refused() {
    let scenario = support::scenario("paper_tracking", |t| t);
    let dir = tempfile::tempdir().expect("a scratch directory");
    let error = export_fmu(
        &scenario,
        &options(FmiVersion::Two, FmuRole::Controller, false),
        dir.path(),
    )
    .expect_err("a directory");
    assert!(error.to_string().contains("is a directory"), "{error}");
}

#[test]
fn a_spec_name_that_meets_one_of_the_fmus_own_is_refused_by_name() {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let spec = dir.path().join("clash.toml");
    std::fs::write(
        &spec,
        "name = \"Clash\"\nstates = [\"xi\", \"x2\"]\ninput = \"u\"\n[dynamics]\nxi = \"x2\"\nx2 = \"u\"\n",
    )
    .expect("the spec writes");
    let text = CONTINUOUS
        .replace("../specs/paper.toml", &spec.display().to_string())
        .replace(
            "semantics = \"continuous\"",
            "semantics = \"sampled\"\nts = 0.001\nxi = 100.0",
        );
    let scenario = scenario_from(&text).expect("the scenario reads");
    let out = dir.path().join("law.fmu");
    let error = export_fmu(
        &scenario,
        &options(FmiVersion::Three, FmuRole::Controller, false),
        &out,
    )
    .expect_err("two variables named xi");
    assert!(
        matches!(&error, FmuError::NameClash { name } if name == "xi"),
        "{error}"
    );
    assert!(!out.exists());
}
