#[backstep::plant(x1 = (-1.0f64).ln() * x1 + x2, x2 = u, input = u)]
pub struct Plant {}

fn main() {}
