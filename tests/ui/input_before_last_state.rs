#[backstep::plant(x1 = x2 + u, x2 = u, input = u)]
pub struct Plant {}

fn main() {}
