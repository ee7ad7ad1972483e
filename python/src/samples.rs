//! The `imu` argument: a log file with its description (read as the
//! command line reads it), or numpy arrays read in place and checked row
//! by row; and the samples handed back as arrays.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use numpy::{PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use sinscal::imu::UnitSpec;
use sinscal::io::{open_log_with, ImuSample, LogError, LogFormat, LogOptions, LogSamples, LogSpec};
use sinscal::plan::Plan;
use sinscal::session::{timed_plan, timed_plan_in, LogSetup};

use crate::errors::{lib_err, value_err, Failure};

/// Where the samples come from: a log file with its description (format,
/// column map; `None`: detected as the library detects it), or numpy
/// arrays read in place. (The description is boxed: it is large.)
pub(crate) enum Source<'a> {
    Path(PathBuf, Box<Option<LogSpec>>),
    Arrays(Arrays<'a>),
}

impl Source<'_> {
    pub(crate) fn name(&self) -> String {
        match self {
            Source::Path(p, _) => p.display().to_string(),
            Source::Arrays(_) => "<arrays>".into(),
        }
    }
}

/// Opens a log file with `opts` and the call's log description.
pub(crate) fn open_path(
    path: &Path,
    spec: &Option<LogSpec>,
    opts: &LogOptions,
) -> Result<LogSamples, LogError> {
    let mut opts = opts.clone();
    opts.spec.clone_from(spec);
    Ok(open_log_with(path, &opts)?.0)
}

/// How a log file is read, as the command line's `--format` and
/// `--log-spec`: a format name (`csv`, `bin`, `psins`) and the path of a
/// log description; without either, the description beside the log
/// (`<log>.toml`) or the detected format.
#[derive(Default)]
pub(crate) struct LogArgs {
    format: Option<String>,
    log_spec: Option<PathBuf>,
}

impl LogArgs {
    pub(crate) fn new(format: Option<String>, log_spec: Option<PathBuf>) -> Self {
        LogArgs { format, log_spec }
    }

    pub(crate) fn given(&self) -> Option<&'static str> {
        match (&self.format, &self.log_spec) {
            (Some(_), _) => Some("format"),
            (None, Some(_)) => Some("log_spec"),
            (None, None) => None,
        }
    }

    /// The description of the log at `path` (as the library resolves it).
    pub(crate) fn resolve(&self, path: &Path) -> PyResult<Option<LogSpec>> {
        let format = match &self.format {
            None => None,
            Some(f) => Some(LogFormat::from_name(f).ok_or_else(|| {
                value_err(format!(
                    "argument 'format': '{f}' is not a log format: expected csv, bin or psins"
                ))
            })?),
        };
        LogSpec::resolve(path, self.log_spec.as_deref(), format).map_err(|e| lib_err(&e))
    }
}

/// Three components per row: row-major (N, 3) data or three columns.
#[derive(Clone, Copy)]
pub(crate) enum Tri<'a> {
    Rows(&'a [f64]),
    Cols([&'a [f64]; 3]),
}

impl Tri<'_> {
    #[inline]
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        match self {
            Tri::Rows(r) => r[3 * i + j],
            Tri::Cols(c) => c[j][i],
        }
    }
}

/// The samples of `t`, `dtheta`, `dv` (and `dt`), read where numpy holds
/// them. Without `dt`, each interval is derived as the log readers derive
/// it (time since the previous row, or the first interval for the first
/// row and after a gap of more than 1.5 of it), so arrays read from a log
/// give the numbers the file gives.
#[derive(Clone, Copy)]
pub(crate) struct Arrays<'a> {
    t: &'a [f64],
    pub(crate) dt: Option<&'a [f64]>,
    dtheta: Tri<'a>,
    dv: Tri<'a>,
    pub(crate) nominal: f64,
}

impl<'a> Arrays<'a> {
    pub(crate) fn len(&self) -> usize {
        self.t.len()
    }

    #[inline]
    pub(crate) fn sample(&self, i: usize) -> ImuSample {
        let t = self.t[i];
        let dt = match self.dt {
            Some(d) => d[i],
            None if i > 0 && t - self.t[i - 1] <= 1.5 * self.nominal => t - self.t[i - 1],
            None => self.nominal,
        };
        let (a, b) = (&self.dtheta, &self.dv);
        ImuSample {
            t,
            dt,
            dtheta: Vector3::new(a.get(i, 0), a.get(i, 1), a.get(i, 2)),
            dv: Vector3::new(b.get(i, 0), b.get(i, 1), b.get(i, 2)),
        }
    }

    pub(crate) fn samples(self) -> impl Iterator<Item = Result<ImuSample, LogError>> + 'a {
        (0..self.len()).map(move |i| Ok(self.sample(i)))
    }

    /// Row by row, as the log readers check lines.
    pub(crate) fn validate(&self) -> Result<(), String> {
        let axes = ["x", "y", "z"];
        for i in 0..self.len() {
            let ti = self.t[i];
            if !ti.is_finite() {
                return Err(format!(
                    "argument 't', row {i}: {ti} is not finite: expected a finite time (s)"
                ));
            }
            if i > 0 && ti <= self.t[i - 1] {
                return Err(format!(
                    "argument 't', row {i}: time {ti} does not increase: expected a time after row {}'s {}",
                    i - 1,
                    self.t[i - 1]
                ));
            }
            for (j, axis) in axes.iter().enumerate() {
                let a = self.dtheta.get(i, j);
                if !a.is_finite() {
                    return Err(format!(
                        "argument 'dtheta', row {i}, column {j} (dtheta_{axis}): {a} is not finite: expected a finite angle increment (rad)"
                    ));
                }
                let b = self.dv.get(i, j);
                if !b.is_finite() {
                    return Err(format!(
                        "argument 'dv', row {i}, column {j} (dv_{axis}): {b} is not finite: expected a finite velocity increment (m/s)"
                    ));
                }
            }
            if let Some(d) = self.dt {
                if !(d[i].is_finite() && d[i] > 0.0) {
                    return Err(format!(
                        "argument 'dt', row {i}: {} is not positive and finite: expected the sample interval (s)",
                        d[i]
                    ));
                }
            }
        }
        Ok(())
    }
}

/// An array's data: numpy's own buffer when C-contiguous, else one copy.
pub(crate) enum Data<'py, D: numpy::ndarray::Dimension> {
    View(numpy::PyReadonlyArray<'py, f64, D>),
    Owned(Vec<f64>),
}

impl<'py, D: numpy::ndarray::Dimension> Data<'py, D> {
    pub(crate) fn new(a: numpy::PyReadonlyArray<'py, f64, D>) -> Self {
        if a.is_c_contiguous() {
            Data::View(a)
        } else {
            // Logical (row-major) order.
            Data::Owned(a.as_array().iter().copied().collect())
        }
    }

    pub(crate) fn slice(&self) -> &[f64] {
        match self {
            Data::View(a) => a.as_slice().unwrap_or(&[]),
            Data::Owned(v) => v,
        }
    }
}

pub(crate) enum TriData<'py> {
    Rows(Data<'py, numpy::Ix2>),
    Cols([Data<'py, numpy::Ix1>; 3]),
}

impl TriData<'_> {
    pub(crate) fn tri(&self) -> Tri<'_> {
        match self {
            TriData::Rows(r) => Tri::Rows(r.slice()),
            TriData::Cols([a, b, c]) => Tri::Cols([a.slice(), b.slice(), c.slice()]),
        }
    }
}

/// The `imu` argument: a path, or the arrays held for the call.
pub(crate) enum Imu<'py> {
    Path(PathBuf),
    Arrays {
        t: Data<'py, numpy::Ix1>,
        dt: Option<Data<'py, numpy::Ix1>>,
        dtheta: TriData<'py>,
        dv: TriData<'py>,
    },
}

impl Imu<'_> {
    /// The samples' source, validated (a ValueError naming argument and
    /// row); a file's log description resolved.
    pub(crate) fn source(&self, log: &LogArgs) -> PyResult<Source<'_>> {
        match self {
            Imu::Path(p) => Ok(Source::Path(p.clone(), Box::new(log.resolve(p)?))),
            Imu::Arrays { .. } if log.given().is_some() => Err(value_err(format!(
                "argument '{}': describes a log file; the samples are arrays",
                log.given().unwrap_or("format")
            ))),
            Imu::Arrays { t, dt, dtheta, dv } => {
                let t = t.slice();
                let nominal = if t.len() >= 2 && t[1] > t[0] {
                    t[1] - t[0]
                } else {
                    1.0
                };
                let a = Arrays {
                    t,
                    dt: dt.as_ref().map(|d| d.slice()),
                    dtheta: dtheta.tri(),
                    dv: dv.tri(),
                    nominal,
                };
                a.validate().map_err(value_err)?;
                Ok(Source::Arrays(a))
            }
        }
    }
}

/// A numpy shape as Python prints it: `(5, 3)`, `(5,)`.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

pub(crate) fn describe(obj: &Bound<'_, PyAny>) -> String {
    if let Ok(a) = obj.downcast::<PyUntypedArray>() {
        let dtype = a
            .dtype()
            .str()
            .map(|s| s.to_string())
            .unwrap_or_else(|_| "?".into());
        format!(
            "a numpy array of dtype {dtype} with shape {}",
            shape_text(a.shape())
        )
    } else {
        let ty = obj
            .get_type()
            .name()
            .map(|s| s.to_string())
            .unwrap_or_else(|_| "?".into());
        format!("an object of type {ty}")
    }
}

pub(crate) fn array1<'py>(
    obj: &Bound<'py, PyAny>,
    arg: &str,
) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let a = obj.downcast::<PyArray1<f64>>().map_err(|_| {
        value_err(format!(
            "argument '{arg}': expected a 1-D numpy array of float64, got {}",
            describe(obj)
        ))
    })?;
    a.try_readonly()
        .map_err(|e| value_err(format!("argument '{arg}': {e}")))
}

pub(crate) fn triple<'py>(obj: &Bound<'py, PyAny>, arg: &str, n: usize) -> PyResult<TriData<'py>> {
    if let Ok(a) = obj.downcast::<PyArray2<f64>>() {
        let r = a
            .try_readonly()
            .map_err(|e| value_err(format!("argument '{arg}': {e}")))?;
        if r.shape() != [n, 3] {
            return Err(value_err(format!(
                "argument '{arg}': expected shape ({n}, 3) (one row per sample of 't'), got {}",
                shape_text(r.shape())
            )));
        }
        return Ok(TriData::Rows(Data::new(r)));
    }
    if let Ok(items) = obj.extract::<Vec<Bound<'py, PyAny>>>() {
        if items.len() == 3 && items.iter().all(|i| i.downcast::<PyArray1<f64>>().is_ok()) {
            let cols = [
                array1(&items[0], arg)?,
                array1(&items[1], arg)?,
                array1(&items[2], arg)?,
            ];
            if cols.iter().any(|c| c.len() != n) {
                return Err(value_err(format!(
                    "argument '{arg}': each of the three columns must have {n} rows (as 't')"
                )));
            }
            let [a, b, c] = cols;
            return Ok(TriData::Cols([Data::new(a), Data::new(b), Data::new(c)]));
        }
    }
    Err(value_err(format!(
        "argument '{arg}': expected a numpy array of float64 with shape ({n}, 3), got {}",
        describe(obj)
    )))
}

/// `imu` from Python: a path (str) or a tuple (t, dtheta, dv, dt|None).
pub(crate) fn imu_arg<'py>(imu: &Bound<'py, PyAny>) -> PyResult<Imu<'py>> {
    if let Ok(p) = imu.extract::<PathBuf>() {
        return Ok(Imu::Path(p));
    }
    if let Ok((t, dtheta, dv, dt)) = imu.extract::<(
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Option<Bound<'py, PyAny>>,
    )>() {
        let t = array1(&t, "t")?;
        let n = t.len();
        if n == 0 {
            return Err(value_err(
                "argument 't': no samples (expected at least one row)".into(),
            ));
        }
        let dtheta = triple(&dtheta, "dtheta", n)?;
        let dv = triple(&dv, "dv", n)?;
        let dt = dt.map(|d| array1(&d, "dt")).transpose()?;
        if let Some(d) = &dt {
            if d.len() != n {
                return Err(value_err(format!(
                    "argument 'dt': expected {n} rows (as 't'), got {}",
                    d.len()
                )));
            }
        }
        return Ok(Imu::Arrays {
            t: Data::new(t),
            dt: dt.map(Data::new),
            dtheta,
            dv,
        });
    }
    Err(value_err(format!(
        "argument 'imu': expected a log path, a tuple (t, dtheta, dv[, dt]) of numpy arrays or a DataFrame, got {}",
        describe(imu)
    )))
}

/// The plan with absolute times: as given when it has them, else found in
/// the samples (as the command line does), a file read with `opts`.
pub(crate) fn timed(plan: &Plan, src: &Source, opts: &LogOptions) -> Result<Plan, Failure> {
    Ok(match src {
        Source::Path(p, spec) => timed_plan(plan, p, || open_path(p, spec, opts))?.into_plan(),
        Source::Arrays(a) => timed_plan_in(plan, a.samples())?.into_plan(),
    })
}

/// How the command line reads the log of a run of `plan` ([`LogSetup`]):
/// the plan's sample-rate limit, its interval for a log whose time stamps
/// cannot give one (PSINS), and the sensor range its turns imply for
/// `unit` (default: the noisier preset's, as the command line's
/// `navigate`). Refuses the plan's own sample rate when too low.
pub(crate) fn plan_log_options(plan: &Plan, unit: Option<&UnitSpec>) -> PyResult<LogOptions> {
    LogSetup::for_plan(plan, unit)
        .map(|s| s.options)
        .map_err(|e| lib_err(&e))
}

/// The nominal interval of a `sample_rate_hz` argument (positive, Hz).
pub(crate) fn rate_dt(sample_rate_hz: Option<f64>) -> PyResult<Option<f64>> {
    match sample_rate_hz {
        None => Ok(None),
        Some(r) if r.is_finite() && r > 0.0 => Ok(Some(1.0 / r)),
        Some(r) => Err(value_err(format!(
            "argument 'sample_rate_hz': {r} is not a rate: expected a positive number of Hz"
        ))),
    }
}

pub(crate) fn vec3_array<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    n: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, v).reshape([n, 3])
}

pub(crate) type SimArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

pub(crate) fn sample_arrays<'py>(py: Python<'py>, s: &[ImuSample]) -> PyResult<SimArrays<'py>> {
    let n = s.len();
    let t: Vec<f64> = s.iter().map(|s| s.t).collect();
    let dt: Vec<f64> = s.iter().map(|s| s.dt).collect();
    let th: Vec<f64> = s.iter().flat_map(|s| s.dtheta.iter().copied()).collect();
    let dv: Vec<f64> = s.iter().flat_map(|s| s.dv.iter().copied()).collect();
    Ok((
        PyArray1::from_vec(py, t),
        vec3_array(py, th, n)?,
        vec3_array(py, dv, n)?,
        PyArray1::from_vec(py, dt),
    ))
}
