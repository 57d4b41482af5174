//! The `#[backstep::plant]` attribute: parse, call the design, emit or report.
//!
//! Everything of substance lives in `backstep-design`; this crate only moves tokens between
//! `proc_macro` and `proc_macro2` and turns errors into `compile_error!`s.

use proc_macro::TokenStream;
use quote::quote;

/// Generates the plant and its controllers for a struct whose `f64` fields are parameters.
///
/// ```text
/// #[backstep::plant(x1 = a * x1 + x2, x2 = x1.sin() + u, input = u)]
/// #[backstep::plant(spec = "specs/paper.toml")]
/// ```
/// Its seven keys: the right-hand sides with `input = u`, or `spec = "..."` (a spec file);
/// and, optional, `states = [x1, x2]` (the order; default: the order written), `gamma = 2`
/// (the exponent of h(u)), `r = 1` (the barrier exponent), `float = "f32"` (the precision
/// the code computes in; `f32` fields then) and `unknown = [a, b]` (the parameters the
/// adaptive laws estimate). docs/specs.md has each key's rules.
#[proc_macro_attribute]
pub fn plant(args: TokenStream, item: TokenStream) -> TokenStream {
    // syn's parser, the design and the emitter recurse; the limits of `backstep_design::limits`
    // bound their depth and this stack holds it, so no spec can overflow rustc's stack.
    backstep_design::limits::with_design_stack(|| expand(args.into(), item.into())).into()
}

fn expand(
    args: proc_macro2::TokenStream,
    item: proc_macro2::TokenStream,
) -> proc_macro2::TokenStream {
    let item_struct: syn::ItemStruct = match syn::parse2(item.clone()) {
        Ok(item_struct) => item_struct,
        Err(error) => {
            let error = syn::Error::new(
                error.span(),
                "#[backstep::plant] goes on a struct whose f64 fields are the plant's parameters",
            );
            return error.into_compile_error();
        }
    };
    let manifest_dir = std::env::var_os("CARGO_MANIFEST_DIR").map(std::path::PathBuf::from);
    let result = backstep_design::internals::parse_attribute(
        args.clone(),
        &item_struct,
        manifest_dir.as_deref(),
    )
    .and_then(|parsed| {
        let design = backstep_design::design_from_spec(&parsed.spec)?;
        Ok((design, parsed.spec_file))
    });
    match result {
        Ok((design, spec_file)) => {
            let impls = backstep_design::internals::impls(&design);
            // Including the file makes cargo rebuild the crate when the spec changes.
            let track = spec_file
                .and_then(|path| path.to_str().map(str::to_owned))
                .map(|path| {
                    quote!(
                        const _: &[u8] = include_bytes!(#path);
                    )
                });
            quote!(#item_struct #impls #track)
        }
        // The struct is kept, and where the states and the input are known the trait impls
        // too (with bodies that never run), so that uses of the plant do not cascade into
        // errors of their own: the user sees the spec's errors alone.
        Err(error) => {
            let error = error.into_compile_error();
            let fallback = backstep_design::internals::fallback_shape(
                args,
                &item_struct,
                manifest_dir.as_deref(),
            )
            .map(|shape| backstep_design::internals::fallback_impls(&shape));
            quote!(#item_struct #error #fallback)
        }
    }
}
