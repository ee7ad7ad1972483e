//! `sinscal._sinscal`: the Rust half of the Python package. It converts
//! numpy arrays to samples once, calls the library with the GIL released,
//! and hands files' structures back as the library's own JSON so that the
//! Python side sees exactly what `calibration.json` holds. The argument
//! coercion (paths, DataFrames, defaults) lives in `sinscal/__init__.py`.
//!
//! `errors` (what Python raises), `classes` (`Plan`, `Unit`), `samples`
//! (the `imu` argument: a log file or numpy arrays), `pipeline` (simulate,
//! calibrate, analyze, design, navigate, noise), `files` (calibration
//! files, apply, export, read_log, parameters).

use pyo3::prelude::*;

mod classes;
mod errors;
mod files;
mod pipeline;
mod samples;

#[pymodule]
fn _sinscal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TOOL", sinscal::TOOL)?;
    m.add("SinscalError", m.py().get_type::<errors::SinscalError>())?;
    m.add_function(wrap_pyfunction!(files::implausible, m)?)?;
    m.add_class::<classes::PyPlan>()?;
    m.add_class::<classes::PyUnit>()?;
    m.add_function(wrap_pyfunction!(pipeline::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::analyze, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::navigate, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::noise, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::design, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(files::parse_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(files::apply, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(files::parameters, m)?)?;
    m.add_function(wrap_pyfunction!(files::export, m)?)?;
    Ok(())
}
