//! A block plant (several inputs) and its laws evaluated through tapes: the runtime's
//! `BlockLoopPlant` and `BlockLoopLaw` for a block spec read at run time, with every G_i's
//! regularity checked where the law is evaluated.

use crate::block::{MIN_RECIPROCAL_CONDITION, reciprocal_condition};
use crate::dynamic::{Evaluator, Tapes, Workspace};
use backstep_design::internals::ActuatorConst;
use backstep_design::{LawKind, Signal};
use backstep_runtime::block::{BlockLoopLaw, BlockLoopPlant, BlockPoint, BlockSizes};
use backstep_runtime::{ActuatorParams, ControlError};
use std::cell::RefCell;
use std::sync::Arc;

/// Why a block plant on tapes cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BlockTapeError {
    #[error("the spec has {expected} parameters, but {given} values were given")]
    ParameterCount { expected: usize, given: usize },
    #[error("parameter `{name}` = {value} is not a finite number")]
    NonFiniteParameter { name: String, value: f64 },
    #[error("{what}: {given} values given, and the plant takes {expected}")]
    Length {
        what: &'static str,
        given: usize,
        expected: usize,
    },
}

/// The sizes of a block spec's tapes.
fn sizes(tapes: &Tapes) -> BlockSizes {
    let shape = tapes.shape();
    BlockSizes {
        levels: shape.order(),
        inputs: shape.inputs(),
    }
}

/// A block plant's vector field on its tape, with these parameter values.
#[derive(Debug)]
pub struct BlockTapePlant {
    tapes: Arc<Tapes>,
    parameters: Vec<f64>,
    field: RefCell<Workspace>,
}

impl BlockTapePlant {
    /// The plant with these parameter values, in the order of [`Tapes::parameter_names`].
    pub fn new(tapes: Arc<Tapes>, parameters: Vec<f64>) -> Result<BlockTapePlant, BlockTapeError> {
        let names = tapes.parameter_names();
        if parameters.len() != names.len() {
            return Err(BlockTapeError::ParameterCount {
                expected: names.len(),
                given: parameters.len(),
            });
        }
        if let Some((name, &value)) = names.iter().zip(&parameters).find(|(_, v)| !v.is_finite()) {
            return Err(BlockTapeError::NonFiniteParameter {
                name: name.clone(),
                value,
            });
        }
        Ok(BlockTapePlant {
            field: RefCell::new(tapes.vector_field.workspace(&parameters)),
            tapes,
            parameters,
        })
    }

    pub fn tapes(&self) -> &Arc<Tapes> {
        &self.tapes
    }
}

impl BlockLoopPlant for BlockTapePlant {
    fn sizes(&self) -> BlockSizes {
        sizes(&self.tapes)
    }

    fn vector_field(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let layout = self.tapes.vector_field.layout;
        let mut work = self.field.borrow_mut();
        work.set(0, x);
        work.set(layout.input(0), u);
        self.tapes.vector_field.run_into(&mut work, dx);
    }
}

/// A block law's fixed settings: the gains (level by level, each level's channels in
/// order, the actuators' last), an actuator per input, and a delta per output (the barrier
/// law's; ignored by the tracking law).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockLawSettings {
    pub gains: Vec<f64>,
    pub actuators: Vec<ActuatorParams>,
    pub delta: Vec<f64>,
}

/// A block law on its tape, its settings in place: the runtime's [`BlockLoopLaw`].
#[derive(Debug)]
pub struct BlockTapeLaw {
    plant: BlockTapePlant,
    law: LawKind,
    work: RefCell<Workspace>,
    gains: RefCell<Workspace>,
    /// The outputs of the law's tape that are each input's u_c, and V.
    commands: Vec<usize>,
    lyapunov: usize,
}

impl BlockTapeLaw {
    /// The law `law` of the plant with these parameters and settings, each of its length.
    pub fn new(
        tapes: Arc<Tapes>,
        parameters: Vec<f64>,
        law: LawKind,
        settings: &BlockLawSettings,
    ) -> Result<BlockTapeLaw, BlockTapeError> {
        let shape = tapes.shape();
        let m = shape.inputs();
        let length = |what, given, expected| match given == expected {
            true => Ok(()),
            false => Err(BlockTapeError::Length {
                what,
                given,
                expected,
            }),
        };
        length("gains", settings.gains.len(), shape.gains())?;
        length("actuators", settings.actuators.len(), m)?;
        length("delta", settings.delta.len(), m)?;
        let plant = BlockTapePlant::new(tapes, parameters)?;
        let tapes = &plant.tapes;
        let evaluator: &Evaluator = match law {
            LawKind::Tracking => &tapes.tracking,
            LawKind::Constrained => &tapes.constrained,
        };
        let layout = evaluator.layout;
        let mut work = evaluator.workspace(&plant.parameters);
        work.set(layout.gain(0), &settings.gains);
        for (j, a) in settings.actuators.iter().enumerate() {
            for (constant, value) in [
                (ActuatorConst::P1, a.p1),
                (ActuatorConst::P2, a.p2),
                (ActuatorConst::UMin, a.u_min),
                (ActuatorConst::UMax, a.u_max),
            ] {
                work.set(layout.actuator(constant, j), &[value]);
            }
        }
        work.set(layout.delta(0), &settings.delta);
        let signals = evaluator.tape.signals();
        let position = |signal| signals.iter().position(|&s| s == signal);
        let commands: Option<Vec<usize>> = (0..m).map(|j| position(Signal::Uc(j))).collect();
        let (Some(commands), Some(lyapunov)) = (commands, position(Signal::Lyapunov)) else {
            unreachable!("a law's tape has every u_c and V among its signals");
        };
        Ok(BlockTapeLaw {
            gains: RefCell::new(tapes.input_gain.workspace(&plant.parameters)),
            work: RefCell::new(work),
            plant,
            law,
            commands,
            lyapunov,
        })
    }

    fn evaluator(&self) -> &Evaluator {
        match self.law {
            LawKind::Tracking => &self.plant.tapes.tracking,
            LawKind::Constrained => &self.plant.tapes.constrained,
        }
    }

    /// Every level's G_i at x regular by [`MIN_RECIPROCAL_CONDITION`] (a mass-matrix
    /// level's G_i is M^-1, non-finite where M is singular).
    fn check_matrices(&self, x: &[f64]) -> Result<(), ControlError> {
        let tapes = &self.plant.tapes;
        let m = tapes.shape().inputs();
        let mut work = self.gains.borrow_mut();
        work.set(0, x);
        tapes.input_gain.run(&mut work);
        for (level, entries) in work.outputs.chunks(m * m).enumerate() {
            let reciprocal = reciprocal_condition(m, entries);
            if reciprocal.is_nan() || reciprocal < MIN_RECIPROCAL_CONDITION {
                return Err(ControlError::SingularInputMatrix {
                    level,
                    reciprocal_condition: reciprocal,
                });
            }
        }
        Ok(())
    }
}

impl BlockLoopPlant for BlockTapeLaw {
    fn sizes(&self) -> BlockSizes {
        self.plant.sizes()
    }

    fn vector_field(&self, x: &[f64], u: &[f64], dx: &mut [f64]) {
        self.plant.vector_field(x, u, dx);
    }
}

impl BlockLoopLaw for BlockTapeLaw {
    fn is_barrier(&self) -> bool {
        self.law == LawKind::Constrained
    }

    fn is_bounded(&self, j: usize) -> bool {
        self.plant.tapes.bounded_outputs()[j]
    }

    fn command(&self, point: &BlockPoint<'_>, u_c: &mut [f64]) -> Result<f64, ControlError> {
        self.check_matrices(point.x)?;
        Ok(self.command_unchecked(point, u_c))
    }
}

impl BlockTapeLaw {
    /// The law's u_c into `u_c` and V, without the check that every G_i is regular at the
    /// point (the loop's `command` checks first): the law's own cost, which `backstep
    /// stats` measures.
    pub fn command_unchecked(&self, point: &BlockPoint<'_>, u_c: &mut [f64]) -> f64 {
        let evaluator = self.evaluator();
        let layout = evaluator.layout;
        let mut work = self.work.borrow_mut();
        work.set(0, point.x);
        work.set(layout.input(0), point.u);
        work.set(layout.reference(0), point.y_d);
        if self.law == LawKind::Constrained {
            work.set(layout.lower(0), point.lower);
            work.set(layout.upper(0), point.upper);
        }
        evaluator.run(&mut work);
        for (slot, &output) in u_c.iter_mut().zip(&self.commands) {
            *slot = work.outputs[output];
        }
        work.outputs[self.lyapunov]
    }
}
