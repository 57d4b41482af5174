//! Compile-fail tests: each spec mistake gets a clear error spanned on the offending tokens;
//! and generated code that compiles beside names that shadow the ones it uses.
//!
//! One `TestCases`, so trybuild builds its test crate's dependencies once for both kinds.

#[test]
fn spec_mistakes_are_compile_errors_and_generated_code_compiles_beside_shadowing_names() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
    t.pass("tests/ui-pass/*.rs");
}
