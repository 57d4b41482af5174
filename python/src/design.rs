//! `NativeDesign`: a spec designed, its facts, its generated code and counts, and its laws
//! evaluated over a batch of points on their tapes.

use crate::errors::{Error, domain_error, library_error, spec_error};
use crate::work::detached;
use backstep_design::{Design, LawKind, design_from_toml, expand_to_string};
use backstep_eval::{Batch, BatchError, BatchValues, Input, Tapes};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

/// A designed spec's tapes and facts. The `Design` itself holds the spec's syntax trees,
/// which may not cross threads, so it lives only on the worker thread of each call: made
/// again from the text where a call needs it (`expand`, `stats`), in milliseconds.
#[pyclass(module = "backstep._native", frozen)]
pub struct NativeDesign {
    tapes: Tapes,
    name: String,
    input: String,
    text: String,
    label: String,
}

/// Designs `text` on the calling thread, its errors as the lines `backstep expand` prints.
/// A block plant's (several inputs) is designed too: its laws evaluate in batches, and
/// `stats` refuses it as `backstep stats` does.
fn design(text: &str, label: &str) -> Result<Design, Vec<String>> {
    design_from_toml(text, label).map_err(|e| backstep_design::error_lines(&e))
}

/// A signal's place in a batch's rows: its name, its first column and its entries.
type Column = (&'static str, usize, usize);

/// Reads a law's name by the one rule (`LawKind::from_name`), as `eval`'s `--mode` does.
fn law_of(mode: &str) -> PyResult<LawKind> {
    LawKind::from_name(mode).ok_or_else(|| {
        Error::new_err(format!(
            "mode `{mode}`: give \"tracking\" or \"constrained\""
        ))
    })
}

/// A law's name as the library spells it (`tracking`, `constrained`), read by the one rule.
#[pyfunction]
pub fn law_name(mode: &str) -> PyResult<&'static str> {
    law_of(mode).map(LawKind::name)
}

/// The message of a batch's bad points, by their batch indices: `eval`'s wording, with what
/// Python does not get.
#[pyfunction]
pub fn domain_message(points: Vec<(String, String)>, total: usize) -> String {
    backstep_studio::domain_report(&points, total, "no values are returned").join("\n")
}

#[pymethods]
impl NativeDesign {
    /// Designs a spec from its TOML text; `label` names it in messages (its path, or how it
    /// was made).
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: String, label: String) -> PyResult<NativeDesign> {
        let designed = detached(py, || {
            design(&text, &label).map(|design| {
                let model = design.model();
                let facts = (model.name().to_string(), model.input().to_string());
                (Tapes::compile(&design), facts)
            })
        })?;
        let (tapes, (name, input)) = designed.map_err(|lines| spec_error(&lines))?;
        Ok(NativeDesign {
            tapes,
            name,
            input,
            text,
            label,
        })
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    #[getter]
    fn label(&self) -> &str {
        &self.label
    }

    #[getter]
    fn text(&self) -> &str {
        &self.text
    }

    /// The number of states (a block plant's levels times its inputs).
    #[getter]
    fn order(&self) -> usize {
        self.tapes.order()
    }

    /// The inputs' names (one for a single-input plant).
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.tapes.input_names().to_vec()
    }

    /// The sizes a batch's arrays are checked against, from the design's one shape:
    /// `states` (x's width), `inputs`, `jet` (y_d's, lo's and hi's), `gains` (k's),
    /// `unknowns` and `row` (the values of one point).
    #[getter]
    fn sizes(&self) -> Vec<(&'static str, usize)> {
        let shape = self.tapes.shape();
        vec![
            ("states", shape.states()),
            ("levels", shape.order()),
            ("inputs", shape.inputs()),
            ("jet", shape.jet()),
            ("gains", shape.gains()),
            ("unknowns", shape.unknowns()),
            ("row", shape.law_row()),
        ]
    }

    #[getter]
    fn states(&self) -> Vec<String> {
        self.tapes.state_names().to_vec()
    }

    #[getter]
    fn input(&self) -> &str {
        &self.input
    }

    /// The parameters, in the spec's order, with their values (`None` for one the spec
    /// leaves to the user).
    #[getter]
    fn params(&self) -> Vec<(String, Option<f64>)> {
        self.tapes
            .parameter_names()
            .iter()
            .cloned()
            .zip(self.tapes.parameter_defaults().iter().copied())
            .collect()
    }

    /// The spec's unknowns (its `unknown`), in the order of theta_hat; empty for a spec
    /// without, whose laws know their plant.
    #[getter]
    fn unknowns(&self) -> Vec<String> {
        self.tapes.unknown_names()
    }

    #[getter]
    fn gamma(&self) -> f64 {
        self.tapes.gamma()
    }

    #[getter]
    fn r(&self) -> u32 {
        self.tapes.barrier_order()
    }

    /// Compiles every law's native code now: the adaptive laws' are otherwise built at their
    /// first evaluation (the known laws' are built with the design).
    fn compile(&self, py: Python<'_>) -> PyResult<()> {
        detached(py, || self.tapes.compile_adaptive())
    }

    /// Whether the laws run as native code (else in the tape's interpreter).
    #[getter]
    fn native(&self) -> bool {
        self.tapes.evaluation() == backstep_eval::Evaluation::Native
    }

    /// The generated Rust, formatted, as `backstep expand` prints it.
    fn expand(&self, py: Python<'_>) -> PyResult<String> {
        detached(py, || {
            let design = design(&self.text, &self.label)?;
            expand_to_string(&design)
                .map_err(|e| vec![format!("internal error: formatting the code: {e}")])
        })?
        .map_err(|lines| Error::new_err(lines.join("\n")))
    }

    /// `backstep stats --json`'s object for this spec, as a dict.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let stats = detached(py, || {
            backstep_studio::measure_spec_text(&self.text, &self.label)
        })?
        .map_err(|e| library_error(py, e))?;
        let value = serde_json::to_value(&stats)
            .map_err(|e| Error::new_err(format!("internal error: the statistics: {e}")))?;
        Ok(pythonize::pythonize(py, &value)?)
    }

    /// Evaluates a law at `points` points given as flat, C-contiguous float64 arrays, in the
    /// order x, u, yd, k, p1, p2, u_min, u_max, lo, hi, delta, theta_hat, adaptation (the
    /// last two empty for a spec without unknowns), each a row per point or, where
    /// `shared` says so, one row for all (see `backstep_eval::Batch`). Returns the values,
    /// a row per point, and each signal's `(name, first column, entries)`. Every bad point
    /// is reported in one `DomainError`, and then nothing is returned.
    #[pyo3(signature = (mode, points, inputs, shared, params))]
    fn eval_batch<'py>(
        &self,
        py: Python<'py>,
        mode: &str,
        points: usize,
        inputs: Vec<PyReadonlyArray1<'py, f64>>,
        shared: Vec<bool>,
        params: Vec<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Vec<Column>)> {
        let law = law_of(mode)?;
        if inputs.len() != 13 || shared.len() != 13 {
            return Err(Error::new_err(format!(
                "internal error: eval_batch takes 13 inputs and 13 flags, not {} and {}",
                inputs.len(),
                shared.len()
            )));
        }
        let slices = inputs
            .iter()
            .map(|array| array.as_slice())
            .collect::<Result<Vec<&[f64]>, _>>()?;
        let input = |i: usize| Input {
            values: slices[i],
            shared: shared[i],
        };
        let batch = Batch {
            points,
            x: input(0),
            u: input(1),
            y_d: input(2),
            k: input(3),
            p1: input(4),
            p2: input(5),
            u_min: input(6),
            u_max: input(7),
            lo: input(8),
            hi: input(9),
            delta: input(10),
            theta_hat: input(11),
            adaptation: input(12),
        };
        // The values land in NumPy's memory: NumPy allocates a large array in huge pages,
        // where a fresh `Vec` of 10^6 rows spent a fifth of the batch in page faults.
        let width = self.tapes.batch_width();
        let len = points.checked_mul(width).ok_or_else(|| {
            Error::new_err(format!(
                "{points} points of {width} values do not fit in memory"
            ))
        })?;
        let array = PyArray1::<f64>::zeros(py, len, false);
        let mut out = array.readwrite();
        let out = out.as_slice_mut()?;
        let outcome = detached(py, || {
            self.tapes.evaluate_batch_into(law, &batch, &params, out)
        })?;
        outcome.map_err(|error| match error {
            BatchError::Points { points, total } => {
                let reasons: Vec<(usize, String)> = points
                    .into_iter()
                    .map(|(index, reason)| (index, reason.to_string()))
                    .collect();
                let message =
                    backstep_studio::domain_report(&reasons, total, "no values are returned")
                        .join("\n");
                domain_error(py, message, reasons)
            }
            other => Error::new_err(other.to_string()),
        })?;
        let columns = BatchValues::columns(self.tapes.shape()).collect();
        Ok((array, columns))
    }
}
