#[backstep::plant(x1 = q * x1 + x2, x2 = a * x1 + u, input = u)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
