// The names in `unknown` are checked first, each mistake reported on its name: one that is
// no parameter, one listed twice.
#[backstep::plant(
    x1 = a * x1 + x2,
    x2 = b * x2 + u,
    input = u,
    unknown = [q, b, b]
)]
pub struct Plant {
    pub a: f64,
    pub b: f64,
}

fn main() {}
