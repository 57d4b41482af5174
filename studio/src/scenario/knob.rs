//! The knobs of a sweep: every value of a scenario that `explore` and `tune` may vary, in
//! one table that parsing, applying, naming and printing all read.
//!
//! The table is [`Knob::all`]; each knob's facts (its name in `[explore.vary]`, where it
//! sits in the scenario file, how to read and write it) are the arms of one `impl`, so a
//! knob added here is parsed, applied, named and written to `best.toml` alike. A knob is
//! changed only by [`Scenario::with_knobs`], which checks the result.

use super::Scenario;

/// A value of a scenario that a sweep may vary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knob {
    /// The gain k_{i+1}.
    Gain(usize),
    P1,
    P2,
    /// The sample period Ts.
    Ts,
    /// The command bound xi.
    Xi,
    /// The barrier law's delta.
    Delta,
    /// The design model's parameter, by its index in the spec.
    Param(usize),
    /// The adaptive law's gain gamma_{k+1}, of the spec's k-th unknown.
    Adaptation(usize),
    /// A block plant's gain at `level` (0-based; the actuators' level last), of one channel
    /// or (`None`) of every channel.
    LevelGain {
        level: usize,
        channel: Option<usize>,
    },
    /// A block plant's actuator constant p1 of one input, or (`None`) of every input.
    InputP1(Option<usize>),
    /// A block plant's actuator constant p2 of one input, or of every input.
    InputP2(Option<usize>),
    /// A block plant's command bound xi of one input, or of every input.
    InputXi(Option<usize>),
    /// A block plant's barrier delta of one bounded output, or of every bounded output.
    OutputDelta(Option<usize>),
}

impl Knob {
    /// Whether the knob is a block plant's (several inputs), which a single-input scenario
    /// has none of.
    pub fn is_block(self) -> bool {
        matches!(
            self,
            Knob::LevelGain { .. }
                | Knob::InputP1(_)
                | Knob::InputP2(_)
                | Knob::InputXi(_)
                | Knob::OutputDelta(_)
        )
    }
}

/// Where a knob's value is written in a scenario file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// The `gains` list, whole.
    Gains,
    /// The `gains` list of `[adaptation]`, whole.
    AdaptationGains,
    /// `key` of the table `table`.
    Entry { table: &'static str, key: String },
}

impl Knob {
    /// Every knob of a scenario, in the order messages list them: k1 .. k{n+1}, p1, p2, ts,
    /// xi, delta (the barrier law only), `params.<name>` and `adaptation.<name>` (an
    /// adaptive spec only, one per unknown).
    pub fn all(scenario: &Scenario) -> Vec<Knob> {
        let mut knobs: Vec<Knob> = (0..=scenario.order()).map(Knob::Gain).collect();
        knobs.extend([Knob::P1, Knob::P2, Knob::Ts, Knob::Xi]);
        if scenario.bounds.is_some() {
            knobs.push(Knob::Delta);
        }
        knobs.extend((0..scenario.tapes.parameter_names().len()).map(Knob::Param));
        if scenario.adaptation.is_some() {
            knobs.extend((0..scenario.tapes.unknowns().len()).map(Knob::Adaptation));
        }
        knobs
    }

    /// The knob's name in `[explore.vary]`, in rows and in tables: its key in the file,
    /// `k1` for the first gain, `params.<name>` for a parameter, `adaptation.<name>` for
    /// an unknown's adaptation gain.
    pub fn name(self, scenario: &Scenario) -> String {
        if self.is_block() {
            return format!("{self:?}");
        }
        match (self, self.location(scenario)) {
            (Knob::Gain(i), _) => format!("k{}", i + 1),
            (Knob::Adaptation(k), _) => format!("adaptation.{}", scenario.unknown_names()[k]),
            (
                _,
                Location::Entry {
                    table: "params",
                    key,
                },
            ) => format!("params.{key}"),
            (_, Location::Entry { key, .. }) => key,
            (_, Location::Gains) => "gains".to_owned(),
            (_, Location::AdaptationGains) => "adaptation.gains".to_owned(),
        }
    }

    /// Where the knob's value is written in the scenario file.
    pub fn location(self, scenario: &Scenario) -> Location {
        let entry = |table: &'static str, key: &str| Location::Entry {
            table,
            key: key.to_owned(),
        };
        match self {
            Knob::Gain(_) => Location::Gains,
            Knob::P1 => entry("actuator", "p1"),
            Knob::P2 => entry("actuator", "p2"),
            Knob::Ts => entry("run", "ts"),
            Knob::Xi => entry("run", "xi"),
            Knob::Delta => entry("bounds", "delta"),
            Knob::Param(i) => entry("params", &scenario.tapes.parameter_names()[i]),
            Knob::Adaptation(_) => Location::AdaptationGains,
            // Not a knob of a single-input scenario: [`Scenario::with_knobs`] refuses it.
            Knob::LevelGain { .. }
            | Knob::InputP1(_)
            | Knob::InputP2(_)
            | Knob::InputXi(_)
            | Knob::OutputDelta(_) => entry("", ""),
        }
    }

    /// The scenario's value of the knob; NaN for ts, xi or delta in a scenario without
    /// sampling or bounds (a knob of those is refused where it is read).
    pub fn value(self, scenario: &Scenario) -> f64 {
        let sampling = scenario.run.sampling;
        match self {
            Knob::Gain(i) => scenario.gains[i],
            Knob::P1 => scenario.actuator.p1,
            Knob::P2 => scenario.actuator.p2,
            Knob::Ts => sampling.map_or(f64::NAN, |s| s.period),
            Knob::Xi => sampling.map_or(f64::NAN, |s| s.xi),
            Knob::Delta => scenario.bounds.as_ref().map_or(f64::NAN, |b| b.delta),
            Knob::Param(i) => scenario.params[i],
            Knob::Adaptation(k) => (scenario.adaptation.as_ref())
                .and_then(|a| a.gains.get(k).copied())
                .unwrap_or(f64::NAN),
            Knob::LevelGain { .. }
            | Knob::InputP1(_)
            | Knob::InputP2(_)
            | Knob::InputXi(_)
            | Knob::OutputDelta(_) => f64::NAN,
        }
    }
}

impl Scenario {
    /// Sets a knob, unchecked: [`Scenario::with_knobs`], the one caller, checks the result
    /// by the file's own rules. Ts or xi in a scenario without sampling sets the other to
    /// NaN, which the check refuses.
    pub(super) fn set(&mut self, knob: Knob, value: f64) {
        let sampling = self.run.sampling.unwrap_or(backstep_runtime::Sampling {
            period: f64::NAN,
            xi: f64::NAN,
        });
        match knob {
            Knob::Gain(i) => self.gains[i] = value,
            Knob::P1 => self.actuator.p1 = value,
            Knob::P2 => self.actuator.p2 = value,
            Knob::Ts => {
                self.run.sampling = Some(backstep_runtime::Sampling {
                    period: value,
                    ..sampling
                });
            }
            Knob::Xi => {
                self.run.sampling = Some(backstep_runtime::Sampling {
                    xi: value,
                    ..sampling
                });
            }
            Knob::Delta => {
                if let Some(bounds) = &mut self.bounds {
                    bounds.delta = value;
                }
            }
            Knob::Param(i) => self.params[i] = value,
            Knob::Adaptation(k) => {
                if let Some(slot) = (self.adaptation.as_mut()).and_then(|a| a.gains.get_mut(k)) {
                    *slot = value;
                }
            }
            // Refused by [`Scenario::with_knobs`] before it sets any.
            Knob::LevelGain { .. }
            | Knob::InputP1(_)
            | Knob::InputP2(_)
            | Knob::InputXi(_)
            | Knob::OutputDelta(_) => {}
        }
    }
}
