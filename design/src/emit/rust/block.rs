//! The Rust of a block plant (several inputs, docs/mimo.md): `impl BlockPlant`,
//! `BlockTrackingLaw` and `BlockConstrainedLaw`, each body printed by the one printer from
//! its schedule, as the single-input impls are.

use super::{
    Printer, float_argument, float_type, generated_code_allows, literal, pattern_fields,
    runtime_path,
};
use crate::design::Design;
use crate::emit::bodies::Bodies;
use crate::schedule::{Function, LawParameter, PlantFunction};
use crate::signal::{LawKind, Signal};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// The functions a block plant's impls print, the largest first.
pub(super) fn functions() -> Vec<Function> {
    let mut functions = Vec::new();
    for law in [LawKind::Constrained, LawKind::Tracking] {
        functions.extend([Function::Law(law), Function::Command(law)]);
    }
    functions.push(Function::Plant(PlantFunction::VectorField));
    functions
}

/// The three impls of a block plant.
pub(super) fn impls(design: &Design, bodies: &mut Bodies) -> TokenStream {
    let plant = plant_impl(design, bodies);
    let tracking = law_impl(design, bodies, LawKind::Tracking);
    let constrained = law_impl(design, bodies, LawKind::Constrained);
    quote!(#plant #tracking #constrained)
}

/// S (states), M (inputs), the jets' length and the gains' count, as literals.
fn sizes(design: &Design) -> [Literal; 4] {
    let shape = design.shape();
    [shape.states(), shape.inputs(), shape.jet(), shape.gains()].map(Literal::usize_unsuffixed)
}

/// `impl BlockPlant<S, M>`: the names, the constants and the vector field.
fn plant_impl(design: &Design, bodies: &mut Bodies) -> TokenStream {
    let rt = runtime_path();
    let model = &design.model;
    let (float, float_arg) = (float_type(model.float), float_argument(model.float));
    let [s, m, _, _] = sizes(design);
    let name = &model.name;
    let state_names = model.states.iter().map(|s| s.to_string());
    let input_names = model.inputs.iter().map(|s| s.to_string());
    let gamma = literal(model.gamma);
    let barrier_order = Literal::u32_unsuffixed(model.barrier_order);
    let mut printer = Printer::new(design, bodies, Function::Plant(PlantFunction::VectorField));
    let result = printer.output_vector();
    let state = printer.ident(&printer.parameters().state);
    let input = printer.parameter(printer.parameters().input.as_ref());
    let allow = generated_code_allows(printer.body(), &[LawParameter::State, LawParameter::Input]);
    let block = printer.block(result);
    // Only a spec with `unbounded` overrides the default (every output bounded), so that
    // every other spec's expansion stays as it was.
    let bounded = (!model.unbounded.is_empty()).then(|| {
        let flags = (0..design.shape().inputs()).map(|j| model.is_bounded(j));
        quote!(fn bounded_outputs(&self) -> [bool; #m] { [#(#flags),*] })
    });
    quote! {
        #[automatically_derived]
        impl #rt::BlockPlant<#s, #m #float_arg> for #name {
            fn state_names(&self) -> [&str; #s] { [#(#state_names),*] }
            fn input_names(&self) -> [&str; #m] { [#(#input_names),*] }
            fn gamma(&self) -> ::core::primitive::f64 { #gamma }
            fn barrier_order(&self) -> u32 { #barrier_order }
            #bounded
            /// X' = F(X) + G(X) X_next, with the inputs at the last level.
            #allow
            fn vector_field(
                &self,
                #state: &#rt::nalgebra::SVector<#float, #s>,
                #input: &#rt::nalgebra::SVector<#float, #m>,
            ) -> #rt::nalgebra::SVector<#float, #s> #block
        }
    }
}

/// A block law's parameters after `&self`: the runtime's `LawInputs` (and, for the barrier
/// law, `BarrierInputs`), destructured in the signature into the locals the body reads.
fn parameters(printer: &Printer<'_>, law: LawKind) -> TokenStream {
    let design = printer.design;
    let rt = runtime_path();
    let float = float_type(design.model.float);
    let float_arg = float_argument(design.model.float);
    let [s, m, jet, gains] = sizes(design);
    let names = printer.parameters();
    let name = |n: Option<&String>| printer.parameter(n);
    let state = printer.ident(&names.state);
    let (input, reference, gain_list, actuator) = (
        name(names.input.as_ref()),
        name(names.jet.as_ref()),
        name(names.gains.as_ref()),
        name(names.actuator.as_ref()),
    );
    let jet_type = quote!([[#float; #jet]; #m]);
    let fields = pattern_fields(&[
        ("x", &state),
        ("u", &input),
        ("reference", &reference),
        ("gains", &gain_list),
        ("actuator", &actuator),
    ]);
    let inputs = quote! {
        #rt::LawInputs { #fields }: #rt::BlockInputs<'_, #s, #m, #jet_type, [#float; #gains] #float_arg>
    };
    match law {
        LawKind::Tracking => quote!(#inputs),
        LawKind::Constrained => {
            let (bounds, delta) = (name(names.bounds.as_ref()), name(names.delta.as_ref()));
            let fields = pattern_fields(&[("bounds", &bounds), ("delta", &delta)]);
            quote! {
                #inputs,
                #rt::BarrierInputs { #fields }: #rt::BlockBarrier<'_, #jet_type, #m #float_arg>
            }
        }
    }
}

/// The `BlockSignals` literal of a law's body: every vector from its entries' locals.
fn signal_struct(printer: &Printer<'_>, law: LawKind) -> TokenStream {
    let rt = runtime_path();
    let inputs = printer.design.shape().inputs();
    let signals = printer.design.signals(law);
    let vector = |wanted: fn(Signal) -> bool| {
        let entries = (signals.iter())
            .filter(|(signal, _)| wanted(*signal))
            .map(|(signal, _)| printer.output(&signal.local_in(law, inputs)));
        quote!(#rt::nalgebra::SVector::from([#(#entries),*]))
    };
    let phi = vector(|s| matches!(s, Signal::Phi(_)));
    let eta = vector(|s| matches!(s, Signal::Eta(_)));
    let eta_dot = vector(|s| matches!(s, Signal::EtaDot(_)));
    let rho = vector(|s| matches!(s, Signal::Rho(_)));
    let h = vector(|s| matches!(s, Signal::H(_)));
    let u_c = vector(|s| matches!(s, Signal::Uc(_)));
    let v = printer.output(&Signal::Lyapunov.local(law));
    let v_dot = printer.output(&Signal::LyapunovRate.local(law));
    quote! {
        #rt::BlockSignals { phi: #phi, eta: #eta, eta_dot: #eta_dot, rho: #rho, h: #h, u_c: #u_c, v: #v, v_dot: #v_dot }
    }
}

/// `impl BlockTrackingLaw` or `impl BlockConstrainedLaw`: the whole law and its
/// command-only entry point.
fn law_impl(design: &Design, bodies: &mut Bodies, law: LawKind) -> TokenStream {
    let rt = runtime_path();
    let (float, float_arg) = (
        float_type(design.model.float),
        float_argument(design.model.float),
    );
    let [s, m, jet, gains] = sizes(design);
    let name = &design.model.name;
    let mut printer = Printer::new(design, bodies, Function::Law(law));
    let signals = signal_struct(&printer, law);
    let law_parameters = parameters(&printer, law);
    let allow = generated_code_allows(printer.body(), LawParameter::of(law));
    let block = printer.block(signals);
    let mut command = Printer::new(design, bodies, Function::Command(law));
    let command_parameters = parameters(&command, law);
    let command_allow = generated_code_allows(command.body(), LawParameter::of(law));
    let result = command.output_vector();
    let command_block = command.block(result);
    let function = format_ident!("{}", law.name());
    let command_name = format_ident!("{}_command", law.name());
    let (tr, header) = match law {
        LawKind::Tracking => (
            quote!(BlockTrackingLaw),
            quote! {
                type Jet = [[#float; #jet]; #m];
                type Gains = [#float; #gains];
            },
        ),
        LawKind::Constrained => (quote!(BlockConstrainedLaw), quote!()),
    };
    quote! {
        #[automatically_derived]
        impl #rt::#tr<#s, #m #float_arg> for #name {
            #header
            #allow
            fn #function(&self, #law_parameters) -> #rt::BlockSignals<#s, #m #float_arg> #block

            #command_allow
            fn #command_name(&self, #command_parameters) -> #rt::nalgebra::SVector<#float, #m> #command_block
        }
    }
}
