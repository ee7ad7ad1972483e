//! The `calibrate` and `analyze` commands: run the library, print tables,
//! write JSON atomically.

use std::path::Path;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::io::IsTerminal;

use sinscal::analysis::{analyze_sweep, Analysis};
use sinscal::calibration::file::{CalibrationFile, InnovationEntry, LinearizationEntry};
use sinscal::calibration::{
    calibrate as run_calibration, calibrate_observed, CalibrationOptions, Linearization,
    WeakDirection,
};
use sinscal::earth::WGS84_OMEGA;
use sinscal::imu::{AlignmentMode, Param, UnitSpec};
use sinscal::plan::Plan;
use sinscal::report::tables::{analysis_table, estimate_table, original_table};

fn weak_json(w: &[WeakDirection]) -> Value {
    Value::Array(
        w.iter()
            .map(|d| {
                json!({
                    "ratio": d.ratio,
                    "combination": d.combination.iter().map(|(n, c)| json!({"name": n, "coefficient": c})).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}

/// Warns when self-alignment is asked of gyros that cannot gyrocompass.
pub fn alignment_warning(plan: &Plan, unit: &UnitSpec, mode: AlignmentMode) -> Option<String> {
    let limit = 0.1 * WGS84_OMEGA * plan.site.lat_rad.cos();
    let worst = (0..3)
        .map(|j| unit.prior_sigma[Param::BGx.index() + j])
        .fold(0.0, f64::max);
    (mode == AlignmentMode::SelfAlign && worst > limit).then(|| {
        format!(
            "warning: self-alignment with a gyro bias prior of {:.3} deg/h, above 0.1·Ω·cosL = {:.3} deg/h: the heading from gyrocompassing is meaningless; use --alignment bench-heading",
            worst.to_degrees() * 3600.0,
            limit.to_degrees() * 3600.0
        )
    })
}

/// A calibration whose self-check failed under `--strict` (its innovation
/// test, or one pass outside the one-pass envelope): exit code 3.
#[derive(Debug)]
pub struct SelfCheckFailed(pub String);

impl std::fmt::Display for SelfCheckFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (--strict: no calibration written)", self.0)
    }
}

impl std::error::Error for SelfCheckFailed {}

/// ", N tests at x% each" when the file's tests are one family.
fn per_test(inn: &InnovationEntry) -> String {
    inn.per_test_significance.map_or(String::new(), |a| {
        let m = inn.per_operation.len() + usize::from(inn.overall.is_some());
        format!(" for all {m} tests together, each at {:.3}%", 100.0 * a)
    })
}

/// What failed in an innovation test, for a warning or an error.
fn innovation_failure(inn: &InnovationEntry) -> String {
    let ops = inn.failed_operations();
    let overall = inn.overall.as_ref().map_or(String::new(), |o| {
        format!(
            "overall NIS/dof = {:.3} ({}); ",
            o.nis / o.dof as f64,
            if o.passed { "inside" } else { "outside" }
        )
    });
    let worst = inn.worst.first().map_or(String::new(), |w| {
        format!(
            "; the largest normalized innovation is {:.1} ({} at t_nav = {:.2} s in operation {})",
            w.normalized, w.measurement, w.t_nav_s, w.operation
        )
    });
    format!(
        "the innovation test failed at {}% significance{}: {overall}operations outside their χ² band: {}{worst}. The data do not fit the model there (a spike, a mislabelled orientation, a wrong noise prior or sample rate)",
        100.0 * inn.significance,
        per_test(inn),
        if ops.is_empty() { "none".to_string() } else { ops.iter().map(|o| o.to_string()).collect::<Vec<_>>().join(", ") }
    )
}

/// What one `calibrate` run works on, whichever the algorithm.
pub struct CalibrateJob<'a> {
    pub plan: &'a Plan,
    pub unit: &'a UnitSpec,
    pub opts: &'a CalibrationOptions,
    pub imu: &'a Path,
    pub out: &'a Path,
    pub as_json: bool,
}

pub fn calibrate(job: &CalibrateJob, strict: bool) -> Result<()> {
    let CalibrateJob {
        plan,
        unit,
        opts,
        imu,
        out,
        as_json,
    } = *job;
    if let Some(w) = alignment_warning(plan, unit, opts.alignment) {
        eprintln!("{w}");
    }
    let pb = spinner("calibrating: alignment, navigation, telescopic Kalman filter");
    // The noise-model check watches the first pass (so a pipe is checked too).
    let mut check = crate::cmd_noise::noise_check(plan, unit, imu);
    let source = || crate::open_imu(imu);
    let result = match check.as_mut() {
        Some(c) => calibrate_observed(plan, unit, opts, source, c),
        None => run_calibration(plan, unit, opts, source),
    }
    .with_context(|| format!("calibrating {}", imu.display()));
    pb.finish_and_clear();
    let result = result?;
    if let Some(c) = check {
        crate::cmd_noise::print_noise_check(c.finish(), imu);
    }
    let doc =
        CalibrationFile::from_telescopic(plan, unit, opts, &result, &imu.display().to_string());
    let failure = doc
        .innovations
        .as_ref()
        .filter(|i| !i.passed())
        .map(innovation_failure);
    if let Some(f) = &failure {
        if strict {
            return Err(SelfCheckFailed(f.clone()).into());
        }
        eprintln!("warning: {f}");
    }
    if let Some(why) = result.linearization.outside() {
        let advice = if result.linearization.implausible_first {
            ""
        } else if crate::is_stream(imu) {
            "; a pipe can be read only once: save the log to a file, and calibrate leaves --iterate out"
        } else {
            "; leave --iterate out (iterated by itself outside the envelope) or give --iterate N"
        };
        let why = format!("{}: one pass only: {why}{advice}", imu.display());
        if strict {
            return Err(SelfCheckFailed(why).into());
        }
        eprintln!("warning: {why}");
    }
    let Some(path) = write_calibration(&doc, out, as_json)? else {
        return Ok(());
    };
    print!("{}", estimate_table(&result));
    if let Some(inn) = &doc.innovations {
        let overall = inn
            .overall
            .as_ref()
            .map_or("no measurements".to_string(), |o| {
                format!(
                    "NIS/dof = {:.3} over {} measurements",
                    o.nis / o.dof as f64,
                    o.dof
                )
            });
        println!(
            "innovation test ({}% two-sided χ²{}): {overall}; {} of {} operations inside their band",
            100.0 * inn.significance,
            per_test(inn),
            inn.per_operation.iter().filter(|o| o.passed).count(),
            inn.per_operation.len()
        );
    }
    warn_unobserved(result.layout.n_params(), &result.prior_sigma, |i| {
        result.posterior.sigma(i)
    });
    println!(
        "iterations: {}; calibration -> {}",
        result.iterations,
        path.display()
    );
    Ok(())
}

/// Warns about poorly observed parameters (δg, a nuisance, is left out).
fn warn_unobserved(n_params: usize, prior: &[f64], post: impl Fn(usize) -> f64) {
    for (i, &p) in prior.iter().enumerate().take(n_params) {
        if post(i) > 0.9 * p {
            let name = Param::EXTENDED[i].name();
            eprintln!("warning: {name} is not observable in this plan (posterior σ = {:.0}% of the prior)", 100.0 * post(i) / p);
        }
    }
}

pub fn analyze(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    taus: &[f64],
    as_json: bool,
) -> Result<()> {
    let taus: Vec<Option<f64>> = if taus.is_empty() {
        vec![None]
    } else {
        taus.iter().map(|&t| Some(t)).collect()
    };
    let runs: Vec<Analysis> = analyze_sweep(plan, unit, opts, &taus)?;
    if as_json {
        let doc = json!({"runs": runs.iter().map(|a| json!({
            "tau": a.tau_s.unwrap_or_else(|| plan.operations.first().map_or(0.0, |o| o.nav_s())),
            "parameters": a.rows.iter().map(|r| json!({"name": r.name, "unit": r.unit, "prior_sigma": r.prior_sigma, "posterior_sigma": r.posterior_sigma})).collect::<Vec<_>>(),
            "weakest": weak_json(&a.weakest),
        })).collect::<Vec<_>>()});
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    for a in &runs {
        print!("{}", analysis_table(a));
        warn_unobserved(
            unit.terms.n_params(),
            &a.rows.iter().map(|r| r.prior_sigma).collect::<Vec<_>>(),
            |i| a.rows[i].posterior_sigma,
        );
    }
    Ok(())
}

/// `calibrate --algorithm original`: the per-operation short-time algorithm
/// (docs/comparison.md). Parameters it does not estimate are written with
/// `"estimated": false`, estimate 0 and their prior σ.
pub fn calibrate_original(job: &CalibrateJob, strict: bool) -> Result<()> {
    let imu = job.imu;
    let reader = crate::open_imu(imu)?;
    // The noise-model check watches the same pass (a pipe is checked too).
    let mut check = crate::cmd_noise::noise_check(job.plan, job.unit, imu);
    let r = match check.as_mut() {
        Some(c) => {
            sinscal::baseline::calibrate_original_observed(job.plan, job.unit, job.opts, reader, c)
        }
        None => sinscal::baseline::calibrate_original(job.plan, job.unit, job.opts, reader),
    }
    .with_context(|| format!("calibrating {} (original algorithm)", imu.display()))?;
    if let Some(c) = check {
        crate::cmd_noise::print_noise_check(c.finish(), imu);
    }
    let mut doc = r.to_file(job.plan, job.unit, &imu.display().to_string());
    // One pass of linear formulas: the same envelope as the filter's.
    let lin = Linearization::check(job.unit, &doc.estimates());
    doc.linearization = Some(LinearizationEntry::new(&lin));
    if let Some(why) = lin.outside() {
        let why = format!(
            "{}: one pass only (the original algorithm): {why}; the telescopic filter (the default algorithm) iterates",
            imu.display()
        );
        if strict {
            return Err(SelfCheckFailed(why).into());
        }
        eprintln!("warning: {why}");
    }
    let Some(path) = write_calibration(&doc, job.out, job.as_json)? else {
        return Ok(());
    };
    print!("{}", original_table(&r));
    println!(
        "estimated {} of 27 parameters; calibration -> {}",
        r.selection.params.len(),
        path.display()
    );
    Ok(())
}

/// Writes `out/calibration.json`; with `as_json` prints it and returns
/// None, else returns its path (for the text summary).
fn write_calibration(
    doc: &CalibrationFile,
    out: &Path,
    as_json: bool,
) -> Result<Option<std::path::PathBuf>> {
    sinscal::io::output::prepare(out, &["calibration.json"], &[])?;
    let path = out.join("calibration.json");
    doc.write(&path)
        .with_context(|| format!("{}: write failed", path.display()))?;
    if as_json {
        println!("{}", doc.to_json());
        return Ok(None);
    }
    Ok(Some(path))
}

/// A spinner on a terminal only (hidden when stderr is not a TTY).
pub fn spinner(msg: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}
