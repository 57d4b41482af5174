//! A plant's shape, the one place every crate asks for sizes: n levels of m states each, m
//! inputs and m outputs, p unknowns, and where each of them sits in the flat arrays the
//! design's consumers lay out (a batch's row, a certification box, a reference's jet).
//!
//! The sizes that were once recomputed as `n + 2`, `n + 1`, `3n + 4 + p` and `order + 2 + p`
//! in the evaluator, the certifier and the Python layer are methods here, named for what
//! they count, so a plant with several inputs changes them in one place.

use crate::dag::Var;

/// What one side of a certification box (one coordinate of its points) is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The state of that flat index.
    State(usize),
    /// Input u_{j+1}.
    Input(usize),
    /// The time.
    Time,
    /// The estimate theta_hat_{k+1}.
    Estimate(usize),
}

/// The sizes of a strict-feedback plant and its laws.
///
/// Invariant: at least one level and one input (a spec has a state and an input before it
/// becomes a model); the states are laid out level by level, each level's m channels in
/// order, so state `level * m + channel` is channel `channel` of level `level` (0-based).
/// With m = 1 every size and offset is the single-input law's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shape {
    levels: usize,
    inputs: usize,
    unknowns: usize,
}

impl Shape {
    /// A plant of `levels` levels of `inputs` states each, driven by `inputs` inputs, with
    /// `unknowns` unknown parameters.
    pub fn new(levels: usize, inputs: usize, unknowns: usize) -> Shape {
        debug_assert!(
            levels >= 1 && inputs >= 1,
            "a plant has a state and an input"
        );
        Shape {
            levels,
            inputs,
            unknowns,
        }
    }

    /// A single-input plant of order `order` with `unknowns` unknown parameters.
    pub fn single_input(order: usize, unknowns: usize) -> Shape {
        Shape::new(order, 1, unknowns)
    }

    /// The same plant with `unknowns` unknown parameters.
    pub fn with_unknowns(self, unknowns: usize) -> Shape {
        Shape { unknowns, ..self }
    }

    /// The order n: the number of levels (for a single-input plant, of states).
    pub fn order(self) -> usize {
        self.levels
    }

    /// m, the inputs; also the outputs (the first level) and each level's width.
    pub fn inputs(self) -> usize {
        self.inputs
    }

    /// p, the unknown parameters an adaptive law estimates (0 for a plant known exactly).
    pub fn unknowns(self) -> usize {
        self.unknowns
    }

    /// Every state of every level: n m.
    pub fn states(self) -> usize {
        self.levels * self.inputs
    }

    /// The flat index of channel `channel` of level `level` (both 0-based).
    pub fn state(self, level: usize, channel: usize) -> usize {
        debug_assert!(level < self.levels && channel < self.inputs);
        level * self.inputs + channel
    }

    /// The level a flat state index belongs to.
    pub fn level_of(self, state: usize) -> usize {
        state / self.inputs
    }

    /// What drives state `state` (flat index): the same channel of the next level, or, at
    /// the last level, that channel's input. The strict-feedback form is this map.
    pub fn driver(self, state: usize) -> Var {
        let next = state + self.inputs;
        if next < self.states() {
            Var::State(next)
        } else {
            Var::Input(next - self.states())
        }
    }

    /// One output's reference jet (and each bound's): y_d, y_d', ..., y_d^(n+1), n + 2
    /// values, since u_c reads the (n+1)-th derivative.
    pub fn jet(self) -> usize {
        self.levels + 2
    }

    /// The levels a gain is given for: k_1..k_{n+1}, the last one rho's.
    pub fn gain_levels(self) -> usize {
        self.levels + 1
    }

    /// Every gain: one per level and channel, (n + 1) m.
    pub fn gains(self) -> usize {
        self.gain_levels() * self.inputs
    }

    /// The values of one point of a law in a batch's row, in the `eval` contract's order:
    /// phi, eta and eta' (n m each), rho and u_c (m each), V and V', theta_hat' (p).
    pub fn law_row(self) -> usize {
        3 * self.states() + 2 * self.inputs + 2 + self.unknowns
    }

    /// The sides of a certification box: every state, every input, the time, every
    /// estimate.
    pub fn box_sides(self) -> usize {
        self.states() + self.inputs + 1 + self.unknowns
    }

    /// What side `side` of a box is; `None` past the last.
    pub fn box_side(self, side: usize) -> Option<Side> {
        let states = self.states();
        Some(match side {
            _ if side < states => Side::State(side),
            _ if side < self.box_time() => Side::Input(side - states),
            _ if side == self.box_time() => Side::Time,
            _ if side < self.box_sides() => Side::Estimate(side - self.box_time() - 1),
            _ => return None,
        })
    }

    /// The side of a box that input `j`'s interval is (0-based).
    pub fn box_input(self, j: usize) -> usize {
        debug_assert!(j < self.inputs);
        self.states() + j
    }

    /// The side of a box that the time's interval is.
    pub fn box_time(self) -> usize {
        self.states() + self.inputs
    }

    /// The side of a box that estimate theta_hat_{k+1}'s interval is.
    pub fn box_estimate(self, k: usize) -> usize {
        self.box_time() + 1 + k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The single-input sizes, written out as the math note counts them, so a change to
    /// the general formulas that moved them would fail here.
    #[test]
    fn one_input_has_the_single_input_laws_sizes() {
        for n in 1..=8 {
            for p in 0..=3 {
                let shape = Shape::single_input(n, p);
                assert_eq!(shape.states(), n);
                assert_eq!(shape.jet(), n + 2);
                assert_eq!(shape.gains(), n + 1);
                assert_eq!(shape.law_row(), 3 * n + 4 + p);
                assert_eq!(shape.box_sides(), n + 2 + p);
                assert_eq!(shape.box_input(0), n);
                assert_eq!(shape.box_time(), n + 1);
                assert_eq!(shape.box_estimate(0), n + 2);
                for i in 0..n {
                    let next = if i + 1 < n {
                        Var::State(i + 1)
                    } else {
                        Var::Input(0)
                    };
                    assert_eq!(shape.driver(i), next);
                    assert_eq!(shape.level_of(i), i);
                }
            }
        }
    }

    #[test]
    fn every_side_of_a_box_is_named_where_its_offset_puts_it() {
        for shape in [Shape::single_input(3, 0), Shape::new(2, 3, 2)] {
            let sides: Vec<Side> = (0..shape.box_sides())
                .map(|side| shape.box_side(side).expect("a side inside the box"))
                .collect();
            for (side, &named) in sides.iter().enumerate() {
                let offset = match named {
                    Side::State(i) => i,
                    Side::Input(j) => shape.box_input(j),
                    Side::Time => shape.box_time(),
                    Side::Estimate(k) => shape.box_estimate(k),
                };
                assert_eq!(offset, side, "{shape:?}: {named:?}");
            }
            assert_eq!(shape.box_side(shape.box_sides()), None);
        }
    }

    #[test]
    fn several_inputs_lay_out_level_by_level() {
        // Two levels of three channels: q1 q2 q3 w1 w2 w3, the inputs after.
        let shape = Shape::new(2, 3, 1);
        assert_eq!(shape.states(), 6);
        assert_eq!(shape.state(1, 2), 5);
        assert_eq!(shape.level_of(4), 1);
        assert_eq!(shape.driver(0), Var::State(3));
        assert_eq!(shape.driver(3), Var::Input(0));
        assert_eq!(shape.driver(5), Var::Input(2));
        assert_eq!(shape.gains(), 9);
        assert_eq!(shape.law_row(), 18 + 6 + 2 + 1);
        assert_eq!(shape.box_sides(), 6 + 3 + 1 + 1);
        assert_eq!(shape.box_input(2), 8);
        assert_eq!(shape.box_time(), 9);
        assert_eq!(shape.box_estimate(0), 10);
    }
}
