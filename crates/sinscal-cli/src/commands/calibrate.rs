//! `sinscal calibrate`: the telescopic Kalman filter (or the original
//! algorithm) on a log; prints the table, writes calibration.json
//! atomically; runs the noise-model check on the same pass.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use sinscal::calibration::file::{Algorithm, CalibrationFile, LinearizationEntry, SelfCheckEntry};
use sinscal::calibration::{calibrate_observed, CalibrationOptions, Linearization};
use sinscal::earth::WGS84_OMEGA;
use sinscal::imu::{AlignmentMode, Param, UnitSpec};
use sinscal::io::Outputs;
use sinscal::nav::{FanOut, UnusedWatch};
use sinscal::noise::{self, SensorKind};
use sinscal::plan::Plan;
use sinscal::report::tables::{estimate_table, original_table};

use crate::args::{at_least, load_plan, LogArgs};
use crate::exit::SelfCheckFailed;
use crate::imu_log::ImuLog;
use crate::output::{
    plan_input, refs, settle, significant, spinner, unit_file, unit_input, warn_unchecked_headings,
    warn_unobserved,
};

/// Arguments of `sinscal calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Plan file (TOML); the built-in default plan when absent. A plan
    /// without operation times is segmented from the log.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// IMU log (CSV, binary or PSINS; see --format); `-` reads standard input.
    #[arg(long)]
    pub imu: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Prior: a preset (nav, mems; nav-31, nav-46, mems-31, mems-46 with
    /// the extended terms) or a unit file with [prior] and [noise].
    #[arg(long, default_value = "nav")]
    pub prior: String,
    /// Output folder: calibration.json.
    #[arg(long)]
    pub out: PathBuf,
    /// The article's pure horizontal model: no |f| measurement, neither at
    /// the alignments nor at the rests.
    #[arg(long)]
    pub no_gravity_measurement: bool,
    /// Compensate and recalibrate, up to N passes in all, until the
    /// estimate converges; 1 = exactly one pass. Without it: one pass
    /// when the prior and the first estimate lie inside the envelope
    /// where one is enough (errors up to twice the nav preset's), else
    /// up to 10 (MEMS units need 3 to 5).
    #[arg(long, value_parser = at_least::<1>)]
    pub iterate: Option<usize>,
    /// Replace samples beyond the sensor range the plan implies (spikes)
    /// by the previous sample's rates, and count them, instead of
    /// failing.
    #[arg(long)]
    pub reject_outliers: bool,
    /// Alignment: self-align or bench-heading (default: the prior's).
    #[arg(long)]
    pub alignment: Option<AlignmentMode>,
    /// Print the result as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// telescopic (the Kalman filter on all 27) or original (the
    /// short-time per-operation algorithm, for comparison).
    #[arg(long, default_value = "telescopic")]
    pub algorithm: Algorithm,
    /// A failed self-check writes no calibration file (exit code 3 as
    /// without it). The checks: the innovation test (two-sided χ² at 1%,
    /// per operation and overall) and, with one pass, the one-pass envelope
    /// (errors up to twice the nav preset's). Without this flag a failed
    /// check writes the file with the failure recorded (`self_check`) and
    /// exits with 3.
    #[arg(long, conflicts_with = "accept_failed_checks")]
    pub strict: bool,
    /// A failed self-check is a warning only: the file is written (the
    /// failure recorded) and the exit code is 0.
    #[arg(long)]
    pub accept_failed_checks: bool,
}

/// What a failed self-check does to a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum OnFailedCheck {
    /// No file; exit code 3.
    Refuse,
    /// The file with the failure recorded; exit code 3.
    Record,
    /// The file with the failure recorded; exit code 0.
    Accept,
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    let files = [
        args.plan.as_deref(),
        Some(&args.imu),
        args.log.log_spec.as_deref(),
        unit_file(&args.prior),
    ];
    settle(&files, &[Some(&args.out)])?;
    let unit = UnitSpec::load(&args.prior)?;
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.gravity_measurement = !args.no_gravity_measurement;
    if let Some(n) = args.iterate {
        opts.max_iterations = n;
        opts.auto_iterate = false;
    }
    if let Some(a) = args.alignment {
        opts.alignment = a;
    }
    let mut inputs = plan_input(args.plan.as_deref());
    inputs.push((args.imu.clone(), "log"));
    let log = ImuLog::resolve(&args.imu, &args.log)?;
    inputs.extend(log.spec_input());
    inputs.extend(unit_input(&args.prior));
    let plan = load_plan(args.plan.as_deref())?;
    if args.algorithm == Algorithm::Original {
        // Refused before the log is read (or segmented).
        sinscal::original::check_base_terms(&unit)?;
        sinscal::original::check_plan(&plan)?;
    }
    let log = log.for_plan(&plan, Some(&unit), args.reject_outliers)?;
    Outputs::new(&refs(&inputs)).check_planned(&args.out.join("calibration.json"))?;
    let passes = match args.algorithm {
        Algorithm::Telescopic => args.iterate.unwrap_or(1),
        Algorithm::Original => 1,
    };
    log.check_passes(passes, "--iterate")?;
    if log.is_stream() {
        // Read once: one pass, and the envelope check warns.
        opts.auto_iterate = false;
    }
    let on_failure = if args.strict {
        OnFailedCheck::Refuse
    } else if args.accept_failed_checks {
        OnFailedCheck::Accept
    } else {
        OnFailedCheck::Record
    };
    let result = log.timed(plan).and_then(|plan| {
        let job = CalibrateJob {
            plan: &plan,
            unit: &unit,
            opts: &opts,
            log: &log,
            out: &args.out,
            as_json: args.json,
        };
        match args.algorithm {
            // The noise check runs on the calibration's own pass.
            Algorithm::Telescopic => calibrate(&job, on_failure),
            Algorithm::Original => calibrate_original(&job, on_failure),
        }
    });
    result.map_err(|e| log.explain(e))?;
    log.print_summary();
    Ok(())
}

/// Warns when self-alignment is asked of gyros that cannot gyrocompass.
fn alignment_warning(plan: &Plan, unit: &UnitSpec, mode: AlignmentMode) -> Option<String> {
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

/// What one `calibrate` run works on, whichever the algorithm.
struct CalibrateJob<'a> {
    plan: &'a Plan,
    unit: &'a UnitSpec,
    opts: &'a CalibrationOptions,
    log: &'a ImuLog,
    out: &'a Path,
    as_json: bool,
}

fn calibrate(job: &CalibrateJob, on_failure: OnFailedCheck) -> Result<()> {
    let CalibrateJob {
        plan,
        unit,
        opts,
        log,
        out,
        as_json,
    } = *job;
    let imu = log.path();
    if let Some(w) = alignment_warning(plan, unit, opts.alignment) {
        eprintln!("{w}");
    }
    let pb = spinner("calibrating: alignment, navigation, telescopic Kalman filter");
    // The noise-model check watches the first pass (so a pipe is checked too).
    let mut check = noise_check(plan, unit, imu);
    let source = || log.open();
    // And which samples no operation used.
    let mut watch = UnusedWatch::default();
    let result = match check.as_mut() {
        Some(c) => {
            let mut both = FanOut {
                first: &mut watch,
                second: c,
            };
            calibrate_observed(plan, unit, opts, source, &mut both)
        }
        None => calibrate_observed(plan, unit, opts, source, &mut watch),
    }
    .with_context(|| format!("calibrating {}", imu.display()));
    pb.finish_and_clear();
    let result = result?;
    if let Some(w) = watch
        .unused
        .and_then(|u| u.warning(&imu.display().to_string(), plan))
    {
        eprintln!("warning: {w}");
    }
    if opts.check_orientation {
        warn_unchecked_headings(plan, unit);
    }
    if let Some(c) = check {
        print_noise_check(c.finish(), imu);
    }
    let doc =
        CalibrationFile::from_telescopic(plan, unit, opts, &result, &imu.display().to_string());
    // The advice that fits this run, beside what the file records.
    let advice = if result.linearization.implausible_first {
        ""
    } else if log.is_stream() {
        "; a pipe can be read only once: save the log to a file, and calibrate leaves --iterate out"
    } else {
        "; leave --iterate out (iterated by itself outside the envelope) or give --iterate N"
    };
    let failed: Vec<String> = doc
        .failed_checks()
        .iter()
        .map(|c| match c.check.as_str() {
            "linearization" => format!("{}: {}{advice}", imu.display(), c.message),
            _ => c.message.clone(),
        })
        .collect();
    if on_failure == OnFailedCheck::Refuse && !failed.is_empty() {
        return Err(SelfCheckFailed::refused(&failed).into());
    }
    for f in &failed {
        eprintln!("warning: {f}");
    }
    let Some(path) = write_calibration(&doc, out, as_json)? else {
        return failed_check_exit(&failed, &out.join("calibration.json"), on_failure);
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
            inn.per_test_text(),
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
    failed_check_exit(&failed, &path, on_failure)
}

/// The end of a run whose file is written: exit code 3 when a check failed
/// (unless accepted).
fn failed_check_exit(failed: &[String], path: &Path, on_failure: OnFailedCheck) -> Result<()> {
    if failed.is_empty() || on_failure == OnFailedCheck::Accept {
        return Ok(());
    }
    Err(SelfCheckFailed::recorded(failed, path).into())
}

/// `calibrate --algorithm original`: the per-operation short-time algorithm
/// (docs/comparison.md). Parameters it does not estimate are written with
/// `"estimated": false`, estimate 0 and their prior σ.
fn calibrate_original(job: &CalibrateJob, on_failure: OnFailedCheck) -> Result<()> {
    let imu = job.log.path();
    let reader = job.log.open()?;
    // The noise-model check watches the same pass (a pipe is checked too).
    let mut check = noise_check(job.plan, job.unit, imu);
    let r = match check.as_mut() {
        Some(c) => {
            sinscal::original::calibrate_original_observed(job.plan, job.unit, job.opts, reader, c)
        }
        None => sinscal::original::calibrate_original(job.plan, job.unit, job.opts, reader),
    }
    .with_context(|| format!("calibrating {} (original algorithm)", imu.display()))?;
    if job.opts.check_orientation {
        warn_unchecked_headings(job.plan, job.unit);
    }
    if let Some(c) = check {
        print_noise_check(c.finish(), imu);
    }
    let mut doc = r.to_file(job.plan, job.unit, &imu.display().to_string());
    // One pass of linear formulas: the same envelope as the filter's.
    let lin = Linearization::check(job.unit, &doc.estimates());
    doc.linearization = Some(LinearizationEntry::new(&lin));
    doc.self_check = Some(SelfCheckEntry::new(None, lin.outside()));
    let failed: Vec<String> = doc
        .failed_checks()
        .iter()
        .map(|c| {
            let why = c.message.strip_prefix("one pass only: ").unwrap_or(&c.message);
            format!(
                "{}: one pass only (the original algorithm): {why}; the telescopic filter (the default algorithm) iterates",
                imu.display(),
            )
        })
        .collect();
    if on_failure == OnFailedCheck::Refuse && !failed.is_empty() {
        return Err(SelfCheckFailed::refused(&failed).into());
    }
    for f in &failed {
        eprintln!("warning: {f}");
    }
    let Some(path) = write_calibration(&doc, job.out, job.as_json)? else {
        return failed_check_exit(&failed, &job.out.join("calibration.json"), on_failure);
    };
    print!("{}", original_table(&r));
    println!(
        "estimated {} of 27 parameters; calibration -> {}",
        r.selection.params.len(),
        path.display()
    );
    failed_check_exit(&failed, &path, on_failure)
}

/// Writes `out/calibration.json`; with `as_json` prints it and returns
/// None, else returns its path (for the text summary).
fn write_calibration(doc: &CalibrationFile, out: &Path, as_json: bool) -> Result<Option<PathBuf>> {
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

/// The noise check to run beside a calibration of `imu`, or None when the
/// unit has no white noise to check.
fn noise_check(plan: &Plan, unit: &UnitSpec, imu: &Path) -> Option<noise::WhiteNoiseCheck> {
    (unit.arw > 0.0 || unit.vrw > 0.0)
        .then(|| noise::WhiteNoiseCheck::new(plan, unit, &imu.display().to_string()))
}

/// Prints the noise check's warnings (one per sensor that disagrees with
/// the prior), or why it was skipped.
fn print_noise_check(checks: Result<Vec<noise::WhiteCheck>, noise::NoiseError>, imu: &Path) {
    let checks = match checks {
        Ok(c) => c,
        Err(e) => {
            eprintln!("warning: noise-model check skipped: {e}");
            return;
        }
    };
    for c in checks.iter().filter(|c| !c.agrees) {
        eprintln!("{}", noise_check_warning(c, imu));
    }
}

/// The warning of a sensor whose prior white noise the alignments
/// contradict, in °/√h or m/s/√h with significant digits.
fn noise_check_warning(c: &noise::WhiteCheck, imu: &Path) -> String {
    let (name, unit_name, f) = match c.kind {
        SensorKind::Gyro => ("ARW", "°/√h", std::f64::consts::PI / 180.0 / 60.0),
        SensorKind::Accel => ("VRW", "m/s/√h", 1.0 / 60.0),
    };
    format!(
        "warning: {}: white noise from the alignments is {} ± {} {unit_name} (±{:.2}σ, 1 % false alarms over the six sensors), the prior's {name} is {} {unit_name}: the filter's σ assume the wrong noise; measure it with `sinscal noise --imu {} --plan PLAN` and calibrate with --prior its noise-unit.toml",
        c.sensor,
        significant(c.fitted / f, 3),
        significant(c.half_width / f, 2),
        noise::CHECK_Z,
        significant(c.prior / f, 3),
        imu.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_warning_prints_significant_digits() {
        let arw = std::f64::consts::PI / 180.0 / 60.0;
        let c = noise::WhiteCheck {
            sensor: "gyro_x",
            kind: SensorKind::Gyro,
            fitted: 0.00304 * arw,
            sigma: 1.1e-5 * arw,
            prior: 0.0030 * arw,
            half_width: 3.4e-5 * arw,
            agrees: false,
        };
        let text = noise_check_warning(&c, Path::new("run1/imu.csv"));
        assert!(
            text.contains("is 0.00304 ± 3.4e-5 °/√h") && text.contains("ARW is 0.00300 °/√h"),
            "{text}"
        );
        assert!(!text.contains("0.0000 "), "{text}");
    }
}
