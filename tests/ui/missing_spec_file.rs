#[backstep::plant(spec = "specs/no_such_plant.toml")]
pub struct Plant {}

fn main() {}
