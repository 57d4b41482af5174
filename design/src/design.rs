//! The backstepping recursion of the math note, in its two modes: tracking and barrier-constrained.

use crate::calculus::{ForwardTangent, TimeDerivative, VectorField};
use crate::dag::{ActuatorConst, Graph, Id, Var};
use crate::limits::MAX_FOLDED_EXPONENT;
use crate::model::Model;
use crate::signal::{LawKind, Signal};

mod block;

/// Every signal of one design, as DAG nodes. Vectors are indexed 0..n for phi_1..phi_n.
#[derive(Clone, Debug)]
pub struct Signals {
    pub phi: Vec<Id>,
    pub eta: Vec<Id>,
    pub eta_dot: Vec<Id>,
    /// One per input (flat in the shape's state order for phi, eta and eta_dot above).
    pub rho: Vec<Id>,
    /// The actuator's smooth saturation h(u), per input.
    pub h: Vec<Id>,
    pub u_c: Vec<Id>,
    /// The Lyapunov function: V for tracking, W for the barrier design.
    pub v: Id,
    /// The derivative of the Lyapunov function that the design predicts.
    pub v_dot: Id,
    /// The update law theta_hat' = Gamma tau_{n+1}, one entry per unknown (the adaptive
    /// laws only; empty for the others).
    pub theta_hat_dot: Vec<Id>,
}

/// The barrier design's own signals, beside the common ones.
#[derive(Clone, Debug)]
pub struct BarrierSignals {
    /// alpha = y_d - y_lo and beta = y_hi - y_d.
    pub alpha: Id,
    pub beta: Id,
    /// zeta = phi_1 / beta if phi_1 > 0, else phi_1 / alpha; |zeta| < 1 inside the bounds.
    pub zeta: Id,
    /// alpha'/alpha and beta'/beta, the bounds' relative rates.
    pub alpha_ratio: Id,
    pub beta_ratio: Id,
    /// kbar = sqrt((alpha'/alpha)^2 + (beta'/beta)^2 + delta).
    pub kbar: Id,
    /// y_hi - y and y - y_lo.
    pub margin_upper: Id,
    pub margin_lower: Id,
}

/// A plant with its designed laws.
#[derive(Clone, Debug)]
pub struct Design {
    pub(crate) model: Model,
    pub(crate) tracking: Signals,
    pub(crate) constrained: Signals,
    pub(crate) barrier: BarrierSignals,
    /// The adaptive laws (tuning functions, adaptive.md), tracking then constrained, when
    /// the spec lists unknowns. Their barrier signals are `barrier`'s but for zeta, which
    /// reads the adaptive law's phi_1 (the same node: phi_1 = x_1 - y_d in every law).
    pub(crate) adaptive: Option<[Signals; 2]>,
}

/// The paper's condition on the barrier exponent r of an order-n plant, 2r >= n: the one
/// statement of it, for a design and for a scenario's tapes alike.
pub fn barrier_order_meets_paper_condition(r: u32, n: usize) -> bool {
    2 * u64::from(r) >= n as u64
}

impl Design {
    /// The checked plant model the design was made from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// A signal's node, or `None` for a signal the law does not have (zeta of the tracking
    /// law): the one mapping from the signal table to the design.
    pub fn signal(&self, law: LawKind, signal: Signal) -> Option<Id> {
        let s = match law {
            LawKind::Tracking => &self.tracking,
            LawKind::Constrained => &self.constrained,
        };
        self.signal_of(s, law, signal)
    }

    /// A signal of an adaptive law, or `None` for a signal the law does not have, or where
    /// the spec lists no unknowns.
    pub fn adaptive_signal(&self, law: LawKind, signal: Signal) -> Option<Id> {
        let laws = self.adaptive.as_ref()?;
        let s = match law {
            LawKind::Tracking => &laws[0],
            LawKind::Constrained => &laws[1],
        };
        self.signal_of(s, law, signal)
    }

    /// Whether the design has adaptive laws (the spec lists unknowns).
    pub fn is_adaptive(&self) -> bool {
        self.adaptive.is_some()
    }

    /// The number of unknowns, the length of theta_hat and of Gamma's diagonal.
    pub fn unknown_count(&self) -> usize {
        self.model.unknown.len()
    }

    fn signal_of(&self, s: &Signals, law: LawKind, signal: Signal) -> Option<Id> {
        let b = &self.barrier;
        let barrier = |id: Id| (law == LawKind::Constrained).then_some(id);
        match signal {
            Signal::Phi(i) => s.phi.get(i).copied(),
            Signal::Eta(i) => s.eta.get(i).copied(),
            Signal::EtaDot(i) => s.eta_dot.get(i).copied(),
            Signal::Rho(j) => s.rho.get(j).copied(),
            Signal::H(j) => s.h.get(j).copied(),
            Signal::Uc(j) => s.u_c.get(j).copied(),
            Signal::Lyapunov => Some(s.v),
            Signal::LyapunovRate => Some(s.v_dot),
            Signal::Zeta => barrier(b.zeta),
            Signal::Alpha => barrier(b.alpha),
            Signal::Beta => barrier(b.beta),
            Signal::Kbar => barrier(b.kbar),
            Signal::MarginUpper => barrier(b.margin_upper),
            Signal::MarginLower => barrier(b.margin_lower),
            Signal::ThetaHatDot(k) => s.theta_hat_dot.get(k).copied(),
        }
    }

    /// Every signal of an adaptive law with its node, in the table's order; empty where
    /// the spec lists no unknowns.
    pub fn adaptive_signals(&self, law: LawKind) -> Vec<(Signal, Id)> {
        let n = self.model.order();
        let p = self.unknown_count();
        Signal::of_adaptive(law, n, p)
            .into_iter()
            .filter_map(|signal| self.adaptive_signal(law, signal).map(|id| (signal, id)))
            .collect()
    }

    /// Every signal of a law with its node, in the table's order.
    pub fn signals(&self, law: LawKind) -> Vec<(Signal, Id)> {
        Signal::of_shape(law, self.model.shape())
            .into_iter()
            .filter_map(|signal| self.signal(law, signal).map(|id| (signal, id)))
            .collect()
    }

    /// Length of the jets the laws take: y_d, y_d', …, y_d^(n+1) (and likewise the bounds).
    pub fn jet_len(&self) -> usize {
        self.model.shape().jet()
    }

    /// Number of gains k_1..k_{n+1}.
    pub fn gain_count(&self) -> usize {
        self.model.shape().gains()
    }

    /// The plant's sizes ([`Model::shape`]).
    pub fn shape(&self) -> crate::Shape {
        self.model.shape()
    }

    /// Whether the paper's condition 2r >= n on the barrier exponent holds. The design and
    /// its W' identity are exact either way; the paper's proof assumes it.
    pub fn barrier_order_meets_paper_condition(&self) -> bool {
        barrier_order_meets_paper_condition(self.model.barrier_order, self.model.order())
    }

    /// Runs the design with one total-derivative strategy for both laws.
    pub fn with_strategy(
        model: Model,
        strategy: &mut dyn TimeDerivative,
    ) -> Result<Design, DesignError> {
        Design::build(model, strategy, None)
    }

    /// Runs the design with a strategy for each law.
    pub fn with_strategies(
        model: Model,
        tracking: &mut dyn TimeDerivative,
        constrained: &mut dyn TimeDerivative,
    ) -> Result<Design, DesignError> {
        Design::build(model, tracking, Some(constrained))
    }

    /// The design: the tracking law with `tracking`'s derivatives, the constrained law with
    /// `constrained`'s (the same strategy when `None`).
    fn build<'a>(
        mut model: Model,
        tracking: &'a mut dyn TimeDerivative,
        constrained: Option<&'a mut dyn TimeDerivative>,
    ) -> Result<Design, DesignError> {
        let mut growth = Growth::new(&model);
        if !model.is_single_input() {
            let laws = block::block_laws(&mut model, tracking, constrained, &mut growth)?;
            let design = Design {
                model,
                tracking: laws.tracking,
                constrained: laws.constrained,
                barrier: laws.first_output_barrier,
                adaptive: None,
            };
            design.check_leaves()?;
            return Ok(design);
        }
        let mut own_strategy = constrained;
        let known = PlantView::known(&model);
        let tracking_signals = recursion(
            &mut model,
            &known,
            &mut *tracking,
            &FirstStep::Tracking,
            &mut growth,
        )?;
        let mut barrier = barrier_signals(&mut model);
        let barrier_step = FirstStep::Barrier(barrier.clone());
        let constrained = recursion(
            &mut model,
            &known,
            constrained_strategy(&mut *tracking, &mut own_strategy),
            &barrier_step,
            &mut growth,
        )?;
        let adaptive = match PlantView::estimated(&model) {
            Some(view) => {
                let adaptive_tracking = recursion(
                    &mut model,
                    &view,
                    &mut *tracking,
                    &FirstStep::Tracking,
                    &mut growth,
                )?;
                let adaptive_constrained = recursion(
                    &mut model,
                    &view,
                    constrained_strategy(&mut *tracking, &mut own_strategy),
                    &barrier_step,
                    &mut growth,
                )?;
                Some([adaptive_tracking, adaptive_constrained])
            }
            None => None,
        };
        let tracking = tracking_signals;
        barrier.zeta = zeta_of(&mut model.graph, &barrier, constrained.phi[0]);
        let design = Design {
            model,
            tracking,
            constrained,
            barrier,
            adaptive,
        };
        design.check_leaves()?;
        Ok(design)
    }
}

impl Design {
    /// Each emitted function loads a fixed set of leaves: the plant's functions the states,
    /// the input and the parameters; the tracking law also the jet y_d^(0..n+1), the gains
    /// k_1..k_{n+1} and the actuator constants; the constrained law also the bounds' jets and
    /// delta; an adaptive law and the estimated plant also theta_hat, and the adaptive laws
    /// Gamma. This checks that every signal of every law (the adaptive ones included) stays
    /// within its function's set, so the emitter never meets a leaf it cannot load.
    fn check_leaves(&self) -> Result<(), DesignError> {
        let shape = self.model.shape();
        let (states, m) = (shape.states(), shape.inputs());
        let (jet, gains, p) = (self.jet_len(), self.gain_count(), self.unknown_count());
        // The leaves of the shape's inputs and outputs: for a single-input plant, of input,
        // output and actuator 0 only, since its backends load one input's (they ignore the
        // index), so a leaf of another would be a design the C and the Rust could not print.
        let plant = |v: Var| {
            matches!(v, Var::State(i) if i < states)
                || matches!(v, Var::Input(j) if j < m)
                || matches!(v, Var::Param(_))
        };
        let law = |v: Var| {
            plant(v)
                || matches!(v, Var::Ref(j, k) if j < m && k < jet)
                || matches!(v, Var::Gain(i) if i < gains)
                || matches!(v, Var::Actuator(_, j) if j < m)
        };
        let barrier = |v: Var| {
            law(v)
                || matches!(v, Var::Lower(j, k) | Var::Upper(j, k) if j < m && k < jet)
                || matches!(v, Var::Delta(j) if j < m)
        };
        let estimate = |v: Var| matches!(v, Var::Estimate(k) if k < p);
        let adaptation = |v: Var| matches!(v, Var::Adaptation(k) if k < p);
        let estimated_plant = |v: Var| plant(v) || estimate(v);
        let adaptive_law = |v: Var| law(v) || estimate(v) || adaptation(v);
        let adaptive_barrier = |v: Var| barrier(v) || estimate(v) || adaptation(v);
        let graph = &self.model.graph;
        let mut checks: Vec<(&str, Id, LeafRule<'_>)> = Vec::new();
        let mass = self.model.mass.iter().flat_map(|mass| {
            (mass.matrix.entries().iter())
                .chain(&mass.drift)
                .chain(mass.coefficients.entries())
        });
        for &id in (self.model.f.iter())
            .chain(&self.model.g)
            .chain(&self.model.rhs)
            .chain(mass)
        {
            checks.push(("the plant", id, &plant));
        }
        for (_, id) in self.signals(LawKind::Tracking) {
            checks.push(("the tracking law", id, &law));
        }
        for (_, id) in self.signals(LawKind::Constrained) {
            checks.push(("the constrained law", id, &barrier));
        }
        if let Some(estimated) = &self.model.estimated {
            let rows = estimated.regressor.iter().flatten();
            for &id in estimated.f.iter().chain(&estimated.rhs).chain(rows) {
                checks.push(("the estimated plant", id, &estimated_plant));
            }
        }
        for (_, id) in self.adaptive_signals(LawKind::Tracking) {
            checks.push(("the adaptive tracking law", id, &adaptive_law));
        }
        for (_, id) in self.adaptive_signals(LawKind::Constrained) {
            checks.push(("the adaptive constrained law", id, &adaptive_barrier));
        }
        for (what, id, allowed) in checks {
            if let Some(var) = graph.vars_of(id).into_iter().find(|&v| !allowed(v)) {
                return Err(DesignError::Internal(format!(
                    "{what} depends on {var:?}, which its generated function does not take"
                )));
            }
            // Lowering refused non-finite constants in the spec itself, so one here came from
            // folding finite constants of the spec together.
            let float = self.model.float;
            if let Some(value) = graph.constant_beyond(id, float.max_value()) {
                return Err(DesignError::ConstantOverflow {
                    what,
                    value,
                    float: float.name(),
                });
            }
        }
        Ok(())
    }
}

/// The constrained law's strategy: its own, or the tracking law's when both share one.
fn constrained_strategy<'s>(
    tracking: &'s mut dyn TimeDerivative,
    constrained: &'s mut Option<&mut dyn TimeDerivative>,
) -> &'s mut dyn TimeDerivative {
    match constrained {
        Some(strategy) => &mut **strategy,
        None => tracking,
    }
}

/// Which leaves a generated function takes.
type LeafRule<'a> = &'a dyn Fn(Var) -> bool;

/// Why a design could not be completed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The design outgrew the graph's node limit (`limits::MAX_GRAPH_NODES`).
    #[error(
        "the design of `{plant}` needs more than {limit} expression nodes, the limit; it reached them at step {step} of the {law} law's {order}, and at its growth so far its laws would need about {estimate:.1e}; reduce the order or simplify the dynamics"
    )]
    TooLarge {
        plant: String,
        law: &'static str,
        step: usize,
        order: usize,
        limit: usize,
        estimate: f64,
    },
    /// Differentiation multiplied a constant of the spec past the range of the float type:
    /// the spec's constants are too close to it (2^1023 times the 2 of a square's
    /// derivative, say, or 1e38 in an f32 plant).
    #[error(
        "{what} needs a constant beyond the range of {float} ({value:e}): differentiating the dynamics multiplies their constants; rescale the spec so its constants stay well inside the range of {float}"
    )]
    ConstantOverflow {
        what: &'static str,
        value: f64,
        float: &'static str,
    },
    /// A bug in the design, never in the spec.
    #[error("internal design error: {0}; please report this with the spec")]
    Internal(String),
}

/// The graph's size after each completed step of the recursion, to report how far a design
/// got and to extrapolate how big it would have grown when it outgrows the node limit.
pub(crate) struct Growth {
    plant: String,
    /// Steps in every law: n and the command each.
    total_steps: usize,
    sizes: Vec<usize>,
}

impl Growth {
    fn new(model: &Model) -> Growth {
        Growth {
            plant: model.name.to_string(),
            // Two laws, and two adaptive ones where the spec lists unknowns, each recording
            // its n steps and its command.
            total_steps: if model.is_adaptive() { 4 } else { 2 } * (model.order() + 1),
            sizes: vec![model.graph.len()],
        }
    }

    /// Records a completed step, or reports the overflow if the graph is over its limit.
    pub(crate) fn step(
        &mut self,
        graph: &Graph,
        law: &'static str,
        step: usize,
        order: usize,
    ) -> Result<(), DesignError> {
        if !graph.over_limit() {
            self.sizes.push(graph.len());
            return Ok(());
        }
        // The growth factor of the last completed step, applied to every step still to come
        // (this one included): the recursion's size grows geometrically with the order.
        let last = *self.sizes.last().unwrap_or(&1) as f64;
        let before = if self.sizes.len() >= 2 {
            self.sizes[self.sizes.len() - 2] as f64
        } else {
            last
        };
        let factor = (last / before.max(1.0))
            .max(graph.node_limit() as f64 / last.max(1.0))
            .max(1.0);
        let remaining = (self.total_steps + 1).saturating_sub(self.sizes.len());
        let estimate = last * factor.powi(remaining as i32);
        Err(DesignError::TooLarge {
            plant: self.plant.clone(),
            law,
            step,
            order,
            limit: graph.node_limit(),
            estimate,
        })
    }
}

/// Input `input`'s h(u) = 1 - (u/u_max)^gamma if u > 0, else 1 - (u/u_min)^gamma.
pub fn saturation_h(graph: &mut Graph, gamma: f64, input: usize) -> Id {
    let u = graph.var(Var::Input(input));
    let u_max = graph.var(Var::Actuator(ActuatorConst::UMax, input));
    let u_min = graph.var(Var::Actuator(ActuatorConst::UMin, input));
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

/// h(u)'s numerator and denominator for an integer gamma, where
/// h(u) = 1 - (u/b)^gamma = (b^gamma - u^gamma) / b^gamma with b = u_max if u > 0, else u_min:
/// `(b^gamma, b^gamma - u^gamma)`. u_c divides by p1 h(u), and through this form it divides
/// once, b^gamma by p1 (b^gamma - u^gamma), where the quotient form divides twice (u/b, then
/// by h), and that division reads no more than u and the actuator's constants. For
/// a non-integer gamma, (u/b)^gamma is not u^gamma / b^gamma (u^gamma is undefined for u < 0),
/// so there is no such form: `None`.
pub fn saturation_quotient(graph: &mut Graph, gamma: f64, input: usize) -> Option<(Id, Id)> {
    if gamma.fract() != 0.0 || gamma.abs() > f64::from(MAX_FOLDED_EXPONENT) {
        return None;
    }
    // Integral and within the limit, so the cast is exact.
    let k = gamma as i32;
    let u = graph.var(Var::Input(input));
    let u_max = graph.var(Var::Actuator(ActuatorConst::UMax, input));
    let u_min = graph.var(Var::Actuator(ActuatorConst::UMin, input));
    let upper = graph.powi(u_max, k);
    let lower = graph.powi(u_min, k);
    let bound_power = graph.select(u, upper, lower);
    let u_power = graph.powi(u, k);
    let margin = graph.sub(bound_power, u_power);
    Some((bound_power, margin))
}

/// alpha, beta, kbar and the margins, which do not depend on the recursion.
fn barrier_signals(model: &mut Model) -> BarrierSignals {
    barrier_signals_of(&mut model.graph, 0)
}

/// Output `output`'s alpha, beta, kbar and margins (its state is channel `output` of the
/// first level, flat index `output`); zeta left for the recursion to fill in.
pub(crate) fn barrier_signals_of(graph: &mut Graph, output: usize) -> BarrierSignals {
    let j = output;
    let [y_d, yd1, lo, lo1, hi, hi1] = [
        Var::Ref(j, 0),
        Var::Ref(j, 1),
        Var::Lower(j, 0),
        Var::Lower(j, 1),
        Var::Upper(j, 0),
        Var::Upper(j, 1),
    ]
    .map(|v| graph.var(v));
    let alpha = graph.sub(y_d, lo);
    let beta = graph.sub(hi, y_d);
    // alpha' and beta' come straight from the jets.
    let alpha_rate = graph.sub(yd1, lo1);
    let beta_rate = graph.sub(hi1, yd1);
    let alpha_ratio = graph.div(alpha_rate, alpha);
    let beta_ratio = graph.div(beta_rate, beta);
    let a2 = graph.powi(alpha_ratio, 2);
    let b2 = graph.powi(beta_ratio, 2);
    let delta = graph.var(Var::Delta(j));
    let radicand = graph.add_all(&[a2, b2, delta]);
    let kbar = graph.call(crate::dag::Func::Sqrt, radicand);
    let x1 = graph.var(Var::State(j));
    let margin_upper = graph.sub(hi, x1);
    let margin_lower = graph.sub(x1, lo);
    // zeta needs phi_1, which the constrained recursion builds; `Design::build` fills it
    // in after that recursion.
    let zeta = graph.constant(0.0);
    BarrierSignals {
        alpha,
        beta,
        zeta,
        alpha_ratio,
        beta_ratio,
        kbar,
        margin_upper,
        margin_lower,
    }
}

/// What distinguishes the two modes: the first step of the recursion and its part of V.
pub(crate) enum FirstStep {
    /// eta_1 with gain k_1, c_1 = g_1 phi_1, V_1 = phi_1^2 / 2.
    Tracking,
    /// eta_1 with gain k_1 + kbar, c_1 = F g_1 phi_1^(2r-1), W_1 the barrier.
    Barrier(BarrierSignals),
}

/// The first step's pieces, once phi_1 is known.
pub(crate) struct FirstTerms {
    /// The total gain on phi_1 in eta_1.
    pub(crate) gain: Id,
    /// The cross term c_1 = g_1 dV_1/dphi_1.
    pub(crate) cross: Id,
    /// dV_1/dphi_1, which starts the adaptive laws' tuning functions (tau_1 = w_1 dV_1/dz_1).
    pub(crate) slope: Id,
    /// V_1, and the part of V' the design predicts for it.
    pub(crate) lyapunov: Id,
    pub(crate) lyapunov_rate: Id,
}

impl FirstStep {
    /// The first step's terms for one output: `k_1` its gain, `model_g1` what multiplies
    /// the next state in its cross term (1 for a block plant, whose cross term is G_1^T
    /// times the slopes).
    pub(crate) fn terms(
        &self,
        graph: &mut Graph,
        model_g1: Id,
        phi_1: Id,
        barrier_order: u32,
        k_1: Id,
    ) -> Result<FirstTerms, DesignError> {
        match self {
            FirstStep::Tracking => {
                let sq = graph.powi(phi_1, 2);
                let k_sq = graph.mul(k_1, sq);
                Ok(FirstTerms {
                    gain: k_1,
                    cross: graph.mul(model_g1, phi_1),
                    slope: phi_1,
                    lyapunov: graph.scale(0.5, sq),
                    lyapunov_rate: graph.neg(k_sq),
                })
            }
            FirstStep::Barrier(b) => {
                // r <= MAX_BARRIER_ORDER (valid.rs), so 2r is small; checked all the same.
                let two_r = i32::try_from(barrier_order)
                    .ok()
                    .and_then(|r| r.checked_mul(2))
                    .ok_or_else(|| {
                        DesignError::Internal(format!("r = {barrier_order} is out of range"))
                    })?;
                // The branch on the sign of phi_1: beta above the reference, alpha below.
                let phi_pow = graph.powi(phi_1, two_r);
                let beta_pow = graph.powi(b.beta, two_r);
                let alpha_pow = graph.powi(b.alpha, two_r);
                let above = graph.sub(beta_pow, phi_pow);
                let below = graph.sub(alpha_pow, phi_pow);
                let above = graph.powi(above, -1);
                let below = graph.powi(below, -1);
                let f = graph.select(phi_1, above, below);
                let phi_odd = graph.powi(phi_1, two_r - 1);
                let cross = graph.mul_all(&[f, model_g1, phi_odd]);
                let slope = graph.mul(f, phi_odd);
                // W_1 = 1/(2r) ln(1 / (1 - zeta^(2r))) = -1/(2r) ln(1 - zeta^(2r)).
                let zeta = zeta_of(graph, b, phi_1);
                let zeta_pow = graph.powi(zeta, two_r);
                let one = graph.constant(1.0);
                let inside = graph.sub(one, zeta_pow);
                let log = graph.call(crate::dag::Func::Ln, inside);
                let lyapunov = graph.scale(-1.0 / f64::from(two_r), log);
                // sigma = beta'/beta if phi_1 > 0, else alpha'/alpha.
                let sigma = graph.select(phi_1, b.beta_ratio, b.alpha_ratio);
                let gain = graph.add(k_1, b.kbar);
                let total = graph.add(gain, sigma);
                let decay = graph.mul_all(&[f, phi_pow, total]);
                Ok(FirstTerms {
                    gain,
                    cross,
                    slope,
                    lyapunov,
                    lyapunov_rate: graph.neg(decay),
                })
            }
        }
    }
}

pub(crate) fn zeta_of(graph: &mut Graph, b: &BarrierSignals, phi_1: Id) -> Id {
    let above = graph.div(phi_1, b.beta);
    let below = graph.div(phi_1, b.alpha);
    graph.select(phi_1, above, below)
}

/// The plant as one recursion sees it: the drifts it cancels and the vector field it
/// differentiates along, and, for the adaptive laws, the tuning functions' regressors.
struct PlantView {
    f: Vec<Id>,
    rhs: Vec<Id>,
    /// psi_i per state and unknown; `None` for the laws that know the plant.
    regressor: Option<Vec<Vec<Id>>>,
}

impl PlantView {
    /// The plant with its parameters known: today's laws.
    fn known(model: &Model) -> PlantView {
        PlantView {
            f: model.f.clone(),
            rhs: model.rhs.clone(),
            regressor: None,
        }
    }

    /// The plant with theta_hat for theta, where the spec lists unknowns.
    fn estimated(model: &Model) -> Option<PlantView> {
        let estimated = model.estimated.as_ref()?;
        Some(PlantView {
            f: estimated.f.clone(),
            rhs: estimated.rhs.clone(),
            regressor: Some(estimated.regressor.clone()),
        })
    }
}

/// The recursion, exactly as in the math note, with the first step chosen by the mode:
///
/// ```text
/// phi_1 = x_1 - y_d,          eta_1 = (y_d' - f_1 - gain_1 phi_1) / g_1
/// phi_i = x_i - eta_{i-1},    eta_i = (eta_{i-1}' - f_i - c_{i-1} - k_i phi_i) / g_i
/// rho = u - eta_n,            u_c = (p1 p2 u + eta_n' - c_n - k_{n+1} rho) / (p1 h(u))
/// ```
///
/// For an integer gamma, u_c is built as N (b^gamma / (p1 (b^gamma - u^gamma))), the same
/// function with one division ([`saturation_quotient`]), off N's path.
///
/// With a regressor (the adaptive laws), f is f(theta_hat), eta' is D eta (theta_hat held)
/// and each numerator gains adaptive.md's tuning terms ([`Tuning::terms`]); the update law
/// theta_hat' = Gamma tau_{n+1} is the last output.
fn recursion(
    model: &mut Model,
    plant: &PlantView,
    strategy: &mut dyn TimeDerivative,
    first: &FirstStep,
    growth: &mut Growth,
) -> Result<Signals, DesignError> {
    let law = match (first, plant.regressor.is_some()) {
        (FirstStep::Tracking, false) => "tracking",
        (FirstStep::Barrier(_), false) => "constrained",
        (FirstStep::Tracking, true) => "adaptive tracking",
        (FirstStep::Barrier(_), true) => "adaptive constrained",
    };
    let n = model.order();
    let jet = model.shape().jet();
    let field = VectorField::along_plant(&mut model.graph, &plant.rhs, jet);
    let mut steps = Steps::with_capacity(n);
    let mut tuning = plant
        .regressor
        .as_ref()
        .map(|psi| Tuning::new(&mut model.graph, psi, jet));
    for i in 0..n {
        steps.virtual_control(model, plant, i, first, strategy, &field, tuning.as_mut())?;
        growth.step(&model.graph, law, i + 1, n)?;
    }
    let command = steps.command(model, tuning.as_mut())?;
    // V (or W) = V_1 + 1/2 sum_{i>=2} phi_i^2 + 1/2 rho^2, and the V' the design predicts.
    let graph = &mut model.graph;
    let k_last = graph.var(Var::Gain(n));
    let rho_sq = graph.powi(command.rho, 2);
    steps.lyapunov.push(graph.scale(0.5, rho_sq));
    let k_rho_sq = graph.mul(k_last, rho_sq);
    steps.lyapunov_rate.push(graph.neg(k_rho_sq));
    let v = graph.add_all(&steps.lyapunov);
    let v_dot = graph.add_all(&steps.lyapunov_rate);
    let theta_hat_dot = match &tuning {
        Some(tuning) => tuning.update_law(graph),
        None => Vec::new(),
    };
    // The last step's u_c and V can tip the graph over its limit too.
    growth.step(graph, law, n, n)?;
    Ok(Signals {
        phi: steps.phi,
        eta: steps.eta,
        eta_dot: steps.eta_dot,
        rho: vec![command.rho],
        h: vec![command.h],
        u_c: vec![command.u_c],
        v,
        v_dot,
        theta_hat_dot,
    })
}

/// The tuning functions of adaptive.md, step by step (0-based steps; step n is the
/// actuator's, with psi_{n+1} = 0):
///
/// ```text
/// w_i   = psi_i - sum_{j<i} (d eta_{i-1}/d x_j) psi_j        (w_1 = psi_1)
/// tau_i = tau_{i-1} + w_i z_i                                (tau_1 = w_1 dV_1/dz_1)
/// eta_i's numerator += (d eta_{i-1}/d theta_hat) Gamma tau_i
///                      + sum_{j=2}^{i-1} z_j (d eta_{j-1}/d theta_hat) Gamma w_i
/// theta_hat' = Gamma tau_{n+1}
/// ```
///
/// The sums over j are directional derivatives, each taken by forward tangents along one
/// direction per unknown (x' = psi_k for w, theta_hat_k' = 1 for d/d theta_hat_k) whose memo
/// lives through the recursion: eta_i holds eta_{i-1}, so each step differentiates only
/// what it adds. (Symbolic partials per state cost the sixth-order design ten times more.)
struct Tuning {
    /// psi_i per state and unknown.
    psi: Vec<Vec<Id>>,
    /// Per unknown k: the direction x_j' = psi_jk, and its tangents so far.
    regressor_directions: Vec<(VectorField, ForwardTangent)>,
    /// Per unknown k: the direction theta_hat_k' = 1, and its tangents so far.
    estimate_directions: Vec<(VectorField, ForwardTangent)>,
    /// tau_i, per step so far.
    tau: Vec<Vec<Id>>,
    /// d eta_i / d theta_hat, per virtual control whose step has come.
    eta_theta: Vec<Vec<Id>>,
}

impl Tuning {
    fn new(graph: &mut Graph, psi: &[Vec<Id>], jet_len: usize) -> Tuning {
        let n = psi.len();
        let p = psi.first().map_or(0, Vec::len);
        let one = graph.constant(1.0);
        let regressor_directions = (0..p)
            .map(|k| {
                let rates = (0..n).map(|j| (Var::State(j), psi[j][k])).collect();
                let field = VectorField::direction(graph, rates, n, jet_len);
                (field, ForwardTangent::default())
            })
            .collect();
        let estimate_directions = (0..p)
            .map(|k| {
                let rates = [(Var::Estimate(k), one)].into_iter().collect();
                let field = VectorField::direction(graph, rates, n, jet_len);
                (field, ForwardTangent::default())
            })
            .collect();
        Tuning {
            psi: psi.to_vec(),
            regressor_directions,
            estimate_directions,
            tau: Vec::new(),
            eta_theta: Vec::new(),
        }
    }

    fn unknowns(&self) -> usize {
        self.regressor_directions.len()
    }

    /// Step i's tuning terms for its numerator, given z_1..z_i (z_{n+1} = rho), z_i's weight
    /// in tau_i (dV_1/dz_1 at the first step, z_i after) and the virtual controls so far.
    fn terms(
        &mut self,
        graph: &mut Graph,
        i: usize,
        z: &[Id],
        weight: Id,
        eta: &[Id],
    ) -> Result<Vec<Id>, DesignError> {
        let p = self.unknowns();
        debug_assert_eq!(
            self.tau.len(),
            i,
            "the tuning functions run one step at a time"
        );
        let w = self.regressor_of_step(graph, i, eta)?;
        let tau: Vec<Id> = (0..p)
            .map(|k| {
                let term = graph.mul(w[k], weight);
                match self.tau.last() {
                    Some(before) => graph.add(before[k], term),
                    None => term,
                }
            })
            .collect();
        let mut terms = Vec::new();
        if i > 0 {
            let mut eta_theta = Vec::with_capacity(p);
            for (field, tangent) in &mut self.estimate_directions {
                eta_theta.push(
                    tangent
                        .total_derivative(graph, eta[i - 1], field)
                        .map_err(missing)?,
                );
            }
            self.eta_theta.push(eta_theta);
            for k in 0..p {
                // sum_{j=2}^{i-1} z_j d eta_{j-1}/d theta_hat_k, in 0-based steps j = 1..i-1.
                let coupling: Vec<Id> = (1..i)
                    .map(|j| graph.mul(z[j], self.eta_theta[j - 1][k]))
                    .collect();
                let coupling = graph.add_all(&coupling);
                let own = graph.mul(self.eta_theta[i - 1][k], tau[k]);
                let cross = graph.mul(coupling, w[k]);
                let both = graph.add(own, cross);
                let gain = graph.var(Var::Adaptation(k));
                terms.push(graph.mul(gain, both));
            }
        }
        self.tau.push(tau);
        Ok(terms)
    }

    /// w_i = psi_i - sum_{j<i} (d eta_{i-1}/d x_j) psi_j, with psi_{n+1} = 0: psi_i less
    /// eta_{i-1}'s derivative along the direction psi.
    fn regressor_of_step(
        &mut self,
        graph: &mut Graph,
        i: usize,
        eta: &[Id],
    ) -> Result<Vec<Id>, DesignError> {
        let own = |graph: &mut Graph, k: usize| match self.psi.get(i) {
            Some(row) => row[k],
            None => graph.constant(0.0),
        };
        let own: Vec<Id> = (0..self.unknowns()).map(|k| own(graph, k)).collect();
        if i == 0 {
            return Ok(own);
        }
        let mut w = Vec::with_capacity(own.len());
        for ((field, tangent), own) in self.regressor_directions.iter_mut().zip(own) {
            let carried = tangent
                .total_derivative(graph, eta[i - 1], field)
                .map_err(missing)?;
            w.push(graph.sub(own, carried));
        }
        Ok(w)
    }

    /// theta_hat' = Gamma tau_{n+1}, once the actuator's step has run.
    fn update_law(&self, graph: &mut Graph) -> Vec<Id> {
        let Some(tau) = self.tau.last() else {
            return Vec::new();
        };
        tau.iter()
            .enumerate()
            .map(|(k, &tau_k)| {
                let gain = graph.var(Var::Adaptation(k));
                graph.mul(gain, tau_k)
            })
            .collect()
    }
}

/// A directional derivative that met a leaf its direction does not move: a bug here.
fn missing(missing: crate::calculus::MissingRate) -> DesignError {
    DesignError::Internal(format!(
        "a tuning function depends on {:?}, which its direction does not give",
        missing.0
    ))
}

/// The recursion's signals so far, step by step: each step's error, virtual control and its
/// derivative, cross term, and its parts of V and of V'.
struct Steps {
    phi: Vec<Id>,
    eta: Vec<Id>,
    eta_dot: Vec<Id>,
    cross: Vec<Id>,
    lyapunov: Vec<Id>,
    lyapunov_rate: Vec<Id>,
}

/// The actuator's step: rho, h(u) and the command.
struct Command {
    rho: Id,
    h: Id,
    u_c: Id,
}

impl Steps {
    fn with_capacity(n: usize) -> Steps {
        Steps {
            phi: Vec::with_capacity(n),
            eta: Vec::with_capacity(n),
            eta_dot: Vec::with_capacity(n),
            cross: Vec::with_capacity(n),
            lyapunov: Vec::with_capacity(n + 1),
            lyapunov_rate: Vec::with_capacity(n + 1),
        }
    }

    /// Step i + 1: phi_{i+1}, eta_{i+1} and its total derivative, c_{i+1}, and its parts
    /// of V and V'.
    #[allow(clippy::too_many_arguments)]
    fn virtual_control(
        &mut self,
        model: &mut Model,
        plant: &PlantView,
        i: usize,
        first: &FirstStep,
        strategy: &mut dyn TimeDerivative,
        field: &VectorField,
        tuning: Option<&mut Tuning>,
    ) -> Result<(), DesignError> {
        let barrier_order = model.barrier_order;
        let graph = &mut model.graph;
        let x_i = graph.var(Var::State(i));
        let target = if i == 0 {
            graph.var(Var::Ref(0, 0))
        } else {
            self.eta[i - 1]
        };
        let phi_i = graph.sub(x_i, target);
        // The driving term: y_d' for the first step, eta_{i-1}' after.
        let drive = if i == 0 {
            graph.var(Var::Ref(0, 1))
        } else {
            self.eta_dot[i - 1]
        };
        let (gain, cross_i, weight) = if i == 0 {
            let k_1 = graph.var(Var::Gain(0));
            let terms = first.terms(graph, model.g[0], phi_i, barrier_order, k_1)?;
            self.lyapunov.push(terms.lyapunov);
            self.lyapunov_rate.push(terms.lyapunov_rate);
            (terms.gain, terms.cross, terms.slope)
        } else {
            let k_i = graph.var(Var::Gain(i));
            let sq = graph.powi(phi_i, 2);
            self.lyapunov.push(graph.scale(0.5, sq));
            let k_sq = graph.mul(k_i, sq);
            self.lyapunov_rate.push(graph.neg(k_sq));
            (k_i, graph.mul(model.g[i], phi_i), phi_i)
        };
        let damping = graph.mul(gain, phi_i);
        let mut numerator = vec![drive, graph.neg(plant.f[i]), graph.neg(damping)];
        if i > 0 {
            // The cross term c_{i-1} cancels the coupling of the step before.
            numerator.push(graph.neg(self.cross[i - 1]));
        }
        self.phi.push(phi_i);
        if let Some(tuning) = tuning {
            numerator.extend(tuning.terms(graph, i, &self.phi, weight, &self.eta)?);
        }
        let numerator = graph.add_all(&numerator);
        let eta_i = graph.div(numerator, model.g[i]);
        let eta_dot_i = strategy
            .total_derivative(graph, eta_i, field)
            .map_err(|missing| {
                DesignError::Internal(format!(
                    "eta_{} depends on {:?}, which has no rate",
                    i + 1,
                    missing.0
                ))
            })?;
        self.eta.push(eta_i);
        self.eta_dot.push(eta_dot_i);
        self.cross.push(cross_i);
        Ok(())
    }

    /// The actuator's step: rho = u - eta_n, h(u), and
    /// u_c = (p1 p2 u + eta_n' - c_n - k_{n+1} rho) / (p1 h(u)), with the tuning terms of
    /// step n+1 in the numerator for the adaptive laws.
    fn command(
        &self,
        model: &mut Model,
        tuning: Option<&mut Tuning>,
    ) -> Result<Command, DesignError> {
        let n = self.eta.len();
        let gamma = model.gamma;
        let graph = &mut model.graph;
        let u = graph.var(Var::Input(0));
        let rho = graph.sub(u, self.eta[n - 1]);
        let quotient = saturation_quotient(graph, gamma, 0);
        // h is an output of the whole law; in the quotient form it is one division of the
        // two parts u_c reads anyway.
        let h = match quotient {
            Some((bound_power, margin)) => graph.div(margin, bound_power),
            None => saturation_h(graph, gamma, 0),
        };
        let p1 = graph.var(Var::Actuator(ActuatorConst::P1, 0));
        let p2 = graph.var(Var::Actuator(ActuatorConst::P2, 0));
        let k_last = graph.var(Var::Gain(n));
        let leak = graph.mul_all(&[p1, p2, u]);
        let damping = graph.mul(k_last, rho);
        let minus_cross = graph.neg(self.cross[n - 1]);
        let minus_damping = graph.neg(damping);
        let mut terms = vec![leak, self.eta_dot[n - 1], minus_cross, minus_damping];
        if let Some(tuning) = tuning {
            let mut z = self.phi.clone();
            z.push(rho);
            terms.extend(tuning.terms(graph, n, &z, rho, &self.eta)?);
        }
        let numerator = graph.add_all(&terms);
        let u_c = divide_by_actuator(graph, numerator, p1, quotient, h);
        Ok(Command { rho, h, u_c })
    }
}

/// u_c = N / (p1 h(u)): for an integer gamma (`quotient` = (b^gamma, b^gamma - u^gamma),
/// [`saturation_quotient`]) as N (b^gamma / (p1 (b^gamma - u^gamma))), else as the quotient
/// itself. The one form of the actuator's division, for every input of every law.
pub(crate) fn divide_by_actuator(
    graph: &mut Graph,
    numerator: Id,
    p1: Id,
    quotient: Option<(Id, Id)>,
    h: Id,
) -> Id {
    match quotient {
        Some((bound_power, margin)) => {
            // N times b^gamma / (p1 (b^gamma - u^gamma)), not (N b^gamma) / (...): the
            // quotient reads u and the actuator's constants only, so it is ready long
            // before N, the law's longest computation, and N waits on one multiplication
            // instead of a multiplication and a division. Measured, every case of the
            // bench faster (the paper's tracking law by a tenth, docs/performance.md).
            // With this division off the critical path, every division of a law reads
            // only values computed early (1/g_i reads x, the barrier's reads the
            // bounds), so none is worth sharing a reciprocal with another: that was
            // built and measured, and it saved nothing on the paper's law and cost
            // sixth_order's tracking law 4-8%.
            let denominator = graph.mul(p1, margin);
            let scale = graph.div(bound_power, denominator);
            graph.mul(numerator, scale)
        }
        None => {
            let denominator = graph.mul(p1, h);
            graph.div(numerator, denominator)
        }
    }
}
