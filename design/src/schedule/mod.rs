//! The schedule of a function body, the output every backend prints: which nodes the
//! outputs reach, how often each is used, which get a local of their own (outputs, shared
//! nodes, and expressions nested too deep), their names, each statement's code tree, and
//! the operation counts of what is printed.
//!
//! A schedule names no language: locals are names, leaves are `Var`s, and statements are
//! [`Code`] trees. The Rust printer (`emit::rust`), the run-time tape (the evaluator crate)
//! and `--stats` read the same one, so all three agree on what a function computes.

mod code;
mod cost;
pub use cost::{PER_MULTIPLICATION, cost_weights_in_words};
mod function;
mod order;

pub use code::Code;
use code::{fold, power_code};
pub use function::{Function, FunctionBody, LawParameter, Parameters, PlantFunction, ScheduleJob};

use crate::dag::{Func, Graph, Id, Node, Var};
use std::collections::{BTreeMap, BTreeSet};

/// Hands out local names that never collide with each other or with the user's names.
#[derive(Default)]
pub(crate) struct Namer {
    taken: BTreeSet<String>,
}

impl Namer {
    pub(crate) fn reserve(&mut self, name: &str) {
        self.taken.insert(name.to_owned());
    }

    pub(crate) fn fresh(&mut self, hint: &str) -> String {
        let mut name = hint.to_owned();
        while self.taken.contains(&name) {
            name.push('_');
        }
        self.taken.insert(name.clone());
        name
    }
}

/// Where a leaf's value comes from in a function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    /// Loaded from a parameter of the function into a local (`state[0]`, `self.a`).
    Loaded,
    /// A parameter of the function itself (`u`, `delta`).
    Parameter,
}

/// How a function body reads its leaves: the local each gets and where its value comes from.
pub(crate) struct LeafLocals {
    pub(crate) locals: BTreeMap<Var, (String, Source)>,
}

/// One statement of a schedule: the local it binds and what it binds it to.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub local: String,
    pub value: StepValue,
}

/// What a step computes.
#[derive(Clone, Debug, PartialEq)]
pub enum StepValue {
    /// A leaf's load from the function's parameters (`state[0]`, `self.a`, `gains[1]`): how
    /// to load it is the backend's, from the leaf and the function's [`Parameters`].
    Load(Var),
    /// A leaf that is a parameter of the function itself (`u`, `delta`): nothing to print,
    /// but a run-time evaluator must know the local stands for it.
    Parameter(Var),
    /// A node of the graph: its code, inlining single-use operands, and the bound nodes the
    /// code reads.
    Node { id: Id, code: Code, reads: Vec<Id> },
    /// An output that another output owns, or a constant: a second name for a value.
    Alias(Code),
}

/// What an output or a body costs: its operations, and their weight by the cost model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Measure {
    /// Arithmetic operations and function calls, each one.
    pub operations: usize,
    /// The same, weighed in tenths of a multiplication (a division 45, a logarithm 542, ...).
    pub cost: u64,
}

/// The schedule of one straight-line function body: every statement in order, as data. The
/// printers and the operation counts of `--stats` ([`Schedule::stats`]) both read it, so the
/// counts measure exactly what is printed; the run-time evaluator reads the same steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    steps: Vec<Step>,
    /// The leaves the body reads, in canonical order.
    leaves: Vec<Var>,
    outputs: Vec<(String, Id)>,
    /// The local that holds each output, by output name.
    output_locals: BTreeMap<String, String>,
    /// Steps printed together as one `sin_cos` call: by the index of the first, the indices
    /// of the sine's step and the cosine's.
    sin_cos: BTreeMap<usize, (usize, usize)>,
}

impl Schedule {
    /// The statements, in order: every operand is bound by an earlier one.
    pub fn steps(&self) -> &[Step] {
        &self.steps
    }

    /// The steps a printer may print as one `sin_cos` call, by the index of the first: the
    /// indices of the sine's step and the cosine's, whose code calls the two functions on
    /// one argument. (libm computes both for little more than one, and its results are the
    /// two functions' bits, so a printer that pairs them and an evaluator that calls them
    /// apart agree bit for bit; the counts keep them as the two functions they are.)
    pub fn sin_cos_pairs(&self) -> &BTreeMap<usize, (usize, usize)> {
        &self.sin_cos
    }

    /// The node steps: each node, its operation count, its cost and the bound nodes it reads.
    fn node_steps(&self) -> impl Iterator<Item = (Id, Measure, &[Id])> {
        self.steps.iter().filter_map(|step| match &step.value {
            StepValue::Node { id, code, reads } => Some((
                *id,
                Measure {
                    operations: code.operations(),
                    cost: code.cost(),
                },
                reads.as_slice(),
            )),
            _ => None,
        })
    }

    /// Operation count of each named output, counting every binding it needs once.
    pub fn stats(&self) -> Vec<(String, usize)> {
        self.measures()
            .into_iter()
            .map(|(name, measure)| (name, measure.operations))
            .collect()
    }

    /// Operation count and cost (`cost.rs`'s weights) of each named output, counting every
    /// binding it needs once.
    pub fn measures(&self) -> Vec<(String, Measure)> {
        let by_id: BTreeMap<Id, (Measure, &[Id])> = self
            .node_steps()
            .map(|(id, measure, reads)| (id, (measure, reads)))
            .collect();
        self.outputs
            .iter()
            .map(|(name, id)| {
                let mut seen = BTreeSet::new();
                let mut stack = vec![*id];
                let mut total = Measure::default();
                while let Some(next) = stack.pop() {
                    if !seen.insert(next) {
                        continue;
                    }
                    if let Some((measure, reads)) = by_id.get(&next) {
                        total.operations += measure.operations;
                        total.cost += measure.cost;
                        stack.extend(reads.iter().copied());
                    }
                }
                (name.clone(), total)
            })
            .collect()
    }

    /// Operation count of one named output, as [`Schedule::stats`] counts it; `None` for a
    /// name that is not an output of the body.
    pub fn operations_of(&self, output: &str) -> Option<usize> {
        self.stats()
            .into_iter()
            .find(|(name, _)| name == output)
            .map(|(_, operations)| operations)
    }

    /// The local that holds an output, by the output's name; `None` for a name that is not
    /// an output of the body.
    pub fn output_local(&self, name: &str) -> Option<&str> {
        self.output_locals.get(name).map(String::as_str)
    }

    /// The outputs, by name, in the order the body was built with.
    pub fn outputs(&self) -> impl Iterator<Item = &str> + '_ {
        self.outputs.iter().map(|(name, _)| name.as_str())
    }

    /// The leaves the body reads, in canonical order.
    pub fn leaves(&self) -> impl Iterator<Item = Var> + '_ {
        self.leaves.iter().copied()
    }

    /// Whether any statement has a multiply-add, `a * b + c`, which clippy's
    /// `suboptimal_flops` would flag.
    pub fn has_multiply_add(&self) -> bool {
        self.steps.iter().any(|step| match &step.value {
            StepValue::Node { code, .. } | StepValue::Alias(code) => code.has_multiply_add(),
            StepValue::Load(_) | StepValue::Parameter(_) => false,
        })
    }

    /// Operations in the whole body.
    pub fn total_operations(&self) -> usize {
        self.node_steps().map(|(_, m, _)| m.operations).sum()
    }

    /// The whole body's cost in tenths of a multiplication, by the cost model's weights (`cost.rs`).
    pub fn total_cost(&self) -> u64 {
        self.node_steps().map(|(_, m, _)| m.cost).sum()
    }
}

/// Renders the bindings of one body.
struct BodyBuilder<'g> {
    graph: &'g Graph,
    /// Bound nodes and their local names.
    bound: BTreeMap<Id, String>,
}

impl BodyBuilder<'_> {
    /// The reference to a node from inside another: its local if bound, else its inline code.
    fn operand(&self, id: Id, deps: &mut Vec<Id>) -> Code {
        if let Some(name) = self.bound.get(&id) {
            deps.push(id);
            return Code::Local(name.clone());
        }
        self.definition(id, deps)
    }

    /// The code of a node itself.
    fn definition(&self, id: Id, deps: &mut Vec<Id>) -> Code {
        match self.graph.node(id) {
            Node::Const(k) => Code::Literal(k.value()),
            Node::Var(_) => unreachable_leaf(),
            Node::Add(ops) => {
                let mut terms: Vec<(bool, Code)> =
                    ops.iter().map(|&op| self.signed_term(op, deps)).collect();
                // Lead with a positive term where there is one: `b - a` costs one operation
                // less than `-a + b`. The order of the others is kept.
                if let Some(first_positive) = terms.iter().position(|(negative, _)| !negative) {
                    let lead = terms.remove(first_positive);
                    terms.insert(0, lead);
                }
                let mut sum: Option<Code> = None;
                for (negative, term) in terms {
                    sum = Some(match (sum, negative) {
                        (None, false) => term,
                        (None, true) => Code::Neg(Box::new(term)),
                        (Some(acc), false) => Code::Add(Box::new(acc), Box::new(term)),
                        (Some(acc), true) => Code::Sub(Box::new(acc), Box::new(term)),
                    });
                }
                sum.unwrap_or(Code::Literal(0.0))
            }
            Node::Mul(ops) => self.product(ops, deps),
            Node::Scale(c, x) => {
                let x = self.operand(*x, deps);
                if c.value() == -1.0 {
                    Code::Neg(Box::new(x))
                } else {
                    Code::Mul(Box::new(Code::Literal(c.value())), Box::new(x))
                }
            }
            Node::Powi(base, k) => {
                let base_code = self.operand(*base, deps);
                let power = power_code(base_code, k.unsigned_abs());
                if *k < 0 {
                    Code::Div(Box::new(Code::Literal(1.0)), Box::new(power))
                } else {
                    power
                }
            }
            Node::Powf(base, p) => {
                let base = self.operand(*base, deps);
                Code::Powf(Box::new(base), p.value())
            }
            Node::Call(func, arg) => Code::Func(*func, Box::new(self.operand(*arg, deps))),
            Node::Held(x) => self.operand(*x, deps),
            Node::Select {
                cond,
                positive,
                otherwise,
            } => Code::Select(
                Box::new(self.operand(*cond, deps)),
                Box::new(self.operand(*positive, deps)),
                Box::new(self.operand(*otherwise, deps)),
            ),
        }
    }

    /// A term of a sum, with its sign pulled out so that it prints as a subtraction.
    fn signed_term(&self, id: Id, deps: &mut Vec<Id>) -> (bool, Code) {
        if !self.bound.contains_key(&id) {
            match self.graph.node(id) {
                Node::Const(k) if k.value() < 0.0 => return (true, Code::Literal(-k.value())),
                Node::Scale(c, x) if c.value() < 0.0 => {
                    let x = self.operand(*x, deps);
                    let magnitude = -c.value();
                    let term = if magnitude == 1.0 {
                        x
                    } else {
                        Code::Mul(Box::new(Code::Literal(magnitude)), Box::new(x))
                    };
                    return (true, term);
                }
                _ => {}
            }
        }
        (false, self.operand(id, deps))
    }

    /// A product as `a * b / (d * e)`, negative powers going to the denominator.
    fn product(&self, ops: &[Id], deps: &mut Vec<Id>) -> Code {
        let mut numerator = Vec::new();
        let mut denominator = Vec::new();
        for &op in ops {
            match self.graph.node(op) {
                Node::Powi(base, k) if *k < 0 && !self.bound.contains_key(&op) => {
                    let base = self.operand(*base, deps);
                    denominator.push(power_code(base, k.unsigned_abs()));
                }
                _ => numerator.push(self.operand(op, deps)),
            }
        }
        let code = fold(numerator, Code::Mul);
        if denominator.is_empty() {
            code
        } else {
            Code::Div(Box::new(code), Box::new(fold(denominator, Code::Mul)))
        }
    }
}

/// Leaves are always bound at the top of a body, so rendering never reaches one:
/// `Design::check_leaves` has checked that every leaf a law uses is one its function loads.
fn unreachable_leaf() -> Code {
    unreachable!("a leaf the function does not load")
}

/// The deepest a node's inline code may nest before it gets a `let` of its own. It keeps
/// every emitted expression shallow, whatever the depth of the spec's (which the limits
/// bound, but to far more), so neither rustc nor the formatter recurses deeply on generated
/// code, and long single-use expressions read as named steps.
const MAX_INLINE_DEPTH: usize = 8;

/// Whether binding a node costs nothing extra where it is used: a negation folds into a
/// subtraction and a reciprocal power into a denominator only when inlined.
fn free_to_bind(node: &Node) -> bool {
    match node {
        Node::Const(_) | Node::Var(_) => false,
        Node::Scale(c, _) => c.value() > 0.0,
        Node::Powi(_, k) => *k > 0,
        _ => true,
    }
}

/// Whether a node used more than once deserves a temporary. A negation does not: it is
/// free inside a sum, where it prints as a subtraction, and one operation elsewhere.
fn worth_binding(node: &Node) -> bool {
    match node {
        Node::Const(_) => false,
        Node::Scale(c, _) => c.value() != -1.0,
        _ => true,
    }
}

/// The sines and cosines of one argument among the reachable nodes, as (sine, cosine).
fn sin_cos_pairs(graph: &Graph, reachable: &BTreeSet<Id>) -> Vec<(Id, Id)> {
    let mut by_argument: BTreeMap<Id, (Option<Id>, Option<Id>)> = BTreeMap::new();
    for &id in reachable {
        match graph.node(id) {
            Node::Call(Func::Sin, arg) => by_argument.entry(*arg).or_default().0 = Some(id),
            Node::Call(Func::Cos, arg) => by_argument.entry(*arg).or_default().1 = Some(id),
            _ => {}
        }
    }
    by_argument
        .into_values()
        .filter_map(|pair| match pair {
            (Some(sin), Some(cos)) => Some((sin, cos)),
            _ => None,
        })
        .collect()
}

/// The pairs' steps, by the index of the first: both are steps of their nodes (pairs are
/// always bound), and their code calls the two functions on the same argument's code.
fn sin_cos_steps(steps: &[Step], pairs: &[(Id, Id)]) -> BTreeMap<usize, (usize, usize)> {
    let index: BTreeMap<Id, usize> = steps
        .iter()
        .enumerate()
        .filter_map(|(i, step)| match &step.value {
            StepValue::Node { id, .. } => Some((*id, i)),
            _ => None,
        })
        .collect();
    let index_of = |wanted: Id| index.get(&wanted).copied();
    let argument = |index: usize| match &steps[index].value {
        StepValue::Node {
            code: Code::Func(_, arg),
            ..
        } => Some(arg.as_ref()),
        _ => None,
    };
    let mut found = BTreeMap::new();
    for &(sin, cos) in pairs {
        let (Some(sin), Some(cos)) = (index_of(sin), index_of(cos)) else {
            continue;
        };
        if argument(sin).is_some() && argument(sin) == argument(cos) {
            found.insert(sin.min(cos), (sin, cos));
        }
    }
    found
}

/// Schedules a straight-line body that computes `outputs` and binds each to its name, in
/// four steps: what the outputs reach, which nodes get locals, each local's code, and each
/// output's local.
pub(crate) fn build_body(
    graph: &Graph,
    leaves: &LeafLocals,
    namer: &mut Namer,
    outputs: &[(String, Id)],
) -> Schedule {
    // 1. Reachable nodes and their use counts.
    let (reachable, uses) = reachable_and_uses(graph, outputs);
    // A sine and a cosine of one argument are bound, to be computed by one `sin_cos` call.
    let paired = sin_cos_pairs(graph, &reachable);
    // 2. Leaves bind to their locals; shared interior nodes to temporaries; outputs to
    //    their names.
    let mut steps = Vec::new();
    let mut bound: BTreeMap<Id, String> = BTreeMap::new();
    let leaves_read = bind_leaves(graph, &reachable, leaves, &mut bound, &mut steps);
    let owner = owners(graph, outputs);
    let bindings = Bindings {
        graph,
        uses: &uses,
        owner: &owner,
        in_pair: paired.iter().flat_map(|&(s, c)| [s, c]).collect(),
    };
    bindings.bind_interior(&reachable, namer, &mut bound);
    // 3. Render in id order, which is topological.
    render(graph, &reachable, &bound, &mut steps);
    // 4. Every output gets a local of its own name.
    let output_locals = name_outputs(graph, outputs, &owner, &bound, namer, &mut steps);
    let sin_cos = sin_cos_steps(&steps, &paired);
    Schedule {
        steps,
        leaves: leaves_read,
        outputs: outputs.to_vec(),
        output_locals,
        sin_cos,
    }
}

/// The nodes the outputs reach, and how often each is used (each operand slot of a
/// reachable node is a use).
fn reachable_and_uses(
    graph: &Graph,
    outputs: &[(String, Id)],
) -> (BTreeSet<Id>, BTreeMap<Id, usize>) {
    let mut reachable = BTreeSet::new();
    let mut stack: Vec<Id> = outputs.iter().map(|(_, id)| *id).collect();
    while let Some(id) = stack.pop() {
        if reachable.insert(id) {
            graph.node(id).for_each_child(|child| stack.push(child));
        }
    }
    let mut uses: BTreeMap<Id, usize> = BTreeMap::new();
    for &id in &reachable {
        graph
            .node(id)
            .for_each_child(|child| *uses.entry(child).or_insert(0) += 1);
    }
    (reachable, uses)
}

/// Binds each leaf the body reads to its local, a load step each, in the leaves' canonical
/// order (states, input, parameters, jets by order, gains, actuator constants), which reads
/// better than creation order. Returns the leaves read.
fn bind_leaves(
    graph: &Graph,
    reachable: &BTreeSet<Id>,
    leaves: &LeafLocals,
    bound: &mut BTreeMap<Id, String>,
    steps: &mut Vec<Step>,
) -> Vec<Var> {
    let mut leaf_nodes: Vec<(Var, Id)> = reachable
        .iter()
        .filter_map(|&id| match graph.node(id) {
            Node::Var(var) => Some((*var, id)),
            _ => None,
        })
        .collect();
    leaf_nodes.sort();
    for &(var, id) in &leaf_nodes {
        if let Some((local, source)) = leaves.locals.get(&var) {
            bound.insert(id, local.clone());
            let value = match source {
                Source::Loaded => StepValue::Load(var),
                Source::Parameter => StepValue::Parameter(var),
            };
            steps.push(Step {
                local: local.clone(),
                value,
            });
        }
    }
    leaf_nodes.into_iter().map(|(var, _)| var).collect()
}

/// The first output naming each interior node, which gives that node its local.
fn owners<'o>(graph: &Graph, outputs: &'o [(String, Id)]) -> BTreeMap<Id, &'o str> {
    let mut owner: BTreeMap<Id, &str> = BTreeMap::new();
    for (name, id) in outputs {
        if !matches!(graph.node(*id), Node::Var(_) | Node::Const(_)) {
            owner.entry(*id).or_insert(name.as_str());
        }
    }
    owner
}

/// What decides which interior nodes get a local of their own.
struct Bindings<'a> {
    graph: &'a Graph,
    uses: &'a BTreeMap<Id, usize>,
    owner: &'a BTreeMap<Id, &'a str>,
    /// The sines and cosines paired into one `sin_cos` call, which are always bound.
    in_pair: BTreeSet<Id>,
}

impl Bindings<'_> {
    /// Binds the outputs' nodes to their names, and to temporaries the nodes used more than
    /// once (where that is worth it), nested deeper than `MAX_INLINE_DEPTH` (where binding
    /// is free) or paired.
    fn bind_interior(
        &self,
        reachable: &BTreeSet<Id>,
        namer: &mut Namer,
        bound: &mut BTreeMap<Id, String>,
    ) {
        let mut temporary = 0usize;
        // The nesting depth of each node's code where it is used: 0 when bound.
        let mut depth: BTreeMap<Id, usize> = BTreeMap::new();
        for &id in reachable {
            let node = self.graph.node(id);
            let mut inline = 0;
            node.for_each_child(|child| {
                inline = inline.max(depth.get(&child).copied().unwrap_or(0));
            });
            let inline = inline + 1;
            if let std::collections::btree_map::Entry::Vacant(slot) = bound.entry(id) {
                if let Some(name) = self.owner.get(&id) {
                    slot.insert(namer.fresh(name));
                } else if (worth_binding(node) && self.uses.get(&id).copied().unwrap_or(0) > 1)
                    || (inline > MAX_INLINE_DEPTH && free_to_bind(node))
                    || self.in_pair.contains(&id)
                {
                    slot.insert(namer.fresh(&format!("t{temporary}")));
                    temporary += 1;
                }
            }
            let as_operand = if bound.contains_key(&id) || matches!(node, Node::Const(_)) {
                0
            } else {
                inline
            };
            depth.insert(id, as_operand);
        }
    }
}

/// A step per bound interior node, in id order (topological), its code inlining the
/// single-use nodes.
fn render(
    graph: &Graph,
    reachable: &BTreeSet<Id>,
    bound: &BTreeMap<Id, String>,
    steps: &mut Vec<Step>,
) {
    let mut builder = BodyBuilder {
        graph,
        bound: BTreeMap::new(),
    };
    for &id in reachable {
        let Some(name) = bound.get(&id).cloned() else {
            continue;
        };
        if !matches!(graph.node(id), Node::Var(_)) {
            let mut reads = Vec::new();
            let code = builder.definition(id, &mut reads);
            steps.push(Step {
                local: name.clone(),
                value: StepValue::Node { id, code, reads },
            });
        }
        builder.bound.insert(id, name);
    }
}

/// Every output's local: the node's own, or an alias of it when another output owns the
/// node or the output is a leaf or a constant. Returns the local of each output by name.
fn name_outputs(
    graph: &Graph,
    outputs: &[(String, Id)],
    owner: &BTreeMap<Id, &str>,
    bound: &BTreeMap<Id, String>,
    namer: &mut Namer,
    steps: &mut Vec<Step>,
) -> BTreeMap<String, String> {
    let mut output_locals = BTreeMap::new();
    for (name, id) in outputs {
        let local = match (owner.get(id), bound.get(id)) {
            (Some(first), Some(local)) if *first == name.as_str() => local.clone(),
            (_, local) => {
                let alias = namer.fresh(name);
                let value = match local {
                    Some(local) => Code::Local(local.clone()),
                    // Not bound, so a constant: leaves are bound to their loads.
                    None => match graph.as_const(*id) {
                        Some(value) => Code::Literal(value),
                        None => unreachable!("output `{name}` is neither bound nor a constant"),
                    },
                };
                steps.push(Step {
                    local: alias.clone(),
                    value: StepValue::Alias(value),
                });
                alias
            }
        };
        output_locals.insert(name.clone(), local);
    }
    output_locals
}
