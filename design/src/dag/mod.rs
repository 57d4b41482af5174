//! The hash-consed expression DAG: ids, a node vector, a memo map, and the simplifying constructors.
//!
//! Every expression the design builds lives in one [`Graph`]. Nodes are immutable and unique:
//! building a node that already exists returns the existing [`Id`], so equal subexpressions
//! are shared by construction and common-subexpression emission is a matter of counting uses.
//!
//! Invariants, upheld by the constructors (the only way to add a node):
//! - a node's children always have smaller ids than the node, so id order is a topological order;
//! - `Add` and `Mul` have at least two operands, sorted by id; `Add` has at most one constant;
//! - nested sums and products are *not* flattened: a sum used inside another sum stays one
//!   node, so a value the emitted code has computed once (eta_i, eta_i', …) is used whole,
//!   never recomputed from its operands (measured: flattening costs 10-40% more operations);
//! - `Add` never has two direct operands with the same non-constant base (like terms fold);
//! - `Mul` has no constant factor (constants live in `Scale`) and never two factors with the
//!   same base (powers are folded), unless folding them would pass the exponent limit;
//! - `Scale(c, x)` has c not 0 or 1 and x not a constant; x is a `Scale` only when c = -1
//!   and x = `Scale(m, y)` with m > 0: negative multiples are the negation of a positive one;
//! - `Powi` never has exponent 0 or 1, and never a constant base; its base is a `Powi` only
//!   where folding the two would pass the exponent limit, and a `Scale` only where the
//!   scale's power is not a normal float;
//! - constants fold only into normal floats: a product of constants that would overflow,
//!   underflow to zero or go subnormal (2^-2046 from 0.25^1023, say) stays unfolded, as
//!   nested `Scale`s or a power of a `Scale`, so the code computes it in the order written
//!   and a vanishing constant never turns a term into 0;
//! - every `Powi` exponent k has |k| <= [`MAX_NODE_EXPONENT`], so `k - 1`, `-k` and the sum
//!   of two exponents never overflow i32 (checked arithmetic enforces it where they are formed);
//! - `Held(x)` has x a `Scale`: holding anything else would change nothing;
//! - constants are finite or not, but `-0.0` is stored as `0.0`;
//! - the graph never holds more than its node limit ([`MAX_GRAPH_NODES`] by default): past
//!   it, constructors return an existing node and [`Graph::over_limit`] says so, so a design
//!   that grows too large stops growing at once and is reported, never run out of memory.
//!
//! `debug_assert!`s in `Graph::intern` check the structural invariants on every node.

mod node;

pub use node::{ActuatorConst, Func, Id, Konst, Node, Var};

use crate::limits::{MAX_FOLDED_EXPONENT, MAX_GRAPH_NODES, MAX_ORDER};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// The largest |k| of any `Powi` node: folding stops at [`MAX_FOLDED_EXPONENT`], and each of
/// at most `MAX_ORDER + 2` differentiations lowers an exponent by one.
pub const MAX_NODE_EXPONENT: i32 = MAX_FOLDED_EXPONENT + MAX_ORDER as i32 + 8;

/// Whether two exponents may fold into one: their sum or product stays within the limit.
fn foldable(k: Option<i32>) -> Option<i32> {
    k.filter(|k| k.unsigned_abs() <= MAX_FOLDED_EXPONENT.unsigned_abs())
}

/// The expression graph: a node vector plus the memo map that makes nodes unique.
#[derive(Debug, Clone)]
pub struct Graph {
    nodes: Vec<Node>,
    memo: HashMap<Node, Id>,
    /// Memoised partial derivatives, keyed by expression and variable (`calculus.rs`).
    pub(crate) partials: HashMap<(Id, Var), Id>,
    /// The most nodes this graph may hold.
    node_limit: usize,
    /// Set once a constructor was refused a node for the limit; the graph's results are
    /// meaningless from then on, and the design reports the overflow.
    over_limit: bool,
}

impl Default for Graph {
    fn default() -> Graph {
        Graph::with_node_limit(MAX_GRAPH_NODES)
    }
}

impl Graph {
    pub fn new() -> Graph {
        Graph::default()
    }

    /// A graph that holds at most `limit` nodes (at least one).
    pub fn with_node_limit(limit: usize) -> Graph {
        Graph {
            nodes: Vec::new(),
            memo: HashMap::new(),
            partials: HashMap::new(),
            node_limit: limit.max(1),
            over_limit: false,
        }
    }

    /// Whether a constructor needed more nodes than the limit allows.
    pub fn over_limit(&self) -> bool {
        self.over_limit
    }

    pub fn node_limit(&self) -> usize {
        self.node_limit
    }

    /// Changes the node limit (at least one node), for a design that must stay smaller than
    /// the default, or a test of what happens at the limit.
    pub fn set_node_limit(&mut self, limit: usize) {
        self.node_limit = limit.max(1);
    }

    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Every node's id, in id order, which is topological (children first): the only way
    /// outside this module to name a node by position, so an id always belongs to a graph.
    pub fn ids(&self) -> impl DoubleEndedIterator<Item = Id> + ExactSizeIterator + use<> {
        (0..self.nodes.len()).map(Id::from_index)
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Interns a node that already satisfies the invariants. Past the node limit it returns
    /// the first node instead and marks the graph as over its limit.
    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        let index = self.nodes.len();
        // The limit is far below u32::MAX, so the id always fits.
        let Some(id) = u32::try_from(index)
            .ok()
            .filter(|_| index < self.node_limit)
        else {
            self.over_limit = true;
            return Id(0);
        };
        let id = Id(id);
        self.debug_check(&node, id);
        self.nodes.push(node.clone());
        self.memo.insert(node, id);
        id
    }

    /// The structural invariants of the module docs, for a node about to get `id`.
    fn debug_check(&self, node: &Node, id: Id) {
        if !cfg!(debug_assertions) {
            return;
        }
        node.for_each_child(|child| {
            debug_assert!(
                child < id,
                "child {child:?} of {node:?} is not older than {id:?}"
            );
        });
        match node {
            Node::Add(ops) | Node::Mul(ops) => {
                debug_assert!(ops.len() >= 2, "{node:?} has fewer than two operands");
                debug_assert!(ops.is_sorted(), "{node:?} has unsorted operands");
                if matches!(node, Node::Mul(_)) {
                    debug_assert!(
                        ops.iter()
                            .all(|&op| !matches!(self.node(op), Node::Const(_) | Node::Scale(..))),
                        "{node:?} has a constant factor"
                    );
                }
            }
            Node::Scale(c, x) => {
                debug_assert!(
                    c.value() != 0.0 && c.value() != 1.0,
                    "{node:?}: trivial scale"
                );
                debug_assert!(
                    !matches!(self.node(*x), Node::Const(_)),
                    "{node:?}: scaled constant"
                );
            }
            Node::Powi(base, k) => {
                debug_assert!(*k != 0 && *k != 1, "{node:?}: trivial power");
                debug_assert!(
                    k.unsigned_abs() <= MAX_NODE_EXPONENT.unsigned_abs(),
                    "{node:?}: exponent beyond the limit"
                );
                debug_assert!(
                    !matches!(self.node(*base), Node::Const(_)),
                    "{node:?}: power of a constant"
                );
                if let Node::Scale(c, _) = self.node(*base) {
                    debug_assert!(
                        !c.value().powi(*k).is_normal(),
                        "{node:?}: power of a scale whose power folds"
                    );
                }
            }
            Node::Held(x) => {
                debug_assert!(
                    matches!(self.node(*x), Node::Scale(..)),
                    "{node:?} holds a node that is not a scale"
                );
            }
            _ => {}
        }
    }

    pub fn constant(&mut self, value: f64) -> Id {
        self.intern(Node::Const(Konst::new(value)))
    }

    pub fn var(&mut self, var: Var) -> Id {
        self.intern(Node::Var(var))
    }

    /// The constant value of a node, if it is a constant.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(k) => Some(k.value()),
            _ => None,
        }
    }

    pub fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    /// Splits a term into its constant coefficient and its base, for like-term folding.
    fn coefficient_and_base(&self, id: Id) -> (f64, Option<Id>) {
        match self.node(id) {
            Node::Const(k) => (k.value(), None),
            Node::Scale(c, base) => match self.node(*base) {
                // Nested scales are kept apart only where their product is not normal.
                Node::Scale(d, inner) if (c.value() * d.value()).is_normal() => {
                    (c.value() * d.value(), Some(*inner))
                }
                _ => (c.value(), Some(*base)),
            },
            _ => (1.0, Some(id)),
        }
    }

    /// The sum of the operands with the terms that share a coefficient's magnitude summed
    /// first, so the coefficient multiplies once: 3 a b + 3 c d = 3 (a b + c d). Leibniz's
    /// rule gives such sums, since C(k, j) = C(k, k - j).
    pub fn add_grouped(&mut self, operands: &[Id]) -> Id {
        let mut groups: BTreeMap<u64, Vec<(f64, Id)>> = BTreeMap::new();
        let mut whole: Vec<Id> = Vec::new();
        for &op in operands {
            match self.coefficient_and_base(op) {
                (c, Some(base)) if c.abs() != 1.0 => {
                    groups.entry(c.abs().to_bits()).or_default().push((c, base));
                }
                _ => whole.push(op),
            }
        }
        for (magnitude, members) in groups {
            let magnitude = f64::from_bits(magnitude);
            if members.len() < 2 {
                whole.extend(members.iter().map(|&(c, base)| self.scale(c, base)));
                continue;
            }
            let inner: Vec<Id> = members
                .iter()
                .map(|&(c, base)| self.scale(c / magnitude, base))
                .collect();
            let sum = self.add_all(&inner);
            whole.push(self.scale(magnitude, sum));
        }
        self.add_all(&whole)
    }

    /// The sum of the operands, with constants folded and like terms collected.
    pub fn add_all(&mut self, operands: &[Id]) -> Id {
        let flat = operands.to_vec();
        let mut constant = 0.0;
        // Ordered by base id so that the folded sum is the same whatever the operand order.
        let mut terms: BTreeMap<Id, f64> = BTreeMap::new();
        // Terms whose coefficient or constant would overflow if collected stay whole.
        let mut unfolded: Vec<Id> = Vec::new();
        for op in flat {
            match self.coefficient_and_base(op) {
                (c, None) if (constant + c).is_finite() => constant += c,
                (c, Some(base)) => {
                    let entry = terms.entry(base).or_insert(0.0);
                    if (*entry + c).is_finite() {
                        *entry += c;
                    } else {
                        unfolded.push(op);
                    }
                }
                (_, None) => unfolded.push(op),
            }
        }
        terms.retain(|_, coefficient| *coefficient != 0.0);
        // A coefficient common to every term comes out of the sum: 2a + 2b = 2 (a + b) and
        // -a - b = -(a + b) each save an operation, and let the 2 meet other constants.
        if let Some(common) = common_coefficient(constant, &terms).filter(|_| unfolded.is_empty()) {
            let inner: Vec<Id> = terms
                .iter()
                .map(|(&base, &c)| self.scale(c / common, base))
                .collect();
            let sum = self.add_all(&inner);
            return self.scale(common, sum);
        }
        let mut result = unfolded;
        if constant != 0.0 {
            result.push(self.constant(constant));
        }
        for (base, coefficient) in terms {
            result.push(self.scale(coefficient, base));
        }
        match result.len() {
            0 => self.constant(0.0),
            1 => result[0],
            _ => {
                result.sort();
                self.intern(Node::Add(result.into_boxed_slice()))
            }
        }
    }

    /// The product of the operands, with constants pulled out into a `Scale` and powers of
    /// the same base collected. Nested products stay whole, like nested sums.
    pub fn mul_all(&mut self, operands: &[Id]) -> Id {
        let mut constants: Vec<f64> = Vec::new();
        let mut powers: BTreeMap<Id, i32> = BTreeMap::new();
        // Factors whose exponent would pass the limit if folded with a like factor stay
        // separate, whole.
        let mut unfolded: Vec<Id> = Vec::new();
        let mut work: Vec<Id> = operands.to_vec();
        while let Some(op) = work.pop() {
            let (base, k) = match self.node(op) {
                Node::Const(k) => {
                    constants.push(k.value());
                    continue;
                }
                Node::Scale(c, base) => {
                    constants.push(c.value());
                    work.push(*base);
                    continue;
                }
                Node::Powi(base, k) => (*base, *k),
                _ => (op, 1),
            };
            let entry = powers.entry(base).or_insert(0);
            match foldable(entry.checked_add(k)) {
                Some(sum) => *entry = sum,
                None => unfolded.push(op),
            }
        }
        if constants.contains(&0.0) {
            return self.constant(0.0);
        }
        let mut result = unfolded;
        for (base, exponent) in powers {
            match exponent {
                0 => {}
                1 => result.push(base),
                k => result.push(self.intern(Node::Powi(base, k))),
            }
        }
        let product = match result.len() {
            0 => self.constant(1.0),
            1 => result[0],
            _ => {
                result.sort();
                self.intern(Node::Mul(result.into_boxed_slice()))
            }
        };
        let constant: f64 = constants.iter().product();
        if constant.is_normal() || constants.is_empty() {
            return self.scale(constant, product);
        }
        // The constants do not fold into one normal float: apply them one at a time, each
        // folding where it can and nesting where it cannot.
        constants
            .into_iter()
            .fold(product, |acc, c| self.scale(c, acc))
    }

    /// The product of every operand but the one at `index`: the other factors of a product.
    pub fn product_without(&mut self, operands: &[Id], index: usize) -> Id {
        let others: Vec<Id> = operands
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != index)
            .map(|(_, &op)| op)
            .collect();
        self.mul_all(&others)
    }

    /// `c * x`, folded: constants multiply, scales of scales merge, 0 and 1 vanish.
    ///
    /// A negative c other than -1 is stored as `-1 * (|c| * x)`, so `2x` and `-2x` share the
    /// node `2x`, and the sign costs nothing where the term is subtracted.
    pub fn scale(&mut self, c: f64, x: Id) -> Id {
        if c == 0.0 {
            return self.constant(0.0);
        }
        if c == 1.0 {
            return x;
        }
        match self.node(x) {
            Node::Const(k) => {
                let value = c * k.value();
                self.constant(value)
            }
            Node::Scale(d, inner) => {
                let (d, inner) = (d.value(), *inner);
                let folded = c * d;
                if folded.is_normal() {
                    self.scale(folded, inner)
                } else {
                    // c d would overflow or underflow: the two scales stay nested.
                    self.intern(Node::Scale(Konst::new(c), x))
                }
            }
            _ if c < 0.0 && c != -1.0 => {
                let magnitude = self.intern(Node::Scale(Konst::new(-c), x));
                self.intern(Node::Scale(Konst::new(-1.0), magnitude))
            }
            _ => self.intern(Node::Scale(Konst::new(c), x)),
        }
    }

    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.add_all(&[a, b])
    }

    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.mul_all(&[a, b])
    }

    pub fn neg(&mut self, a: Id) -> Id {
        self.scale(-1.0, a)
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add(a, nb)
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let inv = self.powi(b, -1);
        self.mul(a, inv)
    }

    /// `base^exponent` for an integer exponent.
    pub fn powi(&mut self, base: Id, exponent: i32) -> Id {
        if exponent == 0 {
            return self.constant(1.0);
        }
        if exponent == 1 {
            return base;
        }
        match self.node(base).clone() {
            Node::Const(k) => self.constant(k.value().powi(exponent)),
            Node::Powi(inner, k) => match foldable(k.checked_mul(exponent)) {
                Some(product) => self.powi(inner, product),
                None => self.intern(Node::Powi(base, exponent)),
            },
            Node::Scale(c, inner) => {
                let (c, inner) = (c.value(), inner);
                let factor = c.powi(exponent);
                if factor.is_normal() {
                    let powered = self.powi(inner, exponent);
                    self.scale(factor, powered)
                } else {
                    // c^k would overflow or underflow: the power stays on the scaled base.
                    self.intern(Node::Powi(base, exponent))
                }
            }
            _ => self.intern(Node::Powi(base, exponent)),
        }
    }

    /// `base.powf(exponent)` for a constant exponent; integer exponents within the `powi`
    /// limit become [`Graph::powi`].
    pub fn powf(&mut self, base: Id, exponent: f64) -> Id {
        if exponent.fract() == 0.0 && exponent.abs() <= f64::from(MAX_FOLDED_EXPONENT) {
            // Integral and within the limit, so the cast is exact.
            return self.powi(base, exponent as i32);
        }
        match self.node(base) {
            Node::Const(k) => {
                let value = k.value().powf(exponent);
                self.constant(value)
            }
            _ => self.intern(Node::Powf(base, Konst::new(exponent))),
        }
    }

    pub fn call(&mut self, func: Func, arg: Id) -> Id {
        match self.node(arg) {
            Node::Const(k) => {
                let value = func.apply(k.value());
                self.constant(value)
            }
            _ => self.intern(Node::Call(func, arg)),
        }
    }

    /// A node whose children may no longer satisfy the invariants (after `Node::map_children`),
    /// built through the simplifying constructors, which restore them.
    pub fn rebuild(&mut self, node: Node) -> Id {
        match node {
            Node::Const(k) => self.constant(k.value()),
            Node::Var(v) => self.var(v),
            Node::Add(ops) => self.add_all(&ops),
            Node::Mul(ops) => self.mul_all(&ops),
            Node::Scale(c, x) => self.scale(c.value(), x),
            Node::Powi(base, k) => self.powi(base, k),
            Node::Powf(base, p) => self.powf(base, p.value()),
            Node::Call(func, arg) => self.call(func, arg),
            Node::Held(x) => self.held(x),
            Node::Select {
                cond,
                positive,
                otherwise,
            } => self.select(cond, positive, otherwise),
        }
    }

    /// `x` used whole: a `Scale` node becomes a factor that products keep (see
    /// [`Node::Held`]); any other node is returned as it is, since only a scale's constant
    /// would be pulled out.
    pub fn held(&mut self, x: Id) -> Id {
        match self.node(x) {
            Node::Scale(..) => self.intern(Node::Held(x)),
            _ => x,
        }
    }

    /// The node a `Held` holds, or the node itself.
    pub fn unheld(&self, x: Id) -> Id {
        match self.node(x) {
            Node::Held(inner) => *inner,
            _ => x,
        }
    }

    /// The piecewise node `if cond > 0 { positive } else { otherwise }`.
    pub fn select(&mut self, cond: Id, positive: Id, otherwise: Id) -> Id {
        if positive == otherwise {
            return positive;
        }
        if let Some(c) = self.as_const(cond) {
            return if c > 0.0 { positive } else { otherwise };
        }
        self.intern(Node::Select {
            cond,
            positive,
            otherwise,
        })
    }

    /// A NaN or infinite constant an expression contains, if any: a constant node, a scale
    /// factor or a `powf` exponent.
    pub fn non_finite_constant(&self, root: Id) -> Option<f64> {
        self.constant_beyond(root, f64::MAX)
    }

    /// A constant of the expression at `root` whose magnitude exceeds `limit`, or that is
    /// not finite: the largest value of the float type the code is generated in.
    pub fn constant_beyond(&self, root: Id, limit: f64) -> Option<f64> {
        let mut seen = vec![false; root.index() + 1];
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            match self.node(id) {
                Node::Const(k) | Node::Scale(k, _) | Node::Powf(_, k)
                    if !k.value().is_finite() || k.value().abs() > limit =>
                {
                    return Some(k.value());
                }
                node => node.for_each_child(|child| stack.push(child)),
            }
        }
        None
    }

    /// The leaves an expression depends on, in canonical order.
    pub fn vars_of(&self, root: Id) -> BTreeSet<Var> {
        let mut seen = vec![false; root.index() + 1];
        let mut stack = vec![root];
        let mut vars = BTreeSet::new();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            match self.node(id) {
                Node::Var(v) => {
                    vars.insert(*v);
                }
                node => node.for_each_child(|child| stack.push(child)),
            }
        }
        vars
    }
}

/// The coefficient to factor out of a sum with no constant term and at least two terms:
/// the common magnitude, negative when every term is negative. `None` when there is nothing
/// to gain, and never for a sum already in factored form (magnitudes 1, one term positive),
/// so factoring stops after one level.
fn common_coefficient(constant: f64, terms: &BTreeMap<Id, f64>) -> Option<f64> {
    if constant != 0.0 || terms.len() < 2 {
        return None;
    }
    let mut coefficients = terms.values().copied();
    let magnitude = coefficients.next()?.abs();
    if !terms.values().all(|c| c.abs() == magnitude) {
        return None;
    }
    let all_negative = terms.values().all(|&c| c < 0.0);
    match (magnitude == 1.0, all_negative) {
        (true, false) => None,
        (_, true) => Some(-magnitude),
        (false, false) => Some(magnitude),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_expressions_share_one_node() {
        let mut g = Graph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let len = g.len();
        let ab = g.mul(a, b);
        let ba = g.mul(b, a);
        assert_eq!(ab, ba);
        assert_eq!(
            g.node(ab),
            &Node::Powi(a, 2),
            "a product of a node with itself is its square"
        );
        assert_eq!(g.len(), len + 1, "and building it twice adds one node");
    }

    #[test]
    fn identities_and_like_terms_fold() {
        let mut g = Graph::new();
        let x = g.var(Var::State(0));
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(x, one), x);
        let x_zero = g.mul(x, zero);
        assert!(g.is_zero(x_zero));
        let x_minus_x = g.sub(x, x);
        assert!(g.is_zero(x_minus_x));
        let two_x = g.add(x, x);
        assert_eq!(two_x, g.scale(2.0, x));
        let y = g.var(Var::State(1));
        let xy = g.mul(x, y);
        let minus_two_x = g.scale(-2.0, x);
        let minus_two_xy = g.mul(minus_two_x, y);
        let two_xy = g.scale(2.0, xy);
        assert_eq!(
            g.node(two_xy),
            &Node::Scale(Konst::new(2.0), xy),
            "constants stay outside products"
        );
        assert_eq!(
            g.node(minus_two_xy),
            &Node::Scale(Konst::new(-1.0), two_xy),
            "-2xy is the negation of 2xy"
        );
        let back = g.neg(minus_two_xy);
        assert_eq!(back, two_xy, "negating twice folds away");
        let a = g.var(Var::State(2));
        let b = g.var(Var::State(3));
        let two_a = g.scale(2.0, a);
        let two_b = g.scale(2.0, b);
        let sum = g.add(two_a, two_b);
        let a_plus_b = g.add(a, b);
        assert_eq!(
            g.node(sum),
            &Node::Scale(Konst::new(2.0), a_plus_b),
            "a common coefficient comes out of a sum"
        );
        let x_over_x = g.div(x, x);
        assert_eq!(g.as_const(x_over_x), Some(1.0));
        let sq = g.mul(x, x);
        assert_eq!(sq, g.powi(x, 2));
    }

    #[test]
    fn partial_of_a_product_follows_the_product_rule() {
        let mut g = Graph::new();
        let x = g.var(Var::State(0));
        let s = g.call(Func::Sin, x);
        let e = g.mul(x, s); // x sin x
        let d = g.partial(e, Var::State(0));
        let c = g.call(Func::Cos, x);
        let xc = g.mul(x, c);
        let expected = g.add(s, xc);
        assert_eq!(d, expected);
    }
}
