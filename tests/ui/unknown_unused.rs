// An unknown that no right-hand side reads would be estimated by an update law whose
// regressor is zero everywhere: its estimate never moves. It is refused on its name.
#[backstep::plant(
    x1 = a * x1 + x2,
    x2 = b * x2 + u,
    input = u,
    unknown = [a, c]
)]
pub struct Plant {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

fn main() {}
