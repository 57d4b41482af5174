#[backstep::plant(x1 = x2, x2 = u, input = u, r = 1073741824)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
