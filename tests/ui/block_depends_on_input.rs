// A block plant's first level may not read an input: the error sits on the input's use.
#[backstep::plant(
    levels = [[x1, x2], [w1, w2]],
    input = [u1, u2],
    x1 = w1 + 0.5 * u2,
    x2 = w2,
    w1 = u1,
    w2 = u2,
)]
pub struct Pair {}

fn main() {}
