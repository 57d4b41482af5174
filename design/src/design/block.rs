//! The block strict-feedback laws of docs/mimo.md: the recursion of `design.rs` with each
//! level a vector of m states, each division by g_i a solve with G_i, and each cross term
//! G_i^T dV/dZ_i, transposed.
//!
//! ```text
//! Z_1 = X_1 - Y_d,          E_1 = G_1^-1 (Y_d' - F_1 - K_1 Z_1)        (barrier: K_1 + Kbar)
//! Z_i = X_i - E_{i-1},      E_i = G_i^-1 (E_{i-1}' - F_i - C_{i-1} - K_i Z_i)
//! rho = U - E_n,            Uc_j = (p1_j p2_j u_j + E_n,j' - C_n,j - k_{n+1,j} rho_j) / (p1_j h_j(u_j))
//! C_i = G_i^T dV/dZ_i       (tracking: G_i^T Z_i; barrier's first: G_1^T (F_j z_1j^(2r-1))_j)
//! ```
//!
//! An output the spec leaves `unbounded` takes tracking's first step in the barrier law too:
//! its W_1j is z_1j^2 / 2 and its kbar_j 0, and no leaf of its bounds enters the law.
//!
//! A level in mass-matrix form (M X_L' = D + B X_{L+1}) solves with M where the law would
//! invert it: E_L = B^-1 (M r - D) and C_L = B^T M^-T Z_L, the same law as with
//! F_L = M^-1 D and G_L = M^-1 B, with one solve fewer.

use super::{
    BarrierSignals, DesignError, FirstStep, Growth, Signals, barrier_signals_of,
    divide_by_actuator, saturation_h, saturation_quotient, zeta_of,
};
use crate::calculus::{TimeDerivative, VectorField};
use crate::dag::{ActuatorConst, Graph, Id, Var};
use crate::linear::Matrix;
use crate::model::Model;
use crate::shape::Shape;

/// Both laws of a block plant, and the first bounded output's barrier signals (for the
/// design's table).
pub(crate) struct BlockLaws {
    pub tracking: Signals,
    pub constrained: Signals,
    pub first_output_barrier: BarrierSignals,
}

/// Designs both laws of a block plant: tracking with `tracking`'s derivatives, the barrier
/// law with `constrained`'s (the same strategy when `None`). The barrier law's first step is
/// the barrier's on every bounded output and tracking's on the ones the spec leaves
/// `unbounded` (W_1j = z_1j^2 / 2, kbar_j = 0).
pub(crate) fn block_laws<'a>(
    model: &mut Model,
    tracking: &'a mut dyn TimeDerivative,
    constrained: Option<&'a mut dyn TimeDerivative>,
    growth: &mut Growth,
) -> Result<BlockLaws, DesignError> {
    let tracking_signals = recursion(model, &mut *tracking, None, growth)?;
    let m = model.shape().inputs();
    let mut barriers: Vec<Option<BarrierSignals>> = (0..m)
        .map(|j| {
            model
                .is_bounded(j)
                .then(|| barrier_signals_of(&mut model.graph, j))
        })
        .collect();
    let strategy = match constrained {
        Some(strategy) => strategy,
        None => tracking,
    };
    let constrained = recursion(model, strategy, Some(&barriers), growth)?;
    for (j, barrier) in barriers.iter_mut().enumerate() {
        if let Some(barrier) = barrier {
            barrier.zeta = zeta_of(&mut model.graph, barrier, constrained.phi[j]);
        }
    }
    // `check::unbounded_are_outputs` keeps one output bounded.
    let first_output_barrier = barriers
        .into_iter()
        .flatten()
        .next()
        .ok_or_else(|| DesignError::Internal("the barrier law bounds no output".to_owned()))?;
    Ok(BlockLaws {
        tracking: tracking_signals,
        constrained,
        first_output_barrier,
    })
}

/// One law's recursion: the barrier's first step where `barriers` gives an output's
/// signals, tracking's otherwise (the tracking law, and the barrier law's unbounded outputs).
fn recursion(
    model: &mut Model,
    strategy: &mut dyn TimeDerivative,
    barriers: Option<&[Option<BarrierSignals>]>,
    growth: &mut Growth,
) -> Result<Signals, DesignError> {
    let law = if barriers.is_some() {
        "constrained"
    } else {
        "tracking"
    };
    let shape = model.shape();
    let (n, m) = (shape.order(), shape.inputs());
    let field = VectorField::along_plant_of(&mut model.graph, &model.rhs, shape.jet(), m);
    let mut steps = Steps::default();
    for level in 0..n {
        steps.level(model, shape, level, barriers, strategy, &field)?;
        growth.step(&model.graph, law, level + 1, n)?;
    }
    let signals = steps.command(model, shape)?;
    growth.step(&model.graph, law, n, n)?;
    Ok(signals)
}

/// The recursion's signals so far, flat in the shape's state order.
#[derive(Default)]
struct Steps {
    phi: Vec<Id>,
    eta: Vec<Id>,
    eta_dot: Vec<Id>,
    /// C_i of the last level done.
    cross: Vec<Id>,
    lyapunov: Vec<Id>,
    lyapunov_rate: Vec<Id>,
}

impl Steps {
    /// Level `level`'s Z, E, E' and C, and its parts of V and V'.
    fn level(
        &mut self,
        model: &mut Model,
        shape: Shape,
        level: usize,
        barriers: Option<&[Option<BarrierSignals>]>,
        strategy: &mut dyn TimeDerivative,
        field: &VectorField,
    ) -> Result<(), DesignError> {
        let m = shape.inputs();
        let r = model.barrier_order;
        let graph = &mut model.graph;
        let one = graph.constant(1.0);
        // The numerator r_c without F (a mass level's D enters through M), and dV/dZ_c.
        let mut numerator = Vec::with_capacity(m);
        let mut slope = Vec::with_capacity(m);
        for c in 0..m {
            let s = shape.state(level, c);
            let x = graph.var(Var::State(s));
            let (target, drive) = if level == 0 {
                (graph.var(Var::Ref(c, 0)), graph.var(Var::Ref(c, 1)))
            } else {
                (self.eta[s - m], self.eta_dot[s - m])
            };
            let z = graph.sub(x, target);
            let k = graph.var(Var::Gain(s));
            let first = match barriers.and_then(|barriers| barriers[c].as_ref()) {
                Some(barrier) if level == 0 => FirstStep::Barrier(barrier.clone()),
                _ => FirstStep::Tracking,
            };
            let terms = first.terms(graph, one, z, r, k)?;
            self.lyapunov.push(terms.lyapunov);
            self.lyapunov_rate.push(terms.lyapunov_rate);
            let damping = graph.mul(terms.gain, z);
            let mut parts = vec![drive, graph.neg(damping)];
            if level > 0 {
                parts.push(graph.neg(self.cross[c]));
            }
            numerator.push(graph.add_all(&parts));
            slope.push(terms.slope);
            self.phi.push(z);
        }
        let (eta, cross) = solve_level(model, shape, level, &numerator, slope);
        let graph = &mut model.graph;
        for (c, &eta_c) in eta.iter().enumerate() {
            let rate = strategy
                .total_derivative(graph, eta_c, field)
                .map_err(|missing| {
                    DesignError::Internal(format!(
                        "E_{} (channel {}) depends on {:?}, which has no rate",
                        level + 1,
                        c + 1,
                        missing.0
                    ))
                })?;
            self.eta.push(eta_c);
            self.eta_dot.push(rate);
        }
        self.cross = cross;
        Ok(())
    }

    /// The actuators' step, one per input, and V and V'.
    fn command(mut self, model: &mut Model, shape: Shape) -> Result<Signals, DesignError> {
        let (n, m) = (shape.order(), shape.inputs());
        let gamma = model.gamma;
        let graph = &mut model.graph;
        let (mut rho, mut h, mut u_c) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..m {
            let last = shape.state(n - 1, j);
            let u = graph.var(Var::Input(j));
            let rho_j = graph.sub(u, self.eta[last]);
            let quotient = saturation_quotient(graph, gamma, j);
            let h_j = match quotient {
                Some((bound_power, margin)) => graph.div(margin, bound_power),
                None => saturation_h(graph, gamma, j),
            };
            let p1 = graph.var(Var::Actuator(ActuatorConst::P1, j));
            let p2 = graph.var(Var::Actuator(ActuatorConst::P2, j));
            let k = graph.var(Var::Gain(shape.states() + j));
            let leak = graph.mul_all(&[p1, p2, u]);
            let damping = graph.mul(k, rho_j);
            let minus_cross = graph.neg(self.cross[j]);
            let minus_damping = graph.neg(damping);
            let numerator = graph.add_all(&[leak, self.eta_dot[last], minus_cross, minus_damping]);
            let command = divide_by_actuator(graph, numerator, p1, quotient, h_j);
            let rho_sq = graph.powi(rho_j, 2);
            self.lyapunov.push(graph.scale(0.5, rho_sq));
            let k_rho_sq = graph.mul(k, rho_sq);
            self.lyapunov_rate.push(graph.neg(k_rho_sq));
            rho.push(rho_j);
            h.push(h_j);
            u_c.push(command);
        }
        let v = graph.add_all(&self.lyapunov);
        let v_dot = graph.add_all(&self.lyapunov_rate);
        Ok(Signals {
            phi: self.phi,
            eta: self.eta,
            eta_dot: self.eta_dot,
            rho,
            h,
            u_c,
            v,
            v_dot,
            theta_hat_dot: Vec::new(),
        })
    }
}

/// Level `level`'s E and C from the numerators r (without F) and the slopes dV/dZ:
/// E = G^-1 (r - F) and C = G^T dV/dZ, or through M for a mass level,
/// E_L = B^-1 (M r - D) and C_L = B^T (M^-T dV/dZ_L).
fn solve_level(
    model: &mut Model,
    shape: Shape,
    level: usize,
    numerator: &[Id],
    slope: Vec<Id>,
) -> (Vec<Id>, Vec<Id>) {
    let m = shape.inputs();
    let g = model.g_matrix(level);
    let mass = model.mass.clone().filter(|mass| mass.level == level);
    let graph = &mut model.graph;
    match &mass {
        Some(mass) => {
            let pushed = mass.matrix.times(graph, numerator);
            let rhs: Vec<Id> = (0..m)
                .map(|c| graph.sub(pushed[c], mass.drift[c]))
                .collect();
            let eta = solve_one(graph, &mass.coefficients, rhs);
            let pulled = solve_one(graph, &mass.matrix.transpose(), slope);
            (eta, mass.coefficients.transpose().times(graph, &pulled))
        }
        None => {
            let rhs: Vec<Id> = (0..m)
                .map(|c| graph.sub(numerator[c], model.f[shape.state(level, c)]))
                .collect();
            (
                solve_one(graph, &g, rhs),
                g.transpose().times(graph, &slope),
            )
        }
    }
}

/// The solution of `a x = b`.
fn solve_one(graph: &mut Graph, a: &Matrix, b: Vec<Id>) -> Vec<Id> {
    a.solve(graph, &[b]).swap_remove(0)
}
