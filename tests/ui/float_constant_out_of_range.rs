// A constant beyond f32's range cannot be an f32 literal: the design refuses it.
#[backstep::plant(x1 = 1e39 * x1 + u, input = u, float = "f32")]
pub struct Plant {}

fn main() {}
