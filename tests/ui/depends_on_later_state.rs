#[backstep::plant(x1 = x3 + x2, x2 = x3, x3 = u, input = u)]
pub struct Plant {}

fn main() {}
