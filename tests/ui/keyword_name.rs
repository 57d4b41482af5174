#[backstep::plant(x1 = x2, x2 = u, input = self)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
