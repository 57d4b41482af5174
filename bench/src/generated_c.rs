//! backstep's own generated C of the benchmarked laws (`backstep expand --lang c`, compiled by
//! `build.rs` at -O3) behind a safe call: the arguments of a point laid out once, their
//! lengths checked against the spec's order when they are made, so a call passes pointers
//! only; one point from Rust, or a batch from a loop in C (c/generated_loop.c).
#![allow(unsafe_code)]

use backstep_eval::Point;
use std::ffi::{c_int, c_long};

/// A law's C entry point called on prepared arguments, in `LawParameter::of`'s order: the
/// constrained law's or the tracking law's, each writing u_c through `$u_c`. The caller's
/// `unsafe` block states why the pointers are valid.
macro_rules! call_law {
    ($constrained:expr, $barrier:expr, $tracking:expr, $a:expr, $u_c:ident) => {
        if $constrained {
            ($barrier)(
                $a.x.as_ptr(),
                $a.u,
                $a.y_d.as_ptr(),
                $a.y_lo.as_ptr(),
                $a.y_hi.as_ptr(),
                $a.k.as_ptr(),
                $a.delta,
                $a.params.as_ptr(),
                &raw const $a.actuator,
                &raw mut $u_c,
            )
        } else {
            ($tracking)(
                $a.x.as_ptr(),
                $a.u,
                $a.y_d.as_ptr(),
                $a.k.as_ptr(),
                $a.params.as_ptr(),
                &raw const $a.actuator,
                &raw mut $u_c,
            )
        }
    };
}

/// The C files' `<p>_actuator`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct Actuator {
    u_min: f64,
    u_max: f64,
    p1: f64,
    p2: f64,
}

/// `<p>_tracking_command(x, u, y_d, k, params, actuator, u_c)`.
type TrackingCommand = unsafe extern "C" fn(
    x: *const f64,
    u: f64,
    y_d: *const f64,
    k: *const f64,
    params: *const f64,
    actuator: *const Actuator,
    u_c: *mut f64,
) -> c_int;

/// `<p>_tracking_command_unchecked(x, u, y_d, k, params, actuator, u_c)`: no checks, no code.
type TrackingUnchecked = unsafe extern "C" fn(
    x: *const f64,
    u: f64,
    y_d: *const f64,
    k: *const f64,
    params: *const f64,
    actuator: *const Actuator,
    u_c: *mut f64,
);

/// `<p>_constrained_command_unchecked(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, u_c)`.
type ConstrainedUnchecked = unsafe extern "C" fn(
    x: *const f64,
    u: f64,
    y_d: *const f64,
    y_lo: *const f64,
    y_hi: *const f64,
    k: *const f64,
    delta: f64,
    params: *const f64,
    actuator: *const Actuator,
    u_c: *mut f64,
);

/// `<p>_constrained_command(x, u, y_d, y_lo, y_hi, k, delta, params, actuator, u_c)`.
type ConstrainedCommand = unsafe extern "C" fn(
    x: *const f64,
    u: f64,
    y_d: *const f64,
    y_lo: *const f64,
    y_hi: *const f64,
    k: *const f64,
    delta: f64,
    params: *const f64,
    actuator: *const Actuator,
    u_c: *mut f64,
) -> c_int;

// SAFETY: these are the prototypes of the headers `backstep_design::expand_to_c` writes for
// these specs (build.rs compiles their sources into this crate), so each symbol exists with
// this type; the arrays' lengths are the specs' orders, which `GeneratedC::new` checks.
unsafe extern "C" {
    fn paper_tracking_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn paper_constrained_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn sixth_order_tracking_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn sixth_order_constrained_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn chain8_tracking_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn chain8_constrained_command(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    ) -> c_int;
    fn paper_tracking_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
    fn paper_constrained_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
    fn sixth_order_tracking_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
    fn sixth_order_constrained_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
    fn chain8_tracking_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        k: *const f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
    fn chain8_constrained_command_unchecked(
        x: *const f64,
        u: f64,
        y_d: *const f64,
        y_lo: *const f64,
        y_hi: *const f64,
        k: *const f64,
        delta: f64,
        params: *const f64,
        actuator: *const Actuator,
        u_c: *mut f64,
    );
}

/// One point's arguments as c/generated_loop.c's `bench_point` reads them: pointers into a
/// [`CArguments`] that a [`CBatch`] owns.
#[repr(C)]
struct CPoint {
    x: *const f64,
    y_d: *const f64,
    y_lo: *const f64,
    y_hi: *const f64,
    k: *const f64,
    params: *const f64,
    actuator: *const Actuator,
    u: f64,
    delta: f64,
}

/// `bench_<p>_<law>(points, n, out)`: the checked command of n points, the codes or-ed.
type CheckedLoop = unsafe extern "C" fn(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;

/// `bench_<p>_<law>_unchecked(points, n, out)`: the unchecked command of n points.
type UncheckedLoop = unsafe extern "C" fn(points: *const CPoint, n: c_long, out: *mut f64);

// SAFETY: c/generated_loop.c defines these with these types (build.rs compiles it beside the
// laws); each reads n points, every pointer of each as its law's prototype reads it, and
// writes n doubles.
unsafe extern "C" {
    fn bench_paper_tracking(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_paper_constrained(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_paper_tracking_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
    fn bench_paper_constrained_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
    fn bench_sixth_order_tracking(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_sixth_order_constrained(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_sixth_order_tracking_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
    fn bench_sixth_order_constrained_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
    fn bench_chain8_tracking(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_chain8_constrained(points: *const CPoint, n: c_long, out: *mut f64) -> c_int;
    fn bench_chain8_tracking_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
    fn bench_chain8_constrained_unchecked(points: *const CPoint, n: c_long, out: *mut f64);
}

/// A spec's four loops in C.
#[derive(Clone, Copy)]
struct Loops {
    tracking: CheckedLoop,
    constrained: CheckedLoop,
    tracking_unchecked: UncheckedLoop,
    constrained_unchecked: UncheckedLoop,
}

impl Loops {
    fn of(stem: &str) -> Loops {
        match stem {
            "paper" => Loops {
                tracking: bench_paper_tracking,
                constrained: bench_paper_constrained,
                tracking_unchecked: bench_paper_tracking_unchecked,
                constrained_unchecked: bench_paper_constrained_unchecked,
            },
            "sixth_order" => Loops {
                tracking: bench_sixth_order_tracking,
                constrained: bench_sixth_order_constrained,
                tracking_unchecked: bench_sixth_order_tracking_unchecked,
                constrained_unchecked: bench_sixth_order_constrained_unchecked,
            },
            _ => Loops {
                tracking: bench_chain8_tracking,
                constrained: bench_chain8_constrained,
                tracking_unchecked: bench_chain8_tracking_unchecked,
                constrained_unchecked: bench_chain8_constrained_unchecked,
            },
        }
    }
}

/// Many points' arguments for [`GeneratedC::evaluate_in_c`], each laid out once, and the
/// pointers into them the loop in C reads.
pub struct CBatch {
    sizes: (usize, usize),
    /// Never changed after the batch is made, so `points`' pointers stay valid.
    arguments: Vec<CArguments>,
    points: Vec<CPoint>,
}

impl CBatch {
    /// The number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points' arguments, in order.
    pub fn arguments(&self) -> &[CArguments] {
        &self.arguments
    }
}

/// The generated C's command functions of one spec, with its order and parameter count.
#[derive(Clone, Copy)]
pub struct GeneratedC {
    order: usize,
    parameters: usize,
    tracking: TrackingCommand,
    constrained: ConstrainedCommand,
    tracking_unchecked: TrackingUnchecked,
    constrained_unchecked: ConstrainedUnchecked,
    loops: Loops,
}

/// Why a generated C law cannot be called, or refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GeneratedCError {
    #[error("no generated C for `{0}`; build.rs compiles paper, sixth_order and chain8")]
    Unknown(String),
    #[error("the point has {got} entries in `{name}`, and the spec needs {wanted}")]
    Length {
        name: &'static str,
        got: usize,
        wanted: usize,
    },
    #[error("the C law refused with code {0}")]
    Refused(c_int),
}

/// One point's arguments, laid out once and checked against the spec's sizes.
pub struct CArguments {
    /// The sizes they were checked against: the spec's order and parameter count.
    sizes: (usize, usize),
    x: Vec<f64>,
    u: f64,
    y_d: Vec<f64>,
    y_lo: Vec<f64>,
    y_hi: Vec<f64>,
    k: Vec<f64>,
    delta: f64,
    params: Vec<f64>,
    actuator: Actuator,
}

impl GeneratedC {
    /// The command functions of `stem`'s generated C.
    pub fn new(stem: &str) -> Result<Self, GeneratedCError> {
        let (order, parameters) = match stem {
            "paper" => (2, 1),
            "sixth_order" => (6, 1),
            "chain8" => (8, 0),
            other => return Err(GeneratedCError::Unknown(other.to_owned())),
        };
        let (tracking, constrained, tracking_unchecked, constrained_unchecked): (
            TrackingCommand,
            ConstrainedCommand,
            TrackingUnchecked,
            ConstrainedUnchecked,
        ) = match stem {
            "paper" => (
                paper_tracking_command,
                paper_constrained_command,
                paper_tracking_command_unchecked,
                paper_constrained_command_unchecked,
            ),
            "sixth_order" => (
                sixth_order_tracking_command,
                sixth_order_constrained_command,
                sixth_order_tracking_command_unchecked,
                sixth_order_constrained_command_unchecked,
            ),
            _ => (
                chain8_tracking_command,
                chain8_constrained_command,
                chain8_tracking_command_unchecked,
                chain8_constrained_command_unchecked,
            ),
        };
        Ok(Self {
            order,
            parameters,
            tracking,
            constrained,
            tracking_unchecked,
            constrained_unchecked,
            loops: Loops::of(stem),
        })
    }

    /// A batch of prepared arguments, each checked to be this spec's, for
    /// [`GeneratedC::evaluate_in_c`].
    pub fn batch(&self, arguments: Vec<CArguments>) -> Result<CBatch, GeneratedCError> {
        for a in &arguments {
            self.check_sizes(a)?;
        }
        // The arguments' vectors and actuators stay put: `arguments` is never changed after
        // this (moving the outer vector moves no element).
        let points = (arguments.iter())
            .map(|a| CPoint {
                x: a.x.as_ptr(),
                y_d: a.y_d.as_ptr(),
                y_lo: a.y_lo.as_ptr(),
                y_hi: a.y_hi.as_ptr(),
                k: a.k.as_ptr(),
                params: a.params.as_ptr(),
                actuator: &raw const a.actuator,
                u: a.u,
                delta: a.delta,
            })
            .collect();
        Ok(CBatch {
            sizes: (self.order, self.parameters),
            arguments,
            points,
        })
    }

    /// u_c of every point of a batch into `out` (its length the batch's), the loop in C:
    /// by the checked commands, or with `checked` false by the unchecked ones.
    pub fn evaluate_in_c(
        &self,
        batch: &CBatch,
        constrained: bool,
        checked: bool,
        out: &mut [f64],
    ) -> Result<(), GeneratedCError> {
        if batch.sizes != (self.order, self.parameters) {
            return Err(GeneratedCError::Length {
                name: "x",
                got: batch.sizes.0,
                wanted: self.order,
            });
        }
        if out.len() != batch.len() {
            return Err(GeneratedCError::Length {
                name: "out",
                got: out.len(),
                wanted: batch.len(),
            });
        }
        let n = c_long::try_from(batch.len()).map_err(|_| GeneratedCError::Length {
            name: "out",
            got: batch.len(),
            wanted: c_long::MAX as usize,
        })?;
        let (points, out) = (batch.points.as_ptr(), out.as_mut_ptr());
        let loops = self.loops;
        // SAFETY: the batch's points are this spec's (checked above, and each when the
        // batch was made), each pointer into arguments the batch owns and never changes;
        // the loop reads the n points and writes n doubles into `out`, whose length is n.
        let status = unsafe {
            match (constrained, checked) {
                (false, true) => (loops.tracking)(points, n, out),
                (true, true) => (loops.constrained)(points, n, out),
                (false, false) => {
                    (loops.tracking_unchecked)(points, n, out);
                    0
                }
                (true, false) => {
                    (loops.constrained_unchecked)(points, n, out);
                    0
                }
            }
        };
        if status == 0 {
            Ok(())
        } else {
            Err(GeneratedCError::Refused(status))
        }
    }

    /// A point's arguments, each length checked against the spec's; the parameters are
    /// the spec's values, which the fixture points use.
    pub fn arguments(&self, point: &Point, params: &[f64]) -> Result<CArguments, GeneratedCError> {
        let (n, jet) = (self.order, self.order + 2);
        let bound = |values: &[f64], offset: f64| -> Vec<f64> {
            if values.is_empty() {
                point.y_d.iter().map(|y| y + offset).collect()
            } else {
                values.to_vec()
            }
        };
        let arguments = CArguments {
            sizes: (self.order, self.parameters),
            x: point.x.clone(),
            u: point.u,
            y_d: point.y_d.clone(),
            y_lo: bound(&point.lo, -10.0),
            y_hi: bound(&point.hi, 10.0),
            k: point.k.clone(),
            delta: point.delta.unwrap_or(1.0),
            params: params.to_vec(),
            actuator: Actuator {
                u_min: point.u_min,
                u_max: point.u_max,
                p1: point.p1,
                p2: point.p2,
            },
        };
        for (name, got, wanted) in [
            ("x", arguments.x.len(), n),
            ("yd", arguments.y_d.len(), jet),
            ("lo", arguments.y_lo.len(), jet),
            ("hi", arguments.y_hi.len(), jet),
            ("k", arguments.k.len(), n + 1),
            ("params", arguments.params.len(), self.parameters),
        ] {
            if got != wanted {
                return Err(GeneratedCError::Length { name, got, wanted });
            }
        }
        Ok(arguments)
    }

    /// u_c of the tracking law (or, with `constrained`, the barrier law) at prepared
    /// arguments: the C's domain checks, then its command.
    #[inline(always)]
    pub fn command(
        &self,
        arguments: &CArguments,
        constrained: bool,
    ) -> Result<f64, GeneratedCError> {
        let a = arguments;
        self.check_sizes(a)?;
        let mut u_c = f64::NAN;
        // SAFETY: every array holds the length the function's prototype gives it: checked
        // when the arguments were made, against the sizes they carry, which are this spec's
        // (checked above). The function reads them and the actuator, and writes one double
        // through `u_c`.
        let status = unsafe { call_law!(constrained, self.constrained, self.tracking, a, u_c) };
        if status == 0 {
            Ok(u_c)
        } else {
            Err(GeneratedCError::Refused(status))
        }
    }

    /// Refuses arguments made for another spec, naming x.
    fn check_sizes(&self, a: &CArguments) -> Result<(), GeneratedCError> {
        if a.sizes == (self.order, self.parameters) {
            return Ok(());
        }
        Err(GeneratedCError::Length {
            name: "x",
            got: a.sizes.0,
            wanted: self.order,
        })
    }

    /// u_c at prepared arguments by the C's unchecked entry point: no domain check and no
    /// status, as a firmware calls it once its point is checked. Arguments made for another
    /// spec are refused, as [`GeneratedC::command`] refuses them.
    #[inline(always)]
    pub fn command_unchecked(
        &self,
        arguments: &CArguments,
        constrained: bool,
    ) -> Result<f64, GeneratedCError> {
        let a = arguments;
        self.check_sizes(a)?;
        let mut u_c = f64::NAN;
        // SAFETY: as in `command`: every array holds the length the prototype gives it,
        // checked against the sizes the arguments carry, which are this spec's; the function
        // reads them and the actuator, and writes one double through `u_c`.
        unsafe {
            call_law!(
                constrained,
                self.constrained_unchecked,
                self.tracking_unchecked,
                a,
                u_c
            );
        }
        Ok(u_c)
    }
}
