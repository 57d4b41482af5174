// Then how each unknown enters, in one pass: `c` inside g_1 (the law divides by it), `a`
// squared in the drift (its regressor depends on it).
#[backstep::plant(
    x1 = a * a * x1 + (1.0 + c) * x2,
    x2 = b * x2 + u,
    input = u,
    unknown = [c, a]
)]
pub struct Plant {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

fn main() {}
