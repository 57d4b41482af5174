//! Spec model, expression DAG, exact derivatives, the backstepping recursion, Rust emission
//! and a numeric interpreter.
//!
//! The data flow is one pipeline: the [`Spec`] (as written) → the [`Model`] (lowered and
//! checked, in one expression graph) → the [`Design`] (the recursion, with derivatives
//! through a [`TimeDerivative`] strategy) → Rust tokens ([`expand_to_string`], a
//! [`Schedule`] per function) or numbers ([`evaluate_signals`]). This crate uses proc_macro2,
//! syn and quote, never `proc_macro`, so the CLI and the tests run it like any library.
//!
//! The API is what this page lists; the modules are private. [`limits`] documents every
//! size limit. `internals` (hidden) holds what the macro, the CLI and the tests reach beyond
//! it, with no promise of stability.

mod attr;
mod calculus;
mod check;
mod ctxt;
mod dag;
mod design;
mod dynamic;
mod emit;
mod interp;
pub mod limits;
mod lower;
mod model;
mod signal;
mod spec;
mod valid;
mod verify;

use proc_macro2::{Span, TokenStream};

pub use calculus::{
    ChainRule, ForwardTangent, JetForm, MissingRate, TaylorMode, TimeDerivative, VectorField,
};
pub use ctxt::error_lines;
pub use design::{Design, DesignError, STRATEGIES};
pub use dynamic::{Evaluation, MAX_DYNAMIC_ORDER, TapePlant, TapePlantError, Tapes};
pub use emit::{Registers, Schedule, Tape, TapeKind, body_of, constrained_body, tracking_body};
pub use interp::{Point, PointError, SignalValues, evaluate_signals, rounding_error_bounds};
pub use model::Model;
pub use signal::{LawKind, Signal};
pub use spec::{FloatType, Spec, TomlText};
pub use verify::{LyapunovCheck, lyapunov_check};

/// What the macro, the CLI and the tests reach beyond the API: the expression graph, the
/// interpreter's evaluation, the attribute's front door and the emitter's items. Not a
/// stable surface.
#[doc(hidden)]
pub mod internals {
    /// The attribute's front door and the fallback shape.
    pub mod attr {
        pub use crate::attr::*;
    }
    /// The expression graph and its nodes.
    pub mod dag {
        pub use crate::dag::*;
    }
    /// The emitter's items.
    pub mod emit {
        pub use crate::emit::*;
    }
    /// Evaluation over floats and dual numbers.
    pub mod interp {
        pub use crate::interp::*;
    }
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
    limits::with_design_stack(|| format_tokens(emit::standalone(design)))
}

/// Formats generated items with prettyplease.
pub fn format_tokens(tokens: TokenStream) -> Result<String, syn::Error> {
    let file: syn::File = syn::parse2(tokens)?;
    Ok(prettyplease::unparse(&file))
}
