//! The exact Lyapunov identity of the math note as a numeric oracle.
//!
//! Along the closed loop (plant, actuator model, law), the design predicts V' exactly. This
//! module measures V' without the design's derivatives: it evaluates V over dual numbers
//! whose tangents are the closed-loop rates, which is forward-mode differentiation of V
//! itself. The design's eta' enter only through u_c, i.e. through u'; a wrong eta' breaks
//! the identity.

use crate::interp::{Dual, Point, PointError, Unbound, evaluate};
use backstep_design::Design;
use backstep_design::internals::Var;
use backstep_design::{LawKind, Signal};

/// V' along the closed loop at `point`, by dual numbers, and what the design predicts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LyapunovCheck {
    /// dV/dt measured along the closed-loop vector field.
    pub measured: f64,
    /// The design's closed form (-sum k_i phi_i^2 - k_{n+1} rho^2 for tracking).
    pub predicted: f64,
    /// The size of the terms that cancel in V', for a meaningful relative tolerance.
    pub scale: f64,
}

/// Measures V' (or W') of `law` of `design` at `point`.
pub fn lyapunov_check(
    design: &Design,
    law: LawKind,
    point: &Point,
) -> Result<LyapunovCheck, PointError> {
    let graph = design.model().graph();
    let unbound = |Unbound(var): Unbound| PointError::Unbound(var);
    // Both laws have every signal the oracle reads.
    let node = |signal: Signal| match design.signal(law, signal) {
        Some(id) => id,
        None => unreachable!("{law:?} has no {signal:?}"),
    };
    let n = design.model().order();
    // The plant's rates first, then the four signals the oracle needs, by name.
    let mut outputs = design.model().rhs().to_vec();
    let wanted = [Signal::Uc, Signal::H, Signal::LyapunovRate, Signal::Rho];
    for signal in wanted {
        outputs.push(node(signal));
    }
    let values = evaluate(graph, &outputs, |v| point.leaf(design, v)).map_err(unbound)?;
    let [u_c, h, predicted, rho] = [0, 1, 2, 3].map(|k| values[n + k]);
    // The actuator model: u' = p1 h(u) u_c - p1 p2 u.
    let u_rate = point.p1 * h * u_c - point.p1 * point.p2 * point.u;
    let jet_rate = |jet: &[f64], k: usize| jet.get(k + 1).copied().unwrap_or(0.0);
    let rate = |var: Var| -> f64 {
        match var {
            Var::State(j) => values[j],
            Var::Input => u_rate,
            Var::Ref(k) => jet_rate(&point.y_d, k),
            Var::Lower(k) => jet_rate(&point.lo, k),
            Var::Upper(k) => jet_rate(&point.hi, k),
            Var::Param(_) | Var::Gain(_) | Var::Actuator(_) | Var::Delta => 0.0,
        }
    };
    let measured = evaluate(graph, &[node(Signal::Lyapunov)], |v| {
        point.leaf(design, v).map(|value| Dual::new(value, rate(v)))
    })
    .map_err(unbound)?[0]
        .eps;
    let state_terms: f64 = (0..n).map(|j| values[j].abs()).sum();
    let scale = predicted.abs() + (rho * u_rate).abs() + state_terms;
    Ok(LyapunovCheck {
        measured,
        predicted,
        scale,
    })
}
