//! Calibration files and logs: read, parse and check a calibration,
//! compensate a log with it (`apply`), export it, read a log into arrays,
//! and the parameter lists of the term sets.

use std::path::PathBuf;

use pyo3::prelude::*;

use sinscal::calibration::export::CompensationExport;
use sinscal::calibration::file::CalibrationFile;
use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, TermSet};
use sinscal::io::{ImuSample, LogOptions};

use crate::classes::PyPlan;
use crate::errors::{fail, lib_err, value_err, Failure, SinscalError};
use crate::samples::{
    imu_arg, open_path, rate_dt, sample_arrays, timed, LogArgs, SimArrays, Source,
};

/// Reads and validates a calibration.json: its text as the library writes it.
#[pyfunction]
pub(crate) fn read_calibration(path: PathBuf) -> PyResult<String> {
    CalibrationFile::read(&path)
        .map(|f| f.to_json())
        .map_err(|e| lib_err(&e))
}

/// Validates calibration JSON text (e.g. a dict from `to_dict`).
#[pyfunction]
#[pyo3(signature = (text, name = "<dict>"))]
pub(crate) fn parse_calibration(text: &str, name: &str) -> PyResult<String> {
    CalibrationFile::from_json_str(text, name)
        .map(|f| f.to_json())
        .map_err(|e| lib_err(&e))
}

/// The error of a calibration that cannot be inverted, naming its file.
pub(crate) fn singular(name: &str, e: sinscal::calibration::SingularCompensation) -> PyErr {
    SinscalError::new_err(format!("{name}: cannot compensate with it: {e}"))
}

/// Compensates the log with a calibration (as `sinscal apply`):
/// (t, dtheta, dv, dt) of the error-free unit. A log file is read as the
/// command line reads it (`sample_rate_hz`, `format`, `log_spec`). With a
/// plan the size effect's ω̇ is the plan's nominal one (as `apply --plan`;
/// an untimed plan is timed on the log), else the 5 Hz tracked rate's.
// The Python keyword arguments, one by one.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (calibration_json, imu, name = "<calibration>", sample_rate_hz = None, format = None, log_spec = None, plan = None))]
pub(crate) fn apply<'py>(
    py: Python<'py>,
    calibration_json: &str,
    imu: &Bound<'py, PyAny>,
    name: &str,
    sample_rate_hz: Option<f64>,
    format: Option<String>,
    log_spec: Option<PathBuf>,
    plan: Option<PyRef<'py, PyPlan>>,
) -> PyResult<SimArrays<'py>> {
    let cal = CalibrationFile::from_json_str(calibration_json, name).map_err(|e| lib_err(&e))?;
    let mut comp = Compensator::try_new(InstrumentErrors::new(cal.estimates()))
        .map_err(|e| singular(name, e))?;
    let opts = LogOptions::with_nominal_dt(rate_dt(sample_rate_hz)?);
    let imu = imu_arg(imu)?;
    let src = imu.source(&LogArgs::new(format, log_spec))?;
    let plan = plan.map(|p| p.inner.clone());
    let out = py
        .allow_threads(move || -> Result<Vec<ImuSample>, Failure> {
            if let Some(plan) = plan {
                comp = comp.with_plan(&timed(&plan, &src, &opts)?);
            }
            match src {
                Source::Path(p, spec) => open_path(&p, &spec, &opts)?
                    .map(|s| s.map(|s| comp.apply(&s)).map_err(Failure::from))
                    .collect(),
                Source::Arrays(a) => Ok((0..a.len()).map(|i| comp.apply(&a.sample(i))).collect()),
            }
        })
        .map_err(fail)?;
    sample_arrays(py, &out)
}

/// Reads a log file of any format into arrays (t, dtheta, dv, dt), as
/// `sinscal convert` reads it (`sample_rate_hz`, `format`, `log_spec`).
#[pyfunction]
#[pyo3(signature = (path, sample_rate_hz = None, format = None, log_spec = None))]
pub(crate) fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    sample_rate_hz: Option<f64>,
    format: Option<String>,
    log_spec: Option<PathBuf>,
) -> PyResult<SimArrays<'py>> {
    let opts = LogOptions::with_nominal_dt(rate_dt(sample_rate_hz)?);
    let spec = LogArgs::new(format, log_spec).resolve(&path)?;
    let s = py
        .allow_threads(move || -> Result<Vec<ImuSample>, Failure> {
            Ok(open_path(&path, &spec, &opts)?.collect::<Result<_, _>>()?)
        })
        .map_err(fail)?;
    sample_arrays(py, &s)
}

/// Why a calibration's estimates are implausible (beyond
/// `MAX_PLAUSIBLE_PRIOR_SIGMAS` prior σ, as `sinscal apply` and `export`
/// refuse them), or None.
#[pyfunction]
#[pyo3(signature = (calibration_json, name = "<calibration>"))]
pub(crate) fn implausible(calibration_json: &str, name: &str) -> PyResult<Option<String>> {
    let cal = CalibrationFile::from_json_str(calibration_json, name).map_err(|e| lib_err(&e))?;
    Ok(cal.plausible_estimates(name).err().map(|e| e.to_string()))
}

/// The compensation of a calibration in matrix form (as `sinscal
/// export`): the text of the file in `format` (`json`, `yaml`, `psins`).
#[pyfunction]
#[pyo3(signature = (calibration_json, format = "json", name = "<calibration>"))]
pub(crate) fn export(calibration_json: &str, format: &str, name: &str) -> PyResult<String> {
    let cal = CalibrationFile::from_json_str(calibration_json, name).map_err(|e| lib_err(&e))?;
    let e = CompensationExport::from_estimates(&cal.estimates(), name)
        .map_err(|e| SinscalError::new_err(format!("{name}: cannot export it: {e}")))?;
    match format {
        "json" => Ok(e.to_json() + "\n"),
        "yaml" => Ok(e.to_yaml()),
        "psins" => Ok(e.to_psins_text()),
        other => Err(value_err(format!(
            "argument 'format': '{other}' is not an export format: expected json, yaml or psins"
        ))),
    }
}

/// The term set of `n` parameters (27, 31, 46).
pub(crate) fn term_set(n: usize) -> PyResult<TermSet> {
    TermSet::ALL
        .into_iter()
        .find(|t| t.n_params() == n)
        .ok_or_else(|| {
            value_err(format!(
                "argument 'terms': {n} is not a term set: expected 27, 31 or 46"
            ))
        })
}

/// The parameter names of a term set (27, 31 or 46) in the library's
/// order, with their units (SI).
#[pyfunction]
#[pyo3(signature = (terms = 27))]
pub(crate) fn parameters(terms: usize) -> PyResult<Vec<(&'static str, &'static str)>> {
    Ok(term_set(terms)?
        .params()
        .iter()
        .map(|p| (p.name(), p.unit()))
        .collect())
}
