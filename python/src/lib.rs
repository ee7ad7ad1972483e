//! `sinscal._sinscal`: the Rust half of the Python package. It converts
//! numpy arrays to samples once, calls the library with the GIL released,
//! and hands files' structures back as the library's own JSON so that the
//! Python side sees exactly what `calibration.json` holds. The argument
//! coercion (paths, DataFrames, defaults) lives in `sinscal/__init__.py`.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use numpy::{PyUntypedArray, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use sinscal::calibration::detailed::calibrate_detailed;
use sinscal::calibration::export::CompensationExport;
use sinscal::calibration::file::CalibrationFile;
use sinscal::calibration::Compensator;
use sinscal::calibration::{calibrate as run_calibration, CalibrationOptions};
use sinscal::imu::{AlignmentMode, InstrumentErrors, TermSet, UnitSpec};
use sinscal::io::{open_log_with, ImuSample, LogError, LogFormat, LogOptions, LogSamples, LogSpec};
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::plan::Plan;
use sinscal::session::{
    timed_plan, timed_plan_in, AnalysisDocument, DesignDocument, LogSetup, NoiseDocument,
};
use sinscal::sim::truth_file::TruthFile;

create_exception!(
    _sinscal,
    SinscalError,
    PyValueError,
    "An error reported by the sinscal library (bad file, plan, prior, or a calibration that failed); the message names the file, line and field."
);

/// The library's error with its causes, as anyhow's `{:#}` would print it.
fn lib_err(e: &(dyn std::error::Error + 'static)) -> PyErr {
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

fn value_err(msg: String) -> PyErr {
    PyValueError::new_err(msg)
}

/// A validated calibration plan.
#[pyclass(name = "Plan", module = "sinscal", frozen)]
#[derive(Clone)]
struct PyPlan {
    inner: Plan,
}

#[pymethods]
impl PyPlan {
    /// Reads and validates a plan file (TOML).
    #[staticmethod]
    fn from_path(path: PathBuf) -> PyResult<Self> {
        Plan::from_path(&path)
            .map(|inner| PyPlan { inner })
            .map_err(|e| lib_err(&e))
    }

    /// Parses and validates a plan from TOML text; `name` stands for the
    /// file in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        Plan::from_toml_str(text, name)
            .map(|inner| PyPlan { inner })
            .map_err(|e| lib_err(&e))
    }

    /// The built-in default 14-operation plan.
    #[staticmethod]
    fn default() -> Self {
        PyPlan {
            inner: Plan::default_plan(),
        }
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.inner.sample_rate_hz
    }

    #[getter]
    fn output_rate_hz(&self) -> f64 {
        self.inner.output_rate_hz
    }

    /// Whether every operation carries its absolute start time.
    #[getter]
    fn has_times(&self) -> bool {
        self.inner.has_times()
    }

    /// The operations' names, in order.
    #[getter]
    fn operations(&self) -> Vec<String> {
        self.inner
            .operations
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// Whether the unit's reference point lies on every turn axis (the
    /// velocity is then measured during turns too).
    #[getter]
    fn reference_on_axes(&self) -> bool {
        self.inner.reference_on_axes
    }

    /// End of the last operation (s; with times found in a log or given,
    /// the plan's absolute timeline).
    #[getter]
    fn end_s(&self) -> f64 {
        self.inner.end()
    }

    /// The steps of each operation (a turn, then a rest), one list per
    /// operation: `{"frame": "enu" | "body", "axis": [x, y, z],
    /// "enu_axis": [E, N, U], "angle_deg", "duration_s", "rest_s",
    /// "shape": "trapezoid" | "raised-cosine"}`.
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Vec<Vec<Bound<'py, PyDict>>>> {
        use sinscal::bench::{Shape, TurnAxis};
        let mut out = Vec::with_capacity(self.inner.operations.len());
        for op in &self.inner.operations {
            let mut steps = Vec::with_capacity(op.steps.len());
            for st in &op.steps {
                let d = PyDict::new(py);
                let (frame, axis) = match &st.axis {
                    TurnAxis::Enu(a) => ("enu", a),
                    TurnAxis::Body(a) => ("body", a),
                };
                d.set_item("frame", frame)?;
                d.set_item("axis", axis.as_slice().to_vec())?;
                d.set_item("enu_axis", st.enu_axis.as_slice().to_vec())?;
                d.set_item("angle_deg", st.profile.angle.to_degrees())?;
                d.set_item("duration_s", st.profile.duration())?;
                d.set_item("rest_s", st.rest_s)?;
                let shape = match st.profile.shape {
                    Shape::Trapezoid => "trapezoid",
                    Shape::RaisedCosine => "raised-cosine",
                };
                d.set_item("shape", shape)?;
                steps.push(d);
            }
            out.push(steps);
        }
        Ok(out)
    }

    /// The plan as a TOML file (as `sinscal simulate` writes plan.toml).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(name={:?}, operations={}, sample_rate_hz={}, has_times={})",
            self.inner.name,
            self.inner.operations.len(),
            self.inner.sample_rate_hz,
            if self.inner.has_times() {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// A unit's statistical description (prior σ, noise, alignment); SI.
#[pyclass(name = "Unit", module = "sinscal", frozen)]
#[derive(Clone)]
struct PyUnit {
    inner: UnitSpec,
}

#[pymethods]
impl PyUnit {
    /// A preset name (`nav`, `mems`, `ideal`, `nav-31`, `nav-46`,
    /// `mems-31`, `mems-46`) or the path of a unit file.
    #[staticmethod]
    fn load(arg: &str) -> PyResult<Self> {
        UnitSpec::load(arg)
            .map(|inner| PyUnit { inner })
            .map_err(|e| lib_err(&e))
    }

    /// A unit file's TOML text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        UnitSpec::from_toml_str(text, name)
            .map(|inner| PyUnit { inner })
            .map_err(|e| lib_err(&e))
    }

    /// The built-in presets' names.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        sinscal::imu::PRESETS.to_vec()
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Prior σ of each of the unit's parameters by name (SI; 27, 31 or 46
    /// entries, as its term set).
    #[getter]
    fn prior_sigma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in self.inner.terms.params() {
            d.set_item(p.name(), self.inner.prior_sigma[p.index()])?;
        }
        Ok(d)
    }

    /// The number of parameters of the unit's model: 27, 31 or 46.
    #[getter]
    fn terms(&self) -> usize {
        self.inner.terms.n_params()
    }

    /// The unit's parameter names, in the library's order.
    #[getter]
    fn parameters(&self) -> Vec<&'static str> {
        self.inner.terms.params().iter().map(|p| p.name()).collect()
    }

    /// The extended groups the model adds to the 27 (unit-file `terms`
    /// keys: `k2`, `tau_ga`, `as`, `asg`, `gs`).
    #[getter]
    fn extended_groups(&self) -> Vec<&'static str> {
        self.inner
            .terms
            .extended_groups()
            .iter()
            .map(|g| g.key())
            .collect()
    }

    /// Velocity random walk (m/s/√s).
    #[getter]
    fn vrw(&self) -> f64 {
        self.inner.vrw
    }

    /// Angle random walk (rad/√s).
    #[getter]
    fn arw(&self) -> f64 {
        self.inner.arw
    }

    #[getter]
    fn alignment(&self) -> &'static str {
        self.inner.alignment.name()
    }

    #[getter]
    fn noise(&self) -> bool {
        self.inner.noise
    }

    fn __repr__(&self) -> String {
        format!(
            "Unit(name={:?}, terms={}, alignment={:?})",
            self.inner.name,
            self.inner.terms.n_params(),
            self.inner.alignment.name()
        )
    }
}

/// Where the samples come from: a log file with its description (format,
/// column map; `None`: detected as the library detects it), or numpy
/// arrays read in place. (The description is boxed: it is large.)
enum Source<'a> {
    Path(PathBuf, Box<Option<LogSpec>>),
    Arrays(Arrays<'a>),
}

impl Source<'_> {
    fn name(&self) -> String {
        match self {
            Source::Path(p, _) => p.display().to_string(),
            Source::Arrays(_) => "<arrays>".into(),
        }
    }
}

/// Opens a log file with `opts` and the call's log description.
fn open_path(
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
struct LogArgs {
    format: Option<String>,
    log_spec: Option<PathBuf>,
}

impl LogArgs {
    fn new(format: Option<String>, log_spec: Option<PathBuf>) -> Self {
        LogArgs { format, log_spec }
    }

    fn given(&self) -> Option<&'static str> {
        match (&self.format, &self.log_spec) {
            (Some(_), _) => Some("format"),
            (None, Some(_)) => Some("log_spec"),
            (None, None) => None,
        }
    }

    /// The description of the log at `path` (as the library resolves it).
    fn resolve(&self, path: &Path) -> PyResult<Option<LogSpec>> {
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
enum Tri<'a> {
    Rows(&'a [f64]),
    Cols([&'a [f64]; 3]),
}

impl Tri<'_> {
    #[inline]
    fn get(&self, i: usize, j: usize) -> f64 {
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
struct Arrays<'a> {
    t: &'a [f64],
    dt: Option<&'a [f64]>,
    dtheta: Tri<'a>,
    dv: Tri<'a>,
    nominal: f64,
}

impl<'a> Arrays<'a> {
    fn len(&self) -> usize {
        self.t.len()
    }

    #[inline]
    fn sample(&self, i: usize) -> ImuSample {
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

    fn samples(self) -> impl Iterator<Item = Result<ImuSample, LogError>> + 'a {
        (0..self.len()).map(move |i| Ok(self.sample(i)))
    }

    /// Row by row, as the log readers check lines.
    fn validate(&self) -> Result<(), String> {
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
enum Data<'py, D: numpy::ndarray::Dimension> {
    View(numpy::PyReadonlyArray<'py, f64, D>),
    Owned(Vec<f64>),
}

impl<'py, D: numpy::ndarray::Dimension> Data<'py, D> {
    fn new(a: numpy::PyReadonlyArray<'py, f64, D>) -> Self {
        if a.is_c_contiguous() {
            Data::View(a)
        } else {
            // Logical (row-major) order.
            Data::Owned(a.as_array().iter().copied().collect())
        }
    }

    fn slice(&self) -> &[f64] {
        match self {
            Data::View(a) => a.as_slice().unwrap_or(&[]),
            Data::Owned(v) => v,
        }
    }
}

enum TriData<'py> {
    Rows(Data<'py, numpy::Ix2>),
    Cols([Data<'py, numpy::Ix1>; 3]),
}

impl TriData<'_> {
    fn tri(&self) -> Tri<'_> {
        match self {
            TriData::Rows(r) => Tri::Rows(r.slice()),
            TriData::Cols([a, b, c]) => Tri::Cols([a.slice(), b.slice(), c.slice()]),
        }
    }
}

/// The `imu` argument: a path, or the arrays held for the call.
enum Imu<'py> {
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
    fn source(&self, log: &LogArgs) -> PyResult<Source<'_>> {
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
fn shape_text(shape: &[usize]) -> String {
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

fn describe(obj: &Bound<'_, PyAny>) -> String {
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

fn array1<'py>(obj: &Bound<'py, PyAny>, arg: &str) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let a = obj.downcast::<PyArray1<f64>>().map_err(|_| {
        value_err(format!(
            "argument '{arg}': expected a 1-D numpy array of float64, got {}",
            describe(obj)
        ))
    })?;
    a.try_readonly()
        .map_err(|e| value_err(format!("argument '{arg}': {e}")))
}

fn triple<'py>(obj: &Bound<'py, PyAny>, arg: &str, n: usize) -> PyResult<TriData<'py>> {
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
fn imu_arg<'py>(imu: &Bound<'py, PyAny>) -> PyResult<Imu<'py>> {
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

/// Errors of the GIL-free part, kept as text until the GIL is back.
type Failure = Box<dyn std::error::Error + Send + Sync>;

fn fail(e: Failure) -> PyErr {
    lib_err(&*e)
}

/// The plan with absolute times: as given when it has them, else found in
/// the samples (as the command line does), a file read with `opts`.
fn timed(plan: &Plan, src: &Source, opts: &LogOptions) -> Result<Plan, Failure> {
    Ok(match src {
        Source::Path(p, spec) => timed_plan(plan, p, || open_path(p, spec, opts))?.into_plan(),
        Source::Arrays(a) => timed_plan_in(plan, a.samples())?.into_plan(),
    })
}

fn options(
    unit: &UnitSpec,
    iterate: Option<usize>,
    gravity_measurement: bool,
    alignment: Option<&str>,
) -> PyResult<CalibrationOptions> {
    let mut opts = CalibrationOptions::for_unit(unit);
    opts.gravity_measurement = gravity_measurement;
    // None: as the command line without --iterate (one pass inside the
    // one-pass envelope, else iterated).
    if let Some(n) = iterate {
        opts.max_iterations = n.max(1);
        opts.auto_iterate = false;
    }
    if let Some(a) = alignment {
        opts.alignment = a
            .parse::<AlignmentMode>()
            .map_err(|e| value_err(format!("argument 'alignment': {e}")))?;
    }
    Ok(opts)
}

/// How the command line reads the log of a run of `plan` ([`LogSetup`]):
/// the plan's sample-rate limit, its interval for a log whose time stamps
/// cannot give one (PSINS), and the sensor range its turns imply for
/// `unit` (default: the noisier preset's, as the command line's
/// `navigate`). Refuses the plan's own sample rate when too low.
fn plan_log_options(plan: &Plan, unit: Option<&UnitSpec>) -> PyResult<LogOptions> {
    LogSetup::for_plan(plan, unit)
        .map(|s| s.options)
        .map_err(|e| lib_err(&e))
}

/// The nominal interval of a `sample_rate_hz` argument (positive, Hz).
fn rate_dt(sample_rate_hz: Option<f64>) -> PyResult<Option<f64>> {
    match sample_rate_hz {
        None => Ok(None),
        Some(r) if r.is_finite() && r > 0.0 => Ok(Some(1.0 / r)),
        Some(r) => Err(value_err(format!(
            "argument 'sample_rate_hz': {r} is not a rate: expected a positive number of Hz"
        ))),
    }
}

fn vec3_array<'py>(py: Python<'py>, v: Vec<f64>, n: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, v).reshape([n, 3])
}

type SimArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn sample_arrays<'py>(py: Python<'py>, s: &[ImuSample]) -> PyResult<SimArrays<'py>> {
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

/// Simulates `plan` with `unit`: ((t, dtheta, dv, dt), truth.json text, timed plan).
#[pyfunction]
fn simulate<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    unit: &PyUnit,
    seed: u64,
) -> PyResult<(SimArrays<'py>, String, PyPlan)> {
    let (plan, unit) = (plan.inner.clone(), unit.inner.clone());
    let (cols, truth, timed) = py.allow_threads(move || {
        let truth = sinscal::sim::draw_truth(&plan, &unit, seed);
        let (mut t, mut dt, mut th, mut dv) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let run = sinscal::sim::simulate(&plan, &unit, &truth, seed, |s| {
            t.push(s.t);
            dt.push(s.dt);
            th.extend_from_slice(s.dtheta.as_slice());
            dv.extend_from_slice(s.dv.as_slice());
            Ok::<(), std::convert::Infallible>(())
        });
        let run = match run {
            Ok(r) => r,
            Err(e) => match e {},
        };
        let truth = TruthFile::new(&truth, &unit, seed).to_json();
        ((t, th, dv, dt), truth, run.plan)
    });
    let n = cols.0.len();
    let arrays = (
        PyArray1::from_vec(py, cols.0),
        vec3_array(py, cols.1, n)?,
        vec3_array(py, cols.2, n)?,
        PyArray1::from_vec(py, cols.3),
    );
    Ok((arrays, truth, PyPlan { inner: timed }))
}

type History<'py> = Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)>;

/// Calibrates: (calibration.json text, innovation statistics JSON, σ
/// history (t, σ (M, n) with n the unit's parameters) or None). A log file
/// is read as `sinscal calibrate` reads it (format, description, the
/// plan's rate limit, interval and sensor bounds).
// The Python keyword arguments, one by one.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (plan, prior, imu, iterate = None, gravity_measurement = true, alignment = None, history_stride = None, format = None, log_spec = None))]
fn calibrate<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    prior: &PyUnit,
    imu: &Bound<'py, PyAny>,
    iterate: Option<usize>,
    gravity_measurement: bool,
    alignment: Option<&str>,
    history_stride: Option<usize>,
    format: Option<String>,
    log_spec: Option<PathBuf>,
) -> PyResult<(String, String, History<'py>)> {
    let imu = imu_arg(imu)?;
    let src = imu.source(&LogArgs::new(format, log_spec))?;
    let log_opts = plan_log_options(&plan.inner, Some(&prior.inner))?;
    let unit = prior.inner.clone();
    let mut opts = options(&unit, iterate, gravity_measurement, alignment)?;
    if let Source::Path(p, _) = &src {
        // A pipe or FIFO is read once (as the command line).
        if sinscal::io::is_stream(p) {
            if opts.max_iterations > 1 {
                return Err(value_err(format!(
                    "argument 'imu': {} can be read only once (a pipe or FIFO), and iterate={} reads it up to that many times: save the log to a file",
                    p.display(),
                    opts.max_iterations
                )));
            }
            opts.auto_iterate = false;
        }
    }
    if history_stride.is_some() && opts.max_iterations > 1 {
        return Err(value_err(
            "argument 'history_stride': the σ history is of one pass; use iterate=1".into(),
        ));
    }
    let plan = plan.inner.clone();
    let (json, innovation, history) = py
        .allow_threads(move || -> Result<_, Failure> {
            let plan = timed(&plan, &src, &log_opts)?;
            let name = src.name();
            let (result, history) = match (&src, history_stride) {
                (Source::Path(p, spec), None) => (
                    run_calibration(&plan, &unit, &opts, || open_path(p, spec, &log_opts))?,
                    None,
                ),
                (Source::Arrays(a), None) => (
                    run_calibration(&plan, &unit, &opts, || Ok(a.samples()))?,
                    None,
                ),
                (Source::Path(p, spec), Some(k)) => {
                    let samples = open_path(p, spec, &log_opts)?;
                    let d = calibrate_detailed(&plan, &unit, &opts, samples, k)?;
                    (d.result, Some(d.sigma_history))
                }
                (Source::Arrays(a), Some(k)) => {
                    let d = calibrate_detailed(&plan, &unit, &opts, a.samples(), k)?;
                    (d.result, Some(d.sigma_history))
                }
            };
            let doc = CalibrationFile::from_telescopic(&plan, &unit, &opts, &result, &name);
            Ok((doc.to_json(), innovation_json(&result), history))
        })
        .map_err(fail)?;
    let history = match history {
        None => None,
        Some(h) => {
            let (m, n) = (h.t.len(), h.sigma.len());
            let mut flat = Vec::with_capacity(m * n);
            for i in 0..m {
                for p in &h.sigma {
                    flat.push(p[i]);
                }
            }
            Some((
                PyArray1::from_vec(py, h.t),
                PyArray1::from_vec(py, flat).reshape([m, n])?,
            ))
        }
    };
    Ok((json, innovation, history))
}

/// The last pass's innovation statistics and their χ² tests, one family at
/// 1 % significance (each test at 1 %/m, as in calibration files);
/// operations numbered from 1 as in files.
fn innovation_json(r: &sinscal::CalibrationResult) -> String {
    let st = &r.innovations;
    let test = st.family_test(0.01);
    let chi = |c: &sinscal::filter::innovation::ChiSquareTest| serde_json::json!({"nis": c.nis, "dof": c.dof, "lower": c.lower, "upper": c.upper, "passed": c.passed()});
    serde_json::json!({
        "per_operation": st.per_operation.iter().map(|o| serde_json::json!({
            "op": o.op + 1, "nis": o.nis, "dof": o.dof, "max_normalized": o.max_normalized,
        })).collect::<Vec<_>>(),
        "worst": st.worst.iter().map(|o| serde_json::json!({
            "op": o.op + 1, "t_nav": o.t_nav, "measurement": o.measurement.name(), "normalized": o.normalized,
        })).collect::<Vec<_>>(),
        "test": {
            "significance": 0.01,
            "per_test_significance": test.significance,
            "per_operation": test.per_operation.iter().map(|(k, c)| {
                let mut v = chi(c);
                v["op"] = serde_json::json!(k + 1);
                v
            }).collect::<Vec<_>>(),
            "overall": test.overall.as_ref().map(chi),
        },
    })
    .to_string()
}

/// Covariance analysis: the JSON of `sinscal analyze --json` (runs by τ).
#[pyfunction]
#[pyo3(signature = (plan, prior, tau = None, gravity_measurement = true))]
fn analyze(
    py: Python<'_>,
    plan: &PyPlan,
    prior: &PyUnit,
    tau: Option<Vec<f64>>,
    gravity_measurement: bool,
) -> PyResult<String> {
    let (plan, unit) = (plan.inner.clone(), prior.inner.clone());
    let opts = options(&unit, None, gravity_measurement, None)?;
    py.allow_threads(move || -> Result<String, Failure> {
        let taus: Vec<Option<f64>> = match tau {
            None => vec![None],
            Some(t) => t.into_iter().map(Some).collect(),
        };
        // Every τ is checked (size, sample rate) before any is run, and
        // all are analysed over one nominal run (as the command line).
        for t in taus.iter().flatten() {
            plan.with_nav_time(*t)?.check_sample_rate()?;
        }
        plan.check_sample_rate()?;
        let runs = sinscal::analysis::analyze_sweep(&plan, &unit, &opts, &taus)?;
        Ok(serde_json::to_string(&AnalysisDocument::new(&plan, &runs))?)
    })
    .map_err(fail)
}

/// Plan design: the plan that determines the parameters best within a
/// bench-time budget (`sinscal design`). Returns (plan TOML, design.json
/// as JSON text).
#[pyfunction]
#[pyo3(signature = (unit, bench = None, budget_s = None, objective = "worst", exclude = None, seed = 1, restarts = 1, max_vs_default = 1.08))]
#[allow(clippy::too_many_arguments)]
fn design(
    py: Python<'_>,
    unit: &PyUnit,
    bench: Option<String>,
    budget_s: Option<f64>,
    objective: &str,
    exclude: Option<Vec<String>>,
    seed: u64,
    restarts: usize,
    max_vs_default: f64,
) -> PyResult<(String, String)> {
    use sinscal::design::{parse_group, Bench, Candidates, DesignOptions, Objective};
    let unit = unit.inner.clone();
    let calibration = options(&unit, None, true, None)?;
    let objective = objective.to_string();
    let exclude = exclude.unwrap_or_default();
    py.allow_threads(move || -> Result<(String, String), Failure> {
        let bench = match bench {
            None => Bench::default_bench(),
            Some(text) if std::path::Path::new(&text).is_file() => {
                Bench::from_toml_str(&std::fs::read_to_string(&text)?, &text)?
            }
            Some(text) => Bench::from_toml_str(&text, "bench")?,
        };
        let opts = DesignOptions {
            objective: Objective::parse(&objective)?,
            exclude: exclude
                .iter()
                .map(|g| parse_group(g))
                .collect::<Result<_, _>>()?,
            seed,
            calibration,
            cap_vs_default: (max_vs_default > 0.0).then_some(max_vs_default),
            restarts,
        };
        let quiet = |_: sinscal::design::Stage, _: usize, _: usize| {};
        let c = Candidates::prepare(&bench, &unit, &calibration, &quiet)?;
        let budget = budget_s.unwrap_or(c.default_duration_s);
        let d = sinscal::design::design(&c, budget, &opts, &quiet)?;
        Ok((
            d.plan.to_toml(),
            serde_json::to_string(&DesignDocument::new(&c, &d))?,
        ))
    })
    .map_err(fail)
}

type NavArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// Strapdown navigation of every operation: the output records
/// (t, op from 1, v_e, v_n, x_e, x_n, quaternion (N, 4) scalar first).
#[pyfunction]
#[pyo3(signature = (plan, imu, alignment = "self-align", format = None, log_spec = None))]
fn navigate<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    imu: &Bound<'py, PyAny>,
    alignment: &str,
    format: Option<String>,
    log_spec: Option<PathBuf>,
) -> PyResult<NavArrays<'py>> {
    let imu = imu_arg(imu)?;
    let src = imu.source(&LogArgs::new(format, log_spec))?;
    let log_opts = plan_log_options(&plan.inner, None)?;
    let mode = alignment
        .parse::<AlignmentMode>()
        .map_err(|e| value_err(format!("argument 'alignment': {e}")))?;
    let plan = plan.inner.clone();
    let records = py
        .allow_threads(move || -> Result<_, Failure> {
            let plan = timed(&plan, &src, &log_opts)?;
            let mut sink = RecordCollector::default();
            let opts = NavOptions {
                mode,
                check_units: true,
            };
            match &src {
                Source::Path(p, spec) => {
                    run_plan(&plan, open_path(p, spec, &log_opts)?, opts, &mut sink)?
                }
                Source::Arrays(a) => run_plan(&plan, a.samples(), opts, &mut sink)?,
            }
            Ok(sink.records)
        })
        .map_err(fail)?;
    let n = records.len();
    let col = |f: fn(&sinscal::nav::NavRecord) -> f64| {
        PyArray1::from_vec(py, records.iter().map(f).collect())
    };
    let q: Vec<f64> = records
        .iter()
        .flat_map(|r| {
            let q = r.attitude.quaternion();
            [q.w, q.i, q.j, q.k]
        })
        .collect();
    Ok((
        col(|r| r.t),
        PyArray1::from_vec(py, records.iter().map(|r| r.op as i64 + 1).collect()),
        col(|r| r.v_e),
        col(|r| r.v_n),
        col(|r| r.x_e),
        col(|r| r.x_n),
        PyArray1::from_vec(py, q).reshape([n, 4])?,
    ))
}

/// Noise identification (Allan deviation and noise-term fit) of a static
/// log, or of the rest segments of `plan` when given (as `sinscal noise`):
/// the noise document as JSON text. `sample_rate_hz` (without a plan) and
/// `vibration_sigma_m_s` (default: the plan's) as the command line's
/// `--sample-rate-hz` and `--vibration-sigma-m-s`.
// The Python keyword arguments, one by one.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (imu, plan = None, per_octave = 1, sample_rate_hz = None, format = None, log_spec = None, vibration_sigma_m_s = None))]
fn noise(
    py: Python<'_>,
    imu: &Bound<'_, PyAny>,
    plan: Option<&PyPlan>,
    per_octave: usize,
    sample_rate_hz: Option<f64>,
    format: Option<String>,
    log_spec: Option<PathBuf>,
    vibration_sigma_m_s: Option<f64>,
) -> PyResult<String> {
    use sinscal::noise::{self as nz, NoiseOptions};
    if per_octave == 0 {
        return Err(value_err(
            "argument 'per_octave': expected a positive integer".into(),
        ));
    }
    if let Some(v) = vibration_sigma_m_s {
        if !(v.is_finite() && v >= 0.0) {
            return Err(value_err(format!(
                "argument 'vibration_sigma_m_s': {v}: expected a velocity σ ≥ 0 in m/s"
            )));
        }
    }
    let nominal_dt = rate_dt(sample_rate_hz)?;
    let imu = imu_arg(imu)?;
    let src = imu.source(&LogArgs::new(format, log_spec))?;
    let plan = plan.map(|p| p.inner.clone());
    py.allow_threads(move || -> Result<String, Failure> {
        let mut opts = NoiseOptions {
            per_octave,
            nominal_dt,
            ..NoiseOptions::default()
        };
        let name = src.name();
        let mut src = src;
        let mut vibration = vibration_sigma_m_s;
        let segments = match &plan {
            Some(p) => {
                let plan = timed(p, &src, &LogOptions::default())?;
                let (segs, o) = nz::plan_rests(&plan, per_octave);
                opts = o;
                vibration = vibration.or(Some(plan.vibration_sigma));
                if let Source::Arrays(a) = &mut src {
                    if a.dt.is_none() {
                        a.nominal = 1.0 / plan.sample_rate_hz;
                    }
                }
                Some(segs)
            }
            None => None,
        };
        let report = match &src {
            Source::Path(p, spec) => nz::analyse(
                open_path(p, spec, &LogOptions::with_nominal_dt(opts.nominal_dt))?,
                &name,
                segments.as_deref(),
                &opts,
            )?,
            Source::Arrays(a) => nz::analyse(a.samples(), &name, segments.as_deref(), &opts)?,
        };
        Ok(serde_json::to_string(&NoiseDocument::new(
            &report, &name, vibration,
        ))?)
    })
    .map_err(fail)
}

/// Reads and validates a calibration.json: its text as the library writes it.
#[pyfunction]
fn read_calibration(path: PathBuf) -> PyResult<String> {
    CalibrationFile::read(&path)
        .map(|f| f.to_json())
        .map_err(|e| lib_err(&e))
}

/// Validates calibration JSON text (e.g. a dict from `to_dict`).
#[pyfunction]
#[pyo3(signature = (text, name = "<dict>"))]
fn parse_calibration(text: &str, name: &str) -> PyResult<String> {
    CalibrationFile::from_json_str(text, name)
        .map(|f| f.to_json())
        .map_err(|e| lib_err(&e))
}

/// The error of a calibration that cannot be inverted, naming its file.
fn singular(name: &str, e: sinscal::calibration::SingularCompensation) -> PyErr {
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
fn apply<'py>(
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
fn read_log<'py>(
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
fn implausible(calibration_json: &str, name: &str) -> PyResult<Option<String>> {
    let cal = CalibrationFile::from_json_str(calibration_json, name).map_err(|e| lib_err(&e))?;
    Ok(cal.plausible_estimates(name).err().map(|e| e.to_string()))
}

/// The compensation of a calibration in matrix form (as `sinscal
/// export`): the text of the file in `format` (`json`, `yaml`, `psins`).
#[pyfunction]
#[pyo3(signature = (calibration_json, format = "json", name = "<calibration>"))]
fn export(calibration_json: &str, format: &str, name: &str) -> PyResult<String> {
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
fn term_set(n: usize) -> PyResult<TermSet> {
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
fn parameters(terms: usize) -> PyResult<Vec<(&'static str, &'static str)>> {
    Ok(term_set(terms)?
        .params()
        .iter()
        .map(|p| (p.name(), p.unit()))
        .collect())
}

#[pymodule]
fn _sinscal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TOOL", sinscal::TOOL)?;
    m.add("SinscalError", m.py().get_type::<SinscalError>())?;
    m.add_function(wrap_pyfunction!(implausible, m)?)?;
    m.add_class::<PyPlan>()?;
    m.add_class::<PyUnit>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(navigate, m)?)?;
    m.add_function(wrap_pyfunction!(noise, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(read_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(parse_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(apply, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    Ok(())
}
