//! The cost model: what each operation of the emitted code costs on the host, in tenths of a multiplication.
//!
//! An operation count weighs a division or a call like an addition, and they are not alike:
//! on the project's machine a division costs four and a half multiplications and a logarithm
//! fifty. The weights below are `cargo bench -p backstep-bench --bench op_cost` on the
//! project's 2-core AMD EPYC (2026-12-18): the mean of each operation's latency and
//! throughput ratios to a multiplication, over the runtime's own `math`, rounded. They are
//! relative, so they carry across x86-64 machines far better than times do; the choice they
//! make (which derivative strategy) is measured by the side-by-side bench, which
//! docs/performance.md shows.

use super::Code;
use crate::dag::Func;

/// The unit of cost: a multiplication is ten, so a weight keeps its first decimal (a
/// division's 4.5).
pub const PER_MULTIPLICATION: u64 = 10;

/// An addition, subtraction, negation, multiplication or comparison.
const ARITHMETIC: u64 = 10;
/// A division (measured 4.5 multiplications).
const DIVISION: u64 = 45;
/// `powf` (measured 294: libm's `pow`).
const POWF: u64 = 2940;

/// A call of a smooth function (measured: sqrt 13.7, exp 51.6, ln 54.2, sin 19.5, cos 28.4,
/// tan 42.3, tanh 25.3).
fn call(func: Func) -> u64 {
    match func {
        Func::Sqrt => 137,
        Func::Exp => 516,
        Func::Ln => 542,
        Func::Sin => 195,
        Func::Cos => 284,
        Func::Tan => 423,
        Func::Tanh => 253,
    }
}

/// The weights as a reader sees them, in multiplications: "a division 4.5, sqrt 13.7, …,
/// powf 294", read off the constants above so that no text restates them (`backstep
/// expand --stats` prints it under its table).
pub fn cost_weights_in_words() -> String {
    let per = PER_MULTIPLICATION as f64;
    let calls = Func::ALL.map(|func| format!("{} {}", func.name(), call(func) as f64 / per));
    format!(
        "a division {}, {}, powf {}",
        DIVISION as f64 / per,
        calls.join(", "),
        POWF as f64 / per
    )
}

/// `base^k` by repeated squaring, as the runtime's `powi` computes it: a multiplication per
/// squaring and per set bit after the first, and a division for a negative k.
fn power(k: i32) -> u64 {
    let magnitude = k.unsigned_abs();
    let squarings = u64::from(magnitude.max(1).ilog2());
    let extra = u64::from(magnitude.count_ones().saturating_sub(1));
    let multiplications = (squarings + extra).max(1) * ARITHMETIC;
    if k < 0 {
        multiplications + DIVISION
    } else {
        multiplications
    }
}

impl Code {
    /// The tree's cost in tenths of a multiplication, by the weights of this module; loads and
    /// constants are free, and a select's branches both count, as in `operations`.
    pub fn cost(&self) -> u64 {
        match self {
            Code::Local(_) | Code::Literal(_) => 0,
            Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) => ARITHMETIC + a.cost() + b.cost(),
            Code::Div(a, b) => DIVISION + a.cost() + b.cost(),
            Code::Neg(a) => ARITHMETIC + a.cost(),
            Code::Func(func, a) => call(*func) + a.cost(),
            Code::Powi(a, k) => power(*k) + a.cost(),
            Code::Powf(a, _) => POWF + a.cost(),
            Code::Select(c, a, b) => ARITHMETIC + c.cost() + a.cost() + b.cost(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cost_weights_in_words_are_the_measured_ones() {
        assert_eq!(
            cost_weights_in_words(),
            "a division 4.5, sqrt 13.7, exp 51.6, ln 54.2, sin 19.5, cos 28.4, tan 42.3, tanh 25.3, powf 294"
        );
    }

    #[test]
    fn powers_cost_the_multiplications_of_repeated_squaring() {
        // x^2 = x x; x^3 = x^2 x; x^4 = (x^2)^2; x^7 = x^4 x^2 x; x^8 three squarings.
        assert_eq!(power(2), ARITHMETIC);
        assert_eq!(power(3), 2 * ARITHMETIC);
        assert_eq!(power(4), 2 * ARITHMETIC);
        assert_eq!(power(7), 4 * ARITHMETIC);
        assert_eq!(power(8), 3 * ARITHMETIC);
        assert_eq!(power(-2), ARITHMETIC + DIVISION);
    }

    #[test]
    fn a_quotient_costs_more_than_a_product() {
        let x = || Box::new(Code::Local("x".to_owned()));
        assert_eq!(Code::Mul(x(), x()).cost(), PER_MULTIPLICATION);
        assert_eq!(Code::Div(x(), x()).cost(), 45);
        assert_eq!(Code::Func(Func::Ln, x()).cost(), 542);
    }
}
