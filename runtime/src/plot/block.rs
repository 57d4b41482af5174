//! The figure of a block plant's runs: a panel per output (y_j, its reference and its
//! bounds) beside a panel per input (u_j with the actuator's bounds), each captioned with
//! what a reader looks for (how well the output tracks, how close the input comes to its
//! bounds).

use super::{
    Panel, PlotError, ValueAxis, at_path, dashed, dotted, legend, panel, plot_error, run_line,
};
use crate::block_loop::BlockRecord;
use crate::law::Interval;
use plotters::prelude::*;
use std::path::Path;

/// One run of a block figure, with its legend label.
pub struct BlockCurve<'a> {
    pub label: &'a str,
    pub records: &'a [BlockRecord],
}

/// What a block figure draws: the runs, and each output's and input's name and caption.
pub struct BlockFigure<'a> {
    pub curves: Vec<BlockCurve<'a>>,
    /// Each output's panel title.
    pub outputs: Vec<String>,
    /// Each input's panel title, and its actuator's bounds.
    pub inputs: Vec<(String, Interval)>,
}

/// Draws a block run's panels into an SVG file: outputs on the left, inputs on the right,
/// one row per channel. The first run's reference is black and dashed, its bounds red
/// (upper dotted, lower dashed); each input's u_max is black and dashed, u_min dotted.
pub fn block_panels(path: &Path, title: &str, figure: &BlockFigure<'_>) -> Result<(), PlotError> {
    if figure.curves.is_empty() {
        return Err(PlotError::NoColumns);
    }
    at_path(path, draw(path, title, figure))
}

fn draw(path: &Path, title: &str, figure: &BlockFigure<'_>) -> Result<(), PlotError> {
    let rows = figure.outputs.len().max(1);
    let root = SVGBackend::new(path, (1400, 300 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(plot_error)?;
    let areas = root.split_evenly((rows, 2));
    let t_end = (figure.curves.iter())
        .filter_map(|c| c.records.last().map(|r| r.t))
        .fold(0.0, f64::max)
        .max(1e-9);
    for (j, caption) in figure.outputs.iter().enumerate() {
        output_panel(&areas[2 * j], figure, j, caption, t_end)?;
    }
    for (j, (caption, bounds)) in figure.inputs.iter().enumerate() {
        input_panel(&areas[2 * j + 1], figure, (j, *bounds), caption, t_end)?;
    }
    root.present().map_err(plot_error)
}

type Area<'b> = DrawingArea<SVGBackend<'b>, plotters::coord::Shift>;

fn records<'a>(figure: &'a BlockFigure<'_>) -> impl Iterator<Item = &'a BlockRecord> + Clone {
    figure.curves.iter().flat_map(|c| c.records.iter())
}

fn runs(
    chart: &mut Panel<'_>,
    figure: &BlockFigure<'_>,
    value: impl Fn(&BlockRecord) -> f64,
) -> Result<(), PlotError> {
    for (i, curve) in figure.curves.iter().enumerate() {
        let points = curve.records.iter().map(|r| (r.t, value(r)));
        run_line(chart, i, curve.label, points)?;
    }
    Ok(())
}

/// Output j of every run, with the first run's reference and bounds.
fn output_panel(
    area: &Area<'_>,
    figure: &BlockFigure<'_>,
    j: usize,
    caption: &str,
    t_end: f64,
) -> Result<(), PlotError> {
    let values = records(figure).flat_map(|r| {
        let b = r.bounds[j].unwrap_or(Interval {
            lo: r.y_d[j],
            hi: r.y_d[j],
        });
        [r.x[j], r.y_d[j], b.lo, b.hi]
    });
    let mut chart = panel(area, caption, t_end, ValueAxis::linear(values))?;
    runs(&mut chart, figure, |r| r.x[j])?;
    if let Some(first) = figure.curves.first() {
        let reference = first.records.iter().map(|r| (r.t, r.y_d[j]));
        dashed(&mut chart, reference, BLACK, "y_d")?;
        if first.records.iter().any(|r| r.bounds[j].is_some()) {
            let bound = |side: fn(Interval) -> f64| {
                (first.records.iter()).filter_map(move |r| r.bounds[j].map(|b| (r.t, side(b))))
            };
            dotted(&mut chart, bound(|b| b.hi), RED, "y_hi")?;
            dashed(&mut chart, bound(|b| b.lo), RED, "y_lo")?;
        }
    }
    legend(&mut chart)
}

/// Input j of every run, with its actuator's bounds.
fn input_panel(
    area: &Area<'_>,
    figure: &BlockFigure<'_>,
    (j, bounds): (usize, Interval),
    caption: &str,
    t_end: f64,
) -> Result<(), PlotError> {
    let values = records(figure)
        .map(|r| r.u[j])
        .chain([bounds.lo, bounds.hi]);
    let mut chart = panel(area, caption, t_end, ValueAxis::linear(values))?;
    runs(&mut chart, figure, |r| r.u[j])?;
    let line = |v: f64| [(0.0, v), (t_end, v)].into_iter();
    dashed(&mut chart, line(bounds.hi), BLACK, "u_max")?;
    dotted(&mut chart, line(bounds.lo), BLACK, "u_min")?;
    legend(&mut chart)
}
