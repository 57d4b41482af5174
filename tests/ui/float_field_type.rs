// A plant in f32 takes its parameters as f32 fields: an f64 field used in the dynamics is not
// one, and the message says what to declare.
#[backstep::plant(x1 = a * x1 + u, input = u, float = "f32")]
pub struct Plant {
    pub a: f64,
}

fn main() {}
