//! Compile-fail tests: each spec mistake gets a clear error spanned on the offending tokens.

#[test]
fn spec_mistakes_are_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
