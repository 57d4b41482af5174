//! `NativeBlockScenario`: a block plant's scenario (several inputs) read and validated, and
//! its closed-loop runs and its sweeps; the workflows not built for it (certify, the FMU)
//! refuse it in the Python layer.

use crate::errors::scenario_error;
use crate::scenario::{
    SweepSettings, candidate_count_of, explore_rows, knobs_of, progress_of, semantics_of,
    to_python, tune_rows,
};
use crate::work::{detached, interruptible};
use backstep_studio::{AnyScenario, BlockScenario, Sweepable};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::PathBuf;

/// A validated block scenario, its design compiled.
#[pyclass(module = "backstep._native", frozen)]
pub struct NativeBlockScenario {
    scenario: BlockScenario,
}

/// Reads a scenario file of either kind: a `NativeScenario` or a `NativeBlockScenario`.
#[pyfunction]
pub fn scenario_from_file(py: Python<'_>, path: PathBuf) -> PyResult<Py<PyAny>> {
    let loaded = detached(py, || AnyScenario::load(&path))?.map_err(|e| scenario_error(&e))?;
    native_of(py, loaded)
}

/// Reads a scenario's text of either kind; `path` names it and anchors its `spec`.
#[pyfunction]
pub fn scenario_from_toml(py: Python<'_>, text: String, path: PathBuf) -> PyResult<Py<PyAny>> {
    let loaded = detached(py, || {
        AnyScenario::from_toml_for(&text, &path, backstep_studio::Purpose::Run)
    })?
    .map_err(|e| scenario_error(&e))?;
    native_of(py, loaded)
}

fn native_of(py: Python<'_>, loaded: AnyScenario) -> PyResult<Py<PyAny>> {
    Ok(match loaded {
        AnyScenario::Single(scenario) => {
            Bound::new(py, crate::scenario::NativeScenario::of(scenario))?
                .into_any()
                .unbind()
        }
        AnyScenario::Block(scenario) => Bound::new(py, NativeBlockScenario { scenario })?
            .into_any()
            .unbind(),
    })
}

#[pymethods]
impl NativeBlockScenario {
    /// The scenario with its `[run]` semantics replaced, checked as `--semantics` is.
    fn with_semantics(&self, semantics: &str) -> PyResult<NativeBlockScenario> {
        let scenario = (self.scenario.clone())
            .with_semantics(semantics_of(semantics)?)
            .map_err(|e| scenario_error(&e))?;
        Ok(NativeBlockScenario { scenario })
    }

    #[getter]
    fn path(&self) -> PathBuf {
        self.scenario.path().to_owned()
    }

    #[getter]
    fn spec_path(&self) -> PathBuf {
        self.scenario.spec_path().to_owned()
    }

    #[getter]
    fn text(&self) -> &str {
        self.scenario.text()
    }

    #[getter]
    fn name(&self) -> String {
        self.scenario.stem()
    }

    /// Every state, level by level.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.scenario.tapes().state_names().to_vec()
    }

    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.scenario.output_names().to_vec()
    }

    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.scenario.input_names().to_vec()
    }

    /// The number of states.
    #[getter]
    fn order(&self) -> usize {
        self.scenario.tapes().state_names().len()
    }

    #[getter]
    fn law(&self) -> &'static str {
        self.scenario.law().name()
    }

    #[getter]
    fn semantics(&self) -> &'static str {
        self.scenario.run().semantics.name()
    }

    #[getter]
    fn initial_states(&self) -> Vec<(String, Vec<f64>)> {
        self.scenario.runs().to_vec()
    }

    /// Runs every initial state: `(summary, runs)`, the summary as `summary.json` holds it
    /// and each run as `(name, x0, [(column, array)])` in the CSV's columns.
    #[pyo3(signature = (progress = false))]
    fn simulate<'py>(&self, py: Python<'py>, progress: bool) -> PyResult<Bound<'py, PyAny>> {
        let simulation = interruptible(py, |_| {
            backstep_studio::simulate_block(&self.scenario, progress_of(progress).as_ref())
        })?
        .map_err(|e| scenario_error(&e))?;
        let summary = to_python(
            py,
            &backstep_studio::block_summary(&self.scenario, &simulation),
        )?;
        let runs = PyList::empty(py);
        for run in &simulation.runs {
            let columns = PyList::empty(py);
            for (name, values) in backstep_studio::block_columns(&self.scenario, &run.run.records) {
                columns.append((name, PyArray1::from_vec(py, values)))?;
            }
            runs.append((run.name.clone(), run.x0.clone(), columns))?;
        }
        Ok((summary, runs).into_pyobject(py)?.into_any())
    }

    /// Every knob with its value, in the order messages list them.
    #[getter]
    fn knobs(&self) -> Vec<(String, f64)> {
        knobs_of(&self.scenario)
    }

    /// The scenario with knobs set by their `[explore.vary]` names, revalidated.
    fn with_values(&self, values: Vec<(String, f64)>) -> PyResult<NativeBlockScenario> {
        let scenario =
            Sweepable::with_named_knobs(&self.scenario, &values).map_err(|e| scenario_error(&e))?;
        Ok(NativeBlockScenario { scenario })
    }

    /// How many candidates the `[explore]` table's sampling makes.
    fn candidate_count(&self) -> PyResult<usize> {
        candidate_count_of(&self.scenario)
    }

    /// Sweeps the `[explore]` table, as `NativeScenario.explore` does.
    #[pyo3(signature = (jobs = None, shard = None, out = None, resume = false, progress = false))]
    fn explore<'py>(
        &self,
        py: Python<'py>,
        jobs: Option<usize>,
        shard: Option<(usize, usize)>,
        out: Option<PathBuf>,
        resume: bool,
        progress: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        let settings = SweepSettings {
            jobs,
            shard,
            out,
            resume,
            progress,
        };
        explore_rows(py, &self.scenario, settings)
    }

    /// Tunes the design with Nelder–Mead, as `NativeScenario.tune` does.
    #[pyo3(signature = (budget, out = None, progress = false))]
    fn tune<'py>(
        &self,
        py: Python<'py>,
        budget: usize,
        out: Option<PathBuf>,
        progress: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        tune_rows(py, &self.scenario, budget, out, progress)
    }

    fn __repr__(&self) -> String {
        format!("<NativeBlockScenario {}>", self.scenario.stem())
    }
}
