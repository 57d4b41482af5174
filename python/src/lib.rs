//! `backstep._native`: the PyO3 layer under the Python package `backstep`.
//!
//! Thin by design, as pydantic-core's is: every class and function here calls the crates'
//! library APIs (the compiler, the evaluator, the workflows of `backstep-studio`) directly, on a worker
//! thread with the design stack and without the GIL, and converts the answer. Broadcasting,
//! reshaping and the Pythonic surface live in `backstep/__init__.py`; the errors are the
//! classes of `errors.rs`, each a `ValueError`.

use pyo3::prelude::*;

mod block;
mod design;
mod errors;
mod scenario;
mod work;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_DYNAMIC_ORDER", backstep_eval::MAX_DYNAMIC_ORDER)?;
    errors::register(m)?;
    m.add_class::<design::NativeDesign>()?;
    m.add_class::<scenario::NativeScenario>()?;
    m.add_class::<block::NativeBlockScenario>()?;
    m.add_function(wrap_pyfunction!(block::scenario_from_file, m)?)?;
    m.add_function(wrap_pyfunction!(block::scenario_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::merge_dirs, m)?)?;
    m.add_function(wrap_pyfunction!(design::domain_message, m)?)?;
    m.add_function(wrap_pyfunction!(design::law_name, m)?)?;
    Ok(())
}
