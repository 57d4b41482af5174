#[backstep::plant(x1 = x2, x2 = x3, x3 = x4, x4 = x5, x5 = x6, x6 = x7, x7 = x8, x8 = x9, x9 = x10, x10 = x11, x11 = x12, x12 = x13, x13 = x14, x14 = x15, x15 = x16, x16 = x17, x17 = x18, x18 = x19, x19 = x20, x20 = x21, x21 = x22, x22 = x23, x23 = x24, x24 = x25, x25 = x26, x26 = x27, x27 = x28, x28 = x29, x29 = x30, x30 = x31, x31 = x32, x32 = x33, x33 = x34, x34 = x35, x35 = x36, x36 = x37, x37 = x38, x38 = x39, x39 = x40, x40 = u, input = u)]
pub struct Plant {
    pub a: f64,
}

fn main() {}
