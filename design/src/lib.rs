//! Spec model, expression DAG, exact derivatives, the backstepping recursion, Rust emission
//! and a numeric interpreter.
//!
//! The data flow is one pipeline: [`spec`] (as written) → [`model`] (lowered and checked, in
//! one [`dag::Graph`]) → [`design`] (the recursion, with derivatives through [`calculus`]) →
//! [`emit`] (Rust tokens) or [`interp`] (numbers). This crate uses proc_macro2, syn and quote,
//! never `proc_macro`, so the CLI and the tests run it like any library.

pub mod attr;
pub mod calculus;
pub mod check;
pub mod ctxt;
pub mod dag;
pub mod design;
pub mod emit;
pub mod interp;
pub mod limits;
pub mod lower;
pub mod model;
pub mod signal;
pub mod spec;
pub mod valid;
pub mod verify;

use proc_macro2::{Span, TokenStream};

pub use design::Design;
pub use model::Model;
pub use spec::Spec;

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
