//! The knobs of a block scenario (several inputs): every gain by level and channel, each
//! input's actuator constants and command bound, each bounded output's delta, ts and the
//! design's parameters, each also as one knob for every channel at once.
//!
//! A knob is named as the file writes its value with the channel after a dot: `k2` is the
//! second level's gain of every channel and `k2.q1` that of the channel of `q1` (the
//! actuators' level, the last, by input: `k3.tau1`); `p1`, `p1.tau1`, `xi.tau2`,
//! `delta.q1`. Applied in name order, so a channel's own knob wins over the shared one.

use super::check::rules;
use super::knob::Knob;
use super::{BlockScenario, Problems, ScenarioError, followed_truth, truth_of_count};
use backstep_runtime::Sampling;

impl BlockScenario {
    /// Every knob, in the order messages list them: each level's gains (shared, then each
    /// channel's), p1, p2 and xi (shared, then each input's), ts, delta (the barrier law:
    /// shared, then each bounded output's) and `params.<name>`.
    pub fn knobs(&self) -> Vec<Knob> {
        let (m, levels) = (self.input_names().len(), self.levels());
        let each = |make: fn(Option<usize>) -> Knob| {
            std::iter::once(make(None)).chain((0..m).map(move |j| make(Some(j))))
        };
        let mut knobs = Vec::new();
        for level in 0..=levels {
            knobs.push(Knob::LevelGain {
                level,
                channel: None,
            });
            knobs.extend((0..m).map(|j| Knob::LevelGain {
                level,
                channel: Some(j),
            }));
        }
        knobs.extend(each(Knob::InputP1));
        knobs.extend(each(Knob::InputP2));
        knobs.extend(each(Knob::InputXi));
        knobs.push(Knob::Ts);
        if self.bounds.is_some() {
            knobs.push(Knob::OutputDelta(None));
            let bounded = self.tapes.bounded_outputs();
            knobs.extend(
                (0..m)
                    .filter(|&j| bounded[j])
                    .map(|j| Knob::OutputDelta(Some(j))),
            );
        }
        knobs.extend((0..self.tapes.parameter_names().len()).map(Knob::Param));
        knobs
    }

    /// The knob's name in `[explore.vary]`, in rows and in tables.
    pub fn knob_name(&self, knob: Knob) -> String {
        let (outputs, inputs) = (self.output_names(), self.input_names());
        let with = |key: &str, channel: Option<usize>, names: &[String]| match channel {
            None => key.to_owned(),
            Some(j) => format!("{key}.{}", names[j]),
        };
        match knob {
            Knob::LevelGain { level, channel } => {
                let names = if level == self.levels() {
                    inputs
                } else {
                    outputs
                };
                with(&format!("k{}", level + 1), channel, names)
            }
            Knob::InputP1(j) => with("p1", j, inputs),
            Knob::InputP2(j) => with("p2", j, inputs),
            Knob::InputXi(j) => with("xi", j, inputs),
            Knob::OutputDelta(j) => with("delta", j, outputs),
            Knob::Ts => "ts".to_owned(),
            Knob::Param(i) => format!("params.{}", self.tapes.parameter_names()[i]),
            // Not a block scenario's knob: `with_knobs` refuses it.
            other => format!("{other:?}"),
        }
    }

    /// The scenario's value of a knob: a shared knob's where every channel has the same,
    /// NaN where they differ (a tuning run then starts in the middle of its range), and NaN
    /// for ts or xi without sampling.
    pub fn knob_value(&self, knob: Knob) -> f64 {
        let m = self.input_names().len();
        let common = |values: Vec<f64>| match values.split_first() {
            Some((first, rest)) if rest.iter().all(|v| v == first) => *first,
            _ => f64::NAN,
        };
        let of = |channel: Option<usize>, read: &dyn Fn(usize) -> f64| match channel {
            Some(j) => read(j),
            None => common((0..m).map(read).collect()),
        };
        match knob {
            Knob::LevelGain { level, channel } => of(channel, &|j| self.gains[level * m + j]),
            Knob::InputP1(j) => of(j, &|j| self.actuators[j].p1),
            Knob::InputP2(j) => of(j, &|j| self.actuators[j].p2),
            Knob::InputXi(j) => of(j, &|j| self.xi.as_ref().map_or(f64::NAN, |xi| xi[j])),
            Knob::OutputDelta(j) => {
                let bounded = self.tapes.bounded_outputs();
                let delta = |j: usize| self.bounds.as_ref().map_or(f64::NAN, |b| b.delta[j]);
                match j {
                    Some(j) => delta(j),
                    None => common((0..m).filter(|&j| bounded[j]).map(delta).collect()),
                }
            }
            Knob::Ts => self.run.sampling.map_or(f64::NAN, |s| s.period),
            Knob::Param(i) => self.params[i],
            _ => f64::NAN,
        }
    }

    /// Sets a knob, unchecked: [`BlockScenario::with_knobs`], the one caller, checks the
    /// result. A shared knob sets every channel.
    fn set(&mut self, knob: Knob, value: f64) {
        let m = self.input_names().len();
        let channels = |channel: Option<usize>| channel.map_or(0..m, |j| j..j + 1);
        match knob {
            Knob::LevelGain { level, channel } => {
                for j in channels(channel) {
                    self.gains[level * m + j] = value;
                }
            }
            Knob::InputP1(channel) => channels(channel).for_each(|j| self.actuators[j].p1 = value),
            Knob::InputP2(channel) => channels(channel).for_each(|j| self.actuators[j].p2 = value),
            Knob::InputXi(channel) => {
                let xi = self.xi.get_or_insert_with(|| vec![f64::NAN; m]);
                channels(channel).for_each(|j| xi[j] = value);
            }
            Knob::OutputDelta(channel) => {
                if let Some(bounds) = &mut self.bounds {
                    channels(channel).for_each(|j| bounds.delta[j] = value);
                }
            }
            Knob::Ts => {
                let xi = self.run.sampling.map_or(f64::NAN, |s| s.xi);
                self.run.sampling = Some(Sampling { period: value, xi });
            }
            Knob::Param(i) => self.params[i] = value,
            _ => {}
        }
        // The run's single xi stands for the inputs' smallest, as where the file is read.
        if let Some(xi) = &self.xi {
            let smallest = xi.iter().copied().fold(f64::INFINITY, f64::min);
            let period = self.run.sampling.map_or(f64::NAN, |s| s.period);
            self.run.sampling = Some(Sampling {
                period,
                xi: smallest,
            });
        }
    }

    /// The scenario with knobs set, in the order given, checked by the rules the file's
    /// values met, every problem reported with its key. The design's parameters carry the
    /// simulated plant's with them, except where `[truth]` sets it.
    pub fn with_knobs(
        &self,
        values: impl IntoIterator<Item = (Knob, f64)>,
    ) -> Result<BlockScenario, ScenarioError> {
        let known = self.knobs();
        let mut s = self.clone();
        for (knob, value) in values {
            if !known.contains(&knob) {
                return Err(self.failure(format!(
                    "internal error: {knob:?} is not a knob of this block scenario"
                )));
            }
            s.set(knob, value);
        }
        s.truth = followed_truth(self.tapes.parameter_names(), &s.truth_overrides, &s.params);
        s.check_adjustable()?;
        Ok(s)
    }

    /// The scenario with the simulated plant's parameters replaced (a sweep's robust case).
    pub fn with_truth(&self, truth: &[f64]) -> Result<BlockScenario, ScenarioError> {
        truth_of_count(truth, self.truth.len()).map_err(|e| self.failure(e))?;
        let mut s = self.clone();
        s.truth = truth.to_vec();
        s.check_adjustable()?;
        Ok(s)
    }

    /// Checks the values a program may change after loading, by the rules the file's met.
    fn check_adjustable(&self) -> Result<(), ScenarioError> {
        let mut problems = Problems::new(&self.path.display().to_string(), None);
        let mut check = |key: &str, result: Result<(), String>| {
            if let Err(message) = result {
                problems.report(key, None, message);
            }
        };
        let (m, names) = (self.input_names().len(), self.input_names());
        for (i, &k) in self.gains.iter().enumerate() {
            check(&format!("gains[{}][{}]", i / m, i % m), rules::positive(k));
        }
        for (j, &params) in self.actuators.iter().enumerate() {
            let key = format!("actuator.{}", names[j]);
            match rules::actuator(params, self.tapes.gamma()) {
                Ok(model) => check(&format!("u0[{j}]"), rules::input(&model, self.u0[j])),
                Err(message) => check(&key, Err(message)),
            }
        }
        for (j, &xi) in self.xi.iter().flatten().enumerate() {
            check(&format!("run.xi[{j}]"), rules::positive(xi));
        }
        if let Some(Sampling { period, .. }) = self.run.sampling {
            check("run.ts", rules::positive(period));
        }
        check("run", rules::sampling(&self.run));
        if let Some(bounds) = &self.bounds {
            let bounded = self.tapes.bounded_outputs();
            for (j, &delta) in bounds.delta.iter().enumerate() {
                if bounded[j] {
                    check(&format!("bounds.delta[{j}]"), rules::delta(delta));
                }
            }
        }
        let parameters = self.tapes.parameter_names();
        for (table, values) in [("params", &self.params), ("truth", &self.truth)] {
            for (name, &value) in parameters.iter().zip(values) {
                check(&format!("{table}.{name}"), rules::finite(value));
            }
        }
        problems.finish()
    }

    /// Each input's xi as the file gives it, whatever the semantics (NaN where it gives
    /// none).
    pub fn given_xi(&self) -> Vec<f64> {
        let m = self.input_names().len();
        self.xi.clone().unwrap_or_else(|| vec![f64::NAN; m])
    }

    /// The plant's levels n (each of m states).
    pub fn levels(&self) -> usize {
        self.tapes.shape().order()
    }
}
