//! A sweep's metrics of a candidate: each output's and each input's worst case over its
//! runs, and their worst over the channels, which the objective and the constraints read.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One output's figures: its error integrals, final error, settling time and, where the
/// barrier law bounds it, its smallest margin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutputMetrics {
    pub iae: f64,
    pub ise: f64,
    pub err_final: f64,
    pub settling_time: f64,
    pub min_output_margin: Option<f64>,
}

/// One input's figures: its largest |u_c|, whether u stayed inside its bounds, and its
/// clamped samples (sampled runs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InputMetrics {
    pub peak_uc: f64,
    pub u_within_bounds: bool,
    pub clamps: Option<u64>,
}

impl OutputMetrics {
    /// The worse of two, figure by figure: the larger errors and settling time, the
    /// smaller margin.
    pub fn worse(self, other: OutputMetrics) -> OutputMetrics {
        OutputMetrics {
            iae: self.iae.max(other.iae),
            ise: self.ise.max(other.ise),
            err_final: self.err_final.max(other.err_final),
            settling_time: self.settling_time.max(other.settling_time),
            min_output_margin: either(self.min_output_margin, other.min_output_margin, f64::min),
        }
    }
}

impl InputMetrics {
    /// The worse of two: the larger |u_c| and clamp count, inside only if both were.
    pub fn worse(self, other: InputMetrics) -> InputMetrics {
        InputMetrics {
            peak_uc: self.peak_uc.max(other.peak_uc),
            u_within_bounds: self.u_within_bounds && other.u_within_bounds,
            clamps: either(self.clamps, other.clamps, u64::max),
        }
    }
}

/// Both combined where both are there, else the one that is.
fn either<T>(a: Option<T>, b: Option<T>, combine: fn(T, T) -> T) -> Option<T> {
    match (a, b) {
        (Some(a), Some(b)) => Some(combine(a, b)),
        (a, b) => a.or(b),
    }
}

/// The worst case of a candidate's runs: the worst over its outputs and inputs, and for a
/// block plant each output's and each input's own, by name (worst over the runs too).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub iae: f64,
    pub ise: f64,
    pub err_final: f64,
    pub peak_uc: f64,
    pub settling_time: f64,
    pub u_within_bounds: bool,
    pub min_output_margin: Option<f64>,
    pub clamps: Option<u64>,
    /// A block plant's outputs, each its own figures; absent for one input.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<BTreeMap<String, OutputMetrics>>,
    /// A block plant's inputs, each its own figures; absent for one input.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<BTreeMap<String, InputMetrics>>,
}

impl Metrics {
    /// A single-input run's: its one output's and one input's figures.
    pub fn single(output: OutputMetrics, input: InputMetrics) -> Metrics {
        Metrics::of_worst(output, input, None, None)
    }

    /// A block run's: the worst over its channels, and each channel's by name.
    pub fn channels(
        outputs: BTreeMap<String, OutputMetrics>,
        inputs: BTreeMap<String, InputMetrics>,
    ) -> Metrics {
        let output = (outputs.values().copied())
            .reduce(OutputMetrics::worse)
            .unwrap_or_default();
        let input = (inputs.values().copied())
            .reduce(InputMetrics::worse)
            .unwrap_or(InputMetrics {
                u_within_bounds: true,
                ..InputMetrics::default()
            });
        Metrics::of_worst(output, input, Some(outputs), Some(inputs))
    }

    fn of_worst(
        output: OutputMetrics,
        input: InputMetrics,
        outputs: Option<BTreeMap<String, OutputMetrics>>,
        inputs: Option<BTreeMap<String, InputMetrics>>,
    ) -> Metrics {
        Metrics {
            iae: output.iae,
            ise: output.ise,
            err_final: output.err_final,
            settling_time: output.settling_time,
            min_output_margin: output.min_output_margin,
            peak_uc: input.peak_uc,
            u_within_bounds: input.u_within_bounds,
            clamps: input.clamps,
            outputs,
            inputs,
        }
    }

    /// The worst over the channels, as one output's figures.
    fn output(&self) -> OutputMetrics {
        OutputMetrics {
            iae: self.iae,
            ise: self.ise,
            err_final: self.err_final,
            settling_time: self.settling_time,
            min_output_margin: self.min_output_margin,
        }
    }

    /// The worst over the inputs, as one input's figures.
    fn input(&self) -> InputMetrics {
        InputMetrics {
            peak_uc: self.peak_uc,
            u_within_bounds: self.u_within_bounds,
            clamps: self.clamps,
        }
    }

    /// The worse of two runs or cases, figure by figure and channel by channel.
    pub fn worse(self, other: Metrics) -> Metrics {
        let output = self.output().worse(other.output());
        let input = self.input().worse(other.input());
        let outputs = merged(self.outputs, other.outputs, OutputMetrics::worse);
        let inputs = merged(self.inputs, other.inputs, InputMetrics::worse);
        Metrics::of_worst(output, input, outputs, inputs)
    }
}

/// Two runs' channels merged, each channel the worse of its two.
fn merged<T: Copy>(
    a: Option<BTreeMap<String, T>>,
    b: Option<BTreeMap<String, T>>,
    worse: fn(T, T) -> T,
) -> Option<BTreeMap<String, T>> {
    match (a, b) {
        (Some(mut a), Some(b)) => {
            for (name, theirs) in b {
                let merged = match a.get(&name) {
                    Some(&ours) => worse(ours, theirs),
                    None => theirs,
                };
                a.insert(name, merged);
            }
            Some(a)
        }
        (a, b) => a.or(b),
    }
}
