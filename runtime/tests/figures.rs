//! The figures, read back from their SVG: a command clamped at ±xi gets a symmetric-log
//! axis whose ticks are decades, so the other samples stay visible; a peak |u_c| that spans
//! decades gets one too; no axis title overlaps the tick labels above it; and the planes of
//! `certify`'s figures label their ticks as the panels do, with no `-0.0`.

use backstep_runtime::Interval;
use backstep_runtime::plot::{
    BoxOutcome, Column, Curve, LevelSet, PlaneBox, ScatterPanel, boxes, four_panels, level_set,
    scatter,
};
use backstep_runtime::trace::{Record, Trace};

/// A `<text>` element of an SVG: where it is drawn, its size and anchor, and what it says.
#[derive(Debug)]
struct Text {
    y: f64,
    dy: String,
    anchor: String,
    size: f64,
    text: String,
}

/// Every `<text>` element of an SVG file, in document order.
fn texts(svg: &str) -> Vec<Text> {
    let attribute = |attributes: &str, name: &str| -> String {
        let key = format!(" {name}=\"");
        let start = attributes.find(&key).map(|i| i + key.len());
        start
            .and_then(|s| {
                attributes[s..]
                    .find('"')
                    .map(|e| attributes[s..s + e].to_owned())
            })
            .unwrap_or_default()
    };
    svg.split("<text")
        .skip(1)
        .filter_map(|element| {
            let (attributes, rest) = element.split_once('>')?;
            let (text, _) = rest.split_once("</text>")?;
            let attributes = format!(" {attributes}");
            Some(Text {
                y: attribute(&attributes, "y").parse().ok()?,
                dy: attribute(&attributes, "dy"),
                anchor: attribute(&attributes, "text-anchor"),
                size: attribute(&attributes, "font-size").parse().ok()?,
                text: text.trim().to_owned(),
            })
        })
        .collect()
}

/// The y-axis tick labels (right-aligned numbers) between two texts, as numbers.
fn y_ticks(texts: &[Text], from: &str, to: Option<&str>) -> Vec<f64> {
    let start = texts
        .iter()
        .position(|t| t.text == from)
        .expect("the panel's caption");
    let end = to.map_or(texts.len(), |to| {
        start
            + texts[start..]
                .iter()
                .position(|t| t.text == to)
                .expect("the next caption")
    });
    texts[start..end]
        .iter()
        .filter(|t| t.anchor == "end")
        .filter_map(|t| t.text.parse().ok())
        .collect()
}

/// Whether the nonzero ticks are decades: each a power of ten times one magnitude, and the
/// largest at least a hundred times the smallest.
fn are_decades(ticks: &[f64]) -> bool {
    let magnitudes: Vec<f64> = ticks
        .iter()
        .filter(|v| **v != 0.0)
        .map(|v| v.abs())
        .collect();
    let (Some(small), Some(large)) = (
        magnitudes.iter().copied().reduce(f64::min),
        magnitudes.iter().copied().reduce(f64::max),
    ) else {
        return false;
    };
    large >= 100.0 * small
        && magnitudes.iter().all(|m| {
            let k = (m / small).log10();
            (k - k.round()).abs() < 1e-9
        })
}

fn record(t: f64, u_c: f64) -> Record {
    Record {
        t,
        x: vec![0.3 * t.sin(), 0.0],
        y_d: 0.3 * t.sin(),
        u: 0.1 * t.cos(),
        u_c,
        u_c_requested: u_c,
        error: 0.0,
        v: 0.0,
        v_dot: 0.0,
        phi: vec![0.0; 2],
        eta: vec![0.0; 2],
        margins: None,
        bounds: None,
        theta_hat: Vec::new(),
    }
}

/// The paper's sampled runs in miniature: u_c of size 1, clamped at ±1000 for a moment.
fn clamped_trace() -> Trace {
    let records = (0..=1000)
        .map(|i| {
            let t = f64::from(i) * 0.01;
            let u_c = match i {
                20..=30 => -1000.0,
                31..=35 => 1000.0,
                _ => (2.0 * t).sin() * 0.8,
            };
            record(t, u_c)
        })
        .collect();
    Trace {
        state_names: vec!["x1".into(), "x2".into()],
        estimate_names: Vec::new(),
        records,
    }
}

fn draw(trace: &Trace) -> Vec<Text> {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("figure.svg");
    let column = Column {
        title: "sampled",
        curves: vec![Curve { label: "C1", trace }],
        true_estimates: &[],
    };
    four_panels(&path, "clamped", &[column], Interval { lo: -0.5, hi: 0.75 }).expect("drawn");
    texts(&std::fs::read_to_string(&path).expect("the SVG"))
}

#[test]
fn a_clamped_command_is_drawn_on_a_symmetric_log_axis() {
    let texts = draw(&clamped_trace());
    let ticks = y_ticks(&texts, "command u_c", Some("tracking error y - y_d"));
    assert!(are_decades(&ticks), "u_c ticks {ticks:?}");
    for v in [-1000.0, 1000.0, 0.0] {
        assert!(ticks.contains(&v), "{v} among the u_c ticks {ticks:?}");
    }
    // The other panels stay linear: evenly spaced ticks.
    let ticks = y_ticks(&texts, "input u", Some("command u_c"));
    let steps: Vec<f64> = ticks.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        steps.windows(2).all(|w| (w[0] - w[1]).abs() < 1e-9),
        "u ticks {ticks:?}"
    );
}

#[test]
fn a_command_of_one_size_keeps_a_linear_axis() {
    let mut trace = clamped_trace();
    for r in &mut trace.records {
        r.u_c = (2.0 * r.t).sin() * 0.8;
    }
    let texts = draw(&trace);
    let ticks = y_ticks(&texts, "command u_c", Some("tracking error y - y_d"));
    assert!(!are_decades(&ticks), "u_c ticks {ticks:?}");
    assert!(ticks.len() >= 3, "{ticks:?}");
}

/// An axis title below a panel (`t [s]`, drawn above its baseline) clears the tick labels
/// above it (drawn below theirs): the labels' bottom is above the title's top.
#[test]
fn axis_titles_clear_the_tick_labels() {
    let texts = draw(&clamped_trace());
    let titles: Vec<&Text> = texts.iter().filter(|t| t.text == "t [s]").collect();
    assert_eq!(titles.len(), 4, "one per panel");
    for title in titles {
        assert_eq!(title.dy, "-0.5ex", "drawn above its y");
        let above = texts
            .iter()
            .filter(|t| t.anchor == "middle" && t.dy == "0.76em" && t.y < title.y)
            .filter(|t| t.text.parse::<f64>().is_ok())
            .map(|t| t.y + t.size)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            above <= title.y - title.size,
            "tick labels end at {above}, `t [s]` starts at {}",
            title.y - title.size
        );
    }
}

#[test]
fn a_peak_command_that_spans_decades_is_drawn_on_a_log_axis() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("pareto.svg");
    let feasible: Vec<(f64, f64)> = (1..=40)
        .map(|i| (f64::from(i) * 0.1, 0.5 + f64::from(i % 7) * 0.2))
        .collect();
    let infeasible = [(0.5, 1000.0), (0.7, 1000.0)];
    scatter(
        &path,
        "sweep",
        &[ScatterPanel {
            x_label: "iae",
            y_label: "peak |u_c|",
            feasible: &feasible,
            infeasible: &infeasible,
            front: &feasible[..3],
        }],
    )
    .expect("drawn");
    let texts = texts(&std::fs::read_to_string(&path).expect("the SVG"));
    let ticks: Vec<f64> = texts
        .iter()
        .filter(|t| t.anchor == "end")
        .filter_map(|t| t.text.parse().ok())
        .collect();
    assert!(are_decades(&ticks), "peak |u_c| ticks {ticks:?}");
    assert!(ticks.contains(&1000.0), "{ticks:?}");
}

/// The plane figures (`boxes.svg`, `invariant.svg`) label a tick at zero `0`, as the panels
/// do; plotters' own labels printed `-0.0` for a tick that rounding put just below zero.
#[test]
fn the_planes_label_zero_as_0_never_minus_0() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Sides whose ticks step through zero in tenths: a sum of steps lands on -1e-17 or so.
    let (x0, x1, y0, y1) = (-0.7, 0.5, -0.3, 0.9);
    let cells = [(x0, y0, 0.1, 0.2)];
    let starts = [("S1".to_owned(), 0.0, 0.0, true)];
    let set = LevelSet {
        cells: &cells,
        frame: (x0, y0, x1, y1),
        starts: &starts,
    };
    let invariant = dir.path().join("invariant.svg");
    level_set(&invariant, "a level set", ("x1", "x2"), &set).expect("drawn");
    let drawn = [PlaneBox {
        x: (x0, x1),
        y: (y0, y1),
        outcome: BoxOutcome::Certified,
    }];
    let plane = dir.path().join("boxes.svg");
    boxes(&plane, "boxes", ("x1", "x2"), &drawn, &[]).expect("drawn");
    for path in [invariant, plane] {
        let texts = texts(&std::fs::read_to_string(&path).expect("the SVG"));
        let numbers: Vec<&str> = (texts.iter())
            .map(|t| t.text.as_str())
            .filter(|t| t.parse::<f64>().is_ok())
            .collect();
        assert!(
            numbers.contains(&"0"),
            "{}: a tick at zero labelled 0 among {numbers:?}",
            path.display()
        );
        for label in &numbers {
            assert!(
                !label.starts_with("-0") || label.parse::<f64>().is_ok_and(|v| v != 0.0),
                "{}: the tick label {label} is a negative zero",
                path.display()
            );
            assert!(
                !(label.contains('.') && label.ends_with('0')),
                "{}: the tick label {label} keeps trailing zeros",
                path.display()
            );
        }
    }
}
