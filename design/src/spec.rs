//! The plant spec as the user wrote it: names and right-hand sides, before any checking.
//!
//! Two front doors lead here: the TOML spec file ([`Spec::from_toml`]) and the attribute's
//! tokens (`attr.rs`). Both produce the same [`Spec`], which `model.rs` then lowers and checks.

use crate::ctxt::{Ctxt, Origin};
use crate::float::FloatType;
use crate::limits::{self, MAX_RHS_CHARS};
use crate::valid;
use proc_macro2::{Ident, Span};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// The attribute's configuration keys, named once: the match arms of `attr.rs`, the list of
/// words that cannot name a state and the help message all read these.
pub mod key {
    pub const INPUT: &str = "input";
    pub const SPEC: &str = "spec";
    pub const STATES: &str = "states";
    pub const GAMMA: &str = "gamma";
    pub const BARRIER_ORDER: &str = "r";
    pub const FLOAT: &str = "float";
    pub const UNKNOWN: &str = "unknown";
    /// A block plant's states, level by level (docs/mimo.md).
    pub const LEVELS: &str = "levels";
    /// A block plant's mass matrix, and the level it multiplies.
    pub const MASS: &str = "mass";
    pub const MASS_LEVEL: &str = "mass_level";
    /// The outputs the barrier law leaves without bounds (several inputs only).
    pub const UNBOUNDED: &str = "unbounded";
    /// Every configuration key, in the order the help message lists them.
    pub const ALL: [&str; 11] = [
        INPUT,
        SPEC,
        STATES,
        GAMMA,
        BARRIER_ORDER,
        FLOAT,
        UNKNOWN,
        LEVELS,
        MASS,
        MASS_LEVEL,
        UNBOUNDED,
    ];
}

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

/// A name a spec lists (an unknown parameter, an unbounded output): `at` says where, for the
/// messages about it (` (line N)` in a spec file, empty in the attribute, whose errors are
/// spanned on the name itself).
#[derive(Clone, Debug)]
pub struct ListedName {
    pub name: Ident,
    pub at: String,
}

/// A parameter the adaptive laws estimate, as the spec names it.
pub type Unknown = ListedName;

/// An output the barrier law leaves without bounds (docs/mimo.md), as the spec names it.
pub type Unbounded = ListedName;

/// One right-hand side: the state it belongs to, its expression, and its text as written
/// (the spec file's string, or the attribute's tokens), for the C header's comment.
#[derive(Clone)]
pub struct Dynamics {
    pub state: Ident,
    pub rhs: syn::Expr,
    pub written: String,
    /// Where it is, for messages: ` (line N)` in a spec file, empty in the attribute (whose
    /// errors are spanned on the expression).
    pub at: String,
}

/// A level given in mass-matrix form (`[mass]`): M(X_1..X_L) X_L' = that level's rows of
/// `[dynamics]`, so F_L = M^-1 times the rows' drift and G_L = M^-1 times their coefficients
/// of the next level (or the inputs).
#[derive(Clone)]
pub struct MassSpec {
    /// The level, 0-based (the file's `level` is 1-based).
    pub level: usize,
    /// M's rows, each m entries.
    pub matrix: Vec<Vec<syn::Expr>>,
    /// Where the table is, for messages (` (line N)` in a spec file).
    pub at: String,
}

/// A plant spec as written. Nothing here has been checked beyond its syntax.
#[derive(Clone)]
pub struct Spec {
    pub name: Ident,
    /// States in order, level by level (each level's m channels in order); y is the first
    /// level.
    pub states: Vec<Ident>,
    /// The first input: the single-input spec's one.
    pub input: Ident,
    /// Every input, in order: `[input]` for a single-input spec, m names for a spec whose
    /// `states` is a list of levels of m states each.
    pub inputs: Vec<Ident>,
    /// A level in mass-matrix form, if the spec gives one.
    pub mass: Option<MassSpec>,
    pub params: Vec<Param>,
    /// The parameters the adaptive laws estimate, in the order the spec lists them (the
    /// order of theta_hat everywhere). Empty for a plant known exactly.
    pub unknown: Vec<Unknown>,
    /// The outputs the barrier law leaves without bounds, in the order the spec lists them:
    /// each one's W_1j is z_1j^2 / 2 and its kbar_j 0 (docs/mimo.md). Empty for every output
    /// bounded, which is every single-input spec.
    pub unbounded: Vec<Unbounded>,
    /// Right-hand sides in the order they were written.
    pub dynamics: Vec<Dynamics>,
    pub gamma: f64,
    pub barrier_order: u32,
    /// The float type of the generated code, when the spec names one (f64 when it does not).
    pub float: Option<FloatType>,
    pub origin: Origin,
    /// Fields of the struct that are not `f64` and so are not parameters, with their types as
    /// written: a right-hand side that names one gets a message that says why.
    pub non_parameters: Vec<(String, String)>,
    /// Whether to generate `SPEC_DEFAULTS`, a value of the struct with the file's parameter
    /// values: only for a spec file whose parameters are exactly the struct's fields.
    pub defaults_const: bool,
}

/// The TOML spec file format. It is a contract: keep these keys, add only optional ones.
/// Values are [`Spanned`] so that a value out of range is reported with its line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlSpec {
    name: Spanned<String>,
    states: Spanned<TomlStates>,
    input: Spanned<TomlInput>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<f64>>,
    dynamics: BTreeMap<String, Spanned<String>>,
    /// Optional: the exponent gamma of h(u); default 2.
    gamma: Option<Spanned<f64>>,
    /// Optional: the barrier exponent r of the constrained design; default 1. Read as a
    /// float so that any number written is checked by the validator, not wrapped by a cast.
    r: Option<Spanned<f64>>,
    /// Optional: "f64" (the default) or "f32", the float type of the generated code.
    float: Option<Spanned<String>>,
    /// Optional: the parameters the adaptive laws estimate on line.
    #[serde(default)]
    unknown: Vec<Spanned<String>>,
    /// Optional: a level in mass-matrix form (plants with several inputs, docs/mimo.md).
    mass: Option<TomlMass>,
    /// Optional: the outputs the barrier law leaves without bounds (several inputs only).
    #[serde(default)]
    unbounded: Vec<Spanned<String>>,
}

/// `states`: a flat list (one input), or a list of levels of m names each (m inputs).
#[derive(Deserialize)]
#[serde(untagged)]
enum TomlStates {
    Flat(Vec<String>),
    Levels(Vec<Vec<String>>),
}

/// `input`: one name, or a list of m names.
#[derive(Deserialize)]
#[serde(untagged)]
enum TomlInput {
    One(String),
    Many(Vec<String>),
}

/// `[mass]`: M(X_1..X_L) X_L' = level L's rows of `[dynamics]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlMass {
    /// The level, 1-based; read as a float so that any number is checked, not cast.
    level: Spanned<f64>,
    matrix: Spanned<Vec<Vec<Spanned<String>>>>,
}

/// A TOML file's text, for turning byte offsets into line numbers: the spec files' messages
/// and the CLI's scenario files' name the line of the value they are about.
pub struct TomlText<'a> {
    text: &'a str,
}

impl<'a> TomlText<'a> {
    pub fn new(text: &'a str) -> TomlText<'a> {
        TomlText { text }
    }

    /// The 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    /// ` (line N)` for a spanned value.
    pub fn at<T>(&self, value: &Spanned<T>) -> String {
        format!(" (line {})", self.line(value.span().start))
    }

    /// A parse error of the file `file` as one message: `` file: `key` (line N): message``
    /// where the error lies in a value or a key (a wrong type, a missing or unknown field), so
    /// that it names the key as every other message does; `file: not a valid {what} (line
    /// N): message` where the text is not TOML at all.
    pub fn parse_error(&self, file: &str, what: &str, error: &toml::de::Error) -> String {
        let message = error.message().trim_end();
        let Some(span) = error.span() else {
            return format!("{file}: not a valid {what}: {message}");
        };
        let line = self.line(span.start);
        match self.key_at(span.start) {
            Some(key) => format!("{file}: `{key}` (line {line}): {message}"),
            None => format!("{file}: not a valid {what} (line {line}): {message}"),
        }
    }

    /// The dotted path (`explore.count`, `x0[1]`, `robust."truth.a"`) of the key whose key or
    /// value is the smallest span holding the byte `offset`, when the text parses as TOML.
    ///
    /// A table written with a header spans only its header, so every entry is searched, not
    /// only those inside their parent's span; the search keeps its own stack, so it needs no
    /// recursion however deep the nesting.
    fn key_at(&self, offset: usize) -> Option<String> {
        use toml::de::{DeTable, DeValue};
        let root = DeTable::parse(self.text).ok()?;
        let mut best: Option<(usize, String)> = None;
        let mut consider = |span: std::ops::Range<usize>, path: &str| {
            if span.contains(&offset) && best.as_ref().is_none_or(|(len, _)| span.len() < *len) {
                best = Some((span.len(), path.to_owned()));
            }
        };
        let mut stack: Vec<(String, &DeTable<'_>)> = vec![(String::new(), root.get_ref())];
        while let Some((prefix, table)) = stack.pop() {
            for (key, value) in table.iter() {
                let mut path = if prefix.is_empty() {
                    quoted_key(key.get_ref())
                } else {
                    format!("{prefix}.{}", quoted_key(key.get_ref()))
                };
                consider(key.span(), &path);
                consider(value.span(), &path);
                // An array's items by index, arrays of arrays too, down to a table or a value.
                let mut items: Vec<(String, &toml::Spanned<DeValue<'_>>)> = vec![];
                let mut value = value;
                loop {
                    match value.get_ref() {
                        DeValue::Table(inner) => stack.push((path.clone(), inner)),
                        DeValue::Array(array) => {
                            for (index, item) in array.iter().enumerate() {
                                let at = format!("{path}[{index}]");
                                consider(item.span(), &at);
                                items.push((at, item));
                            }
                        }
                        _ => {}
                    }
                    let Some((next_path, next)) = items.pop() else {
                        break;
                    };
                    path = next_path;
                    value = next;
                }
            }
        }
        best.map(|(_, path)| path)
    }
}

/// A TOML key as a path segment: bare where TOML allows it, quoted otherwise.
fn quoted_key(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if bare {
        key.to_owned()
    } else {
        format!("{key:?}")
    }
}

impl Spec {
    /// Each state's right-hand side as written, `x1' = …`, in the order of `states` (the C
    /// header's comment); a state without one reads `x1' = `, which a checked spec never has.
    pub fn dynamics_as_written(&self) -> Vec<String> {
        (self.states.iter())
            .map(|state| {
                let written = (self.dynamics.iter())
                    .find(|d| d.state == *state)
                    .map_or("", |d| d.written.as_str());
                format!("{state}' = {written}")
            })
            .collect()
    }

    /// Reads a TOML spec. `path` names the file in messages; `anchor` is where macro errors point.
    ///
    /// Every value is validated here, where it enters (`valid.rs`), and every right-hand side
    /// is measured against the limits of `limits.rs` before syn parses it. The phases are
    /// `Reader`'s methods, one per key, each reporting into one context so one pass reports
    /// every mistake.
    pub fn from_toml(text: &str, path: &str, anchor: Span) -> Result<Spec, syn::Error> {
        let origin = Origin::File {
            path: path.to_owned(),
            anchor,
        };
        let source = TomlText::new(text);
        let raw: TomlSpec = toml::from_str(text).map_err(|error| {
            syn::Error::new(anchor, source.parse_error(path, "spec file", &error))
        })?;
        let mut reader = Reader {
            cx: Ctxt::new(origin.clone()),
            source,
            anchor,
        };
        let name = reader.name(&raw);
        let (states, width) = reader.states(&raw);
        let inputs = reader.inputs(&raw, width);
        let input = inputs
            .first()
            .cloned()
            .unwrap_or_else(|| Ident::new("invalid", Span::call_site()));
        // A level count is only known where the levels are whole.
        let mass = if reader.cx.has_errors() {
            None
        } else {
            reader.mass(&raw, states.len(), width)
        };
        let params = reader.params(&raw);
        // Whether the unknowns fit the inputs is `check::no_unknowns_with_several_inputs`.
        let unknown = reader.unknown(&raw);
        let unbounded = reader.unbounded(&raw);
        let gamma = reader.gamma(&raw);
        let barrier_order = reader.barrier_order(&raw);
        let float = reader.float(&raw);
        let dynamics = reader.dynamics(&raw);
        reader.cx.finish()?;
        Ok(Spec {
            name,
            states,
            input,
            inputs,
            mass,
            params,
            unknown,
            unbounded,
            dynamics,
            gamma,
            barrier_order,
            float,
            origin,
            non_parameters: Vec::new(),
            defaults_const: false,
        })
    }
}

/// The reader of a spec file's keys: each checked by `valid.rs`, every problem reported with
/// its key and line into one context.
struct Reader<'a> {
    cx: Ctxt,
    source: TomlText<'a>,
    anchor: Span,
}

impl Reader<'_> {
    fn report(&mut self, message: String) {
        self.cx.error_at(self.anchor, message);
    }

    /// A name of the file (a state's, the input's, a parameter's) as an identifier, or a
    /// placeholder where it is not one.
    fn named_at(&mut self, text: &str, what: &str, key: &str, at: String) -> Ident {
        match valid::value_name(text, what) {
            Ok(()) => Ident::new(text, Span::call_site()),
            Err(message) => {
                self.report(format!("{key}{at}: {message}"));
                Ident::new("invalid", Span::call_site())
            }
        }
    }

    /// `name`: the plant's type name.
    fn name(&mut self, raw: &TomlSpec) -> Ident {
        match valid::type_name(raw.name.get_ref()) {
            Ok(()) => Ident::new(raw.name.get_ref(), Span::call_site()),
            Err(message) => {
                let at = self.source.at(&raw.name);
                self.report(format!("`name`{at}: {message}"));
                Ident::new("InvalidName", Span::call_site())
            }
        }
    }

    /// `states`: the names, flat, level by level, and each level's width m (1 for a flat
    /// list). Levels must share one width, within `limits::MAX_INPUTS`, and their number
    /// the order limit.
    fn states(&mut self, raw: &TomlSpec) -> (Vec<Ident>, usize) {
        let at = self.source.at(&raw.states);
        let (names, levels, width): (Vec<&String>, usize, usize) = match raw.states.get_ref() {
            TomlStates::Flat(names) => (names.iter().collect(), names.len(), 1),
            TomlStates::Levels(levels) => {
                let width = levels.first().map_or(0, Vec::len);
                for (index, level) in levels.iter().enumerate() {
                    if level.len() != width {
                        self.report(format!(
                            "`states`{at}: level {} has {} states but level 1 has {width}; every level holds one state per input",
                            index + 1,
                            level.len()
                        ));
                    }
                }
                if width == 0 && !levels.is_empty() {
                    self.report(format!(
                        "`states`{at}: level 1 is empty; every level holds one state per input"
                    ));
                }
                (
                    levels.iter().flatten().collect(),
                    levels.len(),
                    width.max(1),
                )
            }
        };
        if let Err(message) = valid::order(levels) {
            self.report(format!("`states`{at}: {message}"));
        }
        if let Err(message) = valid::input_count(width) {
            self.report(format!("`states`{at}: {message}"));
        }
        let states = names
            .into_iter()
            .map(|s| self.named_at(s, "a state", "`states`", at.clone()))
            .collect();
        (states, width)
    }

    /// `input`: one name, or a list of one name per state of a level.
    fn inputs(&mut self, raw: &TomlSpec, width: usize) -> Vec<Ident> {
        let at = self.source.at(&raw.input);
        let names: Vec<&String> = match raw.input.get_ref() {
            TomlInput::One(name) => vec![name],
            TomlInput::Many(names) => names.iter().collect(),
        };
        if names.len() != width {
            let levels = if width == 1 {
                "`states` is a flat list, one state per level, so the plant takes one input"
                    .to_owned()
            } else {
                format!("each level of `states` has {width} states, so the plant takes {width}")
            };
            self.report(format!(
                "`input`{at}: {} inputs are named, but {levels}; give one input per state of a level",
                names.len()
            ));
        }
        names
            .into_iter()
            .map(|name| self.named_at(name, "an input", "`input`", at.clone()))
            .collect()
    }

    /// `[mass]`: a level that exists, and an m x m matrix of expressions.
    fn mass(&mut self, raw: &TomlSpec, states: usize, width: usize) -> Option<MassSpec> {
        let mass = raw.mass.as_ref()?;
        let levels = states / width.max(1);
        let at = self.source.at(&mass.level);
        let level = *mass.level.get_ref();
        let level = match valid::mass_level(level, levels) {
            Ok(level) => level,
            Err(message) => {
                self.report(format!("`mass.level`{at}: {message}"));
                return None;
            }
        };
        let at = self.source.at(&mass.matrix);
        let rows = mass.matrix.get_ref();
        if rows.len() != width || rows.iter().any(|row| row.len() != width) {
            let shape: Vec<String> = rows.iter().map(|row| row.len().to_string()).collect();
            self.report(format!(
                "`mass.matrix`{at}: {} rows of [{}] entries, but a mass matrix is square, m x m = {width} x {width} for a plant of {width} inputs",
                rows.len(),
                shape.join(", ")
            ));
            return None;
        }
        let mut matrix = Vec::with_capacity(width);
        for (r, row) in rows.iter().enumerate() {
            let mut parsed = Vec::with_capacity(width);
            for (c, entry) in row.iter().enumerate() {
                let entry_at = self.source.at(entry);
                match parse_rhs(entry.get_ref()) {
                    Ok(expr) => parsed.push(expr),
                    Err(message) => self.report(format!(
                        "`mass.matrix[{r}][{c}]`{entry_at}: the entry {message}"
                    )),
                }
            }
            matrix.push(parsed);
        }
        Some(MassSpec {
            level,
            matrix,
            at: self.source.at(&mass.level),
        })
    }

    /// `[params]`: each name and value.
    fn params(&mut self, raw: &TomlSpec) -> Vec<Param> {
        let mut params = Vec::with_capacity(raw.params.len());
        for (key, value) in &raw.params {
            let at = self.source.at(value);
            let name = self.named_at(key, "a parameter", "[params]", at.clone());
            let default = match valid::param_value(key, *value.get_ref()) {
                Ok(v) => Some(v),
                Err(message) => {
                    self.report(format!("[params] `{key}`{at}: {message}"));
                    None
                }
            };
            params.push(Param { name, default });
        }
        params
    }

    /// `unknown`: each a name; whether each is a parameter is `check.rs`'s rule, which holds
    /// the attribute's list to the same.
    fn unknown(&mut self, raw: &TomlSpec) -> Vec<Unknown> {
        self.listed_names(&raw.unknown, key::UNKNOWN, "an unknown parameter")
    }

    /// `unbounded`: each a name; whether each is an output is `check.rs`'s rule.
    fn unbounded(&mut self, raw: &TomlSpec) -> Vec<Unbounded> {
        self.listed_names(&raw.unbounded, key::UNBOUNDED, "an unbounded output")
    }

    /// A list of names under `key`, each with where it is.
    fn listed_names(
        &mut self,
        values: &[Spanned<String>],
        key: &str,
        what: &str,
    ) -> Vec<ListedName> {
        values
            .iter()
            .enumerate()
            .map(|(index, value)| {
                let at = self.source.at(value);
                let key = format!("`{key}[{index}]`");
                let name = self.named_at(value.get_ref(), what, &key, at.clone());
                ListedName { name, at }
            })
            .collect()
    }

    /// `gamma`, the actuator's exponent.
    fn gamma(&mut self, raw: &TomlSpec) -> f64 {
        let Some(value) = &raw.gamma else {
            return DEFAULT_GAMMA;
        };
        valid::gamma(*value.get_ref()).unwrap_or_else(|message| {
            let at = self.source.at(value);
            self.report(format!("`gamma`{at}: {message}"));
            DEFAULT_GAMMA
        })
    }

    /// `r`, the barrier exponent.
    fn barrier_order(&mut self, raw: &TomlSpec) -> u32 {
        let Some(value) = &raw.r else {
            return DEFAULT_BARRIER_ORDER;
        };
        valid::barrier_order(*value.get_ref()).unwrap_or_else(|message| {
            let at = self.source.at(value);
            self.report(format!("`r`{at}: {message}"));
            DEFAULT_BARRIER_ORDER
        })
    }

    /// `float`, and every parameter within its range.
    fn float(&mut self, raw: &TomlSpec) -> Option<FloatType> {
        let float = raw.float.as_ref().and_then(|value| {
            valid::float_type(value.get_ref())
                .map_err(|message| {
                    let at = self.source.at(value);
                    self.report(format!("`float`{at}: {message}"));
                })
                .ok()
        })?;
        for (key, value) in &raw.params {
            if let Err(message) = valid::param_in_range(*value.get_ref(), float) {
                let at = self.source.at(value);
                self.report(format!("[params] `{key}`{at}: {message}"));
            }
        }
        Some(float)
    }

    /// `[dynamics]`: the right-hand sides in the order of `states`, then any extra keys
    /// (which the structure check reports), so that the order never depends on the TOML
    /// table.
    fn dynamics(&mut self, raw: &TomlSpec) -> Vec<Dynamics> {
        let declared: Vec<&String> = match raw.states.get_ref() {
            TomlStates::Flat(names) => names.iter().collect(),
            TomlStates::Levels(levels) => levels.iter().flatten().collect(),
        };
        let mut ordered: Vec<&String> = declared
            .iter()
            .copied()
            .filter(|s| raw.dynamics.contains_key(*s))
            .collect();
        ordered.extend(raw.dynamics.keys().filter(|k| !declared.contains(k)));
        let mut dynamics = Vec::new();
        for key in ordered {
            let value = &raw.dynamics[key];
            let at = self.source.at(value);
            let state = self.named_at(key, "a state", "[dynamics]", at.clone());
            match parse_rhs(value.get_ref()) {
                Ok(rhs) => dynamics.push(Dynamics {
                    state,
                    rhs,
                    written: value.get_ref().clone(),
                    at,
                }),
                Err(message) => {
                    self.report(format!(
                        "[dynamics] `{key}`{at}: the dynamics of {key} {message}"
                    ));
                }
            }
        }
        dynamics
    }
}

/// Parses a right-hand side from a spec file, measuring it against the limits first:
/// its length in characters, then its tokens, and only then syn's (recursive) parser.
fn parse_rhs(text: &str) -> Result<syn::Expr, String> {
    if text.len() > MAX_RHS_CHARS {
        return Err(format!(
            "are {} characters long, more than {MAX_RHS_CHARS}, the limit; simplify them",
            text.len()
        ));
    }
    let tokens: proc_macro2::TokenStream = text
        .parse()
        .map_err(|error| format!("are not a valid Rust expression: {error}: `{text}`"))?;
    limits::scan_tokens(tokens.clone())
        .map_err(|limit| format!("are too large: {}", limit.message))?;
    syn::parse2::<syn::Expr>(tokens)
        .map_err(|error| format!("are not a valid Rust expression: {error}: `{text}`"))
}
