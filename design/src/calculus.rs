//! The calculus on the DAG, in one place: partial derivatives, substitution, the one product
//! rule, and total time derivatives along the plant and the reference jets behind one seam.
//!
//! The design asks for d/dt of each virtual control through [`TimeDerivative`], so a
//! different strategy (a Taylor-mode jet, for high orders) can replace the symbolic chain
//! rule without touching the recursion. Partials and tangents share [`product_rule`], so a
//! product differentiates to the same graph shape whichever way it is asked for.

use crate::dag::{Func, Graph, Id, Node, Var};
use std::collections::{BTreeMap, HashMap};

/// The time derivative of every leaf that varies in time. Leaves absent from the map
/// (parameters, gains, actuator constants, delta) are constant.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct VectorField {
    rates: BTreeMap<Var, Id>,
}

impl VectorField {
    /// The plant's vector field x_j' = rhs_j, with each jet advancing one order:
    /// d/dt y^(k) = y^(k+1), for the reference and both output bounds.
    pub fn along_plant(graph: &mut Graph, rhs: &[Id], jet_len: usize) -> VectorField {
        VectorField::along_plant_of(graph, rhs, jet_len, 1)
    }

    /// [`VectorField::along_plant`] for a plant of `outputs` outputs, each with its own
    /// reference and bounds' jets (a block plant's, docs/mimo.md).
    pub fn along_plant_of(
        graph: &mut Graph,
        rhs: &[Id],
        jet_len: usize,
        outputs: usize,
    ) -> VectorField {
        let mut rates = BTreeMap::new();
        for (j, &r) in rhs.iter().enumerate() {
            rates.insert(Var::State(j), r);
        }
        for k in 0..jet_len.saturating_sub(1) {
            for j in 0..outputs {
                for (var, next) in [
                    (Var::Ref(j, k), Var::Ref(j, k + 1)),
                    (Var::Lower(j, k), Var::Lower(j, k + 1)),
                    (Var::Upper(j, k), Var::Upper(j, k + 1)),
                ] {
                    let next = graph.var(next);
                    rates.insert(var, next);
                }
            }
        }
        VectorField { rates }
    }

    /// A direction in the leaves' space, for a directional derivative by
    /// [`ForwardTangent`]: `rates` gives each leaf's, and every other leaf that varies in
    /// time (a state, the input, a jet's entry below `jet_len`) gets 0.
    pub fn direction(
        graph: &mut Graph,
        rates: BTreeMap<Var, Id>,
        order: usize,
        jet_len: usize,
    ) -> VectorField {
        let zero = graph.constant(0.0);
        let mut all: BTreeMap<Var, Id> = (0..order).map(|j| (Var::State(j), zero)).collect();
        all.insert(Var::Input(0), zero);
        for k in 0..jet_len {
            for var in [Var::Ref(0, k), Var::Lower(0, k), Var::Upper(0, k)] {
                all.insert(var, zero);
            }
        }
        all.extend(rates);
        VectorField { rates: all }
    }

    pub fn rate(&self, var: Var) -> Option<Id> {
        self.rates.get(&var).copied()
    }

    /// True for the leaves with no rate, which are constant in time.
    pub fn is_constant(var: Var) -> bool {
        matches!(
            var,
            Var::Param(_)
                | Var::Gain(_)
                | Var::Actuator(..)
                | Var::Delta(_)
                // The tuning-function design differentiates along the plant with theta_hat
                // held (adaptive.md's D eta); its own rate enters through tau.
                | Var::Estimate(_)
                | Var::Adaptation(_)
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
/// leaf's partial. It was the design before Taylor mode; `Design::new` no longer uses it,
/// and it stays as a cross-check (the tests hold all three strategies to the fixtures).
#[derive(Clone, Debug, Default)]
pub struct ForwardTangent {
    /// Tangents already computed, along `field`.
    memo: std::collections::HashMap<Id, Id>,
    /// The field the memo holds tangents along: another field starts it afresh.
    field: Option<VectorField>,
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
            // A direction may move a leaf that is constant in time (theta_hat, for the
            // adaptive design's d eta / d theta_hat), so the field is asked first.
            Node::Var(var) => match field.rate(var) {
                Some(rate) => rate,
                None if VectorField::is_constant(var) => graph.constant(0.0),
                None => return Err(MissingRate(var)),
            },
            Node::Add(ops) => {
                let mut terms = Vec::with_capacity(ops.len());
                for &op in ops.iter() {
                    terms.push(self.tangent(graph, op, field)?);
                }
                graph.add_all(&terms)
            }
            Node::Mul(ops) => {
                product_rule(graph, &ops, |graph, op| self.tangent(graph, op, field))?
            }
            Node::Scale(c, x) => {
                let d = self.tangent(graph, x, field)?;
                graph.scale(c.value(), d)
            }
            Node::Held(x) => self.tangent(graph, x, field)?,
            Node::Powi(arg, _) | Node::Powf(arg, _) | Node::Call(_, arg) => {
                // One argument: the tangent is f'(a) a', with f'(a) from the partial rule.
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
        if self.field.as_ref() != Some(field) {
            self.memo.clear();
            self.field = Some(field.clone());
        }
        self.tangent(graph, expr, field)
    }
}

/// The product rule, the one both partials and tangents use: d(a_1 ⋯ a_m) =
/// Σ_i (∏_{j≠i} a_j) · d(a_i), skipping factors whose derivative is zero. The other factors
/// stay one product node, shared by every term that uses it, so a quotient N / g
/// differentiates to N' / g + N (1/g)' with the factor 1/g used whole.
pub fn product_rule<E>(
    graph: &mut Graph,
    ops: &[Id],
    mut derivative: impl FnMut(&mut Graph, Id) -> Result<Id, E>,
) -> Result<Id, E> {
    let mut terms = Vec::with_capacity(ops.len());
    for (i, &op) in ops.iter().enumerate() {
        let d = derivative(graph, op)?;
        if graph.is_zero(d) {
            continue;
        }
        let others = graph.product_without(ops, i);
        terms.push(graph.mul(others, d));
    }
    Ok(graph.add_all(&terms))
}

/// Partial derivatives, slopes and substitution on the graph.
impl Graph {
    /// The partial derivative of `expr` with respect to `var`, simplified and memoised.
    ///
    /// The derivative of a `Select` is the `Select` of the branches' derivatives: the
    /// derivative of the active branch, as the piecewise functions of the design require.
    pub fn partial(&mut self, expr: Id, var: Var) -> Id {
        if let Some(&d) = self.partials.get(&(expr, var)) {
            return d;
        }
        let d = match self.node(expr).clone() {
            Node::Const(_) => self.constant(0.0),
            Node::Var(v) => self.constant(if v == var { 1.0 } else { 0.0 }),
            Node::Add(ops) => {
                let terms: Vec<Id> = ops.iter().map(|&op| self.partial(op, var)).collect();
                self.add_all(&terms)
            }
            Node::Mul(ops) => {
                let Ok(d) = product_rule(self, &ops, |graph, op| {
                    Ok::<Id, std::convert::Infallible>(graph.partial(op, var))
                });
                d
            }
            Node::Scale(c, inner) => {
                let d = self.partial(inner, var);
                self.scale(c.value(), d)
            }
            Node::Held(inner) => self.partial(inner, var),
            Node::Powi(base, k) => {
                let d_base = self.partial(base, var);
                if self.is_zero(d_base) {
                    self.constant(0.0)
                } else {
                    let lowered = self.lowered_power(base, k);
                    let product = self.mul(lowered, d_base);
                    self.scale(f64::from(k), product)
                }
            }
            Node::Powf(base, p) => {
                let d_base = self.partial(base, var);
                if self.is_zero(d_base) {
                    self.constant(0.0)
                } else {
                    let p = p.value();
                    let lowered = self.powf(base, p - 1.0);
                    let product = self.mul(lowered, d_base);
                    self.scale(p, product)
                }
            }
            Node::Call(func, arg) => {
                let d_arg = self.partial(arg, var);
                if self.is_zero(d_arg) {
                    self.constant(0.0)
                } else {
                    let outer = self.func_derivative(func, expr, arg);
                    self.mul(outer, d_arg)
                }
            }
            Node::Select {
                cond,
                positive,
                otherwise,
            } => {
                let dp = self.partial(positive, var);
                let dn = self.partial(otherwise, var);
                self.select(cond, dp, dn)
            }
        };
        self.partials.insert((expr, var), d);
        d
    }

    /// The derivative of a one-argument node with respect to its argument: k b^(k-1) for
    /// `Powi`, p b^(p-1) for `Powf`, f'(a) for a call. Other nodes have no single argument;
    /// for them this is 0, and callers only ask for the three kinds above.
    pub fn local_slope(&mut self, expr: Id) -> Id {
        match self.node(expr).clone() {
            Node::Powi(base, k) => {
                let lowered = self.lowered_power(base, k);
                self.scale(f64::from(k), lowered)
            }
            Node::Powf(base, p) => {
                let p = p.value();
                let lowered = self.powf(base, p - 1.0);
                self.scale(p, lowered)
            }
            Node::Call(func, arg) => self.func_derivative(func, expr, arg),
            _ => self.constant(0.0),
        }
    }

    /// `base^(k-1)`, the power a derivative of `base^k` needs. The node invariant keeps
    /// |k| far inside i32, so `k - 1` cannot overflow; the check says so in the code.
    fn lowered_power(&mut self, base: Id, k: i32) -> Id {
        match k.checked_sub(1) {
            Some(lowered) => self.powi(base, lowered),
            None => {
                let power = self.powi(base, k);
                let inverse = self.powi(base, -1);
                self.mul(power, inverse)
            }
        }
    }

    /// f'(arg) for `call = f(arg)`, written to reuse the call node where it can.
    fn func_derivative(&mut self, func: Func, call: Id, arg: Id) -> Id {
        match func {
            // d sqrt(a) = 1 / (2 sqrt(a))
            Func::Sqrt => {
                let inv = self.powi(call, -1);
                self.scale(0.5, inv)
            }
            Func::Exp => call,
            Func::Ln => self.powi(arg, -1),
            Func::Sin => self.call(Func::Cos, arg),
            Func::Cos => {
                let s = self.call(Func::Sin, arg);
                self.neg(s)
            }
            // d tan(a) = 1 + tan(a)^2, d tanh(a) = 1 - tanh(a)^2
            Func::Tan | Func::Tanh => {
                let sign = if func == Func::Tan { 1.0 } else { -1.0 };
                let one = self.constant(1.0);
                let sq = self.powi(call, 2);
                let sq = self.scale(sign, sq);
                self.add(one, sq)
            }
        }
    }

    /// Replaces every occurrence of `var` in `expr` by `with`, re-simplifying on the way up.
    pub fn substitute(&mut self, expr: Id, var: Var, with: Id) -> Id {
        // The nodes `expr` reaches, visited in id order, which is topological: each node is
        // rebuilt from its children's replacements, through the simplifying constructors.
        // No recursion, so no depth limit of its own.
        let mut reached = vec![false; expr.index() + 1];
        let mut stack = vec![expr];
        while let Some(id) = stack.pop() {
            if !std::mem::replace(&mut reached[id.index()], true) {
                self.node(id).for_each_child(|child| stack.push(child));
            }
        }
        let mut replaced: HashMap<Id, Id> = HashMap::new();
        for index in (0..reached.len()).filter(|&i| reached[i]) {
            let id = Id::from_index(index);
            let new = match self.node(id) {
                Node::Var(v) if *v == var => with,
                Node::Var(_) | Node::Const(_) => id,
                node => {
                    let node = node.map_children(|child| replaced[&child]);
                    self.rebuild(node)
                }
            };
            replaced.insert(id, new);
        }
        replaced[&expr]
    }
}

/// Taylor mode: the jets of every node along the field up to the order asked for, one
/// order at a time, each from its children's lower orders (Leibniz's rule for products, the
/// quotient rule for divisions, and b' = f'(a) a' for every function), so the k-th
/// derivative of a virtual control comes out of one pass over its expression instead of k
/// rounds of differentiating ever larger expressions.
///
/// The k-th order of a leaf with a rate r comes from the (k - 1)-th of r; a derivative this
/// strategy returned is known as such: the k-th order of e' is the (k + 1)-th of e, so when
/// the recursion differentiates an expression that holds eta_{i-1}', the jet of eta_{i-1}
/// is reused, never rebuilt.
///
/// The jets are held in one of two [`JetForm`]s. Neither always wins: derivatives need no
/// scaling at the leaves, coefficients no binomials in the products, and which saves more
/// depends on how many products each order has. The design tries both.
#[derive(Clone, Debug, Default)]
pub struct TaylorMode {
    /// The k-th order of each node's jet, along `field`.
    jets: HashMap<(Id, usize), Id>,
    /// The field the jets are along: a law of the same design differentiated along another
    /// (an adaptive law's, theta_hat for theta) starts them afresh, as it must.
    field: Option<VectorField>,
    /// The nodes this strategy returned as derivatives, each with the expression it is the
    /// derivative of.
    derivative_of: HashMap<Id, Id>,
    form: JetForm,
}

/// What the k-th order of a jet holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum JetForm {
    /// The derivative e^(k). Leibniz's rule weighs a^(j) b^(k-j) by C(k, j); terms with
    /// the same weight (C(k, j) = C(k, k - j)) are summed before it multiplies.
    #[default]
    Derivatives,
    /// The Taylor coefficient e_k = e^(k) / k!. Products need no weights, so each factor's
    /// coefficient is held ([`Graph::held`]) and multiplies as it is; the leaves pay instead,
    /// x_k = r_(k-1) / k, and so does each shift, (e')_k = (k + 1) e_(k+1). This wins at
    /// high order, where the products are many.
    Coefficients,
}

impl TaylorMode {
    /// Taylor mode with its jets in `form`.
    pub fn new(form: JetForm) -> TaylorMode {
        TaylorMode {
            form,
            ..TaylorMode::default()
        }
    }

    /// The weight of a_j b_(k-j) in the k-th order of a product: C(k, j) for derivatives,
    /// 1 for coefficients.
    fn product_weight(&self, k: usize, j: usize) -> f64 {
        match self.form {
            JetForm::Derivatives => binomial(k, j),
            JetForm::Coefficients => 1.0,
        }
    }

    /// The k-th order of the jet of `expr` along `field`: its k-th time derivative, or that
    /// over k!, as the form says. Order 1 is the derivative in both.
    pub fn jet(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        if let Some(&done) = self.jets.get(&(expr, k)) {
            return Ok(done);
        }
        let value = if k == 0 {
            expr
        } else if let Some(&antiderivative) = self.derivative_of.get(&expr) {
            // (e')^(k) = e^(k+1); as coefficients, (e')_k = (k + 1) e_(k+1).
            let shifted = self.jet(graph, antiderivative, k + 1, field)?;
            self.scaled_out(graph, (k + 1) as f64, shifted)
        } else {
            self.jet_of_node(graph, expr, k, field)?
        };
        self.jets.insert((expr, k), value);
        Ok(value)
    }

    /// `c` times a jet order for coefficients (the held value's scale folds into `c`), the
    /// order itself for derivatives.
    fn scaled_out(&self, graph: &mut Graph, c: f64, order: Id) -> Id {
        match self.form {
            JetForm::Derivatives => order,
            JetForm::Coefficients => {
                let inner = graph.unheld(order);
                graph.scale(c, inner)
            }
        }
    }

    /// A jet order that is about to be a factor of products: held for coefficients.
    fn factor(&self, graph: &mut Graph, order: Id) -> Id {
        match self.form {
            JetForm::Derivatives => order,
            JetForm::Coefficients => graph.held(order),
        }
    }

    /// The orders 0..=k of `expr`'s jet, as factors of products.
    fn series(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Vec<Id>, MissingRate> {
        (0..=k)
            .map(|j| {
                let order = self.jet(graph, expr, j, field)?;
                Ok(self.factor(graph, order))
            })
            .collect()
    }

    /// Leibniz's rule from `from`: the sum over j = from..=k of a_j b_(k-j), weighed.
    fn leibniz(&self, graph: &mut Graph, a: &[Id], b: &[Id], k: usize, from: usize) -> Id {
        let terms: Vec<Id> = (from..=k)
            .map(|j| {
                let product = graph.mul(a[j], b[k - j]);
                graph.scale(self.product_weight(k, j), product)
            })
            .collect();
        graph.add_grouped(&terms)
    }

    /// The sum over j = from..=k - from of a_j a_(k-j), each pair of equal terms once.
    fn symmetric_leibniz(&self, graph: &mut Graph, a: &[Id], k: usize, from: usize) -> Id {
        let mut terms = Vec::new();
        for j in from..=k / 2 {
            if 2 * j == k {
                let square = graph.powi(a[j], 2);
                terms.push(graph.scale(self.product_weight(k, j), square));
            } else {
                let product = graph.mul(a[j], a[k - j]);
                terms.push(graph.scale(2.0 * self.product_weight(k, j), product));
            }
        }
        graph.add_grouped(&terms)
    }

    /// The k-th order of the rate a' of `base`, as a factor: for a leaf with x' = r, the
    /// k-th order of r; otherwise (k + 1) a_(k+1) as coefficients, a^(k+1) as derivatives.
    fn rate_order(
        &mut self,
        graph: &mut Graph,
        base: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let order = match graph.node(base) {
            Node::Var(var) if !VectorField::is_constant(*var) => {
                let var = *var;
                let rate = field.rate(var).ok_or(MissingRate(var))?;
                self.jet(graph, rate, k, field)?
            }
            _ => {
                let next = self.jet(graph, base, k + 1, field)?;
                self.scaled_out(graph, (k + 1) as f64, next)
            }
        };
        Ok(self.factor(graph, order))
    }

    /// The k-th order of a product's jet (`expr`, with factors `ops`), by the cheapest rule
    /// its factors allow.
    fn product_jet(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        ops: &[Id],
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        // A piecewise factor whose branches are reciprocals, as F g phi in the barrier
        // design: the product with each branch is a quotient, cheaper by the quotient rule
        // than the reciprocal's jet and Leibniz's rule. The branch products are new nodes,
        // but their factors are older than `expr`, and each has one piecewise factor fewer,
        // so this ends.
        if let Some((index, cond, positive, otherwise)) = piecewise_reciprocal(graph, ops) {
            let mut branch = |graph: &mut Graph, factor: Id| {
                let mut factors = ops.to_vec();
                factors[index] = factor;
                let product = graph.mul_all(&factors);
                self.jet(graph, product, k, field)
            };
            let positive = branch(graph, positive)?;
            let otherwise = branch(graph, otherwise)?;
            return Ok(graph.select(cond, positive, otherwise));
        }
        // q = a / b: (b q)^(k) = a^(k), so q^(k) = (a^(k) - sum_{j=1..k} C(k, j) b^(j)
        // q^(k-j)) / b. Leibniz's rule over a and 1/b would need 1/b's jet as well.
        if let Some((index, divisor)) = reciprocal_factor(graph, ops) {
            let numerator = graph.product_without(ops, index);
            let a = self.jet(graph, numerator, k, field)?;
            let b = self.series(graph, divisor, k, field)?;
            // q^(0..k-1): the sum from j = 1 reads q^(k-j) for k - j < k only.
            let q = self.series(graph, expr, k - 1, field)?;
            let sum = self.leibniz(graph, &b, &q, k, 1);
            let difference = graph.sub(a, sum);
            return Ok(graph.mul(ops[index], difference));
        }
        // Otherwise (the first m - 1 factors) times the last: the partial product is a node
        // of its own, whose jet is memoised like any other.
        let Some((last, rest)) = ops.split_last() else {
            return Ok(graph.constant(0.0));
        };
        let left = graph.mul_all(rest);
        let a = self.series(graph, left, k, field)?;
        let b = self.series(graph, *last, k, field)?;
        Ok(self.leibniz(graph, &a, &b, k, 0))
    }

    fn jet_of_node(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        Ok(match graph.node(expr).clone() {
            Node::Const(_) => graph.constant(0.0),
            Node::Var(var) => {
                if VectorField::is_constant(var) {
                    graph.constant(0.0)
                } else {
                    // x^(k) = r^(k-1) for x' = r; as coefficients, x_k = r_(k-1) / k.
                    let rate = field.rate(var).ok_or(MissingRate(var))?;
                    let lowered = self.jet(graph, rate, k - 1, field)?;
                    self.scaled_out(graph, 1.0 / k as f64, lowered)
                }
            }
            Node::Add(ops) => {
                let mut terms = Vec::with_capacity(ops.len());
                for &op in ops.iter() {
                    terms.push(self.jet(graph, op, k, field)?);
                }
                graph.add_grouped(&terms)
            }
            Node::Scale(c, x) => {
                let inner = self.jet(graph, x, k, field)?;
                graph.scale(c.value(), inner)
            }
            Node::Held(x) => self.jet(graph, x, k, field)?,
            Node::Mul(ops) => self.product_jet(graph, expr, &ops, k, field)?,
            // a^2: the symmetric terms of Leibniz's rule once, doubled.
            Node::Powi(base, 2) => {
                let a = self.series(graph, base, k, field)?;
                self.symmetric_leibniz(graph, &a, k, 0)
            }
            Node::Call(Func::Sqrt, base) => self.sqrt_jet(graph, expr, base, k, field)?,
            Node::Powi(base, -1) => self.reciprocal_jet(graph, expr, base, k, field)?,
            Node::Powi(base, _) | Node::Powf(base, _) | Node::Call(_, base) => {
                self.function_jet(graph, expr, base, k, field)?
            }
            Node::Select {
                cond,
                positive,
                otherwise,
            } => {
                let p = self.jet(graph, positive, k, field)?;
                let o = self.jet(graph, otherwise, k, field)?;
                graph.select(cond, p, o)
            }
        })
    }

    /// b = sqrt(a): b b = a, so 2 b b^(k) = a^(k) - sum_{j=1..k-1} C(k, j) b^(j) b^(k-j),
    /// whose terms pair up; cheaper than the general rule through 1/(2 b)'s jet.
    fn sqrt_jet(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        base: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let a = self.jet(graph, base, k, field)?;
        let b = self.series(graph, expr, k - 1, field)?;
        let sum = self.symmetric_leibniz(graph, &b, k, 1);
        let difference = graph.sub(a, sum);
        let reciprocal = graph.powi(expr, -1);
        let quotient = graph.mul(reciprocal, difference);
        Ok(graph.scale(0.5, quotient))
    }

    /// b = 1/a: (a b)^(k) = 0, so b^(k) = -b sum_{j=1..k} C(k, j) a^(j) b^(k-j).
    fn reciprocal_jet(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        base: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let a = self.series(graph, base, k, field)?;
        let b = self.series(graph, expr, k - 1, field)?;
        let sum = self.leibniz(graph, &a, &b, k, 1);
        let product = graph.mul(expr, sum);
        Ok(graph.neg(product))
    }

    /// Any other power or function b = f(a): b' = g a' with g = f'(a), a node whose own jet
    /// comes from the same rules (exp's is exp itself, sin's cos, ln's 1/a, a^p's
    /// p a^(p-1)). So b^(k) = (g a')^(k-1) = sum_{j=0..k-1} C(k-1, j) g^(j) a'^(k-1-j), and
    /// as coefficients k b_k = sum_{j=0..k-1} g_j a'_(k-1-j), whose single weight 1/k
    /// multiplies once. Each level needs one order less, so the recursion is at most k deep
    /// whatever p is (folded exponents reach 2^24, and a descent through a^(p-1) a would be
    /// p deep), and nothing divides by a, which may be 0.
    fn function_jet(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        base: Id,
        k: usize,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        let slope = graph.local_slope(expr);
        let g = self.series(graph, slope, k - 1, field)?;
        let mut terms = Vec::with_capacity(k);
        for (j, &slope_order) in g.iter().enumerate() {
            let rate = self.rate_order(graph, base, k - 1 - j, field)?;
            let product = graph.mul(slope_order, rate);
            terms.push(graph.scale(self.product_weight(k - 1, j), product));
        }
        let sum = graph.add_grouped(&terms);
        Ok(self.scaled_out(graph, 1.0 / k as f64, sum))
    }
}

/// The first factor of a product that is a piecewise node with a reciprocal branch, by
/// index, with its condition and branches.
fn piecewise_reciprocal(graph: &Graph, ops: &[Id]) -> Option<(usize, Id, Id, Id)> {
    let reciprocal = |id: Id| matches!(graph.node(id), Node::Powi(_, -1));
    ops.iter()
        .enumerate()
        .find_map(|(index, &op)| match graph.node(op) {
            Node::Select {
                cond,
                positive,
                otherwise,
            } if reciprocal(*positive) || reciprocal(*otherwise) => {
                Some((index, *cond, *positive, *otherwise))
            }
            _ => None,
        })
}

/// The first factor of a product that is a reciprocal 1/b, by index, with b.
fn reciprocal_factor(graph: &Graph, ops: &[Id]) -> Option<(usize, Id)> {
    ops.iter()
        .enumerate()
        .find_map(|(index, &op)| match graph.node(op) {
            Node::Powi(base, -1) => Some((index, *base)),
            _ => None,
        })
}

/// C(n, k) as a float.
fn binomial(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

impl TimeDerivative for TaylorMode {
    fn total_derivative(
        &mut self,
        graph: &mut Graph,
        expr: Id,
        field: &VectorField,
    ) -> Result<Id, MissingRate> {
        if self.field.as_ref() != Some(field) {
            self.jets.clear();
            self.derivative_of.clear();
            self.field = Some(field.clone());
        }
        let derivative = self.jet(graph, expr, 1, field)?;
        // Known as expr' from now on, when it is a node newer than expr. That keeps the
        // recursion finite: children are older than their parents (the graph's invariant),
        // so from expr only older nodes are reached, and the rates of leaves, which are the
        // model's, older than any design node, lower the order; so no path leads from expr
        // back to its derivative. Leaves and constants keep their own rules.
        if derivative > expr && !matches!(graph.node(derivative), Node::Const(_) | Node::Var(_)) {
            self.derivative_of.entry(derivative).or_insert(expr);
        }
        Ok(derivative)
    }
}
