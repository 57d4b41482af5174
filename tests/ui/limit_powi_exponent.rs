#[backstep::plant(x1 = x1.powi(-2147483647) + x2, x2 = x1.powi(-2).powi(1073741824) + u, input = u)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
