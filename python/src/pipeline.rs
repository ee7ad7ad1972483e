//! The calls that run the pipeline: simulate, calibrate, analyze,
//! design, navigate, noise; each releases the GIL while the library
//! works and hands results back as the library's documents.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use sinscal::calibration::detailed::calibrate_detailed;
use sinscal::calibration::file::CalibrationFile;
use sinscal::calibration::{calibrate as run_calibration, CalibrationOptions};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::LogOptions;
use sinscal::nav::{NavOptions, RecordCollector};
use sinscal::orientation::{run_checked, GuardError};
use sinscal::plan::Plan;
use sinscal::session::{
    check_simulated, simulation_bounds, AnalysisDocument, DesignDocument, NoiseDocument,
    SimulationConflict,
};
use sinscal::sim::truth_file::TruthFile;

use crate::classes::{PyPlan, PyUnit};
use crate::errors::{fail, value_err, Failure};
use crate::samples::{
    imu_arg, open_path, plan_log_options, rate_dt, timed, vec3_array, LogArgs, SimArrays, Source,
};

/// The calibration options of the Python arguments, as the command
/// line's flags set them.
pub(crate) fn options(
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

/// Simulates `plan` with `unit`: ((t, dtheta, dv, dt), truth.json text, timed plan).
#[pyfunction]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    unit: &PyUnit,
    seed: u64,
) -> PyResult<(SimArrays<'py>, String, PyPlan)> {
    let (plan, unit) = (plan.inner.clone(), unit.inner.clone());
    let (cols, truth, timed) = py
        .allow_threads(move || -> Result<_, Failure> {
            let truth = sinscal::sim::draw_truth(&plan, &unit, seed);
            let (mut t, mut dt, mut th, mut dv) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            // Refused where calibrate with this unit would refuse the log.
            let bounds = simulation_bounds(&plan, &unit)?;
            let run = sinscal::sim::simulate(&plan, &unit, &truth, seed, |s| {
                check_simulated(&bounds, &unit, s)?;
                t.push(s.t);
                dt.push(s.dt);
                th.extend_from_slice(s.dtheta.as_slice());
                dv.extend_from_slice(s.dv.as_slice());
                Ok::<(), SimulationConflict>(())
            })?;
            let truth = TruthFile::new(&truth, &unit, seed).to_json();
            Ok(((t, th, dv, dt), truth, run.plan))
        })
        .map_err(fail)?;
    let n = cols.0.len();
    let arrays = (
        PyArray1::from_vec(py, cols.0),
        vec3_array(py, cols.1, n)?,
        vec3_array(py, cols.2, n)?,
        PyArray1::from_vec(py, cols.3),
    );
    Ok((arrays, truth, PyPlan { inner: timed }))
}

pub(crate) type History<'py> = Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)>;

/// Calibrates: (calibration.json text, innovation statistics JSON, σ
/// history (t, σ (M, n) with n the unit's parameters) or None). A log file
/// is read as `sinscal calibrate` reads it (format, description, the
/// plan's rate limit, interval and sensor bounds).
// The Python keyword arguments, one by one.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (plan, prior, imu, iterate = None, gravity_measurement = true, alignment = None, history_stride = None, format = None, log_spec = None))]
pub(crate) fn calibrate<'py>(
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
pub(crate) fn innovation_json(r: &sinscal::CalibrationResult) -> String {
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
pub(crate) fn analyze(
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
pub(crate) fn design(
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

pub(crate) type NavArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// [`run_checked`] into a record collector: the records, or why not.
fn navigate_checked<I>(
    plan: &Plan,
    unit: &UnitSpec,
    samples: I,
    opts: NavOptions,
) -> Result<Vec<sinscal::nav::NavRecord>, Failure>
where
    I: IntoIterator<Item = Result<sinscal::io::ImuSample, sinscal::io::LogError>>,
{
    let mut sink = RecordCollector::default();
    match run_checked(plan, unit, samples, opts, &mut sink) {
        Ok(_) => Ok(sink.records),
        Err(GuardError::Inner(e)) => Err(e.into()),
        Err(GuardError::Orientation(e)) => Err(e.into()),
    }
}

/// Strapdown navigation of every operation: the output records
/// (t, op from 1, v_e, v_n, x_e, x_n, quaternion (N, 4) scalar first).
/// The plan is checked against the log first, as `sinscal navigate`
/// checks it, with the bounds of `prior` (default the mems preset).
#[pyfunction]
#[pyo3(signature = (plan, imu, alignment = "self-align", format = None, log_spec = None, prior = None))]
pub(crate) fn navigate<'py>(
    py: Python<'py>,
    plan: &PyPlan,
    imu: &Bound<'py, PyAny>,
    alignment: &str,
    format: Option<String>,
    log_spec: Option<PathBuf>,
    prior: Option<&PyUnit>,
) -> PyResult<NavArrays<'py>> {
    let unit = prior.map_or_else(
        || UnitSpec::preset("mems").expect("a built-in preset"),
        |u| u.inner.clone(),
    );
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
            let opts = NavOptions {
                mode,
                check_units: true,
            };
            match &src {
                Source::Path(p, spec) => {
                    navigate_checked(&plan, &unit, open_path(p, spec, &log_opts)?, opts)
                }
                Source::Arrays(a) => navigate_checked(&plan, &unit, a.samples(), opts),
            }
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
pub(crate) fn noise(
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
