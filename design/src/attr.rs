//! Parses the `#[backstep::plant(...)]` attribute and its struct into a [`Spec`].
//!
//! Two forms: the right-hand sides inline (`x1 = a * x1 + x2, x2 = u, input = u`), with the
//! struct's `f64` fields as parameters; or `spec = "specs/paper.toml"`, a spec file resolved
//! against the crate's manifest directory, whose parameters must be `f64` fields of the struct.

use crate::ctxt::{Ctxt, Origin};
use crate::spec::{DEFAULT_BARRIER_ORDER, DEFAULT_GAMMA, Dynamics, Param, RESERVED_KEYS, Spec};
use proc_macro2::{Ident, TokenStream};
use std::path::{Path, PathBuf};
use syn::parse::Parser;
use syn::punctuated::Punctuated;
use syn::{Expr, ItemStruct, Lit, MetaNameValue, Token};

/// What the attribute says, together with the spec file it read, if any.
pub struct AttributeSpec {
    pub spec: Spec,
    /// The absolute path of the spec file, so the expansion can make the crate rebuild when it changes.
    pub spec_file: Option<PathBuf>,
}

/// Reads the attribute. `manifest_dir` is the user crate's `CARGO_MANIFEST_DIR`.
pub fn parse_attribute(
    args: TokenStream,
    item: &ItemStruct,
    manifest_dir: Option<&Path>,
) -> Result<AttributeSpec, syn::Error> {
    let args = Punctuated::<MetaNameValue, Token![,]>::parse_terminated
        .parse2(args)
        .map_err(|e| syn::Error::new(e.span(), format!("{e}; the attribute takes `name = expression` pairs, e.g. `x1 = x2, x2 = u, input = u`")))?;
    let mut cx = Ctxt::new(Origin::Tokens);
    let fields = f64_fields(&mut cx, item);

    let mut spec_path = None;
    let mut input = None;
    let mut states = None;
    let mut gamma = None;
    let mut barrier_order = None;
    let mut dynamics = Vec::new();
    for arg in &args {
        let Some(key) = arg.path.get_ident() else {
            cx.error_spanned(
                &arg.path,
                "expected a state name or one of `input`, `spec`, `states`, `gamma`, `r`",
            );
            continue;
        };
        match key.to_string().as_str() {
            "spec" => match &arg.value {
                Expr::Lit(lit) if matches!(lit.lit, Lit::Str(_)) => {
                    if let Lit::Str(s) = &lit.lit {
                        spec_path = Some(s.clone());
                    }
                }
                other => {
                    cx.error_spanned(other, "`spec` takes a string: the path of a TOML spec file")
                }
            },
            "input" => match ident_of(&arg.value) {
                Some(ident) => input = Some(ident),
                None => cx.error_spanned(
                    &arg.value,
                    "`input` takes the name of the input, e.g. `input = u`",
                ),
            },
            "states" => match &arg.value {
                Expr::Array(array) => {
                    let mut names = Vec::new();
                    for elem in &array.elems {
                        match ident_of(elem) {
                            Some(ident) => names.push(ident),
                            None => cx.error_spanned(elem, "expected a state name"),
                        }
                    }
                    states = Some(names);
                }
                other => cx.error_spanned(
                    other,
                    "`states` takes a list of names in order, e.g. `states = [x1, x2]`",
                ),
            },
            "gamma" => match number_of(&arg.value) {
                Some(value) => gamma = Some((value, arg.value.clone())),
                None => cx.error_spanned(&arg.value, "`gamma` takes a number, e.g. `gamma = 2`"),
            },
            "r" => match number_of(&arg.value) {
                Some(value)
                    if value.fract() == 0.0 && value >= 1.0 && value <= f64::from(u16::MAX) =>
                {
                    barrier_order = Some(value as u32)
                }
                _ => cx.error_spanned(&arg.value, "`r` takes a positive integer, e.g. `r = 1`"),
            },
            _ => dynamics.push(Dynamics {
                state: key.clone(),
                rhs: arg.value.clone(),
            }),
        }
    }
    if let Some((value, tokens)) = &gamma
        && !(value.is_finite() && *value > 0.0)
    {
        cx.error_spanned(tokens, "`gamma` must be a finite number greater than 0");
    }

    if let Some(path) = spec_path {
        let inline_keys = args
            .iter()
            .filter(|arg| !arg.path.is_ident("spec"))
            .collect::<Vec<_>>();
        for arg in inline_keys {
            cx.error_spanned(&arg.path, "a plant with `spec = \"…\"` takes everything from the file; remove this key or the `spec`");
        }
        cx.finish()?;
        return spec_from_file(&path, item, &fields, manifest_dir);
    }

    let Some(input) = input else {
        cx.error_spanned(
            &item.ident,
            "the plant names no input; add `input = u` to the attribute (or use `spec = \"file.toml\"`)",
        );
        return Err(cx.fail());
    };
    if dynamics.is_empty() {
        cx.error_spanned(
            &item.ident,
            "the plant has no dynamics; write each right-hand side, e.g. `x1 = x2, x2 = u`",
        );
    }
    for d in &dynamics {
        if RESERVED_KEYS.contains(&d.state.to_string().as_str()) {
            cx.error_spanned(
                &d.state,
                "this word configures the attribute and cannot name a state",
            );
        }
    }
    let states = states.unwrap_or_else(|| dynamics.iter().map(|d| d.state.clone()).collect());
    cx.finish()?;
    Ok(AttributeSpec {
        spec: Spec {
            name: item.ident.clone(),
            states,
            input,
            params: fields
                .into_iter()
                .map(|name| Param {
                    name,
                    default: None,
                })
                .collect(),
            dynamics,
            gamma: gamma.map_or(DEFAULT_GAMMA, |(value, _)| value),
            barrier_order: barrier_order.unwrap_or(DEFAULT_BARRIER_ORDER),
            origin: Origin::Tokens,
            defaults_const: false,
        },
        spec_file: None,
    })
}

/// Reads a spec file named in the attribute and checks its parameters against the struct.
fn spec_from_file(
    path: &syn::LitStr,
    item: &ItemStruct,
    fields: &[Ident],
    manifest_dir: Option<&Path>,
) -> Result<AttributeSpec, syn::Error> {
    let relative = path.value();
    let full = match manifest_dir {
        Some(dir) => dir.join(&relative),
        None => PathBuf::from(&relative),
    };
    let text = std::fs::read_to_string(&full).map_err(|error| {
        syn::Error::new(
            path.span(),
            format!("cannot read the spec file `{relative}`: {error}; the path is relative to the crate's Cargo.toml"),
        )
    })?;
    let mut spec = Spec::from_toml(&text, &relative, path.span())?;
    let mut cx = Ctxt::new(spec.origin.clone());
    for param in &spec.params {
        if !fields.contains(&param.name) {
            cx.error_spanned(
                path,
                format!(
                    "parameter `{}` of the spec is not an `f64` field of `{}`; add `pub {}: f64` to the struct",
                    param.name, item.ident, param.name
                ),
            );
        }
    }
    cx.finish()?;
    // The struct, not the file, names the generated items.
    spec.defaults_const = fields.len() == spec.params.len();
    spec.name = item.ident.clone();
    Ok(AttributeSpec {
        spec,
        spec_file: Some(full),
    })
}

/// The struct's named `f64` fields, which are the plant's parameters.
fn f64_fields(cx: &mut Ctxt, item: &ItemStruct) -> Vec<Ident> {
    match &item.fields {
        syn::Fields::Named(named) => named
            .named
            .iter()
            .filter(|field| is_f64(&field.ty))
            .filter_map(|field| field.ident.clone())
            .collect(),
        syn::Fields::Unit => Vec::new(),
        syn::Fields::Unnamed(unnamed) => {
            cx.error_spanned(
                unnamed,
                "a plant's parameters are named `f64` fields; use `struct P { a: f64 }`",
            );
            Vec::new()
        }
    }
}

fn is_f64(ty: &syn::Type) -> bool {
    matches!(ty, syn::Type::Path(p) if p.qself.is_none() && p.path.is_ident("f64"))
}

fn ident_of(expr: &Expr) -> Option<Ident> {
    match expr {
        Expr::Path(p) if p.qself.is_none() => p.path.get_ident().cloned(),
        _ => None,
    }
}

/// A numeric literal, possibly negated.
fn number_of(expr: &Expr) -> Option<f64> {
    match expr {
        Expr::Lit(lit) => match &lit.lit {
            Lit::Int(i) => i.base10_parse::<f64>().ok(),
            Lit::Float(f) => f.base10_parse::<f64>().ok(),
            _ => None,
        },
        Expr::Unary(u) if matches!(u.op, syn::UnOp::Neg(_)) => number_of(&u.expr).map(|v| -v),
        _ => None,
    }
}
