//! The checked plant model: f_i and g_i extracted from each right-hand side, in one DAG.

use crate::check;
use crate::ctxt::Ctxt;
use crate::dag::{Graph, Id, Var};
use crate::float::FloatType;
use crate::lower::{self, Scope};
use crate::shape::Shape;
use crate::spec::{Param, Spec};
use proc_macro2::Ident;

mod levels;

pub use levels::MassLevel;

/// A plant in strict-feedback form, x_i' = f_i + g_i x_{i+1} (x_{n+1} = u), with every
/// rule of `check.rs` satisfied. Only [`Model::from_spec`] builds one, so holding a `Model`
/// means the spec was valid.
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: Ident,
    pub(crate) states: Vec<Ident>,
    pub(crate) input: Ident,
    /// Every input, in order (`[input]` for a single-input plant).
    pub(crate) inputs: Vec<Ident>,
    pub(crate) params: Vec<Param>,
    /// Whether to generate `SPEC_DEFAULTS` (see [`Spec::defaults_const`]).
    pub(crate) defaults_const: bool,
    /// Exponent of the actuator's h(u).
    pub(crate) gamma: f64,
    /// Exponent r of the barrier Lyapunov function.
    pub(crate) barrier_order: u32,
    /// The float type the generated code computes in.
    pub(crate) float: FloatType,
    pub(crate) graph: Graph,
    /// x_i' as written, for the vector field.
    pub(crate) rhs: Vec<Id>,
    /// f_i = x_i' with x_{i+1} set to 0.
    pub(crate) f: Vec<Id>,
    /// g_i = d x_i' / d x_{i+1}; for m inputs, each level's G_i, m x m row-major, level
    /// by level (with m = 1 the two are one).
    pub(crate) g: Vec<Id>,
    /// The level given in mass-matrix form, if any (block plants only).
    pub(crate) mass: Option<MassLevel>,
    /// The unknown parameters, each by its index among `params`, in the spec's order.
    pub(crate) unknown: Vec<usize>,
    /// The outputs the barrier law leaves without bounds, by channel, increasing (block
    /// plants only; `check::unbounded_are_outputs`).
    pub(crate) unbounded: Vec<usize>,
    /// The adaptive design's view of the plant, when the spec lists unknowns.
    pub(crate) estimated: Option<Estimated>,
}

/// The plant as the adaptive laws see it: theta replaced by theta_hat, and the regressors.
#[derive(Clone, Debug)]
pub struct Estimated {
    /// psi_i = d f_i / d theta, one row per state, one entry per unknown.
    pub(crate) regressor: Vec<Vec<Id>>,
    /// f_i with each unknown theta_k replaced by its estimate `Var::Estimate(k)`.
    pub(crate) f: Vec<Id>,
    /// x_i' likewise: the vector field along which the laws differentiate, theta_hat held.
    pub(crate) rhs: Vec<Id>,
}

impl Model {
    /// The plant's type name.
    pub fn name(&self) -> &Ident {
        &self.name
    }

    /// The exponent gamma of the actuator's h(u).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The barrier exponent r.
    pub fn barrier_order(&self) -> u32 {
        self.barrier_order
    }

    /// The float type the generated code computes in.
    pub fn float(&self) -> FloatType {
        self.float
    }

    /// The expression graph every node of the model and its design lives in.
    pub fn graph(&self) -> &crate::dag::Graph {
        &self.graph
    }

    /// The graph, to change its node limit before a design (`Graph::set_node_limit`).
    #[doc(hidden)]
    pub fn graph_mut(&mut self) -> &mut crate::dag::Graph {
        &mut self.graph
    }

    /// x_i' as nodes of the graph, for the vector field.
    pub fn rhs(&self) -> &[crate::dag::Id] {
        &self.rhs
    }

    /// The order n of the plant: its number of levels (of states, for one input).
    pub fn order(&self) -> usize {
        self.states.len() / self.inputs.len().max(1)
    }

    /// The plant's sizes: its levels, inputs and unknowns, asked for by every consumer.
    pub fn shape(&self) -> Shape {
        Shape::new(self.order(), self.inputs.len(), self.unknown.len())
    }

    /// Whether the plant has one input and no level in mass-matrix form: the laws of
    /// `math.md`, which every backend prints. A block plant (docs/mimo.md) is designed and
    /// evaluated (`backstep eval`); its generated code is a later step.
    pub fn is_single_input(&self) -> bool {
        self.inputs.len() == 1 && self.mass.is_none()
    }

    /// Every input, in order.
    pub fn inputs(&self) -> &[Ident] {
        &self.inputs
    }

    /// Level `level`'s input matrix G (0-based), m x m.
    pub fn g_matrix(&self, level: usize) -> crate::linear::Matrix {
        let m = self.inputs.len();
        let block = &self.g[level * m * m..(level + 1) * m * m];
        crate::linear::Matrix::from_rows(block.chunks(m).map(<[Id]>::to_vec).collect())
    }

    /// The level in mass-matrix form, if the spec gives one.
    pub fn mass(&self) -> Option<&MassLevel> {
        self.mass.as_ref()
    }

    /// The states, in order; y is the first.
    pub fn states(&self) -> &[Ident] {
        &self.states
    }

    /// The input u.
    pub fn input(&self) -> &Ident {
        &self.input
    }

    /// The parameters, with the values a spec file gives them, in the order the generated
    /// struct declares them.
    pub fn params(&self) -> &[Param] {
        &self.params
    }

    /// f_i as nodes of the graph.
    pub fn f(&self) -> &[crate::dag::Id] {
        &self.f
    }

    /// g_i as nodes of the graph.
    pub fn g(&self) -> &[crate::dag::Id] {
        &self.g
    }

    /// The unknown parameters' indices among [`Model::params`], in the spec's order (the
    /// order of theta_hat); empty for a plant known exactly.
    pub fn unknown(&self) -> &[usize] {
        &self.unknown
    }

    /// Whether the barrier law bounds output `channel` (every output but those the spec lists
    /// as `unbounded`).
    pub fn is_bounded(&self, channel: usize) -> bool {
        !self.unbounded.contains(&channel)
    }

    /// The outputs the barrier law leaves without bounds, by channel, increasing.
    pub fn unbounded(&self) -> &[usize] {
        &self.unbounded
    }

    /// Whether the spec lists unknowns, so the design has adaptive laws.
    pub fn is_adaptive(&self) -> bool {
        !self.unknown.is_empty()
    }

    /// Lowers and checks a spec, reporting every mistake found, not only the first.
    pub fn from_spec(spec: &Spec) -> Result<Model, syn::Error> {
        if spec.inputs.len() > 1 || spec.mass.is_some() {
            return levels::block_model(spec);
        }
        let mut cx = Ctxt::new(spec.origin.clone());
        check::names_are_distinct(&mut cx, spec);
        check::every_state_has_dynamics(&mut cx, spec);
        check::constants_in_range(&mut cx, spec);
        let unknown = check::unknowns_are_parameters(&mut cx, spec);
        check::unbounded_are_outputs(&mut cx, spec);
        if cx.has_errors() {
            return Err(cx.fail());
        }

        let scope = scope_of(spec);
        let mut graph = Graph::new();
        let n = spec.states.len();
        let shape = Shape::single_input(n, unknown.len());
        let (mut rhs, mut f, mut g) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for i in 0..n {
            if let Some(parts) = lower_state(&mut cx, &mut graph, spec, &scope, shape, i) {
                rhs.push(parts.rhs);
                f.push(parts.f);
                g.push(parts.g);
            }
        }
        if graph.over_limit() {
            cx.error_spanned(
                &spec.name,
                format!(
                    "the right-hand sides need more than {} expression nodes, the limit; simplify them",
                    graph.node_limit()
                ),
            );
        }
        let complete = f.len() == n;
        let estimated = (complete
            && !unknown.is_empty()
            && check::unknowns_enter_linearly(&mut cx, &mut graph, spec, &unknown, &f, &g))
        .then(|| estimated(&mut graph, shape, &unknown, &f, &g));
        cx.finish()?;
        Ok(Model {
            name: spec.name.clone(),
            states: spec.states.clone(),
            input: spec.input.clone(),
            inputs: vec![spec.input.clone()],
            mass: None,
            params: spec.params.clone(),
            defaults_const: spec.defaults_const,
            gamma: spec.gamma,
            barrier_order: spec.barrier_order,
            float: spec.float.unwrap_or_default(),
            graph,
            rhs,
            f,
            g,
            unknown,
            unbounded: Vec::new(),
            estimated,
        })
    }
}

/// The regressors, and f and x' with theta_hat in place of theta (affine in the unknowns,
/// `check::unknowns_enter_linearly`, so f(theta_hat) = f_0 + psi^T theta_hat exactly).
fn estimated(graph: &mut Graph, shape: Shape, unknown: &[usize], f: &[Id], g: &[Id]) -> Estimated {
    let n = shape.states();
    let regressor = f
        .iter()
        .map(|&f_i| {
            unknown
                .iter()
                .map(|&index| graph.partial(f_i, Var::Param(index)))
                .collect()
        })
        .collect();
    let mut estimate = |mut id: Id| {
        for (k, &index) in unknown.iter().enumerate() {
            let theta_hat = graph.var(Var::Estimate(k));
            id = graph.substitute(id, Var::Param(index), theta_hat);
        }
        id
    };
    let f: Vec<Id> = f.iter().map(|&f_i| estimate(f_i)).collect();
    let rhs = (0..n)
        .map(|i| {
            let next = graph.var(shape.driver(i));
            let driven = graph.mul(g[i], next);
            graph.add(f[i], driven)
        })
        .collect();
    Estimated { regressor, f, rhs }
}

/// One state's x_i', f_i and g_i.
struct StateParts {
    rhs: Id,
    f: Id,
    g: Id,
}

/// Lowers state i's right-hand side and splits it into f_i + g_i x_{i+1}, each rule of
/// `check.rs` on it reported; `None` where one fails.
fn lower_state(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    scope: &Scope,
    shape: Shape,
    i: usize,
) -> Option<StateParts> {
    let state = &spec.states[i];
    // every_state_has_dynamics passed, so each state has exactly one right-hand side.
    let dynamics = spec.dynamics.iter().find(|d| d.state == *state)?;
    let lowered = lower::lower(cx, graph, scope, &state.to_string(), &dynamics.rhs)?;
    check::depends_on_earlier_states_only(cx, &spec.states, &spec.input, i, &lowered);
    let next = shape.driver(i);
    let g_i = graph.partial(lowered.id, next);
    if !check::is_affine_in_next(cx, graph, spec, i, &dynamics.rhs, g_i, next)
        || !check::gain_is_not_zero(cx, spec, i, &dynamics.rhs, graph, g_i)
    {
        return None;
    }
    let zero = graph.constant(0.0);
    let f_i = graph.substitute(lowered.id, next, zero);
    // The vector field is rebuilt from f_i and g_i, so the design and it share them.
    let next = graph.var(next);
    let driven = graph.mul(g_i, next);
    Some(StateParts {
        rhs: graph.add(f_i, driven),
        f: f_i,
        g: g_i,
    })
}

pub(crate) fn scope_of(spec: &Spec) -> Scope {
    let mut names = std::collections::BTreeMap::new();
    for (i, s) in spec.states.iter().enumerate() {
        names.insert(s.to_string(), Var::State(i));
    }
    for (i, p) in spec.params.iter().enumerate() {
        names.insert(p.name.to_string(), Var::Param(i));
    }
    for (j, input) in spec.inputs.iter().enumerate() {
        names.insert(input.to_string(), Var::Input(j));
    }
    let list = |items: Vec<String>| items.join(", ");
    let params: Vec<String> = spec.params.iter().map(|p| p.name.to_string()).collect();
    let states = list(spec.states.iter().map(|s| s.to_string()).collect());
    let inputs = match spec.inputs.as_slice() {
        [one] => format!("the input {one}"),
        many => format!(
            "an input ({})",
            list(many.iter().map(|i| i.to_string()).collect())
        ),
    };
    let described = if params.is_empty() {
        format!("a state ({states}) or {inputs}")
    } else {
        format!(
            "a state ({states}), a parameter ({}) or {inputs}",
            list(params)
        )
    };
    let non_parameters = spec.non_parameters.iter().cloned().collect();
    Scope {
        names,
        non_parameters,
        float: spec.float.unwrap_or_default(),
        described,
    }
}
