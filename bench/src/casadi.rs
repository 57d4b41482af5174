//! CasADi's generated C behind a safe call: the one place this crate calls foreign code.
//!
//! Every function CasADi generates has the same C interface: `f(arg, res, iw, w, mem)`, with
//! `arg` a pointer per input, `res` a pointer per output, and `iw`, `w` work vectors whose
//! sizes `f_work` reports. The laws in tests/casadi/c/laws.c take the fixture's inputs in its
//! order [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta] and return u_c.
#![allow(unsafe_code)]

use backstep_eval::Point;
use std::ffi::c_int;

type CasadiInt = i64;

/// A CasADi function's evaluation entry point.
type Evaluate = unsafe extern "C" fn(
    arg: *const *const f64,
    res: *const *mut f64,
    iw: *mut CasadiInt,
    w: *mut f64,
    mem: c_int,
) -> c_int;

/// A CasADi function's sparsity of input i: [rows, columns, ...].
type InputSparsity = unsafe extern "C" fn(i: CasadiInt) -> *const CasadiInt;

/// A CasADi function's work-size query.
type WorkSizes = unsafe extern "C" fn(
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
}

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
    #[error("`{0}` failed")]
    Failed(String),
}

/// One of the generated C laws, with its work vectors and the inputs of one point laid out
/// as CasADi reads them.
pub struct CasadiLaw {
    name: &'static str,
    evaluate: Evaluate,
    /// The number of values each input holds.
    input_lengths: [usize; INPUTS],
    iw: Vec<CasadiInt>,
    w: Vec<f64>,
}

/// A point's inputs in CasADi's order, owned so the pointers stay valid while it lives.
pub struct CasadiInputs {
    columns: [Vec<f64>; INPUTS],
}

impl CasadiInputs {
    pub fn new(point: &Point) -> Self {
        let jet_len = point.y_d.len();
        let bound = |values: &[f64]| {
            if values.is_empty() {
                vec![0.0; jet_len]
            } else {
                values.to_vec()
            }
        };
        Self {
            columns: [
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
            ],
        }
    }
}

impl CasadiLaw {
    /// The law `<stem>_<tracking|constrained>_uc` of laws.c.
    pub fn new(name: &str) -> Result<Self, CasadiError> {
        let &(name, evaluate, work, sparsity) = FUNCTIONS
            .iter()
            .find(|(known, ..)| *known == name)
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
            name,
            evaluate,
            input_lengths,
            iw: vec![0; size(iw)],
            w: vec![0.0; size(w)],
        })
    }

    /// u_c at one point.
    pub fn evaluate(&mut self, inputs: &CasadiInputs) -> Result<f64, CasadiError> {
        for (input, (column, &wanted)) in inputs.columns.iter().zip(&self.input_lengths).enumerate()
        {
            if column.len() != wanted {
                return Err(CasadiError::Input {
                    name: self.name.to_owned(),
                    input,
                    wanted,
                    got: column.len(),
                });
            }
        }
        let arg: [*const f64; INPUTS] = std::array::from_fn(|i| inputs.columns[i].as_ptr());
        let mut u_c = f64::NAN;
        let res: [*mut f64; 1] = [&raw mut u_c];
        // SAFETY: `arg` holds one pointer per input, each to as many doubles as the input's
        // dimension (checked above against the function's own sparsity);
        // `res` one pointer to a double; the work vectors have the sizes the function asked
        // for. The function only reads `arg` and writes `res` and the work vectors.
        let status = unsafe {
            (self.evaluate)(
                arg.as_ptr(),
                res.as_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
                0,
            )
        };
        if status == 0 {
            Ok(u_c)
        } else {
            Err(CasadiError::Failed(self.name.to_owned()))
        }
    }
}
