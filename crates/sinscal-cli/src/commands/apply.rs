//! `sinscal apply`: compensate a log with the estimates of a calibration
//! file. The log streams (never held in memory); the output is written
//! atomically.

use std::path::PathBuf;

use anyhow::{Context, Result};

use sinscal::calibration::Compensator;
use sinscal::imu::InstrumentErrors;
use sinscal::io::LogFormat;

use crate::args::{plausible_estimates, positive_rate, LogArgs};
use crate::imu_log::ImuLog;
use crate::output::settle;

/// Arguments of `sinscal apply`.
#[derive(clap::Args)]
pub struct ApplyArgs {
    /// Calibration file written by `sinscal calibrate` (calibration.json).
    #[arg(long)]
    pub calibration: PathBuf,
    /// IMU log to compensate (any format, see --format); `-` reads
    /// standard input.
    #[arg(long)]
    pub imu: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Compensated log; binary when named .bin, CSV otherwise. Never an
    /// input; a symbolic link is written through.
    #[arg(long)]
    pub out: PathBuf,
    /// Nominal sample rate (Hz): the interval of the first sample and of a
    /// sample after a gap; default: the median of the log's first time
    /// differences. A rate the time stamps contradict (their mean interval
    /// over the first 64 differences, to 0.1 % and their rounding) is an
    /// error naming both.
    #[arg(long, value_parser = positive_rate)]
    pub sample_rate_hz: Option<f64>,
    /// Use estimates beyond 10 times their prior σ (refused otherwise: a
    /// value in the wrong unit, or a failed calibration).
    #[arg(long)]
    pub force: bool,
    /// The plan the log was recorded with: the size effect's ω̇ is then the
    /// plan's nominal one (no gyro noise in the compensated accelerometers);
    /// without it, the change of the rate tracked at 5 Hz. A plan without
    /// start_s times is segmented against the log first (a second pass).
    /// Its sample_rate_hz must match the time stamps, as the flag's.
    #[arg(long)]
    pub plan: Option<PathBuf>,
}

/// `sinscal apply`: the log an error-free unit would have written, by
/// inverting the error model (size effect and every extended term the file
/// carries included) with the estimates.
pub fn run(args: ApplyArgs) -> Result<()> {
    let files = [
        Some(args.calibration.as_path()),
        Some(&args.imu),
        args.log.log_spec.as_deref(),
        args.plan.as_deref(),
        Some(&args.out),
    ];
    settle(&files, &[])?;
    let p = plausible_estimates(&args.calibration, args.force)?;
    let format = LogFormat::from_extension(&args.out).unwrap_or(LogFormat::Csv);
    let mut comp = Compensator::try_new(InstrumentErrors::new(p))
        .with_context(|| format!("{}: cannot compensate with it", args.calibration.display()))?;
    let mut log = ImuLog::resolve(&args.imu, &args.log)?;
    let spec_file = log.spec_input();
    let mut inputs = vec![
        (args.imu.as_path(), "log"),
        (args.calibration.as_path(), "calibration file"),
    ];
    if let Some((p, w)) = &spec_file {
        inputs.push((p.as_path(), w));
    }
    let rate_source = match &args.plan {
        Some(path) => {
            inputs.push((path.as_path(), "plan"));
            let plan = sinscal::plan::Plan::from_path(path)?;
            log.recorded_for(&plan);
            let plan = log.timed(plan)?;
            comp = comp.with_plan(&plan);
            format!("size-effect ω̇ from the plan {}", plan.name)
        }
        None => format!(
            "size-effect ω̇ from the rate tracked at {} Hz (no --plan)",
            sinscal::calibration::RATE_SMOOTHING_HZ
        ),
    };
    let (n, _) = log
        .transcode(&args.out, format, None, args.sample_rate_hz, &inputs, |s| {
            comp.apply(s)
        })
        .with_context(|| format!("compensating {}", args.imu.display()))?;
    log.print_summary();
    println!(
        "compensated {n} samples with {} -> {} ({}; {rate_source})",
        args.calibration.display(),
        args.out.display(),
        format.name()
    );
    Ok(())
}
