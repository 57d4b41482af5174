//! One reciprocal for a law's divisions: 1/(d_1 ··· d_m) once, each 1/d_j from it by products.
//!
//! A law divides by every g_i (eta_i and each of its derivatives by the quotient rule), by
//! p1 (b^gamma - u^gamma) for u_c, and the barrier law by the bounds' distances. The divisors
//! depend on the leaves only and are all computed before the law needs any quotient, so
//! they are known together; a division costs several multiplications (the cost model,
//! `cost.rs`), and a divider is the one unit of a core that does not pipeline. So with
//! r = 1/(d_1 ··· d_m) and the prefix and suffix products of the d_j,
//!
//! ```text
//! 1/d_j = r · (d_1 ··· d_{j-1}) · (d_{j+1} ··· d_m)
//! ```
//!
//! which is exact in the algebraic sense: every backend (the printers, the tape, the
//! interpreter) reads the rewritten graph, so they compute the same floats as one another,
//! and the CasADi fixtures hold the values to 1e-10. [`Design::new`](crate::Design::new)
//! keeps the rewrite only where the cost model says it is cheaper.
//!
//! Only divisions that run whatever the branches do are shared: a divisor inside one branch
//! of a piecewise node (the barrier's F, h(u)'s quotient form) may vanish where the branch
//! is not taken, and computing it unconditionally could bring a division by zero the law
//! does not have. A divisor that itself divides by another candidate stays apart too, so
//! the product never hides a division it was meant to save.

use crate::dag::{Graph, Id, Node};
use std::collections::{BTreeMap, BTreeSet};

/// How many divisors a shared reciprocal takes: two, measured. With two (the paper's g_2 and
/// p1 (b^2 - u^2)) it saves a division for three multiplications and took the paper's
/// tracking law from three divisions to one; with more, the chain of prefix products runs
/// before the one division can start, and chain8's tracking law (nine divisors) measured
/// 20% slower shared, although the cost model, which counts operations and not the critical
/// path, calls it cheaper. The product of many divisors would also overflow sooner.
const SHARED_DIVISORS: usize = 2;

/// The law's roots rewritten to share one reciprocal, in `roots`' order, or `None` when it
/// has other than [`SHARED_DIVISORS`] divisions to share (or the graph reached its node
/// limit).
pub(crate) fn share_reciprocals(graph: &mut Graph, command: Id, roots: &[Id]) -> Option<Vec<Id>> {
    let divisions = shareable_divisions(graph, command);
    if divisions.len() != SHARED_DIVISORS {
        return None;
    }
    let divisors: Vec<Id> = divisions.iter().map(|&(_, d)| d).collect();
    let inverses = inverses(graph, &divisors);
    let replace: BTreeMap<Id, Id> = divisions
        .iter()
        .map(|&(division, _)| division)
        .zip(inverses)
        .collect();
    let rewritten = substitute(graph, roots, &replace);
    (!graph.over_limit()).then_some(rewritten)
}

/// The `Powi(d, -1)` nodes the command evaluates whatever its branches do, each with its
/// divisor d, in id order; a divisor that reaches another candidate division is left out.
fn shareable_divisions(graph: &Graph, command: Id) -> Vec<(Id, Id)> {
    // The nodes evaluated unconditionally: a select's condition, never its branches.
    let mut unconditional = BTreeSet::new();
    let mut stack = vec![command];
    while let Some(id) = stack.pop() {
        if !unconditional.insert(id) {
            continue;
        }
        match graph.node(id) {
            Node::Select { cond, .. } => stack.push(*cond),
            node => node.for_each_child(|child| stack.push(child)),
        }
    }
    let candidates: Vec<(Id, Id)> = unconditional
        .iter()
        .filter_map(|&id| match graph.node(id) {
            Node::Powi(divisor, -1) => Some((id, *divisor)),
            _ => None,
        })
        .collect();
    let candidate_ids: BTreeSet<Id> = candidates.iter().map(|&(id, _)| id).collect();
    candidates
        .into_iter()
        .filter(|&(_, divisor)| !reaches_any(graph, divisor, &candidate_ids))
        .collect()
}

/// Whether any node of `targets` is `root` or below it.
fn reaches_any(graph: &Graph, root: Id, targets: &BTreeSet<Id>) -> bool {
    let mut seen = BTreeSet::new();
    let mut stack = vec![root];
    while let Some(id) = stack.pop() {
        if targets.contains(&id) {
            return true;
        }
        if seen.insert(id) {
            graph.node(id).for_each_child(|child| stack.push(child));
        }
    }
    false
}

/// 1/d_j for every divisor, from one reciprocal of their product and the prefix and suffix
/// products: 4m - 5 multiplications and one division for m >= 2 divisors.
fn inverses(graph: &mut Graph, divisors: &[Id]) -> Vec<Id> {
    let m = divisors.len();
    debug_assert!(m >= 2, "sharing needs two divisors");
    // prefix[j] = d_0 ··· d_j, suffix[j] = d_j ··· d_{m-1}.
    let mut prefix = Vec::with_capacity(m);
    prefix.push(divisors[0]);
    for &d in &divisors[1..] {
        let last = prefix[prefix.len() - 1];
        prefix.push(graph.mul(last, d));
    }
    let mut suffix = vec![divisors[m - 1]; m];
    for j in (1..m - 1).rev() {
        suffix[j] = graph.mul(divisors[j], suffix[j + 1]);
    }
    let reciprocal = graph.powi(prefix[m - 1], -1);
    (0..m)
        .map(|j| {
            let others = match (j.checked_sub(1), (j + 1 < m).then_some(j + 1)) {
                (Some(before), Some(after)) => graph.mul(prefix[before], suffix[after]),
                (Some(before), None) => prefix[before],
                (None, Some(after)) => suffix[after],
                // m >= 2, so every divisor has another before or after it.
                (None, None) => graph.constant(1.0),
            };
            graph.mul(reciprocal, others)
        })
        .collect()
}

/// `roots` with every node of `replace` replaced, the nodes above them rebuilt through the
/// simplifying constructors, in id order (children first), so each is rebuilt once.
fn substitute(graph: &mut Graph, roots: &[Id], replace: &BTreeMap<Id, Id>) -> Vec<Id> {
    let mut cone = BTreeSet::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        if cone.insert(id) {
            graph.node(id).for_each_child(|child| stack.push(child));
        }
    }
    let mut rewritten: BTreeMap<Id, Id> = BTreeMap::new();
    for id in cone {
        let new = match replace.get(&id) {
            Some(&replacement) => replacement,
            None => {
                let node = graph.node(id);
                let mapped =
                    node.map_children(|child| rewritten.get(&child).copied().unwrap_or(child));
                if mapped == *node {
                    id
                } else {
                    graph.rebuild(mapped)
                }
            }
        };
        rewritten.insert(id, new);
    }
    roots
        .iter()
        .map(|root| rewritten.get(root).copied().unwrap_or(*root))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dag::Var;

    /// a/x + b/y shares 1/(x y): one reciprocal, and the quotients are a (r y) and b (r x).
    #[test]
    fn two_divisions_share_one_reciprocal() {
        let mut g = Graph::new();
        let (a, b) = (g.var(Var::State(0)), g.var(Var::State(1)));
        let (x, y) = (g.var(Var::Param(0)), g.var(Var::Param(1)));
        let qa = g.div(a, x);
        let qb = g.div(b, y);
        let sum = g.add(qa, qb);
        let shared = share_reciprocals(&mut g, sum, &[sum]).expect("two divisions");
        let r = {
            let xy = g.mul(x, y);
            g.powi(xy, -1)
        };
        let ry = g.mul(r, y);
        let rx = g.mul(r, x);
        let qa_shared = g.mul(a, ry);
        let qb_shared = g.mul(b, rx);
        let expected = g.add(qa_shared, qb_shared);
        assert_eq!(shared, vec![expected]);
    }

    /// A division inside one branch of a select is not shared: its divisor may vanish where
    /// the branch is not taken.
    #[test]
    fn a_division_inside_a_branch_stays_apart() {
        let mut g = Graph::new();
        let (a, x, y) = (
            g.var(Var::State(0)),
            g.var(Var::Param(0)),
            g.var(Var::Param(1)),
        );
        let qx = g.div(a, x);
        let qy = g.div(a, y);
        let branch = g.select(a, qy, a);
        let root = g.add(qx, branch);
        assert_eq!(share_reciprocals(&mut g, root, &[root]), None);
    }

    /// The inverses are 1/d_j: checked by value for four divisors at a point.
    #[test]
    fn prefix_and_suffix_products_give_each_inverse() {
        let mut g = Graph::new();
        let divisors: Vec<Id> = (0..4).map(|i| g.var(Var::Param(i))).collect();
        let inverses = inverses(&mut g, &divisors);
        let values = [2.0, -3.0, 0.5, 7.0];
        for (j, &inverse) in inverses.iter().enumerate() {
            let value = evaluate(&g, inverse, &values);
            assert!((value * values[j] - 1.0).abs() < 1e-15, "1/d_{j} = {value}");
        }
    }

    /// A tiny evaluator of parameters, products and powers, for the test above.
    fn evaluate(g: &Graph, id: Id, params: &[f64]) -> f64 {
        match g.node(id) {
            Node::Var(Var::Param(i)) => params[*i],
            Node::Mul(ops) => ops.iter().map(|&op| evaluate(g, op, params)).product(),
            Node::Powi(base, k) => evaluate(g, *base, params).powi(*k),
            node => panic!("not in this test: {node:?}"),
        }
    }
}
