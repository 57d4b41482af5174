//! Every spec of `specs/`, declared as a user would, in a crate that denies the lints serious
//! projects run: clippy's default, pedantic and nursery groups (`.ci/run` passes
//! `-D warnings -W clippy::pedantic -W clippy::nursery`) and rustc's `missing_docs`,
//! `unreachable_pub` and `unused_qualifications`. The generated items must pass them all.
#![deny(missing_docs, unreachable_pub, unused_qualifications)]

/// The paper's plant, from its spec file.
#[backstep::plant(spec = "../specs/paper.toml")]
#[derive(Clone, Copy, Debug)]
pub struct Paper {
    /// The coefficient of x1^2 in x1'.
    pub a: f64,
}

/// A first-order plant.
#[backstep::plant(spec = "../specs/first_order.toml")]
#[derive(Clone, Copy, Debug)]
pub struct FirstOrder {
    /// The spec's `a`.
    pub a: f64,
    /// The spec's `b`.
    pub b: f64,
}

/// A third-order plant.
#[backstep::plant(spec = "../specs/third_order.toml")]
#[derive(Clone, Copy, Debug)]
pub struct ThirdOrder {
    /// The spec's `a`.
    pub a: f64,
    /// The spec's `b`.
    pub b: f64,
    /// The spec's `c`.
    pub c: f64,
}

/// A fourth-order plant.
#[backstep::plant(spec = "../specs/fourth_order.toml")]
#[derive(Clone, Copy, Debug)]
pub struct FourthOrder {
    /// The spec's `a`.
    pub a: f64,
    /// The spec's `b`.
    pub b: f64,
    /// The spec's `c`.
    pub c: f64,
}

/// The paper's plant in single precision, as firmware builds it.
#[backstep::plant(spec = "../specs/paper.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct PaperSingle {
    /// The coefficient of x1^2 in x1'.
    pub a: f32,
}

/// A plant with sin in its dynamics, in single precision.
#[backstep::plant(spec = "../specs/third_order.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct ThirdOrderSingle {
    /// The spec's `a`.
    pub a: f32,
    /// The spec's `b`.
    pub b: f32,
    /// The spec's `c`.
    pub c: f32,
}

/// A sixth-order plant.
#[backstep::plant(spec = "../specs/sixth_order.toml")]
#[derive(Clone, Copy, Debug)]
pub struct SixthOrder {
    /// The spec's `a`.
    pub a: f64,
}

/// A plant written inline, with the struct's fields as parameters.
#[backstep::plant(
    x1 = a * x1.powi(2) + x2,
    x2 = b * x1 * x2 - x1 + (1.0 + x1.powi(2)) * u,
    input = u,
    r = 2
)]
#[derive(Clone, Copy, Debug)]
pub struct Inline {
    /// The coefficient of x1^2.
    pub a: f64,
    /// The coupling in x2'.
    pub b: f64,
}

/// Single-letter names, as in a textbook: states x, y, z, w and parameters a to d.
#[backstep::plant(
    x = a * x + y,
    y = b * x * y + z,
    z = c * z.sin() + w,
    w = d * x * w + (2.0 + w.cos()) * v,
    input = v
)]
#[derive(Clone, Copy, Debug)]
pub struct Letters {
    /// a.
    pub a: f64,
    /// b.
    pub b: f64,
    /// c.
    pub c: f64,
    /// d.
    pub d: f64,
}

/// A private plant from a spec file: its generated items must not be `pub` beyond reach.
#[backstep::plant(spec = "../specs/paper.toml")]
#[derive(Clone, Copy, Debug)]
struct Private {
    a: f64,
}

/// Uses the private plant, so that it is not dead code.
#[must_use]
pub const fn private_gain() -> f64 {
    Private::SPEC_DEFAULTS.a
}

/// Right-hand sides that invite clippy's float lints when written by hand: long literals,
/// `powf(0.5)`, `ln(1 + x)`, `exp(x) - 1`, `x * x`, a negated product, a constant quotient.
#[backstep::plant(
    x1 = 0.123456789012 * (1.0 + x1).ln() + 1234567.5 * x1 + x2,
    x2 = (x1.exp() - 1.0) * x2 + x1.powf(0.5) + x2 * x2 - 1.0 * x1 / 3.0 + (2.5 + x1.sin()) * x3,
    x3 = -(x1 * x3) + x3.tanh().powi(3) + (x2 - x2) + (1.0 + x3.powi(2)) * u,
    input = u
)]
#[derive(Clone, Copy, Debug)]
pub struct Tricky {}

/// A plant whose drift ignores the state: its generated `drift` takes a state it never
/// reads, and must still pass `unused_variables`.
#[backstep::plant(x1 = 2.0 + (1.0 + 0.0 * x1) * u, input = u)]
#[derive(Clone, Copy, Debug)]
pub struct ConstantDrift {}

/// The paper's plant with its three drift coefficients unknown: the adaptive laws too.
#[backstep::plant(spec = "../specs/paper_adaptive.toml")]
#[derive(Clone, Copy, Debug)]
pub struct PaperAdaptive {
    /// The coefficient of x1^2 in x1' (nominal).
    pub a: f64,
    /// The coefficient of x1 x2 in x2' (nominal).
    pub b: f64,
    /// The coefficient of -x1 in x2' (nominal).
    pub c: f64,
}

/// A sixth-order adaptive plant in single precision.
#[backstep::plant(spec = "../specs/sixth_order_adaptive.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct SixthOrderAdaptive32 {
    /// The coefficient in every drift (nominal).
    pub a: f32,
    /// The damping of x6 (nominal).
    pub b: f32,
}

/// An adaptive plant written inline, one unknown.
#[backstep::plant(
    x1 = a * x1.powi(2) + x2,
    x2 = b * x1 * x2 - x1 + (1.0 + x1.powi(2)) * u,
    input = u,
    unknown = [b]
)]
#[derive(Clone, Copy, Debug)]
pub struct InlineAdaptive {
    /// The coefficient of x1^2, known.
    pub a: f64,
    /// The coupling in x2', estimated.
    pub b: f64,
}

/// A two-link arm in mass-matrix form: a block plant of two inputs.
#[backstep::plant(spec = "../specs/block/arm2.toml")]
#[derive(Clone, Copy, Debug)]
pub struct Arm2 {
    /// The arm's inertia constant p1.
    pub p1: f64,
    /// The arm's inertia constant p2.
    pub p2: f64,
    /// The arm's coupling constant p3.
    pub p3: f64,
    /// The arm's gravity constant p4.
    pub p4: f64,
    /// The arm's gravity constant p5.
    pub p5: f64,
    /// The acceleration of gravity.
    pub grav: f64,
    /// The joints' viscous friction.
    pub b: f64,
}

/// A ship in the horizontal plane: a block plant of three inputs.
#[backstep::plant(spec = "../specs/block/ship3.toml")]
#[derive(Clone, Copy, Debug)]
pub struct Ship3 {
    /// The mass matrix's m11.
    pub m11: f64,
    /// The mass matrix's m22.
    pub m22: f64,
    /// The mass matrix's m23.
    pub m23: f64,
    /// The mass matrix's m33.
    pub m33: f64,
    /// The damping's d11.
    pub d11: f64,
    /// The damping's d22.
    pub d22: f64,
    /// The damping's d23.
    pub d23: f64,
    /// The damping's d32.
    pub d32: f64,
    /// The damping's d33.
    pub d33: f64,
}

/// Two coupled channels, in single precision.
#[backstep::plant(spec = "../specs/block/coupled2.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct Coupled2 {
    /// The spec's `a`.
    pub a: f32,
    /// The spec's `c`.
    pub c: f32,
}
