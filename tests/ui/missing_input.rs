#[backstep::plant(x1 = x2, x2 = x1)]
pub struct Plant {}

fn main() {}
