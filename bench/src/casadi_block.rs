//! CasADi's generated C of a block plant's laws (tests/casadi/c/block_laws.c, written by
//! tests/casadi/block.py) behind a safe call, as `casadi.rs` holds the single-input laws':
//! the same C interface, with u_c an output of m values.
#![allow(unsafe_code)]

use crate::casadi::{CasadiError, CasadiInt, Evaluate, InputSparsity as Sparsity, WorkSizes};
use backstep_eval::{BlockPoint, PerChannel};
use std::ffi::c_int;

// SAFETY: these are the signatures CasADi's C code generator writes for every function
// (`casadi_int` is `long long`, 64 bits, in block_laws.c), and build.rs compiles that file
// into this crate, so each symbol exists with this type.
unsafe extern "C" {
    fn arm2_tracking_uc(
        arg: *const *const f64,
        res: *const *mut f64,
        iw: *mut CasadiInt,
        w: *mut f64,
        mem: c_int,
    ) -> c_int;
    fn arm2_tracking_uc_work(
        sz_arg: *mut CasadiInt,
        sz_res: *mut CasadiInt,
        sz_iw: *mut CasadiInt,
        sz_w: *mut CasadiInt,
    ) -> c_int;
    fn arm2_tracking_uc_sparsity_in(i: CasadiInt) -> *const CasadiInt;
    fn arm2_tracking_uc_sparsity_out(i: CasadiInt) -> *const CasadiInt;
    fn arm2_constrained_uc(
        arg: *const *const f64,
        res: *const *mut f64,
        iw: *mut CasadiInt,
        w: *mut f64,
        mem: c_int,
    ) -> c_int;
    fn arm2_constrained_uc_work(
        sz_arg: *mut CasadiInt,
        sz_res: *mut CasadiInt,
        sz_iw: *mut CasadiInt,
        sz_w: *mut CasadiInt,
    ) -> c_int;
    fn arm2_constrained_uc_sparsity_in(i: CasadiInt) -> *const CasadiInt;
    fn arm2_constrained_uc_sparsity_out(i: CasadiInt) -> *const CasadiInt;
}

/// The block laws by name, with their queries.
const FUNCTIONS: &[(&str, Evaluate, WorkSizes, Sparsity, Sparsity)] = &[
    (
        "arm2_tracking_uc",
        arm2_tracking_uc as Evaluate,
        arm2_tracking_uc_work as WorkSizes,
        arm2_tracking_uc_sparsity_in as Sparsity,
        arm2_tracking_uc_sparsity_out as Sparsity,
    ),
    (
        "arm2_constrained_uc",
        arm2_constrained_uc as Evaluate,
        arm2_constrained_uc_work as WorkSizes,
        arm2_constrained_uc_sparsity_in as Sparsity,
        arm2_constrained_uc_sparsity_out as Sparsity,
    ),
];

/// The block specs whose laws block_laws.c holds.
pub const BLOCK_BENCH_SPECS: [&str; 1] = ["arm2"];

/// The inputs every block law takes: x, u, yd, lo, hi, k, p1, p2, umin, umax, delta.
const INPUTS: usize = 11;

/// One of the generated C block laws, with its work vectors.
pub struct CasadiBlockLaw {
    index: usize,
    name: &'static str,
    evaluate: Evaluate,
    input_lengths: [usize; INPUTS],
    /// The values of u_c, m.
    output_length: usize,
    iw: Vec<CasadiInt>,
    w: Vec<f64>,
}

/// A point's inputs in block.py's order, checked against one function's sparsity.
pub struct CasadiBlockCall {
    function: usize,
    _columns: [Vec<f64>; INPUTS],
    arg: [*const f64; INPUTS],
}

/// The number of values a sparsity pattern holds (rows times columns), 0 where none.
///
/// # Safety
/// SAFETY: `pattern` is null or points to a CasADi sparsity pattern, which starts with rows
/// and columns; every caller passes what a CasADi sparsity query returned.
unsafe fn dense_size(pattern: *const CasadiInt) -> usize {
    if pattern.is_null() {
        return 0;
    }
    // SAFETY: the caller's promise: the pattern holds at least two integers.
    let (rows, columns) = unsafe { (*pattern, *pattern.add(1)) };
    usize::try_from(rows).unwrap_or(0) * usize::try_from(columns).unwrap_or(0)
}

/// A point's inputs in block.py's order: the per-channel values expanded to m each.
fn columns(point: &BlockPoint) -> [Vec<f64>; INPUTS] {
    let m = point.u.len();
    let each = |value: &PerChannel| match value {
        PerChannel::Every(v) => vec![*v; m],
        PerChannel::Each(values) => values.clone(),
    };
    let jet_len = point.y_d.first().map_or(0, Vec::len);
    let flat = |jets: &[Vec<f64>]| -> Vec<f64> {
        if jets.is_empty() {
            vec![0.0; m * jet_len]
        } else {
            jets.iter().flatten().copied().collect()
        }
    };
    [
        point.x.clone(),
        point.u.clone(),
        flat(&point.y_d),
        flat(&point.lower_jets()),
        flat(&point.upper_jets()),
        point.k.iter().flat_map(&each).collect(),
        each(&point.p1),
        each(&point.p2),
        each(&point.u_min),
        each(&point.u_max),
        // delta per output; a tracking point has none, and the CasADi law does not read it.
        point
            .delta
            .as_ref()
            .map_or_else(|| vec![1.0; point.u.len()], &each),
    ]
}

impl CasadiBlockLaw {
    /// The law `<stem>_<tracking|constrained>_uc` of block_laws.c.
    pub fn new(name: &str) -> Result<Self, CasadiError> {
        let (index, &(name, evaluate, work, sparsity_in, sparsity_out)) = FUNCTIONS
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
        // SAFETY: i is below the function's input count (checked above), for which the query
        // returns its static sparsity pattern.
        let input_lengths =
            std::array::from_fn(|i| unsafe { dense_size(sparsity_in(i as CasadiInt)) });
        // SAFETY: the function has one output (checked above), whose pattern this returns.
        let output_length = unsafe { dense_size(sparsity_out(0)) };
        let size = |n: CasadiInt| usize::try_from(n).unwrap_or(0);
        Ok(Self {
            index,
            name,
            evaluate,
            input_lengths,
            output_length,
            iw: vec![0; size(iw)],
            w: vec![0.0; size(w)],
        })
    }

    /// The number of values u_c has.
    pub fn output_length(&self) -> usize {
        self.output_length
    }

    /// A point's call, its lengths checked against this function's sparsity.
    pub fn prepare(&self, point: &BlockPoint) -> Result<CasadiBlockCall, CasadiError> {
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
        Ok(CasadiBlockCall {
            function: self.index,
            _columns: columns,
            arg,
        })
    }

    /// u_c of a prepared call into `out`, which must hold [`Self::output_length`] values.
    #[inline(always)]
    pub fn evaluate(&mut self, call: &CasadiBlockCall, out: &mut [f64]) -> Result<(), CasadiError> {
        if call.function != self.index || out.len() != self.output_length {
            return Err(CasadiError::Failed(self.name.to_owned()));
        }
        let res: [*mut f64; 1] = [out.as_mut_ptr()];
        // SAFETY: `call.arg` holds one pointer per input, each to as many doubles as the
        // input's dimension for this function (checked by `prepare`, and the call is this
        // function's, checked above), into buffers the call owns; `res` one pointer to as
        // many doubles as the output has (checked above); the work vectors have the sizes
        // the function asked for. The function only reads `arg` and writes `res` and the
        // work vectors.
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
            Ok(())
        } else {
            Err(CasadiError::Failed(self.name.to_owned()))
        }
    }
}
