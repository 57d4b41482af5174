//! `NativeScenario`: a scenario read and validated, its knobs, its closed-loop runs, and the
//! sweeps and tuning of its `[explore]` table, its certification; and the merge of shard
//! directories.

use crate::errors::{Error, library_error, scenario_error};
use crate::work::{detached, interruptible};
use backstep_studio::{
    CertificateFile, CertifyTable, Error as LibraryError, Explore, MergeOptions, Progress, Row,
    Scenario, Semantics, Shard, Silent, SweepOptions, Sweepable, Terminal, TuneOptions, Work,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::PathBuf;

/// A validated scenario, its design compiled.
#[pyclass(module = "backstep._native", frozen)]
pub struct NativeScenario {
    scenario: Scenario,
}

/// A serde value as Python objects (dicts, lists, floats), by way of a JSON value so that
/// what a file would hold as `null` (a NaN, say) is `None` here too.
pub(crate) fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(value)
        .map_err(|e| Error::new_err(format!("internal error: a value as data: {e}")))?;
    Ok(pythonize::pythonize(py, &value)?)
}

/// Rows as a list of dicts, each as `results.jsonl` holds it.
fn rows_to_python<'py>(py: Python<'py>, rows: &[Row]) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for row in rows {
        list.append(to_python(py, row)?)?;
    }
    Ok(list)
}

/// Reads a semantics by the one rule (`Semantics::from_name`).
pub(crate) fn semantics_of(name: &str) -> PyResult<Semantics> {
    Semantics::from_name(name).ok_or_else(|| {
        Error::new_err(format!(
            "semantics `{name}`: give \"continuous\" or \"sampled\""
        ))
    })
}

/// The progress bars on standard error when asked for, else none.
pub(crate) fn progress_of(shown: bool) -> Box<dyn Progress> {
    if shown {
        Box::new(Terminal::new())
    } else {
        Box::new(Silent)
    }
}

impl NativeScenario {
    /// The class around a scenario read by the dispatching reader.
    pub(crate) fn of(scenario: Scenario) -> NativeScenario {
        NativeScenario { scenario }
    }
}

#[pymethods]
impl NativeScenario {
    /// Reads, validates and designs a scenario file.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<NativeScenario> {
        let scenario = detached(py, || Scenario::load(&path))?.map_err(|e| scenario_error(&e))?;
        Ok(NativeScenario { scenario })
    }

    /// Validates and designs a scenario from its text; `path` names it in messages and
    /// anchors a relative `spec` path.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: String, path: PathBuf) -> PyResult<NativeScenario> {
        let scenario =
            detached(py, || Scenario::from_toml(&text, &path))?.map_err(|e| scenario_error(&e))?;
        Ok(NativeScenario { scenario })
    }

    /// The scenario with knobs set by their `[explore.vary]` names, revalidated.
    fn with_values(&self, values: Vec<(String, f64)>) -> PyResult<NativeScenario> {
        let scenario = self
            .scenario
            .with_named_knobs(&values)
            .map_err(|e| scenario_error(&e))?;
        Ok(NativeScenario { scenario })
    }

    /// The scenario with its `[run]` semantics replaced, checked as `--semantics` is.
    fn with_semantics(&self, semantics: &str) -> PyResult<NativeScenario> {
        let scenario = self
            .scenario
            .clone()
            .with_semantics(semantics_of(semantics)?)
            .map_err(|e| scenario_error(&e))?;
        Ok(NativeScenario { scenario })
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

    #[getter]
    fn order(&self) -> usize {
        self.scenario.order()
    }

    /// The state names, the output first.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.scenario.tapes().state_names().to_vec()
    }

    #[getter]
    fn law(&self) -> &'static str {
        self.scenario.law().name()
    }

    #[getter]
    fn semantics(&self) -> &'static str {
        self.scenario.run().semantics.name()
    }

    /// Every knob with its value, in the order messages list them.
    #[getter]
    fn knobs(&self) -> Vec<(String, f64)> {
        knobs_of(&self.scenario)
    }

    /// The initial states by name.
    #[getter]
    fn initial_states(&self) -> Vec<(String, Vec<f64>)> {
        self.scenario.runs().to_vec()
    }

    /// How many candidates the `[explore]` table's sampling makes.
    fn candidate_count(&self) -> PyResult<usize> {
        candidate_count_of(&self.scenario)
    }

    /// Exports the sampled controller (or the plant) as an FMU at `path`: FMI `fmi` (2 or
    /// 3); its file list. Refusals raise `ScenarioError` (the scenario's), `OSError` (the file).
    #[pyo3(signature = (path, fmi = 2, plant = false, sources_only = false))]
    fn export_fmu(
        &self,
        py: Python<'_>,
        path: PathBuf,
        fmi: u32,
        plant: bool,
        sources_only: bool,
    ) -> PyResult<Vec<String>> {
        let options = backstep_fmu::FmuOptions::from_flags(fmi, plant, sources_only)
            .map_err(|e| Error::new_err(e.to_string()))?;
        let shown = self.scenario.path().display().to_string();
        let exported = detached(py, || {
            backstep_fmu::export_fmu(&self.scenario, &options, &path)
        })?;
        match exported {
            Ok(exported) => Ok(exported.files),
            Err(error @ backstep_fmu::FmuError::Io { .. }) => {
                Err(pyo3::exceptions::PyOSError::new_err(error.to_string()))
            }
            Err(error) => Err(crate::errors::ScenarioError::new_err(format!(
                "{shown}: {error}"
            ))),
        }
    }

    /// Runs every initial state: `(summary, runs)`, the summary as `summary.json` holds it
    /// and each run as `(name, x0, [(column, array)])` in the CSV's columns.
    #[pyo3(signature = (progress = false))]
    fn simulate<'py>(&self, py: Python<'py>, progress: bool) -> PyResult<Bound<'py, PyAny>> {
        let simulation = interruptible(py, |_| {
            backstep_studio::simulate(&self.scenario, progress_of(progress).as_ref())
        })?
        .map_err(|e| scenario_error(&e))?;
        let summary = to_python(py, &backstep_studio::summary(&self.scenario, &simulation))?;
        let runs = PyList::empty(py);
        for run in &simulation.runs {
            let trace = &run.run.trace;
            let columns = PyList::empty(py);
            for column in trace.columns() {
                let values: Vec<f64> = trace.records.iter().map(|r| column.field.of(r)).collect();
                columns.append((column.name, PyArray1::from_vec(py, values)))?;
            }
            runs.append((run.name.clone(), run.x0.clone(), columns))?;
        }
        Ok((summary, runs).into_pyobject(py)?.into_any())
    }

    /// Certifies the law over the `[certify]` box: the certificate as `certificate.json`
    /// holds it (with its invariant set); with `out`, writes what `backstep certify` writes,
    /// its figures in the plane `plane` (two coordinates as "x1,x2"; the first two states by
    /// default).
    #[pyo3(signature = (out = None, plane = None, progress = false))]
    fn certify<'py>(
        &self,
        py: Python<'py>,
        out: Option<PathBuf>,
        plane: Option<String>,
        progress: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let table = CertifyTable::from_scenario(&self.scenario).map_err(|e| scenario_error(&e))?;
        let plane = backstep_studio::plane(&self.scenario, plane.as_deref())
            .map_err(|e| library_error(py, e))?;
        let outcome = interruptible(py, |cancel| {
            let progress = progress_of(progress);
            let outcome = backstep_studio::certify_scenario(
                &self.scenario,
                &table,
                progress.as_ref(),
                Some(&cancel),
            )?;
            if let Some(out) = &out {
                backstep_studio::write_certificate(out, &self.scenario, &table, &outcome, plane)?;
            }
            Ok::<_, LibraryError>(outcome)
        })?
        .map_err(|e| library_error(py, e))?;
        let file = CertificateFile {
            scenario: self.scenario.stem(),
            certificate: &outcome.certificate,
        };
        to_python(py, &file)
    }

    /// Sweeps the `[explore]` table: the rows of shard `shard` (all of them by default), as
    /// `results.jsonl` holds them; with `out`, writes what `backstep explore` writes.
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

    /// Tunes the design with Nelder–Mead over the `[explore]` table's knobs: the rows of
    /// every evaluation; with `out`, writes what `backstep tune` writes.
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
}

/// How a sweep from Python runs: `explore`'s arguments.
pub(crate) struct SweepSettings {
    pub jobs: Option<usize>,
    pub shard: Option<(usize, usize)>,
    pub out: Option<PathBuf>,
    pub resume: bool,
    pub progress: bool,
}

/// A sweep of either kind of scenario, as `explore` runs it: the rows, Ctrl-C stopping it.
pub(crate) fn explore_rows<'py>(
    py: Python<'py>,
    scenario: &impl Sweepable,
    settings: SweepSettings,
) -> PyResult<Bound<'py, PyList>> {
    let shard = match settings.shard {
        None => Shard::WHOLE,
        Some((k, n)) => Shard::new(k, n).map_err(|e| library_error(py, e))?,
    };
    let explore = Explore::from_scenario(scenario).map_err(|e| scenario_error(&e))?;
    let rows = interruptible(py, |cancel| {
        let progress = progress_of(settings.progress);
        let work = Work {
            jobs: settings.jobs,
            progress: progress.as_ref(),
            cancel: Some(&cancel),
        };
        match settings.out {
            Some(out) => backstep_studio::sweep(
                scenario,
                &explore,
                &SweepOptions {
                    out,
                    shard,
                    resume: settings.resume,
                    work,
                },
            ),
            None => backstep_studio::sweep_rows(scenario, &explore, shard, &work),
        }
    })?
    .map_err(|e| library_error(py, e))?;
    rows_to_python(py, &rows)
}

/// A tuning run of either kind of scenario, as `tune` runs it: the rows of every evaluation.
pub(crate) fn tune_rows<'py>(
    py: Python<'py>,
    scenario: &impl Sweepable,
    budget: usize,
    out: Option<PathBuf>,
    progress: bool,
) -> PyResult<Bound<'py, PyList>> {
    let explore = Explore::for_tuning(scenario).map_err(|e| scenario_error(&e))?;
    let rows = interruptible(py, |cancel| {
        let progress = progress_of(progress);
        backstep_studio::tune(
            scenario,
            &explore,
            &TuneOptions {
                budget,
                out,
                progress: progress.as_ref(),
                cancel: Some(&cancel),
            },
        )
    })?
    .map_err(|e| library_error(py, e))?;
    rows_to_python(py, &rows)
}

/// Every knob of either kind of scenario with its value, in the order messages list them.
pub(crate) fn knobs_of(scenario: &impl Sweepable) -> Vec<(String, f64)> {
    (scenario.knobs().into_iter())
        .map(|k| (scenario.knob_name(k), scenario.knob_value(k)))
        .collect()
}

/// How many candidates the `[explore]` table's sampling makes.
pub(crate) fn candidate_count_of(scenario: &impl Sweepable) -> PyResult<usize> {
    let explore = Explore::from_scenario(scenario).map_err(|e| scenario_error(&e))?;
    Ok(explore.candidates().len())
}

/// Joins shard directories as `backstep explore merge` does: the merged rows; with `out`,
/// the merged sweep written there.
#[pyfunction]
#[pyo3(signature = (dirs, out = None, allow_partial = false))]
pub fn merge_dirs<'py>(
    py: Python<'py>,
    dirs: Vec<PathBuf>,
    out: Option<PathBuf>,
    allow_partial: bool,
) -> PyResult<Bound<'py, PyList>> {
    let options = MergeOptions { out, allow_partial };
    let merged = detached(py, || backstep_studio::merge(&dirs, &options))?;
    let merged = merged.map_err(|e: LibraryError| library_error(py, e))?;
    rows_to_python(py, &merged.rows)
}
