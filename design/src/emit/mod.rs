//! Rust emission: the DAG as straight-line code with shared subexpressions bound once.
//!
//! The pipeline, for one function body:
//! 1. collect the nodes the outputs reach and count how often each is used;
//! 2. bind as a `let` every output and every non-leaf node used more than once (the CSE);
//! 3. render each binding as a small `Code` tree, inlining single-use nodes;
//! 4. print the trees with the parentheses precedence needs, and count their operations.
//!
//! Steps 1 to 3 are the schedule (`schedule.rs`), kept as data: its steps' `Code` trees
//! (`code.rs`) are what the printer prints and what `--stats` counts, so the counts measure
//! the emitted code and not an estimate of it. This module holds the items: the trait impls
//! and their signatures, around the schedules of their bodies.

mod code;
#[cfg(feature = "jit")]
mod jit;
mod schedule;
mod tape;

use crate::dag::{ActuatorConst, Graph, Id, Var};
use crate::design::Design;
use crate::signal::{LawKind, Signal};
use crate::spec::FloatType;
use code::{literal, literal_in};
#[cfg(feature = "jit")]
pub use jit::{JitError, JitFunction, compile as compile_tape};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
pub use schedule::Schedule;
use schedule::{LeafLoads, Namer, build_body};
use std::collections::BTreeMap;
pub use tape::{Registers, Tape, TapeKind};

/// The lints a generated function allows: only those it needs, each for a reason that
/// holds for straight-line math written by a generator and not for code a person writes:
/// - `unused_variables`, when a parameter of the trait's signature is not used (a drift
///   that ignores the state, a law whose plant has no parameter the signature gives);
/// - `clippy::too_many_arguments` (the constrained law): its signature is the trait's;
/// - `clippy::suboptimal_flops`, when the body has an `a * b + c`: it stays unfused on
///   purpose. `mul_add` is an FMA instruction only where the target has FMA; on the default
///   x86-64 target it is a call, measured 2.9 times slower on a chain of 32 (`cargo bench
///   --bench laws -- multiply-add`), and it would round differently from the interpreter and
///   the CasADi fixtures.
fn generated_code_allows(
    body: &Schedule,
    parameters: &[ParameterUse],
    too_many_arguments: bool,
) -> TokenStream {
    let mut lints = Vec::new();
    if parameters.iter().any(|p| !p.used_by(body)) {
        lints.push(quote!(unused_variables));
    }
    if too_many_arguments {
        lints.push(quote!(clippy::too_many_arguments));
    }
    if body.has_multiply_add() {
        lints.push(quote!(clippy::suboptimal_flops));
    }
    if lints.is_empty() {
        quote!()
    } else {
        quote!(#[allow(#(#lints),*)])
    }
}

/// A parameter of a generated function, by the leaves that read it.
#[derive(Clone, Copy)]
enum ParameterUse {
    State,
    Input,
    Jet,
    Gains,
    Actuator,
    Bounds,
    Delta,
}

impl ParameterUse {
    fn used_by(self, body: &Schedule) -> bool {
        body.leaves().any(|var| {
            matches!(
                (self, var),
                (ParameterUse::State, Var::State(_))
                    | (ParameterUse::Input, Var::Input)
                    | (ParameterUse::Jet, Var::Ref(_))
                    | (ParameterUse::Gains, Var::Gain(_))
                    | (ParameterUse::Actuator, Var::Actuator(_))
                    | (ParameterUse::Bounds, Var::Lower(_) | Var::Upper(_))
                    | (ParameterUse::Delta, Var::Delta)
            )
        })
    }
}

/// The float type, by its full path: generated code never names a type a user's scope could
/// shadow (`type f64 = f32;` beside the plant must not change the law).
fn float_type(float: FloatType) -> TokenStream {
    match float {
        FloatType::F64 => quote!(::core::primitive::f64),
        FloatType::F32 => quote!(::core::primitive::f32),
    }
}

/// The float type as the runtime's traits take it, after their other arguments: nothing
/// for f64, their default, so that f64 code reads as it always has.
fn float_argument(float: FloatType) -> TokenStream {
    match float {
        FloatType::F64 => quote!(),
        FloatType::F32 => quote!(, ::core::primitive::f32),
    }
}

/// `ActuatorParams` in the float type: the bare name for f64, its default.
fn actuator_params(float: FloatType) -> TokenStream {
    let rt = runtime_path();
    match float {
        FloatType::F64 => quote!(#rt::ActuatorParams),
        FloatType::F32 => quote!(#rt::ActuatorParams<::core::primitive::f32>),
    }
}

/// The `use` of the math functions generated bodies call, in the float type: each call
/// goes to libm's function of that width, so f32 code never widens to f64.
fn math_use(float: FloatType) -> TokenStream {
    let rt = runtime_path();
    match float {
        FloatType::F64 => quote!(use #rt::math;),
        FloatType::F32 => quote!(use #rt::math::f32 as math;),
    }
}

/// The path of the runtime crate as generated code sees it, through the facade.
fn runtime_path() -> TokenStream {
    quote!(::backstep::runtime)
}

/// Names for one generated function: the user's names are reserved first, so nothing
/// generated can shadow a state, a parameter or the input.
struct FunctionScope {
    namer: Namer,
    leaves: LeafLoads,
    state: Ident,
}

impl FunctionScope {
    fn new(design: &Design) -> FunctionScope {
        let model = &design.model;
        let mut namer = Namer::default();
        for name in model
            .states
            .iter()
            .chain(model.params.iter().map(|p| &p.name))
            .chain([&model.input])
        {
            namer.reserve(&name.to_string());
        }
        let state = namer.fresh("state");
        let mut locals = BTreeMap::new();
        for (i, s) in model.states.iter().enumerate() {
            let index = Literal::usize_unsuffixed(i);
            locals.insert(Var::State(i), (s.clone(), Some(quote!(#state[#index]))));
        }
        for (i, p) in model.params.iter().enumerate() {
            let field = &p.name;
            locals.insert(Var::Param(i), (p.name.clone(), Some(quote!(self.#field))));
        }
        locals.insert(Var::Input, (model.input.clone(), None));
        FunctionScope {
            namer,
            leaves: LeafLoads { locals },
            state,
        }
    }

    /// Adds the law's leaves: the jet, the gains and the actuator constants.
    fn with_law_inputs(mut self, design: &Design) -> (FunctionScope, LawParams) {
        let jet = self.namer.fresh("yd");
        let gains = self.namer.fresh("gains");
        let actuator = self.namer.fresh("actuator");
        self.add_jet(design, quote!(#jet), "yd", Var::Ref);
        for i in 0..design.gain_count() {
            let local = self.namer.fresh(&format!("k_{}", i + 1));
            let index = Literal::usize_unsuffixed(i);
            self.leaves
                .locals
                .insert(Var::Gain(i), (local, Some(quote!(#gains[#index]))));
        }
        for (constant, name, field) in [
            (ActuatorConst::P1, "p1", quote!(p1)),
            (ActuatorConst::P2, "p2", quote!(p2)),
            (ActuatorConst::UMin, "u_min", quote!(u_min)),
            (ActuatorConst::UMax, "u_max", quote!(u_max)),
        ] {
            let local = self.namer.fresh(name);
            self.leaves.locals.insert(
                Var::Actuator(constant),
                (local, Some(quote!(#actuator.#field))),
            );
        }
        (
            self,
            LawParams {
                jet,
                gains,
                actuator,
                bounds: None,
                delta: None,
            },
        )
    }

    /// Adds the barrier law's leaves too: the bounds' jets and delta.
    fn with_constrained_inputs(self, design: &Design) -> (FunctionScope, LawParams) {
        let (mut scope, mut params) = self.with_law_inputs(design);
        let bounds = scope.namer.fresh("bounds");
        let delta = scope.namer.fresh("delta");
        scope.add_jet(design, quote!(#bounds.lower), "lo", Var::Lower);
        scope.add_jet(design, quote!(#bounds.upper), "hi", Var::Upper);
        scope
            .leaves
            .locals
            .insert(Var::Delta, (delta.clone(), None));
        params.bounds = Some(bounds);
        params.delta = Some(delta);
        (scope, params)
    }

    /// Loads of a jet's entries into locals `prefix_0`, `prefix_1`, …
    fn add_jet(
        &mut self,
        design: &Design,
        array: TokenStream,
        prefix: &str,
        var: fn(usize) -> Var,
    ) {
        for k in 0..design.jet_len() {
            let local = self.namer.fresh(&format!("{prefix}_{k}"));
            let index = Literal::usize_unsuffixed(k);
            self.leaves
                .locals
                .insert(var(k), (local, Some(quote!(#array[#index]))));
        }
    }

    fn body(&mut self, graph: &Graph, outputs: &[(String, Id)]) -> Schedule {
        build_body(graph, &self.leaves, &mut self.namer, outputs)
    }
}

/// The parameter names of a law function.
struct LawParams {
    jet: Ident,
    gains: Ident,
    actuator: Ident,
    /// The barrier law's `OutputBounds` parameter.
    bounds: Option<Ident>,
    delta: Option<Ident>,
}

/// The names of a signal vector's entries: `phi_1`, `phi_2`, …
fn indexed(prefix: &str, ids: &[Id]) -> Vec<(String, Id)> {
    ids.iter()
        .enumerate()
        .map(|(i, id)| (format!("{prefix}_{}", i + 1), *id))
        .collect()
}

/// A law's outputs, from the signal table, in the order `--stats` reports them.
pub fn law_outputs(design: &Design, law: LawKind) -> Vec<(String, Id)> {
    design
        .signals(law)
        .into_iter()
        .map(|(signal, id)| (signal.local(law), id))
        .collect()
}

/// The runtime's signal struct literal for a law, built from the table: each field once, a
/// vector field from its entries' locals, a scalar from its local (with the field-init
/// shorthand where the local has the field's name), and the backstepping signals inside the
/// `Backstepping` struct the law's struct embeds.
fn signal_struct(design: &Design, law: LawKind, body: &Schedule, path: TokenStream) -> TokenStream {
    let rt = runtime_path();
    let signals = Signal::of(law, design.model.order());
    let (core, own): (Vec<Signal>, Vec<Signal>) =
        signals.into_iter().partition(|s| s.is_backstepping());
    let core = struct_fields(law, body, &core);
    let own = struct_fields(law, body, &own);
    quote!(#path { backstepping: #rt::Backstepping { #(#core,)* }, #(#own,)* })
}

/// The `field: value` entries of a struct literal for consecutive signals of the table.
fn struct_fields(law: LawKind, body: &Schedule, signals: &[Signal]) -> Vec<TokenStream> {
    let rt = runtime_path();
    let mut fields: Vec<TokenStream> = Vec::new();
    let mut vector: Vec<TokenStream> = Vec::new();
    for (i, signal) in signals.iter().enumerate() {
        let local = body.output(&signal.local(law));
        let field = format_ident!("{}", signal.field(law));
        if signal.is_vector_entry() {
            vector.push(local);
            let last_entry = signals
                .get(i + 1)
                .is_none_or(|next| next.field(law) != signal.field(law));
            if last_entry {
                let entries = std::mem::take(&mut vector);
                fields.push(quote!(#field: #rt::nalgebra::SVector::from([#(#entries),*])));
            }
        } else if field == local.to_string() {
            fields.push(quote!(#field));
        } else {
            fields.push(quote!(#field: #local));
        }
    }
    fields
}

/// A vector constructor from named outputs of a body.
fn vector(body: &Schedule, names: &[String]) -> TokenStream {
    let rt = runtime_path();
    let entries = names.iter().map(|name| body.output(name));
    quote!(#rt::nalgebra::SVector::from([#(#entries),*]))
}

/// The body that computes f, g and the vector field together, for the run-time tape: its
/// outputs are `f_1..f_n`, `g_1..g_n` and `dx_1..dx_n`, named as the generated functions
/// name them.
fn plant_body(design: &Design) -> (Schedule, Vec<String>) {
    let model = &design.model;
    let mut outputs = indexed("f", &model.f);
    outputs.extend(indexed("g", &model.g));
    outputs.extend(indexed("dx", &model.rhs));
    let names = outputs.iter().map(|(name, _)| name.clone()).collect();
    let mut scope = FunctionScope::new(design);
    (scope.body(&model.graph, &outputs), names)
}

/// `impl Plant<N>`: the order, the names, f, g and the vector field.
fn plant_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let math = math_use(design.model.float);
    let model = &design.model;
    let name = &model.name;
    let n = Literal::usize_unsuffixed(model.order());
    let state_names = model.states.iter().map(|s| s.to_string());
    let input_name = model.input.to_string();
    let gamma = literal(model.gamma);
    let barrier_order = Literal::u32_unsuffixed(model.barrier_order);

    let mut functions = Vec::new();
    for (fn_name, prefix, ids, takes_input, doc) in [
        (
            "drift",
            "f",
            &model.f,
            false,
            " f_i(x): the drift of each state.",
        ),
        (
            "input_gain",
            "g",
            &model.g,
            false,
            " g_i(x): the gain of x_{i+1} (of u for i = n) in each state.",
        ),
        (
            "vector_field",
            "dx",
            &model.rhs,
            true,
            " x' = f(x) + g(x) x_{i+1}, with x_{n+1} = u.",
        ),
    ] {
        let mut scope = FunctionScope::new(design);
        let outputs = indexed(prefix, ids);
        let body = scope.body(&model.graph, &outputs);
        let names: Vec<String> = outputs.iter().map(|(n, _)| n.clone()).collect();
        let result = vector(&body, &names);
        let statements = body.tokens(model.float);
        let fn_ident = format_ident!("{}", fn_name);
        let state = &scope.state;
        let input = &model.input;
        let input_param = if takes_input {
            quote!(, #input: #float)
        } else {
            quote!()
        };
        let parameters: &[ParameterUse] = if takes_input {
            &[ParameterUse::State, ParameterUse::Input]
        } else {
            &[ParameterUse::State]
        };
        let allow = generated_code_allows(&body, parameters, false);
        functions.push(quote! {
            #[doc = #doc]
            #allow
            fn #fn_ident(&self, #state: &#rt::nalgebra::SVector<#float, #n> #input_param) -> #rt::nalgebra::SVector<#float, #n> {
                #math
                #statements
                #result
            }
        });
    }
    quote! {
        #[automatically_derived]
        impl #rt::Plant<#n #float_arg> for #name {
            fn state_names(&self) -> [&str; #n] { [#(#state_names),*] }
            fn input_name(&self) -> &str { #input_name }
            fn gamma(&self) -> ::core::primitive::f64 { #gamma }
            fn barrier_order(&self) -> u32 { #barrier_order }
            #(#functions)*
        }
    }
}

/// A law's function body, with the names of the function's parameters and its sizes.
struct LawSchedule {
    scope: FunctionScope,
    params: LawParams,
    body: Schedule,
    /// N, N + 2 and N + 1 as literals: the order, the jets' length, the number of gains.
    sizes: [Literal; 3],
}

fn law_body(design: &Design, mode: LawKind) -> LawSchedule {
    law_body_of(design, mode, law_outputs(design, mode))
}

/// A law's body for the command-only entry point: u_c and only what it needs.
fn command_body(design: &Design, mode: LawKind) -> LawSchedule {
    let outputs = law_outputs(design, mode)
        .into_iter()
        .filter(|(name, _)| name == COMMAND)
        .collect();
    law_body_of(design, mode, outputs)
}

/// The local, and output name, of the commanded input in a law's body.
const COMMAND: &str = "u_c";

fn law_body_of(design: &Design, mode: LawKind, outputs: Vec<(String, Id)>) -> LawSchedule {
    let scope = FunctionScope::new(design);
    let (mut scope, params) = match mode {
        LawKind::Tracking => scope.with_law_inputs(design),
        LawKind::Constrained => scope.with_constrained_inputs(design),
    };
    let body = scope.body(&design.model.graph, &outputs);
    let sizes = [design.model.order(), design.jet_len(), design.gain_count()]
        .map(Literal::usize_unsuffixed);
    LawSchedule {
        scope,
        params,
        body,
        sizes,
    }
}

/// A law's body, with its statistics.
pub fn body_of(design: &Design, law: LawKind) -> Schedule {
    law_body(design, law).body
}

/// The tracking law's body, with its statistics.
pub fn tracking_body(design: &Design) -> Schedule {
    body_of(design, LawKind::Tracking)
}

/// The constrained law's body, with its statistics.
pub fn constrained_body(design: &Design) -> Schedule {
    body_of(design, LawKind::Constrained)
}

/// What both law impls are made of: the function's parameter names and sizes, its body's
/// statements, the runtime struct literal it returns and the lints it allows.
struct LawParts {
    /// The parameters after `&self`.
    parameters: TokenStream,
    /// N, N + 2 and N + 1 as literals.
    sizes: [Literal; 3],
    statements: TokenStream,
    signals: TokenStream,
    allow: TokenStream,
}

fn law_parts(design: &Design, mode: LawKind) -> LawParts {
    use ParameterUse::*;
    let rt = runtime_path();
    let schedule = law_body(design, mode);
    let function_parameters = law_parameters(design, mode, &schedule);
    let LawSchedule { body, sizes, .. } = schedule;
    let (path, parameters, too_many_arguments): (TokenStream, &[ParameterUse], bool) = match mode {
        LawKind::Tracking => (
            quote!(#rt::TrackingSignals),
            &[State, Input, Jet, Gains, Actuator],
            false,
        ),
        LawKind::Constrained => (
            quote!(#rt::ConstrainedSignals),
            &[State, Input, Jet, Gains, Actuator, Bounds, Delta],
            true,
        ),
    };
    LawParts {
        signals: signal_struct(design, mode, &body, path),
        allow: generated_code_allows(&body, parameters, too_many_arguments),
        statements: body.tokens(design.model.float),
        parameters: function_parameters,
        sizes,
    }
}

/// A law function's parameters after `&self`, named by its scope: the trait's signature for
/// the whole law and for its command-only entry point alike.
fn law_parameters(design: &Design, mode: LawKind, schedule: &LawSchedule) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let actuator_params = actuator_params(design.model.float);
    let input = &design.model.input;
    let state = &schedule.scope.state;
    let [n, jet_len, gain_count] = &schedule.sizes;
    let LawParams {
        jet,
        gains,
        actuator,
        bounds,
        delta,
    } = &schedule.params;
    match mode {
        LawKind::Tracking => quote! {
            #state: &#rt::nalgebra::SVector<#float, #n>,
            #input: #float,
            #jet: &[#float; #jet_len],
            #gains: &[#float; #gain_count],
            #actuator: &#actuator_params,
        },
        LawKind::Constrained => quote! {
            #state: &#rt::nalgebra::SVector<#float, #n>,
            #input: #float,
            #jet: &[#float; #jet_len],
            #bounds: &#rt::OutputBounds<[#float; #jet_len]>,
            #gains: &[#float; #gain_count],
            #delta: #float,
            #actuator: &#actuator_params,
        },
    }
}

/// The command-only entry point of a law (`tracking_command`, `constrained_command`): u_c
/// and only what it depends on, so deployed code does not pay for V, V' and the rest.
fn command_fn(design: &Design, mode: LawKind) -> TokenStream {
    use ParameterUse::*;
    let float = float_type(design.model.float);
    let math = math_use(design.model.float);
    let schedule = command_body(design, mode);
    let parameters = law_parameters(design, mode, &schedule);
    let body = &schedule.body;
    let u_c = body.output(COMMAND);
    let statements = body.tokens(design.model.float);
    let (name, allow) = match mode {
        LawKind::Tracking => (
            quote!(tracking_command),
            generated_code_allows(body, &[State, Input, Jet, Gains, Actuator], false),
        ),
        LawKind::Constrained => (
            quote!(constrained_command),
            generated_code_allows(
                body,
                &[State, Input, Jet, Gains, Actuator, Bounds, Delta],
                true,
            ),
        ),
    };
    quote! {
        #allow
        fn #name(&self, #parameters) -> #float {
            #math
            #statements
            #u_c
        }
    }
}

/// `impl TrackingLaw<N>`.
fn tracking_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let math = math_use(design.model.float);
    let model = &design.model;
    let name = &model.name;
    let LawParts {
        parameters,
        sizes: [n, jet_len, gain_count],
        statements,
        signals,
        allow,
    } = law_parts(design, LawKind::Tracking);
    let command = command_fn(design, LawKind::Tracking);
    quote! {
        #[automatically_derived]
        impl #rt::TrackingLaw<#n #float_arg> for #name {
            type Jet = [#float; #jet_len];
            type Gains = [#float; #gain_count];

            #allow
            fn tracking(&self, #parameters) -> #rt::TrackingSignals<#n #float_arg> {
                #math
                #statements
                #signals
            }

            #command
        }
    }
}

/// `impl ConstrainedLaw<N>`: the barrier design.
fn constrained_impl(design: &Design) -> TokenStream {
    let rt = runtime_path();
    let float_arg = float_argument(design.model.float);
    let math = math_use(design.model.float);
    let model = &design.model;
    let name = &model.name;
    let LawParts {
        parameters,
        sizes: [n, ..],
        statements,
        signals,
        allow,
    } = law_parts(design, LawKind::Constrained);
    let command = command_fn(design, LawKind::Constrained);
    let condition = if design.barrier_order_meets_paper_condition() {
        format!(
            " Here r = {} and n = {}, so the paper's condition 2r >= n holds.",
            model.barrier_order,
            model.order()
        )
    } else {
        format!(
            " Here r = {} and n = {}: the paper's condition 2r >= n does not hold. The law and its W' identity are still exact; the paper's proof of boundedness assumes 2r >= n.",
            model.barrier_order,
            model.order()
        )
    };
    quote! {
        #[automatically_derived]
        impl #rt::ConstrainedLaw<#n #float_arg> for #name {
            #[doc = #condition]
            #allow
            fn constrained(&self, #parameters) -> #rt::ConstrainedSignals<#n #float_arg> {
                #math
                #statements
                #signals
            }

            #command
        }
    }
}

/// Everything the attribute adds beside the struct.
pub fn impls(design: &Design) -> TokenStream {
    let plant = plant_impl(design);
    let tracking = tracking_impl(design);
    let constrained = constrained_impl(design);
    let defaults = design.model.defaults_const.then(|| {
        let name = &design.model.name;
        let fields = field_defaults(design);
        quote! {
            impl #name {
                /// The parameter values of the spec file.
                pub const SPEC_DEFAULTS: Self = Self { #(#fields,)* };
            }
        }
    });
    quote!(#plant #tracking #constrained #defaults)
}

/// `name: value` for every parameter with a default. Spec files give every parameter one
/// (the only plants with `SPEC_DEFAULTS` and the only ones `backstep expand` prints).
fn field_defaults(design: &Design) -> Vec<TokenStream> {
    design
        .model
        .params
        .iter()
        .filter_map(|p| {
            let field = &p.name;
            let value = literal_in(p.default?, design.model.float);
            Some(quote!(#field: #value))
        })
        .collect()
}

/// A standalone file for `backstep expand`: the struct with the spec's defaults, then the impls.
pub fn standalone(design: &Design) -> TokenStream {
    let model = &design.model;
    let name = &model.name;
    let fields = model.params.iter().map(|p| &p.name);
    let defaults = field_defaults(design);
    let impls = impls(design);
    let float = match design.model.float {
        FloatType::F64 => quote!(f64),
        FloatType::F32 => quote!(f32),
    };
    quote! {
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct #name {
            #(pub #fields: #float,)*
        }
        impl Default for #name {
            fn default() -> Self {
                Self { #(#defaults,)* }
            }
        }
        #impls
    }
}

/// What the fallback expansion needs of a spec that has errors: its name, its states and its
/// input, when enough of it parsed to know them.
pub struct FallbackShape {
    pub name: Ident,
    pub states: Vec<String>,
    pub input: String,
    pub float: FloatType,
}

/// The trait impls of a plant whose spec has errors, with bodies that never run (the crate
/// does not compile, for the spec's own errors). They stop the cascade: without them, every
/// use of the plant's traits would add an error of its own (thiserror's fallback).
pub fn fallback_impls(shape: &FallbackShape) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(shape.float);
    let float_arg = float_argument(shape.float);
    let actuator_params = actuator_params(shape.float);
    let name = &shape.name;
    let n = Literal::usize_unsuffixed(shape.states.len());
    let jet_len = Literal::usize_unsuffixed(shape.states.len() + 2);
    let gain_count = Literal::usize_unsuffixed(shape.states.len() + 1);
    let states = &shape.states;
    let input = &shape.input;
    let never = quote!(::core::unreachable!(
        "the plant's spec has errors, reported above"
    ));
    let vector = quote!(#rt::nalgebra::SVector<#float, #n>);
    quote! {
        #[automatically_derived]
        impl #rt::Plant<#n #float_arg> for #name {
            fn state_names(&self) -> [&str; #n] { [#(#states),*] }
            fn input_name(&self) -> &str { #input }
            fn gamma(&self) -> ::core::primitive::f64 { 2.0 }
            fn barrier_order(&self) -> u32 { 1 }
            fn drift(&self, _: &#vector) -> #vector { #never }
            fn input_gain(&self, _: &#vector) -> #vector { #never }
            fn vector_field(&self, _: &#vector, _: #float) -> #vector { #never }
        }
        #[automatically_derived]
        impl #rt::TrackingLaw<#n #float_arg> for #name {
            type Jet = [#float; #jet_len];
            type Gains = [#float; #gain_count];
            fn tracking(
                &self,
                _: &#vector,
                _: #float,
                _: &[#float; #jet_len],
                _: &[#float; #gain_count],
                _: &#actuator_params,
            ) -> #rt::TrackingSignals<#n #float_arg> {
                #never
            }
        }
        #[automatically_derived]
        impl #rt::ConstrainedLaw<#n #float_arg> for #name {
            #[allow(clippy::too_many_arguments)]
            fn constrained(
                &self,
                _: &#vector,
                _: #float,
                _: &[#float; #jet_len],
                _: &#rt::OutputBounds<[#float; #jet_len]>,
                _: &[#float; #gain_count],
                _: #float,
                _: &#actuator_params,
            ) -> #rt::ConstrainedSignals<#n #float_arg> {
                #never
            }
        }
    }
}
