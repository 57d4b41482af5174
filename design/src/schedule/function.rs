//! The functions a design is printed as, each a schedule with its parameters' names: the
//! plant's f, g and vector field, each law whole, and each law's command alone.

use super::{LeafLocals, Namer, Schedule, Source, build_body};
use crate::dag::{ActuatorConst, Graph, Id, Var};
use crate::design::Design;
use crate::signal::{LawKind, Signal};
use std::collections::BTreeMap;

/// One of the plant's functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantFunction {
    /// f_i(x), outputs `f_1..f_n`.
    Drift,
    /// g_i(x), outputs `g_1..g_n`.
    InputGain,
    /// x' = f(x) + g(x) x_{i+1}, outputs `dx_1..dx_n`.
    VectorField,
    /// All three in one body (the run-time tape's): `f_*`, then `g_*`, then `dx_*`.
    All,
}

/// A function a design is printed as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    Plant(PlantFunction),
    /// A law, every signal of the signal table an output.
    Law(LawKind),
    /// A law's command-only entry point: `u_c` and only what it needs.
    Command(LawKind),
    /// An adaptive law (tuning functions), every signal of the adaptive table an output.
    AdaptiveLaw(LawKind),
    /// An adaptive law's command-only entry point: `u_c` and the update law
    /// `theta_hat_dot_*`.
    AdaptiveCommand(LawKind),
}

/// The names a function's parameters get: fresh, so that none is a state's, a parameter's
/// or the input's name, and none shadows a local. Every backend may name its parameters so.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parameters {
    /// The state vector x.
    pub state: String,
    /// The input vector, for a block plant (several inputs, docs/mimo.md), whose inputs are
    /// loaded from it (`input[j]`) as its jets, bounds and actuators are per channel
    /// (`yd[j][k]`, `actuator[j].p1`); `None` for a single-input plant, whose input is a
    /// parameter of its own.
    pub input: Option<String>,
    /// The reference's jet y_d, y_d', …, y_d^(n+1) (the laws).
    pub jet: Option<String>,
    /// The gains k_1..k_{n+1} (the laws).
    pub gains: Option<String>,
    /// The actuator's constants (the laws).
    pub actuator: Option<String>,
    /// The output bounds' jets (the barrier law).
    pub bounds: Option<String>,
    /// delta (the barrier law).
    pub delta: Option<String>,
    /// theta_hat, the estimates (the adaptive laws).
    pub estimate: Option<String>,
    /// Gamma's diagonal, the adaptation gains (the adaptive laws).
    pub adaptation: Option<String>,
}

/// A parameter of a law's functions. [`LawParameter::of`] is their one order, which every
/// backend's signatures and calls follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LawParameter {
    /// x.
    State,
    /// u.
    Input,
    /// y_d's jet.
    Jet,
    /// The output bounds' jets (the barrier law).
    Bounds,
    /// k_1 .. k_{n+1}.
    Gains,
    /// delta (the barrier law).
    Delta,
    /// The plant's parameters: `&self` in Rust, `params` in C.
    PlantParameters,
    /// The actuator's constants.
    Actuator,
    /// theta_hat (the adaptive laws).
    Estimate,
    /// Gamma's diagonal (the adaptive laws).
    Adaptation,
}

impl LawParameter {
    /// A law's parameters, in order.
    pub fn of(law: LawKind) -> &'static [LawParameter] {
        use LawParameter::*;
        match law {
            LawKind::Tracking => &[State, Input, Jet, Gains, PlantParameters, Actuator],
            LawKind::Constrained => &[
                State,
                Input,
                Jet,
                Bounds,
                Gains,
                Delta,
                PlantParameters,
                Actuator,
            ],
        }
    }

    /// An adaptive law's parameters, in order: the law's, theta_hat after u (it is the
    /// controller's state, as u is) and Gamma after the gains.
    pub fn of_adaptive(law: LawKind) -> &'static [LawParameter] {
        use LawParameter::*;
        match law {
            LawKind::Tracking => &[
                State,
                Input,
                Estimate,
                Jet,
                Gains,
                Adaptation,
                PlantParameters,
                Actuator,
            ],
            LawKind::Constrained => &[
                State,
                Input,
                Estimate,
                Jet,
                Bounds,
                Gains,
                Adaptation,
                Delta,
                PlantParameters,
                Actuator,
            ],
        }
    }

    /// The parameters of a law, adaptive or not.
    pub fn of_law(law: LawKind, adaptive: bool) -> &'static [LawParameter] {
        if adaptive {
            LawParameter::of_adaptive(law)
        } else {
            LawParameter::of(law)
        }
    }

    /// Whether a leaf is read from this parameter.
    pub fn reads(self, var: Var) -> bool {
        matches!(
            (self, var),
            (LawParameter::State, Var::State(_))
                | (LawParameter::Input, Var::Input(_))
                | (LawParameter::Jet, Var::Ref(..))
                | (LawParameter::Bounds, Var::Lower(..) | Var::Upper(..))
                | (LawParameter::Gains, Var::Gain(_))
                | (LawParameter::Delta, Var::Delta(_))
                | (LawParameter::PlantParameters, Var::Param(_))
                | (LawParameter::Actuator, Var::Actuator(..))
                | (LawParameter::Estimate, Var::Estimate(_))
                | (LawParameter::Adaptation, Var::Adaptation(_))
        )
    }
}

/// A function's schedule, with the names of its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct FunctionBody {
    pub parameters: Parameters,
    pub body: Schedule,
}

impl Function {
    /// Law `law`'s function: its command-only entry point, or the whole law.
    pub fn of_law(law: LawKind, command: bool) -> Function {
        if command {
            Function::Command(law)
        } else {
            Function::Law(law)
        }
    }

    /// The function's outputs, named as the generated functions name them.
    fn outputs(self, design: &Design) -> Vec<(String, Id)> {
        let model = design.model();
        match self {
            Function::Plant(PlantFunction::Drift) => indexed("f", &model.f),
            Function::Plant(PlantFunction::InputGain) => indexed("g", &model.g),
            Function::Plant(PlantFunction::VectorField) => indexed("dx", &model.rhs),
            Function::Plant(PlantFunction::All) => {
                let mut outputs = indexed("f", &model.f);
                outputs.extend(indexed("g", &model.g));
                outputs.extend(indexed("dx", &model.rhs));
                outputs
            }
            Function::Law(law) => law_outputs(design, law),
            Function::Command(law) => {
                let inputs = design.shape().inputs();
                design
                    .signals(law)
                    .into_iter()
                    .filter(|(signal, _)| matches!(signal, Signal::Uc(_)))
                    .map(|(signal, id)| (signal.local_in(law, inputs), id))
                    .collect()
            }
            Function::AdaptiveLaw(law) => adaptive_outputs(design, law),
            Function::AdaptiveCommand(law) => design
                .adaptive_signals(law)
                .into_iter()
                .filter(|(signal, _)| matches!(signal, Signal::Uc(_) | Signal::ThetaHatDot(_)))
                .map(|(signal, id)| (signal.local(law), id))
                .collect(),
        }
    }

    /// Whether the function is an adaptive law's.
    pub fn is_adaptive(self) -> bool {
        matches!(
            self,
            Function::AdaptiveLaw(_) | Function::AdaptiveCommand(_)
        )
    }

    /// The law the function computes (a part of), if it is a law's.
    pub fn law(self) -> Option<LawKind> {
        match self {
            Function::Plant(_) => None,
            Function::Law(law)
            | Function::Command(law)
            | Function::AdaptiveLaw(law)
            | Function::AdaptiveCommand(law) => Some(law),
        }
    }

    /// Schedules the function's body, its locals and parameters named in one scope.
    pub fn schedule(self, design: &Design) -> FunctionBody {
        self.prepare(design).run(&design.model().graph)
    }

    /// What scheduling the function needs of the design: its scope and its outputs, plain
    /// data that another thread can schedule from with the graph alone.
    pub fn prepare(self, design: &Design) -> ScheduleJob {
        let mut scope = Scope::new(design);
        let mut parameters = match self.law() {
            None => scope.plant_parameters(),
            Some(LawKind::Tracking) => scope.law_parameters(design),
            Some(LawKind::Constrained) => scope.constrained_parameters(design),
        };
        if self.is_adaptive() {
            parameters = scope.adaptive_parameters(design, parameters);
        }
        ScheduleJob {
            parameters,
            outputs: self.outputs(design),
            scope,
        }
    }
}

/// A function ready to schedule ([`Function::prepare`]): it holds no token or span, so it
/// is `Send`, and the graph it reads is `Sync`, which lets the backends schedule a design's
/// functions on several threads.
pub struct ScheduleJob {
    parameters: Parameters,
    outputs: Vec<(String, Id)>,
    scope: Scope,
}

impl ScheduleJob {
    /// The function's body over the design's graph.
    pub fn run(self, graph: &Graph) -> FunctionBody {
        let ScheduleJob {
            parameters,
            outputs,
            mut scope,
        } = self;
        let body = build_body(graph, &scope.leaves, &mut scope.namer, &outputs);
        FunctionBody { parameters, body }
    }
}

/// The names of a signal vector's entries: `phi_1`, `phi_2`, …
fn indexed(prefix: &str, ids: &[Id]) -> Vec<(String, Id)> {
    ids.iter()
        .enumerate()
        .map(|(i, id)| (format!("{prefix}_{}", i + 1), *id))
        .collect()
}

/// A law's outputs, from the signal table, in the order `--stats` reports them.
fn law_outputs(design: &Design, law: LawKind) -> Vec<(String, Id)> {
    let inputs = design.shape().inputs();
    design
        .signals(law)
        .into_iter()
        .map(|(signal, id)| (signal.local_in(law, inputs), id))
        .collect()
}

/// An adaptive law's outputs, from the adaptive table.
fn adaptive_outputs(design: &Design, law: LawKind) -> Vec<(String, Id)> {
    design
        .adaptive_signals(law)
        .into_iter()
        .map(|(signal, id)| (signal.local(law), id))
        .collect()
}

/// Names for one function: the user's names are reserved first, so nothing generated can
/// shadow a state, a parameter or the input.
struct Scope {
    namer: Namer,
    leaves: LeafLocals,
    state: String,
    /// The input vector's name, for a block plant.
    input: Option<String>,
}

impl Scope {
    fn new(design: &Design) -> Scope {
        let model = design.model();
        let mut namer = Namer::default();
        for name in model
            .states
            .iter()
            .chain(model.params.iter().map(|p| &p.name))
            .chain(&model.inputs)
        {
            namer.reserve(&name.to_string());
        }
        let state = namer.fresh("state");
        let mut locals = BTreeMap::new();
        for (i, s) in model.states.iter().enumerate() {
            locals.insert(Var::State(i), (s.to_string(), Source::Loaded));
        }
        for (i, p) in model.params.iter().enumerate() {
            locals.insert(Var::Param(i), (p.name.to_string(), Source::Loaded));
        }
        // A block plant's inputs are loaded from its input vector; one input is a parameter.
        let block = !model.is_single_input();
        let input = block.then(|| namer.fresh("input"));
        let source = if block {
            Source::Loaded
        } else {
            Source::Parameter
        };
        for (j, name) in model.inputs.iter().enumerate() {
            locals.insert(Var::Input(j), (name.to_string(), source));
        }
        Scope {
            namer,
            leaves: LeafLocals { locals },
            state,
            input,
        }
    }

    /// The plant's functions take the state (and the vector field the input, a leaf).
    fn plant_parameters(&self) -> Parameters {
        Parameters {
            state: self.state.clone(),
            input: self.input.clone(),
            jet: None,
            gains: None,
            actuator: None,
            bounds: None,
            delta: None,
            estimate: None,
            adaptation: None,
        }
    }

    /// Adds the adaptive laws' leaves: theta_hat and Gamma's diagonal.
    fn adaptive_parameters(&mut self, design: &Design, parameters: Parameters) -> Parameters {
        let estimate = self.namer.fresh("theta_hat");
        let adaptation = self.namer.fresh("adaptation");
        let names = design.model().unknown().to_vec();
        for (k, index) in names.into_iter().enumerate() {
            let name = &design.model().params()[index].name;
            let local = self.namer.fresh(&format!("{name}_hat"));
            self.leaves
                .locals
                .insert(Var::Estimate(k), (local, Source::Loaded));
            let local = self.namer.fresh(&format!("gamma_{name}"));
            self.leaves
                .locals
                .insert(Var::Adaptation(k), (local, Source::Loaded));
        }
        Parameters {
            estimate: Some(estimate),
            adaptation: Some(adaptation),
            ..parameters
        }
    }

    /// Adds the law's leaves: the jet, the gains and the actuator constants.
    fn law_parameters(&mut self, design: &Design) -> Parameters {
        let jet = self.namer.fresh("yd");
        let gains = self.namer.fresh("gains");
        let actuator = self.namer.fresh("actuator");
        self.add_jet(design, "yd", Var::Ref);
        for i in 0..design.gain_count() {
            let local = self.namer.fresh(&format!("k_{}", i + 1));
            self.leaves
                .locals
                .insert(Var::Gain(i), (local, Source::Loaded));
        }
        let inputs = design.shape().inputs();
        for j in 0..inputs {
            for (constant, name) in ActuatorConst::ALL.map(|c| (c, c.field())) {
                let local = match inputs {
                    1 => self.namer.fresh(name),
                    _ => self.namer.fresh(&format!("{name}_{}", j + 1)),
                };
                self.leaves
                    .locals
                    .insert(Var::Actuator(constant, j), (local, Source::Loaded));
            }
        }
        Parameters {
            jet: Some(jet),
            gains: Some(gains),
            actuator: Some(actuator),
            ..self.plant_parameters()
        }
    }

    /// Adds the barrier law's leaves too: the bounds' jets and delta.
    fn constrained_parameters(&mut self, design: &Design) -> Parameters {
        let parameters = self.law_parameters(design);
        let bounds = self.namer.fresh("bounds");
        let delta = self.namer.fresh("delta");
        self.add_jet(design, "lo", Var::Lower);
        self.add_jet(design, "hi", Var::Upper);
        // One output's delta is the parameter itself; several outputs' are an array's
        // entries, loaded as the jets are.
        let outputs = design.shape().inputs();
        if outputs == 1 {
            self.leaves
                .locals
                .insert(Var::Delta(0), (delta.clone(), Source::Parameter));
        } else {
            for j in 0..outputs {
                let local = self.namer.fresh(&format!("delta_{}", j + 1));
                self.leaves
                    .locals
                    .insert(Var::Delta(j), (local, Source::Loaded));
            }
        }
        Parameters {
            bounds: Some(bounds),
            delta: Some(delta),
            ..parameters
        }
    }

    /// Locals `prefix_0`, `prefix_1`, … for a jet's entries; for several outputs, output
    /// j's are `prefix{j+1}_0`, ….
    fn add_jet(&mut self, design: &Design, prefix: &str, var: impl Fn(usize, usize) -> Var) {
        let outputs = design.shape().inputs();
        for j in 0..outputs {
            for k in 0..design.jet_len() {
                let local = match outputs {
                    1 => self.namer.fresh(&format!("{prefix}_{k}")),
                    _ => self.namer.fresh(&format!("{prefix}{}_{k}", j + 1)),
                };
                self.leaves
                    .locals
                    .insert(var(j, k), (local, Source::Loaded));
            }
        }
    }
}
