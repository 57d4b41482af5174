//! `backstep certify` for a scenario: its `[certify]` table read and validated, the scenario
//! made a `backstep_certify::Problem`, and the certificate's files (`certificate.json`,
//! `boxes.svg`) and table.

use crate::error::Error;
use crate::files::Staged;
use crate::progress::{Progress, Task};
use crate::scenario::{Problems, Scenario, ScenarioError};
use backstep_certify::{
    Barrier, Certificate, DEFAULT_MAX_BOXES, MAX_BOXES_LIMIT, Outcome, Problem, Region, TimeSignal,
    Watch, WitnessPoint,
};
use backstep_eval::Enclosure;
use backstep_runtime::plot::{PlaneBox, boxes as draw_boxes};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use toml::Spanned;

/// A `[certify]` table, validated: the operating region and the bisection's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct CertifyTable {
    /// The box in (x, u, t).
    pub region: Region,
    /// Barrier law only: certify for y_lo + m <= y <= y_hi - m.
    pub output_margin: f64,
    pub max_boxes: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCertify {
    x: Spanned<Vec<Spanned<Vec<f64>>>>,
    u: Option<Spanned<Vec<f64>>>,
    t: Option<Spanned<Vec<f64>>>,
    output_margin: Option<Spanned<f64>>,
    max_boxes: Option<Spanned<i64>>,
}

/// An interval of the table: two finite numbers, the first no larger than the second.
fn interval(
    key: &str,
    value: &Spanned<Vec<f64>>,
    problems: &mut Problems<'_>,
) -> Option<Enclosure> {
    let message = match value.get_ref().as_slice() {
        &[lo, hi] if lo.is_finite() && hi.is_finite() && lo <= hi => {
            return Some(Enclosure { lo, hi });
        }
        &[lo, hi] if lo.is_finite() && hi.is_finite() => {
            format!("[{lo}, {hi}] is inverted; write [low, high]")
        }
        &[lo, hi] => format!("[{lo}, {hi}] is not two finite numbers"),
        other => format!(
            "an interval is [low, high], two numbers, not {} of them",
            other.len()
        ),
    };
    problems.report_at(key, value, message);
    None
}

impl CertifyTable {
    /// Reads and validates the scenario's `[certify]` table, every problem with its key and
    /// line.
    pub fn from_scenario(scenario: &Scenario) -> Result<CertifyTable, ScenarioError> {
        let (raw, at): (RawCertify, usize) = scenario.table(
            "certify",
            "[certify] table",
            "the scenario has no [certify] table; add one with the operating box, x = [[lo, hi], …] (see docs/certify.md)",
        )?;
        let file = scenario.path().display().to_string();
        let mut problems = Problems::new(&file, Some(scenario.text()));
        let x = states(&raw, scenario.order(), &mut problems);
        let u = match &raw.u {
            Some(u) => interval("certify.u", u, &mut problems),
            None => default_u(scenario, at, &mut problems),
        };
        let t = match &raw.t {
            Some(t) => interval("certify.t", t, &mut problems),
            None => Some(Enclosure {
                lo: 0.0,
                hi: scenario.run().t_end,
            }),
        };
        let output_margin = output_margin(&raw, scenario, &mut problems);
        let max_boxes = max_boxes(&raw, &mut problems);
        problems.finish()?;
        let (Some(u), Some(t)) = (u, t) else {
            unreachable!("a missing interval is a reported problem")
        };
        let table = CertifyTable {
            region: Region::new(x.into_iter().flatten().collect(), u, t),
            output_margin,
            max_boxes,
        };
        table.check_against_bounds(scenario, &raw.x)?;
        Ok(table)
    }

    /// For the barrier law: the box's output range must reach the band the bounds leave
    /// (with the margin) somewhere on the horizon, or there is nothing to certify.
    fn check_against_bounds(
        &self,
        scenario: &Scenario,
        key: &Spanned<Vec<Spanned<Vec<f64>>>>,
    ) -> Result<(), ScenarioError> {
        let Some(bounds) = scenario.bounds() else {
            return Ok(());
        };
        let t = self.region.time();
        let lower = bounds.lower.enclose(t, 0);
        let upper = bounds.upper.enclose(t, 0);
        let y = self.region.state(0);
        let (band_lo, band_hi) = (lower.lo + self.output_margin, upper.hi - self.output_margin);
        if y.hi < band_lo || y.lo > band_hi || band_lo > band_hi {
            let mut problems = Problems::new(
                &scenario.path().display().to_string(),
                Some(scenario.text()),
            );
            problems.report_at(
                "certify.x",
                key,
                format!(
                    "the output's range [{}, {}] lies outside the bounds over t in [{}, {}] (y_lo >= {}, y_hi <= {}, margin {}): the barrier law is defined only between them",
                    y.lo, y.hi, t.lo, t.hi, lower.lo, upper.hi, self.output_margin
                ),
            );
            return problems.finish();
        }
        Ok(())
    }
}

/// The states' intervals, one per state.
fn states(raw: &RawCertify, n: usize, problems: &mut Problems<'_>) -> Vec<Option<Enclosure>> {
    let x: Vec<Option<Enclosure>> = raw
        .x
        .get_ref()
        .iter()
        .enumerate()
        .map(|(i, v)| interval(&format!("certify.x[{i}]"), v, problems))
        .collect();
    if x.len() != n {
        problems.report_at(
            "certify.x",
            &raw.x,
            format!(
                "{} intervals, but the plant has {n} states: give one per state",
                x.len()
            ),
        );
    }
    x
}

/// The barrier law's output margin, 0 unless the table gives one.
fn output_margin(raw: &RawCertify, scenario: &Scenario, problems: &mut Problems<'_>) -> f64 {
    match (&raw.output_margin, scenario.bounds().is_some()) {
        (None, _) => 0.0,
        (Some(m), true) if m.get_ref().is_finite() && *m.get_ref() >= 0.0 => *m.get_ref(),
        (Some(m), true) => {
            problems.report_at(
                "certify.output_margin",
                m,
                format!("{} must be a finite number >= 0", m.get_ref()),
            );
            0.0
        }
        (Some(m), false) => {
            problems.report_at(
                "certify.output_margin",
                m,
                "is the barrier law's: this scenario has no [bounds], so its output has no margin to keep",
            );
            0.0
        }
    }
}

/// The bisection's work limit, [`DEFAULT_MAX_BOXES`] unless the table gives one.
fn max_boxes(raw: &RawCertify, problems: &mut Problems<'_>) -> usize {
    let Some(m) = &raw.max_boxes else {
        return DEFAULT_MAX_BOXES;
    };
    match usize::try_from(*m.get_ref()) {
        Ok(v) if (1..=MAX_BOXES_LIMIT).contains(&v) => v,
        _ => {
            problems.report_at(
                "certify.max_boxes",
                m,
                format!("{} must be 1 to {MAX_BOXES_LIMIT}", m.get_ref()),
            );
            DEFAULT_MAX_BOXES
        }
    }
}

/// u's range when the table gives none: Theorem 1's interval for the scenario's xi, in
/// sampled semantics, where the sampled controller keeps u in it.
fn default_u(scenario: &Scenario, at: usize, problems: &mut Problems<'_>) -> Option<Enclosure> {
    let Some(xi) = scenario.run().sampled_xi() else {
        problems.report(
            "certify.u",
            Some(at),
            "give u's range, u = [lo, hi]: the default is Theorem 1's interval for xi, which holds in sampled semantics",
        );
        return None;
    };
    let actuator =
        backstep_runtime::Actuator::new(scenario.actuator(), scenario.tapes().gamma()).ok()?;
    let i = actuator.theorem1_interval(xi);
    Some(Enclosure { lo: i.lo, hi: i.hi })
}

/// Certifies the scenario's law over the table's region (see `backstep_certify::certify`),
/// telling `progress` of the boxes examined; `cancel`, when raised, stops it between
/// generations.
pub fn certify_scenario(
    scenario: &Scenario,
    table: &CertifyTable,
    progress: &dyn Progress,
    cancel: Option<&AtomicBool>,
) -> Result<Outcome, Error> {
    let barrier = scenario.bounds().map(|b| Barrier {
        lower: &b.lower as &dyn TimeSignal,
        upper: &b.upper as &dyn TimeSignal,
        delta: b.delta,
        output_margin: table.output_margin,
    });
    let problem = Problem {
        tapes: scenario.tapes(),
        params: scenario.params(),
        gains: scenario.gains(),
        actuator: scenario.actuator(),
        reference: scenario.reference() as &dyn TimeSignal,
        barrier,
        region: table.region.clone(),
        max_boxes: table.max_boxes,
        float: scenario.float(),
        xi: scenario.run().sampled_xi(),
    };
    progress.start(Task::Certifying, table.max_boxes as u64);
    let examined = |boxes: usize| progress.advance(boxes as u64);
    let outcome = backstep_certify::certify(
        &problem,
        &Watch {
            examined: &examined,
            cancel,
        },
    );
    progress.finish();
    Ok(outcome?)
}

/// `certificate.json`: the scenario's name, then the certificate.
#[derive(Serialize)]
pub struct CertificateFile<'a> {
    pub scenario: String,
    #[serde(flatten)]
    pub certificate: &'a Certificate,
}

/// The two coordinates of the figure, by state name (`plane = "x1,x2"`); the first two
/// states by default, or x1 against u for a first-order plant.
pub fn plane(scenario: &Scenario, names: Option<&str>) -> Result<(usize, usize), Error> {
    let states = scenario.tapes().state_names();
    let n = states.len();
    let Some(names) = names else {
        return Ok(if n >= 2 { (0, 1) } else { (0, n) });
    };
    let index = |name: &str| -> Option<usize> {
        let name = name.trim();
        states
            .iter()
            .position(|s| s == name)
            .or_else(|| match name {
                "u" => Some(n),
                "t" => Some(n + 1),
                _ => None,
            })
    };
    let refuse = || Error::Setting {
        setting: "plane",
        value: names.to_owned(),
        requirement: format!("give two of {}, u, t, as x1,x2", states.join(", ")),
    };
    let (a, b) = names.split_once(',').ok_or_else(refuse)?;
    match (index(a), index(b)) {
        (Some(a), Some(b)) if a != b => Ok((a, b)),
        _ => Err(refuse()),
    }
}

/// The table `backstep certify` prints.
pub fn certificate_table(scenario: &Scenario, certificate: &Certificate) -> String {
    let mut out = format!(
        "{} ({} law): {}\n",
        scenario.stem(),
        certificate.law,
        certificate.status
    );
    let b = &certificate.boxes;
    out.push_str(&format!(
        "boxes: {} certified, {} refuted, {} undecided (undecided volume {:.3e})\n",
        b.certified, b.refuted, b.undecided, certificate.undecided_volume
    ));
    if let Some([lo, hi]) = certificate.uc_bound {
        out.push_str(&format!("u_c in [{lo:.6e}, {hi:.6e}]"));
        match (certificate.xi, certificate.clamp_free) {
            (Some(xi), Some(true)) => out.push_str(&format!(
                ", within xi = {xi}: the sampled controller never clamps in the box\n"
            )),
            (Some(xi), Some(false)) => out.push_str(&format!(
                ", beyond xi = {xi}: the sampled controller may clamp\n"
            )),
            _ => out.push('\n'),
        }
    }
    if let Some(f32) = &certificate.f32 {
        match f32.uc_error_bound {
            Some(bound) => out.push_str(&format!(
                "f32 law: |u_c(f32) - u_c| <= {bound:.3e} over the box (first order)"
            )),
            None => out.push_str("f32 law: no finite bound on its rounding over the box"),
        }
        out.push_str(if f32.in_range {
            ", every value within f32's range\n"
        } else {
            ", and a value may leave f32's range (overflow)\n"
        });
    }
    if let Some(c) = &certificate.counterexample {
        out.push_str(&format!("counterexample: {} {}\n", c.signal, c.reason));
        for p in &c.points {
            out.push_str(&format!("  at x = {:?}, u = {}, t = {}", p.x, p.u, p.t));
            if let Some(v) = p.value {
                out.push_str(&format!(": {v:e}"));
            }
            out.push('\n');
        }
    }
    out
}

/// Writes `certificate.json` and `boxes.svg` into `out`, together or not at all.
pub fn write_certificate(
    out: &Path,
    scenario: &Scenario,
    outcome: &Outcome,
    plane: (usize, usize),
) -> Result<Vec<PathBuf>, Error> {
    let mut files = Staged::new(out)?;
    let file = CertificateFile {
        scenario: scenario.stem(),
        certificate: &outcome.certificate,
    };
    let json = serde_json::to_string_pretty(&file)
        .map_err(|e| Error::Internal(format!("the certificate as JSON: {e}")))?;
    files.write("certificate.json", json + "\n")?;
    boxes_figure(&files.path("boxes.svg"), scenario, outcome, plane)?;
    files.add("boxes.svg");
    files.commit()
}

/// `boxes.svg`: the final boxes in the plane of two coordinates, and the counterexample's
/// points.
fn boxes_figure(
    path: &Path,
    scenario: &Scenario,
    outcome: &Outcome,
    plane: (usize, usize),
) -> Result<(), Error> {
    let names: Vec<String> = scenario
        .tapes()
        .state_names()
        .iter()
        .cloned()
        .chain(["u".to_owned(), "t".to_owned()])
        .collect();
    let drawn: Vec<PlaneBox> = outcome
        .boxes
        .iter()
        .map(|(r, outcome)| PlaneBox {
            x: (r.sides()[plane.0].lo, r.sides()[plane.0].hi),
            y: (r.sides()[plane.1].lo, r.sides()[plane.1].hi),
            outcome: *outcome,
        })
        .collect();
    let n = scenario.order();
    let coordinate = |p: &WitnessPoint, i: usize| {
        if i < n {
            p.x[i]
        } else if i == n {
            p.u
        } else {
            p.t
        }
    };
    let points: Vec<(f64, f64)> = outcome
        .certificate
        .counterexample
        .iter()
        .flat_map(|c| &c.points)
        .map(|p| (coordinate(p, plane.0), coordinate(p, plane.1)))
        .collect();
    let title = format!(
        "{}: {} ({} boxes)",
        scenario.stem(),
        outcome.certificate.status,
        outcome.boxes.len()
    );
    draw_boxes(
        path,
        &title,
        (&names[plane.0], &names[plane.1]),
        &drawn,
        &points,
    )?;
    Ok(())
}
