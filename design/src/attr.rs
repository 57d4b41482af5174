//! Parses the `#[backstep::plant(...)]` attribute and its struct into a [`Spec`].
//!
//! Two forms: the right-hand sides inline (`x1 = a * x1 + x2, x2 = u, input = u`), with the
//! struct's `f64` fields as parameters; or `spec = "specs/paper.toml"`, a spec file resolved
//! against the crate's manifest directory, whose parameters must be `f64` fields of the struct.
//! With `float = "f32"` (in the attribute or the file) the parameters are `f32` fields.
//! The keys (`key::ALL`, `Keys::read`, one arm each): `spec`, `input`, `states`, `gamma`,
//! `r`, `float`, `unknown`, and a block plant's `levels`, `mass`, `mass_level` and
//! `unbounded`.

use crate::ctxt::{Ctxt, Origin};
use crate::float::FloatType;
use crate::limits;
use crate::spec::{
    DEFAULT_BARRIER_ORDER, DEFAULT_GAMMA, Dynamics, ListedName, MassSpec, Param, Spec, Unbounded,
    Unknown, key,
};
use crate::valid;
use proc_macro2::{Ident, TokenStream, TokenTree};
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
///
/// Its phases: the arguments parsed (after their tokens are measured), the float type (which
/// decides which fields are parameters), the struct's fields, every key read and checked,
/// then either the spec file or the plant's shape (an input, dynamics, valid states).
pub fn parse_attribute(
    args: TokenStream,
    item: &ItemStruct,
    manifest_dir: Option<&Path>,
) -> Result<AttributeSpec, syn::Error> {
    let args = parse_arguments(args)?;
    let mut cx = Ctxt::new(Origin::Tokens);
    let attribute_float = float_of(&args);
    let fields = struct_fields(&mut cx, item, attribute_float.unwrap_or_default());
    let mut keys = Keys::default();
    let mut seen_keys: Vec<&str> = Vec::new();
    for arg in &args {
        keys.read(&mut cx, arg, &mut seen_keys);
    }
    if let Some(path) = keys.spec_path.take() {
        // The float type is the one key the attribute may add to a spec file: precision is
        // a choice of the build (f64 to simulate, f32 for the firmware), not of the plant.
        for arg in args
            .iter()
            .filter(|arg| !arg.path.is_ident(key::SPEC) && !arg.path.is_ident(key::FLOAT))
        {
            cx.error_spanned(&arg.path, "a plant with `spec = \"…\"` takes everything from the file but `float`; remove this key or the `spec` (a spec file lists its own `unknown`)");
        }
        cx.finish()?;
        let float_arg = args.iter().find(|arg| arg.path.is_ident(key::FLOAT));
        return spec_from_file(&path, item, manifest_dir, attribute_float.zip(float_arg));
    }
    let Some(PlantShape {
        inputs,
        states,
        mass,
    }) = plant_shape(&mut cx, item, &mut keys)
    else {
        return Err(cx.fail());
    };
    let input = inputs[0].clone();
    cx.finish()?;
    Ok(AttributeSpec {
        spec: Spec {
            name: item.ident.clone(),
            states,
            inputs,
            input,
            mass,
            params: fields
                .parameters
                .into_iter()
                .map(|name| Param {
                    name,
                    default: None,
                })
                .collect(),
            unknown: keys.unknown,
            unbounded: keys.unbounded,
            dynamics: keys.dynamics,
            gamma: keys.gamma.unwrap_or(DEFAULT_GAMMA),
            barrier_order: keys.barrier_order.unwrap_or(DEFAULT_BARRIER_ORDER),
            float: attribute_float,
            origin: Origin::Tokens,
            non_parameters: fields.others,
            defaults_const: false,
        },
        spec_file: None,
    })
}

/// The attribute's `name = expression` pairs, their tokens measured first: syn's parser
/// recurses on the expression.
fn parse_arguments(args: TokenStream) -> Result<Punctuated<MetaNameValue, Token![,]>, syn::Error> {
    scan_arguments(args.clone())?;
    Punctuated::<MetaNameValue, Token![,]>::parse_terminated
        .parse2(args)
        .map_err(|e| syn::Error::new(e.span(), format!("{e}; the attribute takes `name = expression` pairs, e.g. `x1 = x2, x2 = u, input = u`")))
}

/// The float type the attribute asks for, read before the fields, which it decides; a
/// value that is not a float type is reported with the other keys.
fn float_of(args: &Punctuated<MetaNameValue, Token![,]>) -> Option<FloatType> {
    args.iter()
        .find(|arg| arg.path.is_ident(key::FLOAT))
        .and_then(|arg| match &arg.value {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Str(s), ..
            }) => valid::float_type(&s.value()).ok(),
            _ => None,
        })
}

/// The keys of the attribute as read, each checked where it is read.
#[derive(Default)]
struct Keys {
    spec_path: Option<syn::LitStr>,
    /// The input, or a block plant's inputs (`input = [tau1, tau2]`), with the value's
    /// tokens for messages.
    input: Option<Ident>,
    inputs: Option<(Vec<Ident>, Expr)>,
    states: Option<Vec<Ident>>,
    /// A block plant's levels (`levels = [[q1, q2], [w1, w2]]`), each with its tokens.
    levels: Option<Vec<(Vec<Ident>, Expr)>>,
    /// `mass = [[…], […]]` with its tokens, and `mass_level = L` (1-based) with its tokens.
    mass: Option<(Vec<Vec<Expr>>, Expr)>,
    mass_level: Option<(f64, Expr)>,
    gamma: Option<f64>,
    barrier_order: Option<u32>,
    unknown: Vec<Unknown>,
    unbounded: Vec<Unbounded>,
    dynamics: Vec<Dynamics>,
}

impl Keys {
    /// One `name = value` pair: a configuration key (once each) or a state's dynamics.
    fn read(&mut self, cx: &mut Ctxt, arg: &MetaNameValue, seen_keys: &mut Vec<&'static str>) {
        let Some(name) = arg.path.get_ident() else {
            cx.error_spanned(
                &arg.path,
                format!("expected a state name or one of {}", key_list()),
            );
            return;
        };
        let text = name.to_string();
        if let Some(&config) = key::ALL.iter().find(|k| **k == text) {
            if seen_keys.contains(&config) {
                cx.error_spanned(&arg.path, format!("`{config}` is given twice; keep one"));
                return;
            }
            seen_keys.push(config);
        }
        match text.as_str() {
            key::SPEC => self.spec(cx, &arg.value),
            key::INPUT => self.input(cx, &arg.value),
            key::STATES => self.states(cx, &arg.value),
            key::GAMMA => match number_of(&arg.value).map(valid::gamma) {
                Some(Ok(value)) => self.gamma = Some(value),
                Some(Err(message)) => cx.error_spanned(&arg.value, message),
                None => cx.error_spanned(&arg.value, "`gamma` takes a number, e.g. `gamma = 2`"),
            },
            key::FLOAT => check_float(cx, &arg.value),
            key::LEVELS => self.levels(cx, &arg.value),
            key::MASS => self.mass(cx, &arg.value),
            key::MASS_LEVEL => match number_of(&arg.value) {
                Some(level) => self.mass_level = Some((level, arg.value.clone())),
                None => cx.error_spanned(
                    &arg.value,
                    "`mass_level` takes the level the mass matrix multiplies, e.g. `mass_level = 2`",
                ),
            },
            key::UNKNOWN => {
                let hint = "`unknown` takes a list of parameter names, e.g. `unknown = [a, c]`";
                self.unknown = listed_names(cx, &arg.value, hint, "a parameter");
            }
            key::UNBOUNDED => {
                let hint = "`unbounded` takes a list of output names, e.g. `unbounded = [q2]`";
                self.unbounded = listed_names(cx, &arg.value, hint, "an output");
            }
            key::BARRIER_ORDER => match number_of(&arg.value).map(valid::barrier_order) {
                Some(Ok(value)) => self.barrier_order = Some(value),
                Some(Err(message)) => cx.error_spanned(&arg.value, message),
                None => cx.error_spanned(&arg.value, "`r` takes a positive integer, e.g. `r = 1`"),
            },
            _ => {
                if let Err(message) = valid::value_name(&text, "a state") {
                    cx.error_spanned(name, message);
                    return;
                }
                self.dynamics.push(Dynamics {
                    state: name.clone(),
                    rhs: arg.value.clone(),
                    written: quote::ToTokens::to_token_stream(&arg.value).to_string(),
                    at: String::new(),
                });
            }
        }
    }

    fn spec(&mut self, cx: &mut Ctxt, value: &Expr) {
        match value {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Str(s), ..
            }) => self.spec_path = Some(s.clone()),
            other => cx.error_spanned(other, "`spec` takes a string: the path of a TOML spec file"),
        }
    }

    fn input(&mut self, cx: &mut Ctxt, value: &Expr) {
        if let Expr::Array(array) = value {
            let mut names = Vec::new();
            for elem in &array.elems {
                match ident_of(elem) {
                    Some(ident) => {
                        if let Err(message) = valid::value_name(&ident.to_string(), "an input") {
                            cx.error_spanned(&ident, message);
                        }
                        names.push(ident);
                    }
                    None => cx.error_spanned(elem, "expected the name of an input"),
                }
            }
            self.inputs = Some((names, value.clone()));
            return;
        }
        match ident_of(value) {
            Some(ident) => {
                if let Err(message) = valid::value_name(&ident.to_string(), "the input") {
                    cx.error_spanned(&ident, message);
                }
                self.input = Some(ident);
            }
            None => cx.error_spanned(
                value,
                "`input` takes the name of the input, e.g. `input = u`",
            ),
        }
    }

    /// `levels = [[q1, q2], [w1, w2]]`: a block plant's states, level by level.
    fn levels(&mut self, cx: &mut Ctxt, value: &Expr) {
        let hint = "`levels` takes a list of levels, each a list of state names, e.g. `levels = [[q1, q2], [w1, w2]]`";
        let Expr::Array(array) = value else {
            cx.error_spanned(value, hint);
            return;
        };
        let mut levels = Vec::new();
        for level in &array.elems {
            let Expr::Array(names) = level else {
                cx.error_spanned(level, hint);
                continue;
            };
            let mut states = Vec::new();
            for elem in &names.elems {
                match ident_of(elem) {
                    Some(ident) => states.push(ident),
                    None => cx.error_spanned(elem, "expected a state name"),
                }
            }
            levels.push((states, level.clone()));
        }
        self.levels = Some(levels);
    }

    /// `mass = [[m11, m12], [m21, m22]]`: the mass matrix's rows of expressions.
    fn mass(&mut self, cx: &mut Ctxt, value: &Expr) {
        let hint = "`mass` takes the mass matrix as rows of expressions, e.g. `mass = [[p1 + p3 * q2.cos(), p2], [p2, p2]]`";
        let Expr::Array(array) = value else {
            cx.error_spanned(value, hint);
            return;
        };
        let mut rows = Vec::new();
        for row in &array.elems {
            match row {
                Expr::Array(entries) => rows.push(entries.elems.iter().cloned().collect()),
                other => cx.error_spanned(other, hint),
            }
        }
        self.mass = Some((rows, value.clone()));
    }

    fn states(&mut self, cx: &mut Ctxt, value: &Expr) {
        match value {
            Expr::Array(array) => {
                let mut names = Vec::new();
                for elem in &array.elems {
                    match ident_of(elem) {
                        Some(ident) => names.push(ident),
                        None => cx.error_spanned(elem, "expected a state name"),
                    }
                }
                self.states = Some(names);
            }
            other => cx.error_spanned(
                other,
                "`states` takes a list of names in order, e.g. `states = [x1, x2]`",
            ),
        }
    }
}

/// `unknown = [a, c]` (the parameters the adaptive laws estimate) or `unbounded = [q2]` (the
/// outputs the barrier law leaves free): a list of names, each of `what`; `hint` says so.
fn listed_names(cx: &mut Ctxt, value: &Expr, hint: &str, what: &str) -> Vec<ListedName> {
    let Expr::Array(array) = value else {
        cx.error_spanned(value, hint);
        return Vec::new();
    };
    let mut names = Vec::new();
    for elem in &array.elems {
        match ident_of(elem) {
            Some(name) => names.push(ListedName {
                name,
                at: String::new(),
            }),
            None => cx.error_spanned(elem, format!("expected the name of {what}")),
        }
    }
    names
}

/// `float = "f32"`: a string naming a float type.
fn check_float(cx: &mut Ctxt, value: &Expr) {
    match value {
        Expr::Lit(syn::ExprLit {
            lit: Lit::Str(s), ..
        }) => {
            if let Err(message) = valid::float_type(&s.value()) {
                cx.error_spanned(s, message);
            }
        }
        other => cx.error_spanned(
            other,
            "`float` takes a string, \"f64\" (the default) or \"f32\", e.g. `float = \"f32\"`",
        ),
    }
}

/// A plant written in the attribute: its input and its states (the keys of its dynamics in
/// order, unless `states` lists them), with every problem of its shape reported; `None`
/// when it names no input, which nothing after can do without.
fn plant_shape(cx: &mut Ctxt, item: &ItemStruct, keys: &mut Keys) -> Option<PlantShape> {
    if keys.levels.is_some() || keys.inputs.is_some() || keys.mass.is_some() {
        return block_shape(cx, item, keys);
    }
    let Some(input) = keys.input.take() else {
        cx.error_spanned(
            &item.ident,
            "the plant names no input; add `input = u` to the attribute (or use `spec = \"file.toml\"`)",
        );
        return None;
    };
    if keys.dynamics.is_empty() {
        cx.error_spanned(
            &item.ident,
            "the plant has no dynamics; write each right-hand side, e.g. `x1 = x2, x2 = u`",
        );
    }
    let explicit_states = keys.states.is_some();
    let states = keys
        .states
        .take()
        .unwrap_or_else(|| keys.dynamics.iter().map(|d| d.state.clone()).collect());
    if explicit_states {
        check_state_names(cx, &states);
    }
    if let Err(message) = valid::order(states.len()) {
        cx.error_spanned(&item.ident, message);
    }
    Some(PlantShape {
        inputs: vec![input],
        states,
        mass: None,
    })
}

/// The shape of a plant written in the attribute: its inputs, its states in order, and a
/// block plant's mass matrix.
struct PlantShape {
    inputs: Vec<Ident>,
    states: Vec<Ident>,
    mass: Option<MassSpec>,
}

/// Listed state names must be names, and none a configuration key.
fn check_state_names(cx: &mut Ctxt, states: &[Ident]) {
    for state in states {
        let name = state.to_string();
        if key::ALL.contains(&name.as_str()) {
            cx.error_spanned(
                state,
                format!(
                    "`{name}` configures the attribute, so it cannot name a state; rename the state"
                ),
            );
        } else if let Err(message) = valid::value_name(&name, "a state") {
            cx.error_spanned(state, message);
        }
    }
}

/// A block plant written in the attribute (docs/mimo.md): `levels`, a list of inputs and,
/// optionally, `mass` with `mass_level`, each refusal spanned on its value.
fn block_shape(cx: &mut Ctxt, item: &ItemStruct, keys: &mut Keys) -> Option<PlantShape> {
    let (inputs, input_tokens) = match (keys.inputs.take(), keys.input.take()) {
        (Some(many), _) => many,
        (None, Some(one)) => (vec![one.clone()], syn::parse_quote!(#one)),
        (None, None) => {
            cx.error_spanned(
                &item.ident,
                "the plant names no inputs; add `input = [u1, u2]` to the attribute, one per state of a level",
            );
            return None;
        }
    };
    if keys.states.is_some() {
        cx.error_spanned(
            &item.ident,
            "give the states once: as `levels = [[…], […]]` for a plant of several inputs, or as `states = […]` for one",
        );
    }
    let Some(levels) = keys.levels.take() else {
        cx.error_spanned(
            &input_tokens,
            "a plant of several inputs lists its states level by level: add `levels = [[q1, q2], [w1, w2]]`, one state per input in each level",
        );
        return None;
    };
    let width = levels.first().map_or(0, |(level, _)| level.len());
    for (index, (level, tokens)) in levels.iter().enumerate() {
        if level.len() != width || width == 0 {
            cx.error_spanned(
                tokens,
                format!(
                    "level {} has {} states but level 1 has {width}; every level holds one state per input",
                    index + 1,
                    level.len()
                ),
            );
        }
    }
    if let Err(message) = valid::input_count(width) {
        cx.error_spanned(&input_tokens, message);
    }
    if inputs.len() != width {
        cx.error_spanned(
            &input_tokens,
            format!(
                "{} inputs are named, but each level has {width} states; give one input per state of a level",
                inputs.len()
            ),
        );
    }
    if let Err(message) = valid::order(levels.len()) {
        cx.error_spanned(&item.ident, message);
    }
    let states: Vec<Ident> = levels.into_iter().flat_map(|(level, _)| level).collect();
    check_state_names(cx, &states);
    let mass = attribute_mass(cx, keys, states.len() / width.max(1), width);
    Some(PlantShape {
        inputs,
        states,
        mass,
    })
}

/// `mass` and `mass_level` together: an m x m matrix on a level that exists.
fn attribute_mass(cx: &mut Ctxt, keys: &mut Keys, levels: usize, width: usize) -> Option<MassSpec> {
    match (keys.mass.take(), keys.mass_level.take()) {
        (None, None) => None,
        (Some((_, tokens)), None) => {
            cx.error_spanned(&tokens, "`mass` needs `mass_level`, the level whose equations it multiplies, e.g. `mass_level = 2`");
            None
        }
        (None, Some((_, tokens))) => {
            cx.error_spanned(
                &tokens,
                "`mass_level` needs `mass`, the matrix, e.g. `mass = [[m11, m12], [m21, m22]]`",
            );
            None
        }
        (Some((matrix, tokens)), Some((level, level_tokens))) => {
            let level = match valid::mass_level(level, levels) {
                Ok(level) => level,
                Err(message) => {
                    cx.error_spanned(&level_tokens, message);
                    return None;
                }
            };
            if matrix.len() != width || matrix.iter().any(|row| row.len() != width) {
                cx.error_spanned(
                    &tokens,
                    format!("a mass matrix is square, m x m = {width} x {width} for a plant of {width} inputs; give {width} rows of {width} entries"),
                );
                return None;
            }
            Some(MassSpec {
                level,
                matrix,
                at: String::new(),
            })
        }
    }
}

/// `` `input`, `spec`, `states`, `gamma`, `r` ``, for messages.
fn key_list() -> String {
    key::ALL
        .iter()
        .map(|k| format!("`{k}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Measures each `key = value` argument's value tokens against the limits, before syn parses
/// them: a right-hand side too long or too deep is an error spanned on its first offending
/// token, naming the state.
fn scan_arguments(args: TokenStream) -> Result<(), syn::Error> {
    let mut cx = Ctxt::new(Origin::Tokens);
    for (name, value) in arguments(args) {
        if let Err(limit) = limits::scan_tokens(value.into_iter().collect()) {
            let state = name
                .as_ref()
                .map_or_else(String::new, |n| format!("in the dynamics of {n}: "));
            cx.error_at(limit.span, format!("{state}{}", limit.message));
        }
    }
    cx.finish()
}

/// The attribute's arguments split at top-level commas, without parsing them: each as its key
/// (when it starts `key =`) and its value's tokens (everything after the `=`, or the whole
/// argument when it has none, so that nothing escapes the pre-scan).
fn arguments(args: TokenStream) -> Vec<(Option<Ident>, Vec<TokenTree>)> {
    let mut segments: Vec<Vec<TokenTree>> = Vec::new();
    let mut segment = Vec::new();
    for tree in args {
        match &tree {
            TokenTree::Punct(p) if p.as_char() == ',' => {
                segments.push(std::mem::take(&mut segment))
            }
            _ => segment.push(tree),
        }
    }
    segments.push(segment);
    segments
        .into_iter()
        .map(|mut segment| match (segment.first(), segment.get(1)) {
            (Some(TokenTree::Ident(key)), Some(TokenTree::Punct(eq))) if eq.as_char() == '=' => {
                let key = key.clone();
                (Some(key), segment.split_off(2))
            }
            _ => (None, segment),
        })
        .collect()
}

/// Reads a spec file named in the attribute and checks its parameters against the struct.
/// `attribute_float` is the attribute's `float`, with its argument for the error's span.
fn spec_from_file(
    path: &syn::LitStr,
    item: &ItemStruct,
    manifest_dir: Option<&Path>,
    attribute_float: Option<(FloatType, &MetaNameValue)>,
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
    if let Some((float, arg)) = attribute_float {
        match spec.float {
            Some(file) if file != float => {
                return Err(syn::Error::new_spanned(
                    arg,
                    format!(
                        "the spec file asks for `float = \"{}\"` and the attribute for `\"{}\"`; keep one",
                        file.name(),
                        float.name()
                    ),
                ));
            }
            _ => spec.float = Some(float),
        }
    }
    let float = spec.float.unwrap_or_default();
    let mut cx = Ctxt::new(Origin::Tokens);
    let fields = struct_fields(&mut cx, item, float);
    cx.finish()?;
    let mut cx = Ctxt::new(spec.origin.clone());
    for param in &spec.params {
        if !fields.parameters.contains(&param.name) {
            let ty = float.name();
            cx.error_spanned(
                path,
                format!(
                    "parameter `{}` of the spec is not an `{ty}` field of `{}`; add `pub {}: {ty}` to the struct",
                    param.name, item.ident, param.name
                ),
            );
        }
    }
    cx.finish()?;
    // The struct, not the file, names the generated items.
    spec.defaults_const = fields.parameters.len() == spec.params.len();
    spec.non_parameters = fields.others.clone();
    spec.name = item.ident.clone();
    Ok(AttributeSpec {
        spec,
        spec_file: Some(full),
    })
}

/// The struct's named fields: those of the float type are the plant's parameters; the others are
/// kept, with their types, so that a right-hand side naming one is told why it cannot.
struct Fields {
    parameters: Vec<Ident>,
    others: Vec<(String, String)>,
}

fn struct_fields(cx: &mut Ctxt, item: &ItemStruct, float: FloatType) -> Fields {
    let mut fields = Fields {
        parameters: Vec::new(),
        others: Vec::new(),
    };
    match &item.fields {
        syn::Fields::Named(named) => {
            for field in &named.named {
                let Some(ident) = field.ident.clone() else {
                    continue;
                };
                if is_float(&field.ty, float) {
                    if let Err(message) = valid::value_name(&ident.to_string(), "a parameter") {
                        cx.error_spanned(&ident, message);
                    }
                    fields.parameters.push(ident);
                } else {
                    let ty = &field.ty;
                    fields
                        .others
                        .push((ident.to_string(), quote::quote!(#ty).to_string()));
                }
            }
        }
        syn::Fields::Unit => {}
        syn::Fields::Unnamed(unnamed) => cx.error_spanned(
            unnamed,
            format!(
                "a plant's parameters are named `{ty}` fields; use `struct P {{ a: {ty} }}`",
                ty = float.name()
            ),
        ),
    }
    fields
}

/// The float type, `f64` say, or the primitive by its full path (`core::primitive::f64`,
/// `::std::primitive::f64`), which a crate that shadows `f64` writes.
fn is_float(ty: &syn::Type, float: FloatType) -> bool {
    let name = float.name();
    let syn::Type::Path(p) = ty else {
        return false;
    };
    if p.qself.is_some() {
        return false;
    }
    let segments: Vec<String> = p
        .path
        .segments
        .iter()
        .map(|s| s.ident.to_string())
        .collect();
    match segments.as_slice() {
        [only] => only == name && p.path.leading_colon.is_none(),
        [krate, primitive, float] => {
            matches!(krate.as_str(), "core" | "std") && primitive == "primitive" && float == name
        }
        _ => false,
    }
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

/// The shape of a plant whose attribute has errors, read leniently, for the fallback
/// expansion: the states (from `states = [...]`, or the keys in order), the input, and,
/// for `spec = "…"`, the file's `states` and `input`. `None` when they cannot be known.
pub fn fallback_shape(
    args: TokenStream,
    item: &ItemStruct,
    manifest_dir: Option<&Path>,
) -> Option<crate::emit::FallbackShape> {
    let mut shape = LenientShape::from_arguments(args);
    if let Some(relative) = shape.spec_file.take() {
        shape.read_spec_file(&relative, manifest_dir)?;
    }
    let states = shape.listed.unwrap_or(shape.keys);
    let valid = |name: &str| valid::value_name(name, "a name").is_ok();
    let usable = !states.is_empty()
        && valid::order(states.len()).is_ok()
        && states.iter().all(|s| valid(s))
        && shape.input.as_deref().is_some_and(valid);
    usable.then(|| crate::emit::FallbackShape {
        name: item.ident.clone(),
        states,
        input: shape.input.unwrap_or_default(),
        float: shape.float.unwrap_or_default(),
        unknown: shape.unknown,
    })
}

/// What an attribute with errors says of its plant's shape, each key read if it can be.
#[derive(Default)]
struct LenientShape {
    /// The right-hand sides' keys, in order: the states where `states` is not given.
    keys: Vec<String>,
    listed: Option<Vec<String>>,
    input: Option<String>,
    spec_file: Option<String>,
    float: Option<FloatType>,
    /// The names `unknown` lists, when they are names.
    unknown: Vec<String>,
}

impl LenientShape {
    fn from_arguments(args: TokenStream) -> LenientShape {
        let mut shape = LenientShape::default();
        let string_of = |literal: &proc_macro2::Literal| {
            syn::parse_str::<syn::LitStr>(&literal.to_string())
                .ok()
                .map(|s| s.value())
        };
        for (key, value) in arguments(args) {
            let Some(key) = key else {
                continue;
            };
            match (key.to_string().as_str(), value.as_slice()) {
                (key::INPUT, [TokenTree::Ident(name)]) => shape.input = Some(name.to_string()),
                (key::STATES, [TokenTree::Group(group)]) => {
                    let names = group.stream().into_iter().filter_map(|t| match t {
                        TokenTree::Ident(name) => Some(name.to_string()),
                        _ => None,
                    });
                    shape.listed = Some(names.collect());
                }
                (key::SPEC, [TokenTree::Literal(literal)]) => shape.spec_file = string_of(literal),
                (key::FLOAT, [TokenTree::Literal(literal)]) => {
                    shape.float = string_of(literal).and_then(|s| valid::float_type(&s).ok());
                }
                (key::INPUT | key::STATES | key::SPEC | key::FLOAT, _) => {}
                (key::UNKNOWN, [TokenTree::Group(group)]) => {
                    let names = group.stream().into_iter().filter_map(|t| match t {
                        TokenTree::Ident(name) => Some(name.to_string()),
                        _ => None,
                    });
                    shape.unknown = names.collect();
                }
                (key::GAMMA | key::BARRIER_ORDER | key::UNKNOWN, _) => {}
                (other, _) => shape.keys.push(other.to_owned()),
            }
        }
        shape
    }

    /// The spec file's states, input and (unless the attribute gave one) float type.
    fn read_spec_file(&mut self, relative: &str, manifest_dir: Option<&Path>) -> Option<()> {
        #[derive(serde::Deserialize)]
        struct Shape {
            states: Vec<String>,
            input: String,
            float: Option<String>,
            #[serde(default)]
            unknown: Vec<String>,
        }
        let full = match manifest_dir {
            Some(dir) => dir.join(relative),
            None => PathBuf::from(relative),
        };
        let text = std::fs::read_to_string(full).ok()?;
        let table: toml::Table = toml::from_str(&text).ok()?;
        let shape: Shape = table.try_into().ok()?;
        self.listed = Some(shape.states);
        self.input = Some(shape.input);
        self.unknown = shape.unknown;
        if self.float.is_none() {
            self.float = shape.float.and_then(|s| valid::float_type(&s).ok());
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec_file(body: &str) -> (tempfile::TempDir, String) {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let text = format!(
            "name = \"P\"\nstates = [\"x1\"]\ninput = \"u\"\n{body}\n[params]\na = 0.5\n\n[dynamics]\nx1 = \"a * x1 + u\"\n"
        );
        std::fs::write(dir.path().join("p.toml"), text).expect("written");
        (dir, "p.toml".to_owned())
    }

    fn parse(
        args: TokenStream,
        item: TokenStream,
        dir: &Path,
    ) -> Result<AttributeSpec, syn::Error> {
        let item: ItemStruct = syn::parse2(item).expect("a struct");
        parse_attribute(args, &item, Some(dir))
    }

    /// The attribute may give a spec file its float type, or repeat the file's; a
    /// disagreement is an error on the attribute's argument.
    #[test]
    fn the_attribute_and_the_file_agree_on_the_float_type() {
        let (dir, path) = spec_file("float = \"f32\"");
        let f32_struct = quote::quote!(
            struct P {
                a: f32,
            }
        );
        let agreed = parse(
            quote::quote!(spec = #path, float = "f32"),
            f32_struct.clone(),
            dir.path(),
        )
        .expect("agrees");
        assert_eq!(agreed.spec.float, Some(FloatType::F32));
        let from_file =
            parse(quote::quote!(spec = #path), f32_struct.clone(), dir.path()).expect("file");
        assert_eq!(from_file.spec.float, Some(FloatType::F32));
        let message = parse(
            quote::quote!(spec = #path, float = "f64"),
            f32_struct,
            dir.path(),
        )
        .err()
        .expect("a conflict")
        .to_string();
        assert!(message.contains("keep one"), "{message}");

        // A file without `float` takes the attribute's, and its parameters are f32 fields.
        let (dir, path) = spec_file("");
        let f64_struct = quote::quote!(
            struct P {
                a: f64,
            }
        );
        let message = parse(
            quote::quote!(spec = #path, float = "f32"),
            f64_struct,
            dir.path(),
        )
        .err()
        .expect("a is not an f32 field")
        .to_string();
        assert!(message.contains("`f32` field"), "{message}");
    }
}
