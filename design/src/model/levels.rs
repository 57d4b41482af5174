//! The block strict-feedback model (docs/mimo.md): n levels of m states each, F_i and G_i
//! extracted from each level's rows, and a level given in mass-matrix form solved through M.
//!
//! The single-input model (`model.rs`) is the case m = 1 of this form; it keeps its own,
//! older path, whose output every snapshot and fixture holds, and a test holds the two
//! paths' laws equal where both apply.

use super::{Model, scope_of};
use crate::check;
use crate::ctxt::Ctxt;
use crate::dag::{Graph, Id, Var};
use crate::linear::Matrix;
use crate::lower::{self, Lowered, Scope};
use crate::shape::Shape;
use crate::spec::{MassSpec, Spec};

/// A level in mass-matrix form, M X_L' = D + B X_{L+1}: the design may use M where the law
/// would invert it (E_L = B^-1 (M r - D)).
#[derive(Clone, Debug)]
pub struct MassLevel {
    /// The level L, 0-based.
    pub(crate) level: usize,
    /// M(X_1..X_L).
    pub(crate) matrix: Matrix,
    /// D: the rows with the next level (or the inputs) at 0.
    pub(crate) drift: Vec<Id>,
    /// B: the rows' coefficients of the next level (or the inputs).
    pub(crate) coefficients: Matrix,
}

impl MassLevel {
    /// The level, 0-based.
    pub fn level(&self) -> usize {
        self.level
    }

    /// The mass matrix M.
    pub fn matrix(&self) -> &Matrix {
        &self.matrix
    }
}

/// One state's row: its right-hand side split into the drift and the coefficient of each
/// state of the next level (or each input).
struct Row {
    drift: Id,
    coefficients: Vec<Id>,
}

/// Lowers and checks a block spec (several inputs, or a mass matrix), every mistake reported.
pub(crate) fn block_model(spec: &Spec) -> Result<Model, syn::Error> {
    let mut cx = Ctxt::new(spec.origin.clone());
    check::names_are_distinct(&mut cx, spec);
    check::every_state_has_dynamics(&mut cx, spec);
    check::constants_in_range(&mut cx, spec);
    check::levels_are_whole(&mut cx, spec);
    check::no_unknowns_with_several_inputs(&mut cx, spec);
    let unbounded = check::unbounded_are_outputs(&mut cx, spec);
    if cx.has_errors() {
        return Err(cx.fail());
    }
    let m = spec.inputs.len();
    let shape = Shape::new(spec.states.len() / m, m, 0);
    let scope = scope_of(spec);
    let mut graph = Graph::new();
    let mut parts = LevelParts::default();
    for level in 0..shape.order() {
        let mut lowering = Lowering {
            cx: &mut cx,
            graph: &mut graph,
            spec,
            scope: &scope,
            shape,
        };
        lowering.level(level, &mut parts);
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
    cx.finish()?;
    // Every level lowered (`finish` passed), so f and g are complete.
    let rhs = vector_field(&mut graph, shape, &parts);
    Ok(Model {
        name: spec.name.clone(),
        states: spec.states.clone(),
        input: spec.input.clone(),
        inputs: spec.inputs.clone(),
        params: spec.params.clone(),
        defaults_const: spec.defaults_const,
        gamma: spec.gamma,
        barrier_order: spec.barrier_order,
        float: spec.float.unwrap_or_default(),
        graph,
        rhs,
        f: parts.f,
        g: parts.g,
        mass: parts.mass,
        unknown: Vec::new(),
        unbounded,
        estimated: None,
    })
}

/// X' = F + G X_next, state by state, from the completed F and G.
fn vector_field(graph: &mut Graph, shape: Shape, parts: &LevelParts) -> Vec<Id> {
    let m = shape.inputs();
    (0..shape.states())
        .map(|s| {
            let level = shape.level_of(s);
            let row = s % m;
            let mut terms = vec![parts.f[s]];
            for k in 0..m {
                let next = graph.var(next_of(shape, level, k));
                let gain = parts.g[level * m * m + row * m + k];
                terms.push(graph.mul(gain, next));
            }
            graph.add_all(&terms)
        })
        .collect()
}

/// What lowering a level needs: the context, the graph, the spec and its names.
struct Lowering<'a> {
    cx: &'a mut Ctxt,
    graph: &'a mut Graph,
    spec: &'a Spec,
    scope: &'a Scope,
    shape: Shape,
}

impl Lowering<'_> {
    /// Level `level`'s rows lowered and checked, its F and G (through M for a mass level)
    /// appended to `parts`; nothing where a rule fails (the context has the error).
    fn level(&mut self, level: usize, parts: &mut LevelParts) {
        let (spec, shape) = (self.spec, self.shape);
        let m = shape.inputs();
        let rows: Vec<Option<Row>> = (0..m)
            .map(|channel| lower_row(self.cx, self.graph, spec, self.scope, shape, level, channel))
            .collect();
        let Some(rows) = rows.into_iter().collect::<Option<Vec<Row>>>() else {
            return;
        };
        let coefficients = Matrix::from_rows(rows.iter().map(|r| r.coefficients.clone()).collect());
        let drift: Vec<Id> = rows.iter().map(|r| r.drift).collect();
        let mass_here = spec.mass.as_ref().filter(|mass| mass.level == level);
        let what = match mass_here {
            Some(_) => format!(
                "B_{} (what multiplies the next level in the rows of level {})",
                level + 1,
                level + 1
            ),
            None => format!("G_{}", level + 1),
        };
        let names = LevelNames::of(spec, shape, level);
        check::matrix_is_regular(
            self.cx,
            self.graph,
            spec,
            (&what, &names.at),
            &coefficients,
            &names.rows,
            &names.next,
        );
        let Some(mass) = mass_here else {
            parts.f.extend(&drift);
            parts.g.extend(coefficients.entries());
            return;
        };
        let Some(matrix) = lower_mass(self.cx, self.graph, spec, self.scope, shape, mass) else {
            return;
        };
        // F_L = M^-1 D and G_L = M^-1 B, for the vector field and the cross terms.
        let mut columns: Vec<Vec<Id>> = vec![drift.clone()];
        columns.extend((0..m).map(|c| (0..m).map(|r| coefficients.at(r, c)).collect()));
        let solved = matrix.solve(self.graph, &columns);
        parts.f.extend(&solved[0]);
        parts.g.extend(
            (0..m)
                .flat_map(|r| (0..m).map(move |c| (r, c)))
                .map(|(r, c)| solved[1 + c][r]),
        );
        parts.mass = Some(MassLevel {
            level,
            matrix,
            drift,
            coefficients,
        });
    }
}

/// F and G, level by level, as they are completed.
#[derive(Default)]
struct LevelParts {
    f: Vec<Id>,
    g: Vec<Id>,
    mass: Option<MassLevel>,
}

/// The names of a level's states and of what drives them, for messages.
pub(crate) struct LevelNames {
    pub rows: Vec<String>,
    pub next: Vec<String>,
    /// Where the level's equations are: ` ([dynamics], lines 12 to 13)` in a spec file,
    /// empty in the attribute.
    pub at: String,
}

impl LevelNames {
    fn of(spec: &Spec, shape: Shape, level: usize) -> LevelNames {
        let m = shape.inputs();
        let rows = (0..m)
            .map(|c| spec.states[shape.state(level, c)].to_string())
            .collect();
        let next = (0..m)
            .map(|c| match next_of(shape, level, c) {
                Var::State(s) => spec.states[s].to_string(),
                _ => spec.inputs[c].to_string(),
            })
            .collect();
        let lines: Vec<&str> = (0..m)
            .filter_map(|c| {
                let state = &spec.states[shape.state(level, c)];
                let dynamics = spec.dynamics.iter().find(|d| d.state == *state)?;
                let at = dynamics.at.trim();
                Some(at.trim_start_matches("(line ").trim_end_matches(')'))
            })
            .filter(|line| !line.is_empty())
            .collect();
        let at = match lines.as_slice() {
            [] => String::new(),
            lines => format!(" ([dynamics], lines {})", lines.join(", ")),
        };
        LevelNames { rows, next, at }
    }
}

/// Channel `channel` of the level after `level`, or that input at the last level.
pub(crate) fn next_of(shape: Shape, level: usize, channel: usize) -> Var {
    shape.driver(shape.state(level, channel))
}

/// Lowers one state's right-hand side and splits it into its drift and its coefficients of
/// the next level, each rule checked; `None` where one fails.
fn lower_row(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    scope: &Scope,
    shape: Shape,
    level: usize,
    channel: usize,
) -> Option<Row> {
    let state = &spec.states[shape.state(level, channel)];
    let dynamics = spec.dynamics.iter().find(|d| d.state == *state)?;
    let lowered = lower::lower(cx, graph, scope, &state.to_string(), &dynamics.rhs)?;
    check::block_dependencies(cx, spec, shape, level, &lowered, dynamics);
    let next: Vec<Var> = (0..shape.inputs())
        .map(|k| next_of(shape, level, k))
        .collect();
    let coefficients: Vec<Id> = next.iter().map(|&v| graph.partial(lowered.id, v)).collect();
    let names = LevelNames::of(spec, shape, level);
    if !check::block_row_is_affine(cx, graph, dynamics, &coefficients, &next, &names.next) {
        return None;
    }
    let zero = graph.constant(0.0);
    let drift = next
        .iter()
        .fold(lowered.id, |id, &v| graph.substitute(id, v, zero));
    Some(Row {
        drift,
        coefficients,
    })
}

/// Lowers `[mass]`'s matrix: each entry on the states of its level and the ones before,
/// the matrix checked regular.
fn lower_mass(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    scope: &Scope,
    shape: Shape,
    mass: &MassSpec,
) -> Option<Matrix> {
    let m = shape.inputs();
    let mut rows = Vec::with_capacity(m);
    for (r, row) in mass.matrix.iter().enumerate() {
        let mut entries = Vec::with_capacity(m);
        for (c, entry) in row.iter().enumerate() {
            let name = format!("mass.matrix[{r}][{c}]");
            let lowered: Lowered = lower::lower(cx, graph, scope, &name, entry)?;
            check::mass_dependencies(cx, spec, shape, mass, &name, &lowered);
            entries.push(lowered.id);
        }
        rows.push(entries);
    }
    let matrix = Matrix::from_rows(rows);
    let level = mass.level;
    let names = LevelNames::of(spec, shape, level);
    let what = format!("the mass matrix of level {}", level + 1);
    let at = format!(" (`mass`{})", mass.at);
    let rates: Vec<String> = names.rows.iter().map(|row| format!("{row}'")).collect();
    check::matrix_is_regular(cx, graph, spec, (&what, &at), &matrix, &names.rows, &rates)
        .then_some(matrix)
}
