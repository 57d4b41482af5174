//! A point of the `eval` contract in the runtime's argument types: what a generated law, a
//! `TapePlant` or a test calls a law with at that point, owned, with its `LawInputs` and
//! `BarrierInputs` borrowed from it.

use crate::block::{BlockPoint, PerChannel};
use crate::interp::{Point, PointError};
use backstep_design::LawKind;
use backstep_runtime::nalgebra::SVector;
use backstep_runtime::{
    ActuatorParams, BlockBarrier, BlockConstrainedLaw, BlockInputs, ConstrainedLaw, FloatArray,
    LawInputs, OutputBounds, SingleBarrier, SingleInputs, TrackingLaw,
};

/// A single-input point's arguments for a law of order `N` whose jets are `J` and gains `G`
/// (`[f64; N + 2]` and `[f64; N + 1]` for a generated law). A tracking point has no bounds
/// and no delta, which the tracking law does not read: they are zeros and 1.
#[derive(Clone, Copy, Debug)]
pub struct PointArguments<const N: usize, J, G> {
    pub x: SVector<f64, N>,
    pub u: f64,
    pub jet: J,
    pub bounds: OutputBounds<J>,
    pub gains: G,
    pub delta: f64,
    pub actuator: ActuatorParams,
}

impl<const N: usize, J: FloatArray, G: FloatArray> PointArguments<N, J, G> {
    /// The arguments at `point`, its lengths checked against N, the jets' and the gains'.
    pub fn new(point: &Point) -> Result<Self, PointError> {
        let length =
            |name, values: &[f64], want| PointError::expect_length(name, values.len(), want, N);
        length("x", &point.x, N)?;
        length("yd", &point.y_d, J::LEN)?;
        length("k", &point.k, G::LEN)?;
        for (name, bound) in [("lo", &point.lo), ("hi", &point.hi)] {
            if !bound.is_empty() {
                length(name, bound, J::LEN)?;
            }
        }
        Ok(PointArguments {
            x: SVector::from_column_slice(&point.x),
            u: point.u,
            jet: filled(&point.y_d),
            bounds: OutputBounds {
                lower: filled(&point.lo),
                upper: filled(&point.hi),
            },
            gains: filled(&point.k),
            delta: point.delta.unwrap_or(1.0),
            actuator: ActuatorParams {
                u_min: point.u_min,
                u_max: point.u_max,
                p1: point.p1,
                p2: point.p2,
            },
        })
    }

    /// The law's inputs.
    pub fn inputs(&self) -> SingleInputs<'_, N, J, G> {
        LawInputs {
            x: &self.x,
            u: self.u,
            reference: &self.jet,
            gains: &self.gains,
            actuator: &self.actuator,
        }
    }

    /// The barrier law's own inputs.
    pub fn barrier(&self) -> SingleBarrier<'_, J> {
        backstep_runtime::BarrierInputs {
            bounds: &self.bounds,
            delta: self.delta,
        }
    }

    /// u_c from the command-only entry point of `plant`'s law `law`.
    pub fn command<P>(&self, plant: &P, law: LawKind) -> f64
    where
        P: TrackingLaw<N, Jet = J, Gains = G> + ConstrainedLaw<N>,
    {
        match law {
            LawKind::Tracking => plant.tracking_command(self.inputs()),
            LawKind::Constrained => plant.constrained_command(self.inputs(), self.barrier()),
        }
    }
}

/// The array of `values`, zeros where it gives none (lengths checked by the caller).
fn filled<A: FloatArray>(values: &[f64]) -> A {
    let mut array = A::filled(0.0);
    for (slot, &value) in array.as_mut().iter_mut().zip(values) {
        *slot = value;
    }
    array
}

/// A block point's arguments for a law of `S` states and `M` inputs, jets of `J`, `G` gains.
/// A tracking point's bounds are zeros and each delta 1; an unbounded output's bounds are
/// zeros, which its law does not read.
#[derive(Clone, Copy, Debug)]
pub struct BlockPointArguments<const S: usize, const M: usize, const J: usize, const G: usize> {
    pub x: SVector<f64, S>,
    pub u: SVector<f64, M>,
    pub jet: [[f64; J]; M],
    pub bounds: OutputBounds<[[f64; J]; M]>,
    pub gains: [f64; G],
    pub delta: [f64; M],
    pub actuator: [ActuatorParams; M],
}

impl<const S: usize, const M: usize, const J: usize, const G: usize>
    BlockPointArguments<S, M, J, G>
{
    /// The arguments at `point`, its lengths checked against S, M, J and G.
    pub fn new(point: &BlockPoint) -> Result<Self, PointError> {
        let length = |name, got, want| PointError::expect_length(name, got, want, S / M.max(1));
        length("x", point.x.len(), S)?;
        length("u", point.u.len(), M)?;
        length("yd", point.y_d.len(), M)?;
        for jet in &point.y_d {
            length("yd[j]", jet.len(), J)?;
        }
        length("k", point.k.len() * M, G)?;
        let each = |value: &PerChannel, j: usize| match value {
            PerChannel::Every(v) => *v,
            PerChannel::Each(values) => values.get(j).copied().unwrap_or(f64::NAN),
        };
        let jets = |rows: &[Vec<f64>]| -> [[f64; J]; M] {
            core::array::from_fn(|j| {
                core::array::from_fn(|k| rows.get(j).and_then(|r| r.get(k)).copied().unwrap_or(0.0))
            })
        };
        Ok(BlockPointArguments {
            x: SVector::from_column_slice(&point.x),
            u: SVector::from_column_slice(&point.u),
            jet: jets(&point.y_d),
            bounds: OutputBounds {
                lower: jets(&point.lower_jets()),
                upper: jets(&point.upper_jets()),
            },
            gains: core::array::from_fn(|i| each(&point.k[i / M], i % M)),
            delta: core::array::from_fn(|j| point.delta.as_ref().map_or(1.0, |d| each(d, j))),
            actuator: core::array::from_fn(|j| ActuatorParams {
                u_min: each(&point.u_min, j),
                u_max: each(&point.u_max, j),
                p1: each(&point.p1, j),
                p2: each(&point.p2, j),
            }),
        })
    }

    /// The law's inputs.
    pub fn inputs(&self) -> BlockInputs<'_, S, M, [[f64; J]; M], [f64; G]> {
        LawInputs {
            x: &self.x,
            u: &self.u,
            reference: &self.jet,
            gains: &self.gains,
            actuator: &self.actuator,
        }
    }

    /// The barrier law's own inputs.
    pub fn barrier(&self) -> BlockBarrier<'_, [[f64; J]; M], M> {
        backstep_runtime::BarrierInputs {
            bounds: &self.bounds,
            delta: self.delta,
        }
    }

    /// Each u_c from the command-only entry point of `plant`'s law `law`.
    pub fn command<P>(&self, plant: &P, law: LawKind) -> SVector<f64, M>
    where
        P: BlockConstrainedLaw<S, M, Jet = [[f64; J]; M], Gains = [f64; G]>,
    {
        match law {
            LawKind::Tracking => plant.tracking_command(self.inputs()),
            LawKind::Constrained => plant.constrained_command(self.inputs(), self.barrier()),
        }
    }
}
