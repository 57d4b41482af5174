//! Many points of a block law at once (several inputs, docs/mimo.md): the batch's rows as
//! [`crate::Batch`] holds them, with a row of m per input (u, each actuator constant,
//! delta) and of m jets per output (y_d, lo, hi), each point checked channel by channel by
//! the runtime's rules and every G_i regular, as [`crate::BlockPoint::check_domain`] checks.

use crate::batch::Batch;
use crate::block::{MIN_RECIPROCAL_CONDITION, reciprocal_condition};
use crate::dynamic::{Tapes, Workspace};
use crate::interp::PointError;
use backstep_runtime::{Actuator, ActuatorParams, ControlError, Interval, domain};

/// One point of a block batch: its rows.
pub(crate) struct BlockView<'a> {
    pub(crate) x: &'a [f64],
    u: &'a [f64],
    y_d: &'a [f64],
    lo: &'a [f64],
    hi: &'a [f64],
    k: &'a [f64],
    actuators: [&'a [f64]; 4],
    delta: &'a [f64],
}

impl Batch<'_> {
    /// Point `p`'s rows, for a block plant of `m` inputs and jets of `jet`.
    pub(crate) fn block_view(
        &self,
        p: usize,
        (m, jet, gains): (usize, usize, usize),
        states: usize,
        constrained: bool,
    ) -> BlockView<'_> {
        let bounds = if constrained { m * jet } else { 0 };
        BlockView {
            x: self.x.row(p, states),
            u: self.u.row(p, m),
            y_d: self.y_d.row(p, m * jet),
            lo: self.lo.row(p, bounds),
            hi: self.hi.row(p, bounds),
            k: self.k.row(p, gains),
            actuators: [self.p1, self.p2, self.u_min, self.u_max].map(|input| input.row(p, m)),
            delta: self.delta.row(p, if constrained { m } else { 0 }),
        }
    }
}

/// The checks of a block batch's inputs that every point shares, each taken once (`None`:
/// given per point, checked at each): the actuators, built from their constants, and the
/// gains.
#[derive(Default)]
pub(crate) struct BlockShared {
    actuators: Option<Result<Vec<Actuator>, ControlError>>,
    gains: Option<Result<(), ControlError>>,
}

impl Tapes {
    /// The shared checks of a block batch, on its first point's view.
    pub(crate) fn block_shared(
        &self,
        batch: &Batch<'_>,
        view: Option<&BlockView<'_>>,
    ) -> BlockShared {
        let Some(view) = view else {
            return BlockShared::default();
        };
        let constants = [&batch.p1, &batch.p2, &batch.u_min, &batch.u_max];
        BlockShared {
            actuators: constants
                .iter()
                .all(|c| c.shared)
                .then(|| self.block_actuators(view)),
            gains: batch.k.shared.then(|| domain::gains(view.k)),
        }
    }

    /// Each input's actuator, its constants checked by the runtime's model.
    fn block_actuators(&self, view: &BlockView<'_>) -> Result<Vec<Actuator>, ControlError> {
        (0..view.u.len())
            .map(|j| {
                let [p1, p2, u_min, u_max] = view.actuators.map(|row| row[j]);
                let params = ActuatorParams {
                    u_min,
                    u_max,
                    p1,
                    p2,
                };
                Actuator::new(params, self.gamma())
            })
            .collect()
    }

    /// A block point in the law's domain: a finite state, positive gains, each actuator's
    /// constants valid and its u strictly inside its bounds, finite jets, for the barrier
    /// law each bounded output's delta valid and its reference and output strictly inside
    /// its bounds, and every G_i (its entries `g`, level by level) regular.
    pub(crate) fn check_block_point(
        &self,
        view: &BlockView<'_>,
        g: &[f64],
        constrained: bool,
        shared: &BlockShared,
    ) -> Result<(), PointError> {
        let shape = self.shape();
        let (m, jet) = (shape.inputs(), shape.jet());
        let domain_error = PointError::Domain;
        domain::state(view.x).map_err(domain_error)?;
        let gains = shared.gains.unwrap_or_else(|| domain::gains(view.k));
        gains.map_err(domain_error)?;
        let own;
        let actuators = match &shared.actuators {
            Some(actuators) => actuators.as_ref().map_err(|e| domain_error(*e))?,
            None => {
                own = self.block_actuators(view).map_err(domain_error)?;
                &own
            }
        };
        for (actuator, &u) in actuators.iter().zip(view.u) {
            domain::input(actuator, u).map_err(domain_error)?;
        }
        let finite = |jets: &[f64]| match jets.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            Some((i, &value)) => Err(PointError::Domain(ControlError::NonFiniteReference {
                order: i % jet,
                t: 0.0,
                value,
            })),
            None => Ok(()),
        };
        finite(view.y_d)?;
        if constrained {
            for j in (0..m).filter(|&j| self.bounded_outputs()[j]) {
                let slot = j * jet..(j + 1) * jet;
                finite(&view.lo[slot.clone()])?;
                finite(&view.hi[slot.clone()])?;
                domain::delta(view.delta[j]).map_err(domain_error)?;
                let between = Interval {
                    lo: view.lo[slot.start],
                    hi: view.hi[slot.start],
                };
                domain::reference_inside(0.0, view.y_d[slot.start], between)
                    .and_then(|()| domain::output_inside(0.0, view.x[j], between))
                    .map_err(domain_error)?;
            }
        }
        for (level, entries) in g.chunks(m * m).enumerate() {
            let reciprocal = reciprocal_condition(m, entries);
            if reciprocal.is_nan() || reciprocal < MIN_RECIPROCAL_CONDITION {
                return Err(PointError::Singular {
                    matrix: format!("G_{}", level + 1),
                    at: format!("x = {:?}", view.x),
                    reciprocal_condition: reciprocal,
                    threshold: MIN_RECIPROCAL_CONDITION,
                });
            }
        }
        Ok(())
    }

    /// Every G_i's entries at x, from the input gain's tape.
    pub(crate) fn input_matrices<'w>(&self, work: &'w mut Workspace, x: &[f64]) -> &'w [f64] {
        work.set(0, x);
        self.input_gain.run(work);
        &work.outputs
    }
}
