//! Passes the target triple to the tests, which compile a C program for it with the cc crate.

fn main() {
    if let Ok(target) = std::env::var("TARGET") {
        println!("cargo:rustc-env=BACKSTEP_FIRMWARE_TARGET={target}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
