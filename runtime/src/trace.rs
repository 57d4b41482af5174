//! Time series of a closed-loop run, their CSV export, and the run's summary figures.

use crate::controller::{ClampStats, ControllerOutput};
use crate::law::{Interval, Margins, Plant};
use nalgebra::SVector;
use std::io::{self, Write};

/// One recorded instant.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    pub t: f64,
    pub x: Vec<f64>,
    pub y_d: f64,
    pub u: f64,
    /// The command applied (clamped, in the sampled semantics).
    pub u_c: f64,
    /// The command the law asked for; equal to `u_c` in the continuous semantics.
    pub u_c_requested: f64,
    /// y - y_d.
    pub error: f64,
    pub v: f64,
    pub v_dot: f64,
    pub phi: Vec<f64>,
    pub eta: Vec<f64>,
    /// y_hi - y and y - y_lo, for runs with output bounds.
    pub margins: Option<Margins>,
    /// The output bounds themselves, for runs with output bounds.
    pub bounds: Option<Interval>,
    /// An adaptive law's estimates theta_hat, in the order of the spec's `unknown` (empty
    /// for a known plant's law).
    pub theta_hat: Vec<f64>,
}

impl Record {
    pub fn y(&self) -> f64 {
        self.x[0]
    }
}

/// Something a run detected, with the time it happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// u crossed u_max or u_min (where h(u) = 0 and u_c is singular).
    InputBoundCrossed { t: f64, u: f64, bound: f64 },
    /// The integration stalled: the closed loop is (nearly) singular at t. `cause` is the
    /// law's refusal at the last rejected stage, when it refused (a vanishing g_i, a
    /// non-finite signal), and `None` when the solution itself blew up.
    Singular {
        t: f64,
        cause: Option<crate::error::ControlError>,
    },
    /// The command was clamped to |u_c| <= xi on `samples` consecutive samples from `t` to
    /// `t_end`: for that stretch the loop ran open on the clamp and tracking is not assured.
    CommandClamped { t: f64, t_end: f64, samples: u64 },
    /// The output left its bounds.
    OutputBoundCrossed { t: f64, y: f64, bound: f64 },
    /// The law refused at t, after the run had started, and the run ended there: a g_i(x)
    /// that vanished, a signal that came out non-finite, an input outside its domain.
    Refused {
        t: f64,
        error: crate::error::ControlError,
    },
}

impl Event {
    /// The output crossing, at t, the bound of (y_lo, y_hi) it is at or past.
    pub fn output_crossed(t: f64, y: f64, bounds: Interval) -> Event {
        Event::OutputBoundCrossed {
            t,
            y,
            bound: if y >= bounds.hi { bounds.hi } else { bounds.lo },
        }
    }

    pub fn time(&self) -> f64 {
        match self {
            Event::InputBoundCrossed { t, .. }
            | Event::Singular { t, .. }
            | Event::CommandClamped { t, .. }
            | Event::OutputBoundCrossed { t, .. }
            | Event::Refused { t, .. } => *t,
        }
    }
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::InputBoundCrossed { t, u, bound } => {
                write!(f, "t = {t:.6}: u = {u:.6} crossed the input bound {bound}")
            }
            Event::Singular { t, cause: None } => write!(
                f,
                "t = {t:.6}: the closed loop became singular (u_c unbounded)"
            ),
            Event::Singular {
                t,
                cause: Some(cause),
            } => write!(f, "t = {t:.6}: the closed loop became singular: {cause}"),
            Event::CommandClamped { t, t_end, samples } => write!(
                f,
                "t = {t:.6} to {t_end:.6}: the command was clamped to |u_c| <= xi on {samples} consecutive samples; the loop runs saturated and tracking is not assured while it is"
            ),
            Event::OutputBoundCrossed { t, y, bound } => write!(
                f,
                "t = {t:.6}: y = {y:.6} crossed the output bound {bound:.6}"
            ),
            Event::Refused { t, error } => {
                write!(f, "t = {t:.6}: the law refused and the run ended: {error}")
            }
        }
    }
}

/// Summary figures of a run, over every step, not only the recorded ones.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The lowest and highest u of the run (the bounds are `ActuatorParams::u_min`, `u_max`).
    pub u_lowest: f64,
    pub u_highest: f64,
    pub u_c_lowest: f64,
    pub u_c_highest: f64,
    pub max_abs_error: f64,
    /// |y - y_d| at the end of the run.
    pub err_final: f64,
    /// The integral of |y - y_d| over the run, by the trapezoidal rule over every observed
    /// instant (every sample, or every accepted integrator step).
    pub iae: f64,
    /// The integral of (y - y_d)^2, likewise.
    pub ise: f64,
    /// The time the run reached (the end, unless it stopped at an event).
    pub t_final: f64,
    /// Whether u stayed strictly inside (u_min, u_max) throughout.
    pub u_within_bounds: bool,
    /// The smallest of y_hi - y and y - y_lo, for runs with output bounds.
    pub min_output_margin: Option<f64>,
    /// Clamping of the command, in the sampled semantics.
    pub clamps: Option<ClampStats>,
    /// The last recorded instant with |y - y_d| beyond the run's settling band (0 when none
    /// is), taken at the instants a trace records whether or not it keeps them; `None` for a
    /// run given no band.
    pub settling_time: Option<f64>,
    pub events: Vec<Event>,
    /// An adaptive law's estimates at the last instant observed (empty for a known plant's).
    pub theta_hat_final: Vec<f64>,
}

/// A recorded run.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub state_names: Vec<String>,
    /// An adaptive law's unknowns, in the order of each record's `theta_hat`.
    pub estimate_names: Vec<String>,
    pub records: Vec<Record>,
}

/// What a column of a trace holds, from each record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    T,
    /// x_{i+1}.
    State(usize),
    Y,
    YD,
    U,
    /// The command applied.
    Uc,
    /// The command the law asked for.
    UcRequested,
    Error,
    V,
    VDot,
    /// phi_{i+1}.
    Phi(usize),
    /// eta_{i+1}.
    Eta(usize),
    /// The output bounds and margins, for a run with output bounds.
    YLo,
    YHi,
    MarginUpper,
    MarginLower,
    /// theta_hat_{k+1}, an adaptive law's estimate.
    Estimate(usize),
}

/// A column of a trace: its name (the CSV's header) and what it holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: String,
    pub field: Field,
}

impl Field {
    /// The field's value in a record; NaN for a bound or margin the record does not have
    /// (a record of a bounded run before its bounds are known).
    pub fn of(self, r: &Record) -> f64 {
        let bound = |side: fn(Interval) -> f64| r.bounds.map_or(f64::NAN, side);
        let margin = |side: fn(Margins) -> f64| r.margins.map_or(f64::NAN, side);
        match self {
            Field::T => r.t,
            Field::State(i) => r.x[i],
            Field::Y => r.y(),
            Field::YD => r.y_d,
            Field::U => r.u,
            Field::Uc => r.u_c,
            Field::UcRequested => r.u_c_requested,
            Field::Error => r.error,
            Field::V => r.v,
            Field::VDot => r.v_dot,
            Field::Phi(i) => r.phi[i],
            Field::Eta(i) => r.eta[i],
            Field::YLo => bound(|b| b.lo),
            Field::YHi => bound(|b| b.hi),
            Field::MarginUpper => margin(|m| m.upper),
            Field::MarginLower => margin(|m| m.lower),
            Field::Estimate(k) => r.theta_hat.get(k).copied().unwrap_or(f64::NAN),
        }
    }
}

/// A finished run: its trace and its summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub trace: Trace,
    pub summary: Summary,
}

impl Trace {
    /// The trace's columns, in order: the one list the CSV's header and rows (and any
    /// other reader of a trace as columns) are written from. The bounds and margins are
    /// columns only of a run that has output bounds.
    pub fn columns(&self) -> Vec<Column> {
        let n = self.state_names.len();
        let column = |name: &str, field| Column {
            name: name.to_owned(),
            field,
        };
        let mut columns = vec![column("t", Field::T)];
        for (i, name) in self.state_names.iter().enumerate() {
            columns.push(column(name, Field::State(i)));
        }
        columns.extend([
            column("y", Field::Y),
            column("yd", Field::YD),
            column("u", Field::U),
            column("uc", Field::Uc),
            column("uc_requested", Field::UcRequested),
            column("error", Field::Error),
            column("v", Field::V),
            column("v_dot", Field::VDot),
        ]);
        columns.extend((0..n).map(|i| column(&format!("phi_{}", i + 1), Field::Phi(i))));
        columns.extend((0..n).map(|i| column(&format!("eta_{}", i + 1), Field::Eta(i))));
        if self.records.iter().any(|r| r.margins.is_some()) {
            columns.extend([
                column("y_lo", Field::YLo),
                column("y_hi", Field::YHi),
                column("margin_upper", Field::MarginUpper),
                column("margin_lower", Field::MarginLower),
            ]);
        }
        columns.extend(
            self.estimate_names
                .iter()
                .enumerate()
                .map(|(k, name)| column(&format!("theta_hat_{name}"), Field::Estimate(k))),
        );
        columns
    }

    /// Writes the trace as CSV with a header row, both from [`Trace::columns`].
    pub fn write_csv(&self, mut out: impl Write) -> io::Result<()> {
        let columns = self.columns();
        let header: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
        writeln!(out, "{}", header.join(","))?;
        for r in &self.records {
            let cells: Vec<String> = columns
                .iter()
                .map(|c| format!("{}", c.field.of(r)))
                .collect();
            writeln!(out, "{}", cells.join(","))?;
        }
        Ok(())
    }
}

/// Accumulates a summary while a run goes, so that every step counts.
#[derive(Clone, Debug)]
pub(crate) struct SummaryBuilder {
    summary: Summary,
    input_bounds: Interval,
    /// The previous instant's (t, y - y_d), for the integrals.
    previous: Option<(f64, f64)>,
}

impl SummaryBuilder {
    pub(crate) fn new(input_bounds: Interval) -> SummaryBuilder {
        SummaryBuilder {
            summary: Summary {
                u_lowest: f64::INFINITY,
                u_highest: f64::NEG_INFINITY,
                u_c_lowest: f64::INFINITY,
                u_c_highest: f64::NEG_INFINITY,
                max_abs_error: 0.0,
                err_final: f64::NAN,
                iae: 0.0,
                ise: 0.0,
                t_final: 0.0,
                u_within_bounds: true,
                min_output_margin: None,
                clamps: None,
                settling_time: None,
                events: Vec::new(),
                theta_hat_final: Vec::new(),
            },
            input_bounds,
            previous: None,
        }
    }

    pub(crate) fn observe(
        &mut self,
        t: f64,
        u: f64,
        u_c: f64,
        error: f64,
        margins: Option<Margins>,
    ) {
        let s = &mut self.summary;
        s.u_lowest = s.u_lowest.min(u);
        s.u_highest = s.u_highest.max(u);
        s.u_c_lowest = s.u_c_lowest.min(u_c);
        s.u_c_highest = s.u_c_highest.max(u_c);
        s.max_abs_error = s.max_abs_error.max(error.abs());
        s.err_final = error.abs();
        if let Some((t0, e0)) = self.previous
            && t > t0
        {
            let dt = t - t0;
            s.iae += 0.5 * dt * (e0.abs() + error.abs());
            s.ise += 0.5 * dt * (e0 * e0 + error * error);
        }
        self.previous = Some((t, error));
        s.t_final = t;
        let Interval { lo, hi } = self.input_bounds;
        if !(u > lo && u < hi) {
            s.u_within_bounds = false;
        }
        if let Some(Margins { upper, lower }) = margins {
            self.observe_margin(upper, lower);
        }
    }

    /// Counts a pair of output margins, y_hi - y and y - y_lo.
    pub(crate) fn observe_margin(&mut self, upper: f64, lower: f64) {
        let m = upper.min(lower);
        let s = &mut self.summary;
        s.min_output_margin = Some(s.min_output_margin.map_or(m, |old| old.min(m)));
    }

    pub(crate) fn event(&mut self, event: Event) {
        self.summary.events.push(event);
    }

    pub(crate) fn finish(mut self, clamps: Option<ClampStats>) -> Summary {
        self.summary.clamps = clamps;
        self.summary
    }
}

/// The closed loop at one instant, as a recorder sees it.
pub(crate) struct Instant<'a, const N: usize> {
    pub(crate) t: f64,
    pub(crate) x: &'a SVector<f64, N>,
    pub(crate) u: f64,
    /// The command applied.
    pub(crate) u_c: f64,
    /// The command the law asked for.
    pub(crate) u_c_requested: f64,
    pub(crate) out: &'a ControllerOutput<N>,
    /// An adaptive law's estimates the law was evaluated at (empty for a known plant's law):
    /// the loop's own state, read where it holds them, so a known law's output carries none.
    pub(crate) theta_hat: &'a [f64],
}

/// What a run keeps of its recorded instants besides its summary: the trace (what a figure
/// and a CSV are drawn from), and the settling time, at the instants a trace records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recording {
    /// Keep the trace. A run that wants only its summary (a sweep's candidate) keeps none,
    /// and its sampled loop then evaluates only the law's command at each sample.
    pub trace: bool,
    /// The band |y - y_d| settles into: the summary's `settling_time` is the last recorded
    /// instant outside it. `None`: no settling time.
    pub settling_band: Option<f64>,
}

impl Default for Recording {
    /// The trace, and no settling time.
    fn default() -> Recording {
        Recording {
            trace: true,
            settling_band: None,
        }
    }
}

/// Records and summarises a run, step by step.
pub(crate) struct Recorder<const N: usize> {
    trace: Trace,
    pub(crate) summary: SummaryBuilder,
    input_bounds: Interval,
    output_inside: bool,
    pub(crate) last_record: f64,
    recording: Recording,
}

impl<const N: usize> Recorder<N> {
    /// A recorder of a run of `plant`, whose law estimates the unknowns `estimate_names`
    /// (none for a known plant's law).
    pub(crate) fn new<P: Plant<N> + ?Sized>(
        plant: &P,
        estimate_names: Vec<String>,
        input_bounds: Interval,
        recording: Recording,
    ) -> Recorder<N> {
        let mut summary = SummaryBuilder::new(input_bounds);
        summary.summary.settling_time = recording.settling_band.map(|_| 0.0);
        Recorder {
            trace: Trace {
                state_names: plant.state_names().iter().map(|s| s.to_string()).collect(),
                estimate_names,
                records: Vec::new(),
            },
            summary,
            input_bounds,
            output_inside: true,
            last_record: f64::NEG_INFINITY,
            recording,
        }
    }

    /// Observes one instant; records it if `record`. Returns the output-bound event, if any.
    pub(crate) fn observe(&mut self, now: Instant<'_, N>, record: bool) -> Option<Event> {
        let Instant {
            t,
            x,
            u,
            u_c,
            u_c_requested,
            out,
            theta_hat,
        } = now;
        let y = x[0];
        let error = y - out.y_d;
        let margins = out.output_bounds.map(|bounds| bounds.margins(y));
        self.summary.observe(t, u, u_c, error, margins);
        if !theta_hat.is_empty() {
            let last = &mut self.summary.summary.theta_hat_final;
            last.clear();
            last.extend_from_slice(theta_hat);
        }
        if record {
            self.last_record = t;
            if let Some(band) = self.recording.settling_band
                && error.abs() > band
            {
                self.summary.summary.settling_time = Some(t);
            }
        }
        if record && self.recording.trace {
            self.trace.records.push(Record {
                t,
                x: x.iter().copied().collect(),
                y_d: out.y_d,
                u,
                u_c,
                u_c_requested,
                error,
                v: out.v,
                v_dot: out.v_dot,
                phi: out.backstepping.phi.iter().copied().collect(),
                eta: out.backstepping.eta.iter().copied().collect(),
                margins,
                bounds: out.output_bounds,
                theta_hat: theta_hat.to_vec(),
            });
        }
        let bounds = out.output_bounds?;
        let inside = bounds.contains_strictly(y);
        let crossed = self.output_inside && !inside;
        self.output_inside = inside;
        crossed.then_some(Event::output_crossed(t, y, bounds))
    }

    /// The input-bound crossing between two consecutive states of u, at an interpolated time.
    pub(crate) fn input_crossing(&self, t0: f64, u0: f64, t1: f64, u1: f64) -> Option<Event> {
        let Interval { lo, hi } = self.input_bounds;
        [hi, lo].into_iter().find_map(|bound| {
            let before = u0 - bound;
            let after = u1 - bound;
            (before.signum() != after.signum() || after == 0.0).then(|| {
                let fraction = if u1 != u0 {
                    (bound - u0) / (u1 - u0)
                } else {
                    1.0
                };
                Event::InputBoundCrossed {
                    t: t0 + fraction.clamp(0.0, 1.0) * (t1 - t0),
                    u: u1,
                    bound,
                }
            })
        })
    }

    pub(crate) fn event(&mut self, event: Event) {
        self.summary.event(event);
    }

    pub(crate) fn finish(self, clamps: Option<crate::controller::ClampStats>) -> Run {
        Run {
            trace: self.trace,
            summary: self.summary.finish(clamps),
        }
    }
}
