#[backstep::plant(x1 = n * x1 + x2, x2 = u, input = u)]
pub struct Plant {
    pub n: f32,
}

fn main() {}
