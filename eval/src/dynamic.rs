//! A plant and both its laws evaluated at run time through tapes: the runtime's `Plant`,
//! `TrackingLaw` and `ConstrainedLaw` for a spec read at run time, with no Rust build.
//!
//! The runtime's traits take the order as a const parameter, so a [`TapePlant`] is
//! instantiated at a fixed order like a generated plant, and a run-time order is dispatched
//! to it by [`with_order!`](crate::with_order). Everything downstream (the actuator, the
//! controllers, the sampled controller, the simulations) is the runtime's, unchanged: the
//! dynamic path differs from the compiled one only in how f, g and the law are evaluated.

#[cfg(feature = "jit")]
use crate::jit::{JitFunction, compile as compile_tape};
use crate::tape::{Registers, Tape};
use backstep_design::Design;
use backstep_design::internals::{ActuatorConst, Var};
use backstep_design::{LawKind, PlantFunction, Shape, Signal};
use backstep_runtime::nalgebra::SVector;
use backstep_runtime::{
    Backstepping, ConstrainedLaw, ConstrainedSignals, Estimation, Plant, SingleBarrier,
    SingleInputs, TrackingLaw, TrackingSignals,
};
use std::cell::{OnceCell, RefCell};
use std::sync::{Arc, OnceLock};

pub use backstep_design::limits::MAX_DYNAMIC_ORDER;

/// Why a [`TapePlant`] cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TapePlantError {
    #[error(
        "the spec has order {spec}, but the plant was instantiated for order {chosen} (jets of {jet}, {gains} gains)"
    )]
    Order {
        spec: usize,
        chosen: usize,
        jet: usize,
        gains: usize,
    },
    #[error("the spec has {expected} parameters, but {given} values were given")]
    ParameterCount { expected: usize, given: usize },
    #[error("parameter `{name}` = {value} is not a finite number")]
    NonFiniteParameter { name: String, value: f64 },
}

/// How a tape is evaluated: by native code compiled at run time, or by the interpreter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Evaluation {
    /// Native code from Cranelift (with the `jit` feature, on hosts it supports).
    Native,
    /// The interpreter, `Tape::run`.
    Interpreted,
}

/// Where each leaf sits in the flat input array an evaluation reads: the states, u, the
/// parameters, the jets of y_d, y_lo and y_hi, the gains, the actuator's constants and delta.
/// A plant fills its parameters once and the rest per evaluation, with plain copies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    /// The plant's sizes: its states, inputs, jets, gains and unknowns (an adaptive law's
    /// theta_hat and Gamma, after delta).
    shape: Shape,
    parameters: usize,
}

impl Layout {
    pub(crate) fn of(model: &backstep_design::Model) -> Layout {
        Layout {
            shape: model.shape(),
            parameters: model.params().len(),
        }
    }

    pub(crate) fn shape(&self) -> Shape {
        self.shape
    }

    pub(crate) fn unknowns(&self) -> usize {
        self.shape.unknowns()
    }

    pub(crate) fn jet(&self) -> usize {
        self.shape.jet()
    }

    /// Input u_{j+1}'s slot, after the states.
    pub(crate) fn input(&self, j: usize) -> usize {
        self.shape.states() + j
    }

    pub(crate) fn parameter(&self, i: usize) -> usize {
        self.input(self.shape.inputs()) + i
    }

    pub(crate) fn reference(&self, k: usize) -> usize {
        self.parameter(self.parameters) + k
    }

    /// Every output's jet, one after another: the references', then each bound's.
    fn jets(&self) -> usize {
        self.shape.inputs() * self.jet()
    }

    pub(crate) fn lower(&self, k: usize) -> usize {
        self.reference(self.jets()) + k
    }

    pub(crate) fn upper(&self, k: usize) -> usize {
        self.lower(self.jets()) + k
    }

    pub(crate) fn gain(&self, i: usize) -> usize {
        self.upper(self.jets()) + i
    }

    /// Input j's actuator constant: every input's four, input by input, in
    /// [`ActuatorConst::ALL`]'s order.
    pub(crate) fn actuator(&self, constant: ActuatorConst, j: usize) -> usize {
        self.gain(self.shape.gains()) + j * ActuatorConst::ALL.len() + constant.position()
    }

    /// Output j's delta: one per output (a single-input plant's one).
    pub(crate) fn delta(&self, j: usize) -> usize {
        self.actuator(ActuatorConst::P1, self.shape.inputs()) + j
    }

    pub(crate) fn estimate(&self, k: usize) -> usize {
        self.delta(self.shape.inputs()) + k
    }

    pub(crate) fn adaptation(&self, k: usize) -> usize {
        self.estimate(self.unknowns()) + k
    }

    /// The length of the array.
    fn len(&self) -> usize {
        self.adaptation(self.unknowns())
    }

    fn slot(&self, var: Var) -> usize {
        match var {
            Var::State(i) => i,
            Var::Input(j) => self.input(j),
            Var::Param(i) => self.parameter(i),
            Var::Ref(j, k) => self.reference(j * self.jet() + k),
            Var::Lower(j, k) => self.lower(j * self.jet() + k),
            Var::Upper(j, k) => self.upper(j * self.jet() + k),
            Var::Gain(i) => self.gain(i),
            Var::Actuator(constant, j) => self.actuator(constant, j),
            Var::Delta(j) => self.delta(j),
            Var::Estimate(k) => self.estimate(k),
            Var::Adaptation(k) => self.adaptation(k),
        }
    }
}

/// A tape with its native code, when it has some.
#[derive(Debug)]
pub(crate) struct Evaluator {
    pub(crate) tape: Tape,
    pub(crate) layout: Layout,
    #[cfg(feature = "jit")]
    native: Option<JitFunction>,
}

impl Evaluator {
    fn new(tape: Tape, layout: Layout, evaluation: Evaluation) -> Evaluator {
        #[cfg(feature = "jit")]
        let native = match evaluation {
            // A host Cranelift does not target falls back to the interpreter, which
            // computes the same floats.
            Evaluation::Native => compile_tape(&tape, &|var| layout.slot(var)).ok(),
            Evaluation::Interpreted => None,
        };
        #[cfg(not(feature = "jit"))]
        let _ = evaluation;
        Evaluator {
            tape,
            layout,
            #[cfg(feature = "jit")]
            native,
        }
    }

    fn evaluation(&self) -> Evaluation {
        #[cfg(feature = "jit")]
        if self.native.is_some() {
            return Evaluation::Native;
        }
        Evaluation::Interpreted
    }

    pub(crate) fn workspace(&self, parameters: &[f64]) -> Workspace {
        let mut inputs = vec![0.0; self.layout.len()];
        let first = self.layout.parameter(0);
        inputs[first..first + parameters.len()].copy_from_slice(parameters);
        Workspace {
            inputs,
            outputs: vec![0.0; self.tape.output_count()],
            registers: self.tape.registers(),
        }
    }

    /// Evaluates the tape on `work.inputs` with its outputs written into `outputs` (as
    /// many as the tape has) instead of `work.outputs`.
    pub(crate) fn run_into(&self, work: &mut Workspace, outputs: &mut [f64]) {
        #[cfg(feature = "jit")]
        if let Some(native) = &self.native {
            native.call(&work.inputs, outputs);
            return;
        }
        self.run(work);
        outputs.copy_from_slice(&work.outputs);
    }

    /// Evaluates the tape on `work.inputs`; its outputs are left in `work.outputs`.
    pub(crate) fn run(&self, work: &mut Workspace) {
        #[cfg(feature = "jit")]
        if let Some(native) = &self.native {
            native.call(&work.inputs, &mut work.outputs);
            return;
        }
        let inputs = &work.inputs;
        self.tape
            .run(&mut work.registers, |var| inputs[self.layout.slot(var)]);
        for (i, slot) in work.outputs.iter_mut().enumerate() {
            *slot = self.tape.output(&work.registers, i);
        }
    }
}

/// What one evaluation of a tape works in, reused from one evaluation to the next.
#[derive(Debug)]
pub(crate) struct Workspace {
    /// The flat inputs, in the evaluator's [`Layout`]; the parameters are filled once.
    pub(crate) inputs: Vec<f64>,
    pub(crate) outputs: Vec<f64>,
    /// The interpreter's registers.
    registers: Registers,
}

impl Workspace {
    #[inline]
    pub(crate) fn set(&mut self, start: usize, values: &[f64]) {
        self.inputs[start..start + values.len()].copy_from_slice(values);
    }
}

/// The compiled tapes of a design, shared by every plant made from it (a sweep makes many).
#[derive(Debug)]
pub struct Tapes {
    /// f, g and x' in one body (the drift, and what reads all three).
    pub(crate) plant: Evaluator,
    /// g alone: the domain checks' (the batches', the controllers').
    pub(crate) input_gain: Evaluator,
    /// x' alone: the simulations' (every step of every integrator).
    pub(crate) vector_field: Evaluator,
    pub(crate) tracking: Evaluator,
    pub(crate) constrained: Evaluator,
    /// Each law's command alone: what a sampled loop that records no trace evaluates.
    pub(crate) tracking_command: Evaluator,
    pub(crate) constrained_command: Evaluator,
    /// The adaptive laws, for a spec with unknowns, compiled when first evaluated: at order
    /// six they are 100 times the known laws' size, and most users of a design's tapes (the
    /// stats, the known-law batches) never run them.
    adaptive: OnceLock<AdaptiveTapes>,
    /// What the adaptive evaluators are made from, for a spec with unknowns: the tapes
    /// (cheap, made with the others) and how to evaluate them.
    adaptive_source: Option<(AdaptiveSource, Evaluation)>,
    /// Each unknown's index among the parameters.
    unknowns: Vec<usize>,
    state_names: Vec<String>,
    input_name: String,
    /// Every input's name (the one input's, for a single-input plant).
    input_names: Vec<String>,
    /// Whether the barrier law bounds each output (every one but the spec's `unbounded`).
    bounded_outputs: Vec<bool>,
    parameter_names: Vec<String>,
    parameter_defaults: Vec<Option<f64>>,
    gamma: f64,
    barrier_order: u32,
}

impl Tapes {
    /// Compiles the plant's functions and both laws of a design, to native code where the
    /// `jit` feature is on and the host is supported.
    pub fn compile(design: &Design) -> Tapes {
        Tapes::with_evaluation(design, Evaluation::Native)
    }

    /// Compiles the tapes for the interpreter, or to native code where it can.
    pub fn with_evaluation(design: &Design, evaluation: Evaluation) -> Tapes {
        let model = design.model();
        let layout = Layout::of(model);
        let evaluator = |tape| Evaluator::new(tape, layout, evaluation);
        Tapes {
            plant: evaluator(Tape::plant(design)),
            input_gain: evaluator(Tape::plant_function(design, PlantFunction::InputGain)),
            vector_field: evaluator(Tape::plant_function(design, PlantFunction::VectorField)),
            tracking: evaluator(Tape::compile(design, LawKind::Tracking)),
            constrained: evaluator(Tape::compile(design, LawKind::Constrained)),
            tracking_command: evaluator(Tape::command(design, LawKind::Tracking)),
            constrained_command: evaluator(Tape::command(design, LawKind::Constrained)),
            adaptive: OnceLock::new(),
            adaptive_source: (design.is_adaptive())
                .then(|| (AdaptiveSource::compile(design, layout), evaluation)),
            unknowns: model.unknown().to_vec(),
            state_names: model.states().iter().map(ToString::to_string).collect(),
            input_name: model.input().to_string(),
            input_names: model.inputs().iter().map(ToString::to_string).collect(),
            bounded_outputs: (0..model.shape().inputs())
                .map(|j| model.is_bounded(j))
                .collect(),
            parameter_names: model.params().iter().map(|p| p.name.to_string()).collect(),
            parameter_defaults: model.params().iter().map(|p| p.default).collect(),
            gamma: model.gamma(),
            barrier_order: model.barrier_order(),
        }
    }

    /// The order of the plant.
    pub fn order(&self) -> usize {
        self.state_names.len()
    }

    /// The plant's sizes: its levels, inputs and unknowns ([`Shape`]).
    pub fn shape(&self) -> Shape {
        self.plant.layout.shape()
    }

    /// The parameters' names, in the order [`TapePlant::new`] takes their values.
    pub fn parameter_names(&self) -> &[String] {
        &self.parameter_names
    }

    /// The values the spec file gives its parameters, in the same order (`None` for a
    /// parameter it leaves to the user).
    pub fn parameter_defaults(&self) -> &[Option<f64>] {
        &self.parameter_defaults
    }

    /// The unknowns of an adaptive spec, as indices into [`Tapes::parameter_names`], in the
    /// order of the spec's `unknown` (empty for a spec without).
    pub fn unknowns(&self) -> &[usize] {
        &self.unknowns
    }

    /// The unknowns' names, in the order of the spec's `unknown` (empty for a spec without).
    pub fn unknown_names(&self) -> Vec<String> {
        (self.unknowns.iter())
            .map(|&i| self.parameter_names[i].clone())
            .collect()
    }

    /// Compiles the adaptive laws' native code now rather than at their first evaluation
    /// (nothing to do for a spec without unknowns, whose laws compiled with the tapes): for a
    /// caller who would rather pay it up front, the Python package's `Design.compile()`. At
    /// order six it is about a second.
    pub fn compile_adaptive(&self) {
        let _ = self.adaptive();
    }

    /// The adaptive laws' tapes, compiled on first use; `None` for a spec without unknowns.
    pub(crate) fn adaptive(&self) -> Option<&AdaptiveTapes> {
        let (source, evaluation) = self.adaptive_source.as_ref()?;
        Some(self.adaptive.get_or_init(|| source.evaluators(*evaluation)))
    }

    /// An adaptive law's tape (the one its evaluators run), for a spec with unknowns: what
    /// the certifier encloses over a box of estimates. Compiles no native code.
    pub fn adaptive_law(&self, law: LawKind) -> Option<&Tape> {
        let (source, _) = self.adaptive_source.as_ref()?;
        Some(match law {
            LawKind::Tracking => &source.tapes[0],
            LawKind::Constrained => &source.tapes[1],
        })
    }

    /// The barrier exponent r of the spec.
    pub fn barrier_order(&self) -> u32 {
        self.barrier_order
    }

    /// The exponent gamma of the actuator's h(u).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The state names, output first (a block plant's level by level, its outputs first).
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// The inputs' names.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// Whether the barrier law bounds each output: `false` for the outputs a block spec
    /// lists as `unbounded`.
    pub fn bounded_outputs(&self) -> &[bool] {
        &self.bounded_outputs
    }

    /// The tape of the plant's f, g and vector field.
    pub fn plant(&self) -> &Tape {
        &self.plant.tape
    }

    /// The tape of a law.
    pub fn law(&self, law: LawKind) -> &Tape {
        match law {
            LawKind::Tracking => &self.tracking.tape,
            LawKind::Constrained => &self.constrained.tape,
        }
    }

    /// How the tapes are evaluated: natively only if every one compiled (the adaptive laws'
    /// once they are).
    pub fn evaluation(&self) -> Evaluation {
        let all = [
            &self.plant,
            &self.input_gain,
            &self.vector_field,
            &self.tracking,
            &self.constrained,
            &self.tracking_command,
            &self.constrained_command,
        ];
        // The adaptive tapes count once compiled (on their first evaluation), as asking
        // here would compile them.
        let adaptive = self
            .adaptive
            .get()
            .into_iter()
            .flat_map(AdaptiveTapes::evaluators);
        if all
            .into_iter()
            .chain(adaptive)
            .all(|e| e.evaluation() == Evaluation::Native)
        {
            Evaluation::Native
        } else {
            Evaluation::Interpreted
        }
    }
}

/// The tapes of an adaptive spec's laws: each law whole and its command (u_c and theta_hat').
#[derive(Debug)]
pub(crate) struct AdaptiveTapes {
    tracking: Evaluator,
    constrained: Evaluator,
    tracking_command: Evaluator,
    constrained_command: Evaluator,
}

/// The adaptive laws' tapes before their native code: what [`AdaptiveTapes`] are made of.
#[derive(Debug)]
struct AdaptiveSource {
    /// In the order of [`AdaptiveTapes::evaluators`].
    tapes: [Tape; 4],
    layout: Layout,
}

impl AdaptiveSource {
    fn compile(design: &Design, layout: Layout) -> AdaptiveSource {
        AdaptiveSource {
            tapes: [
                Tape::adaptive(design, LawKind::Tracking),
                Tape::adaptive(design, LawKind::Constrained),
                Tape::adaptive_command(design, LawKind::Tracking),
                Tape::adaptive_command(design, LawKind::Constrained),
            ],
            layout,
        }
    }

    /// The evaluators, with native code where `evaluation` asks for it.
    fn evaluators(&self, evaluation: Evaluation) -> AdaptiveTapes {
        let [tracking, constrained, tracking_command, constrained_command] = self
            .tapes
            .clone()
            .map(|tape| Evaluator::new(tape, self.layout, evaluation));
        AdaptiveTapes {
            tracking,
            constrained,
            tracking_command,
            constrained_command,
        }
    }
}

impl AdaptiveTapes {
    /// A law's tape, whole.
    pub(crate) fn law(&self, law: LawKind) -> &Evaluator {
        match law {
            LawKind::Tracking => &self.tracking,
            LawKind::Constrained => &self.constrained,
        }
    }

    fn evaluators(&self) -> [&Evaluator; 4] {
        [
            &self.tracking,
            &self.constrained,
            &self.tracking_command,
            &self.constrained_command,
        ]
    }

    /// One workspace per tape, in the order of [`AdaptiveTapes::evaluators`].
    fn workspaces(&self, parameters: &[f64]) -> [RefCell<Workspace>; 4] {
        self.evaluators()
            .map(|evaluator| RefCell::new(evaluator.workspace(parameters)))
    }
}

/// A plant of order `N` whose f, g and laws run on tapes. `J` = N + 2 and `G` = N + 1 are the
/// lengths of the jets and of the gains, spelled out because stable Rust cannot compute them
/// from `N`; [`TapePlant::new`] checks all three against the spec.
#[derive(Debug)]
pub struct TapePlant<const N: usize, const J: usize, const G: usize> {
    tapes: Arc<Tapes>,
    parameters: Vec<f64>,
    /// One workspace per tape, reused by every evaluation: the laws take `&self`.
    plant_work: RefCell<Workspace>,
    gain_work: RefCell<Workspace>,
    field_work: RefCell<Workspace>,
    tracking_work: RefCell<Workspace>,
    constrained_work: RefCell<Workspace>,
    tracking_command_work: RefCell<Workspace>,
    constrained_command_work: RefCell<Workspace>,
    /// The adaptive tapes' workspaces, in the order of `AdaptiveTapes::evaluators`, made
    /// with the tapes on first use.
    adaptive_work: OnceCell<[RefCell<Workspace>; 4]>,
}

impl<const N: usize, const J: usize, const G: usize> Clone for TapePlant<N, J, G> {
    fn clone(&self) -> Self {
        TapePlant {
            tapes: Arc::clone(&self.tapes),
            parameters: self.parameters.clone(),
            plant_work: RefCell::new(self.tapes.plant.workspace(&self.parameters)),
            gain_work: RefCell::new(self.tapes.input_gain.workspace(&self.parameters)),
            field_work: RefCell::new(self.tapes.vector_field.workspace(&self.parameters)),
            tracking_work: RefCell::new(self.tapes.tracking.workspace(&self.parameters)),
            constrained_work: RefCell::new(self.tapes.constrained.workspace(&self.parameters)),
            tracking_command_work: RefCell::new(
                self.tapes.tracking_command.workspace(&self.parameters),
            ),
            constrained_command_work: RefCell::new(
                self.tapes.constrained_command.workspace(&self.parameters),
            ),
            adaptive_work: OnceCell::new(),
        }
    }
}

impl<const N: usize, const J: usize, const G: usize> TapePlant<N, J, G> {
    /// A plant with these parameter values, in the order of [`Tapes::parameter_names`].
    pub fn new(tapes: Arc<Tapes>, parameters: Vec<f64>) -> Result<Self, TapePlantError> {
        if tapes.order() != N || J != N + 2 || G != N + 1 {
            return Err(TapePlantError::Order {
                spec: tapes.order(),
                chosen: N,
                jet: J,
                gains: G,
            });
        }
        if parameters.len() != tapes.parameter_names.len() {
            return Err(TapePlantError::ParameterCount {
                expected: tapes.parameter_names.len(),
                given: parameters.len(),
            });
        }
        if let Some((name, &value)) = tapes
            .parameter_names
            .iter()
            .zip(&parameters)
            .find(|(_, v)| !v.is_finite())
        {
            return Err(TapePlantError::NonFiniteParameter {
                name: name.clone(),
                value,
            });
        }
        Ok(TapePlant {
            plant_work: RefCell::new(tapes.plant.workspace(&parameters)),
            gain_work: RefCell::new(tapes.input_gain.workspace(&parameters)),
            field_work: RefCell::new(tapes.vector_field.workspace(&parameters)),
            tracking_work: RefCell::new(tapes.tracking.workspace(&parameters)),
            constrained_work: RefCell::new(tapes.constrained.workspace(&parameters)),
            tracking_command_work: RefCell::new(tapes.tracking_command.workspace(&parameters)),
            constrained_command_work: RefCell::new(
                tapes.constrained_command.workspace(&parameters),
            ),
            adaptive_work: OnceCell::new(),
            tapes,
            parameters,
        })
    }

    /// The parameter values.
    pub fn parameters(&self) -> &[f64] {
        &self.parameters
    }

    /// Output `block` of n outputs (of `evaluator`, in `work`) at x with input u, as a
    /// vector: f, g or x' (block 0 of its own tape, or of the whole plant's 0 f, 1 g, 2 x').
    fn plant_output(
        evaluator: &Evaluator,
        work: &RefCell<Workspace>,
        x: &SVector<f64, N>,
        u: f64,
        block: usize,
    ) -> SVector<f64, N> {
        let mut work = work.borrow_mut();
        // Element by element, N known: a few moves, where a slice copy of a length known only
        // at run time is a call of memmove (measured: a tenth of a sweep's sample).
        for i in 0..N {
            work.inputs[i] = x[i];
        }
        work.inputs[evaluator.layout.input(0)] = u;
        evaluator.run(&mut work);
        SVector::from_fn(|i, _| work.outputs[block * N + i])
    }
}

/// Copies one law evaluation's arguments into a workspace's inputs.
fn set_law_inputs<const N: usize, const J: usize, const G: usize>(
    evaluator: &Evaluator,
    work: &mut Workspace,
    inputs: SingleInputs<'_, N, [f64; J], [f64; G]>,
) {
    let layout = evaluator.layout;
    let actuator = inputs.actuator;
    work.set(0, inputs.x.as_slice());
    work.set(layout.input(0), &[inputs.u]);
    work.set(layout.reference(0), inputs.reference);
    work.set(layout.gain(0), inputs.gains);
    work.set(
        layout.actuator(ActuatorConst::P1, 0),
        &[actuator.p1, actuator.p2, actuator.u_min, actuator.u_max],
    );
}

/// An adaptive law's own inputs: theta_hat and Gamma's diagonal.
fn set_estimation_inputs(evaluator: &Evaluator, work: &mut Workspace, estimation: &Estimation<'_>) {
    let layout = evaluator.layout;
    work.set(layout.estimate(0), estimation.theta_hat);
    work.set(layout.adaptation(0), estimation.adaptation);
}

/// theta_hat' from an adaptive tape's outputs, each stored by the signal the tape says it is.
fn read_rates(signals: &[Signal], outputs: &[f64], theta_hat_dot: &mut [f64]) {
    for (&signal, &value) in signals.iter().zip(outputs) {
        if let Signal::ThetaHatDot(k) = signal
            && let Some(slot) = theta_hat_dot.get_mut(k)
        {
            *slot = value;
        }
    }
}

/// Which of an adaptive spec's tapes an evaluation runs.
#[derive(Clone, Copy)]
enum AdaptiveTape {
    Tracking = 0,
    Constrained = 1,
    TrackingCommand = 2,
    ConstrainedCommand = 3,
}

/// The barrier law's own inputs: the bounds' jets and delta.
fn set_barrier_inputs<const J: usize>(
    evaluator: &Evaluator,
    work: &mut Workspace,
    barrier: SingleBarrier<'_, [f64; J]>,
) {
    let layout = evaluator.layout;
    work.set(layout.lower(0), &barrier.bounds.lower);
    work.set(layout.upper(0), &barrier.bounds.upper);
    work.set(layout.delta(0), &[barrier.delta]);
}

/// The signals every law has, from a law tape's outputs in [`Signal::of`] order.
/// A law tape's outputs as the runtime's signals, each stored by the signal the tape's
/// table ([`Signal::of`]) says it is, so no reader counts offsets. A tracking tape leaves
/// the barrier's own signals NaN; the tracking law reads none of them.
fn read_signals<const N: usize>(signals: &[Signal], outputs: &[f64]) -> ConstrainedSignals<N> {
    let unset = SVector::repeat(f64::NAN);
    let mut s = ConstrainedSignals {
        backstepping: Backstepping {
            phi: unset,
            eta: unset,
            eta_dot: unset,
            rho: f64::NAN,
            h: f64::NAN,
            u_c: f64::NAN,
        },
        w: f64::NAN,
        w_dot: f64::NAN,
        zeta: f64::NAN,
        alpha: f64::NAN,
        beta: f64::NAN,
        kbar: f64::NAN,
        margin_upper: f64::NAN,
        margin_lower: f64::NAN,
    };
    debug_assert_eq!(signals.len(), outputs.len(), "one output per signal");
    for (&signal, &value) in signals.iter().zip(outputs) {
        let b = &mut s.backstepping;
        let slot = match signal {
            Signal::Phi(i) => &mut b.phi[i],
            Signal::Eta(i) => &mut b.eta[i],
            Signal::EtaDot(i) => &mut b.eta_dot[i],
            Signal::Rho(0) => &mut b.rho,
            Signal::H(0) => &mut b.h,
            Signal::Uc(0) => &mut b.u_c,
            Signal::Lyapunov => &mut s.w,
            Signal::LyapunovRate => &mut s.w_dot,
            Signal::Zeta => &mut s.zeta,
            Signal::Alpha => &mut s.alpha,
            Signal::Beta => &mut s.beta,
            Signal::Kbar => &mut s.kbar,
            Signal::MarginUpper => &mut s.margin_upper,
            Signal::MarginLower => &mut s.margin_lower,
            // The runtime's laws know their plant; an update law is no signal of theirs. Its
            // signal structs hold one input's signals, and a single-input tape has no other.
            Signal::ThetaHatDot(_) | Signal::Rho(_) | Signal::H(_) | Signal::Uc(_) => continue,
        };
        *slot = value;
    }
    s
}

impl<const N: usize, const J: usize, const G: usize> TapePlant<N, J, G> {
    /// An adaptive tape with its workspace, for a spec with unknowns.
    fn adaptive_tape(&self, which: AdaptiveTape) -> Option<(&Evaluator, &RefCell<Workspace>)> {
        let tapes = self.tapes.adaptive()?;
        let work = (self.adaptive_work).get_or_init(|| tapes.workspaces(&self.parameters));
        let index = which as usize;
        Some((tapes.evaluators()[index], &work[index]))
    }

    /// Runs an adaptive tape on a law's inputs and the estimation's, with theta_hat'
    /// written; `None` for a spec without unknowns.
    fn run_adaptive<R>(
        &self,
        which: AdaptiveTape,
        set: impl FnOnce(&Evaluator, &mut Workspace),
        estimation: Estimation<'_>,
        read: impl FnOnce(&Evaluator, &Workspace) -> R,
    ) -> Option<R> {
        let (evaluator, work) = self.adaptive_tape(which)?;
        let mut work = work.borrow_mut();
        set(evaluator, &mut work);
        set_estimation_inputs(evaluator, &mut work, &estimation);
        evaluator.run(&mut work);
        read_rates(
            evaluator.tape.signals(),
            &work.outputs,
            estimation.theta_hat_dot,
        );
        Some(read(evaluator, &work))
    }
}

impl<const N: usize, const J: usize, const G: usize> Plant<N> for TapePlant<N, J, G> {
    fn state_names(&self) -> [&str; N] {
        std::array::from_fn(|i| self.tapes.state_names[i].as_str())
    }

    fn input_name(&self) -> &str {
        &self.tapes.input_name
    }

    fn gamma(&self) -> f64 {
        self.tapes.gamma
    }

    fn barrier_order(&self) -> u32 {
        self.tapes.barrier_order
    }

    fn drift(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        Self::plant_output(&self.tapes.plant, &self.plant_work, x, 0.0, 0)
    }

    fn input_gain(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        Self::plant_output(&self.tapes.input_gain, &self.gain_work, x, 0.0, 0)
    }

    fn vector_field(&self, x: &SVector<f64, N>, u: f64) -> SVector<f64, N> {
        Self::plant_output(&self.tapes.vector_field, &self.field_work, x, u, 0)
    }

    fn vector_field_into(&self, z: &[f64], u: f64, dz: &mut [f64]) {
        let evaluator = &self.tapes.vector_field;
        let mut work = self.field_work.borrow_mut();
        // N is a constant here: no call to copy a few floats.
        work.inputs[..N].copy_from_slice(&z[..N]);
        work.inputs[evaluator.layout.input(0)] = u;
        evaluator.run_into(&mut work, &mut dz[..N]);
    }
}

/// A law's inputs at this plant's sizes.
type Inputs<'a, const N: usize, const J: usize, const G: usize> =
    SingleInputs<'a, N, [f64; J], [f64; G]>;

impl<const N: usize, const J: usize, const G: usize> TrackingLaw<N> for TapePlant<N, J, G> {
    type Jet = [f64; J];
    type Gains = [f64; G];

    fn tracking(&self, inputs: Inputs<'_, N, J, G>) -> TrackingSignals<N> {
        let evaluator = &self.tapes.tracking;
        let mut work = self.tracking_work.borrow_mut();
        set_law_inputs(evaluator, &mut work, inputs);
        evaluator.run(&mut work);
        tracking_signals(evaluator, &work)
    }

    fn tracking_command(&self, inputs: Inputs<'_, N, J, G>) -> f64 {
        let evaluator = &self.tapes.tracking_command;
        let mut work = self.tracking_command_work.borrow_mut();
        set_law_inputs(evaluator, &mut work, inputs);
        evaluator.run(&mut work);
        work.outputs[0]
    }

    fn estimate_count(&self) -> usize {
        self.tapes.unknowns().len()
    }

    fn estimate_name(&self, k: usize) -> &str {
        (self.tapes.unknowns().get(k)).map_or("", |&i| &self.tapes.parameter_names[i])
    }

    fn estimated_tracking(
        &self,
        inputs: Inputs<'_, N, J, G>,
        estimation: Estimation<'_>,
    ) -> TrackingSignals<N> {
        let set = |e: &Evaluator, work: &mut Workspace| set_law_inputs(e, work, inputs);
        let tape = AdaptiveTape::Tracking;
        // A spec without unknowns has no adaptive tape: its law is the known one.
        self.run_adaptive(tape, set, estimation, tracking_signals)
            .unwrap_or_else(|| self.tracking(inputs))
    }

    fn estimated_tracking_command(
        &self,
        inputs: Inputs<'_, N, J, G>,
        estimation: Estimation<'_>,
    ) -> f64 {
        let set = |e: &Evaluator, work: &mut Workspace| set_law_inputs(e, work, inputs);
        let tape = AdaptiveTape::TrackingCommand;
        self.run_adaptive(tape, set, estimation, read_command)
            .unwrap_or_else(|| self.tracking_command(inputs))
    }
}

/// The tracking law's signals from a tracking tape's outputs.
fn tracking_signals<const N: usize>(evaluator: &Evaluator, work: &Workspace) -> TrackingSignals<N> {
    let s = read_signals(evaluator.tape.signals(), &work.outputs);
    TrackingSignals {
        backstepping: s.backstepping,
        v: s.w,
        v_dot: s.w_dot,
    }
}

/// The barrier law's signals from a barrier tape's outputs.
fn constrained_signals<const N: usize>(
    evaluator: &Evaluator,
    work: &Workspace,
) -> ConstrainedSignals<N> {
    read_signals(evaluator.tape.signals(), &work.outputs)
}

/// u_c from an adaptive command tape's outputs.
fn read_command(evaluator: &Evaluator, work: &Workspace) -> f64 {
    let signals = evaluator.tape.signals();
    let index = signals.iter().position(|&s| s == Signal::Uc(0));
    index.map_or(f64::NAN, |i| work.outputs[i])
}

impl<const N: usize, const J: usize, const G: usize> ConstrainedLaw<N> for TapePlant<N, J, G> {
    fn constrained(
        &self,
        inputs: Inputs<'_, N, J, G>,
        barrier: SingleBarrier<'_, [f64; J]>,
    ) -> ConstrainedSignals<N> {
        let evaluator = &self.tapes.constrained;
        let mut work = self.constrained_work.borrow_mut();
        set_law_inputs(evaluator, &mut work, inputs);
        set_barrier_inputs(evaluator, &mut work, barrier);
        evaluator.run(&mut work);
        constrained_signals(evaluator, &work)
    }

    fn constrained_command(
        &self,
        inputs: Inputs<'_, N, J, G>,
        barrier: SingleBarrier<'_, [f64; J]>,
    ) -> f64 {
        let evaluator = &self.tapes.constrained_command;
        let mut work = self.constrained_command_work.borrow_mut();
        set_law_inputs(evaluator, &mut work, inputs);
        set_barrier_inputs(evaluator, &mut work, barrier);
        evaluator.run(&mut work);
        work.outputs[0]
    }

    fn estimated_constrained(
        &self,
        inputs: Inputs<'_, N, J, G>,
        barrier: SingleBarrier<'_, [f64; J]>,
        estimation: Estimation<'_>,
    ) -> ConstrainedSignals<N> {
        let set = |e: &Evaluator, work: &mut Workspace| {
            set_law_inputs(e, work, inputs);
            set_barrier_inputs(e, work, barrier);
        };
        let tape = AdaptiveTape::Constrained;
        self.run_adaptive(tape, set, estimation, constrained_signals)
            .unwrap_or_else(|| self.constrained(inputs, barrier))
    }

    fn estimated_constrained_command(
        &self,
        inputs: Inputs<'_, N, J, G>,
        barrier: SingleBarrier<'_, [f64; J]>,
        estimation: Estimation<'_>,
    ) -> f64 {
        let set = |e: &Evaluator, work: &mut Workspace| {
            set_law_inputs(e, work, inputs);
            set_barrier_inputs(e, work, barrier);
        };
        let tape = AdaptiveTape::ConstrainedCommand;
        self.run_adaptive(tape, set, estimation, read_command)
            .unwrap_or_else(|| self.constrained_command(inputs, barrier))
    }
}

/// Runs `$body` with `N`, `J` and `G` bound to a run-time order `$order` as consts (J = N + 2,
/// G = N + 1), for orders 1 to [`MAX_DYNAMIC_ORDER`]; evaluates `$otherwise` for any other.
///
/// ```
/// use backstep_eval::with_order;
/// let order = 3; // a run-time value, the order of a spec read at run time
/// let sizes = with_order!(order, |N, J, G| Some((N, J, G)), None);
/// assert_eq!(sizes, Some((3, 5, 4)));
/// assert_eq!(with_order!(40, |N, J, G| Some((N, J, G)), None), None);
/// ```
#[macro_export]
macro_rules! with_order {
    ($order:expr, |$n:ident, $j:ident, $g:ident| $body:expr, $otherwise:expr) => {
        $crate::with_order!(@arms $order, $n, $j, $g, $body, $otherwise;
            1 3 2, 2 4 3, 3 5 4, 4 6 5, 5 7 6, 6 8 7, 7 9 8, 8 10 9, 9 11 10, 10 12 11,
            11 13 12, 12 14 13, 13 15 14, 14 16 15, 15 17 16, 16 18 17)
    };
    (@arms $order:expr, $n:ident, $j:ident, $g:ident, $body:expr, $otherwise:expr;
        $($nv:literal $jv:literal $gv:literal),*) => {
        match $order {
            $($nv => {
                const $n: usize = $nv;
                const $j: usize = $jv;
                const $g: usize = $gv;
                $body
            })*
            _ => $otherwise,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `compile_adaptive` builds the adaptive laws, which are otherwise left for their first
    /// evaluation; a known plant has none to build.
    #[test]
    fn compile_adaptive_builds_the_adaptive_laws_that_wait_for_their_first_use() {
        let read = |stem: &str| {
            let path = format!("{}/../specs/{stem}.toml", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).expect("a shipped spec");
            Tapes::compile(&backstep_design::design_from_toml(&text, &path).expect("designs"))
        };
        let adaptive = read("paper_adaptive");
        assert!(
            adaptive.adaptive.get().is_none(),
            "not built with the design"
        );
        adaptive.compile_adaptive();
        assert!(
            adaptive.adaptive.get().is_some(),
            "built by compile_adaptive"
        );
        let known = read("paper");
        known.compile_adaptive();
        assert!(known.adaptive.get().is_none() && known.adaptive_source.is_none());
    }

    /// The fields of the design's signal table, a vector's entries once, in order.
    fn table_fields(law: LawKind, n: usize) -> Vec<&'static str> {
        let mut fields: Vec<&'static str> = Signal::of(law, n)
            .into_iter()
            .map(|s| s.field(law))
            .collect();
        fields.dedup();
        fields
    }

    /// The runtime's named lists, which its signal checks read, are the design's table:
    /// every signal of both laws, by the same names, in the same order.
    #[test]
    fn the_runtimes_signal_lists_are_the_designs_table() {
        let s: ConstrainedSignals<3> = read_signals(&[], &[]);
        let tracking = TrackingSignals {
            backstepping: s.backstepping,
            v: 0.0,
            v_dot: 0.0,
        };
        let names = |named: Vec<(&'static str, &[f64])>| -> Vec<&'static str> {
            named.into_iter().map(|(name, _)| name).collect()
        };
        assert_eq!(
            names(tracking.named().collect()),
            table_fields(LawKind::Tracking, 3)
        );
        assert_eq!(
            names(s.named().collect()),
            table_fields(LawKind::Constrained, 3)
        );
        // And a vector signal's slice holds its n entries.
        assert!(s.named().all(|(name, values)| {
            values.len()
                == if ["phi", "eta", "eta_dot"].contains(&name) {
                    3
                } else {
                    1
                }
        }));
    }
}
