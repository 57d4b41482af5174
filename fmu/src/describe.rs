//! The FMU's XML: `modelDescription.xml` for FMI 2.0 and 3.0, and FMI 3.0's
//! `sources/buildDescription.xml`; deterministic, so that one scenario gives one file.

use crate::source::literal;
use crate::variables::{Causality, Variability, Variable, Variables};
use crate::{FmiVersion, FmuRole};
use std::fmt::Write;

/// What the descriptions say of the FMU besides its variables.
pub(crate) struct About<'a> {
    pub model_name: &'a str,
    pub model_identifier: &'a str,
    pub description: &'a str,
    pub guid: &'a str,
    pub role: FmuRole,
    pub period: f64,
    pub stop_time: f64,
    /// The C files an importer compiles: `fmu.c` alone (it includes the law's).
    pub sources: &'a [&'a str],
}

/// Text as an XML attribute's value.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Independent => "independent",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
    }
}

/// A variable's attributes after its name (causality, variability, initial, as the
/// standard's rules for each combination want them), and its start, which FMI 2.0 writes on
/// its `<Real>` and FMI 3.0 on the variable.
fn attributes(v: &Variable) -> (String, Option<String>) {
    let mut a = format!(
        " causality=\"{}\" variability=\"{}\"",
        causality(v.causality),
        variability(v.variability)
    );
    let start = format!(" start=\"{}\"", literal(v.start));
    match v.causality {
        Causality::Parameter => {
            a.push_str(" initial=\"exact\"");
            (a, Some(start))
        }
        Causality::Input => (a, Some(start)),
        Causality::Output => {
            a.push_str(" initial=\"calculated\"");
            (a, None)
        }
        Causality::Independent => (a, None),
    }
}

/// The outputs' dependencies: the inputs for an output computed from them at the same
/// point, none for the rest (each as FMI indices, 1-based for 2.0, value references for 3.0).
fn dependencies(vars: &Variables, v: &Variable, offset: usize) -> String {
    if !v.feedthrough {
        return String::new();
    }
    let list: Vec<String> = vars
        .inputs()
        .iter()
        .map(|i| (i + offset).to_string())
        .collect();
    list.join(" ")
}

fn co_simulation_flags(about: &About<'_>, version: FmiVersion) -> String {
    let variable_steps = about.role == FmuRole::Plant;
    match version {
        FmiVersion::Two => format!(
            "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" canHandleVariableCommunicationStepSize=\"{variable_steps}\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"false\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\">\n    <SourceFiles>\n{}    </SourceFiles>\n  </CoSimulation>\n",
            about.model_identifier,
            about
                .sources
                .iter()
                .map(|s| format!("      <File name=\"{s}\"/>\n"))
                .collect::<String>()
        ),
        FmiVersion::Three => {
            let fixed = if variable_steps {
                String::new()
            } else {
                format!(" fixedInternalStepSize=\"{}\"", literal(about.period))
            };
            format!(
                "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"false\" providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\" providesPerElementDependencies=\"false\" canHandleVariableCommunicationStepSize=\"{variable_steps}\"{fixed} maxOutputDerivativeOrder=\"0\" providesIntermediateUpdate=\"false\" mightReturnEarlyFromDoStep=\"false\" canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\" providesEvaluateDiscreteStates=\"false\"/>\n",
                about.model_identifier
            )
        }
    }
}

/// `modelDescription.xml`.
pub(crate) fn model_description(
    about: &About<'_>,
    vars: &Variables,
    version: FmiVersion,
) -> String {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let token = match version {
        FmiVersion::Two => "guid",
        FmiVersion::Three => "instantiationToken",
    };
    let _ = writeln!(
        x,
        "<fmiModelDescription fmiVersion=\"{}\" modelName=\"{}\" {token}=\"{}\" description=\"{}\" generationTool=\"backstep {}\" variableNamingConvention=\"flat\"{}>",
        version.number(),
        escape(about.model_name),
        about.guid,
        escape(about.description),
        env!("CARGO_PKG_VERSION"),
        if version == FmiVersion::Two {
            " numberOfEventIndicators=\"0\""
        } else {
            ""
        }
    );
    x.push_str(&co_simulation_flags(about, version));
    x.push_str("  <LogCategories>\n    <Category name=\"logStatusError\" description=\"why a call was refused\"/>\n  </LogCategories>\n");
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>",
        literal(about.stop_time),
        literal(about.period)
    );
    x.push_str("  <ModelVariables>\n");
    for (vr, v) in vars.list.iter().enumerate() {
        let name = escape(&v.name);
        let description = escape(&v.description);
        match version {
            FmiVersion::Two => {
                let (a, start) = attributes(v);
                let _ = writeln!(
                    x,
                    "    <!-- index {} -->\n    <ScalarVariable name=\"{name}\" valueReference=\"{vr}\" description=\"{description}\"{a}>\n      <Real{}/>\n    </ScalarVariable>",
                    vr + 1,
                    start.unwrap_or_default()
                );
            }
            FmiVersion::Three => {
                let (a, start) = attributes(v);
                let _ = writeln!(
                    x,
                    "    <Float64 name=\"{name}\" valueReference=\"{vr}\" description=\"{description}\"{a}{}/>",
                    start.unwrap_or_default()
                );
            }
        }
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    x.push_str(&model_structure(vars, version));
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// The outputs with their dependencies, then the initial unknowns (every output: each is
/// calculated).
fn model_structure(vars: &Variables, version: FmiVersion) -> String {
    let outputs =
        || (vars.list.iter().enumerate()).filter(|(_, v)| v.causality == Causality::Output);
    let mut x = String::new();
    match version {
        FmiVersion::Two => {
            x.push_str("    <Outputs>\n");
            for (i, v) in outputs() {
                let _ = writeln!(
                    x,
                    "      <Unknown index=\"{}\" dependencies=\"{}\"/>",
                    i + 1,
                    dependencies(vars, v, 1)
                );
            }
            x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
            for (i, _) in outputs() {
                let _ = writeln!(x, "      <Unknown index=\"{}\"/>", i + 1);
            }
            x.push_str("    </InitialUnknowns>\n");
        }
        FmiVersion::Three => {
            for (i, v) in outputs() {
                let _ = writeln!(
                    x,
                    "    <Output valueReference=\"{i}\" dependencies=\"{}\"/>",
                    dependencies(vars, v, 0)
                );
            }
            for (i, _) in outputs() {
                let _ = writeln!(x, "    <InitialUnknown valueReference=\"{i}\"/>");
            }
        }
    }
    x
}

/// FMI 3.0's `sources/buildDescription.xml`: one C99 source set, linked with the math library.
pub(crate) fn build_description(about: &About<'_>) -> String {
    let files: String = (about.sources.iter())
        .map(|s| format!("      <SourceFile name=\"{s}\"/>\n"))
        .collect();
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiBuildDescription fmiVersion=\"3.0\">\n  <BuildConfiguration modelIdentifier=\"{}\" description=\"the FMU's C99 sources: fmu.c includes the law's C\">\n    <SourceFileSet language=\"C99\">\n{files}    </SourceFileSet>\n    <Library name=\"m\" description=\"the C math library\"/>\n  </BuildConfiguration>\n</fmiBuildDescription>\n",
        about.model_identifier
    )
}
