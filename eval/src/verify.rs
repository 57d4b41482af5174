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
    let wanted = [
        Signal::Uc(0),
        Signal::H(0),
        Signal::LyapunovRate,
        Signal::Rho(0),
    ];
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
            Var::Input(_) => u_rate,
            Var::Ref(0, k) => jet_rate(&point.y_d, k),
            Var::Lower(0, k) => jet_rate(&point.lo, k),
            Var::Upper(0, k) => jet_rate(&point.hi, k),
            // Another output's jet: a point has one output, and its leaves refuse the rest.
            Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => f64::NAN,
            Var::Param(_)
            | Var::Gain(_)
            | Var::Actuator(..)
            | Var::Delta(_)
            | Var::Estimate(_)
            | Var::Adaptation(_) => 0.0,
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

/// V' of an adaptive law along the closed loop whose plant has the true unknowns `theta`
/// (in the order of the spec's `unknown`), with theta_hat' the law's update law, and what
/// the design predicts (adaptive.md's identity). V = V_z + 1/2 theta_tilde^T Gamma^-1
/// theta_tilde: V_z, the law's own `v`, is differentiated by dual numbers, the estimate's
/// part in closed form (-theta_tilde^T Gamma^-1 theta_hat'), so every Gamma_k must be > 0.
pub fn adaptive_lyapunov_check(
    design: &Design,
    law: LawKind,
    point: &Point,
    theta: &[f64],
) -> Result<LyapunovCheck, PointError> {
    let model = design.model();
    let graph = model.graph();
    let unbound = |Unbound(var): Unbound| PointError::Unbound(var);
    let p = design.unknown_count();
    let node = |signal: Signal| match design.adaptive_signal(law, signal) {
        Some(id) => id,
        None => unreachable!("the adaptive {law:?} law has no {signal:?}"),
    };
    // The true plant: the unknowns at theta, every other leaf at the point.
    let truth = |var: Var| match var {
        Var::Param(i) => match model.unknown().iter().position(|&index| index == i) {
            Some(k) => theta.get(k).copied(),
            None => point.leaf(design, var),
        },
        other => point.leaf(design, other),
    };
    let plant_rates = evaluate(graph, model.rhs(), truth).map_err(unbound)?;
    let mut outputs = vec![
        node(Signal::Uc(0)),
        node(Signal::H(0)),
        node(Signal::LyapunovRate),
        node(Signal::Rho(0)),
    ];
    outputs.extend((0..p).map(|k| node(Signal::ThetaHatDot(k))));
    let values = evaluate(graph, &outputs, |v| point.leaf(design, v)).map_err(unbound)?;
    let [u_c, h, predicted, rho] = [0, 1, 2, 3].map(|k| values[k]);
    let theta_hat_dot = &values[4..];
    let u_rate = point.p1 * h * u_c - point.p1 * point.p2 * point.u;
    let jet_rate = |jet: &[f64], k: usize| jet.get(k + 1).copied().unwrap_or(0.0);
    let rate = |var: Var| -> f64 {
        match var {
            Var::State(j) => plant_rates[j],
            Var::Input(_) => u_rate,
            Var::Ref(0, k) => jet_rate(&point.y_d, k),
            Var::Lower(0, k) => jet_rate(&point.lo, k),
            Var::Upper(0, k) => jet_rate(&point.hi, k),
            // Another output's jet: a point has one output, and its leaves refuse the rest.
            Var::Ref(..) | Var::Lower(..) | Var::Upper(..) => f64::NAN,
            Var::Estimate(k) => theta_hat_dot[k],
            Var::Param(_)
            | Var::Gain(_)
            | Var::Actuator(..)
            | Var::Delta(_)
            | Var::Adaptation(_) => 0.0,
        }
    };
    let measured_z = evaluate(graph, &[node(Signal::Lyapunov)], |v| {
        point.leaf(design, v).map(|value| Dual::new(value, rate(v)))
    })
    .map_err(unbound)?[0]
        .eps;
    let mut estimate_part = 0.0;
    for k in 0..p {
        let theta_hat = point
            .leaf(design, Var::Estimate(k))
            .ok_or(PointError::Unbound(Var::Estimate(k)))?;
        let gamma = point
            .leaf(design, Var::Adaptation(k))
            .ok_or(PointError::Unbound(Var::Adaptation(k)))?;
        estimate_part -= (theta[k] - theta_hat) * theta_hat_dot[k] / gamma;
    }
    let state_terms: f64 = plant_rates.iter().map(|r| r.abs()).sum();
    let scale = predicted.abs()
        + (rho * u_rate).abs()
        + state_terms
        + estimate_part.abs()
        + theta_hat_dot.iter().map(|r| r.abs()).sum::<f64>();
    Ok(LyapunovCheck {
        measured: measured_z + estimate_part,
        predicted,
        scale,
    })
}
