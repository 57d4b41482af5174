//! The Rust backend: a design's schedules printed as the trait impls the attribute adds.
//!
//! Every function body is a [`Schedule`] (`crate::schedule`), printed by the one printer
//! (`emit::printer`) in Rust's syntax (`emit::bodies`, on every core): a `let` per step, a
//! sine and a cosine of one argument as one `math::sin_cos` call. This module holds the items
//! around the bodies: the trait impls, their signatures (in [`LawParameter::of`]'s order),
//! the signal struct literals, `SPEC_DEFAULTS`, the standalone file and the fallback impls.

use super::bodies::{Bodies, Body, Form};
use crate::design::Design;
use crate::float::FloatType;
use crate::schedule::{Function, FunctionBody, LawParameter, Parameters, PlantFunction, Schedule};
use crate::signal::{LawKind, Signal};
use proc_macro2::{Delimiter, Group, Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

mod block;

/// The lints a generated function allows: only those it needs, each for a reason that
/// holds for straight-line math written by a generator and not for code a person writes:
/// - `unused_variables`, when a parameter of the trait's signature is not used (a drift
///   that ignores the state, a law whose plant has no parameter the signature gives);
/// - `clippy::suboptimal_flops`, when the body has an `a * b + c`: it stays unfused on
///   purpose. `mul_add` is an FMA instruction only where the target has FMA; on the default
///   x86-64 target it is a call, measured 2.9 times slower on a chain of 32 (`cargo bench
///   --bench laws -- multiply-add`), and it would round differently from the interpreter and
///   the CasADi fixtures.
fn generated_code_allows(body: &Schedule, parameters: &[LawParameter]) -> TokenStream {
    let mut lints = Vec::new();
    // `&self` never warns, so the plant's parameters do not count.
    let unused = parameters
        .iter()
        .filter(|&&p| p != LawParameter::PlantParameters)
        .any(|&p| !body.leaves().any(|var| p.reads(var)));
    if unused {
        lints.push(quote!(unused_variables));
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

/// One function's schedule and its printed statements ([`Bodies`]), with what the items
/// around the body need of it: its parameters' identifiers and its outputs' locals.
struct Printer<'a> {
    design: &'a Design,
    function: FunctionBody,
    statements: TokenStream,
}

impl<'a> Printer<'a> {
    fn new(design: &'a Design, bodies: &mut Bodies, function: Function) -> Printer<'a> {
        let Body {
            function,
            statements,
        } = bodies.take(function);
        Printer {
            design,
            function,
            statements,
        }
    }

    fn body(&self) -> &Schedule {
        &self.function.body
    }

    fn parameters(&self) -> &Parameters {
        &self.function.parameters
    }

    /// A local or a parameter by name: the user's own identifier (with its span) for a
    /// state, a parameter or the input, a new one for a name the scope made.
    fn ident(&self, name: &str) -> Ident {
        let model = &self.design.model;
        model
            .states
            .iter()
            .chain(model.params.iter().map(|p| &p.name))
            .chain([&model.input])
            .find(|ident| *ident == name)
            .cloned()
            .unwrap_or_else(|| Ident::new(name, Span::call_site()))
    }

    /// A parameter the function has (the law's jet, say). The function's kind decides which
    /// it has, and only functions that have one ask, so a miss is a bug in this module.
    fn parameter(&self, name: Option<&String>) -> Ident {
        match name {
            Some(name) => self.ident(name),
            None => unreachable!("a parameter this function does not take"),
        }
    }

    /// The local holding an output. Every name asked for is one of the outputs the body was
    /// built with (the same tables name both), so a miss is a bug in this module.
    fn output(&self, name: &str) -> Ident {
        match self.body().output_local(name) {
            Some(local) => self.ident(local),
            None => unreachable!("`{name}` is not an output of this body"),
        }
    }

    /// The function's braced block: the math `use`, the body's statements, then `result`.
    /// Built around the statements, moved, once: `quote!` copies every stream it
    /// interpolates, and the statements are most of the expansion, so they go in as one
    /// group (a group is one token; copying it shares its stream).
    fn block(&mut self, result: TokenStream) -> Group {
        let mut inner = math_use(self.design.model.float);
        inner.extend([std::mem::take(&mut self.statements), result]);
        Group::new(Delimiter::Brace, inner)
    }

    /// The runtime's signal struct literal for a law, built from the table: each field
    /// once, a vector field from its entries' locals, a scalar from its local (with the
    /// field-init shorthand where the local has the field's name), and the backstepping
    /// signals inside the `Backstepping` struct the law's struct embeds.
    fn signal_struct(&self, law: LawKind, path: TokenStream) -> TokenStream {
        let rt = runtime_path();
        let signals = Signal::of(law, self.design.model.order());
        let (core, own): (Vec<Signal>, Vec<Signal>) =
            signals.into_iter().partition(|s| s.is_backstepping());
        let core = self.struct_fields(law, &core);
        let own = self.struct_fields(law, &own);
        quote!(#path { backstepping: #rt::Backstepping { #(#core,)* }, #(#own,)* })
    }

    /// The `field: value` entries of a struct literal for consecutive signals of the table.
    fn struct_fields(&self, law: LawKind, signals: &[Signal]) -> Vec<TokenStream> {
        let rt = runtime_path();
        let mut fields: Vec<TokenStream> = Vec::new();
        let mut vector: Vec<TokenStream> = Vec::new();
        for (i, signal) in signals.iter().enumerate() {
            let local = self.output(&signal.local(law));
            let field = format_ident!("{}", signal.field(law));
            if signal.is_vector_entry() {
                vector.push(quote!(#local));
                let last_entry = signals
                    .get(i + 1)
                    .is_none_or(|next| next.field(law) != signal.field(law));
                if last_entry {
                    let entries = std::mem::take(&mut vector);
                    fields.push(quote!(#field: #rt::nalgebra::SVector::from([#(#entries),*])));
                }
            } else if field == local {
                fields.push(quote!(#field));
            } else {
                fields.push(quote!(#field: #local));
            }
        }
        fields
    }

    /// theta_hat' as an array literal of the body's outputs `theta_hat_dot_*`.
    fn update_law(&self, law: LawKind) -> TokenStream {
        let entries = (0..self.design.unknown_count())
            .map(|k| self.output(&Signal::ThetaHatDot(k).local(law)));
        quote!([#(#entries),*])
    }

    /// A vector constructor from the body's outputs, in order.
    fn output_vector(&self) -> TokenStream {
        let rt = runtime_path();
        let entries = self.body().outputs().map(|name| self.output(name));
        quote!(#rt::nalgebra::SVector::from([#(#entries),*]))
    }
}

/// A finite constant. Lowering rejects right-hand sides with non-finite constants, the
/// validator non-finite parameter values, and `Design::check_leaves` every law and plant
/// function that would hold one, so no other value reaches here.
pub(crate) fn literal(v: f64) -> TokenStream {
    debug_assert!(v.is_finite(), "non-finite literal {v}");
    signed(Literal::f64_unsuffixed(v.abs()), v < 0.0)
}

/// A finite constant as a literal of the float type: for f32, the f32 nearest to the value,
/// printed in the fewest digits that give it back (`0.3`, not the f64 `0.30000000000000004`).
/// The design checks that every constant of an f32 plant is within f32's range.
pub(crate) fn literal_in(v: f64, float: FloatType) -> TokenStream {
    match float {
        FloatType::F64 => literal(v),
        FloatType::F32 => {
            #[allow(clippy::cast_possible_truncation)]
            let single = v as f32;
            debug_assert!(single.is_finite(), "f32 literal out of range {v}");
            signed(Literal::f32_unsuffixed(single.abs()), single < 0.0)
        }
    }
}

/// A literal's magnitude with its sign as a unary minus: a negative literal token would not
/// print as a unary expression that the precedence rules know.
fn signed(magnitude: Literal, negative: bool) -> TokenStream {
    if negative {
        quote!(-#magnitude)
    } else {
        quote!(#magnitude)
    }
}

/// `impl Plant<N>`: the order, the names, f, g and the vector field.
fn plant_impl(design: &Design, bodies: &mut Bodies) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let model = &design.model;
    let name = &model.name;
    let n = Literal::usize_unsuffixed(model.order());
    let state_names = model.states.iter().map(|s| s.to_string());
    let input_name = model.input.to_string();
    let gamma = literal(model.gamma);
    let barrier_order = Literal::u32_unsuffixed(model.barrier_order);

    let mut functions = Vec::new();
    for (fn_name, function, doc) in [
        (
            "drift",
            PlantFunction::Drift,
            " f_i(x): the drift of each state.",
        ),
        (
            "input_gain",
            PlantFunction::InputGain,
            " g_i(x): the gain of x_{i+1} (of u for i = n) in each state.",
        ),
        (
            "vector_field",
            PlantFunction::VectorField,
            " x' = f(x) + g(x) x_{i+1}, with x_{n+1} = u.",
        ),
    ] {
        let mut printer = Printer::new(design, bodies, Function::Plant(function));
        let takes_input = function == PlantFunction::VectorField;
        let result = printer.output_vector();
        let fn_ident = format_ident!("{}", fn_name);
        let state = printer.ident(&printer.parameters().state);
        let input = &model.input;
        let input_param = if takes_input {
            quote!(, #input: #float)
        } else {
            quote!()
        };
        let parameters: &[LawParameter] = if takes_input {
            &[LawParameter::State, LawParameter::Input]
        } else {
            &[LawParameter::State]
        };
        let allow = generated_code_allows(printer.body(), parameters);
        let block = printer.block(result);
        functions.push(quote! {
            #[doc = #doc]
            #allow
            fn #fn_ident(&self, #state: &#rt::nalgebra::SVector<#float, #n> #input_param) -> #rt::nalgebra::SVector<#float, #n> #block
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

/// N, N + 2 and N + 1 as literals: the order, the jets' length, the number of gains.
fn sizes(design: &Design) -> [Literal; 3] {
    [design.model.order(), design.jet_len(), design.gain_count()].map(Literal::usize_unsuffixed)
}

/// What both law impls are made of: the function's parameters, its block (its statements,
/// then the runtime struct literal it returns) and the lints it allows.
struct LawParts {
    /// The parameters after `&self`.
    parameters: TokenStream,
    block: Group,
    allow: TokenStream,
}

fn law_parts(design: &Design, bodies: &mut Bodies, law: LawKind) -> LawParts {
    let rt = runtime_path();
    let mut printer = Printer::new(design, bodies, Function::Law(law));
    let path = match law {
        LawKind::Tracking => quote!(#rt::TrackingSignals),
        LawKind::Constrained => quote!(#rt::ConstrainedSignals),
    };
    let signals = printer.signal_struct(law, path);
    LawParts {
        allow: law_allows(&printer, law),
        parameters: law_parameters(&printer, law),
        block: printer.block(signals),
    }
}

/// The lints a law function allows: its parameters' uses.
fn law_allows(printer: &Printer<'_>, law: LawKind) -> TokenStream {
    generated_code_allows(printer.body(), LawParameter::of(law))
}

/// A law function's parameters after `&self`, named by its scope, in
/// [`LawParameter::of`]'s order: the trait's signature for the whole law and for its
/// command-only entry point alike.
fn law_parameters(printer: &Printer<'_>, law: LawKind) -> TokenStream {
    parameters_of(printer, LawParameter::of(law))
}

/// The parameters after `&self` of a law function taking `list`, named by its scope: the
/// runtime's `LawInputs` (and, as `list`
/// asks, `BarrierInputs` and `EstimateInputs`), each destructured in the signature into
/// the locals the body reads, so that the body is the same whatever the signature.
fn parameters_of(printer: &Printer<'_>, list: &[LawParameter]) -> TokenStream {
    let design = printer.design;
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let [n, jet_len, gain_count] = sizes(design);
    let names = printer.parameters();
    let name = |n: Option<&String>| printer.parameter(n);
    let state = printer.ident(&names.state);
    let input = &design.model.input;
    let (jet, gains, actuator) = (
        name(names.jet.as_ref()),
        name(names.gains.as_ref()),
        name(names.actuator.as_ref()),
    );
    let jet_type = quote!([#float; #jet_len]);
    let fields = pattern_fields(&[
        ("x", &state),
        ("u", input),
        ("reference", &jet),
        ("gains", &gains),
        ("actuator", &actuator),
    ]);
    let mut parameters = vec![quote! {
        #rt::LawInputs { #fields }: #rt::SingleInputs<'_, #n, #jet_type, [#float; #gain_count] #float_arg>
    }];
    if list.contains(&LawParameter::Bounds) {
        let (bounds, delta) = (name(names.bounds.as_ref()), name(names.delta.as_ref()));
        let fields = pattern_fields(&[("bounds", &bounds), ("delta", &delta)]);
        parameters.push(quote! {
            #rt::BarrierInputs { #fields }: #rt::SingleBarrier<'_, #jet_type #float_arg>
        });
    }
    if list.contains(&LawParameter::Estimate) {
        let (estimate, adaptation) = (
            name(names.estimate.as_ref()),
            name(names.adaptation.as_ref()),
        );
        let fields = pattern_fields(&[("theta_hat", &estimate), ("adaptation", &adaptation)]);
        let p = Literal::usize_unsuffixed(design.unknown_count());
        parameters.push(quote! {
            #rt::EstimateInputs { #fields }: #rt::EstimateInputs<'_, #p #float_arg>
        });
    }
    quote!(#(#parameters,)*)
}

/// The fields of a struct pattern, each bound to the local the body reads it as: `x: state`,
/// or `gains` alone where the two are one name.
fn pattern_fields(fields: &[(&str, &Ident)]) -> TokenStream {
    let fields = fields.iter().map(|&(field, local)| {
        if local == field {
            quote!(#local)
        } else {
            let field = Ident::new(field, Span::call_site());
            quote!(#field: #local)
        }
    });
    quote!(#(#fields),*)
}

/// The command-only entry point of a law (`tracking_command`, `constrained_command`): u_c
/// and only what it depends on, so deployed code does not pay for V, V' and the rest.
fn command_fn(design: &Design, bodies: &mut Bodies, law: LawKind) -> TokenStream {
    let float = float_type(design.model.float);
    let mut printer = Printer::new(design, bodies, Function::Command(law));
    let parameters = law_parameters(&printer, law);
    let u_c = printer.output("u_c");
    let name = format_ident!("{}_command", law.name());
    let allow = law_allows(&printer, law);
    let block = printer.block(quote!(#u_c));
    quote! {
        #allow
        fn #name(&self, #parameters) -> #float #block
    }
}

/// `impl TrackingLaw<N>` or `impl ConstrainedLaw<N>`: the whole law, its command-only entry
/// point, and for the tracking law the jets' and gains' types (which the barrier law's
/// trait inherits).
fn law_impl(design: &Design, bodies: &mut Bodies, law: LawKind) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let name = &design.model.name;
    let [n, jet_len, gain_count] = sizes(design);
    let LawParts {
        parameters,
        block,
        allow,
    } = law_parts(design, bodies, law);
    let command = command_fn(design, bodies, law);
    let estimated = estimated_methods(design, law);
    let function = format_ident!("{}", law.name());
    let (tr, output, header) = match law {
        LawKind::Tracking => (
            quote!(TrackingLaw),
            quote!(TrackingSignals),
            quote! {
                type Jet = [#float; #jet_len];
                type Gains = [#float; #gain_count];
            },
        ),
        LawKind::Constrained => {
            let condition = barrier_condition(design);
            (
                quote!(ConstrainedLaw),
                quote!(ConstrainedSignals),
                quote!(#[doc = #condition]),
            )
        }
    };
    let law_fn = quote! {
        #allow
        fn #function(&self, #parameters) -> #rt::#output<#n #float_arg> #block
    };
    // The tracking law's associated types are items before the function; the barrier
    // law's condition is the function's doc comment.
    quote! {
        #[automatically_derived]
        impl #rt::#tr<#n #float_arg> for #name {
            #header
            #law_fn

            #command
            #estimated
        }
    }
}

/// For a spec with unknowns, the law trait's run-time estimation methods, forwarded to the
/// adaptive law's own (`impl AdaptiveTrackingLaw`), so that the runtime's adaptive
/// controllers (`with_adaptation`) run the generated law; nothing for a spec without.
fn estimated_methods(design: &Design, law: LawKind) -> TokenStream {
    if !design.is_adaptive() {
        return quote!();
    }
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let [n, ..] = sizes(design);
    let p = Literal::usize_unsuffixed(design.unknown_count());
    let inputs = quote!(inputs: #rt::SingleInputs<'_, #n, Self::Jet, Self::Gains, #float>);
    let estimation = quote!(estimation: #rt::Estimation<'_, #float>);
    match law {
        LawKind::Tracking => quote! {
            fn estimate_count(&self) -> usize { #p }
            fn estimate_name(&self, k: usize) -> &str {
                #rt::law::estimate_name_of::<Self, #n, #p, #float>(self, k)
            }
            fn estimated_tracking(&self, #inputs, #estimation) -> #rt::TrackingSignals<#n, #float> {
                #rt::law::estimated_tracking_of::<Self, #n, #p, #float>(self, inputs, estimation)
            }
            fn estimated_tracking_command(&self, #inputs, #estimation) -> #float {
                #rt::law::estimated_tracking_command_of::<Self, #n, #p, #float>(self, inputs, estimation)
            }
        },
        LawKind::Constrained => {
            let barrier = quote!(barrier: #rt::SingleBarrier<'_, Self::Jet, #float>);
            quote! {
                fn estimated_constrained(&self, #inputs, #barrier, #estimation) -> #rt::ConstrainedSignals<#n, #float> {
                    #rt::law::estimated_constrained_of::<Self, #n, #p, #float>(self, inputs, barrier, estimation)
                }
                fn estimated_constrained_command(&self, #inputs, #barrier, #estimation) -> #float {
                    #rt::law::estimated_constrained_command_of::<Self, #n, #p, #float>(self, inputs, barrier, estimation)
                }
            }
        }
    }
}

/// `impl AdaptiveTrackingLaw<N, P>` or `impl AdaptiveConstrainedLaw<N, P>` for a spec with
/// unknowns: the whole adaptive law (its signals and theta_hat') and its command-only entry
/// point (u_c and theta_hat'), in [`LawParameter::of_adaptive`]'s order.
fn adaptive_law_impl(design: &Design, bodies: &mut Bodies, law: LawKind) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let name = &design.model.name;
    let [n, ..] = sizes(design);
    let p = Literal::usize_unsuffixed(design.unknown_count());
    let list = LawParameter::of_adaptive(law);
    let mut whole = Printer::new(design, bodies, Function::AdaptiveLaw(law));
    let parameters = parameters_of(&whole, list);
    let allow = generated_code_allows(whole.body(), list);
    let path = match law {
        LawKind::Tracking => quote!(#rt::TrackingSignals),
        LawKind::Constrained => quote!(#rt::ConstrainedSignals),
    };
    let signals = whole.signal_struct(law, path.clone());
    let rates = whole.update_law(law);
    let block = whole.block(quote!(#rt::Adaptive { law: #signals, theta_hat_dot: #rates }));
    let mut command = Printer::new(design, bodies, Function::AdaptiveCommand(law));
    let command_parameters = parameters_of(&command, list);
    let command_allow = generated_code_allows(command.body(), list);
    let u_c = command.output("u_c");
    let command_rates = command.update_law(law);
    let command_block = command.block(quote!((#u_c, #command_rates)));
    let function = format_ident!("adaptive_{}", law.name());
    let command_function = format_ident!("adaptive_{}_command", law.name());
    let (tr, header) = match law {
        LawKind::Tracking => {
            let names = design
                .model
                .unknown
                .iter()
                .map(|&i| design.model.params[i].name.to_string());
            let fields = design
                .model
                .unknown
                .iter()
                .map(|&i| &design.model.params[i].name);
            (
                quote!(AdaptiveTrackingLaw),
                quote! {
                    fn unknown_names(&self) -> [&str; #p] { [#(#names),*] }
                    fn nominal_estimates(&self) -> [#float; #p] { [#(self.#fields),*] }
                },
            )
        }
        LawKind::Constrained => (quote!(AdaptiveConstrainedLaw), quote!()),
    };
    quote! {
        #[automatically_derived]
        impl #rt::#tr<#n, #p #float_arg> for #name {
            #header
            #allow
            fn #function(&self, #parameters) -> #rt::Adaptive<#path<#n #float_arg>, #p #float_arg> #block

            #command_allow
            fn #command_function(&self, #command_parameters) -> (#float, [#float; #p]) #command_block
        }
    }
}

/// The barrier law's doc line: whether r and n meet the paper's condition 2r >= n.
fn barrier_condition(design: &Design) -> String {
    let model = &design.model;
    if design.barrier_order_meets_paper_condition() {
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
    }
}

/// The functions the impls print, the largest first (the adaptive laws, then the known
/// laws, then the plant's), so that the workers finish together ([`Bodies::of`]).
fn functions(design: &Design) -> Vec<Function> {
    if !design.model.is_single_input() {
        return block::functions();
    }
    let laws = [LawKind::Constrained, LawKind::Tracking];
    let mut functions = Vec::new();
    if design.is_adaptive() {
        for law in laws {
            functions.extend([Function::AdaptiveLaw(law), Function::AdaptiveCommand(law)]);
        }
    }
    for law in laws {
        functions.extend([Function::Law(law), Function::Command(law)]);
    }
    functions.extend(
        [
            PlantFunction::Drift,
            PlantFunction::InputGain,
            PlantFunction::VectorField,
        ]
        .map(Function::Plant),
    );
    functions
}

/// Everything the attribute adds beside the struct.
pub fn impls(design: &Design) -> TokenStream {
    impls_with(design, &mut bodies(design, Form::Tokens))
}

/// Every function's body, in one form.
pub(super) fn bodies(design: &Design, form: Form) -> Bodies {
    Bodies::of(design, &functions(design), form)
}

/// The impls, around the bodies given.
fn impls_with(design: &Design, bodies: &mut Bodies) -> TokenStream {
    let laws = if design.model.is_single_input() {
        let plant = plant_impl(design, bodies);
        let tracking = law_impl(design, bodies, LawKind::Tracking);
        let constrained = law_impl(design, bodies, LawKind::Constrained);
        let adaptive = design.is_adaptive().then(|| {
            let tracking = adaptive_law_impl(design, bodies, LawKind::Tracking);
            let constrained = adaptive_law_impl(design, bodies, LawKind::Constrained);
            quote!(#tracking #constrained)
        });
        quote!(#plant #tracking #constrained #adaptive)
    } else {
        block::impls(design, bodies)
    };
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
    quote!(#laws #defaults)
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
    standalone_with(design, &mut bodies(design, Form::Tokens))
}

/// The standalone file around the bodies given.
pub(super) fn standalone_with(design: &Design, bodies: &mut Bodies) -> TokenStream {
    let model = &design.model;
    let name = &model.name;
    let fields = model.params.iter().map(|p| &p.name);
    let defaults = field_defaults(design);
    let impls = impls_with(design, bodies);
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
    /// The names `unknown` lists, when it lists any: the adaptive laws' traits too.
    pub unknown: Vec<String>,
}

/// The trait impls of a plant whose spec has errors, with bodies that never run (the crate
/// does not compile, for the spec's own errors). They stop the cascade: without them, every
/// use of the plant's traits would add an error of its own (thiserror's fallback).
pub fn fallback_impls(shape: &FallbackShape) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(shape.float);
    let float_arg = float_argument(shape.float);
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
    let adaptive = (!shape.unknown.is_empty()).then(|| fallback_adaptive_impls(shape));
    quote! {
        #adaptive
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
                _: #rt::SingleInputs<'_, #n, [#float; #jet_len], [#float; #gain_count] #float_arg>,
            ) -> #rt::TrackingSignals<#n #float_arg> {
                #never
            }
        }
        #[automatically_derived]
        impl #rt::ConstrainedLaw<#n #float_arg> for #name {
            fn constrained(
                &self,
                _: #rt::SingleInputs<'_, #n, [#float; #jet_len], [#float; #gain_count] #float_arg>,
                _: #rt::SingleBarrier<'_, [#float; #jet_len] #float_arg>,
            ) -> #rt::ConstrainedSignals<#n #float_arg> {
                #never
            }
        }
    }
}

/// The adaptive laws' traits of a plant whose spec has errors and lists unknowns, with
/// bodies that never run, as [`fallback_impls`] gives the others.
fn fallback_adaptive_impls(shape: &FallbackShape) -> TokenStream {
    let rt = runtime_path();
    let float = float_type(shape.float);
    let float_arg = float_argument(shape.float);
    let name = &shape.name;
    let n = Literal::usize_unsuffixed(shape.states.len());
    let p = Literal::usize_unsuffixed(shape.unknown.len());
    let jet = quote!([#float; #n + 2]);
    let gains = quote!([#float; #n + 1]);
    let estimates = quote!([#float; #p]);
    let names = &shape.unknown;
    let never = quote!(::core::unreachable!(
        "the plant's spec has errors, reported above"
    ));
    quote! {
        #[automatically_derived]
        impl #rt::AdaptiveTrackingLaw<#n, #p #float_arg> for #name {
            fn unknown_names(&self) -> [&str; #p] { [#(#names),*] }
            fn nominal_estimates(&self) -> #estimates { #never }
            fn adaptive_tracking(
                &self,
                _: #rt::SingleInputs<'_, #n, #jet, #gains #float_arg>,
                _: #rt::EstimateInputs<'_, #p #float_arg>,
            ) -> #rt::Adaptive<#rt::TrackingSignals<#n #float_arg>, #p #float_arg> {
                #never
            }
        }
        #[automatically_derived]
        impl #rt::AdaptiveConstrainedLaw<#n, #p #float_arg> for #name {
            fn adaptive_constrained(
                &self,
                _: #rt::SingleInputs<'_, #n, #jet, #gains #float_arg>,
                _: #rt::SingleBarrier<'_, #jet #float_arg>,
                _: #rt::EstimateInputs<'_, #p #float_arg>,
            ) -> #rt::Adaptive<#rt::ConstrainedSignals<#n #float_arg>, #p #float_arg> {
                #never
            }
        }
    }
}
