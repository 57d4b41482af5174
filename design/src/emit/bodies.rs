//! The Rust functions' bodies: scheduled and printed as text on every core, read as tokens once.
//!
//! Why text: the tokens of a proc macro live in the compiler, and each one made is a call
//! across the proc-macro bridge, on the macro's thread only. An adaptive sixth-order law's
//! body is 20,000 statements; built token by token with `quote!` it was most of the
//! expansion. Printed as text by the one printer ([`printer::statements`]) and read with one
//! `from_str` per body, it needs the bridge once per body, and the schedules and their
//! printing run on worker threads ([`in_parallel`]), which hold only the graph (`Sync`) and
//! plain names.
//!
//! The text spells what `quote!` spelled before: a literal as `Literal::f64_unsuffixed` (or
//! `f32_unsuffixed`) spells it, a negative one as a unary minus, so the snapshots of every
//! spec are unchanged. Its tokens carry the call site's span, like every token `quote!` made
//! (the states' and parameters' names in a body used to carry the spec's spans; nothing
//! reads them there).

use super::parallel::in_parallel;
use super::printer::{self, Operator, Syntax};
use crate::dag::{Func, Graph, Var};
use crate::design::Design;
use crate::float::FloatType;
use crate::schedule::{Function, FunctionBody, Parameters, ScheduleJob};
use proc_macro2::TokenStream;

/// How the bodies go into the expansion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Form {
    /// As tokens: the attribute's expansion.
    Tokens,
    /// As a placeholder statement `__backstep_body_<k>!();` per body, its text kept aside:
    /// `backstep expand` formats the items around the bodies and splices the bodies' text
    /// into them (`emit::format`), instead of parsing 20,000 statements back.
    Text,
}

/// A function's schedule and its statements, as tokens (or their placeholder).
pub(super) struct Body {
    pub function: FunctionBody,
    pub statements: TokenStream,
}

/// The bodies of a design's functions, each scheduled once.
pub(super) struct Bodies {
    bodies: Vec<(Function, Option<Body>)>,
    /// Each body's text, by its index among the functions ([`Form::Text`] only).
    texts: Vec<String>,
}

impl Bodies {
    /// Schedules and prints `functions` (largest first pays best: the workers take them in
    /// order), on as many threads as the machine has cores, at most one per function.
    pub fn of(design: &Design, functions: &[Function], form: Form) -> Bodies {
        let model = design.model();
        let fields: Vec<String> = model.params().iter().map(|p| p.name.to_string()).collect();
        let context = TextContext {
            graph: &model.graph,
            float: model.float,
            fields: &fields,
        };
        let jobs: Vec<ScheduleJob> = functions.iter().map(|f| f.prepare(design)).collect();
        let mut bodies = Vec::with_capacity(functions.len());
        let mut texts = Vec::new();
        for (index, (&function, (body, text))) in
            functions.iter().zip(print_all(&context, jobs)).enumerate()
        {
            let statements = match form {
                Form::Tokens => tokens_of(&text),
                Form::Text => {
                    texts.push(text);
                    let placeholder = quote::format_ident!("{}", placeholder(index));
                    quote::quote!(#placeholder!();)
                }
            };
            let body = Body {
                function: body,
                statements,
            };
            bodies.push((function, Some(body)));
        }
        Bodies { bodies, texts }
    }

    /// The body of a function [`Bodies::of`] was given, once: each function is printed
    /// once, so asking twice, or for one not given, is a bug in this module.
    pub fn take(&mut self, function: Function) -> Body {
        let slot = self
            .bodies
            .iter_mut()
            .find(|(f, body)| *f == function && body.is_some())
            .and_then(|(_, body)| body.take());
        match slot {
            Some(body) => body,
            None => unreachable!("{function:?} was not scheduled for this expansion"),
        }
    }

    /// The text of the body whose placeholder is `name` ([`Form::Text`]).
    pub fn text_of(&self, name: &str) -> Option<&str> {
        let index: usize = name.strip_prefix(PLACEHOLDER)?.parse().ok()?;
        self.texts.get(index).map(String::as_str)
    }
}

/// The placeholders' prefix: no spec's name can make a line `__backstep_body_<k>!();`, the
/// only line `emit::format` replaces.
const PLACEHOLDER: &str = "__backstep_body_";

fn placeholder(index: usize) -> String {
    format!("{PLACEHOLDER}{index}")
}

/// Reads a body's text as tokens. The text is the printer's own, so it always lexes; were
/// it ever not to, the expansion says so in a compile error rather than a panic.
fn tokens_of(text: &str) -> TokenStream {
    text.parse().unwrap_or_else(|error| {
        let message = format!(
            "backstep: internal error, a generated body does not lex ({error}); please report it"
        );
        quote::quote!(::core::compile_error!(#message);)
    })
}

/// What the workers share: the graph, the float type and the plant's parameter names.
struct TextContext<'a> {
    graph: &'a Graph,
    float: FloatType,
    fields: &'a [String],
}

/// Every job's schedule and text, in the jobs' order.
fn print_all(context: &TextContext<'_>, jobs: Vec<ScheduleJob>) -> Vec<(FunctionBody, String)> {
    in_parallel(jobs, |job| {
        let function = job.run(context.graph);
        let text = printer::statements(
            &RustText::new(context, &function.parameters),
            &function.body,
        );
        (function, text)
    })
}

/// One body's statements, spelled as Rust.
struct RustText<'a> {
    float: FloatType,
    parameters: &'a Parameters,
    fields: &'a [String],
}

impl<'a> RustText<'a> {
    fn new(context: &TextContext<'a>, parameters: &'a Parameters) -> RustText<'a> {
        RustText {
            float: context.float,
            parameters,
            fields: context.fields,
        }
    }

    /// A parameter the function has (the law's jet, say). The function's kind decides which
    /// it has, and only functions that have one ask, so a miss is a bug in this module.
    fn parameter<'p>(&self, name: Option<&'p String>) -> &'p str {
        match name {
            Some(name) => name,
            None => unreachable!("a parameter this function does not take"),
        }
    }
}

/// A finite constant as a literal of the float type, as `proc_macro2::Literal`'s unsuffixed
/// constructors spell it, its sign a unary minus (see `rust::literal_in`).
pub(super) fn literal_text(value: f64, float: FloatType) -> String {
    let (mut digits, negative) = match float {
        FloatType::F64 => (value.abs().to_string(), value < 0.0),
        FloatType::F32 => {
            #[allow(clippy::cast_possible_truncation)]
            let single = value as f32;
            (single.abs().to_string(), single < 0.0)
        }
    };
    if !digits.contains('.') {
        digits.push_str(".0");
    }
    if negative {
        format!("-{digits}")
    } else {
        digits
    }
}

impl Syntax for RustText<'_> {
    type Out = String;

    const PARENTHESIZED_BRANCHES: bool = false;

    fn pairs_sin_cos(&self) -> bool {
        true
    }

    fn local(&self, name: &str) -> String {
        name.to_owned()
    }

    fn literal(&self, value: f64) -> String {
        literal_text(value, self.float)
    }

    fn load(&self, var: Var) -> String {
        let p = self.parameters;
        // A block plant's per-channel values are indexed by their channel first.
        let channel = |j: usize| match p.input {
            Some(_) => format!("[{j}]"),
            None => String::new(),
        };
        match var {
            Var::State(i) => format!("{}[{i}]", p.state),
            Var::Param(i) => format!("self.{}", self.fields[i]),
            Var::Ref(j, k) => format!("{}{}[{k}]", self.parameter(p.jet.as_ref()), channel(j)),
            Var::Gain(i) => format!("{}[{i}]", self.parameter(p.gains.as_ref())),
            Var::Actuator(constant, j) => {
                format!(
                    "{}{}.{}",
                    self.parameter(p.actuator.as_ref()),
                    channel(j),
                    constant.field()
                )
            }
            Var::Lower(j, k) => {
                format!(
                    "{}.lower{}[{k}]",
                    self.parameter(p.bounds.as_ref()),
                    channel(j)
                )
            }
            Var::Upper(j, k) => {
                format!(
                    "{}.upper{}[{k}]",
                    self.parameter(p.bounds.as_ref()),
                    channel(j)
                )
            }
            Var::Input(j) if p.input.is_some() => {
                format!("{}[{j}]", self.parameter(p.input.as_ref()))
            }
            Var::Estimate(k) => format!("{}[{k}]", self.parameter(p.estimate.as_ref())),
            Var::Adaptation(k) => format!("{}[{k}]", self.parameter(p.adaptation.as_ref())),
            Var::Delta(j) if p.input.is_some() => {
                format!("{}[{j}]", self.parameter(p.delta.as_ref()))
            }
            Var::Input(_) | Var::Delta(_) => {
                unreachable!("{var:?} is a parameter, never loaded")
            }
        }
    }

    fn binary(&self, a: String, op: Operator, b: String) -> String {
        printer::binary_text(&a, op, &b)
    }

    fn negate(&self, a: String) -> String {
        printer::negated_text(&a)
    }

    fn parenthesized(&self, a: String) -> String {
        printer::parenthesized_text(&a)
    }

    fn call(&self, func: Func, argument: String) -> String {
        format!("math::{}({argument})", func.name())
    }

    fn powi(&self, base: String, k: i32) -> String {
        format!("math::powi({base}, {k})")
    }

    fn powf(&self, base: String, exponent: f64) -> String {
        format!("math::powf({base}, {})", literal_text(exponent, self.float))
    }

    fn select(&self, condition: String, a: String, b: String) -> String {
        format!("if {condition} > 0.0 {{ {a} }} else {{ {b} }}")
    }

    fn bind(&self, local: &str, value: String) -> String {
        format!("let {local} = {value};\n")
    }

    fn bind_sin_cos(&self, sin: &str, cos: &str, argument: String) -> String {
        format!("let ({sin}, {cos}) = math::sin_cos({argument});\n")
    }

    fn sequence(&self, statements: Vec<String>) -> String {
        statements.concat()
    }
}
