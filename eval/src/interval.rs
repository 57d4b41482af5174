//! Interval arithmetic with outward rounding, and a tape evaluated over boxes: the ground of
//! `backstep certify`.
//!
//! Soundness, the invariant every operation keeps: for any reals in the operands'
//! enclosures, the exact result of the operation lies in the result's enclosure.
//! - `+ - * /` and `sqrt` are correctly rounded in IEEE 754, so each computed end is within
//!   half an ulp of the exact one; it is moved one ulp outward (`next_down` / `next_up`).
//! - The transcendental functions are the runtime's (`math`): libm's, which are within 1 ulp
//!   of the exact value, and `tanh`, within 2 ulp of libm's. Their ends are moved
//!   [`FUNCTION_ULPS`] ulps outward, and ranges come from monotonicity or from the function's
//!   extrema (sin and cos), located with a margin that only ever widens the result.
//! - Anything that comes out NaN (inf - inf, 0 * inf) becomes the whole line, flagged.
//!
//! The tape's registers are evaluated in its execution order, as `Tape::run` does; every
//! operation whose domain the enclosure may leave (a divisor that may be 0, ln or sqrt of a
//! value that may be out of range, a pole of tan, powf of a base that may be negative) is
//! reported with its register, so the caller can prove or refute it.

use crate::tape::{Op, Reg, Tape};
use backstep_design::internals::{Func, Var};
use backstep_runtime::math;
use core::f64::consts::PI;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// How many ulps outward a transcendental function's ends are moved: twice the error bound
/// the functions are known to meet (libm's 1 ulp, plus `tanh`'s 2 ulp from libm's).
pub const FUNCTION_ULPS: u32 = 4;

/// A closed interval [lo, hi] that contains a real value; `lo <= hi`, either end may be
/// infinite. The whole line stands for "anything", including where an operation failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Enclosure {
    pub lo: f64,
    pub hi: f64,
}

/// Why an operation of a tape may be undefined somewhere in a box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Issue {
    /// A divisor whose enclosure holds 0.
    Divisor,
    /// ln of a value that may be <= 0.
    Ln,
    /// sqrt of a value that may be < 0.
    Sqrt,
    /// tan at or near a pole.
    TanPole,
    /// powf of a base that may be negative (with a fractional exponent) or 0 (with a
    /// negative one).
    Powf,
    /// A result that is not finite, or NaN, somewhere in the box.
    NotFinite,
}

impl Issue {
    /// The issue in words, for a certificate.
    pub fn describe(self) -> &'static str {
        match self {
            Issue::Divisor => "a divisor may vanish",
            Issue::Ln => "ln of a value that may be <= 0",
            Issue::Sqrt => "sqrt of a value that may be negative",
            Issue::TanPole => "tan at or near a pole",
            Issue::Powf => "powf of a base outside its domain",
            Issue::NotFinite => "a value that may not be finite",
        }
    }
}

fn down(x: f64) -> f64 {
    if x.is_nan() {
        f64::NEG_INFINITY
    } else {
        x.next_down()
    }
}

fn up(x: f64) -> f64 {
    if x.is_nan() {
        f64::INFINITY
    } else {
        x.next_up()
    }
}

fn down_by(x: f64, ulps: u32) -> f64 {
    (0..ulps).fold(x, |v, _| down(v))
}

fn up_by(x: f64, ulps: u32) -> f64 {
    (0..ulps).fold(x, |v, _| up(v))
}

impl Enclosure {
    /// Every real number.
    pub const ENTIRE: Enclosure = Enclosure {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// The point x, exactly.
    pub fn point(x: f64) -> Enclosure {
        if x.is_nan() {
            return Enclosure::ENTIRE;
        }
        Enclosure { lo: x, hi: x }
    }

    /// [lo, hi]; NaN ends, or lo > hi, give the whole line (never an unsound empty set).
    pub fn new(lo: f64, hi: f64) -> Enclosure {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Enclosure::ENTIRE;
        }
        Enclosure { lo, hi }
    }

    /// The computed ends moved one ulp outward: the enclosure of a correctly rounded result.
    fn rounded(lo: f64, hi: f64) -> Enclosure {
        Enclosure::new(down(lo), up(hi))
    }

    /// The ends moved [`FUNCTION_ULPS`] outward: the enclosure of a libm result.
    fn function(lo: f64, hi: f64) -> Enclosure {
        Enclosure::new(down_by(lo, FUNCTION_ULPS), up_by(hi, FUNCTION_ULPS))
    }

    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    pub fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// The smallest enclosure of both.
    pub fn hull(self, other: Enclosure) -> Enclosure {
        Enclosure {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    pub fn width(self) -> f64 {
        self.hi - self.lo
    }

    pub fn midpoint(self) -> f64 {
        0.5 * self.lo + 0.5 * self.hi
    }

    /// The quotient, and whether the divisor may be 0 (then the whole line).
    pub fn divide(self, b: Enclosure) -> (Enclosure, Option<Issue>) {
        if b.contains(0.0) {
            return (Enclosure::ENTIRE, Some(Issue::Divisor));
        }
        let quotients = [
            self.lo / b.lo,
            self.lo / b.hi,
            self.hi / b.lo,
            self.hi / b.hi,
        ];
        if quotients.iter().any(|q| q.is_nan()) {
            return (Enclosure::ENTIRE, Some(Issue::NotFinite));
        }
        let lo = quotients.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = quotients.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (Enclosure::rounded(lo, hi), None)
    }

    pub fn sqrt(self) -> (Enclosure, Option<Issue>) {
        if self.hi < 0.0 {
            return (Enclosure::ENTIRE, Some(Issue::Sqrt));
        }
        let issue = (self.lo < 0.0).then_some(Issue::Sqrt);
        let lo = math::sqrt(self.lo.max(0.0));
        let hi = math::sqrt(self.hi);
        (Enclosure::new(down(lo).max(0.0), up(hi)), issue)
    }

    pub fn exp(self) -> Enclosure {
        let e = Enclosure::function(math::exp(self.lo), math::exp(self.hi));
        Enclosure::new(e.lo.max(0.0), e.hi)
    }

    pub fn ln(self) -> (Enclosure, Option<Issue>) {
        if self.hi <= 0.0 {
            return (Enclosure::ENTIRE, Some(Issue::Ln));
        }
        if self.lo <= 0.0 {
            let hi = up_by(math::ln(self.hi), FUNCTION_ULPS);
            return (Enclosure::new(f64::NEG_INFINITY, hi), Some(Issue::Ln));
        }
        (
            Enclosure::function(math::ln(self.lo), math::ln(self.hi)),
            None,
        )
    }

    pub fn tanh(self) -> Enclosure {
        let e = Enclosure::function(math::tanh(self.lo), math::tanh(self.hi));
        Enclosure::new(e.lo.max(-1.0), e.hi.min(1.0))
    }

    /// sin over the enclosure: the ends' values, with 1 where a maximum pi/2 + 2 pi k lies
    /// within (or near) it, and -1 for a minimum.
    pub fn sin(self) -> Enclosure {
        self.periodic(math::sin, 0.5 * PI, 1.5 * PI)
    }

    /// cos: maxima at 2 pi k, minima at pi + 2 pi k.
    pub fn cos(self) -> Enclosure {
        self.periodic(math::cos, 0.0, PI)
    }

    fn periodic(self, f: fn(f64) -> f64, maximum: f64, minimum: f64) -> Enclosure {
        let unit = Enclosure { lo: -1.0, hi: 1.0 };
        if !self.is_finite() || self.width() >= 2.0 * PI || self.lo.abs().max(self.hi.abs()) > 1e15
        {
            return unit;
        }
        let ends = Enclosure::function(f(self.lo).min(f(self.hi)), f(self.lo).max(f(self.hi)));
        let mut lo = ends.lo.max(-1.0);
        let mut hi = ends.hi.min(1.0);
        if holds_critical_point(self, maximum) {
            hi = 1.0;
        }
        if holds_critical_point(self, minimum) {
            lo = -1.0;
        }
        Enclosure::new(lo, hi)
    }

    /// tan, monotone between its poles at pi/2 + k pi; an enclosure at or near a pole is
    /// flagged and is the whole line.
    pub fn tan(self) -> (Enclosure, Option<Issue>) {
        if !self.is_finite() || self.width() >= PI || holds_point_of_period(self, 0.5 * PI, PI) {
            return (Enclosure::ENTIRE, Some(Issue::TanPole));
        }
        (
            Enclosure::function(math::tan(self.lo), math::tan(self.hi)),
            None,
        )
    }

    /// x^p for a constant p, as `math::powf` (libm's `pow`) computes it.
    pub fn powf(self, p: f64) -> (Enclosure, Option<Issue>) {
        if p == 0.0 {
            return (Enclosure::point(1.0), None);
        }
        let integer = p.fract() == 0.0 && p.abs() < 2f64.powi(53);
        if self.lo < 0.0 && !integer {
            let clipped = Enclosure::new(0.0, self.hi.max(0.0));
            let (value, _) = clipped.powf(p);
            return (value.hull(Enclosure::ENTIRE), Some(Issue::Powf));
        }
        if p < 0.0 && self.contains(0.0) {
            return (Enclosure::ENTIRE, Some(Issue::Powf));
        }
        let f = |x: f64| math::powf(x, p);
        let value = if self.lo >= 0.0 {
            // Monotone on [0, inf): increasing for p > 0, decreasing for p < 0.
            if p > 0.0 {
                Enclosure::function(f(self.lo), f(self.hi))
            } else {
                Enclosure::function(f(self.hi), f(self.lo))
            }
        } else {
            // An integer power of a base that may be negative: |x|^p with the parity's sign.
            let magnitude = self.abs();
            let (m, _) = magnitude.powf(p);
            let even = (p / 2.0).fract() == 0.0;
            if even {
                m
            } else if self.hi <= 0.0 {
                -m
            } else {
                // Odd, across 0 (p > 0 here, as 0 is excluded for p < 0): monotone.
                Enclosure::function(f(self.lo), f(self.hi))
            }
        };
        (value, None)
    }

    /// The common part of two enclosures of the same value; `None` where they are apart,
    /// which no two sound enclosures of one real are.
    pub fn intersect(self, other: Enclosure) -> Option<Enclosure> {
        let (lo, hi) = (self.lo.max(other.lo), self.hi.min(other.hi));
        (lo <= hi).then_some(Enclosure { lo, hi })
    }

    /// x^2 over the enclosure: [mig^2, mag^2], rounded outward, never below 0.
    pub fn square(self) -> Enclosure {
        let (small, large) = (self.mignitude(), self.magnitude());
        Enclosure::new(down(small * small).max(0.0), up(large * large))
    }

    /// The largest |x| over the enclosure.
    pub fn magnitude(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// The smallest |x| over the enclosure (0 where it holds 0).
    pub fn mignitude(self) -> f64 {
        if self.contains(0.0) {
            0.0
        } else {
            self.lo.abs().min(self.hi.abs())
        }
    }

    /// |x| over the enclosure.
    pub fn abs(self) -> Enclosure {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Enclosure {
                lo: 0.0,
                hi: (-self.lo).max(self.hi),
            }
        }
    }
}

impl Add for Enclosure {
    type Output = Enclosure;
    fn add(self, b: Enclosure) -> Enclosure {
        Enclosure::rounded(self.lo + b.lo, self.hi + b.hi)
    }
}

impl Sub for Enclosure {
    type Output = Enclosure;
    fn sub(self, b: Enclosure) -> Enclosure {
        Enclosure::rounded(self.lo - b.hi, self.hi - b.lo)
    }
}

impl Neg for Enclosure {
    type Output = Enclosure;
    fn neg(self) -> Enclosure {
        Enclosure {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Enclosure {
    type Output = Enclosure;
    fn mul(self, b: Enclosure) -> Enclosure {
        let products = [
            self.lo * b.lo,
            self.lo * b.hi,
            self.hi * b.lo,
            self.hi * b.hi,
        ];
        if products.iter().any(|p| p.is_nan()) {
            // 0 * inf: the exact product of finite reals in the operands is any value.
            return Enclosure::ENTIRE;
        }
        let lo = products.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = products.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Enclosure::rounded(lo, hi)
    }
}

/// Whether `offset + 2 pi k` may lie in the enclosure for some integer k.
fn holds_critical_point(x: Enclosure, offset: f64) -> bool {
    holds_point_of_period(x, offset, 2.0 * PI)
}

/// Whether `offset + period k` may lie in `x` for some integer k. The candidate k are found
/// in floating point and checked with a margin of 1e-9 relative to the arguments' size, far
/// above the rounding of the computation: a point the margin lets in only widens the result.
fn holds_point_of_period(x: Enclosure, offset: f64, period: f64) -> bool {
    let margin = 1e-9 * (1.0 + x.lo.abs().max(x.hi.abs()));
    let first = ((x.lo - margin - offset) / period).floor();
    let last = ((x.hi + margin - offset) / period).ceil();
    let mut k = first;
    while k <= last {
        let point = offset + period * k;
        if point >= x.lo - margin && point <= x.hi + margin {
            return true;
        }
        k += 1.0;
    }
    false
}

/// A tape evaluated over a box: every register's enclosure, and the operations whose
/// domain the box may leave.
#[derive(Clone, Debug)]
pub struct Enclosed {
    pub values: Vec<Enclosure>,
    /// Each operation that may be undefined somewhere in the box, by its destination register.
    pub issues: Vec<(usize, Issue)>,
    /// Whether some output depends on the register somewhere in the box.
    pub live: Vec<bool>,
}

impl Enclosed {
    /// Whether every register an output depends on stays within [-limit, limit] over the
    /// box (`f32::MAX` for an f32 law: no overflow).
    pub fn within(&self, limit: f64) -> bool {
        self.values
            .iter()
            .zip(&self.live)
            .all(|(v, &live)| !live || v.magnitude() <= limit)
    }
}

/// A leaf of the tape over a box, for [`Tape::enclose_centred`].
#[derive(Clone, Debug, PartialEq)]
pub struct BoxLeaf {
    /// Its enclosure over the box.
    pub over: Enclosure,
    /// Its enclosure at the box's centre.
    pub centre: Enclosure,
    /// Its derivatives' enclosures over the box, one per coordinate of the box.
    pub gradient: Vec<Enclosure>,
}

/// One operation's natural enclosure from its operands', and the issue it may raise.
fn natural(op: Op, v: impl Fn(Reg) -> Enclosure) -> (Enclosure, Option<Issue>) {
    match op {
        Op::Add(a, b) => (v(a) + v(b), None),
        Op::Sub(a, b) => (v(a) - v(b), None),
        // x * x is a square: never negative, where the product of two independent
        // enclosures of x would straddle 0 (the dependency problem at its simplest).
        Op::Mul(a, b) if a == b => (v(a).square(), None),
        Op::Mul(a, b) => (v(a) * v(b), None),
        Op::Div(a, b) => v(a).divide(v(b)),
        Op::Neg(a) => (-v(a), None),
        Op::Func(func, a) => match func {
            Func::Sqrt => v(a).sqrt(),
            Func::Exp => (v(a).exp(), None),
            Func::Ln => v(a).ln(),
            Func::Sin => (v(a).sin(), None),
            Func::Cos => (v(a).cos(), None),
            Func::Tan => v(a).tan(),
            Func::Tanh => (v(a).tanh(), None),
        },
        Op::Powf(a, p) => v(a).powf(p),
        Op::Select(c, a, b) => {
            let cond = v(c);
            let value = if cond.lo > 0.0 {
                v(a)
            } else if cond.hi <= 0.0 {
                v(b)
            } else {
                v(a).hull(v(b))
            };
            (value, None)
        }
    }
}

/// Where `op` is a `Select` whose condition is the register `positive`, known > 0 over the
/// part of the box being enclosed though its enclosure reaches down to 0, the condition's
/// enclosure moved above 0 so the positive branch is taken; the register and its enclosure,
/// for [`restore`].
fn assume_positive(
    values: &mut [Enclosure],
    op: Op,
    positive: Option<usize>,
) -> Option<(usize, Enclosure)> {
    let Op::Select(c, ..) = op else {
        return None;
    };
    let c = c as usize;
    let held = values[c];
    if positive != Some(c) || held.lo < 0.0 {
        return None;
    }
    let tiny = f64::MIN_POSITIVE;
    values[c] = Enclosure {
        lo: held.lo.max(tiny),
        hi: held.hi.max(tiny),
    };
    Some((c, held))
}

/// Puts back what [`assume_positive`] moved.
fn restore(values: &mut [Enclosure], held: Option<(usize, Enclosure)>) {
    if let Some((c, value)) = held {
        values[c] = value;
    }
}

/// An operation's gradient over the box into `slope`, by the forward-mode rule with its
/// operands' enclosures and gradients, and `result` its enclosure; false where the
/// function may not be differentiable on the box, or an operand's gradient is not known.
fn derivative(
    op: Op,
    values: &[Enclosure],
    result: Enclosure,
    gradient: &[Enclosure],
    known: &[bool],
    d: usize,
    slope: &mut [Enclosure],
) -> bool {
    let v = |reg: Reg| values[reg as usize];
    let g = |reg: Reg| &gradient[reg as usize * d..(reg as usize + 1) * d];
    let ok = |reg: Reg| known[reg as usize];
    // The chain rule through a unary function whose derivative over the operand is `f`.
    let mut chain = |a: Reg, f: Enclosure| -> bool {
        if !ok(a) || !f.is_finite() {
            return false;
        }
        for (s, &ga) in slope.iter_mut().zip(g(a)) {
            *s = f * ga;
        }
        true
    };
    match op {
        Op::Add(a, b) | Op::Sub(a, b) => {
            if !(ok(a) && ok(b)) {
                return false;
            }
            let subtract = matches!(op, Op::Sub(..));
            for ((s, &ga), &gb) in slope.iter_mut().zip(g(a)).zip(g(b)) {
                *s = if subtract { ga - gb } else { ga + gb };
            }
            true
        }
        Op::Mul(a, b) => {
            if !(ok(a) && ok(b)) {
                return false;
            }
            for ((s, &ga), &gb) in slope.iter_mut().zip(g(a)).zip(g(b)) {
                *s = ga * v(b) + v(a) * gb;
            }
            true
        }
        Op::Div(a, b) => {
            if !(ok(a) && ok(b)) {
                return false;
            }
            // (a/b)' = (a' - (a/b) b') / b, b bounded away from 0 (no issue was raised).
            for ((s, &ga), &gb) in slope.iter_mut().zip(g(a)).zip(g(b)) {
                *s = (ga - result * gb).divide(v(b)).0;
            }
            true
        }
        Op::Neg(_) | Op::Func(..) | Op::Powf(..) | Op::Select(..) => {
            match unary_factor(op, values, result) {
                Some((a, f)) => chain(a, f),
                None => false,
            }
        }
    }
}

/// For an operation of one operand (a select's taken branch counts as one): that operand
/// and the enclosure of the derivative over it, by which its gradient is multiplied; `None`
/// where the function may not be differentiable on the box (a square root reaching 0, a
/// power whose derivative leaves its domain, an undecided select, which may jump between
/// its branches).
fn unary_factor(op: Op, values: &[Enclosure], result: Enclosure) -> Option<(Reg, Enclosure)> {
    let v = |reg: Reg| values[reg as usize];
    match op {
        Op::Neg(a) => Some((a, Enclosure::point(-1.0))),
        Op::Func(func, a) => {
            let x = v(a);
            let f = match func {
                Func::Sqrt if result.lo > 0.0 => Enclosure::point(0.5).divide(result).0,
                Func::Sqrt => return None,
                Func::Exp => result,
                Func::Ln => Enclosure::point(1.0).divide(x).0,
                Func::Sin => x.cos(),
                Func::Cos => -x.sin(),
                Func::Tan => Enclosure::point(1.0) + result * result,
                Func::Tanh => Enclosure::point(1.0) - result * result,
            };
            Some((a, f))
        }
        Op::Powf(a, p) => {
            let (power, issue) = v(a).powf(p - 1.0);
            issue.is_none().then(|| (a, Enclosure::point(p) * power))
        }
        Op::Select(c, a, b) => {
            let cond = v(c);
            if cond.lo > 0.0 {
                Some((a, Enclosure::point(1.0)))
            } else if cond.hi <= 0.0 {
                Some((b, Enclosure::point(1.0)))
            } else {
                None
            }
        }
        Op::Add(..) | Op::Sub(..) | Op::Mul(..) | Op::Div(..) => None,
    }
}

/// A non-negative number rounded up at every step: the arithmetic of an upper bound on a
/// rounding error, so the bound computed is never below the exact value of its formula
/// (NaN, from 0 * inf, becomes inf).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct Upper(f64);

impl Add for Upper {
    type Output = Upper;
    fn add(self, b: Upper) -> Upper {
        Upper(up(self.0 + b.0))
    }
}

impl Mul for Upper {
    type Output = Upper;
    fn mul(self, b: Upper) -> Upper {
        Upper(up(self.0 * b.0))
    }
}

impl Div for Upper {
    type Output = Upper;
    /// Divided by a lower bound of the divisor's magnitude (0 gives inf).
    fn div(self, b: Upper) -> Upper {
        Upper(up(self.0 / b.0))
    }
}

impl Upper {
    fn max(self, b: Upper) -> Upper {
        Upper(self.0.max(b.0))
    }
}

impl Tape {
    /// Evaluates the tape over a box: each leaf's enclosure from `leaf`, then every
    /// instruction in execution order, as `run` does with floats.
    pub fn enclose(&self, leaf: impl Fn(Var) -> Enclosure) -> Enclosed {
        self.enclose_assuming(leaf, None)
    }

    /// [`Tape::enclose`] over the part of a box where the leaf `positive` is > 0, though its
    /// enclosure may reach 0: a `Select` whose condition is that leaf takes its positive
    /// branch. What a box cut where u changes sign needs, (0, hi] being no float interval.
    pub fn enclose_assuming(
        &self,
        leaf: impl Fn(Var) -> Enclosure,
        positive: Option<Var>,
    ) -> Enclosed {
        let positive = self.leaf_register(positive);
        let mut values = vec![Enclosure::ENTIRE; self.register_count()];
        for (slot, &var) in values.iter_mut().zip(self.leaves()) {
            *slot = leaf(var);
        }
        for (register, constant) in self.constant_registers() {
            values[register] = Enclosure::point(constant);
        }
        let operations: Vec<(Reg, Op)> = self.operations().collect();
        let mut issues = Vec::new();
        for &(dst, op) in &operations {
            let held = assume_positive(&mut values, op, positive);
            let (value, issue) = natural(op, |reg| values[reg as usize]);
            restore(&mut values, held);
            let issue = issue.or_else(|| (!value.is_finite()).then_some(Issue::NotFinite));
            if let Some(issue) = issue {
                issues.push((dst as usize, issue));
            }
            values[dst as usize] = value;
        }
        self.finish(&operations, values, issues)
    }

    /// Evaluates the tape over a box in the centred (mean-value) form as well as the natural
    /// one, each register's enclosure the intersection of the two: f(X) lies in
    /// f(c) + f'(X) (X - c) where f is differentiable on the box, and this form's width
    /// shrinks with the box's square where the natural form's shrinks with its width, so it
    /// beats the dependency problem on small boxes (the barrier law's terms, a difference
    /// of functions of the same x1). `offsets` are the box's sides less its centre, X - c,
    /// one per coordinate; `leaf` gives each leaf over the box, at the centre, and its
    /// gradient. The derivatives are enclosed over the box by forward-mode rules in interval
    /// arithmetic; a register whose function may not be differentiable on the box (an
    /// operation with an issue, a `Select` whose condition is undecided, sqrt at 0) keeps
    /// its natural enclosure, and so does everything computed from it.
    pub fn enclose_centred(
        &self,
        offsets: &[Enclosure],
        leaf: impl Fn(Var) -> BoxLeaf,
    ) -> Enclosed {
        self.centred(offsets, leaf, None).0
    }

    /// [`Tape::enclose_centred`], with the enclosure over the box of output `index`'s
    /// gradient in the box's coordinates: `None` where its function may not be
    /// differentiable on the box. What a search for a minimum reads: a derivative whose
    /// enclosure excludes 0 puts the minimum on a face. `positive` as for
    /// [`Tape::enclose_assuming`].
    pub fn enclose_centred_with_gradient(
        &self,
        offsets: &[Enclosure],
        leaf: impl Fn(Var) -> BoxLeaf,
        index: usize,
        positive: Option<Var>,
    ) -> (Enclosed, Option<Vec<Enclosure>>) {
        let d = offsets.len();
        let (enclosed, gradient, known) = self.centred(offsets, leaf, positive);
        let register = self.output_of_register(index);
        let gradient = known[register].then(|| gradient[register * d..(register + 1) * d].to_vec());
        (enclosed, gradient)
    }

    /// The centred form's enclosures, every register's gradient (d entries each) and
    /// whether its function is differentiable on the box, so the entries hold its
    /// derivatives.
    fn centred(
        &self,
        offsets: &[Enclosure],
        leaf: impl Fn(Var) -> BoxLeaf,
        positive: Option<Var>,
    ) -> (Enclosed, Vec<Enclosure>, Vec<bool>) {
        let positive = self.leaf_register(positive);
        let d = offsets.len();
        let leaves: Vec<BoxLeaf> = self.leaves().iter().map(|&var| leaf(var)).collect();
        debug_assert!(leaves.iter().all(|l| l.gradient.len() == d));
        let registers = self.register_count();
        let centre = {
            let mut values = vec![Enclosure::ENTIRE; registers];
            for (slot, l) in values.iter_mut().zip(&leaves) {
                *slot = l.centre;
            }
            for (register, constant) in self.constant_registers() {
                values[register] = Enclosure::point(constant);
            }
            for (dst, op) in self.operations() {
                values[dst as usize] = natural(op, |reg| values[reg as usize]).0;
            }
            values
        };
        let mut values = vec![Enclosure::ENTIRE; registers];
        // Each register's gradient, d entries from `r * d`; `known[r]` says whether its
        // function is differentiable on the box, so the entries hold its derivatives.
        let zero = Enclosure::point(0.0);
        let mut gradient = vec![zero; registers * d];
        let mut known = vec![true; registers];
        for (r, l) in leaves.iter().enumerate() {
            values[r] = l.over;
            gradient[r * d..(r + 1) * d].copy_from_slice(&l.gradient);
        }
        for (register, constant) in self.constant_registers() {
            values[register] = Enclosure::point(constant);
        }
        let operations: Vec<(Reg, Op)> = self.operations().collect();
        let mut issues = Vec::new();
        let mut slope = vec![zero; d];
        for &(dst, op) in &operations {
            let held = assume_positive(&mut values, op, positive);
            let (natural_value, issue) = natural(op, |reg| values[reg as usize]);
            let differentiable = issue.is_none()
                && natural_value.is_finite()
                && derivative(op, &values, natural_value, &gradient, &known, d, &mut slope);
            restore(&mut values, held);
            let dst = dst as usize;
            let value = if differentiable {
                gradient[dst * d..(dst + 1) * d].copy_from_slice(&slope);
                let mean_value = slope
                    .iter()
                    .zip(offsets)
                    .fold(centre[dst], |sum, (&g, &h)| sum + g * h);
                natural_value.intersect(mean_value).unwrap_or(natural_value)
            } else {
                known[dst] = false;
                natural_value
            };
            let issue = issue.or_else(|| (!value.is_finite()).then_some(Issue::NotFinite));
            if let Some(issue) = issue {
                issues.push((dst, issue));
            }
            values[dst] = value;
        }
        (self.finish(&operations, values, issues), gradient, known)
    }

    /// The register of a leaf, if the tape reads it.
    fn leaf_register(&self, var: Option<Var>) -> Option<usize> {
        let var = var?;
        self.leaves().iter().position(|&v| v == var)
    }

    /// The enclosures with the issues of what reaches an output.
    fn finish(
        &self,
        operations: &[(Reg, Op)],
        values: Vec<Enclosure>,
        mut issues: Vec<(usize, Issue)>,
    ) -> Enclosed {
        // Only what reaches an output counts: the branch a decided `Select` does not take is
        // computed by the straight-line code too (and may divide by 0 there, as the code's
        // floats do), but no output depends on it anywhere in the box.
        let live = self.live_registers(operations, &values);
        issues.retain(|&(register, _)| live[register]);
        Enclosed {
            values,
            issues,
            live,
        }
    }

    /// [`Tape::rounding_bounds`] over a box: for each register, an upper bound, over every
    /// point of the box, of the first-order bound that running error analysis gives at the
    /// point, for the tape run in a float type of unit roundoff `unit` (2^-24 for f32). Each
    /// |value| is the enclosure's magnitude, each divisor's |b| its smallest magnitude, each
    /// |f'(a)| the largest over the operand's enclosure, and every sum and product is rounded
    /// up; a `Select` whose condition is undecided takes the larger of its branches' bounds.
    /// Like the bound at a point, it is first order (terms in u^2 and underflow left out).
    pub fn rounding_bounds_over(&self, enclosed: &Enclosed, unit: f64) -> Vec<f64> {
        let values = &enclosed.values;
        let mag = |reg: Reg| Upper(values[reg as usize].magnitude());
        let u = Upper(unit);
        let mut e: Vec<Upper> = values.iter().map(|v| u * Upper(v.magnitude())).collect();
        for (dst, op) in self.operations() {
            let result = values[dst as usize];
            let own = u * Upper(result.magnitude());
            let ea = |reg: Reg| e[reg as usize];
            let bound = match op {
                Op::Add(x, y) | Op::Sub(x, y) => ea(x) + ea(y) + own,
                Op::Mul(x, y) => mag(y) * ea(x) + mag(x) * ea(y) + own,
                Op::Div(x, y) => {
                    let divisor = Upper(values[y as usize].mignitude());
                    (ea(x) + Upper(result.magnitude()) * ea(y)) / divisor + own
                }
                Op::Neg(x) => ea(x),
                Op::Func(func, x) => {
                    let operand = values[x as usize];
                    let slope = match func {
                        Func::Sqrt => Upper(0.5) / Upper(result.lo.max(0.0)),
                        Func::Exp => Upper(result.magnitude()),
                        Func::Ln => Upper(1.0) / Upper(operand.mignitude()),
                        Func::Sin => Upper(operand.cos().magnitude()),
                        Func::Cos => Upper(operand.sin().magnitude()),
                        Func::Tan => Upper(1.0) + mag(dst) * mag(dst),
                        // 1 - tanh^2, at most 1 - mig(tanh)^2 (the square rounded down).
                        Func::Tanh => {
                            let m = result.mignitude();
                            Upper(up(1.0 - down(m * m).max(0.0)))
                        }
                    };
                    slope * ea(x) + Upper(4.0) * own
                }
                Op::Powf(x, p) => {
                    let operand = Upper(values[x as usize].mignitude());
                    Upper(p.abs()) * Upper(result.magnitude()) / operand * ea(x) + Upper(4.0) * own
                }
                Op::Select(c, x, y) => {
                    let cond = values[c as usize];
                    if cond.lo > 0.0 {
                        ea(x)
                    } else if cond.hi <= 0.0 {
                        ea(y)
                    } else {
                        ea(x).max(ea(y))
                    }
                }
            };
            e[dst as usize] = bound;
        }
        e.into_iter().map(|b| b.0).collect()
    }

    /// Which registers some output depends on over the box: backwards from the outputs,
    /// through every operand, except the untaken branch of a `Select` whose condition has
    /// one sign throughout.
    fn live_registers(&self, operations: &[(Reg, Op)], values: &[Enclosure]) -> Vec<bool> {
        let mut live = vec![false; values.len()];
        for output in self.output_registers() {
            live[output as usize] = true;
        }
        for &(dst, op) in operations.iter().rev() {
            if !live[dst as usize] {
                continue;
            }
            let mut mark = |reg: Reg| live[reg as usize] = true;
            match op {
                Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => {
                    mark(a);
                    mark(b);
                }
                Op::Neg(a) | Op::Func(_, a) | Op::Powf(a, _) => mark(a),
                Op::Select(c, a, b) => {
                    mark(c);
                    let cond = values[c as usize];
                    if cond.lo > 0.0 {
                        mark(a);
                    } else if cond.hi <= 0.0 {
                        mark(b);
                    } else {
                        mark(a);
                        mark(b);
                    }
                }
            }
        }
        live
    }

    /// Output `index`'s enclosure after [`Tape::enclose`].
    pub fn enclosed_output(&self, enclosed: &Enclosed, index: usize) -> Enclosure {
        enclosed.values[self.output_of_register(index)]
    }

    fn output_of_register(&self, index: usize) -> usize {
        self.output_registers().nth(index).map_or(0, |r| r as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of an enclosure, its ends and points between.
    fn samples(x: Enclosure) -> Vec<f64> {
        (0..=200)
            .map(|i| x.lo + (x.hi - x.lo) * f64::from(i) / 200.0)
            .collect()
    }

    fn holds_every_sample(x: Enclosure, f: impl Fn(f64) -> f64, result: Enclosure) {
        for s in samples(x) {
            let y = f(s);
            assert!(
                result.contains(y),
                "f({s}) = {y} outside [{}, {}]",
                result.lo,
                result.hi
            );
        }
    }

    #[test]
    fn arithmetic_rounds_outward() {
        // 0.1 + 0.2 is not 0.3 in floats; the exact sum of the two doubles lies in the result.
        let sum = Enclosure::point(0.1) + Enclosure::point(0.2);
        assert!(sum.lo < 0.1 + 0.2 && 0.1 + 0.2 < sum.hi);
        // 1/3: the exact quotient is between the neighbours of the rounded one.
        let (third, issue) = Enclosure::point(1.0).divide(Enclosure::point(3.0));
        assert!(issue.is_none() && third.lo < 1.0 / 3.0 && 1.0 / 3.0 < third.hi);
        // The exact products' signs, by a fused multiply-add (one rounding of the exact value).
        assert!(third.lo.mul_add(3.0, -1.0) < 0.0 && third.hi.mul_add(3.0, -1.0) > 0.0);
        // Signs of a product across 0.
        let p = Enclosure::new(-2.0, 3.0) * Enclosure::new(-5.0, 1.0);
        assert!(p.contains(-15.0) && p.contains(10.0) && p.lo <= -15.0 && p.hi >= 10.0);
    }

    #[test]
    fn a_divisor_holding_zero_is_flagged_at_either_end() {
        for divisor in [
            Enclosure::new(-1.0, 1.0),
            Enclosure::new(0.0, 1.0),
            Enclosure::new(-1.0, 0.0),
            Enclosure::point(0.0),
        ] {
            let (q, issue) = Enclosure::point(1.0).divide(divisor);
            assert_eq!(issue, Some(Issue::Divisor));
            assert_eq!(q, Enclosure::ENTIRE);
        }
        let (q, issue) = Enclosure::point(1.0).divide(Enclosure::new(f64::MIN_POSITIVE, 1.0));
        assert!(issue.is_none() && q.hi >= 1.0 / f64::MIN_POSITIVE);
    }

    #[test]
    fn ln_near_zero_and_below() {
        let (tiny, issue) = Enclosure::new(1e-300, 1.0).ln();
        assert!(issue.is_none() && tiny.lo <= 1e-300f64.ln() && tiny.hi >= 0.0);
        assert_eq!(Enclosure::new(0.0, 1.0).ln().1, Some(Issue::Ln));
        assert_eq!(Enclosure::new(-1.0, -0.5).ln().1, Some(Issue::Ln));
        // ln 1 = 0 exactly, inside the widened result.
        assert!(Enclosure::point(1.0).ln().0.contains(0.0));
        holds_every_sample(
            Enclosure::new(1e-6, 50.0),
            f64::ln,
            Enclosure::new(1e-6, 50.0).ln().0,
        );
    }

    #[test]
    fn powf_of_negative_bases() {
        // A fractional power of a base that may be negative is flagged.
        assert_eq!(Enclosure::new(-0.5, 2.0).powf(0.5).1, Some(Issue::Powf));
        // An even integer power of a base across 0: [0, max^p].
        let (even, issue) = Enclosure::new(-3.0, 2.0).powf(2.0);
        assert!(issue.is_none() && even.lo <= 0.0 && even.hi >= 9.0 && even.lo >= -1e-300);
        // An odd one keeps the sign.
        let (odd, _) = Enclosure::new(-3.0, -2.0).powf(3.0);
        assert!(odd.contains(-27.0) && odd.contains(-8.0) && odd.hi < 0.0);
        // A negative power of a base that may be 0.
        assert_eq!(Enclosure::new(0.0, 1.0).powf(-1.5).1, Some(Issue::Powf));
        // p = 1.5 on a positive base, sampled.
        let x = Enclosure::new(0.01, 4.0);
        holds_every_sample(x, |v: f64| v.powf(1.5), x.powf(1.5).0);
        holds_every_sample(x, |v: f64| v.powf(-2.5), x.powf(-2.5).0);
        let across = Enclosure::new(-2.0, 1.5);
        holds_every_sample(across, |v: f64| v.powf(3.0), across.powf(3.0).0);
        holds_every_sample(across, |v: f64| v.powf(4.0), across.powf(4.0).0);
    }

    #[test]
    fn tan_near_its_poles() {
        let half_pi = 0.5 * PI;
        assert_eq!(Enclosure::new(1.0, half_pi).tan().1, Some(Issue::TanPole));
        assert_eq!(Enclosure::new(1.0, half_pi - 1e-7).tan().1, None);
        assert_eq!(Enclosure::new(-1.6, -1.5).tan().1, Some(Issue::TanPole));
        assert_eq!(Enclosure::new(4.0, 4.8).tan().1, Some(Issue::TanPole)); // 3 pi / 2 = 4.712
        let x = Enclosure::new(-1.4, 1.4);
        holds_every_sample(x, f64::tan, x.tan().0);
        let far = Enclosure::new(100.0, 101.0); // between the poles 31.5 pi and 32.5 pi
        assert_eq!(far.tan().1, None);
        holds_every_sample(far, f64::tan, far.tan().0);
    }

    #[test]
    fn sin_and_cos_find_their_extrema() {
        let x = Enclosure::new(1.0, 2.0); // holds pi/2
        assert_eq!(x.sin().hi, 1.0);
        assert!(x.sin().lo <= 1.0f64.sin().min(2.0f64.sin()));
        let y = Enclosure::new(3.0, 3.3); // holds pi
        assert_eq!(y.cos().lo, -1.0);
        for range in [
            Enclosure::new(-0.3, 0.2),
            Enclosure::new(10.0, 12.5),
            Enclosure::new(-7.0, -6.0),
            Enclosure::new(1e6, 1e6 + 1.0),
        ] {
            holds_every_sample(range, f64::sin, range.sin());
            holds_every_sample(range, f64::cos, range.cos());
        }
        assert_eq!(Enclosure::new(0.0, 7.0).sin(), Enclosure::new(-1.0, 1.0));
    }

    #[test]
    fn exp_tanh_sqrt_hold_their_samples() {
        let x = Enclosure::new(-20.0, 5.0);
        holds_every_sample(x, f64::exp, x.exp());
        holds_every_sample(x, f64::tanh, x.tanh());
        let y = Enclosure::new(0.0, 9.0);
        holds_every_sample(y, f64::sqrt, y.sqrt().0);
        assert!(y.sqrt().0.contains(3.0) && y.sqrt().0.contains(0.0));
        assert_eq!(Enclosure::new(-1.0, 1.0).sqrt().1, Some(Issue::Sqrt));
    }

    #[test]
    fn a_square_is_never_negative_and_holds_its_samples() {
        for x in [
            Enclosure::new(-2.0, 3.0),
            Enclosure::new(-3.0, -0.5),
            Enclosure::new(0.125, 0.375),
            Enclosure::point(0.0),
        ] {
            let square = x.square();
            assert!(square.lo >= 0.0, "{square:?}");
            holds_every_sample(x, |v| v * v, square);
        }
        // Across 0 the square's low end is 0, where the product of two copies would say -6.
        assert_eq!(Enclosure::new(-2.0, 3.0).square().lo, 0.0);
        assert!((Enclosure::new(-2.0, 3.0) * Enclosure::new(-2.0, 3.0)).lo <= -6.0);
        // 0.1^2 is not a double: the exact square lies inside, by fused multiply-adds.
        let tenth = Enclosure::point(0.1).square();
        assert!(0.1f64.mul_add(0.1, -tenth.lo) > 0.0 && 0.1f64.mul_add(0.1, -tenth.hi) < 0.0);
    }

    #[test]
    fn intersections_keep_the_common_part() {
        let a = Enclosure::new(0.0, 2.0);
        assert_eq!(
            a.intersect(Enclosure::new(1.0, 3.0)),
            Some(Enclosure::new(1.0, 2.0))
        );
        assert_eq!(
            a.intersect(Enclosure::new(2.0, 3.0)),
            Some(Enclosure::point(2.0))
        );
        assert_eq!(a.intersect(Enclosure::new(2.5, 3.0)), None);
        assert_eq!(a.intersect(Enclosure::ENTIRE), Some(a));
    }

    #[test]
    fn nan_never_shrinks_to_a_point() {
        assert_eq!(Enclosure::point(f64::NAN), Enclosure::ENTIRE);
        let inf = Enclosure::new(f64::INFINITY, f64::INFINITY);
        assert_eq!(inf - inf, Enclosure::ENTIRE);
        assert_eq!(Enclosure::point(0.0) * Enclosure::ENTIRE, Enclosure::ENTIRE);
    }
}
