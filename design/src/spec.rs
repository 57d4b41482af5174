//! The plant spec as the user wrote it: names and right-hand sides, before any checking.
//!
//! Two front doors lead here: the TOML spec file ([`Spec::from_toml`]) and the attribute's
//! tokens (`attr.rs`). Both produce the same [`Spec`], which `model.rs` then lowers and checks.

use crate::ctxt::{Ctxt, Origin};
use proc_macro2::{Ident, Span};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Words that configure the attribute and so cannot name a state.
pub const RESERVED_KEYS: &[&str] = &["input", "spec", "states", "gamma", "r"];

/// The default exponent of the actuator's smooth saturation h(u).
pub const DEFAULT_GAMMA: f64 = 2.0;
/// The default exponent of the barrier Lyapunov function W_1.
pub const DEFAULT_BARRIER_ORDER: u32 = 1;

/// A parameter of the plant, with the default value a spec file may give it.
#[derive(Clone, Debug)]
pub struct Param {
    pub name: Ident,
    pub default: Option<f64>,
}

/// One right-hand side: the state it belongs to and its expression.
#[derive(Clone)]
pub struct Dynamics {
    pub state: Ident,
    pub rhs: syn::Expr,
}

/// A plant spec as written. Nothing here has been checked beyond its syntax.
#[derive(Clone)]
pub struct Spec {
    pub name: Ident,
    /// States in order; y is the first.
    pub states: Vec<Ident>,
    pub input: Ident,
    pub params: Vec<Param>,
    /// Right-hand sides in the order they were written.
    pub dynamics: Vec<Dynamics>,
    pub gamma: f64,
    pub barrier_order: u32,
    pub origin: Origin,
    /// Whether to generate `SPEC_DEFAULTS`, a value of the struct with the file's parameter
    /// values: only for a spec file whose parameters are exactly the struct's fields.
    pub defaults_const: bool,
}

/// The TOML spec file format. It is a contract: keep these keys, add only optional ones.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlSpec {
    name: String,
    states: Vec<String>,
    input: String,
    #[serde(default)]
    params: BTreeMap<String, f64>,
    dynamics: BTreeMap<String, String>,
    /// Optional: the exponent gamma of h(u); default 2.
    gamma: Option<f64>,
    /// Optional: the barrier exponent r of the constrained design; default 1.
    r: Option<u32>,
}

impl Spec {
    /// Reads a TOML spec. `path` names the file in messages; `anchor` is where macro errors point.
    pub fn from_toml(text: &str, path: &str, anchor: Span) -> Result<Spec, syn::Error> {
        let origin = Origin::File {
            path: path.to_owned(),
            anchor,
        };
        let raw: TomlSpec = toml::from_str(text).map_err(|error| {
            let line = error
                .span()
                .map(|span| text[..span.start.min(text.len())].lines().count().max(1));
            let at = line.map(|l| format!(" (line {l})")).unwrap_or_default();
            syn::Error::new(
                anchor,
                format!(
                    "{path}: not a valid spec file{at}: {}",
                    error.message().trim_end()
                ),
            )
        })?;
        let mut cx = Ctxt::new(origin.clone());
        let name = ident_or_report(&mut cx, &raw.name, "the spec's `name`");
        let states: Vec<Ident> = raw
            .states
            .iter()
            .map(|s| ident_or_report(&mut cx, s, "a state name"))
            .collect();
        let input = ident_or_report(&mut cx, &raw.input, "the input name");
        let params = raw
            .params
            .iter()
            .map(|(name, &value)| Param {
                name: ident_or_report(&mut cx, name, "a parameter name"),
                default: Some(value),
            })
            .collect();
        // Right-hand sides follow the order of `states`, then any extra keys (which the
        // structure check reports), so that the order never depends on the TOML table.
        let mut dynamics = Vec::new();
        let mut ordered: Vec<&String> = raw
            .states
            .iter()
            .filter(|s| raw.dynamics.contains_key(*s))
            .collect();
        ordered.extend(raw.dynamics.keys().filter(|k| !raw.states.contains(k)));
        for key in ordered {
            let text = &raw.dynamics[key];
            let state = ident_or_report(&mut cx, key, "a key of [dynamics]");
            match syn::parse_str::<syn::Expr>(text) {
                Ok(rhs) => dynamics.push(Dynamics { state, rhs }),
                Err(error) => cx.error_at(
                    anchor,
                    format!(
                        "the dynamics of {key} are not a valid Rust expression: {error}: `{text}`"
                    ),
                ),
            }
        }
        cx.finish()?;
        Ok(Spec {
            name,
            states,
            input,
            params,
            dynamics,
            gamma: raw.gamma.unwrap_or(DEFAULT_GAMMA),
            barrier_order: raw.r.unwrap_or(DEFAULT_BARRIER_ORDER),
            origin,
            defaults_const: false,
        })
    }
}

/// Parses a name from a spec file as a Rust identifier, reporting it if it is not one.
fn ident_or_report(cx: &mut Ctxt, text: &str, what: &str) -> Ident {
    match syn::parse_str::<Ident>(text) {
        Ok(ident) => ident,
        Err(_) => {
            cx.error_at(
                Span::call_site(),
                format!("{what} `{text}` is not a Rust identifier; use letters, digits and `_`"),
            );
            Ident::new("invalid", Span::call_site())
        }
    }
}
