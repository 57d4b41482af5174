//! The compiler: spec model, expression DAG, exact derivatives, the backstepping recursion,
//! the schedules of the functions a design is printed as, and the one printer of its Rust and C
//! backends.
//!
//! The data flow is one pipeline: the [`Spec`] (as written) → the [`Model`] (lowered and
//! checked, in one expression graph) → the [`Design`] (the recursion, with derivatives
//! through a [`TimeDerivative`] strategy) → a [`Schedule`] per function ([`Function`]) →
//! Rust tokens ([`expand_to_string`]). The run-time evaluator (the interpreter, the
//! Lyapunov oracle, the tape and its native code) is a crate of its own, `backstep-eval`,
//! that reads the same schedules. This crate uses proc_macro2, syn and quote, never
//! `proc_macro`, so the CLI and the tests run it like any library.
//!
//! The API is what this page lists; the modules are private. [`limits`] documents every
//! size limit. `internals` (hidden) holds the few items the macro and the evaluator reach
//! beyond it, by name, with no promise of stability.

mod attr;
mod calculus;
mod check;
mod ctxt;
mod dag;
mod design;
mod emit;
mod float;
pub mod limits;
mod linear;
mod lower;
mod model;
mod schedule;
mod select;
mod shape;
mod signal;
mod spec;
mod valid;

use proc_macro2::{Span, TokenStream};

pub use calculus::{
    ChainRule, ForwardTangent, JetForm, MissingRate, TaylorMode, TimeDerivative, VectorField,
};
pub use ctxt::error_lines;
pub use design::{Design, DesignError, barrier_order_meets_paper_condition};
pub use emit::{CFiles, CHeader, snake_name};
pub use float::FloatType;
pub use model::Model;
pub use schedule::{
    Code, Function, FunctionBody, LawParameter, Measure, PER_MULTIPLICATION, Parameters,
    PlantFunction, Schedule, Step, StepValue, cost_weights_in_words,
};
pub use select::STRATEGIES;
pub use shape::{Shape, Side};
pub use signal::{LawKind, Signal};
pub use spec::{Param, Spec, TomlText};

/// The schedule of a law's whole body: what `--stats` counts and the tape runs.
pub fn law_schedule(design: &Design, law: LawKind) -> Schedule {
    Function::Law(law).schedule(design).body
}

/// What the macro and the evaluator reach beyond the API, by name: the attribute's front
/// door and fallback, the Rust backend's items, and the expression graph the interpreter
/// walks. Not a stable surface.
#[doc(hidden)]
pub mod internals {
    pub use crate::attr::{fallback_shape, parse_attribute};
    pub use crate::dag::{ActuatorConst, Func, Graph, Id, Node, Var};
    pub use crate::emit::{FallbackShape, fallback_impls, impls, standalone, with_threads};
}

/// Reads, checks and designs a TOML spec. Errors are `syn::Error`s carrying every message.
///
/// Runs on the design stack ([`limits::with_design_stack`]), the parsed spec's syntax trees
/// are dropped there too, so any spec within the limits is safe on any thread.
pub fn design_from_toml(text: &str, path: &str) -> Result<Design, syn::Error> {
    limits::with_design_stack(|| {
        let spec = Spec::from_toml(text, path, Span::call_site())?;
        design_from_spec(&spec)
    })
}

/// Checks and designs a spec, on the design stack.
pub fn design_from_spec(spec: &Spec) -> Result<Design, syn::Error> {
    limits::with_design_stack(|| {
        let model = Model::from_spec(spec)?;
        // A design error names the spec file, like every error of a spec from one.
        Design::new(model).map_err(|e| match &spec.origin {
            ctxt::Origin::File { path, anchor } => syn::Error::new(*anchor, format!("{path}: {e}")),
            ctxt::Origin::Tokens => syn::Error::new(spec.name.span(), e),
        })
    })
}

/// The formatted source `backstep expand` prints for a design, on the design stack (the
/// formatter recurses on the generated expressions).
pub fn expand_to_string(design: &Design) -> Result<String, syn::Error> {
    limits::with_design_stack(|| emit::formatted(design))
}

/// The C99 header and source of a design, in its float type (the C backend): a block
/// plant's (several inputs) through the runtime's block traits' parameters.
pub fn expand_to_c(design: &Design, header: &CHeader) -> Result<CFiles, DesignError> {
    Ok(limits::with_design_stack(|| emit::c_files(design, header)))
}

/// Formats generated items with prettyplease.
pub fn format_tokens(tokens: TokenStream) -> Result<String, syn::Error> {
    let file: syn::File = syn::parse2(tokens)?;
    Ok(prettyplease::unparse(&file))
}
