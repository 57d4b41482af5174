#[backstep::plant(x1 = a * x1 + u, input = u, unknown = a)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
