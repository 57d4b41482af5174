//! `backstep stats`: designs of different order side by side: each spec's order, the
//! operations of each signal of both laws, the design time, the lines of generated code and
//! the run-time evaluator's measured cost per evaluation.

use crate::error::Error;
use backstep_design::{LawKind, design_from_toml, error_lines, expand_to_string, law_schedule};
use backstep_eval::{TapePlant, Tapes, with_order};
use backstep_runtime::nalgebra::SVector;
use backstep_runtime::{ActuatorParams, TrackingLaw};
use serde::Serialize;
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// One spec's figures. This is `--json`'s contract: keep the keys.
#[derive(Serialize)]
pub struct SpecStats {
    pub spec: String,
    pub order: usize,
    /// Operations of each signal of the tracking law, `[signal, operations]` in the signal
    /// table's order.
    pub tracking: Vec<(String, usize)>,
    pub constrained: Vec<(String, usize)>,
    pub tracking_total: usize,
    pub constrained_total: usize,
    /// Design and expansion of both laws, in milliseconds.
    pub design_ms: f64,
    pub generated_lines: usize,
    /// One tracking-law evaluation through the run-time evaluator, in nanoseconds
    /// (`null` above the run-time order limit).
    pub evaluator_ns: Option<f64>,
}

/// Measures one spec file.
pub fn measure_spec(path: &Path) -> Result<SpecStats, Error> {
    let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
    measure_spec_text(&text, &path.display().to_string())
}

/// Measures a spec from its text; `shown` names it in messages and in the figures.
pub fn measure_spec_text(text: &str, shown: &str) -> Result<SpecStats, Error> {
    let shown = shown.to_owned();
    let started = Instant::now();
    let design = design_from_toml(text, &shown).map_err(|e| Error::Spec {
        messages: error_lines(&e),
    })?;
    let code = expand_to_string(&design).map_err(|e| Error::Internal(format!("{shown}: {e}")))?;
    let design_ms = started.elapsed().as_secs_f64() * 1e3;
    let (tracking, constrained) = (
        law_schedule(&design, LawKind::Tracking),
        law_schedule(&design, LawKind::Constrained),
    );
    let tapes = Arc::new(Tapes::compile(&design));
    // A block plant's order is its levels (each of m states), as for one input.
    let order = tapes.shape().order();
    let parameters: Vec<f64> = tapes
        .parameter_defaults()
        .iter()
        .map(|p| p.unwrap_or(0.5))
        .collect();
    let evaluator_ns = if tapes.shape().inputs() > 1 {
        Some(time_block_tracking(&tapes, parameters)?)
    } else {
        with_order!(
            order,
            |N, J, G| {
                let plant = TapePlant::<N, J, G>::new(Arc::clone(&tapes), parameters)
                    .map_err(|e| Error::Internal(e.to_string()))?;
                Some(time_tracking(&plant))
            },
            None
        )
    };
    Ok(SpecStats {
        spec: shown,
        order,
        tracking: tracking.stats(),
        constrained: constrained.stats(),
        tracking_total: tracking.total_operations(),
        constrained_total: constrained.total_operations(),
        design_ms,
        generated_lines: code.lines().count(),
        evaluator_ns,
    })
}

/// The median over 9 batches of `evaluate`'s time, in nanoseconds a call.
fn median_time(mut evaluate: impl FnMut()) -> f64 {
    let batch = 2000;
    let mut times: Vec<f64> = (0..9)
        .map(|_| {
            let started = Instant::now();
            for _ in 0..batch {
                evaluate();
            }
            started.elapsed().as_secs_f64() * 1e9 / f64::from(batch)
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// One evaluation of a block plant's tracking law on its tape at a fixed point, the law
/// alone as for one input (`BlockTapeLaw::command_unchecked`).
fn time_block_tracking(tapes: &Arc<Tapes>, parameters: Vec<f64>) -> Result<f64, Error> {
    use backstep_runtime::block::BlockPoint;
    let shape = tapes.shape();
    let m = shape.inputs();
    let actuator = ActuatorParams {
        u_min: -1.0,
        u_max: 1.0,
        p1: 100.0,
        p2: 0.1,
    };
    let settings = backstep_eval::BlockLawSettings {
        gains: vec![2.0; shape.gains()],
        actuators: vec![actuator; m],
        delta: vec![1.0; m],
    };
    let law = backstep_eval::BlockTapeLaw::new(
        Arc::clone(tapes),
        parameters,
        LawKind::Tracking,
        &settings,
    )
    .map_err(|e| Error::Internal(e.to_string()))?;
    let x: Vec<f64> = (0..shape.states())
        .map(|i| 0.05 * (i as f64 + 1.0))
        .collect();
    let mut y_d = vec![0.0; m * shape.jet()];
    for j in 0..m {
        y_d[j * shape.jet()] = 0.1;
    }
    let (u, none) = (vec![0.0; m], vec![f64::NAN; m * shape.jet()]);
    let point = BlockPoint {
        x: &x,
        u: &u,
        y_d: &y_d,
        lower: &none,
        upper: &none,
    };
    let mut u_c = vec![0.0; m];
    Ok(median_time(|| {
        black_box(law.command_unchecked(black_box(&point), &mut u_c));
    }))
}

/// The median over 9 batches of one tracking-law evaluation's time, at a fixed point.
fn time_tracking<P: TrackingLaw<N>, const N: usize>(plant: &P) -> f64 {
    let x = SVector::<f64, N>::from_fn(|i, _| 0.05 * (i as f64 + 1.0));
    let mut jet = <P::Jet as backstep_runtime::FloatArray>::filled(0.0);
    jet.as_mut()[0] = 0.1;
    let gains = <P::Gains as backstep_runtime::FloatArray>::filled(2.0);
    let actuator = ActuatorParams {
        u_min: -1.0,
        u_max: 1.0,
        p1: 100.0,
        p2: 0.1,
    };
    median_time(|| {
        let inputs = backstep_runtime::LawInputs {
            x: black_box(&x),
            u: 0.0,
            reference: &jet,
            gains: &gains,
            actuator: &actuator,
        };
        black_box(plant.tracking(inputs));
    })
}

/// The table of several specs, side by side: the summary, then the operations of every
/// signal. Every column is as wide as its widest cell, so a long spec path never pushes the
/// rows out of line.
pub fn stats_table(stats: &[SpecStats]) -> String {
    let mut out = summary_rows(stats);
    out.push_str("\noperations per signal (tracking / constrained):\n");
    out.push_str(&signal_rows(stats));
    out
}

/// Each spec's order, u_c's operations in both laws, the design time, the lines and the
/// evaluator's cost.
fn summary_rows(stats: &[SpecStats]) -> String {
    let spec_width = widest(stats.iter().map(|s| s.spec.as_str()), "spec");
    let mut out = format!(
        "{:<spec_width$} {:>5} {:>10} {:>12} {:>10} {:>8} {:>14}\n",
        "spec", "order", "u_c (trk)", "u_c (cstr)", "design ms", "lines", "evaluator ns"
    );
    for s in stats {
        out.push_str(&format!(
            "{:<spec_width$} {:>5} {:>10} {:>12} {:>10.2} {:>8} {:>14}\n",
            s.spec,
            s.order,
            command_operations(&s.tracking),
            command_operations(&s.constrained),
            s.design_ms,
            s.generated_lines,
            s.evaluator_ns
                .map_or("-".to_owned(), |ns| format!("{ns:.1}")),
        ));
    }
    out
}

/// A row per signal, a column per spec: `tracking / constrained` operations.
fn signal_rows(stats: &[SpecStats]) -> String {
    // The rows of the highest order's constrained law name every signal of the others.
    let signals: Vec<&str> = stats
        .iter()
        .max_by_key(|s| s.order)
        .map(|s| {
            s.constrained
                .iter()
                .map(|(name, _)| name.as_str())
                .collect()
        })
        .unwrap_or_default();
    let cell = |signals: &[(String, usize)], signal: &str| {
        operations(signals, signal).map_or("-".to_owned(), |n| n.to_string())
    };
    let columns: Vec<(String, Vec<String>)> = stats
        .iter()
        .map(|s| {
            let cells = signals
                .iter()
                .map(|&signal| {
                    format!(
                        "{} / {}",
                        cell(&s.tracking, signal),
                        cell(&s.constrained, signal)
                    )
                })
                .collect();
            (short(&s.spec), cells)
        })
        .collect();
    let widths: Vec<usize> = columns
        .iter()
        .map(|(title, cells)| widest(cells.iter().map(String::as_str), title))
        .collect();
    let signal_width = widest(signals.iter().copied(), "signal");
    let mut out = format!("{:<signal_width$}", "signal");
    for ((title, _), width) in columns.iter().zip(&widths) {
        out.push_str(&format!(" {title:>width$}"));
    }
    out.push('\n');
    for (row, signal) in signals.iter().enumerate() {
        out.push_str(&format!("{signal:<signal_width$}"));
        for ((_, cells), width) in columns.iter().zip(&widths) {
            out.push_str(&format!(" {:>width$}", cells[row]));
        }
        out.push('\n');
    }
    out
}

/// The width of the widest of `cells` and `title`, in characters.
fn widest<'a>(cells: impl Iterator<Item = &'a str>, title: &'a str) -> usize {
    cells
        .chain([title])
        .map(|c| c.chars().count())
        .max()
        .unwrap_or(0)
}

fn operations(signals: &[(String, usize)], name: &str) -> Option<usize> {
    signals.iter().find(|(n, _)| n == name).map(|&(_, ops)| ops)
}

/// The command's operations: u_c's, or a block plant's every input's (u_c_1, u_c_2, …).
fn command_operations(signals: &[(String, usize)]) -> usize {
    operations(signals, "u_c").unwrap_or_else(|| {
        (signals.iter())
            .filter(|(name, _)| {
                name.strip_prefix("u_c_")
                    .is_some_and(|j| j.parse::<usize>().is_ok())
            })
            .map(|&(_, ops)| ops)
            .sum()
    })
}

fn short(spec: &str) -> String {
    Path::new(spec)
        .file_stem()
        .map_or_else(|| spec.to_owned(), |s| s.to_string_lossy().into_owned())
}
