//! The one checker of a scenario's values: [`rules`] holds each rule on a value, and the
//! file's reader ([`Checker`]) and a change of knobs after loading
//! ([`Scenario::with_knobs`](super::Scenario::with_knobs)) both call them, so a value a
//! program sets is held to the rules the file's values met.

use super::problems::Problems;
use super::raw::{
    RawActuator, RawActuatorSemantics, RawAdaptation, RawBounds, RawRun, RawScenario,
};
use super::signal::{RawSignal, Signal};
use super::{
    AdaptationSettings, Bounds, DEFAULT_RECORD_EVERY, MAX_RECORD_EVERY, MAX_RUNS, MAX_SIGNAL_DEPTH,
    MAX_SIGNAL_TERMS, RunSettings, Semantics,
};
use backstep_eval::Tapes;
use backstep_runtime::integrate::{IntegrationError, Tolerances};
use backstep_runtime::sim::{ActuatorSemantics, MAX_RECORDS, MAX_SAMPLES, sample_count};
use backstep_runtime::{Actuator, ActuatorParams, Sampling, domain};
use std::collections::BTreeMap;
use toml::Spanned;

/// Each rule on a value, as a message when the value breaks it.
pub(super) mod rules {
    use super::*;

    /// The gains k_1 .. k_{n+1}: n + 1 of them, each in the law's domain.
    pub fn gains(values: &[f64], n: usize) -> Result<(), String> {
        if values.len() != n + 1 {
            return Err(format!(
                "{} gains given; a plant of order {n} takes {} (k_1 .. k_{})",
                values.len(),
                n + 1,
                n + 1
            ));
        }
        domain::gains(values).map_err(|e| e.to_string())
    }

    /// A finite number.
    pub fn finite(value: f64) -> Result<(), String> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(format!("{value} is not a finite number"))
        }
    }

    /// A finite number > 0 (ts, xi).
    pub fn positive(value: f64) -> Result<(), String> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(format!("{value} must be a finite number > 0"))
        }
    }

    /// The actuator's constants, by the runtime's own model with the spec's gamma.
    pub fn actuator(params: ActuatorParams, gamma: f64) -> Result<Actuator, String> {
        Actuator::new(params, gamma).map_err(|e| e.to_string())
    }

    /// The initial input, strictly inside the actuator's bounds.
    pub fn input(model: &Actuator, u0: f64) -> Result<(), String> {
        domain::input(model, u0).map_err(|e| e.to_string())
    }

    /// The barrier law's delta.
    pub fn delta(value: f64) -> Result<(), String> {
        domain::delta(value).map_err(|e| e.to_string())
    }

    /// The adaptive law's gains: one per unknown, each finite and >= 0.
    pub fn adaptation_gains(values: &[f64], unknowns: &[String]) -> Result<(), String> {
        if values.len() != unknowns.len() {
            return Err(format!(
                "{} gains for {} unknowns ({}); give one per unknown, in the order of the spec's `unknown` (0 holds that estimate)",
                values.len(),
                unknowns.len(),
                quoted(unknowns)
            ));
        }
        domain::adaptation_gains(values).map_err(|e| e.to_string())
    }

    /// The projection's box: one interval [lo, hi] per unknown, finite, lo <= hi, each
    /// holding its initial estimate.
    pub fn projection(
        boxes: &[Vec<f64>],
        initial: &[f64],
        unknowns: &[String],
    ) -> Result<Vec<[f64; 2]>, String> {
        if boxes.len() != unknowns.len() {
            return Err(format!(
                "{} intervals for {} unknowns ({}); give one [lo, hi] per unknown",
                boxes.len(),
                unknowns.len(),
                quoted(unknowns)
            ));
        }
        let mut checked = Vec::with_capacity(boxes.len());
        for ((interval, name), &start) in boxes.iter().zip(unknowns).zip(initial) {
            let &[lo, hi] = interval.as_slice() else {
                return Err(format!(
                    "`{name}`'s interval has {} numbers; write [lo, hi]",
                    interval.len()
                ));
            };
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(format!(
                    "`{name}`'s interval [{lo}, {hi}] must be two finite numbers, lo <= hi"
                ));
            }
            if !(lo <= start && start <= hi) {
                return Err(format!(
                    "`{name}`'s initial estimate {start} is outside its interval [{lo}, {hi}]"
                ));
            }
            checked.push([lo, hi]);
        }
        Ok(checked)
    }

    /// The estimates' start: one per unknown, each finite.
    pub fn initial_estimates(values: &[f64], unknowns: &[String]) -> Result<(), String> {
        if values.len() != unknowns.len() {
            return Err(format!(
                "{} initial estimates for {} unknowns ({}); give one per unknown, or leave `initial` out to start from the design's [params] values",
                values.len(),
                unknowns.len(),
                quoted(unknowns)
            ));
        }
        domain::estimates(values).map_err(|e| e.to_string())
    }

    /// What is wrong with the run settings for the sampled semantics, if it is chosen: it
    /// needs ts and xi, ts <= t_end, and a sample count within the runtime's limit.
    pub fn sampling(run: &RunSettings) -> Result<(), String> {
        if run.semantics != Semantics::Sampled {
            return Ok(());
        }
        let Some(Sampling { period: ts, .. }) = run.sampling else {
            return Err(
                "the sampled semantics needs ts and xi; add them to [run], or run with --semantics continuous"
                    .to_owned(),
            );
        };
        if ts > run.t_end {
            return Err(format!(
                "ts = {ts} is longer than t_end = {}; a run needs at least one full sample",
                run.t_end
            ));
        }
        let samples = sample_count(run.t_end, ts);
        if samples > MAX_SAMPLES as f64 {
            return Err(format!(
                "t_end / ts = {samples:.3e} samples, more than {MAX_SAMPLES}, the limit; shorten t_end or lengthen ts"
            ));
        }
        let records = samples / run.record_every as f64;
        if records > MAX_RECORDS as f64 {
            return Err(format!(
                "t_end / ts / record_every = {records:.3e} records, more than {MAX_RECORDS}, the limit; raise record_every or shorten t_end"
            ));
        }
        Ok(())
    }
}

/// The values a program may change after loading (a sweep's knobs), checked by [`rules`]
/// as the file's are, every problem reported with its key; `None` offsets, for these values
/// have no line.
pub(super) struct Adjustable<'a> {
    pub order: usize,
    pub gains: &'a [f64],
    pub actuator: ActuatorParams,
    pub gamma: f64,
    pub u0: f64,
    pub run: &'a RunSettings,
    pub delta: Option<f64>,
    /// The parameters of the design and of the simulated plant, by name.
    pub params: &'a [f64],
    pub truth: &'a [f64],
    pub names: &'a [String],
    /// The adaptive law's settings, with the unknowns' names.
    pub adaptation: Option<(&'a AdaptationSettings, &'a [String])>,
}

impl Adjustable<'_> {
    pub fn check(&self, problems: &mut Problems<'_>) {
        let mut check = |key: &str, result: Result<(), String>| {
            if let Err(message) = result {
                problems.report(key, None, message);
            }
        };
        check("gains", rules::gains(self.gains, self.order));
        match rules::actuator(self.actuator, self.gamma) {
            Ok(model) => check("u0", rules::input(&model, self.u0)),
            Err(message) => check("actuator", Err(message)),
        }
        if let Some(Sampling { period, xi }) = self.run.sampling {
            check("run.ts", rules::positive(period));
            check("run.xi", rules::positive(xi));
        }
        check("run", rules::sampling(self.run));
        if let Some(delta) = self.delta {
            check("bounds.delta", rules::delta(delta));
        }
        for (table, values) in [("params", self.params), ("truth", self.truth)] {
            for (name, &value) in self.names.iter().zip(values) {
                check(&format!("{table}.{name}"), rules::finite(value));
            }
        }
        if let Some((adaptation, unknowns)) = self.adaptation {
            let gains = rules::adaptation_gains(&adaptation.gains, unknowns);
            check("adaptation.gains", gains);
            let initial = rules::initial_estimates(&adaptation.initial, unknowns);
            check("adaptation.initial", initial);
        }
    }
}

/// Collects every problem of a scenario file, each naming its key and line, so that one
/// pass reports them all.
pub(super) struct Checker<'a> {
    pub problems: Problems<'a>,
}

/// A scenario file's values, each checked.
pub(super) struct Values {
    pub gains: Vec<f64>,
    pub runs: Vec<(String, Vec<f64>)>,
    pub u0: f64,
    pub params: Vec<f64>,
    pub truth: Vec<f64>,
    pub actuator: ActuatorParams,
    pub reference: Signal,
    pub bounds: Option<Bounds>,
    pub run: RunSettings,
    pub adaptation: Option<AdaptationSettings>,
}

impl Checker<'_> {
    /// Every value of the file, checked in one pass; `None` where one does not check (its
    /// problem reported).
    pub fn values(&mut self, raw: &RawScenario, tapes: &Tapes, gamma: f64) -> Option<Values> {
        let n = tapes.order();
        let gains = self.gains(&raw.gains, n);
        let runs = self.runs(&raw.x0, raw.names.as_ref(), n);
        let u0 = raw.u0.as_ref().map_or(0.0, |u0| {
            self.finite("u0", u0);
            *u0.get_ref()
        });
        let (params, truth) = self.parameters(tapes, &raw.params, &raw.truth);
        let actuator = self.actuator(&raw.actuator, gamma);
        if let Some((_, model)) = &actuator {
            let at = raw.u0.as_ref().map(|v| v.span().start);
            self.check("u0", at, rules::input(model, u0));
        }
        let reference = self.signal("reference", &raw.reference, n, 0);
        let bounds = raw.bounds.as_ref().and_then(|b| self.bounds(b, n));
        let run = self.run(&raw.run);
        let adaptation = self.adaptation(raw.adaptation.as_ref(), tapes, &params);
        Some(Values {
            gains,
            runs,
            u0,
            params,
            truth,
            actuator: actuator?.0,
            reference: reference?,
            bounds,
            run: run?,
            adaptation: adaptation?,
        })
    }

    /// The `[adaptation]` table, required exactly when the spec lists unknowns: the gains,
    /// and the initial estimates (by default the design's values of the unknowns).
    fn adaptation(
        &mut self,
        raw: Option<&Spanned<RawAdaptation>>,
        tapes: &Tapes,
        params: &[f64],
    ) -> Option<Option<AdaptationSettings>> {
        let unknowns = tapes.unknown_names();
        let at = raw.map(|r| r.span().start);
        match (raw.map(Spanned::get_ref), unknowns.is_empty()) {
            (None, true) => Some(None),
            (Some(_), true) => {
                self.report(
                    "adaptation",
                    at,
                    "the spec lists no unknown parameters, so its laws adapt nothing; remove [adaptation], or list the parameters to estimate in the spec's `unknown`".to_owned(),
                );
                None
            }
            (None, false) => {
                self.report(
                    "adaptation",
                    None,
                    format!(
                        "the spec estimates {} (its `unknown`): add an [adaptation] table with gains = [..], one per unknown (0 holds that estimate), and optionally initial = [..]",
                        quoted(&unknowns)
                    ),
                );
                None
            }
            (Some(raw), false) => {
                let initial = raw
                    .initial
                    .clone()
                    .unwrap_or_else(|| tapes.unknowns().iter().map(|&i| params[i]).collect());
                let before = self.problems.len();
                let gains = rules::adaptation_gains(&raw.gains, &unknowns);
                self.check("adaptation.gains", at, gains);
                let start = rules::initial_estimates(&initial, &unknowns);
                let started = start.is_ok();
                self.check("adaptation.initial", at, start);
                let projection = match (&raw.projection, started) {
                    (Some(boxes), true) => match rules::projection(boxes, &initial, &unknowns) {
                        Ok(checked) => Some(checked),
                        Err(message) => {
                            self.report("adaptation.projection", at, message);
                            None
                        }
                    },
                    _ => None,
                };
                (self.problems.len() == before).then(|| {
                    Some(AdaptationSettings {
                        gains: raw.gains.clone(),
                        initial,
                        projection,
                    })
                })
            }
        }
    }

    /// The `[bounds]` table: delta and the two signals.
    fn bounds(&mut self, raw: &Spanned<RawBounds>, n: usize) -> Option<Bounds> {
        let at = raw.span().start;
        let b = raw.get_ref();
        self.check("bounds.delta", Some(at), rules::delta(b.delta));
        let lower = self.signal("bounds.lower", &b.lower, n, 0);
        let upper = self.signal("bounds.upper", &b.upper, n, 0);
        Some(Bounds {
            delta: b.delta,
            lower: lower?,
            upper: upper?,
        })
    }

    pub fn report(&mut self, key: &str, offset: Option<usize>, message: String) {
        self.problems.report(key, offset, message);
    }

    /// A rule's verdict on a value at `offset`, reported under `key`.
    fn check(&mut self, key: &str, offset: Option<usize>, result: Result<(), String>) {
        if let Err(message) = result {
            self.report(key, offset, message);
        }
    }

    pub fn finite(&mut self, key: &str, value: &Spanned<f64>) {
        self.check(
            key,
            Some(value.span().start),
            rules::finite(*value.get_ref()),
        );
    }

    pub fn gains(&mut self, gains: &Spanned<Vec<f64>>, n: usize) -> Vec<f64> {
        let result = rules::gains(gains.get_ref(), n);
        self.check("gains", Some(gains.span().start), result);
        gains.get_ref().clone()
    }

    /// The initial states with their names: at least one and at most [`MAX_RUNS`], each of
    /// the plant's order and finite, each name good for a file.
    pub fn runs(
        &mut self,
        x0: &Spanned<Vec<Vec<f64>>>,
        names: Option<&Spanned<Vec<String>>>,
        n: usize,
    ) -> Vec<(String, Vec<f64>)> {
        let states = x0.get_ref();
        self.initial_states(states, Some(x0.span().start), n);
        let names = match names {
            Some(names) => self.run_names(names, states.len()),
            None => (1..=states.len()).map(|i| format!("run{i}")).collect(),
        };
        names.into_iter().zip(states.iter().cloned()).collect()
    }

    fn initial_states(&mut self, states: &[Vec<f64>], at: Option<usize>, n: usize) {
        if states.is_empty() {
            self.report(
                "x0",
                at,
                "no initial state given; give at least one, like x0 = [[0.0, 0.0]]".to_owned(),
            );
        }
        if states.len() > MAX_RUNS {
            self.report(
                "x0",
                at,
                format!(
                    "{} initial states, more than {MAX_RUNS}, the limit",
                    states.len()
                ),
            );
        }
        for (i, x) in states.iter().enumerate() {
            if x.len() != n {
                self.report(
                    "x0",
                    at,
                    format!(
                        "initial state {i} has {} entries; the plant has {n} states",
                        x.len()
                    ),
                );
            } else if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
                self.report(
                    "x0",
                    at,
                    format!("initial state {i} has {bad}, not a finite number"),
                );
            }
        }
    }

    /// The runs' names: one per state, each good for a file name, no two alike.
    fn run_names(&mut self, names: &Spanned<Vec<String>>, states: usize) -> Vec<String> {
        let at = Some(names.span().start);
        let list = names.get_ref();
        if list.len() != states {
            self.report(
                "names",
                at,
                format!(
                    "{} names for {states} initial states; give one per state",
                    list.len()
                ),
            );
            return Vec::new();
        }
        let valid = |name: &String| {
            !name.is_empty()
                && name.len() <= 64
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if let Some(bad) = list.iter().find(|name| !valid(name)) {
            self.report(
                "names",
                at,
                format!(
                    "{bad:?} cannot name a run's files; use 1 to 64 letters, digits, `_` or `-`"
                ),
            );
        }
        let distinct: std::collections::BTreeSet<&String> = list.iter().collect();
        if distinct.len() != list.len() {
            self.report(
                "names",
                at,
                "two runs have the same name; each names its own CSV".to_owned(),
            );
        }
        list.clone()
    }

    /// The design's parameter values (the spec's, with `[params]` applied) and the
    /// simulated plant's (those, with `[truth]` applied).
    pub fn parameters(
        &mut self,
        tapes: &Tapes,
        overrides: &BTreeMap<String, Spanned<f64>>,
        truth: &BTreeMap<String, Spanned<f64>>,
    ) -> (Vec<f64>, Vec<f64>) {
        let names = tapes.parameter_names();
        for (table, values) in [("params", overrides), ("truth", truth)] {
            for (name, value) in values {
                let key = format!("{table}.{name}");
                if !names.contains(name) {
                    let valid = if names.is_empty() {
                        "the spec has no parameters".to_owned()
                    } else {
                        format!("the spec's parameters are {}", quoted(names))
                    };
                    self.report(
                        &key,
                        Some(value.span().start),
                        format!("no parameter `{name}`; {valid}"),
                    );
                }
                self.finite(&key, value);
            }
        }
        let mut params = Vec::with_capacity(names.len());
        for (name, default) in names.iter().zip(tapes.parameter_defaults()) {
            let value = overrides.get(name).map(|v| *v.get_ref()).or(*default);
            if value.is_none() {
                self.report(
                    "params",
                    None,
                    format!("parameter `{name}` has no value in the spec; give it one in [params]"),
                );
            }
            params.push(value.unwrap_or(f64::NAN));
        }
        let simulated = names
            .iter()
            .zip(&params)
            .map(|(name, design)| truth.get(name).map_or(*design, |v| *v.get_ref()))
            .collect();
        (params, simulated)
    }

    /// The actuator's constants, checked by the runtime's own model (with the spec's gamma).
    pub fn actuator(
        &mut self,
        raw: &Spanned<RawActuator>,
        gamma: f64,
    ) -> Option<(ActuatorParams, Actuator)> {
        let a = raw.get_ref();
        let params = ActuatorParams {
            u_min: a.u_min,
            u_max: a.u_max,
            p1: a.p1,
            p2: a.p2,
        };
        match rules::actuator(params, gamma) {
            Ok(model) => Some((params, model)),
            Err(message) => {
                self.report("actuator", Some(raw.span().start), message);
                None
            }
        }
    }

    /// A signal, checked: finite values, a positive duration, nesting and sizes within
    /// their limits. A smooth step is made C^(n+1), as smooth as the law needs.
    pub fn signal(
        &mut self,
        key: &str,
        raw: &Spanned<RawSignal>,
        n: usize,
        depth: usize,
    ) -> Option<Signal> {
        let at = raw.span().start;
        self.signal_at(key, raw.get_ref(), at, n, depth)
    }

    pub(super) fn signal_at(
        &mut self,
        key: &str,
        raw: &RawSignal,
        at: usize,
        n: usize,
        depth: usize,
    ) -> Option<Signal> {
        let RawSignal::Sum { terms } = raw else {
            return match raw.checked(n) {
                Ok(signal) => Some(signal),
                Err(message) => {
                    self.report(key, Some(at), message);
                    None
                }
            };
        };
        if depth + 1 >= MAX_SIGNAL_DEPTH {
            self.report(
                key,
                Some(at),
                format!("sums are nested more than {MAX_SIGNAL_DEPTH} deep, the limit"),
            );
            return None;
        }
        if terms.is_empty() || terms.len() > MAX_SIGNAL_TERMS {
            self.report(
                key,
                Some(at),
                format!(
                    "a sum takes 1 to {MAX_SIGNAL_TERMS} terms; {} given",
                    terms.len()
                ),
            );
            return None;
        }
        // Every term is checked, so one pass reports every bad one.
        let checked: Vec<Option<Signal>> = terms
            .iter()
            .enumerate()
            .map(|(i, term)| self.signal_at(&format!("{key}.terms[{i}]"), term, at, n, depth + 1))
            .collect();
        checked
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .map(Signal::Sum)
    }

    /// The `[run]` table: the horizon, the semantics with what it needs, the tolerances.
    pub fn run(&mut self, raw: &Spanned<RawRun>) -> Option<RunSettings> {
        let at = Some(raw.span().start);
        let r = raw.get_ref();
        let before = self.problems.len();
        if !(r.t_end.is_finite() && r.t_end > 0.0) {
            self.report(
                "run.t_end",
                at,
                format!("t_end = {} must be a finite number > 0", r.t_end),
            );
        }
        for (key, value) in [("run.ts", r.ts), ("run.xi", r.xi)] {
            if let Some(v) = value {
                self.check(key, at, rules::positive(v));
            }
        }
        let tolerances = self.tolerances(r, at);
        if let Some(every) = r.record_every
            && !(1..=MAX_RECORD_EVERY).contains(&every)
        {
            self.report(
                "run.record_every",
                at,
                format!("record_every = {every} must be 1 to {MAX_RECORD_EVERY}: the trace keeps one sample in every this many"),
            );
        }
        let settings = RunSettings {
            tolerances,
            // Checked above: at most MAX_RECORD_EVERY, which fits.
            record_every: r
                .record_every
                .map_or(DEFAULT_RECORD_EVERY, |every| every as usize),
            t_end: r.t_end,
            semantics: r.semantics,
            sampling: r.ts.zip(r.xi).map(|(period, xi)| Sampling { period, xi }),
            actuator: match r.actuator {
                None | Some(RawActuatorSemantics::Physical) => ActuatorSemantics::Physical,
                Some(RawActuatorSemantics::Filter) => ActuatorSemantics::Filter,
            },
        };
        if self.problems.len() > before {
            return None;
        }
        if r.ts.is_some() != r.xi.is_some() {
            self.report(
                "run",
                at,
                "give both ts and xi, or neither (they are the sampled controller's)".to_owned(),
            );
            return None;
        }
        let sampling = rules::sampling(&settings);
        self.check("run", at, sampling.clone());
        sampling.ok().map(|()| settings)
    }

    /// The integrator's tolerances: the runtime's defaults unless `[run]` sets `rtol` or
    /// `atol`, each checked by the runtime.
    fn tolerances(&mut self, r: &RawRun, at: Option<usize>) -> Tolerances {
        let defaults = Tolerances::default();
        let tolerances = Tolerances {
            rtol: r.rtol.unwrap_or(defaults.rtol),
            atol: r.atol.unwrap_or(defaults.atol),
            ..defaults
        };
        if let Err(IntegrationError::InvalidTolerance {
            name,
            value,
            requirement,
        }) = tolerances.validate()
        {
            self.report(
                &format!("run.{name}"),
                at,
                format!("{value} is out of range; it must satisfy {requirement}"),
            );
        }
        tolerances
    }
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
