//! Passes the target triple on: the export builds its binary for the platform it runs on.

fn main() {
    let target = std::env::var("TARGET").unwrap_or_else(|_| "x86_64-unknown-linux-gnu".to_owned());
    println!("cargo:rustc-env=BACKSTEP_FMU_TARGET={target}");
    println!("cargo:rerun-if-changed=build.rs");
}
