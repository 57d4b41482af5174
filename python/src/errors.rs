//! The Python exceptions: `Error` (a `ValueError`) and its subclasses, one per kind of bad
//! input, each with the message the CLI prints (a setting named as the Python API names it).

use backstep_studio::{Error as LibraryError, ScenarioError as LibraryScenarioError};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

pyo3::create_exception!(
    backstep,
    Error,
    PyValueError,
    "Every error of backstep's: bad input, named by its file, key and line where it has them."
);
pyo3::create_exception!(
    backstep,
    SpecError,
    Error,
    "A spec that does not design: every message, as `backstep expand` prints them."
);
pyo3::create_exception!(
    backstep,
    ScenarioError,
    Error,
    "A scenario that does not validate, or a run its values cannot carry out."
);
pyo3::create_exception!(
    backstep,
    DomainError,
    Error,
    "Points outside the law's domain; `.points` lists every bad index with its reason."
);

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("DomainError", py.get_type::<DomainError>())?;
    Ok(())
}

/// A spec's design errors, one message per line.
pub fn spec_error(lines: &[String]) -> PyErr {
    SpecError::new_err(lines.join("\n"))
}

/// A scenario's errors, one message per line.
pub fn scenario_error(error: &LibraryScenarioError) -> PyErr {
    ScenarioError::new_err(error.messages.join("\n"))
}

/// A `DomainError` with its message and `.points`, a list of `(index, reason)`.
pub fn domain_error(py: Python<'_>, message: String, points: Vec<(usize, String)>) -> PyErr {
    let error = DomainError::new_err(message);
    let attached = PyList::new(py, points).and_then(|list| error.value(py).setattr("points", list));
    match attached {
        Ok(()) => error,
        Err(failure) => failure,
    }
}

/// The Python exception for an error of the workflows' library.
pub fn library_error(py: Python<'_>, error: LibraryError) -> PyErr {
    let message = error.to_string();
    match error {
        LibraryError::Spec { messages } => SpecError::new_err(messages.join("\n")),
        LibraryError::Scenario(e) => scenario_error(&e),
        LibraryError::Simulation(_) => ScenarioError::new_err(message),
        LibraryError::Domain { points, .. } => domain_error(py, message, points),
        LibraryError::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
        LibraryError::Io { .. } => PyOSError::new_err(message),
        _ => Error::new_err(message),
    }
}
