#[backstep::plant(states = [x1, x2], x1 = x2, input = u)]
pub struct Plant {}

fn main() {}
