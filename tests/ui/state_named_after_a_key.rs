#[backstep::plant(states = [gamma, x2], x2 = u, input = u)]
pub struct Plant {}

fn main() {}
