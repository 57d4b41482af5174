//! Total time derivatives along the plant and the reference jets, behind one seam.
//!
//! The design asks for d/dt of each virtual control through [`TimeDerivative`], so a
//! different strategy (a Taylor-mode jet, for high orders) can replace the symbolic chain
//! rule without touching the recursion.

use crate::dag::{Graph, Id, Node, Var};
use std::collections::BTreeMap;

/// The time derivative of every leaf that varies in time. Leaves absent from the map
/// (parameters, gains, actuator constants, delta) are constant.
#[derive(Clone, Debug, Default)]
pub struct VectorField {
    rates: BTreeMap<Var, Id>,
}

impl VectorField {
    /// The plant's vector field x_j' = rhs_j, with each jet advancing one order:
    /// d/dt y^(k) = y^(k+1), for the reference and both output bounds.
    pub fn along_plant(graph: &mut Graph, rhs: &[Id], jet_len: usize) -> VectorField {
        let mut rates = BTreeMap::new();
        for (j, &r) in rhs.iter().enumerate() {
            rates.insert(Var::State(j), r);
        }
        for k in 0..jet_len.saturating_sub(1) {
            for (var, next) in [
                (Var::Ref(k), Var::Ref(k + 1)),
                (Var::Lower(k), Var::Lower(k + 1)),
                (Var::Upper(k), Var::Upper(k + 1)),
            ] {
                let next = graph.var(next);
                rates.insert(var, next);
            }
        }
        VectorField { rates }
    }

    pub fn rate(&self, var: Var) -> Option<Id> {
        self.rates.get(&var).copied()
    }

    /// True for the leaves with no rate, which are constant in time.
    pub fn is_constant(var: Var) -> bool {
        matches!(
            var,
            Var::Param(_) | Var::Gain(_) | Var::Actuator(_) | Var::Delta
        )
    }
}

/// Error: the expression depends on a time-varying leaf whose rate the field does not give.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingRate(pub Var);

/// A strategy for total time derivatives.
pub trait TimeDerivative {
    /// d/dt `expr` along `field`.
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate>;
}

/// The symbolic chain rule over leaves: d/dt e = sum over leaves v of (de/dv) v'.
///
/// Simple and obviously right, so it serves as the cross-check of [`ForwardTangent`]; its
/// sums of partials cannot factor shared terms, so its code is larger.
#[derive(Clone, Copy, Debug, Default)]
pub struct ChainRule;

impl TimeDerivative for ChainRule {
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let mut terms = Vec::new();
        for var in graph.vars_of(expr) {
            if VectorField::is_constant(var) {
                continue;
            }
            let rate = field.rate(var).ok_or(MissingRate(var))?;
            let partial = graph.partial(expr, var);
            terms.push(graph.mul(partial, rate));
        }
        Ok(graph.add_all(&terms))
    }
}

/// Forward-mode tangent propagation: d/dt of each node from the d/dt of its children, in
/// one pass over the expression (what CasADi's `jtimes` does).
///
/// The tangent of a product is `a' b + a b'`, so a quotient N / g differentiates to
/// `N' / g + N (1/g)'` and the shared factor `1/g` is used, not distributed over every
/// leaf's partial. This is the default strategy.
#[derive(Clone, Debug, Default)]
pub struct ForwardTangent {
    /// Tangents already computed, for the one field this strategy is used with.
    memo: std::collections::HashMap<Id, Id>,
}

impl ForwardTangent {
    fn tangent(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        if let Some(&done) = self.memo.get(&expr) {
            return Ok(done);
        }
        let tangent = match graph.node(expr).clone() {
            Node::Const(_) => graph.constant(0.0),
            Node::Var(var) => {
                if VectorField::is_constant(var) {
                    graph.constant(0.0)
                } else {
                    field.rate(var).ok_or(MissingRate(var))?
                }
            }
            Node::Add(ops) => {
                let mut terms = Vec::with_capacity(ops.len());
                for &op in ops.iter() {
                    terms.push(self.tangent(graph, op, field)?);
                }
                graph.add_all(&terms)
            }
            Node::Mul(ops) => {
                let mut terms = Vec::with_capacity(ops.len());
                for (i, &op) in ops.iter().enumerate() {
                    let d = self.tangent(graph, op, field)?;
                    if graph.is_zero(d) {
                        continue;
                    }
                    let factors: Vec<Id> = ops
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != i)
                        .map(|(_, &other)| other)
                        .collect();
                    // The other factors stay one product node, shared by every term that uses it.
                    let others = graph.mul_all(&factors);
                    terms.push(graph.mul(others, d));
                }
                graph.add_all(&terms)
            }
            Node::Scale(c, x) => {
                let d = self.tangent(graph, x, field)?;
                graph.scale(c.value(), d)
            }
            Node::Powi(_, _) | Node::Powf(_, _) | Node::Call(_, _) => {
                // One argument: the tangent is f'(a) a', with f'(a) from the partial rule.
                let arg = graph.node(expr).children()[0];
                let d = self.tangent(graph, arg, field)?;
                if graph.is_zero(d) {
                    graph.constant(0.0)
                } else {
                    let slope = graph.local_slope(expr);
                    graph.mul(slope, d)
                }
            }
            Node::Select {
                cond,
                positive,
                otherwise,
            } => {
                let dp = self.tangent(graph, positive, field)?;
                let dn = self.tangent(graph, otherwise, field)?;
                graph.select(cond, dp, dn)
            }
        };
        self.memo.insert(expr, tangent);
        Ok(tangent)
    }
}

impl TimeDerivative for ForwardTangent {
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        self.tangent(graph, expr, field)
    }
}
