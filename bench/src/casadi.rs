//! CasADi's generated C behind a safe call: the one place this crate calls foreign code.
//!
//! Every function CasADi generates has the same C interface: `f(arg, res, iw, w, mem)`, with
//! `arg` a pointer per input, `res` a pointer per output, and `iw`, `w` work vectors whose
//! sizes `f_work` reports. The laws in tests/casadi/c/laws.c take the fixture's inputs in its
//! order [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta] and return u_c.
//!
//! The bench must time nothing but CasADi's function, so the work is split as a C caller
//! would split it: [`CasadiLaw::prepare`] checks a point's lengths against the function's
//! sparsity and lays out its argument pointers once, before the timed loop, and
//! [`CasadiLaw::evaluate`] only checks that the call was prepared for this function (an
//! integer compare) and calls it. `harness_empty_uc` (bench/c/harness.c), a function with the
//! same interface that does nothing, is called through the same path: its time is the
//! harness's own cost, the bench's guard.
#![allow(unsafe_code)]

use backstep_eval::Point;
use std::ffi::c_int;

pub(crate) type CasadiInt = i64;

/// A CasADi function's evaluation entry point.
pub(crate) type Evaluate = unsafe extern "C" fn(
    arg: *const *const f64,
    res: *const *mut f64,
    iw: *mut CasadiInt,
    w: *mut f64,
    mem: c_int,
) -> c_int;

/// A CasADi function's sparsity of input (or output) i: [rows, columns, ...].
pub(crate) type InputSparsity = unsafe extern "C" fn(i: CasadiInt) -> *const CasadiInt;

/// A CasADi function's work-size query.
pub(crate) type WorkSizes = unsafe extern "C" fn(
    sz_arg: *mut CasadiInt,
    sz_res: *mut CasadiInt,
    sz_iw: *mut CasadiInt,
    sz_w: *mut CasadiInt,
) -> c_int;

macro_rules! casadi_functions {
    ($($name:ident, $work:ident, $sparsity:ident;)*) => {
        // SAFETY: these are the signatures CasADi's C code generator writes for every
        // function (`casadi_int` is `long long`, 64 bits, in laws.c), and build.rs compiles
        // that file into this crate, so each symbol exists with this type.
        unsafe extern "C" {
            $(
                fn $name(
                    arg: *const *const f64,
                    res: *const *mut f64,
                    iw: *mut CasadiInt,
                    w: *mut f64,
                    mem: c_int,
                ) -> c_int;
                fn $work(
                    sz_arg: *mut CasadiInt,
                    sz_res: *mut CasadiInt,
                    sz_iw: *mut CasadiInt,
                    sz_w: *mut CasadiInt,
                ) -> c_int;
                fn $sparsity(i: CasadiInt) -> *const CasadiInt;
            )*
        }

        /// The generated functions by name, each with its work-size and sparsity queries.
        const FUNCTIONS: &[(&str, Evaluate, WorkSizes, InputSparsity)] = &[
            $((stringify!($name), $name as Evaluate, $work as WorkSizes, $sparsity as InputSparsity),)*
        ];
    };
}

casadi_functions! {
    paper_tracking_uc, paper_tracking_uc_work, paper_tracking_uc_sparsity_in;
    paper_constrained_uc, paper_constrained_uc_work, paper_constrained_uc_sparsity_in;
    sixth_order_tracking_uc, sixth_order_tracking_uc_work, sixth_order_tracking_uc_sparsity_in;
    sixth_order_constrained_uc, sixth_order_constrained_uc_work,
        sixth_order_constrained_uc_sparsity_in;
    chain8_tracking_uc, chain8_tracking_uc_work, chain8_tracking_uc_sparsity_in;
    chain8_constrained_uc, chain8_constrained_uc_work, chain8_constrained_uc_sparsity_in;
    harness_empty_uc, harness_empty_uc_work, harness_empty_uc_sparsity_in;
}

// SAFETY: bench/c/harness.c defines it with this prototype (`casadi_int` is `long long`).
unsafe extern "C" {
    fn harness_loop(
        f: Evaluate,
        args: *const *const *const f64,
        n: CasadiInt,
        out: *mut f64,
        iw: *mut CasadiInt,
        w: *mut f64,
    ) -> c_int;
}

/// The harness guard's function: CasADi's interface and the paper tracking law's sizes, and
/// no work.
pub const HARNESS_EMPTY: &str = "harness_empty_uc";

/// The number of inputs every law takes.
const INPUTS: usize = 11;

/// Why a CasADi law cannot be called.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CasadiError {
    #[error("laws.c has no function `{0}`; regenerate it with python3 tests/casadi/generate.py")]
    Unknown(String),
    #[error("`{name}` wants {wanted} inputs and {outputs} outputs, not 11 and 1")]
    Shape {
        name: String,
        wanted: i64,
        outputs: i64,
    },
    #[error("`{name}` takes {wanted} values for input {input}, and the point has {got}")]
    Input {
        name: String,
        input: usize,
        wanted: usize,
        got: usize,
    },
    #[error("the call was prepared for `{prepared}`, not for `{name}`; prepare it with this law")]
    Foreign {
        name: &'static str,
        prepared: &'static str,
    },
    #[error("`{0}` failed")]
    Failed(String),
}

/// One of the generated C laws, with its work vectors.
pub struct CasadiLaw {
    /// The function's index in `FUNCTIONS`, which a prepared call carries.
    index: usize,
    name: &'static str,
    evaluate: Evaluate,
    /// The number of values each input holds.
    input_lengths: [usize; INPUTS],
    iw: Vec<CasadiInt>,
    w: Vec<f64>,
}

/// A point's inputs in CasADi's order, checked against one function's sparsity, with the
/// pointers CasADi reads (`arg`) laid out: what a C caller sets up once per point.
pub struct CasadiCall {
    /// The index of the function it was checked against.
    function: usize,
    /// Owns what `arg` points into; a Vec's buffer stays put when the call moves.
    _columns: [Vec<f64>; INPUTS],
    arg: [*const f64; INPUTS],
}

/// Many points' calls with the array of their `arg` pointers, which a loop in C reads.
pub struct CasadiBatch {
    function: usize,
    calls: Vec<CasadiCall>,
    args: Vec<*const *const f64>,
}

impl CasadiBatch {
    pub fn calls(&self) -> &[CasadiCall] {
        &self.calls
    }
}

/// A point's inputs in CasADi's order.
fn columns(point: &Point) -> [Vec<f64>; INPUTS] {
    let jet_len = point.y_d.len();
    let bound = |values: &[f64]| {
        if values.is_empty() {
            vec![0.0; jet_len]
        } else {
            values.to_vec()
        }
    };
    [
        point.x.clone(),
        vec![point.u],
        point.y_d.clone(),
        bound(&point.lo),
        bound(&point.hi),
        point.k.clone(),
        vec![point.p1],
        vec![point.p2],
        vec![point.u_min],
        vec![point.u_max],
        vec![point.delta.unwrap_or(1.0)],
    ]
}

impl CasadiLaw {
    /// The law `<stem>_<tracking|constrained>_uc` of laws.c, or [`HARNESS_EMPTY`].
    pub fn new(name: &str) -> Result<Self, CasadiError> {
        let (index, &(name, evaluate, work, sparsity)) = FUNCTIONS
            .iter()
            .enumerate()
            .find(|(_, (known, ..))| *known == name)
            .ok_or_else(|| CasadiError::Unknown(name.to_owned()))?;
        let (mut arg, mut res, mut iw, mut w) = (0, 0, 0, 0);
        // SAFETY: the query writes four integers through the pointers, which are valid.
        let status = unsafe { work(&raw mut arg, &raw mut res, &raw mut iw, &raw mut w) };
        if status != 0 {
            return Err(CasadiError::Failed(name.to_owned()));
        }
        if arg != INPUTS as i64 || res != 1 {
            return Err(CasadiError::Shape {
                name: name.to_owned(),
                wanted: arg,
                outputs: res,
            });
        }
        let size = |n: CasadiInt| usize::try_from(n).unwrap_or(0);
        let input_lengths = std::array::from_fn(|i| {
            // SAFETY: i is below the function's input count (checked above), for which the
            // query returns its static sparsity, which starts with rows and columns.
            let pattern = unsafe { sparsity(i as CasadiInt) };
            if pattern.is_null() {
                return 0;
            }
            // SAFETY: as above: the pattern holds at least two integers.
            let (rows, columns) = unsafe { (*pattern, *pattern.add(1)) };
            size(rows) * size(columns)
        });
        Ok(Self {
            index,
            name,
            evaluate,
            input_lengths,
            iw: vec![0; size(iw)],
            w: vec![0.0; size(w)],
        })
    }

    /// A point's call, its lengths checked against this function's sparsity.
    pub fn prepare(&self, point: &Point) -> Result<CasadiCall, CasadiError> {
        let columns = columns(point);
        for (input, (column, &wanted)) in columns.iter().zip(&self.input_lengths).enumerate() {
            if column.len() != wanted {
                return Err(CasadiError::Input {
                    name: self.name.to_owned(),
                    input,
                    wanted,
                    got: column.len(),
                });
            }
        }
        let arg = std::array::from_fn(|i| columns[i].as_ptr());
        Ok(CasadiCall {
            function: self.index,
            _columns: columns,
            arg,
        })
    }

    /// u_c of a prepared call: nothing but the call, once the call is known to be this
    /// function's. Inlined, with its errors built out of line, so the timed loop holds the
    /// compare, the call and the status test only.
    #[inline(always)]
    pub fn evaluate(&mut self, call: &CasadiCall) -> Result<f64, CasadiError> {
        if call.function != self.index {
            return Err(self.foreign(call.function));
        }
        let mut u_c = f64::NAN;
        let res: [*mut f64; 1] = [&raw mut u_c];
        // SAFETY: `call.arg` holds one pointer per input, each to as many doubles as the
        // input's dimension for this function (checked by `prepare` against its sparsity,
        // and the call is this function's, checked above), into buffers the call owns;
        // `res` one pointer to a double; the work vectors have the sizes the function asked
        // for. The function only reads `arg` and writes `res` and the work vectors.
        let status = unsafe {
            (self.evaluate)(
                call.arg.as_ptr(),
                res.as_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
                0,
            )
        };
        if status == 0 {
            Ok(u_c)
        } else {
            Err(self.failed())
        }
    }

    #[cold]
    #[inline(never)]
    fn foreign(&self, function: usize) -> CasadiError {
        CasadiError::Foreign {
            name: self.name,
            prepared: FUNCTIONS.get(function).map_or("?", |f| f.0),
        }
    }

    #[cold]
    #[inline(never)]
    fn failed(&self) -> CasadiError {
        CasadiError::Failed(self.name.to_owned())
    }

    /// The calls of many points, for [`CasadiLaw::evaluate_in_c`].
    pub fn prepare_batch(&self, points: &[Point]) -> Result<CasadiBatch, CasadiError> {
        let calls = points
            .iter()
            .map(|p| self.prepare(p))
            .collect::<Result<Vec<_>, _>>()?;
        // The calls' `arg` arrays stay put: `calls` is never changed after this.
        let args = calls.iter().map(|c| c.arg.as_ptr()).collect();
        Ok(CasadiBatch {
            function: self.index,
            calls,
            args,
        })
    }

    /// u_c of every call of a batch into `out`, the loop in C (bench/c/harness.c): the
    /// floor a C caller pays, which the bench's guard measures the Rust path against.
    pub fn evaluate_in_c(
        &mut self,
        batch: &CasadiBatch,
        out: &mut [f64],
    ) -> Result<(), CasadiError> {
        if batch.function != self.index {
            return Err(self.foreign(batch.function));
        }
        let n = batch.args.len().min(out.len());
        // SAFETY: as in `evaluate`, for each of the batch's calls, all this function's
        // (checked above); the loop reads n of `batch.args`, each the `arg` array of one of
        // the calls the batch owns, and writes one double per call into `out`'s n.
        let status = unsafe {
            harness_loop(
                self.evaluate,
                batch.args.as_ptr(),
                n as CasadiInt,
                out.as_mut_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
            )
        };
        if status == 0 {
            Ok(())
        } else {
            Err(CasadiError::Failed(self.name.to_owned()))
        }
    }
}
