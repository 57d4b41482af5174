// A plant of several inputs names one input per state of a level: three inputs for levels
// of two is refused on the input list, and a level of another width on that level.
#[backstep::plant(
    levels = [[x1, x2], [w1]],
    input = [u1, u2, u3],
    x1 = w1,
    x2 = x1,
    w1 = u1,
)]
pub struct Pair {}

fn main() {}
