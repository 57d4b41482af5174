//! Rust emission: the DAG as straight-line code with shared subexpressions bound once.
//!
//! The pipeline, for one function body:
//! 1. collect the nodes the outputs reach and count how often each is used;
//! 2. bind as a `let` every output and every non-leaf node used more than once (the CSE);
//! 3. render each binding as a small `Code` tree, inlining single-use nodes;
//! 4. print the trees with the parentheses precedence needs, and count their operations.
//!
//! Operation counts come from the same `Code` trees that are printed, so `--stats`
//! measures the emitted code and not an estimate of it.

use crate::dag::{ActuatorConst, Graph, Id, Node, Var};
use crate::design::{Design, Signals};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::{BTreeMap, BTreeSet};

/// A rendered expression, one step above tokens.
#[derive(Clone, Debug)]
enum Code {
    Local(Ident),
    Literal(f64),
    Add(Box<Code>, Box<Code>),
    Sub(Box<Code>, Box<Code>),
    Mul(Box<Code>, Box<Code>),
    Div(Box<Code>, Box<Code>),
    Neg(Box<Code>),
    Call(&'static str, Vec<Code>, Option<TokenStream>),
    Select(Box<Code>, Box<Code>, Box<Code>),
}

impl Code {
    /// Arithmetic operations and function calls; loads and constants are free.
    fn operations(&self) -> usize {
        match self {
            Code::Local(_) | Code::Literal(_) => 0,
            Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) | Code::Div(a, b) => {
                1 + a.operations() + b.operations()
            }
            Code::Neg(a) => 1 + a.operations(),
            Code::Call(_, args, _) => 1 + args.iter().map(Code::operations).sum::<usize>(),
            // The comparison counts; only one branch runs, but both are counted, as written.
            Code::Select(c, a, b) => 1 + c.operations() + a.operations() + b.operations(),
        }
    }

    /// Binding strength: higher binds tighter.
    fn precedence(&self) -> u8 {
        match self {
            Code::Select(..) => 0,
            Code::Add(..) | Code::Sub(..) => 1,
            Code::Mul(..) | Code::Div(..) => 2,
            Code::Neg(_) => 3,
            Code::Literal(v) if *v < 0.0 => 3,
            Code::Local(_) | Code::Literal(_) | Code::Call(..) => 4,
        }
    }

    fn tokens(&self) -> TokenStream {
        match self {
            Code::Local(ident) => quote!(#ident),
            Code::Literal(v) => literal(*v),
            Code::Add(a, b) => binary(a, quote!(+), b, 1),
            Code::Sub(a, b) => binary(a, quote!(-), b, 1),
            Code::Mul(a, b) => binary(a, quote!(*), b, 2),
            Code::Div(a, b) => binary(a, quote!(/), b, 2),
            Code::Neg(a) => {
                let inner = wrap(a, a.precedence() <= 3);
                quote!(-#inner)
            }
            Code::Call(name, args, extra) => {
                let name = format_ident!("{}", name);
                let args = args.iter().map(Code::tokens);
                match extra {
                    Some(extra) => quote!(math::#name(#(#args,)* #extra)),
                    None => quote!(math::#name(#(#args),*)),
                }
            }
            Code::Select(c, a, b) => {
                let (c, a, b) = (wrap(c, c.precedence() == 0), a.tokens(), b.tokens());
                quote!(if #c > 0.0 { #a } else { #b })
            }
        }
    }
}

fn wrap(code: &Code, parenthesize: bool) -> TokenStream {
    let tokens = code.tokens();
    if parenthesize {
        quote!((#tokens))
    } else {
        tokens
    }
}

/// Left-associative binary operators: the right operand needs parentheses at equal precedence.
fn binary(a: &Code, op: TokenStream, b: &Code, level: u8) -> TokenStream {
    let a = wrap(a, a.precedence() < level);
    let b = wrap(b, b.precedence() <= level);
    quote!(#a #op #b)
}

/// A finite constant. Lowering rejects right-hand sides with non-finite constants, the
/// validator non-finite parameter values, and `Design::check_leaves` every law and plant
/// function that would hold one, so no other value reaches here.
fn literal(v: f64) -> TokenStream {
    debug_assert!(v.is_finite(), "non-finite literal {v}");
    let magnitude = Literal::f64_unsuffixed(v.abs());
    if v < 0.0 {
        quote!(-#magnitude)
    } else {
        quote!(#magnitude)
    }
}

/// Hands out local names that never collide with each other or with the user's names.
#[derive(Default)]
struct Namer {
    taken: BTreeSet<String>,
}

impl Namer {
    fn reserve(&mut self, name: &str) {
        self.taken.insert(name.to_owned());
    }

    fn fresh(&mut self, hint: &str) -> Ident {
        let mut name = hint.to_owned();
        while self.taken.contains(&name) {
            name.push('_');
        }
        self.taken.insert(name.clone());
        Ident::new(&name, Span::call_site())
    }
}

/// How a function body reads its leaves: the local each gets and the expression that loads it.
/// A load of `None` means the local is already a parameter of the function.
struct LeafLoads {
    locals: BTreeMap<Var, (Ident, Option<TokenStream>)>,
}

/// A straight-line function body.
pub struct Body {
    pub tokens: TokenStream,
    /// Each binding: its node, its operation count, and the bindings it reads.
    lets: Vec<(Id, usize, Vec<Id>)>,
    outputs: Vec<(String, Id)>,
    /// The local that holds each output, by output name.
    output_idents: BTreeMap<String, Ident>,
}

impl Body {
    /// Operation count of each named output, counting every binding it needs once.
    pub fn stats(&self) -> Vec<(String, usize)> {
        let by_id: BTreeMap<Id, (usize, &Vec<Id>)> = self
            .lets
            .iter()
            .map(|(id, ops, deps)| (*id, (*ops, deps)))
            .collect();
        self.outputs
            .iter()
            .map(|(name, id)| {
                let mut seen = BTreeSet::new();
                let mut stack = vec![*id];
                let mut total = 0;
                while let Some(next) = stack.pop() {
                    if !seen.insert(next) {
                        continue;
                    }
                    if let Some((ops, deps)) = by_id.get(&next) {
                        total += ops;
                        stack.extend(deps.iter().copied());
                    }
                }
                (name.clone(), total)
            })
            .collect()
    }

    /// The local holding an output. Every name asked for is one of the outputs the body was
    /// built with (the same tables name both), so a miss is a bug in this module.
    fn output(&self, name: &str) -> TokenStream {
        match self.output_idents.get(name) {
            Some(ident) => quote!(#ident),
            None => unreachable!("`{name}` is not an output of this body"),
        }
    }

    /// Operations in the whole body.
    pub fn total_operations(&self) -> usize {
        self.lets.iter().map(|(_, ops, _)| ops).sum()
    }
}

/// Renders the bindings of one body.
struct BodyBuilder<'g> {
    graph: &'g Graph,
    /// Bound nodes and their local names.
    bound: BTreeMap<Id, Ident>,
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
                Code::Call("powf", vec![base, Code::Literal(p.value())], None)
            }
            Node::Call(func, arg) => Code::Call(func.name(), vec![self.operand(*arg, deps)], None),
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

fn fold(items: Vec<Code>, op: fn(Box<Code>, Box<Code>) -> Code) -> Code {
    let mut iter = items.into_iter();
    let first = iter.next().unwrap_or(Code::Literal(1.0));
    iter.fold(first, |acc, next| op(Box::new(acc), Box::new(next)))
}

/// `base^k` for k >= 1: the base itself for k = 1, else a `powi` call. The DAG keeps |k|
/// within `dag::MAX_NODE_EXPONENT`, far inside i32, so the conversion never saturates.
fn power_code(base: Code, k: u32) -> Code {
    if k == 1 {
        base
    } else {
        let k = Literal::i32_unsuffixed(i32::try_from(k).unwrap_or(i32::MAX));
        Code::Call("powi", vec![base], Some(quote!(#k)))
    }
}

/// The deepest a node's inline code may nest before it gets a `let` of its own. It keeps
/// every emitted expression shallow, whatever the depth of the spec's (which the limits
/// bound, but to far more), so neither rustc nor the formatter recurses deeply on generated
/// code, and long single-use expressions read as named steps.
const MAX_INLINE_DEPTH: usize = 24;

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

/// Builds a straight-line body that computes `outputs` and binds each to its name.
fn build_body(
    graph: &Graph,
    leaves: &LeafLoads,
    namer: &mut Namer,
    outputs: &[(String, Id)],
) -> Body {
    // 1. Reachable nodes and their use counts (each operand slot of a reachable node is a use).
    let mut reachable = BTreeSet::new();
    let mut stack: Vec<Id> = outputs.iter().map(|(_, id)| *id).collect();
    while let Some(id) = stack.pop() {
        if reachable.insert(id) {
            graph.node(id).map_children(|child| stack.push(child));
        }
    }
    let mut uses: BTreeMap<Id, usize> = BTreeMap::new();
    for &id in &reachable {
        graph
            .node(id)
            .map_children(|child| *uses.entry(child).or_insert(0) += 1);
    }

    // 2. Leaves bind to their locals; shared interior nodes to temporaries; outputs to their names.
    let mut bound: BTreeMap<Id, Ident> = BTreeMap::new();
    let mut statements = Vec::new();
    // Loads go in the leaves' canonical order (states, input, parameters, jets by order,
    // gains, actuator constants), which reads better than creation order.
    let mut leaf_nodes: Vec<(Var, Id)> = reachable
        .iter()
        .filter_map(|&id| match graph.node(id) {
            Node::Var(var) => Some((*var, id)),
            _ => None,
        })
        .collect();
    leaf_nodes.sort();
    for (var, id) in leaf_nodes {
        if let Some((ident, load)) = leaves.locals.get(&var) {
            bound.insert(id, ident.clone());
            if let Some(load) = load {
                statements.push(quote!(let #ident = #load;));
            }
        }
    }
    // The first output naming an interior node gives that node its local.
    let mut owner: BTreeMap<Id, &str> = BTreeMap::new();
    for (name, id) in outputs {
        if !matches!(graph.node(*id), Node::Var(_) | Node::Const(_)) {
            owner.entry(*id).or_insert(name.as_str());
        }
    }
    let mut temporary = 0usize;
    // The nesting depth of each node's code where it is used: 0 when bound.
    let mut depth: BTreeMap<Id, usize> = BTreeMap::new();
    for &id in &reachable {
        let node = graph.node(id);
        let mut inline = 0;
        node.map_children(|child| inline = inline.max(depth.get(&child).copied().unwrap_or(0)));
        let inline = inline + 1;
        if let std::collections::btree_map::Entry::Vacant(slot) = bound.entry(id) {
            if let Some(name) = owner.get(&id) {
                slot.insert(namer.fresh(name));
            } else if (worth_binding(node) && uses.get(&id).copied().unwrap_or(0) > 1)
                || (inline > MAX_INLINE_DEPTH && free_to_bind(node))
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

    // 3. Render in id order, which is topological.
    let mut builder = BodyBuilder {
        graph,
        bound: BTreeMap::new(),
    };
    let mut lets = Vec::new();
    for &id in &reachable {
        let Some(name) = bound.get(&id).cloned() else {
            continue;
        };
        if !matches!(graph.node(id), Node::Var(_)) {
            let mut deps = Vec::new();
            let code = builder.definition(id, &mut deps);
            lets.push((id, code.operations(), deps));
            let tokens = code.tokens();
            statements.push(quote!(let #name = #tokens;));
        }
        builder.bound.insert(id, name);
    }

    // 4. Every output gets a local of its own name: the node's local, or an alias of it
    //    when another output owns the node or the output is a leaf or a constant.
    let mut output_idents = BTreeMap::new();
    for (name, id) in outputs {
        let ident = match (owner.get(id), bound.get(id)) {
            (Some(first), Some(local)) if *first == name.as_str() => local.clone(),
            (_, local) => {
                let alias = namer.fresh(name);
                let value = match local {
                    Some(local) => quote!(#local),
                    // Not bound, so a constant: leaves are bound to their loads.
                    None => match graph.as_const(*id) {
                        Some(value) => literal(value),
                        None => unreachable!("output `{name}` is neither bound nor a constant"),
                    },
                };
                statements.push(quote!(let #alias = #value;));
                alias
            }
        };
        output_idents.insert(name.clone(), ident);
    }
    Body {
        tokens: quote!(#(#statements)*),
        lets,
        outputs: outputs.to_vec(),
        output_idents,
    }
}

/// The lints a generated function allows, each for a reason that holds for straight-line
/// math written by a generator and not for code a person writes:
/// - `unused_variables`: a function loads every leaf its signature provides, and a plant may
///   not use them all (a law without delta, a plant whose drift ignores u);
/// - `clippy::too_many_arguments` (the constrained law only): its signature is the trait's;
/// - `clippy::suboptimal_flops`: `a * b + c` stays unfused on purpose. `mul_add` is an FMA
///   instruction only where the target has FMA; on the default x86-64 target it is a call,
///   measured 2.9 times slower on a chain of 32 (`cargo bench --bench laws -- multiply-add`),
///   and it would round differently from the interpreter and the CasADi fixtures.
///
/// `extra` are the lints only some functions need.
fn generated_code_allows(extra: TokenStream) -> TokenStream {
    quote!(#[allow(#extra, clippy::suboptimal_flops)])
}

/// The float type, by its full path: generated code never names a type a user's scope could
/// shadow (`type f64 = f32;` beside the plant must not change the law).
fn float_type() -> TokenStream {
    quote!(::core::primitive::f64)
}

/// The path of the runtime crate as generated code sees it, through the facade.
fn runtime_path() -> TokenStream {
    quote!(::backstep::runtime)
}

/// Names for one generated function: the user's names are reserved first, so nothing
/// generated can shadow a state, a parameter or the input.
struct FunctionScope {
    namer: Namer,
    leaves: LeafLoads,
    state: Ident,
}

impl FunctionScope {
    fn new(design: &Design) -> FunctionScope {
        let model = &design.model;
        let mut namer = Namer::default();
        for name in model
            .states
            .iter()
            .chain(model.params.iter().map(|p| &p.name))
            .chain([&model.input])
        {
            namer.reserve(&name.to_string());
        }
        let state = namer.fresh("state");
        let mut locals = BTreeMap::new();
        for (i, s) in model.states.iter().enumerate() {
            let index = Literal::usize_unsuffixed(i);
            locals.insert(Var::State(i), (s.clone(), Some(quote!(#state[#index]))));
        }
        for (i, p) in model.params.iter().enumerate() {
            let field = &p.name;
            locals.insert(Var::Param(i), (p.name.clone(), Some(quote!(self.#field))));
        }
        locals.insert(Var::Input, (model.input.clone(), None));
        FunctionScope {
            namer,
            leaves: LeafLoads { locals },
            state,
        }
    }

    /// Adds the law's leaves: the jet, the gains and the actuator constants.
    fn with_law_inputs(mut self, design: &Design) -> (FunctionScope, LawParams) {
        let jet = self.namer.fresh("yd");
        let gains = self.namer.fresh("gains");
        let actuator = self.namer.fresh("actuator");
        self.add_jet(design, &jet, "yd", Var::Ref);
        for i in 0..design.gain_count() {
            let local = self.namer.fresh(&format!("k_{}", i + 1));
            let index = Literal::usize_unsuffixed(i);
            self.leaves
                .locals
                .insert(Var::Gain(i), (local, Some(quote!(#gains[#index]))));
        }
        for (constant, name, field) in [
            (ActuatorConst::P1, "p1", quote!(p1)),
            (ActuatorConst::P2, "p2", quote!(p2)),
            (ActuatorConst::UMin, "u_min", quote!(u_min)),
            (ActuatorConst::UMax, "u_max", quote!(u_max)),
        ] {
            let local = self.namer.fresh(name);
            self.leaves.locals.insert(
                Var::Actuator(constant),
                (local, Some(quote!(#actuator.#field))),
            );
        }
        (
            self,
            LawParams {
                jet,
                gains,
                actuator,
                lower: None,
                upper: None,
                delta: None,
            },
        )
    }

    /// Adds the barrier law's leaves too: the bounds' jets and delta.
    fn with_constrained_inputs(self, design: &Design) -> (FunctionScope, LawParams) {
        let (mut scope, mut params) = self.with_law_inputs(design);
        let lower = scope.namer.fresh("y_lo");
        let upper = scope.namer.fresh("y_hi");
        let delta = scope.namer.fresh("delta");
        scope.add_jet(design, &lower, "lo", Var::Lower);
        scope.add_jet(design, &upper, "hi", Var::Upper);
        scope
            .leaves
            .locals
            .insert(Var::Delta, (delta.clone(), None));
        params.lower = Some(lower);
        params.upper = Some(upper);
        params.delta = Some(delta);
        (scope, params)
    }

    /// Loads of a jet's entries into locals `prefix_0`, `prefix_1`, …
    fn add_jet(&mut self, design: &Design, array: &Ident, prefix: &str, var: fn(usize) -> Var) {
        for k in 0..design.jet_len() {
            let local = self.namer.fresh(&format!("{prefix}_{k}"));
            let index = Literal::usize_unsuffixed(k);
            self.leaves
                .locals
                .insert(var(k), (local, Some(quote!(#array[#index]))));
        }
    }

    fn body(&mut self, graph: &Graph, outputs: &[(String, Id)]) -> Body {
        build_body(graph, &self.leaves, &mut self.namer, outputs)
    }
}

/// The parameter names of a law function.
struct LawParams {
    jet: Ident,
    gains: Ident,
    actuator: Ident,
    lower: Option<Ident>,
    upper: Option<Ident>,
    delta: Option<Ident>,
}

/// The names of a signal vector's entries: `phi_1`, `phi_2`, …
fn indexed(prefix: &str, ids: &[Id]) -> Vec<(String, Id)> {
    ids.iter()
        .enumerate()
        .map(|(i, id)| (format!("{prefix}_{}", i + 1), *id))
        .collect()
}

/// A law's outputs, in the order `--stats` reports them; `lyapunov` names V (or W).
pub fn signal_names(signals: &Signals, lyapunov: &str) -> Vec<(String, Id)> {
    let mut outputs = indexed("phi", &signals.phi);
    outputs.extend(indexed("eta", &signals.eta));
    outputs.extend(indexed("eta_dot", &signals.eta_dot));
    outputs.extend([
        ("rho".to_owned(), signals.rho),
        ("h".to_owned(), signals.h),
        ("u_c".to_owned(), signals.uc),
        (lyapunov.to_owned(), signals.v),
        (format!("{lyapunov}_dot"), signals.v_dot),
    ]);
    outputs
}

/// The barrier law's outputs: the common ones, then its own.
pub fn constrained_names(design: &Design) -> Vec<(String, Id)> {
    let b = &design.barrier;
    let mut outputs = signal_names(&design.constrained, "w");
    outputs.extend([
        ("zeta".to_owned(), b.zeta),
        ("alpha".to_owned(), b.alpha),
        ("beta".to_owned(), b.beta),
        ("kbar".to_owned(), b.kbar),
        ("margin_upper".to_owned(), b.margin_upper),
        ("margin_lower".to_owned(), b.margin_lower),
    ]);
    outputs
}

/// A vector constructor from named outputs of a body.
fn vector(body: &Body, names: &[String]) -> TokenStream {
    let rt = runtime_path();
    let entries = names.iter().map(|name| body.output(name));
    quote!(#rt::nalgebra::SVector::from([#(#entries),*]))
}

/// `impl Plant<N>`: the order, the names, f, g and the vector field.
fn plant_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float = float_type();
    let model = &design.model;
    let name = &model.name;
    let n = Literal::usize_unsuffixed(model.order());
    let state_names = model.states.iter().map(|s| s.to_string());
    let input_name = model.input.to_string();
    let gamma = literal(model.gamma);
    let barrier_order = Literal::u32_unsuffixed(model.barrier_order);

    let mut functions = Vec::new();
    for (fn_name, prefix, ids, takes_input, doc) in [
        (
            "drift",
            "f",
            &model.f,
            false,
            " f_i(x): the drift of each state.",
        ),
        (
            "input_gain",
            "g",
            &model.g,
            false,
            " g_i(x): the gain of x_{i+1} (of u for i = n) in each state.",
        ),
        (
            "vector_field",
            "dx",
            &model.rhs,
            true,
            " x' = f(x) + g(x) x_{i+1}, with x_{n+1} = u.",
        ),
    ] {
        let mut scope = FunctionScope::new(design);
        let outputs = indexed(prefix, ids);
        let body = scope.body(&model.graph, &outputs);
        let names: Vec<String> = outputs.iter().map(|(n, _)| n.clone()).collect();
        let result = vector(&body, &names);
        let statements = &body.tokens;
        let fn_ident = format_ident!("{}", fn_name);
        let state = &scope.state;
        let input = &model.input;
        let input_param = if takes_input {
            quote!(, #input: #float)
        } else {
            quote!()
        };
        let allow = generated_code_allows(quote!(unused_variables));
        functions.push(quote! {
            #[doc = #doc]
            #allow
            fn #fn_ident(&self, #state: &#rt::nalgebra::SVector<#float, #n> #input_param) -> #rt::nalgebra::SVector<#float, #n> {
                use #rt::math;
                #statements
                #result
            }
        });
    }
    quote! {
        #[automatically_derived]
        impl #rt::Plant<#n> for #name {
            const STATE_NAMES: [&'static str; #n] = [#(#state_names),*];
            const INPUT_NAME: &'static str = #input_name;
            const GAMMA: #float = #gamma;
            const BARRIER_ORDER: u32 = #barrier_order;
            #(#functions)*
        }
    }
}

/// Which law a body computes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Tracking,
    Constrained,
}

/// A law's function body, with the names of the function's parameters and its sizes.
struct LawBody {
    scope: FunctionScope,
    params: LawParams,
    body: Body,
    /// N, N + 2 and N + 1 as literals: the order, the jets' length, the number of gains.
    sizes: [Literal; 3],
}

fn law_body(design: &Design, mode: Mode) -> LawBody {
    let scope = FunctionScope::new(design);
    let (mut scope, params) = match mode {
        Mode::Tracking => scope.with_law_inputs(design),
        Mode::Constrained => scope.with_constrained_inputs(design),
    };
    let outputs = match mode {
        Mode::Tracking => signal_names(&design.tracking, "v"),
        Mode::Constrained => constrained_names(design),
    };
    let body = scope.body(&design.model.graph, &outputs);
    let sizes = [design.model.order(), design.jet_len(), design.gain_count()]
        .map(Literal::usize_unsuffixed);
    LawBody {
        scope,
        params,
        body,
        sizes,
    }
}

/// The tracking law's body, with its statistics.
pub fn tracking_body(design: &Design) -> Body {
    law_body(design, Mode::Tracking).body
}

/// The constrained law's body, with its statistics.
pub fn constrained_body(design: &Design) -> Body {
    law_body(design, Mode::Constrained).body
}

/// The vectors phi, eta, eta' of a body, as constructor expressions.
fn signal_vectors(design: &Design, body: &Body) -> [TokenStream; 3] {
    let names = |prefix: &str| {
        (1..=design.model.order())
            .map(|i| format!("{prefix}_{i}"))
            .collect::<Vec<_>>()
    };
    [
        vector(body, &names("phi")),
        vector(body, &names("eta")),
        vector(body, &names("eta_dot")),
    ]
}

/// `impl TrackingLaw<N>`.
fn tracking_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float = float_type();
    let model = &design.model;
    let name = &model.name;
    let LawBody {
        scope,
        params,
        body,
        sizes: [n, jet_len, gain_count],
    } = law_body(design, Mode::Tracking);
    let LawParams {
        jet,
        gains,
        actuator,
        ..
    } = params;
    let [phi, eta, eta_dot] = signal_vectors(design, &body);
    let [rho, h, u_c, v, v_dot] = ["rho", "h", "u_c", "v", "v_dot"].map(|s| body.output(s));
    let statements = &body.tokens;
    let state = &scope.state;
    let input = &model.input;
    let allow = generated_code_allows(quote!(unused_variables));
    quote! {
        #[automatically_derived]
        impl #rt::TrackingLaw<#n> for #name {
            type Jet = [#float; #jet_len];
            type Gains = [#float; #gain_count];

            #allow
            fn tracking(
                &self,
                #state: &#rt::nalgebra::SVector<#float, #n>,
                #input: #float,
                #jet: &[#float; #jet_len],
                #gains: &[#float; #gain_count],
                #actuator: &#rt::ActuatorParams,
            ) -> #rt::TrackingSignals<#n> {
                use #rt::math;
                #statements
                #rt::TrackingSignals {
                    phi: #phi,
                    eta: #eta,
                    eta_dot: #eta_dot,
                    rho: #rho,
                    h: #h,
                    uc: #u_c,
                    v: #v,
                    v_dot: #v_dot,
                }
            }
        }
    }
}

/// `impl ConstrainedLaw<N>`: the barrier design.
fn constrained_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float = float_type();
    let model = &design.model;
    let name = &model.name;
    let LawBody {
        scope,
        params,
        body,
        sizes: [n, jet_len, gain_count],
    } = law_body(design, Mode::Constrained);
    let LawParams {
        jet,
        gains,
        actuator,
        lower,
        upper,
        delta,
    } = params;
    let [phi, eta, eta_dot] = signal_vectors(design, &body);
    let [
        rho,
        h,
        u_c,
        w,
        w_dot,
        zeta,
        alpha,
        beta,
        kbar,
        margin_upper,
        margin_lower,
    ] = [
        "rho",
        "h",
        "u_c",
        "w",
        "w_dot",
        "zeta",
        "alpha",
        "beta",
        "kbar",
        "margin_upper",
        "margin_lower",
    ]
    .map(|s| body.output(s));
    let statements = &body.tokens;
    let state = &scope.state;
    let input = &model.input;
    let condition = if design.barrier_order_meets_paper_condition() {
        format!(
            " Here r = {} and n = {}, so the paper's condition 2r >= n holds.",
            model.barrier_order,
            model.order()
        )
    } else {
        format!(
            " Here r = {} and n = {}: the paper's condition 2r >= n does not hold. The law and its W' identity are still exact; the paper's proof of boundedness assumes 2r >= n.",
            model.barrier_order,
            model.order()
        )
    };
    let allow = generated_code_allows(quote!(unused_variables, clippy::too_many_arguments));
    quote! {
        #[automatically_derived]
        impl #rt::ConstrainedLaw<#n> for #name {
            #[doc = #condition]
            #allow
            fn constrained(
                &self,
                #state: &#rt::nalgebra::SVector<#float, #n>,
                #input: #float,
                #jet: &[#float; #jet_len],
                #lower: &[#float; #jet_len],
                #upper: &[#float; #jet_len],
                #gains: &[#float; #gain_count],
                #delta: #float,
                #actuator: &#rt::ActuatorParams,
            ) -> #rt::ConstrainedSignals<#n> {
                use #rt::math;
                #statements
                #rt::ConstrainedSignals {
                    phi: #phi,
                    eta: #eta,
                    eta_dot: #eta_dot,
                    rho: #rho,
                    h: #h,
                    uc: #u_c,
                    w: #w,
                    w_dot: #w_dot,
                    zeta: #zeta,
                    alpha: #alpha,
                    beta: #beta,
                    kbar: #kbar,
                    margin_upper: #margin_upper,
                    margin_lower: #margin_lower,
                }
            }
        }
    }
}

/// Everything the attribute adds beside the struct.
pub fn impls(design: &Design) -> TokenStream {
    let plant = plant_impl(design);
    let tracking = tracking_impl(design);
    let constrained = constrained_impl(design);
    let defaults = design.model.defaults_const.then(|| {
        let name = &design.model.name;
        let fields = field_defaults(design);
        quote! {
            impl #name {
                /// The parameter values of the spec file.
                pub const SPEC_DEFAULTS: Self = Self { #(#fields,)* };
            }
        }
    });
    quote!(#plant #tracking #constrained #defaults)
}

/// `name: value` for every parameter with a default. Spec files give every parameter one
/// (the only plants with `SPEC_DEFAULTS` and the only ones `backstep expand` prints).
fn field_defaults(design: &Design) -> Vec<TokenStream> {
    design
        .model
        .params
        .iter()
        .filter_map(|p| {
            let field = &p.name;
            let value = literal(p.default?);
            Some(quote!(#field: #value))
        })
        .collect()
}

/// A standalone file for `backstep expand`: the struct with the spec's defaults, then the impls.
pub fn standalone(design: &Design) -> TokenStream {
    let model = &design.model;
    let name = &model.name;
    let fields = model.params.iter().map(|p| &p.name);
    let defaults = field_defaults(design);
    let impls = impls(design);
    quote! {
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct #name {
            #(pub #fields: f64,)*
        }
        impl Default for #name {
            fn default() -> Self {
                Self { #(#defaults,)* }
            }
        }
        #impls
    }
}

/// What the fallback expansion needs of a spec that has errors: its name, its states and its
/// input, when enough of it parsed to know them.
pub struct FallbackShape {
    pub name: Ident,
    pub states: Vec<String>,
    pub input: String,
}

/// The trait impls of a plant whose spec has errors, with bodies that never run (the crate
/// does not compile, for the spec's own errors). They stop the cascade: without them, every
/// use of the plant's traits would add an error of its own (thiserror's fallback).
pub fn fallback_impls(shape: &FallbackShape) -> TokenStream {
    let rt = runtime_path();
    let float = float_type();
    let name = &shape.name;
    let n = Literal::usize_unsuffixed(shape.states.len());
    let jet_len = Literal::usize_unsuffixed(shape.states.len() + 2);
    let gain_count = Literal::usize_unsuffixed(shape.states.len() + 1);
    let states = &shape.states;
    let input = &shape.input;
    let never = quote!(::core::unreachable!(
        "the plant's spec has errors, reported above"
    ));
    let vector = quote!(#rt::nalgebra::SVector<#float, #n>);
    quote! {
        #[automatically_derived]
        impl #rt::Plant<#n> for #name {
            const STATE_NAMES: [&'static str; #n] = [#(#states),*];
            const INPUT_NAME: &'static str = #input;
            const GAMMA: #float = 2.0;
            const BARRIER_ORDER: u32 = 1;
            fn drift(&self, _: &#vector) -> #vector { #never }
            fn input_gain(&self, _: &#vector) -> #vector { #never }
            fn vector_field(&self, _: &#vector, _: #float) -> #vector { #never }
        }
        #[automatically_derived]
        impl #rt::TrackingLaw<#n> for #name {
            type Jet = [#float; #jet_len];
            type Gains = [#float; #gain_count];
            fn tracking(
                &self,
                _: &#vector,
                _: #float,
                _: &[#float; #jet_len],
                _: &[#float; #gain_count],
                _: &#rt::ActuatorParams,
            ) -> #rt::TrackingSignals<#n> {
                #never
            }
        }
        #[automatically_derived]
        impl #rt::ConstrainedLaw<#n> for #name {
            #[allow(clippy::too_many_arguments)]
            fn constrained(
                &self,
                _: &#vector,
                _: #float,
                _: &[#float; #jet_len],
                _: &[#float; #jet_len],
                _: &[#float; #jet_len],
                _: &[#float; #gain_count],
                _: #float,
                _: &#rt::ActuatorParams,
            ) -> #rt::ConstrainedSignals<#n> {
                #never
            }
        }
    }
}
