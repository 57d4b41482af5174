#[backstep::plant(x1 = x2, x2 = u, input = u, gamma = 1e-300)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
