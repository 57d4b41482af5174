//! The error context: collects spanned errors so one pass reports every mistake in a spec.
//!
//! Modelled on serde_derive's `Ctxt`. A phase reports into it and keeps going with a fallback,
//! so that one bad right-hand side does not hide the mistakes in the others.

use proc_macro2::Span;
use quote::ToTokens;
use std::fmt::Display;

/// Where a spec came from, which decides where its errors point.
#[derive(Clone, Debug)]
pub enum Origin {
    /// Tokens written in the attribute: errors are spanned on those tokens.
    Tokens,
    /// A spec file: its tokens have no useful spans, so errors point at the `spec = "…"`
    /// literal (or the call site) and name the file.
    File { path: String, anchor: Span },
}

/// Accumulates errors. Every context must be ended with [`Ctxt::finish`] or [`Ctxt::fail`]:
/// dropping one unchecked is a bug in the phase that made it, and panics (serde_derive's
/// guard), so that a forgotten check shows in the tests instead of losing a user's errors.
pub struct Ctxt {
    origin: Origin,
    /// `None` once the context has been checked.
    errors: Option<Vec<syn::Error>>,
}

impl Ctxt {
    pub fn new(origin: Origin) -> Ctxt {
        Ctxt {
            origin,
            errors: Some(Vec::new()),
        }
    }

    fn push(&mut self, error: syn::Error) {
        match &mut self.errors {
            Some(errors) => errors.push(error),
            None => unreachable!("an error reported after the context was checked"),
        }
    }

    /// Reports an error on the given tokens.
    pub fn error_spanned(&mut self, tokens: impl ToTokens, message: impl Display) {
        let error = match &self.origin {
            Origin::Tokens => syn::Error::new_spanned(tokens, message),
            Origin::File { path, anchor } => syn::Error::new(*anchor, format!("{path}: {message}")),
        };
        self.push(error);
    }

    /// Reports an error at a span.
    pub fn error_at(&mut self, span: Span, message: impl Display) {
        let error = match &self.origin {
            Origin::Tokens => syn::Error::new(span, message),
            Origin::File { path, anchor } => syn::Error::new(*anchor, format!("{path}: {message}")),
        };
        self.push(error);
    }

    pub fn has_errors(&self) -> bool {
        self.errors
            .as_ref()
            .is_some_and(|errors| !errors.is_empty())
    }

    /// Ends the phase: every error reported, combined into one, or `Ok` if there were none.
    pub fn finish(mut self) -> Result<(), syn::Error> {
        let mut errors = self.errors.take().unwrap_or_default().into_iter();
        match errors.next() {
            None => Ok(()),
            Some(mut first) => {
                for error in errors {
                    first.combine(error);
                }
                Err(first)
            }
        }
    }

    /// Ends a phase that cannot go on: the combined errors, which must include at least one.
    pub fn fail(self) -> syn::Error {
        match self.finish() {
            Err(error) => error,
            Ok(()) => syn::Error::new(Span::call_site(), "the spec is invalid"),
        }
    }
}

impl Drop for Ctxt {
    fn drop(&mut self) {
        if self.errors.is_some() && !std::thread::panicking() {
            panic!("a Ctxt was dropped without finish() or fail(): its errors would be lost");
        }
    }
}

/// Renders a combined syn error as plain lines, for the CLI.
pub fn error_lines(error: &syn::Error) -> Vec<String> {
    error.clone().into_iter().map(|e| e.to_string()).collect()
}
