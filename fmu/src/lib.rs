//! backstep's FMU exporter: a scenario's sampled controller, or its plant, as an FMI 2.0 or 3.0
//! co-simulation FMU with its C sources and this platform's binary.
//!
//! The phases, one module each: the variables read off the scenario (`variables`), the C
//! printed from them and the law's generated C (`source`), the XML (`describe`), the binary
//! (`compile`), and the archive, written whole or not at all (here). The C in `fmu/c/` ports
//! the runtime's sampled loop line for line, so that an FMU's run is `backstep simulate`'s.

mod compile;
mod describe;
mod source;
mod variables;

use backstep_design::{CHeader, Spec, design_from_spec, expand_to_c, snake_name};
use backstep_studio::Scenario;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The FMI version of an export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    Two,
    Three,
}

impl FmiVersion {
    /// The version as the model description writes it.
    pub fn number(self) -> &'static str {
        match self {
            FmiVersion::Two => "2.0",
            FmiVersion::Three => "3.0",
        }
    }

    /// The version a number names: 2 or 3.
    pub fn from_major(major: u32) -> Option<FmiVersion> {
        match major {
            2 => Some(FmiVersion::Two),
            3 => Some(FmiVersion::Three),
            _ => None,
        }
    }

    fn header(self) -> &'static str {
        match self {
            FmiVersion::Two => "fmi2Functions.h",
            FmiVersion::Three => "fmi3Functions.h",
        }
    }
}

/// What the FMU holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmuRole {
    /// The scenario's sampled controller: its law, reference, bounds, clamp and actuator
    /// semantics.
    Controller,
    /// The scenario's plant at its `[truth]`, with its actuator: the controller's partner in
    /// a closed loop of two FMUs.
    Plant,
}

/// How an FMU is exported.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FmuOptions {
    pub version: FmiVersion,
    pub role: FmuRole,
    /// Sources alone, no binary: for another platform, or a machine without a C compiler.
    pub sources_only: bool,
}

impl FmuOptions {
    /// The options as the front doors take them: the FMI version's major number (2 or 3),
    /// the plant or the controller, the sources alone or with the binary.
    pub fn from_flags(fmi: u32, plant: bool, sources_only: bool) -> Result<FmuOptions, FmuError> {
        let version = FmiVersion::from_major(fmi).ok_or(FmuError::Version { fmi })?;
        let role = if plant {
            FmuRole::Plant
        } else {
            FmuRole::Controller
        };
        Ok(FmuOptions {
            version,
            role,
            sources_only,
        })
    }
}

/// Why an FMU was not written; nothing is written then.
#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    #[error(
        "the FMU is the sampled controller and needs its sample period and command bound: give [run] ts and xi"
    )]
    NotSampled,
    #[error(
        "the FMU would have two variables named `{name}`: a name of the spec's meets one of the FMU's own (u_c, u_c_requested, y_d, V, y_lo, y_hi, time, k1.., p1, p2, u_min, u_max, xi, delta, and the names ending in _0); rename it in the spec"
    )]
    NameClash { name: String },
    #[error("fmi = {fmi}: give 2 (FMI 2.0) or 3 (FMI 3.0)")]
    Version { fmi: u32 },
    #[error("{0}")]
    Spec(String),
    #[error(
        "no C compiler to build the FMU's binary: {why}; install one (gcc or clang, or set CC), or export the sources alone with --sources-only"
    )]
    NoCompiler { why: String },
    #[error("the C compiler {compiler} refused the FMU's sources:\n{output}")]
    Compile { compiler: String, output: String },
    #[error(
        "this platform ({os}, {arch}) has no binary folder in FMI {version}; export the sources alone with --sources-only"
    )]
    Platform {
        os: &'static str,
        arch: &'static str,
        version: &'static str,
    },
    #[error("{path}: {why}")]
    Io { path: PathBuf, why: String },
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    pub path: PathBuf,
    pub model_identifier: String,
    /// The archive's files, in the order it holds them.
    pub files: Vec<String>,
}

/// An FMU's files before they are archived: name and contents.
type Files = Vec<(String, Vec<u8>)>;

/// Exports the scenario as an FMU at `out`, written whole or not at all.
pub fn export_fmu(
    scenario: &Scenario,
    options: &FmuOptions,
    out: &Path,
) -> Result<Exported, FmuError> {
    if out.is_dir() {
        return Err(FmuError::Io {
            path: out.to_owned(),
            why: "is a directory; give the FMU's file name, e.g. law.fmu".to_owned(),
        });
    }
    let (identifier, files) = fmu_files(scenario, options)?;
    write_archive(out, &files)?;
    Ok(Exported {
        path: out.to_owned(),
        model_identifier: identifier,
        files: files.into_iter().map(|(name, _)| name).collect(),
    })
}

/// The law's C, as `backstep expand --lang c` prints it, and its prefix.
///
/// The spec is designed again here, from the text the scenario designed (0.01 to 0.02 s):
/// a `Design` holds proc_macro2 identifiers, which are neither `Send` nor `Sync`, and a
/// `Scenario` crosses threads in a sweep, so it keeps only the design's tapes.
fn law_c(
    scenario: &Scenario,
) -> Result<(backstep_design::CFiles, backstep_design::Design), FmuError> {
    let shown = scenario.spec_path().display().to_string();
    let failed = |e: syn::Error| FmuError::Spec(format!("{shown}: {e}"));
    let spec = Spec::from_toml(scenario.spec_text(), &shown, proc_macro2::Span::call_site())
        .map_err(failed)?;
    let design = design_from_spec(&spec).map_err(failed)?;
    let header = CHeader {
        dynamics: spec.dynamics_as_written(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let files =
        expand_to_c(&design, &header).map_err(|e| FmuError::Spec(format!("{shown}: {e}")))?;
    Ok((files, design))
}

/// The names an FMU goes by: its model identifier (the C prefix and the role), its model
/// name and its description.
struct Naming {
    identifier: String,
    model_name: String,
    description: String,
}

impl Naming {
    fn of(
        scenario: &Scenario,
        model: &backstep_design::Model,
        role: FmuRole,
        period: f64,
    ) -> Naming {
        let what = match role {
            FmuRole::Controller => "controller",
            FmuRole::Plant => "plant",
        };
        let description = match role {
            FmuRole::Controller => format!(
                "the sampled backstepping controller of scenario {}: every Ts = {period} s it reads the plant's state, computes u_c and clamps it to |u_c| <= xi",
                scenario.stem()
            ),
            FmuRole::Plant => format!(
                "the plant of scenario {} at its [truth], with its actuator",
                scenario.stem()
            ),
        };
        Naming {
            identifier: format!("{}_{what}", snake_name(&model.name().to_string())),
            model_name: format!("{} {what} ({})", model.name(), scenario.stem()),
            description,
        }
    }
}

/// The files an importer compiles: `fmu.c` alone, which includes the law's C.
const SOURCES: [&str; 1] = ["fmu.c"];

/// Every file of the FMU, the binary compiled unless the options say sources only.
fn fmu_files(scenario: &Scenario, options: &FmuOptions) -> Result<(String, Files), FmuError> {
    let sampling = variables::sampling(scenario)?;
    let (law, design) = law_c(scenario)?;
    let model = design.model();
    let names = variables::Names {
        states: model.states().iter().map(ToString::to_string).collect(),
        input: model.input().to_string(),
        params: model.params().iter().map(|p| p.name.to_string()).collect(),
        unknowns: scenario.unknown_names(),
    };
    let vars = variables::variables(scenario, &names, options.role)?;
    let naming = Naming::of(scenario, model, options.role, sampling.period);
    let config = |guid: String| source::Configuration {
        scenario,
        law: &law,
        prefix: snake_name(&model.name().to_string()),
        role: options.role,
        version: options.version,
        variables: &vars,
        gamma: model.gamma(),
        order: model.order(),
        guid,
    };
    let describe_with = |guid: &str| {
        let about = describe::About {
            model_name: &naming.model_name,
            model_identifier: &naming.identifier,
            description: &naming.description,
            guid,
            role: options.role,
            period: sampling.period,
            stop_time: scenario.run().t_end,
            sources: &SOURCES,
        };
        (
            describe::model_description(&about, &vars, options.version),
            describe::build_description(&about),
        )
    };
    // The token is a digest of everything else, so that one scenario gives one FMU, and
    // a binary and a description of different exports never meet unnoticed.
    let unsigned = format!(
        "{}{}{}",
        source::fmu_c(&config(String::new())),
        law.source,
        describe_with("").0
    );
    let guid = digest(unsigned.as_bytes());
    let (model_description, build_description) = describe_with(&guid);
    let mut files: Files = vec![
        (
            "modelDescription.xml".to_owned(),
            model_description.into_bytes(),
        ),
        (
            "sources/fmu.c".to_owned(),
            source::fmu_c(&config(guid)).into_bytes(),
        ),
        (
            format!("sources/{}", law.source_name),
            law.source.into_bytes(),
        ),
        (
            format!("sources/{}", law.header_name),
            law.header.into_bytes(),
        ),
    ];
    if options.version == FmiVersion::Three {
        files.push((
            "sources/buildDescription.xml".to_owned(),
            build_description.into_bytes(),
        ));
    }
    if !options.sources_only {
        files.push(binary(&files, options.version, &naming.identifier)?);
    }
    Ok((naming.identifier, files))
}

/// The standard's headers, which the binary's build needs and a source FMU leaves to its
/// importer.
const HEADERS: [(&str, &str); 6] = [
    (
        "fmi2Functions.h",
        include_str!("../include/fmi2Functions.h"),
    ),
    (
        "fmi2FunctionTypes.h",
        include_str!("../include/fmi2FunctionTypes.h"),
    ),
    (
        "fmi2TypesPlatform.h",
        include_str!("../include/fmi2TypesPlatform.h"),
    ),
    (
        "fmi3Functions.h",
        include_str!("../include/fmi3Functions.h"),
    ),
    (
        "fmi3FunctionTypes.h",
        include_str!("../include/fmi3FunctionTypes.h"),
    ),
    (
        "fmi3PlatformTypes.h",
        include_str!("../include/fmi3PlatformTypes.h"),
    ),
];

/// The sources compiled in a scratch directory: the binary's path in the FMU and its bytes.
fn binary(
    files: &Files,
    version: FmiVersion,
    identifier: &str,
) -> Result<(String, Vec<u8>), FmuError> {
    let (folder, extension) = compile::platform(version).ok_or(FmuError::Platform {
        os: std::env::consts::OS,
        arch: std::env::consts::ARCH,
        version: version.number(),
    })?;
    let scratch =
        tempfile::tempdir().map_err(|e| io_error(Path::new("a scratch directory"), &e))?;
    let (sources, include) = (
        scratch.path().join("sources"),
        scratch.path().join("include"),
    );
    for dir in [&sources, &include] {
        std::fs::create_dir_all(dir).map_err(|e| io_error(dir, &e))?;
    }
    for (name, contents) in files {
        if let Some(file) = name.strip_prefix("sources/") {
            let path = sources.join(file);
            std::fs::write(&path, contents).map_err(|e| io_error(&path, &e))?;
        }
    }
    for (name, contents) in HEADERS {
        let path = include.join(name);
        std::fs::write(&path, contents).map_err(|e| io_error(&path, &e))?;
    }
    let library = scratch.path().join(format!("{identifier}.{extension}"));
    compile::shared_library(&sources, &include, &library)?;
    let bytes = std::fs::read(&library).map_err(|e| io_error(&library, &e))?;
    Ok((format!("binaries/{folder}/{identifier}.{extension}"), bytes))
}

fn io_error(path: &Path, e: &dyn std::fmt::Display) -> FmuError {
    FmuError::Io {
        path: path.to_owned(),
        why: e.to_string(),
    }
}

/// A 128-bit FNV-1a digest as a GUID, `{8-4-4-4-12}` hex digits.
fn digest(bytes: &[u8]) -> String {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let hash = bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u128::from(b)).wrapping_mul(PRIME));
    let hex = format!("{hash:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// The archive, written beside `out` and renamed onto it: a refused or killed export leaves
/// whatever was at `out` before. Entries carry a fixed time, so one scenario gives one file.
fn write_archive(out: &Path, files: &Files) -> Result<(), FmuError> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| io_error(&parent, &e))?;
    let staged = tempfile::NamedTempFile::new_in(&parent).map_err(|e| io_error(&parent, &e))?;
    let mut zip = zip::ZipWriter::new(staged.as_file());
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, contents) in files {
        zip.start_file(name.as_str(), options)
            .and_then(|()| zip.write_all(contents).map_err(zip::result::ZipError::Io))
            .map_err(|e| io_error(out, &e))?;
    }
    zip.finish().map_err(|e| io_error(out, &e))?;
    staged.as_file().sync_all().map_err(|e| io_error(out, &e))?;
    staged.persist(out).map_err(|e| io_error(out, &e.error))?;
    Ok(())
}
