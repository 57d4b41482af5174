//! Many points of a law at once: the `eval` contract over flat arrays, on the law's tape
//! (native code where there is some), for the Python package's vectorised `Design.eval`.
//!
//! Every point is checked by the rules [`Point::check_domain`](crate::Point::check_domain)
//! applies (one function serves both), and a batch with a bad point returns every bad point
//! and no values, as `backstep eval` writes nothing then.

use crate::dynamic::{Evaluator, Tapes, Workspace};
use crate::interp::{PointError, PointView, SharedChecks, finite_signal};
use backstep_design::internals::ActuatorConst;
use backstep_design::{LawKind, Shape, Signal};
use backstep_runtime::{ActuatorParams, domain};

/// The fewest points a thread of a batch is given: below it, starting a thread costs more
/// than the points.
const MIN_POINTS_PER_THREAD: usize = 4096;

/// One input of a batch: a row per point, or one row that every point shares (a gain
/// vector, a reference, an actuator constant given once), which costs no copy.
#[derive(Clone, Copy, Debug)]
pub struct Input<'a> {
    pub values: &'a [f64],
    pub shared: bool,
}

impl<'a> Input<'a> {
    /// A row per point, flat and row-major.
    pub fn per_point(values: &'a [f64]) -> Input<'a> {
        Input {
            values,
            shared: false,
        }
    }

    /// One row for every point.
    pub fn shared(values: &'a [f64]) -> Input<'a> {
        Input {
            values,
            shared: true,
        }
    }

    /// The input of a law that does not read it (the tracking law's `lo`, `hi`, `delta`).
    pub fn none() -> Input<'a> {
        Input::shared(&[])
    }

    /// Point `p`'s row of `width` values.
    pub(crate) fn row(&self, p: usize, width: usize) -> &'a [f64] {
        if self.shared {
            &self.values[..width]
        } else {
            &self.values[p * width..(p + 1) * width]
        }
    }
}

/// A batch's inputs: `x` has rows of n values, `y_d`, `lo` and `hi` of n + 2 (the values and
/// derivatives), `k` of n + 1, `theta_hat` and `adaptation` of p (the spec's unknowns), the
/// rest of one. For a block plant of m inputs and n levels (docs/mimo.md), `x` has rows of
/// n m, `y_d`, `lo` and `hi` of m jets of n + 2 (output by output), `k` of (n + 1) m (level
/// by level), and `u`, `p1`, `p2`, `u_min`, `u_max` and `delta` of m. `lo`, `hi` and `delta` are [`Input::none`] for the tracking law,
/// `theta_hat` and `adaptation` for a spec without unknowns. A spec with unknowns is
/// evaluated by its adaptive law, as `backstep eval` evaluates it.
#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    pub points: usize,
    pub x: Input<'a>,
    pub u: Input<'a>,
    pub y_d: Input<'a>,
    pub lo: Input<'a>,
    pub hi: Input<'a>,
    pub k: Input<'a>,
    pub p1: Input<'a>,
    pub p2: Input<'a>,
    pub u_min: Input<'a>,
    pub u_max: Input<'a>,
    pub delta: Input<'a>,
    pub theta_hat: Input<'a>,
    pub adaptation: Input<'a>,
}

/// A batch's values: one row per point of [`BatchValues::width`] values, in the order of
/// [`BATCH_SIGNALS`]: phi_1..phi_n, eta_1..eta_n, eta_dot_1..eta_dot_n, rho, u_c, V, V',
/// and an adaptive law's theta_hat'_1..theta_hat'_p.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchValues {
    /// The plant's sizes, which lay out a row ([`Shape::law_row`]).
    pub shape: Shape,
    pub values: Vec<f64>,
}

/// How many entries a signal of a batch's row has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entries {
    One,
    /// One per state: n m.
    PerState,
    /// One per input: m.
    PerInput,
    /// p, the spec's unknowns (none for a spec without).
    PerUnknown,
}

/// The signals of a batch's rows, in order, each with how many entries it has: the `eval`
/// contract's.
pub const BATCH_SIGNALS: [(&str, Entries); 8] = [
    ("phi", Entries::PerState),
    ("eta", Entries::PerState),
    ("eta_dot", Entries::PerState),
    ("rho", Entries::PerInput),
    ("u_c", Entries::PerInput),
    ("v", Entries::One),
    ("v_dot", Entries::One),
    ("theta_hat_dot", Entries::PerUnknown),
];

impl BatchValues {
    /// The values of a row: 3n + 4 + p for a single-input plant ([`Shape::law_row`]).
    pub fn width(&self) -> usize {
        self.shape.law_row()
    }

    /// Where each of [`BATCH_SIGNALS`] sits in a row: its first column and its entries
    /// (`theta_hat_dot` only for a spec with unknowns).
    pub fn columns(shape: Shape) -> impl Iterator<Item = (&'static str, usize, usize)> {
        (BATCH_SIGNALS.iter())
            .scan(0, move |first, &(name, entries)| {
                let count = match entries {
                    Entries::One => 1,
                    Entries::PerState => shape.states(),
                    Entries::PerInput => shape.inputs(),
                    Entries::PerUnknown => shape.unknowns(),
                };
                let at = *first;
                *first += count;
                Some((name, at, count))
            })
            .filter(|&(_, _, count)| count > 0)
    }

    /// Where a signal of [`BATCH_SIGNALS`] sits in a row: its first column and its entries.
    fn column_of(shape: Shape, name: &str) -> Option<(usize, usize)> {
        (BatchValues::columns(shape))
            .find(|(n, ..)| *n == name)
            .map(|(_, first, count)| (first, count))
    }

    /// Point `p`'s value of a signal of [`BATCH_SIGNALS`] (entry `i` of a vector).
    pub fn get(&self, p: usize, name: &str, i: usize) -> Option<f64> {
        let (first, count) = BatchValues::column_of(self.shape, name)?;
        (i < count).then(|| self.values[p * self.width() + first + i])
    }
}

/// The column of a batch's row that a law's signal goes to, read off [`BATCH_SIGNALS`]'
/// columns so the two never disagree; the law's internal signals (h, the barrier's terms)
/// go to none.
fn column(signal: Signal, shape: Shape) -> Option<usize> {
    let at = |name: &str, entry: usize| {
        let (first, count) = BatchValues::column_of(shape, name)?;
        debug_assert!(entry < count, "{name} has {count} entries");
        Some(first + entry)
    };
    match signal {
        Signal::ThetaHatDot(k) => at("theta_hat_dot", k),
        Signal::Phi(i) => at("phi", i),
        Signal::Eta(i) => at("eta", i),
        Signal::EtaDot(i) => at("eta_dot", i),
        Signal::Rho(j) => at("rho", j),
        Signal::Uc(j) => at("u_c", j),
        Signal::Lyapunov => at("v", 0),
        Signal::LyapunovRate => at("v_dot", 0),
        Signal::H(_)
        | Signal::Zeta
        | Signal::Alpha
        | Signal::Beta
        | Signal::Kbar
        | Signal::MarginUpper
        | Signal::MarginLower => None,
    }
}

/// Why a batch has no values.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BatchError {
    /// An input array of the wrong length for the batch's points and the plant's order.
    #[error("`{name}` holds {got} values, but this order-{order} plant needs {want}")]
    Length {
        name: &'static str,
        got: usize,
        want: usize,
        order: usize,
    },
    /// The parameter values: one per parameter, each finite.
    #[error("{0}")]
    Parameters(String),
    /// Points outside the law's domain, every one by its index, in order.
    #[error("{} of {total} points are outside the law's domain", points.len())]
    Points {
        points: Vec<(usize, PointError)>,
        total: usize,
    },
}

impl Tapes {
    /// Evaluates `law` at every point of `batch`, with the plant's parameters `parameters`
    /// (in the order of [`Tapes::parameter_names`]). The values are the law tape's, so the
    /// generated code's floats; the domain checks are the runtime's, with g from the
    /// plant's tape.
    pub fn evaluate_batch(
        &self,
        law: LawKind,
        batch: &Batch<'_>,
        parameters: &[f64],
    ) -> Result<BatchValues, BatchError> {
        let mut values = vec![0.0; batch.points * self.batch_width()];
        self.evaluate_batch_into(law, batch, parameters, &mut values)?;
        Ok(BatchValues {
            shape: self.shape(),
            values,
        })
    }

    /// A row's length in a batch's values: [`BatchValues::width`] for this spec.
    pub fn batch_width(&self) -> usize {
        self.shape().law_row()
    }

    /// [`Tapes::evaluate_batch`] into `out`, a row of [`Tapes::batch_width`] values per
    /// point: for a caller whose memory the values should land in (Python's NumPy array,
    /// which NumPy allocates in huge pages: a fresh 80 MB `Vec` spent a fifth of a 10^6-point
    /// batch in page faults). When a point is bad, `out` is partly written and the error
    /// lists every bad point.
    pub fn evaluate_batch_into(
        &self,
        law: LawKind,
        batch: &Batch<'_>,
        parameters: &[f64],
        out: &mut [f64],
    ) -> Result<(), BatchError> {
        self.check_batch(law, batch, parameters)?;
        let width = self.batch_width();
        if out.len() != batch.points * width {
            return Err(BatchError::Length {
                name: "out",
                got: out.len(),
                want: batch.points * width,
                order: self.order(),
            });
        }
        // The points are independent: the batch is cut into one run of points per core,
        // each in workspaces of its own, so the values do not depend on the cut.
        let wanted = batch.points.div_ceil(MIN_POINTS_PER_THREAD);
        let threads = if wanted <= 1 { 1 } else { cores().min(wanted) };
        let chunk = batch.points.div_ceil(threads).max(1);
        // One run on the calling thread; more, each on a thread of its own.
        let bad: Vec<(usize, PointError)> = if threads == 1 {
            self.evaluate_run(law, batch, parameters, 0, out)
        } else {
            std::thread::scope(|scope| {
                let runs: Vec<_> = out
                    .chunks_mut(chunk * width)
                    .enumerate()
                    .map(|(i, rows)| {
                        scope.spawn(move || {
                            self.evaluate_run(law, batch, parameters, i * chunk, rows)
                        })
                    })
                    .collect();
                runs.into_iter()
                    .flat_map(|run| {
                        run.join()
                            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                    })
                    .collect()
            })
        };
        if bad.is_empty() {
            Ok(())
        } else {
            Err(BatchError::Points {
                points: bad,
                total: batch.points,
            })
        }
    }

    /// Evaluates the points `first..first + rows.len() / width` into `rows`; returns the
    /// bad ones (the rows are then not all written, and the caller keeps none).
    fn evaluate_run(
        &self,
        law: LawKind,
        batch: &Batch<'_>,
        parameters: &[f64],
        first: usize,
        rows: &mut [f64],
    ) -> Vec<(usize, PointError)> {
        let shape = self.shape();
        let width = self.batch_width();
        let constrained = law == LawKind::Constrained;
        let evaluator = self.law_evaluator(law);
        let mut law_work = evaluator.workspace(parameters);
        let mut gain_work = self.input_gain.workspace(parameters);
        // Where each output of the law's tape goes in a row, found once.
        let gather: Vec<(usize, usize)> = evaluator
            .tape
            .signals()
            .iter()
            .enumerate()
            .filter_map(|(output, &signal)| column(signal, shape).map(|c| (c, output)))
            .collect();
        debug_assert_eq!(gather.len(), width, "every column of a row has its signal");
        let mut bad = Vec::new();
        // Whether the shared inputs are in the law's workspace yet.
        let mut shared_set = false;
        let block = shape.inputs() > 1;
        let sizes = (shape.inputs(), shape.jet(), shape.gains());
        let (shared, block_shared) = match block {
            false => (
                batch.shared_checks(shape, constrained, self.gamma()),
                Default::default(),
            ),
            true => {
                let first = (batch.points > 0)
                    .then(|| batch.block_view(0, sizes, shape.states(), constrained));
                (
                    SharedChecks::default(),
                    self.block_shared(batch, first.as_ref()),
                )
            }
        };
        for (offset, row) in rows.chunks_mut(width).enumerate() {
            let p = first + offset;
            let checked = if block {
                let view = batch.block_view(p, sizes, shape.states(), constrained);
                let g = self.input_matrices(&mut gain_work, view.x);
                self.check_block_point(&view, g, constrained, &block_shared)
            } else {
                let view = batch.view(p, shape, constrained);
                let g = self.input_gains(&mut gain_work, &view);
                view.check_domain_sharing(self.gamma(), g, constrained, &shared)
            };
            let outcome = checked
                .and_then(|()| batch.check_estimates(p, self.unknowns().len()))
                .and_then(|()| {
                    set_inputs(evaluator, &mut law_work, batch, p, !shared_set);
                    shared_set = true;
                    evaluator.run(&mut law_work);
                    if law_work.outputs.iter().all(|v| v.is_finite()) {
                        return Ok(());
                    }
                    let signals = evaluator.tape.signals();
                    for (&signal, &value) in signals.iter().zip(&law_work.outputs) {
                        finite_signal(law, signal, value)?;
                    }
                    Ok(())
                });
            match outcome {
                Ok(()) => {
                    for &(c, output) in &gather {
                        row[c] = law_work.outputs[output];
                    }
                }
                Err(error) => bad.push((p, error)),
            }
        }
        bad
    }

    /// Checks every array's length and the parameters before any point is evaluated.
    fn check_batch(
        &self,
        law: LawKind,
        batch: &Batch<'_>,
        parameters: &[f64],
    ) -> Result<(), BatchError> {
        let (shape, n, points) = (self.shape(), self.order(), batch.points);
        let constrained = law == LawKind::Constrained;
        let expect = |name: &'static str, input: &Input<'_>, width: usize| {
            let want = if input.shared { width } else { points * width };
            if input.values.len() == want {
                Ok(())
            } else {
                Err(BatchError::Length {
                    name,
                    got: input.values.len(),
                    want,
                    order: n,
                })
            }
        };
        let m = shape.inputs();
        expect("x", &batch.x, shape.states())?;
        expect("u", &batch.u, m)?;
        expect("yd", &batch.y_d, m * shape.jet())?;
        expect("k", &batch.k, shape.gains())?;
        for (name, input) in [
            ("p1", &batch.p1),
            ("p2", &batch.p2),
            ("u_min", &batch.u_min),
            ("u_max", &batch.u_max),
        ] {
            expect(name, input, m)?;
        }
        let (jet, one) = if constrained {
            (m * shape.jet(), m)
        } else {
            (0, 0)
        };
        expect("lo", &batch.lo, jet)?;
        expect("hi", &batch.hi, jet)?;
        expect("delta", &batch.delta, one)?;
        let unknowns = shape.unknowns();
        expect("theta_hat", &batch.theta_hat, unknowns)?;
        expect("adaptation", &batch.adaptation, unknowns)?;
        let names = self.parameter_names();
        if parameters.len() != names.len() {
            return Err(BatchError::Parameters(format!(
                "the plant has {} parameters ({}), but {} values were given",
                names.len(),
                names.join(", "),
                parameters.len()
            )));
        }
        if let Some((name, value)) = names.iter().zip(parameters).find(|(_, v)| !v.is_finite()) {
            return Err(BatchError::Parameters(format!(
                "parameter `{name}` = {value} is not a finite number"
            )));
        }
        Ok(())
    }

    /// The law's tape: the adaptive law's for a spec with unknowns.
    fn law_evaluator(&self, law: LawKind) -> &Evaluator {
        match (self.adaptive(), law) {
            (None, LawKind::Tracking) => &self.tracking,
            (None, LawKind::Constrained) => &self.constrained,
            (Some(adaptive), law) => adaptive.law(law),
        }
    }

    /// g_1..g_n at the point, from the input gain's own tape.
    fn input_gains<'w>(&self, work: &'w mut Workspace, view: &PointView<'_>) -> &'w [f64] {
        work.set(0, view.x);
        self.input_gain.run(work);
        &work.outputs
    }
}

/// Copies point `p`'s inputs into a law's workspace (the parameters are in place already):
/// every input when `all`, else only those given per point, the shared ones being in place
/// from the first point. The barrier law's own inputs are read only for it.
fn set_inputs(evaluator: &Evaluator, work: &mut Workspace, batch: &Batch<'_>, p: usize, all: bool) {
    let layout = evaluator.layout;
    let shape = layout.shape();
    let jet = match evaluator.tape.law() {
        Some(LawKind::Constrained) => shape.jet(),
        _ => 0,
    };
    let set = |work: &mut Workspace, start: usize, input: &Input<'_>, width: usize| {
        if all || !input.shared {
            work.set(start, input.row(p, width));
        }
    };
    let m = shape.inputs();
    set(work, 0, &batch.x, shape.states());
    set(work, layout.input(0), &batch.u, m);
    set(work, layout.reference(0), &batch.y_d, m * shape.jet());
    set(work, layout.gain(0), &batch.k, shape.gains());
    // Each input's constants sit together in the layout, so a constant's row of m is
    // spread one entry per input.
    let constants = [
        (ActuatorConst::P1, &batch.p1),
        (ActuatorConst::P2, &batch.p2),
        (ActuatorConst::UMin, &batch.u_min),
        (ActuatorConst::UMax, &batch.u_max),
    ];
    for (constant, input) in constants {
        if all || !input.shared {
            for (j, value) in input.row(p, m).iter().enumerate() {
                work.set(layout.actuator(constant, j), std::slice::from_ref(value));
            }
        }
    }
    if jet > 0 {
        set(work, layout.lower(0), &batch.lo, m * jet);
        set(work, layout.upper(0), &batch.hi, m * jet);
        set(work, layout.delta(0), &batch.delta, m);
    }
    let unknowns = shape.unknowns();
    if unknowns > 0 {
        set(work, layout.estimate(0), &batch.theta_hat, unknowns);
        set(work, layout.adaptation(0), &batch.adaptation, unknowns);
    }
}

impl Batch<'_> {
    /// Point `p`'s estimates finite and its adaptation gains finite and >= 0, by the
    /// runtime's rules; nothing to check for a spec without unknowns.
    fn check_estimates(&self, p: usize, unknowns: usize) -> Result<(), PointError> {
        if unknowns == 0 {
            return Ok(());
        }
        domain::estimates(self.theta_hat.row(p, unknowns)).map_err(PointError::Domain)?;
        domain::adaptation_gains(self.adaptation.row(p, unknowns)).map_err(PointError::Domain)
    }

    /// The checks of the inputs every point shares, each taken once, on the first point's
    /// view (a shared input's values are every point's).
    fn shared_checks(&self, shape: Shape, constrained: bool, gamma: f64) -> SharedChecks {
        if self.points == 0 {
            return SharedChecks::default();
        }
        let view = self.view(0, shape, constrained);
        let actuator = [&self.p1, &self.p2, &self.u_min, &self.u_max];
        let jets = [&self.y_d, &self.lo, &self.hi];
        SharedChecks {
            actuator: actuator
                .iter()
                .all(|input| input.shared)
                .then(|| view.actuator(gamma)),
            gains: self.k.shared.then(|| domain::gains(view.k)),
            jets: jets
                .iter()
                .all(|input| input.shared)
                .then(|| view.jets_finite()),
            delta: (constrained && self.delta.shared).then(|| view.delta_valid()),
        }
    }

    /// Point `p`'s inputs.
    fn view(&self, p: usize, shape: Shape, constrained: bool) -> PointView<'_> {
        let jet = if constrained { shape.jet() } else { 0 };
        let one = |input: &Input<'_>| input.row(p, 1)[0];
        PointView {
            x: self.x.row(p, shape.states()),
            u: one(&self.u),
            y_d: self.y_d.row(p, shape.jet()),
            lo: self.lo.row(p, jet),
            hi: self.hi.row(p, jet),
            k: self.k.row(p, shape.gains()),
            actuator: ActuatorParams {
                u_min: one(&self.u_min),
                u_max: one(&self.u_max),
                p1: one(&self.p1),
                p2: one(&self.p2),
            },
            delta: constrained.then(|| one(&self.delta)),
        }
    }
}

/// The cores the process may use, read once: `available_parallelism` reads the cgroup's
/// files on every call (seen: certify's one-point batches spent most of their time in it).
fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES
        .get_or_init(|| std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get))
}
