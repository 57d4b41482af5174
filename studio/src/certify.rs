//! `backstep certify` for a scenario: its `[certify]` table read and validated, the scenario
//! made a `backstep_certify::Problem`, and the certificate's files (`certificate.json`,
//! `boxes.svg`) and table.

use crate::error::Error;
use crate::files::Staged;
use crate::progress::{Progress, Task};
use crate::scenario::{Problems, Scenario, ScenarioError};
use backstep_certify::{
    Adaptive, Barrier, Certificate, DEFAULT_MAX_BOXES, Invariant, InvariantStatus, MAX_BOXES_LIMIT,
    Outcome, Problem, Region, Start, TimeSignal, Watch, WitnessPoint,
};
use backstep_design::{Shape, Side};
use backstep_eval::Enclosure;
use backstep_runtime::plot::{PlaneBox, boxes as draw_boxes};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use toml::Spanned;

/// A `[certify]` table, validated: the operating region and the bisection's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct CertifyTable {
    /// The box in (x, u, t), and an adaptive scenario's estimates' box.
    pub region: Region,
    /// An adaptive scenario's true parameters' box, which its invariant holds for (the
    /// scenario's `[truth]` by default); empty for a known plant's law.
    pub truth: Vec<Enclosure>,
    /// Barrier law only: certify for y_lo + m <= y <= y_hi - m.
    pub output_margin: f64,
    pub max_boxes: usize,
    /// The invariant level's work limit.
    pub invariant_boxes: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCertify {
    x: Spanned<Vec<Spanned<Vec<f64>>>>,
    u: Option<Spanned<Vec<f64>>>,
    t: Option<Spanned<Vec<f64>>>,
    output_margin: Option<Spanned<f64>>,
    max_boxes: Option<Spanned<i64>>,
    invariant_boxes: Option<Spanned<i64>>,
    /// An adaptive scenario's estimates box, one interval per unknown.
    theta_hat: Option<Spanned<Vec<Spanned<Vec<f64>>>>>,
    /// An adaptive scenario's true parameters' box, one interval per unknown.
    theta: Option<Spanned<Vec<Spanned<Vec<f64>>>>>,
}

/// `theta_hat`, the estimates' box, and `theta`, the true parameters': for an adaptive
/// scenario, whose certificate must cover every estimate the controller may carry, the first
/// is required and the second defaults to the scenario's `[truth]` (a point); both are
/// refused for any other. Certifying needs every adaptation gain positive, for the adaptive
/// law's V divides by them. The boxes, or `None` (with the problems reported) for a known
/// plant's law or a mistake.
fn estimates(
    raw: &RawCertify,
    scenario: &Scenario,
    at: usize,
    problems: &mut Problems<'_>,
) -> Option<(Vec<Enclosure>, Vec<Enclosure>)> {
    let unknowns = scenario.unknown_names();
    if unknowns.is_empty() {
        for (key, boxes) in [("theta_hat", &raw.theta_hat), ("theta", &raw.theta)] {
            if let Some(boxes) = boxes {
                problems.report_at(
                    &format!("certify.{key}"),
                    boxes,
                    format!("the spec lists no unknown parameters, so there are no estimates to box; remove {key}"),
                );
            }
        }
        return None;
    }
    let Some(theta_hat) = &raw.theta_hat else {
        problems.report(
            "certify.theta_hat",
            Some(at),
            format!(
                "the scenario's law estimates {}: its certificate must hold for every estimate the controller may carry, so add theta_hat = [[lo, hi], …], one interval per unknown in the order of the spec's `unknown`",
                unknowns.join(", ")
            ),
        );
        return None;
    };
    let theta_hat = intervals_per_unknown("certify.theta_hat", theta_hat, &unknowns, problems);
    let theta = match &raw.theta {
        Some(theta) => intervals_per_unknown("certify.theta", theta, &unknowns, problems),
        None => Some(
            scenario
                .true_unknowns()
                .into_iter()
                .map(Enclosure::point)
                .collect(),
        ),
    };
    let gains = scenario.adaptation().map_or(&[][..], |a| &a.gains);
    if let Some(k) = gains.iter().position(|&g| g <= 0.0) {
        problems.report(
            &format!("adaptation.gains[{k}]"),
            Some(at),
            format!(
                "certify needs every adaptation gain > 0, and {}'s is {}: the adaptive law's V divides by it, and an estimate held at a wrong value has no Lyapunov identity; give it a positive gain",
                unknowns[k], gains[k]
            ),
        );
        return None;
    }
    Some((theta_hat?, theta?))
}

/// One interval per unknown, each checked with its key, or `None` with the problems reported.
fn intervals_per_unknown(
    key: &str,
    boxes: &Spanned<Vec<Spanned<Vec<f64>>>>,
    unknowns: &[String],
    problems: &mut Problems<'_>,
) -> Option<Vec<Enclosure>> {
    if boxes.get_ref().len() != unknowns.len() {
        problems.report_at(
            key,
            boxes,
            format!(
                "{} intervals for {} unknowns ({}); give one per unknown",
                boxes.get_ref().len(),
                unknowns.len(),
                unknowns.join(", ")
            ),
        );
    }
    let intervals: Vec<Option<Enclosure>> = (boxes.get_ref().iter().enumerate())
        .map(|(k, interval_k)| interval(&format!("{key}[{k}]"), interval_k, problems))
        .collect();
    let intervals: Option<Vec<Enclosure>> = intervals.into_iter().collect();
    intervals.filter(|i| i.len() == unknowns.len())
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
        let max_boxes = work_limit("certify.max_boxes", raw.max_boxes.as_ref(), &mut problems);
        let invariant_boxes = work_limit(
            "certify.invariant_boxes",
            raw.invariant_boxes.as_ref(),
            &mut problems,
        );
        let adaptive = estimates(&raw, scenario, at, &mut problems);
        problems.finish()?;
        let (Some(u), Some(t)) = (u, t) else {
            unreachable!("a missing interval is a reported problem")
        };
        let (theta_hat, truth) = adaptive.unwrap_or_default();
        let table = CertifyTable {
            region: Region::new(x.into_iter().flatten().collect(), u, t).with_estimates(theta_hat),
            truth,
            output_margin,
            max_boxes,
            invariant_boxes,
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

/// A work limit of the table (the bisection's, the invariant level's), [`DEFAULT_MAX_BOXES`]
/// unless the table gives one.
fn work_limit(key: &str, value: Option<&Spanned<i64>>, problems: &mut Problems<'_>) -> usize {
    let Some(m) = value else {
        return DEFAULT_MAX_BOXES;
    };
    match usize::try_from(*m.get_ref()) {
        Ok(v) if (1..=MAX_BOXES_LIMIT).contains(&v) => v,
        _ => {
            problems.report_at(
                key,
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

/// The certification problem of a scenario over its table's region: its law, constants,
/// reference and bounds, and its runs' initial states.
fn problem<'a>(scenario: &'a Scenario, table: &CertifyTable) -> Problem<'a> {
    let barrier = scenario.bounds().map(|b| Barrier {
        lower: &b.lower as &dyn TimeSignal,
        upper: &b.upper as &dyn TimeSignal,
        delta: b.delta,
        output_margin: table.output_margin,
    });
    let adaptive = scenario.adaptation().map(|a| Adaptive {
        gains: a.gains.clone(),
        truth: table.truth.clone(),
        initial: a.initial.clone(),
    });
    Problem {
        tapes: scenario.tapes(),
        params: scenario.params(),
        gains: scenario.gains(),
        actuator: scenario.actuator(),
        reference: scenario.reference() as &dyn TimeSignal,
        barrier,
        adaptive,
        region: table.region.clone(),
        max_boxes: table.max_boxes,
        invariant_boxes: table.invariant_boxes,
        float: scenario.float(),
        xi: scenario.run().sampled_xi(),
        sampled: scenario.run().semantics == crate::scenario::Semantics::Sampled,
        starts: scenario
            .runs()
            .iter()
            .map(|(name, x0)| Start {
                name: name.clone(),
                x0: x0.clone(),
                u0: scenario.u0(),
            })
            .collect(),
    }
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
    let problem = problem(scenario, table);
    progress.start(
        Task::Certifying,
        (table.max_boxes + table.invariant_boxes) as u64,
    );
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
    let coordinates = coordinate_names(scenario);
    let index = |name: &str| -> Option<usize> {
        let name = name.trim();
        coordinates.iter().position(|s| s == name)
    };
    let refuse = || Error::Setting {
        setting: "plane",
        value: names.to_owned(),
        requirement: format!("give two of {}, as x1,x2", coordinates.join(", ")),
    };
    let (a, b) = names.split_once(',').ok_or_else(refuse)?;
    match (index(a), index(b)) {
        (Some(a), Some(b)) if a != b => Ok((a, b)),
        _ => Err(refuse()),
    }
}

/// A box by the states' names, u and t: `x1 in [lo, hi], …, u in […], t in […]`.
fn box_sides(scenario: &Scenario, region: &backstep_certify::BoxFile) -> String {
    let names = scenario.tapes().state_names();
    let mut sides: Vec<String> = (names.iter())
        .zip(&region.x)
        .map(|(name, [lo, hi])| format!("{name} in [{lo}, {hi}]"))
        .collect();
    sides.push(format!("u in [{}, {}]", region.u[0], region.u[1]));
    sides.push(format!("t in [{}, {}]", region.t[0], region.t[1]));
    sides.join(", ")
}

/// How many times the largest |u_c| seen the command's bound may be before the table says
/// where it is attained: the tightness the tests hold the barrier law's bound to.
const LOOSE_BOUND_RATIO: f64 = 3.0;

/// Where a loose command bound is attained: its end furthest from the values seen, the box
/// whose enclosure reaches it, and the command seen there; nothing for a bound within
/// [`LOOSE_BOUND_RATIO`] of the largest |u_c| seen.
fn loose_bound_line(scenario: &Scenario, certificate: &Certificate) -> Option<String> {
    let ([lo, hi], [seen_lo, seen_hi]) = (certificate.uc_bound?, certificate.uc_seen?);
    let attained = certificate.uc_bound_attained.as_ref()?;
    let seen = seen_lo.abs().max(seen_hi.abs());
    let ratio = lo.abs().max(hi.abs()) / seen;
    // A NaN ratio (no command seen) says nothing either.
    if ratio.is_nan() || ratio <= LOOSE_BOUND_RATIO {
        return None;
    }
    let (end, at) = if hi.abs() >= lo.abs() {
        ("upper", &attained.upper)
    } else {
        ("lower", &attained.lower)
    };
    let there = match at.seen {
        Some([a, b]) => format!("u_c seen there in [{a:.4e}, {b:.4e}]"),
        None => "no admissible point there".to_owned(),
    };
    Some(format!(
        "u_c's bound is {ratio:.1} times the largest |u_c| seen: its {end} end {:.4e} is reached in {}; {there}\n",
        at.bound,
        box_sides(scenario, &at.region)
    ))
}

/// Where the undecided boxes are: their hull by the states' names, u and t, and the largest
/// |u_c| seen in them.
fn undecided_line(scenario: &Scenario, undecided: &backstep_certify::UndecidedBoxes) -> String {
    let sides = box_sides(scenario, &undecided.hull);
    let seen = match undecided.uc_abs_max_seen {
        Some(value) => format!("; the largest |u_c| seen in them is {value:.3e}"),
        None => "; u_c is finite at none of their centres and corners".to_owned(),
    };
    format!("undecided boxes: within {sides}{seen}\n")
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
    if let Some(undecided) = &certificate.undecided {
        out.push_str(&undecided_line(scenario, undecided));
    }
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
    if let Some(line) = loose_bound_line(scenario, certificate) {
        out.push_str(&line);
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
    out.push_str(&invariant_line(&certificate.invariant));
    if !certificate.region.theta_hat.is_empty() && certificate.invariant.level.is_some() {
        out.push_str(&format!(
            "  ({} holds the estimates' part, 1/2 sum (theta - theta_hat)^2 / gamma, for every truth in [certify] theta (the scenario's [truth] by default); a start inside keeps {} in the box too)\n",
            certificate.invariant.lyapunov,
            scenario
                .unknown_names()
                .iter()
                .map(|name| format!("theta_hat_{name}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if let Some(c) = &certificate.counterexample {
        out.push_str(&format!("counterexample: {} {}\n", c.signal, c.reason));
        for p in &c.points {
            out.push_str(&format!("  at x = {:?}, u = {}, t = {}", p.x, p.u, p.t));
            if !p.theta_hat.is_empty() {
                out.push_str(&format!(", theta_hat = {:?}", p.theta_hat));
            }
            if let Some(v) = p.value {
                out.push_str(&format!(": {v:e}"));
            }
            out.push('\n');
        }
    }
    out
}

/// The invariant's line of the table: what the level proves and which starts it holds.
fn invariant_line(invariant: &Invariant) -> String {
    let [t0, t1] = invariant.t;
    let v = invariant.lyapunov;
    let Some(level) = invariant.level else {
        return "invariant set: not attempted, for the law did not certify over the box\n"
            .to_owned();
    };
    let names = |inside: bool| -> Vec<&str> {
        invariant
            .runs
            .iter()
            .filter(|r| r.inside == inside)
            .map(|r| r.name.as_str())
            .collect()
    };
    let (inside, outside) = (names(true), names(false));
    let starts = match (inside.is_empty(), outside.is_empty()) {
        (_, true) => format!("{} inside", join_names(&inside)),
        (true, false) => format!("none inside ({} not)", join_names(&outside)),
        (false, false) => format!(
            "{} inside, {} not",
            join_names(&inside),
            join_names(&outside)
        ),
    };
    let undecided = if invariant.status == InvariantStatus::Undecided {
        " (the work limit ran out first: the level is sound, not tight)"
    } else {
        ""
    };
    let mut line = format!(
        "invariant set: starts in the box with {v} < {level:.4e} at t = {t0} stay in it for t in [{t0}, {t1}]{undecided}: {starts}\n"
    );
    if invariant.semantics == "sampled" {
        line.push_str("  (a claim of the continuous loop: between samples the held command does not keep V decreasing)\n");
    }
    line
}

/// Names as a person lists them: "C1", "C1 and C2", "C1, C2 and C3".
fn join_names(names: &[&str]) -> String {
    match names {
        [] => "none".to_owned(),
        [one] => (*one).to_owned(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// Writes `certificate.json`, `boxes.svg` and `invariant.svg` into `out`, together or not
/// at all.
pub fn write_certificate(
    out: &Path,
    scenario: &Scenario,
    table: &CertifyTable,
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
    invariant_figure(
        &files.path("invariant.svg"),
        scenario,
        table,
        &outcome.certificate.invariant,
        plane,
    )?;
    files.add("invariant.svg");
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
    let names = coordinate_names(scenario);
    let drawn: Vec<PlaneBox> = outcome
        .boxes
        .iter()
        .map(|(r, outcome)| PlaneBox {
            x: (r.sides()[plane.0].lo, r.sides()[plane.0].hi),
            y: (r.sides()[plane.1].lo, r.sides()[plane.1].hi),
            outcome: *outcome,
        })
        .collect();
    let shape = scenario.tapes().shape();
    let coordinate =
        |p: &WitnessPoint, side: usize| coordinate_of(shape, side, (&p.x, p.u, p.t, &p.theta_hat));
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

/// The cells of the grid `invariant.svg` draws, per side.
const FIGURE_CELLS: usize = 120;

/// `invariant.svg`: the set {V < level} in the plane of two coordinates, the others held at
/// the first start's values (u at u0, t at 0, the estimates at their initial values), with
/// the box and the starts.
fn invariant_figure(
    path: &Path,
    scenario: &Scenario,
    table: &CertifyTable,
    invariant: &Invariant,
    plane: (usize, usize),
) -> Result<(), Error> {
    let problem = problem(scenario, table);
    let shape = scenario.tapes().shape();
    let (time, input) = (shape.box_time(), shape.box_input(0));
    let names = coordinate_names(scenario);
    let region = &table.region;
    let initial = problem.adaptive.as_ref().map_or(&[][..], |a| &a.initial);
    let mut held: Vec<f64> = match problem.starts.first() {
        Some(start) => (start.x0.iter().copied())
            .chain([start.u0, 0.0])
            .chain(initial.iter().copied())
            .collect(),
        None => region.sides().iter().map(|e| e.midpoint()).collect(),
    };
    held[time] = region.time().lo.max(0.0).min(region.time().hi);
    let (a, b) = (region.sides()[plane.0], region.sides()[plane.1]);
    let step = |e: Enclosure| e.width() / FIGURE_CELLS as f64;
    let mut cells = Vec::new();
    if let Some(level) = invariant.level {
        for i in 0..FIGURE_CELLS {
            for j in 0..FIGURE_CELLS {
                let (x, y) = (a.lo + step(a) * i as f64, b.lo + step(b) * j as f64);
                let mut point = held.clone();
                point[plane.0] = x + 0.5 * step(a);
                point[plane.1] = y + 0.5 * step(b);
                if backstep_certify::in_level_set(&problem, &point, level) {
                    cells.push((x, y, x + step(a), y + step(b)));
                }
            }
        }
    }
    // A start is at t = 0 with the estimates' initial values.
    let coordinate = |run: &backstep_certify::StartPlacement, side: usize| {
        coordinate_of(shape, side, (&run.x0, run.u0, 0.0, initial))
    };
    let starts: Vec<(String, f64, f64, bool)> = invariant
        .runs
        .iter()
        .map(|r| {
            (
                r.name.clone(),
                coordinate(r, plane.0),
                coordinate(r, plane.1),
                r.inside,
            )
        })
        .collect();
    let title = invariant_title(
        &scenario.stem(),
        invariant,
        &names[input],
        &held,
        (time, input),
    );
    let set = backstep_runtime::plot::LevelSet {
        cells: &cells,
        frame: (a.lo, b.lo, a.hi, b.hi),
        starts: &starts,
    };
    backstep_runtime::plot::level_set(path, &title, (&names[plane.0], &names[plane.1]), &set)?;
    Ok(())
}

/// Side `side` of a point given as (x, u, t, theta_hat), named by the plant's shape; NaN past
/// the last side (a figure then draws nothing there).
fn coordinate_of(
    shape: Shape,
    side: usize,
    (x, u, t, theta_hat): (&[f64], f64, f64, &[f64]),
) -> f64 {
    match shape.box_side(side) {
        Some(Side::State(i)) => x[i],
        Some(Side::Input(_)) => u,
        Some(Side::Time) => t,
        Some(Side::Estimate(k)) => theta_hat.get(k).copied().unwrap_or(f64::NAN),
        None => f64::NAN,
    }
}

/// `invariant.svg`'s title: the set it draws, or, where no positive level was certified, that
/// none was and why (a set {V < 0} is empty, and a title "V < 0" would read as a result).
fn invariant_title(
    stem: &str,
    invariant: &Invariant,
    input_name: &str,
    held: &[f64],
    (time, input): (usize, usize),
) -> String {
    let v = invariant.lyapunov;
    match invariant.level {
        Some(level) if level > 0.0 => format!(
            "{stem}: {v} < {level:.4e} at t = {}, {input_name} = {}",
            held[time], held[input]
        ),
        Some(_) => match invariant.boundary_min_seen {
            Some(seen) if seen > 0.0 => format!(
                "{stem}: no level of {v} certified (the boundary's smallest {v} seen is {seen:.3e}, but no bound above 0 was proved{})",
                if invariant.status == InvariantStatus::Undecided {
                    "; raise max_boxes"
                } else {
                    ""
                }
            ),
            _ => format!(
                "{stem}: no level of {v} certified (the box's boundary reaches {v} = 0; widen the box)"
            ),
        },
        None => format!("{stem}: no invariant set (the law did not certify)"),
    }
}

/// The names of the coordinates of (x, u, t, theta_hat), as the figures label them and
/// `--plane` names them.
fn coordinate_names(scenario: &Scenario) -> Vec<String> {
    let estimates = (scenario.unknown_names().into_iter()).map(|name| format!("theta_hat_{name}"));
    (scenario.tapes().state_names().iter().cloned())
        .chain(["u".to_owned(), "t".to_owned()])
        .chain(estimates)
        .collect()
}
