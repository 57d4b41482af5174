//! The main job's package: the paper's simulation study is `examples/paper.rs` (run it with
//! `cargo run --release --example paper`); this library holds nothing.
