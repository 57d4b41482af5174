// `float` takes "f64" or "f32"; anything else is an error on the string.
#[backstep::plant(x1 = a * x1 + u, input = u, float = "f16")]
pub struct Plant {
    pub a: f64,
}

fn main() {}
