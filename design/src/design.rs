//! The backstepping recursion of the math note: virtual controls, their derivatives, and u_c.

use crate::dag::{ActuatorConst, Graph, Id, Var};
use crate::derive::{ForwardTangent, TimeDerivative, VectorField};
use crate::model::Model;

/// Every signal of one design, as DAG nodes. Vectors are indexed 0..n for phi_1..phi_n.
#[derive(Clone, Debug)]
pub struct Signals {
    pub phi: Vec<Id>,
    pub eta: Vec<Id>,
    pub eta_dot: Vec<Id>,
    pub rho: Id,
    /// The actuator's smooth saturation h(u).
    pub h: Id,
    pub uc: Id,
    /// The Lyapunov function (V for tracking).
    pub v: Id,
    /// The derivative of the Lyapunov function that the design predicts.
    pub v_dot: Id,
}

/// A plant with its designed laws.
#[derive(Clone, Debug)]
pub struct Design {
    pub model: Model,
    pub tracking: Signals,
}

impl Design {
    /// Length of the reference jet the laws take: y_d, y_d', …, y_d^(n+1).
    pub fn jet_len(&self) -> usize {
        self.model.order() + 2
    }

    /// Number of gains k_1..k_{n+1}.
    pub fn gain_count(&self) -> usize {
        self.model.order() + 1
    }

    /// Runs the design with the default derivative strategy.
    pub fn new(model: Model) -> Result<Design, DesignError> {
        Design::with_strategy(model, &mut ForwardTangent::default())
    }

    /// Runs the design with a chosen total-derivative strategy.
    pub fn with_strategy(
        mut model: Model,
        strategy: &mut dyn TimeDerivative,
    ) -> Result<Design, DesignError> {
        let tracking = tracking(&mut model, strategy)?;
        Ok(Design { model, tracking })
    }
}

/// The design could not be completed; this is a bug in the design, never in the spec.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignError(pub String);

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "internal design error: {}; please report this with the spec",
            self.0
        )
    }
}

/// h(u) = 1 - (u/u_max)^gamma if u > 0, else 1 - (u/u_min)^gamma.
pub fn saturation_h(graph: &mut Graph, gamma: f64) -> Id {
    let u = graph.var(Var::Input);
    let u_max = graph.var(Var::Actuator(ActuatorConst::UMax));
    let u_min = graph.var(Var::Actuator(ActuatorConst::UMin));
    let one = graph.constant(1.0);
    let mut branch = |bound: Id| {
        let ratio = graph.div(u, bound);
        let power = graph.powf(ratio, gamma);
        graph.sub(one, power)
    };
    let upper = branch(u_max);
    let lower = branch(u_min);
    graph.select(u, upper, lower)
}

/// The tracking design (Problem 1), exactly as in the math note.
fn tracking(model: &mut Model, strategy: &mut dyn TimeDerivative) -> Result<Signals, DesignError> {
    let n = model.order();
    let graph = &mut model.graph;
    let field = VectorField::along_plant(graph, &model.rhs, n + 2);
    let gain = |graph: &mut Graph, i: usize| graph.var(Var::Gain(i));

    let mut phi = Vec::with_capacity(n);
    let mut eta: Vec<Id> = Vec::with_capacity(n);
    let mut eta_dot: Vec<Id> = Vec::with_capacity(n);
    for i in 0..n {
        let x_i = graph.var(Var::State(i));
        // phi_1 = x_1 - y_d; phi_i = x_i - eta_{i-1}.
        let target = if i == 0 {
            graph.var(Var::Ref(0))
        } else {
            eta[i - 1]
        };
        let phi_i = graph.sub(x_i, target);
        let phi_i = graph.share(phi_i);
        // The driving term: y_d' for the first step, eta_{i-1}' after.
        let drive = if i == 0 {
            graph.var(Var::Ref(1))
        } else {
            eta_dot[i - 1]
        };
        let k_i = gain(graph, i);
        let damping = graph.mul(k_i, phi_i);
        let mut numerator = vec![drive, graph.neg(model.f[i]), graph.neg(damping)];
        if i > 0 {
            // The cross term c_{i-1} = g_{i-1} phi_{i-1} cancels the coupling of the step before.
            let cross = graph.mul(model.g[i - 1], phi[i - 1]);
            numerator.push(graph.neg(cross));
        }
        let numerator = graph.add_all(&numerator);
        let eta_i = graph.div(numerator, model.g[i]);
        let eta_i = graph.share(eta_i);
        let eta_dot_i = strategy
            .total_derivative(graph, eta_i, &field)
            .map_err(|missing| {
                DesignError(format!(
                    "eta_{} depends on {:?}, which has no rate",
                    i + 1,
                    missing.0
                ))
            })?;
        let eta_dot_i = graph.share(eta_dot_i);
        phi.push(phi_i);
        eta.push(eta_i);
        eta_dot.push(eta_dot_i);
    }

    let u = graph.var(Var::Input);
    let rho = graph.sub(u, eta[n - 1]);
    let rho = graph.share(rho);
    let h = saturation_h(graph, model.gamma);
    let p1 = graph.var(Var::Actuator(ActuatorConst::P1));
    let p2 = graph.var(Var::Actuator(ActuatorConst::P2));
    let k_last = gain(graph, n);
    // u_c = (p1 p2 u + eta_n' - c_n - k_{n+1} rho) / (p1 h(u)), c_n = g_n phi_n.
    let leak = graph.mul_all(&[p1, p2, u]);
    let cross = graph.mul(model.g[n - 1], phi[n - 1]);
    let damping = graph.mul(k_last, rho);
    let minus_cross = graph.neg(cross);
    let minus_damping = graph.neg(damping);
    let numerator = graph.add_all(&[leak, eta_dot[n - 1], minus_cross, minus_damping]);
    let denominator = graph.mul(p1, h);
    let uc = graph.div(numerator, denominator);

    // V = 1/2 sum phi_i^2 + 1/2 rho^2; V' = -sum k_i phi_i^2 - k_{n+1} rho^2.
    let mut squares = Vec::with_capacity(n + 1);
    let mut decay = Vec::with_capacity(n + 1);
    for (i, &p) in phi.iter().chain(std::iter::once(&rho)).enumerate() {
        let sq = graph.powi(p, 2);
        squares.push(sq);
        let k = gain(graph, i);
        let weighted = graph.mul(k, sq);
        decay.push(graph.neg(weighted));
    }
    let sum = graph.add_all(&squares);
    let v = graph.scale(0.5, sum);
    let v_dot = graph.add_all(&decay);
    Ok(Signals {
        phi,
        eta,
        eta_dot,
        rho,
        h,
        uc,
        v,
        v_dot,
    })
}
