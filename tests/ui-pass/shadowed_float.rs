//! Generated code is hygienic: a user's `type f64 = f32;` in scope does not change the law's
//! types, and the plant still implements the traits over the real f64.
#![allow(non_camel_case_types, dead_code)]

type f64 = f32;

#[backstep::plant(x1 = a * x1.powi(2) + x2, x2 = x1 * x2 + (1.0 + x1.powi(2)) * u, input = u)]
pub struct Paper {
    pub a: core::primitive::f64,
}

#[backstep::plant(
    x1 = x1.sin() + x2,
    x2 = x1 * x2 + x3,
    x3 = (x1 * x2).tanh() + (2.0 + x3.cos()) * u,
    input = u,
    r = 2
)]
pub struct Third {}

fn main() {
    use backstep::prelude::*;
    let plant = Paper { a: 0.1 };
    let x = SVector::<core::primitive::f64, 2>::new(0.1, 0.0);
    let _ = plant.vector_field(&x, 0.0);
}
