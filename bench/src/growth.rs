//! Operations of u_c against the order on the chain family, for each derivative strategy
//! and for CasADi: the data behind docs/growth.csv and docs/growth.svg.
//!
//! `cargo run --release -p backstep-bench --example growth` rewrites both; a test checks the
//! committed CSV is what the design gives now.

use backstep_design::{Design, ForwardTangent, JetForm, LawKind, Model, Spec, TaylorMode};
use std::path::{Path, PathBuf};

/// The chain family's orders, specs/chain2.toml … chain12.toml.
pub const ORDERS: std::ops::RangeInclusive<usize> = 2..=12;

/// The Taylor-mode jet probe's counts of the tracking u_c at n = 2..12, from the
/// performance issue: its targets.
pub const PROBE: [usize; 11] = [104, 210, 376, 616, 944, 1374, 1920, 2596, 3416, 4394, 5544];

/// Operations of one law's u_c under each strategy, and CasADi's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LawCounts {
    pub forward_tangent: usize,
    pub taylor_derivatives: usize,
    pub taylor_coefficients: usize,
    /// What the generator emits: the least of the two Taylor forms, law by law.
    pub emitted: usize,
    /// CasADi 3.8.2, SX with cse, from the spec's fixture.
    pub casadi: usize,
}

/// One order of the chain family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GrowthRow {
    pub order: usize,
    pub tracking: LawCounts,
    pub constrained: LawCounts,
    pub probe: usize,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Operations of u_c in one law's body.
pub fn uc_operations(design: &Design, law: LawKind) -> usize {
    backstep_design::law_schedule(design, law)
        .operations_of("u_c")
        .unwrap_or(0)
}

/// Why the growth data could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum GrowthError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

/// Measures every order: the designs with each strategy, and CasADi's counts from the
/// fixtures.
pub fn measure() -> Result<Vec<GrowthRow>, GrowthError> {
    ORDERS
        .zip(PROBE)
        .map(|(order, probe)| measure_order(order, probe))
        .collect()
}

fn read(path: &Path) -> Result<String, GrowthError> {
    std::fs::read_to_string(path).map_err(|source| GrowthError::Read {
        path: path.display().to_string(),
        source,
    })
}

fn measure_order(order: usize, probe: usize) -> Result<GrowthRow, GrowthError> {
    let stem = format!("chain{order}");
    let spec_path = root().join("specs").join(format!("{stem}.toml"));
    let invalid = |message: String| GrowthError::Invalid {
        path: spec_path.display().to_string(),
        message,
    };
    let text = read(&spec_path)?;
    let spec = Spec::from_toml(&text, &stem, proc_macro2::Span::call_site())
        .map_err(|e| invalid(e.to_string()))?;
    let model = Model::from_spec(&spec).map_err(|e| invalid(e.to_string()))?;
    let design = |strategy: &mut dyn backstep_design::TimeDerivative| {
        Design::with_strategy(model.clone(), strategy).map_err(|e| invalid(e.to_string()))
    };
    let forward = design(&mut ForwardTangent::default())?;
    let derivatives = design(&mut TaylorMode::new(JetForm::Derivatives))?;
    let coefficients = design(&mut TaylorMode::new(JetForm::Coefficients))?;
    let emitted = Design::new(model.clone()).map_err(|e| invalid(e.to_string()))?;

    let fixture_path = root().join("tests/casadi").join(format!("{stem}.json"));
    let fixture: serde_json::Value =
        serde_json::from_str(&read(&fixture_path)?).map_err(|e| GrowthError::Invalid {
            path: fixture_path.display().to_string(),
            message: e.to_string(),
        })?;
    let casadi = |key: &str| {
        fixture[key]
            .as_u64()
            .and_then(|count| usize::try_from(count).ok())
            .ok_or_else(|| GrowthError::Invalid {
                path: fixture_path.display().to_string(),
                message: format!("no `{key}`"),
            })
    };
    let counts = |law, casadi| LawCounts {
        forward_tangent: uc_operations(&forward, law),
        taylor_derivatives: uc_operations(&derivatives, law),
        taylor_coefficients: uc_operations(&coefficients, law),
        emitted: uc_operations(&emitted, law),
        casadi,
    };
    Ok(GrowthRow {
        order,
        tracking: counts(LawKind::Tracking, casadi("casadi_uc_operations")?),
        constrained: counts(
            LawKind::Constrained,
            casadi("casadi_constrained_uc_operations")?,
        ),
        probe,
    })
}

/// The CSV's header: the order, then each law's counts, then the probe's.
pub const CSV_HEADER: &str = "n,tracking_forward_tangent,tracking_taylor_derivatives,\
tracking_taylor_coefficients,tracking_emitted,tracking_casadi,constrained_forward_tangent,\
constrained_taylor_derivatives,constrained_taylor_coefficients,constrained_emitted,\
constrained_casadi,tracking_jet_probe";

/// The rows as CSV, one order per line, with [`CSV_HEADER`].
pub fn to_csv(rows: &[GrowthRow]) -> String {
    let mut csv = format!("{CSV_HEADER}\n");
    for row in rows {
        let law = |c: &LawCounts| {
            format!(
                "{},{},{},{},{}",
                c.forward_tangent, c.taylor_derivatives, c.taylor_coefficients, c.emitted, c.casadi
            )
        };
        csv += &format!(
            "{},{},{},{}\n",
            row.order,
            law(&row.tracking),
            law(&row.constrained),
            row.probe
        );
    }
    csv
}

/// Draws the tracking law's counts against the order on log-log axes, each strategy and
/// CasADi, with the probe dashed, and the emitted constrained law for comparison.
pub fn plot(rows: &[GrowthRow], path: &Path) -> Result<(), backstep::plot::PlotError> {
    let series = |count: &dyn Fn(&GrowthRow) -> usize| -> Vec<(f64, f64)> {
        rows.iter()
            .map(|row| (row.order as f64, count(row) as f64))
            .collect()
    };
    let forward = series(&|r| r.tracking.forward_tangent);
    let derivatives = series(&|r| r.tracking.taylor_derivatives);
    let coefficients = series(&|r| r.tracking.taylor_coefficients);
    let casadi = series(&|r| r.tracking.casadi);
    let constrained = series(&|r| r.constrained.emitted);
    let probe = series(&|r| r.probe);
    let line = |label, points, dashed| backstep::plot::LogLogLine {
        label,
        points,
        dashed,
    };
    backstep::plot::log_log(
        path,
        "operations of u_c on the chain family",
        ("order n", "operations (after common subexpressions)"),
        &rows.iter().map(|row| row.order as f64).collect::<Vec<_>>(),
        &[
            line("CasADi 3.8.2, SX + cse (tracking)", &casadi, false),
            line("forward tangents (tracking)", &forward, false),
            line("Taylor mode, derivatives (tracking)", &derivatives, false),
            line("Taylor mode, coefficients (tracking)", &coefficients, false),
            line("emitted constrained law", &constrained, false),
            line("the issue's jet probe (tracking)", &probe, true),
        ],
    )
}
