//! Summary figures as SVG: the paper's four panels (output, input, command, error), scatter
//! panels for sweeps, and lines on log-log axes for growth with a size.

mod axis;
mod block;

use crate::law::Interval;
use crate::trace::{Record, Trace};
pub use axis::{DECADES_FOR_LOG, ValueAxis};
pub use block::{BlockCurve, BlockFigure, block_panels};
use plotters::prelude::*;
use std::path::Path;

/// Why a figure was not drawn.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// A figure needs at least one column of runs.
    #[error("a figure needs at least one column of runs; pass the runs to draw")]
    NoColumns,
    /// The drawing backend failed (a path that cannot be written, say).
    #[error("cannot draw {path}: {message}")]
    Draw { path: String, message: String },
}

/// A drawing's result with the figure's path in its error, which the backend's errors lack.
fn at_path(path: &Path, result: Result<(), PlotError>) -> Result<(), PlotError> {
    result.map_err(|error| match error {
        PlotError::Draw { message, .. } => PlotError::Draw {
            path: path.display().to_string(),
            message,
        },
        other => other,
    })
}

/// A backend error, before the figure's path is known (`at_path` adds it).
fn plot_error(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: String::new(),
        message: e.to_string(),
    }
}

/// One run of a figure, with its legend label (C1, C2, …).
pub struct Curve<'a> {
    pub label: &'a str,
    pub trace: &'a Trace,
}

/// Colours of the runs, in order; the references and bounds are drawn in black and red.
const PALETTE: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

type Panel<'a> = ChartContext<
    'a,
    SVGBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, ValueAxis>,
>;

/// How tall the area under a panel is: the tick labels and, below them, the axis title,
/// clear of each other.
const X_LABEL_AREA: u32 = 44;

/// One column of a figure: a group of runs under one semantics.
pub struct Column<'a> {
    pub title: &'a str,
    pub curves: Vec<Curve<'a>>,
    /// The true values of an adaptive law's unknowns (the simulated plant's), each drawn
    /// beside its estimates; empty for a known plant's law.
    pub true_estimates: &'a [f64],
}

/// Draws the paper's four panels for a group of runs into an SVG file, one column of panels
/// per semantics, side by side.
///
/// Output panel: y of every run and y_d (black, dashed), with the output bounds in red
/// (upper dotted, lower dashed) when the runs have them. Input panel: u with u_max dashed and
/// u_min dotted. Command panel: u_c. Error panel: y - y_d, with -alpha and beta in red when
/// the runs have output bounds. An adaptive law's runs add a panel per unknown: its
/// estimate in every run, with its true value (black, dashed).
pub fn four_panels(
    path: &Path,
    title: &str,
    columns: &[Column<'_>],
    input_bounds: Interval,
) -> Result<(), PlotError> {
    if columns.is_empty() {
        return Err(PlotError::NoColumns);
    }
    at_path(path, draw_four_panels(path, title, columns, input_bounds))
}

fn draw_four_panels(
    path: &Path,
    title: &str,
    columns: &[Column<'_>],
    input_bounds: Interval,
) -> Result<(), PlotError> {
    let width = 700 * columns.len() as u32;
    let panels = 4 + columns
        .iter()
        .map(|c| estimate_count(&c.curves))
        .max()
        .unwrap_or(0);
    let root = SVGBackend::new(path, (width, 300 * panels as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(plot_error)?;
    let areas = root.split_evenly((1, columns.len()));
    for (column, area) in columns.iter().zip(areas.iter()) {
        let area = area
            .titled(column.title, ("sans-serif", 18))
            .map_err(plot_error)?;
        column_panels(&area, column, input_bounds, panels)?;
    }
    root.present().map_err(plot_error)
}

/// How many unknowns the runs' law estimates.
fn estimate_count(curves: &[Curve<'_>]) -> usize {
    (curves.iter().map(|c| c.trace.estimate_names.len()).max()).unwrap_or(0)
}

/// One column's panels: the output, the input, the command and the tracking error, then
/// each estimate of an adaptive law, `rows` panels tall in all.
fn column_panels(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    column: &Column<'_>,
    input_bounds: Interval,
    rows: usize,
) -> Result<(), PlotError> {
    let curves = &column.curves[..];
    let panels = area.split_evenly((rows, 1));
    let t_end = curves
        .iter()
        .filter_map(|c| c.trace.records.last().map(|r| r.t))
        .fold(0.0, f64::max)
        .max(1e-9);
    let runs = Runs {
        curves,
        t_end,
        bounded: curves
            .iter()
            .flat_map(|c| c.trace.records.iter())
            .any(|r| r.bounds.is_some()),
        reference: curves.first().map(|c| c.trace),
    };
    runs.output_panel(&panels[0])?;
    runs.input_panel(&panels[1], input_bounds)?;
    runs.command_panel(&panels[2])?;
    runs.error_panel(&panels[3])?;
    for (k, area) in panels
        .iter()
        .enumerate()
        .skip(4)
        .take(estimate_count(curves))
    {
        runs.estimate_panel(area, k - 4, column.true_estimates.get(k - 4).copied())?;
    }
    Ok(())
}

/// The runs of one column, and what their panels share: the horizon, whether the runs have
/// output bounds, and the run whose reference (and bounds) the panels draw.
struct Runs<'a, 'c> {
    curves: &'a [Curve<'c>],
    t_end: f64,
    bounded: bool,
    reference: Option<&'a Trace>,
}

type Area<'b> = DrawingArea<SVGBackend<'b>, plotters::coord::Shift>;

impl Runs<'_, '_> {
    fn records(&self) -> impl Iterator<Item = &Record> + Clone {
        self.curves.iter().flat_map(|c| c.trace.records.iter())
    }

    /// The output with the reference, and the bounds where the runs have them.
    fn output_panel(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let y_range = ValueAxis::linear(self.records().flat_map(|r| {
            let Interval { lo, hi } = r.bounds.unwrap_or(Interval {
                lo: r.y_d,
                hi: r.y_d,
            });
            [r.y(), r.y_d, lo, hi]
        }));
        let mut chart = panel(area, "output y", self.t_end, y_range)?;
        draw_runs(&mut chart, self.curves, |r| r.y())?;
        if let Some(trace) = self.reference {
            dashed(
                &mut chart,
                trace.records.iter().map(|r| (r.t, r.y_d)),
                BLACK,
                "y_d",
            )?;
            if self.bounded {
                let bound = |side: fn(Interval) -> f64| {
                    trace
                        .records
                        .iter()
                        .filter_map(move |r| r.bounds.map(|b| (r.t, side(b))))
                };
                dotted(&mut chart, bound(|b| b.hi), RED, "y_hi")?;
                dashed(&mut chart, bound(|b| b.lo), RED, "y_lo")?;
            }
        }
        legend(&mut chart)
    }

    /// The input with its bounds.
    fn input_panel(&self, area: &Area<'_>, input_bounds: Interval) -> Result<(), PlotError> {
        let Interval { lo: u_lo, hi: u_hi } = input_bounds;
        let u_range = ValueAxis::linear(self.records().map(|r| r.u).chain([u_lo, u_hi]));
        let mut chart = panel(area, "input u", self.t_end, u_range)?;
        draw_runs(&mut chart, self.curves, |r| r.u)?;
        let t_end = self.t_end;
        dashed(
            &mut chart,
            [(0.0, u_hi), (t_end, u_hi)].into_iter(),
            BLACK,
            "u_max",
        )?;
        dotted(
            &mut chart,
            [(0.0, u_lo), (t_end, u_lo)].into_iter(),
            BLACK,
            "u_min",
        )?;
        legend(&mut chart)
    }

    /// The command: on a symmetric-log axis when a few samples (a command clamped at xi,
    /// say) are decades above the rest, which a linear axis would flatten to zero.
    fn command_panel(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let axis = ValueAxis::auto(self.records().map(|r| r.u_c));
        let mut chart = panel(area, "command u_c", self.t_end, axis)?;
        draw_runs(&mut chart, self.curves, |r| r.u_c)?;
        legend(&mut chart)
    }

    /// Estimate k of every run, with the unknown's true value where it is known.
    fn estimate_panel(
        &self,
        area: &Area<'_>,
        k: usize,
        truth: Option<f64>,
    ) -> Result<(), PlotError> {
        let estimate = move |r: &Record| r.theta_hat.get(k).copied().unwrap_or(f64::NAN);
        let values = self.records().map(estimate).filter(|v| v.is_finite());
        let axis = ValueAxis::linear(values.chain(truth));
        let name = (self.curves.iter())
            .find_map(|c| c.trace.estimate_names.get(k))
            .map_or("?", String::as_str);
        let caption = format!("estimate of {name}");
        let mut chart = panel(area, &caption, self.t_end, axis)?;
        draw_runs(&mut chart, self.curves, estimate)?;
        if let Some(value) = truth {
            let line = [(0.0, value), (self.t_end, value)].into_iter();
            dashed(&mut chart, line, BLACK, &format!("true {name}"))?;
        }
        legend(&mut chart)
    }

    /// The tracking error, with the error bounds -alpha and beta where the runs have them.
    fn error_panel(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let e_range = ValueAxis::linear(self.records().flat_map(|r| {
            let (lo, hi) = r
                .bounds
                .map_or((r.error, r.error), |b| (b.lo - r.y_d, b.hi - r.y_d));
            [r.error, lo, hi]
        }));
        let mut chart = panel(area, "tracking error y - y_d", self.t_end, e_range)?;
        draw_runs(&mut chart, self.curves, |r| r.error)?;
        if self.bounded
            && let Some(trace) = self.reference
        {
            let margin = |side: fn(Interval, f64) -> f64| {
                trace
                    .records
                    .iter()
                    .filter_map(move |r| r.bounds.map(|b| (r.t, side(b, r.y_d))))
            };
            dotted(&mut chart, margin(|b, y_d| b.hi - y_d), RED, "beta")?;
            dashed(&mut chart, margin(|b, y_d| b.lo - y_d), RED, "-alpha")?;
        }
        legend(&mut chart)
    }
}

fn panel<'a>(
    area: &DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    caption: &str,
    t_end: f64,
    values: ValueAxis,
) -> Result<Panel<'a>, PlotError> {
    let labels = values.clone();
    let tick = move |v: &f64| labels.label(*v);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, values)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(plot_error)?;
    Ok(chart)
}

fn draw_runs(
    chart: &mut Panel<'_>,
    curves: &[Curve<'_>],
    value: impl Fn(&crate::trace::Record) -> f64,
) -> Result<(), PlotError> {
    for (i, curve) in curves.iter().enumerate() {
        let points = curve.trace.records.iter().map(|r| (r.t, value(r)));
        run_line(chart, i, curve.label, points)?;
    }
    Ok(())
}

/// Run `i`'s line, in its palette colour, its non-finite values left out, with its label.
fn run_line(
    chart: &mut Panel<'_>,
    i: usize,
    label: &str,
    points: impl Iterator<Item = (f64, f64)>,
) -> Result<(), PlotError> {
    let color = PALETTE[i % PALETTE.len()];
    let points: Vec<(f64, f64)> = points.filter(|p| p.1.is_finite()).collect();
    chart
        .draw_series(LineSeries::new(points, color.stroke_width(2)))
        .map_err(plot_error)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    Ok(())
}

/// The two line patterns of the reference and bound lines.
#[derive(Clone, Copy)]
enum Pattern {
    Dashed,
    Dotted,
}

/// A reference or bound line: dashes or dots, with a legend entry drawn the same way.
fn patterned(
    chart: &mut Panel<'_>,
    points: impl Iterator<Item = (f64, f64)>,
    color: RGBColor,
    label: &str,
    pattern: Pattern,
) -> Result<(), PlotError> {
    let points: Vec<(f64, f64)> = points.collect();
    let (dash, gap, width) = match pattern {
        Pattern::Dashed => (8, 5, 1),
        Pattern::Dotted => (2, 4, 2),
    };
    chart
        .draw_series(DashedLineSeries::new(
            points,
            dash,
            gap,
            color.stroke_width(width),
        ))
        .map_err(plot_error)?
        .label(label)
        .legend(move |(x, y)| {
            let mark = |from: i32, to: i32| {
                PathElement::new(vec![(from, 0), (to, 0)], color.stroke_width(width))
            };
            match pattern {
                Pattern::Dashed => {
                    EmptyElement::at((x, y)) + mark(0, 5) + mark(7, 12) + mark(14, 19)
                }
                Pattern::Dotted => {
                    EmptyElement::at((x, y)) + mark(1, 3) + mark(9, 11) + mark(17, 19)
                }
            }
        });
    Ok(())
}

fn dashed(
    chart: &mut Panel<'_>,
    points: impl Iterator<Item = (f64, f64)>,
    color: RGBColor,
    label: &str,
) -> Result<(), PlotError> {
    patterned(chart, points, color, label, Pattern::Dashed)
}

fn dotted(
    chart: &mut Panel<'_>,
    points: impl Iterator<Item = (f64, f64)>,
    color: RGBColor,
    label: &str,
) -> Result<(), PlotError> {
    patterned(chart, points, color, label, Pattern::Dotted)
}

fn legend(chart: &mut Panel<'_>) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(plot_error)
}

/// One panel of a scatter figure: candidates of a sweep, say, one metric against another.
pub struct ScatterPanel<'a> {
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// Drawn as filled circles.
    pub feasible: &'a [(f64, f64)],
    /// Drawn as small grey rings.
    pub infeasible: &'a [(f64, f64)],
    /// Joined by a line, in order: a Pareto front.
    pub front: &'a [(f64, f64)],
}

/// Draws scatter panels side by side into an SVG file.
pub fn scatter(path: &Path, title: &str, panels: &[ScatterPanel<'_>]) -> Result<(), PlotError> {
    if panels.is_empty() {
        return Err(PlotError::NoColumns);
    }
    let result = (|| {
        let root = SVGBackend::new(path, (600 * panels.len() as u32, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(plot_error)?;
        for (p, area) in panels
            .iter()
            .zip(root.split_evenly((1, panels.len())).iter())
        {
            let all = || p.feasible.iter().chain(p.infeasible).chain(p.front);
            let x = ValueAxis::linear(all().map(|q| q.0)).range();
            // A magnitude (peak |u_c|) that spans decades is drawn on a log scale.
            let y = ValueAxis::auto(all().map(|q| q.1));
            let labels = y.clone();
            let tick = move |v: &f64| labels.label(*v);
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(X_LABEL_AREA)
                .y_label_area_size(70)
                .build_cartesian_2d(x, y)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(p.x_label)
                .y_desc(p.y_label)
                .y_label_formatter(&tick)
                .draw()
                .map_err(plot_error)?;
            chart
                .draw_series(
                    p.infeasible
                        .iter()
                        .map(|&q| Circle::new(q, 3, RGBColor(150, 150, 150).stroke_width(1))),
                )
                .map_err(plot_error)?
                .label("infeasible")
                .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(150, 150, 150).stroke_width(1)));
            chart
                .draw_series(
                    p.feasible
                        .iter()
                        .map(|&q| Circle::new(q, 3, PALETTE[0].filled())),
                )
                .map_err(plot_error)?
                .label("feasible")
                .legend(|(x, y)| Circle::new((x, y), 3, PALETTE[0].filled()));
            chart
                .draw_series(LineSeries::new(
                    p.front.iter().copied(),
                    RED.stroke_width(2),
                ))
                .map_err(plot_error)?
                .label("Pareto front")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RED.stroke_width(2)));
            legend(&mut chart)?;
        }
        root.present().map_err(plot_error)
    })();
    at_path(path, result)
}

/// One line of a log-log figure, through its points in order.
pub struct LogLogLine<'a> {
    pub label: &'a str,
    /// Points with x and y above zero; others cannot be drawn on log axes and are skipped.
    pub points: &'a [(f64, f64)],
    /// Drawn dashed: a reference, as against a measurement.
    pub dashed: bool,
}

/// Draws lines on log-log axes into an SVG file, each with a marker at every point: how
/// counts grow with a size, where a power law is a straight line.
///
/// The x axis is labelled at `x_ticks`, the sizes measured (a log axis labels only powers of
/// ten by itself, and the sizes are often all between two of them).
pub fn log_log(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    x_ticks: &[f64],
    lines: &[LogLogLine<'_>],
) -> Result<(), PlotError> {
    let Some(((x_lo, x_hi), (y_lo, y_hi))) = log_extent(lines) else {
        return Err(PlotError::NoColumns);
    };
    let result = (|| {
        let root = SVGBackend::new(path, (760, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x_lo / 1.1..x_hi * 1.1)
                    .log_scale()
                    .with_key_points(x_ticks.to_vec()),
                (y_lo / 1.3..y_hi * 1.3).log_scale(),
            )
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|x| format!("{x}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()
            .map_err(plot_error)?;
        for (index, line) in lines.iter().enumerate() {
            let color = if line.dashed {
                RGBColor(90, 90, 90)
            } else {
                LINE_PALETTE[index % LINE_PALETTE.len()]
            };
            let points: Vec<(f64, f64)> = line
                .points
                .iter()
                .filter(|p| log_drawable(p))
                .copied()
                .collect();
            let style = color.stroke_width(2);
            if line.dashed {
                chart
                    .draw_series(DashedLineSeries::new(points.iter().copied(), 6, 4, style))
                    .map_err(plot_error)?
                    .label(line.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
            } else {
                chart
                    .draw_series(LineSeries::new(points.iter().copied(), style))
                    .map_err(plot_error)?
                    .label(line.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
            }
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(plot_error)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .draw()
            .map_err(plot_error)?;
        root.present().map_err(plot_error)
    })();
    at_path(path, result)
}

/// Whether a point can be drawn on log axes: both coordinates finite and above zero.
fn log_drawable(&(x, y): &(f64, f64)) -> bool {
    x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()
}

/// The ranges of x and of y over every drawable point of the lines; `None` where no point
/// is drawable.
fn log_extent(lines: &[LogLogLine<'_>]) -> Option<((f64, f64), (f64, f64))> {
    let all: Vec<(f64, f64)> = lines
        .iter()
        .flat_map(|line| line.points.iter().filter(|p| log_drawable(p)).copied())
        .collect();
    if all.is_empty() {
        return None;
    }
    let bounds = |values: &mut dyn Iterator<Item = f64>| {
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
    };
    Some((
        bounds(&mut all.iter().map(|p| p.0)),
        bounds(&mut all.iter().map(|p| p.1)),
    ))
}

/// Colours of a log-log figure's measured lines, in order.
const LINE_PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// What a box of a certification proved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxOutcome {
    Certified,
    Refuted,
    Undecided,
}

/// A box of a certification in two chosen coordinates: its sides in each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneBox {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub outcome: BoxOutcome,
}

/// Draws a certification's boxes in one plane into an SVG file: certified boxes green,
/// undecided grey, refuted red (drawn in that order, so no refuted box is hidden), and the
/// points of a counterexample as black crosses.
pub fn boxes(
    path: &Path,
    title: &str,
    labels: (&str, &str),
    boxes: &[PlaneBox],
    points: &[(f64, f64)],
) -> Result<(), PlotError> {
    if boxes.is_empty() {
        return Err(PlotError::NoColumns);
    }
    let result = (|| {
        let root = SVGBackend::new(path, (760, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(plot_error)?;
        let x_axis = ValueAxis::linear(boxes.iter().flat_map(|b| [b.x.0, b.x.1]));
        let (x, y) = (
            x_axis.range(),
            ValueAxis::linear(boxes.iter().flat_map(|b| [b.y.0, b.y.1])),
        );
        let (x_tick, y_tick) = plane_ticks(&x_axis, &y);
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(labels.0)
            .y_desc(labels.1)
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .draw()
            .map_err(plot_error)?;
        let styles = [
            (BoxOutcome::Certified, RGBColor(120, 190, 120), "certified"),
            (BoxOutcome::Undecided, RGBColor(190, 190, 190), "undecided"),
            (BoxOutcome::Refuted, RGBColor(220, 60, 60), "refuted"),
        ];
        for (outcome, color, label) in styles {
            let drawn: Vec<&PlaneBox> = boxes.iter().filter(|b| b.outcome == outcome).collect();
            if drawn.is_empty() {
                continue;
            }
            chart
                .draw_series(drawn.iter().map(|b| {
                    Rectangle::new([(b.x.0, b.y.0), (b.x.1, b.y.1)], color.mix(0.55).filled())
                }))
                .map_err(plot_error)?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                });
            chart
                .draw_series(drawn.iter().map(|b| {
                    Rectangle::new([(b.x.0, b.y.0), (b.x.1, b.y.1)], color.stroke_width(1))
                }))
                .map_err(plot_error)?;
        }
        if !points.is_empty() {
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|&p| Cross::new(p, 6, BLACK.stroke_width(2))),
                )
                .map_err(plot_error)?
                .label("counterexample")
                .legend(|(x, y)| Cross::new((x, y), 6, BLACK.stroke_width(2)));
        }
        legend(&mut chart)?;
        root.present().map_err(plot_error)
    })();
    at_path(path, result)
}

/// A level set in one plane, as a figure draws it: the grid's cells inside the set, the
/// box it lies in, and the starts to place against it.
pub struct LevelSet<'a> {
    /// The cells of the grid inside the set, each as its corners (x_lo, y_lo, x_hi, y_hi).
    pub cells: &'a [(f64, f64, f64, f64)],
    /// The box, as (x_lo, y_lo, x_hi, y_hi).
    pub frame: (f64, f64, f64, f64),
    /// Each start: its name, its coordinates in the plane and whether it is inside.
    pub starts: &'a [(String, f64, f64, bool)],
}

/// The tick labels of a plane's two value axes, as every panel labels its values
/// (`ValueAxis::label`: no `-0.0`, trailing zeros cut).
fn plane_ticks(
    x: &ValueAxis,
    y: &ValueAxis,
) -> (
    impl Fn(&f64) -> String + use<>,
    impl Fn(&f64) -> String + use<>,
) {
    let (x, y) = (x.clone(), y.clone());
    (move |v: &f64| x.label(*v), move |v: &f64| y.label(*v))
}

/// Draws a level set into an SVG file: its cells filled, the box outlined, the starts
/// inside as green dots and the others as red crosses, each with its name.
pub fn level_set(
    path: &Path,
    title: &str,
    labels: (&str, &str),
    set: &LevelSet<'_>,
) -> Result<(), PlotError> {
    let result = (|| {
        let root = SVGBackend::new(path, (760, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(plot_error)?;
        let (x0, y0, x1, y1) = set.frame;
        let xs = [x0, x1].into_iter().chain(set.starts.iter().map(|s| s.1));
        let ys = [y0, y1].into_iter().chain(set.starts.iter().map(|s| s.2));
        let x_axis = ValueAxis::linear(xs);
        let (x, y) = (x_axis.range(), ValueAxis::linear(ys));
        let (x_tick, y_tick) = plane_ticks(&x_axis, &y);
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(labels.0)
            .y_desc(labels.1)
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .draw()
            .map_err(plot_error)?;
        let fill = RGBColor(120, 190, 120);
        chart
            .draw_series(
                set.cells
                    .iter()
                    .map(|&(a, b, c, d)| Rectangle::new([(a, b), (c, d)], fill.mix(0.6).filled())),
            )
            .map_err(plot_error)?
            .label("the invariant set")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], fill.filled()));
        chart
            .draw_series([Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(2))])
            .map_err(plot_error)?
            .label("the certified box")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], BLACK.stroke_width(2)));
        for (inside, color) in [
            (true, RGBColor(20, 120, 20)),
            (false, RGBColor(200, 30, 30)),
        ] {
            let drawn: Vec<&(String, f64, f64, bool)> =
                set.starts.iter().filter(|s| s.3 == inside).collect();
            if drawn.is_empty() {
                continue;
            }
            let label = if inside {
                "start inside"
            } else {
                "start not inside"
            };
            chart
                .draw_series(drawn.iter().map(|s| {
                    EmptyElement::at((s.1, s.2))
                        + Circle::new((0, 0), 5, color.filled())
                        + Text::new(s.0.clone(), (8, -14), ("sans-serif", 14))
                }))
                .map_err(plot_error)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, color.filled()));
        }
        legend(&mut chart)?;
        root.present().map_err(plot_error)
    })();
    at_path(path, result)
}
