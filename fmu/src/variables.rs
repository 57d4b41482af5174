//! The FMU's variables, read off a scenario: their names, causalities, starts and rules, in
//! value-reference order, with the places the C core reads them from.

use crate::{FmuError, FmuRole};
use backstep_design::LawKind;
use backstep_runtime::sim::ActuatorSemantics;
use backstep_studio::Scenario;
use std::collections::BTreeSet;

/// Who sets a variable, as both FMI versions name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Causality {
    Parameter,
    Input,
    Output,
    Independent,
}

/// When a variable may change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Variability {
    /// Set before initialization ends, then fixed.
    Fixed,
    /// Settable between steps.
    Tunable,
    Continuous,
}

/// The domain a parameter's value is checked against where it is set (values.c's rules).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rule {
    Finite,
    Positive,
    Negative,
    NonNegative,
}

impl Rule {
    pub(crate) fn c_name(self) -> &'static str {
        match self {
            Rule::Finite => "BS_RULE_FINITE",
            Rule::Positive => "BS_RULE_POSITIVE",
            Rule::Negative => "BS_RULE_NEGATIVE",
            Rule::NonNegative => "BS_RULE_NON_NEGATIVE",
        }
    }
}

/// One scalar Float64 variable; its value reference is its index.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Variable {
    pub name: String,
    pub causality: Causality,
    pub variability: Variability,
    pub rule: Rule,
    /// Inputs' and parameters' start; outputs start at 0 until computed.
    pub start: f64,
    pub description: String,
    /// For an output, whether it depends on the inputs at the same communication point
    /// (direct feedthrough): u_c, u_c_requested and V do; the rest depend on time and state.
    pub feedthrough: bool,
}

/// The FMU's variables and where the C core finds each group: the `VR_*` macros.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Variables {
    pub list: Vec<Variable>,
    /// (macro, first value reference) of every group; a group the FMU lacks is absent.
    pub places: Vec<(&'static str, usize)>,
}

impl Variables {
    fn push(&mut self, place: Option<&'static str>, variable: Variable) {
        if let Some(place) = place {
            self.places.push((place, self.list.len()));
        }
        self.list.push(variable);
    }

    pub(crate) fn place(&self, name: &str) -> Option<usize> {
        self.places
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, vr)| vr)
    }

    /// The value references of the inputs, for the outputs' dependencies.
    pub(crate) fn inputs(&self) -> Vec<usize> {
        (self.list.iter().enumerate())
            .filter(|(_, v)| v.causality == Causality::Input)
            .map(|(i, _)| i)
            .collect()
    }

    /// Every name once: a spec whose names meet the FMU's own (`xi`, `u_c`, `V`, …) is
    /// refused, naming the clash, rather than exported with two variables of one name.
    fn check_unique(&self) -> Result<(), FmuError> {
        let mut seen = BTreeSet::new();
        for v in &self.list {
            if !seen.insert(v.name.as_str()) {
                return Err(FmuError::NameClash {
                    name: v.name.clone(),
                });
            }
        }
        Ok(())
    }
}

fn input(name: &str, start: f64, description: String) -> Variable {
    Variable {
        name: name.to_owned(),
        causality: Causality::Input,
        variability: Variability::Continuous,
        rule: Rule::Finite,
        start,
        description,
        feedthrough: false,
    }
}

fn output(name: &str, feedthrough: bool, description: String) -> Variable {
    Variable {
        name: name.to_owned(),
        causality: Causality::Output,
        variability: Variability::Continuous,
        rule: Rule::Finite,
        start: 0.0,
        description,
        feedthrough,
    }
}

fn parameter(
    name: &str,
    variability: Variability,
    rule: Rule,
    start: f64,
    description: String,
) -> Variable {
    Variable {
        name: name.to_owned(),
        causality: Causality::Parameter,
        variability,
        rule,
        start,
        description,
        feedthrough: false,
    }
}

fn time() -> Variable {
    Variable {
        name: "time".to_owned(),
        causality: Causality::Independent,
        variability: Variability::Continuous,
        rule: Rule::Finite,
        start: 0.0,
        description: "the FMU's time, in seconds".to_owned(),
        feedthrough: false,
    }
}

/// What the variables are read from: the scenario's names and values.
pub(crate) struct Names {
    pub states: Vec<String>,
    pub input: String,
    pub params: Vec<String>,
    pub unknowns: Vec<String>,
}

/// The variables of `role`'s FMU for the scenario.
pub(crate) fn variables(
    scenario: &Scenario,
    names: &Names,
    role: FmuRole,
) -> Result<Variables, FmuError> {
    let mut vars = Variables {
        list: Vec::new(),
        places: Vec::new(),
    };
    match role {
        FmuRole::Controller => controller(&mut vars, scenario, names)?,
        FmuRole::Plant => plant(&mut vars, scenario, names)?,
    }
    vars.check_unique()?;
    Ok(vars)
}

/// The first initial state, the FMU's start.
fn first_start(scenario: &Scenario) -> &[f64] {
    scenario
        .runs()
        .first()
        .map_or(&[][..], |(_, x0)| x0.as_slice())
}

fn controller(vars: &mut Variables, scenario: &Scenario, names: &Names) -> Result<(), FmuError> {
    let physical = scenario.run().actuator == ActuatorSemantics::Physical;
    let barrier = scenario.law() == LawKind::Constrained;
    let x0 = first_start(scenario);
    for (i, state) in names.states.iter().enumerate() {
        let place = (i == 0).then_some("VR_X");
        let text = format!("the plant's state {state}, measured at the communication point");
        vars.push(place, input(state, x0.get(i).copied().unwrap_or(0.0), text));
    }
    if physical {
        let text = format!(
            "the actuator's output {}, as measured at the communication point",
            names.input
        );
        vars.push(
            Some("VR_U_MEASURED"),
            input(&names.input, scenario.u0(), text),
        );
    }
    controller_outputs(vars, names, (physical, barrier));
    vars.push(Some("VR_TIME"), time());
    controller_parameters(vars, scenario, names, (physical, barrier))
}

/// The controller's outputs: the command, y_d, V, the bounds, the filter's u, the estimates.
fn controller_outputs(vars: &mut Variables, names: &Names, (physical, barrier): (bool, bool)) {
    let outputs: [(&'static str, &str, bool, &str); 4] = [
        (
            "VR_U_C",
            "u_c",
            true,
            "the command for the step, clamped to |u_c| <= xi",
        ),
        (
            "VR_U_C_REQUESTED",
            "u_c_requested",
            true,
            "the law's command before the clamp",
        ),
        (
            "VR_Y_D",
            "y_d",
            false,
            "the reference y_d at the FMU's time",
        ),
        (
            "VR_V",
            "V",
            true,
            "the law's Lyapunov function (W, the barrier's, for the barrier law)",
        ),
    ];
    for (place, name, feedthrough, text) in outputs {
        vars.push(Some(place), output(name, feedthrough, text.to_owned()));
    }
    if barrier {
        vars.push(
            Some("VR_Y_LO"),
            output(
                "y_lo",
                false,
                "the output's lower bound at the FMU's time".to_owned(),
            ),
        );
        vars.push(
            Some("VR_Y_HI"),
            output(
                "y_hi",
                false,
                "the output's upper bound at the FMU's time".to_owned(),
            ),
        );
    }
    if !physical {
        let text = format!(
            "the filter's actuator state {}, to hold on the plant over the step",
            names.input
        );
        vars.push(Some("VR_U_FILTER"), output(&names.input, false, text));
    }
    for (i, unknown) in names.unknowns.iter().enumerate() {
        let place = (i == 0).then_some("VR_THETA_HAT");
        let text =
            format!("the estimate of {unknown} the law computes with at this communication point");
        vars.push(place, output(&format!("theta_hat_{unknown}"), false, text));
    }
}

fn controller_parameters(
    vars: &mut Variables,
    scenario: &Scenario,
    names: &Names,
    (physical, barrier): (bool, bool),
) -> Result<(), FmuError> {
    let tunable = Variability::Tunable;
    for (i, &k) in scenario.gains().iter().enumerate() {
        let place = (i == 0).then_some("VR_K");
        let text = format!("the gain k_{}", i + 1);
        vars.push(
            place,
            parameter(&format!("k{}", i + 1), tunable, Rule::Positive, k, text),
        );
    }
    actuator_parameters(vars, scenario, tunable);
    let xi = sampling(scenario)?.xi;
    vars.push(
        Some("VR_XI"),
        parameter(
            "xi",
            tunable,
            Rule::Positive,
            xi,
            "the command bound: |u_c| <= xi".to_owned(),
        ),
    );
    if barrier && let Some(bounds) = scenario.bounds() {
        let text = "the barrier law's delta".to_owned();
        vars.push(
            Some("VR_DELTA"),
            parameter("delta", tunable, Rule::Positive, bounds.delta, text),
        );
    }
    if let Some(adaptation) = scenario.adaptation() {
        for (i, (unknown, &gain)) in names.unknowns.iter().zip(&adaptation.gains).enumerate() {
            let place = (i == 0).then_some("VR_ADAPTATION");
            let text = format!("the adaptation gain of {unknown} (Gamma's diagonal)");
            vars.push(
                place,
                parameter(
                    &format!("adaptation_{unknown}"),
                    tunable,
                    Rule::NonNegative,
                    gain,
                    text,
                ),
            );
        }
        for (i, (unknown, &start)) in names.unknowns.iter().zip(&adaptation.initial).enumerate() {
            let place = (i == 0).then_some("VR_THETA_START");
            let text = format!("the estimate of {unknown} at the start");
            let name = format!("theta_hat_{unknown}_0");
            vars.push(
                place,
                parameter(&name, Variability::Fixed, Rule::Finite, start, text),
            );
        }
    }
    if !physical {
        let text = format!("the filter's actuator state {} at the start", names.input);
        let name = format!("{}_0", names.input);
        vars.push(
            Some("VR_U_START"),
            parameter(&name, Variability::Fixed, Rule::Finite, scenario.u0(), text),
        );
    }
    Ok(())
}

/// p1, p2, u_min and u_max.
fn actuator_parameters(vars: &mut Variables, scenario: &Scenario, variability: Variability) {
    let a = scenario.actuator();
    let constants = [
        ("VR_P1", "p1", Rule::Positive, a.p1, "the actuator's p1 > 0"),
        ("VR_P2", "p2", Rule::Positive, a.p2, "the actuator's p2 > 0"),
        (
            "VR_U_MIN",
            "u_min",
            Rule::Negative,
            a.u_min,
            "the actuator's lower bound u_min < 0",
        ),
        (
            "VR_U_MAX",
            "u_max",
            Rule::Positive,
            a.u_max,
            "the actuator's upper bound u_max > 0",
        ),
    ];
    for (place, name, rule, value, text) in constants {
        vars.push(
            Some(place),
            parameter(name, variability, rule, value, text.to_owned()),
        );
    }
}

/// The scenario's Ts and xi, which the FMU needs whatever its `[run]` semantics.
pub(crate) fn sampling(scenario: &Scenario) -> Result<backstep_runtime::Sampling, FmuError> {
    scenario.run().sampling.ok_or(FmuError::NotSampled)
}

fn plant(vars: &mut Variables, scenario: &Scenario, names: &Names) -> Result<(), FmuError> {
    let physical = scenario.run().actuator == ActuatorSemantics::Physical;
    if physical {
        let text = "the command u_c, held on the actuator over the step".to_owned();
        vars.push(Some("VR_U_C_INPUT"), input("u_c", 0.0, text));
    } else {
        let text = format!("the input {}, held on the plant over the step", names.input);
        vars.push(Some("VR_U_HELD"), input(&names.input, scenario.u0(), text));
    }
    for (i, state) in names.states.iter().enumerate() {
        let place = (i == 0).then_some("VR_X");
        vars.push(
            place,
            output(state, false, format!("the plant's state {state}")),
        );
    }
    if physical {
        let text = format!("the actuator's output {}", names.input);
        vars.push(Some("VR_U_ACTUATOR"), output(&names.input, false, text));
    }
    vars.push(Some("VR_TIME"), time());
    plant_parameters(vars, scenario, names, physical)
}

/// The plant's parameters, all fixed: its own at `[truth]`, the actuator's, xi, the start and
/// the integrator's tolerances.
fn plant_parameters(
    vars: &mut Variables,
    scenario: &Scenario,
    names: &Names,
    physical: bool,
) -> Result<(), FmuError> {
    let fixed = Variability::Fixed;
    for (i, (param, &value)) in names.params.iter().zip(scenario.truth()).enumerate() {
        let place = (i == 0).then_some("VR_PARAMS");
        let text = format!("the plant's parameter {param}, at the scenario's [truth]");
        vars.push(place, parameter(param, fixed, Rule::Finite, value, text));
    }
    actuator_parameters(vars, scenario, fixed);
    if physical {
        let xi = sampling(scenario)?.xi;
        let text =
            "the command bound: the actuator keeps Theorem 1's interval for |u_c| <= xi".to_owned();
        vars.push(
            Some("VR_XI"),
            parameter("xi", fixed, Rule::Positive, xi, text),
        );
    }
    let x0 = first_start(scenario);
    for (i, state) in names.states.iter().enumerate() {
        let place = (i == 0).then_some("VR_X_START");
        let text = format!("the state {state} at the start");
        vars.push(
            place,
            parameter(
                &format!("{state}_0"),
                fixed,
                Rule::Finite,
                x0.get(i).copied().unwrap_or(0.0),
                text,
            ),
        );
    }
    if physical {
        let text = format!("the actuator's {} at the start", names.input);
        vars.push(
            Some("VR_U_START"),
            parameter(
                &format!("{}_0", names.input),
                fixed,
                Rule::Finite,
                scenario.u0(),
                text,
            ),
        );
    }
    tolerance_parameters(vars, scenario);
    Ok(())
}

/// The integrator's rtol, atol and largest step, the scenario's (the step at most Ts).
fn tolerance_parameters(vars: &mut Variables, scenario: &Scenario) {
    let fixed = Variability::Fixed;
    let tolerances = scenario.run().tolerances;
    let period = sampling(scenario).map_or(tolerances.max_step, |s| s.period);
    let steps = [
        (
            "VR_RTOL",
            "rtol",
            Rule::Positive,
            tolerances.rtol,
            "the integrator's relative tolerance",
        ),
        (
            "VR_ATOL",
            "atol",
            Rule::NonNegative,
            tolerances.atol,
            "the integrator's absolute tolerance",
        ),
        (
            "VR_MAX_STEP",
            "max_step",
            Rule::Positive,
            tolerances.max_step.min(period),
            "the integrator's largest step",
        ),
    ];
    for (place, name, rule, value, text) in steps {
        vars.push(
            Some(place),
            parameter(name, fixed, rule, value, text.to_owned()),
        );
    }
}
