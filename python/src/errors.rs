//! The errors Python sees: the library's as `SinscalError` (a
//! `ValueError`) with their causes, bad arguments as `ValueError`.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _sinscal,
    SinscalError,
    PyValueError,
    "An error reported by the sinscal library (bad file, plan, prior, or a calibration that failed); the message names the file, line and field."
);

/// The library's error with its causes, as anyhow's `{:#}` would print it.
pub(crate) fn lib_err(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let t = s.to_string();
        if !msg.contains(&t) {
            msg.push_str(": ");
            msg.push_str(&t);
        }
        src = s.source();
    }
    SinscalError::new_err(msg)
}

pub(crate) fn value_err(msg: String) -> PyErr {
    PyValueError::new_err(msg)
}

/// Errors of the GIL-free part, kept as text until the GIL is back.
pub(crate) type Failure = Box<dyn std::error::Error + Send + Sync>;

pub(crate) fn fail(e: Failure) -> PyErr {
    lib_err(&*e)
}
