// Every mistake is reported in one pass, each on its own tokens.
#[backstep::plant(x1 = x1.abs() + x2, x2 = b * x2 + u, input = u)]
pub struct Plant {}

fn main() {}
