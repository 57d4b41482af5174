//! Compile-fail tests: each spec mistake gets a clear error spanned on the offending tokens.

#[test]
fn spec_mistakes_are_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}

#[test]
fn generated_code_compiles_beside_shadowing_names() {
    let t = trybuild::TestCases::new();
    t.pass("tests/ui-pass/*.rs");
}
