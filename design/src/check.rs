//! The strict-feedback structure rules, one function per rule, each reporting into the [`Ctxt`].
//!
//! The backstepping recursion divides by every g_i and differentiates every eta_i along the
//! plant, so a spec that breaks any rule here has no design: the rules are errors, not lints.

use crate::ctxt::Ctxt;
use crate::dag::{Graph, Id, Var};
use crate::lower::Lowered;
use crate::spec::Spec;
use crate::valid;
use proc_macro2::Ident;
use std::collections::BTreeSet;

/// A plant needs at least one state, and a name may stand for one thing only: a state, a
/// parameter or the input. Duplicates would make the spec ambiguous.
pub fn names_are_distinct(cx: &mut Ctxt, spec: &Spec) {
    if let Err(message) = valid::order(spec.states.len()) {
        cx.error_spanned(&spec.name, message);
    }
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let all = spec
        .states
        .iter()
        .map(|s| (s, "state"))
        .chain(spec.params.iter().map(|p| (&p.name, "parameter")))
        .chain(spec.inputs.iter().map(|i| (i, "input")));
    for (ident, what) in all {
        if !seen.insert(ident.to_string()) {
            cx.error_spanned(
                ident,
                format!("`{ident}` names more than one thing; rename this {what}"),
            );
        }
    }
}

/// Every state needs a right-hand side, and every right-hand side must belong to a state:
/// the recursion walks the states in order and needs x_i' for each.
pub fn every_state_has_dynamics(cx: &mut Ctxt, spec: &Spec) {
    for state in &spec.states {
        if !spec.dynamics.iter().any(|d| d.state == *state) {
            cx.error_spanned(
                state,
                format!(
                    "state {state} has no dynamics; add `{state} = …` with its right-hand side"
                ),
            );
        }
    }
    let mut seen: BTreeSet<String> = BTreeSet::new();
    for d in &spec.dynamics {
        if !spec.states.contains(&d.state) {
            cx.error_spanned(
                &d.state,
                format!(
                    "`{}` has dynamics but is not a state; add it to the states or remove it",
                    d.state
                ),
            );
        } else if !seen.insert(d.state.to_string()) {
            cx.error_spanned(
                &d.state,
                format!("state {} has two right-hand sides; keep one", d.state),
            );
        }
    }
}

/// Strict feedback: x_i' may depend on x_1..x_{i+1} only, and on the input only when i = n.
/// A later state (or an early input) would make eta_i depend on signals the recursion has not
/// reached yet, and the design would not exist.
pub fn depends_on_earlier_states_only(
    cx: &mut Ctxt,
    states: &[Ident],
    input: &Ident,
    i: usize,
    lowered: &Lowered,
) {
    let n = states.len();
    for (&var, &span) in &lowered.occurrences {
        let culprit = match var {
            Var::State(j) if j > i + 1 => format!("state {}", states[j]),
            Var::Input(_) if i + 1 < n => format!("the input {input}"),
            _ => continue,
        };
        let allowed = if i + 1 < n {
            format!("only {}..{}", states[0], states[i + 1])
        } else {
            format!("the states and the input {input}")
        };
        cx.error_at(
            span,
            format!(
                "the dynamics of {} depend on {culprit}, which breaks the strict-feedback form; they may use {allowed}",
                states[i]
            ),
        );
    }
}

/// x_i' must be affine in x_{i+1}: the design solves for x_{i+1}, which needs the form
/// f_i + g_i x_{i+1} with f_i, g_i free of x_{i+1}. The test is exact: the second partial
/// derivative in x_{i+1}, simplified, must be the constant 0.
pub fn is_affine_in_next(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    i: usize,
    rhs: &syn::Expr,
    g: Id,
    next: Var,
) -> bool {
    let curvature = graph.partial(g, next);
    if graph.is_zero(curvature) {
        return true;
    }
    let next_name = match next {
        Var::State(j) => spec.states[j].to_string(),
        _ => spec.input.to_string(),
    };
    cx.error_spanned(
        rhs,
        format!(
            "the dynamics of {} are not affine in {next_name}; strict feedback needs the form f(x) + g(x) * {next_name}",
            spec.states[i]
        ),
    );
    false
}

/// g_i must not be identically zero: the design divides by it, and a zero g_i means x_{i+1}
/// does not drive x_i at all.
pub fn gain_is_not_zero(
    cx: &mut Ctxt,
    spec: &Spec,
    i: usize,
    rhs: &syn::Expr,
    graph: &Graph,
    g: Id,
) -> bool {
    if !graph.is_zero(g) {
        return true;
    }
    let next = spec
        .states
        .get(i + 1)
        .map_or_else(|| spec.input.to_string(), |s| s.to_string());
    cx.error_spanned(
        rhs,
        format!(
            "the dynamics of {} do not depend on {next}, so g_{} is identically zero; the design divides by g_{}",
            spec.states[i],
            i + 1,
            i + 1
        ),
    );
    false
}

/// gamma, r and the parameters' defaults must lie in the ranges of `valid.rs`. Both front
/// doors check them where they enter, with the value's own span or line; this rule holds a
/// spec built any other way to the same ranges, through the same functions.
pub fn constants_in_range(cx: &mut Ctxt, spec: &Spec) {
    if let Err(message) = valid::gamma(spec.gamma) {
        cx.error_spanned(&spec.name, message);
    }
    if let Err(message) = valid::barrier_order(f64::from(spec.barrier_order)) {
        cx.error_spanned(&spec.name, message);
    }
    for param in &spec.params {
        if let Some(Err(message)) = param
            .default
            .map(|value| valid::param_value(&param.name.to_string(), value))
        {
            cx.error_spanned(&param.name, message);
        }
    }
}

/// `unknown` lists parameters, each once, and no more than `limits::MAX_UNKNOWNS`: the
/// adaptive laws estimate each one, in the list's order. Returns each unknown's index among
/// the parameters, for those that name one.
pub fn unknowns_are_parameters(cx: &mut Ctxt, spec: &Spec) -> Vec<usize> {
    use crate::limits::MAX_UNKNOWNS;
    if spec.unknown.len() > MAX_UNKNOWNS {
        let first = &spec.unknown[MAX_UNKNOWNS];
        cx.error_spanned(
            &first.name,
            format!(
                "`unknown`{}: {} unknown parameters are listed, more than {MAX_UNKNOWNS}, the limit; estimate fewer and give the others their nominal values",
                first.at,
                spec.unknown.len()
            ),
        );
    }
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let mut indices = Vec::with_capacity(spec.unknown.len());
    for unknown in &spec.unknown {
        let name = unknown.name.to_string();
        let at = &unknown.at;
        if !seen.insert(name.clone()) {
            cx.error_spanned(
                &unknown.name,
                format!("`unknown`{at}: `{name}` is listed twice; keep one"),
            );
            continue;
        }
        match spec.params.iter().position(|p| p.name == unknown.name) {
            Some(index) => indices.push(index),
            None => {
                let params: Vec<String> = spec.params.iter().map(|p| p.name.to_string()).collect();
                let known = if params.is_empty() {
                    "the spec has no parameters".to_owned()
                } else {
                    format!("the parameters are {}", params.join(", "))
                };
                cx.error_spanned(
                    &unknown.name,
                    format!(
                        "`unknown`{at}: `{name}` is not a parameter of the plant ({known}); list parameters only"
                    ),
                );
            }
        }
    }
    indices
}

/// `unbounded` names outputs (the first level's states), each once, and leaves at least one
/// bounded: an output without bounds has W_1j = z_1j^2 / 2 and kbar_j = 0 (docs/mimo.md), and
/// a barrier law with none bounded would be the tracking law under another name. A plant of
/// one input has one output, so it lists none. Returns the unbounded outputs' channels, in
/// increasing order.
pub fn unbounded_are_outputs(cx: &mut Ctxt, spec: &Spec) -> Vec<usize> {
    let m = spec.inputs.len();
    let Some(first) = spec.unbounded.first() else {
        return Vec::new();
    };
    if m == 1 {
        cx.error_spanned(
            &first.name,
            format!(
                "`unbounded`{}: a plant of one input has one output, which the barrier law is there to bound; remove `unbounded` (the tracking law leaves the output free)",
                first.at
            ),
        );
        return Vec::new();
    }
    let outputs = &spec.states[..m.min(spec.states.len())];
    let mut channels: BTreeSet<usize> = BTreeSet::new();
    for listed in &spec.unbounded {
        let name = listed.name.to_string();
        let at = &listed.at;
        match outputs.iter().position(|output| *output == listed.name) {
            Some(channel) if !channels.insert(channel) => cx.error_spanned(
                &listed.name,
                format!("`unbounded`{at}: `{name}` is listed twice; keep one"),
            ),
            Some(_) => {}
            None => {
                let outputs: Vec<String> = outputs.iter().map(|o| format!("`{o}`")).collect();
                let state = if spec.states.contains(&listed.name) {
                    "a state of a later level, not an output"
                } else {
                    "not a state of the plant"
                };
                cx.error_spanned(
                    &listed.name,
                    format!(
                        "`unbounded`{at}: `{name}` is {state}; the outputs are the first level's states, {}",
                        outputs.join(", ")
                    ),
                );
            }
        }
    }
    if channels.len() == m {
        cx.error_spanned(
            &first.name,
            format!(
                "`unbounded`{}: every output is listed, which leaves the barrier law nothing to bound; keep at least one output bounded, or use the tracking law",
                first.at
            ),
        );
    }
    channels.into_iter().collect()
}

/// An unknown must appear in the dynamics: one that no x_i' reads (after simplification)
/// has a zero regressor everywhere, so its estimate would never move and the adaptive law
/// would carry a state that does nothing. Returns whether it appears.
fn unknown_enters_the_dynamics(
    cx: &mut Ctxt,
    graph: &Graph,
    f: &[Id],
    g: &[Id],
    theta: Var,
    name: &Ident,
    at: &str,
) -> bool {
    let appears = f
        .iter()
        .chain(g)
        .any(|&id| graph.vars_of(id).contains(&theta));
    if !appears {
        cx.error_spanned(
            name,
            format!(
                "`unknown`{at}: `{name}` appears in no equation of the dynamics, so its estimate would never move; remove it from `unknown`, or use it in the dynamics it stands for"
            ),
        );
    }
    appears
}

/// An unknown must enter each x_i' linearly and stay out of every g_i: the adaptive design
/// divides by g_i, which must be known, and estimates theta through the regressor
/// psi_i = d f_i / d theta, which must not depend on theta (adaptive.md, "Plant"). The test
/// is exact, on the simplified derivatives. Returns whether the spec passes.
pub fn unknowns_enter_linearly(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    unknown: &[usize],
    f: &[Id],
    g: &[Id],
) -> bool {
    let mut linear = true;
    for (listed, &index) in spec.unknown.iter().zip(unknown) {
        let theta = Var::Param(index);
        let (name, at) = (&listed.name, &listed.at);
        if !unknown_enters_the_dynamics(cx, graph, f, g, theta, name, at) {
            linear = false;
            continue;
        }
        for (i, (&f_i, &g_i)) in f.iter().zip(g).enumerate() {
            let state = &spec.states[i];
            if graph.vars_of(g_i).contains(&theta) {
                cx.error_spanned(
                    name,
                    format!(
                        "`unknown`{at}: `{name}` enters g_{} (what multiplies the next state or the input in the dynamics of {state}); the adaptive design divides by g_i, so an unknown may enter the drifts only",
                        i + 1
                    ),
                );
                linear = false;
            }
            let psi = graph.partial(f_i, theta);
            let nonlinear_in: Vec<String> = unknown
                .iter()
                .filter(|&&j| graph.vars_of(psi).contains(&Var::Param(j)))
                .map(|&j| format!("`{}`", spec.params[j].name))
                .collect();
            if !nonlinear_in.is_empty() {
                cx.error_spanned(
                    name,
                    format!(
                        "`unknown`{at}: the dynamics of {state} are not linear in the unknowns: d/d{name} of them depends on {}; the adaptive design needs the form f(x) + psi(x) * {name}, so keep `{name}` known or rewrite the term",
                        nonlinear_in.join(" and ")
                    ),
                );
                linear = false;
            }
        }
    }
    linear
}

/// A block plant's states fill whole levels of m, one per input, and m stays within
/// `limits::MAX_INPUTS`: the spec file's reader says so with the key's line; this rule holds
/// a spec built any other way to the same.
pub fn levels_are_whole(cx: &mut Ctxt, spec: &Spec) {
    let m = spec.inputs.len();
    if let Err(message) = valid::input_count(m) {
        cx.error_spanned(&spec.name, format!("`input`: {message}"));
    }
    if m == 0 || !spec.states.len().is_multiple_of(m) {
        cx.error_spanned(
            &spec.name,
            format!(
                "`states`: {} states do not fill levels of {m}, one state per input; give every level one state per input",
                spec.states.len()
            ),
        );
    }
}

/// The adaptive laws take one input: a plant with several refuses `unknown` (the adaptive
/// law of several inputs is a later step).
pub fn no_unknowns_with_several_inputs(cx: &mut Ctxt, spec: &Spec) {
    let Some(first) = spec.unknown.first() else {
        return;
    };
    if spec.inputs.len() > 1 {
        cx.error_spanned(
            &first.name,
            format!(
                "`unknown`{}: the adaptive laws take one input, and this plant has {}; the adaptive law of several inputs is a later step, so remove `unknown` and give the parameters their nominal values",
                first.at,
                spec.inputs.len()
            ),
        );
    }
}

/// Block strict feedback: level i's rows may read the states of levels 1..i+1 only, and the
/// inputs only at the last level (docs/mimo.md). A later level would make E_i depend on
/// signals the recursion has not reached.
pub fn block_dependencies(
    cx: &mut Ctxt,
    spec: &Spec,
    shape: crate::Shape,
    level: usize,
    lowered: &Lowered,
    dynamics: &crate::spec::Dynamics,
) {
    let n = shape.order();
    for (&var, &span) in &lowered.occurrences {
        let culprit = match var {
            Var::State(s) if shape.level_of(s) > level + 1 => {
                format!("{} of level {}", spec.states[s], shape.level_of(s) + 1)
            }
            Var::Input(j) if level + 1 < n => format!("the input {}", spec.inputs[j]),
            _ => continue,
        };
        let allowed = if level + 1 < n {
            format!("the states of levels 1 to {}", level + 2)
        } else {
            "every state and the inputs".to_owned()
        };
        cx.error_at(
            span,
            format!(
                "{}the dynamics of {} (level {}) depend on {culprit}, which breaks the block strict-feedback form; they may use {allowed}",
                located(dynamics),
                dynamics.state,
                level + 1
            ),
        );
    }
}

/// `` [dynamics] `x1` (line 6): `` for an equation of a spec file; nothing in the attribute,
/// whose errors sit on the equation's tokens.
fn located(dynamics: &crate::spec::Dynamics) -> String {
    if dynamics.at.is_empty() {
        String::new()
    } else {
        format!("[dynamics] `{}`{}: ", dynamics.state, dynamics.at)
    }
}

/// A block row must be affine in the next level: each coefficient free of every state of
/// the next level (or input), by the exact test of [`is_affine_in_next`].
pub fn block_row_is_affine(
    cx: &mut Ctxt,
    graph: &mut Graph,
    dynamics: &crate::spec::Dynamics,
    coefficients: &[Id],
    next: &[Var],
    next_names: &[String],
) -> bool {
    for (k, &coefficient) in coefficients.iter().enumerate() {
        for (j, &var) in next.iter().enumerate() {
            let curvature = graph.partial(coefficient, var);
            if graph.is_zero(curvature) {
                continue;
            }
            let (a, b) = (&next_names[k], &next_names[j]);
            let what = if k == j {
                a.clone()
            } else {
                format!("{a} and {b} together")
            };
            cx.error_spanned(
                &dynamics.rhs,
                format!(
                    "{}the dynamics of {} are not affine in {what}; block strict feedback needs the form F(x) + G(x) * ({})",
                    located(dynamics),
                    dynamics.state,
                    next_names.join(", ")
                ),
            );
            return false;
        }
    }
    true
}

/// A mass matrix M(X_1..X_L) may read the states of its level and the ones before only: one
/// that reads the next level or an input would put them inside G_L.
pub fn mass_dependencies(
    cx: &mut Ctxt,
    spec: &Spec,
    shape: crate::Shape,
    mass: &crate::spec::MassSpec,
    name: &str,
    lowered: &Lowered,
) {
    for (&var, &span) in &lowered.occurrences {
        let culprit = match var {
            Var::State(s) if shape.level_of(s) > mass.level => {
                format!("{} of level {}", spec.states[s], shape.level_of(s) + 1)
            }
            Var::Input(j) => format!("the input {}", spec.inputs[j]),
            _ => continue,
        };
        cx.error_at(
            span,
            format!(
                "`{name}`{}: the mass matrix of level {} depends on {culprit}; it may use the states of levels 1 to {} only",
                mass.at,
                mass.level + 1,
                mass.level + 1
            ),
        );
    }
}

/// A level's matrix (G_i, or M, or a mass level's B) must have no identically zero row or
/// column and must not be identically singular: the law solves with it. Identically
/// singular means its determinant simplifies to the constant 0 (the graph's folding, which
/// catches equal rows and structural zeros, not every identity). Returns whether it passes.
pub fn matrix_is_regular(
    cx: &mut Ctxt,
    graph: &mut Graph,
    spec: &Spec,
    (what, at): (&str, &str),
    matrix: &crate::linear::Matrix,
    rows: &[String],
    columns: &[String],
) -> bool {
    let m = matrix.size();
    let mut regular = true;
    for (r, row) in rows.iter().enumerate() {
        if (0..m).all(|c| graph.is_zero(matrix.at(r, c))) {
            cx.error_spanned(
                &spec.name,
                format!(
                    "row {} of {what}{at} is identically zero: the dynamics of {} depend on none of {}; the design solves with {what}, so every row must read one of them",
                    r + 1,
                    row,
                    columns.join(", ")
                ),
            );
            regular = false;
        }
    }
    for c in 0..m {
        if (0..m).all(|r| graph.is_zero(matrix.at(r, c))) {
            cx.error_spanned(
                &spec.name,
                format!(
                    "column {} of {what}{at} is identically zero: no equation of {} depends on {}; the design solves with {what}, so every one of {} must drive some state",
                    c + 1,
                    rows.join(", "),
                    columns[c],
                    columns.join(", ")
                ),
            );
            regular = false;
        }
    }
    if regular {
        let determinant = matrix.determinant(graph);
        if graph.is_zero(determinant) {
            cx.error_spanned(
                &spec.name,
                format!(
                    "{what}{at} is identically singular (its determinant simplifies to 0), so no command solves for {}; make its rows independent",
                    columns.join(", ")
                ),
            );
            regular = false;
        }
    }
    regular
}
