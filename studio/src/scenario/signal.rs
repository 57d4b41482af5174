//! A scenario's signals of time (the reference, the output bounds): the kinds a file may
//! write, each checked where it is read, with every derivative at a point and over an
//! interval of time.

use super::MAX_SIGNAL_TERMS;
use backstep_certify::{TimeSignal, enclose_polynomial};
use backstep_eval::Enclosure;
use backstep_runtime::reference::polynomial_derivative;
use backstep_runtime::{Constant, Reference, Sinusoid, SmoothStep};
use serde::Deserialize;

/// A signal of time with every derivative: a reference or an output bound.
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    Constant(Constant),
    Sinusoid(Sinusoid),
    /// Coefficients in ascending powers of t.
    Polynomial(Vec<f64>),
    SmoothStep(SmoothStep),
    Sum(Vec<Signal>),
}

impl Reference for Signal {
    fn derivative(&self, t: f64, k: usize) -> f64 {
        match self {
            Signal::Constant(c) => c.derivative(t, k),
            Signal::Sinusoid(s) => s.derivative(t, k),
            Signal::Polynomial(coefficients) => polynomial_derivative(coefficients, t, k),
            Signal::SmoothStep(s) => s.derivative(t, k),
            // Depth is at most MAX_SIGNAL_DEPTH, checked where the signal is read.
            Signal::Sum(terms) => terms.iter().map(|term| term.derivative(t, k)).sum(),
        }
    }

    /// Each kind's own jet (a sinusoid's from one sin and cos), the same bits as
    /// [`Reference::derivative`] order by order; a sum's order by order.
    fn fill_jet(&self, t: f64, jet: &mut [f64]) {
        match self {
            Signal::Constant(c) => c.fill_jet(t, jet),
            Signal::Sinusoid(s) => s.fill_jet(t, jet),
            Signal::SmoothStep(s) => s.fill_jet(t, jet),
            Signal::Polynomial(_) | Signal::Sum(_) => {
                for (k, slot) in jet.iter_mut().enumerate() {
                    *slot = self.derivative(t, k);
                }
            }
        }
    }
}

impl TimeSignal for Signal {
    fn enclose(&self, t: Enclosure, k: usize) -> Enclosure {
        match self {
            Signal::Constant(c) => c.enclose(t, k),
            Signal::Sinusoid(s) => s.enclose(t, k),
            Signal::Polynomial(coefficients) => enclose_polynomial(coefficients, t, k),
            Signal::SmoothStep(s) => s.enclose(t, k),
            Signal::Sum(terms) => terms
                .iter()
                .map(|term| term.enclose(t, k))
                .fold(Enclosure::point(0.0), |sum, e| sum + e),
        }
    }
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(super) enum RawSignal {
    Constant {
        value: f64,
    },
    Sinusoid {
        #[serde(default)]
        offset: f64,
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
    },
    Polynomial {
        coefficients: Vec<f64>,
    },
    SmoothStep {
        from: f64,
        to: f64,
        start: f64,
        duration: f64,
    },
    Sum {
        terms: Vec<RawSignal>,
    },
}

impl RawSignal {
    /// A signal of one kind, its values checked; the message says what is wrong. A sum's
    /// terms are signals of their own, which `Checker::signal_at` reads one by one.
    pub(super) fn checked(&self, n: usize) -> Result<Signal, String> {
        let finite = |values: &[f64], names: &str| {
            if values.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(format!("{names} must be finite numbers"))
            }
        };
        match *self {
            RawSignal::Constant { value } => {
                if !value.is_finite() {
                    return Err(format!("value = {value} is not a finite number"));
                }
                Ok(Signal::Constant(Constant(value)))
            }
            RawSignal::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
            } => {
                finite(
                    &[offset, amplitude, frequency, phase],
                    "offset, amplitude, frequency and phase",
                )?;
                Ok(Signal::Sinusoid(Sinusoid {
                    offset,
                    amplitude,
                    frequency,
                    phase,
                }))
            }
            RawSignal::Polynomial { ref coefficients } => {
                if coefficients.is_empty() || coefficients.len() > MAX_SIGNAL_TERMS {
                    return Err(format!(
                        "a polynomial takes 1 to {MAX_SIGNAL_TERMS} coefficients, in ascending powers of t; {} given",
                        coefficients.len()
                    ));
                }
                if !coefficients.iter().all(|v| v.is_finite()) {
                    return Err("every coefficient must be a finite number".to_owned());
                }
                Ok(Signal::Polynomial(coefficients.clone()))
            }
            RawSignal::SmoothStep {
                from,
                to,
                start,
                duration,
            } => {
                finite(&[from, to, start, duration], "from, to, start and duration")?;
                if duration <= 0.0 {
                    return Err(format!("duration = {duration} must be > 0"));
                }
                Ok(Signal::SmoothStep(SmoothStep {
                    from,
                    to,
                    start,
                    duration,
                    smoothness: (n + 1) as u32,
                }))
            }
            RawSignal::Sum { .. } => Err("a sum is read term by term".to_owned()),
        }
    }
}
