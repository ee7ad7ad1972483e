//! Argument types the commands share: the value parsers clap calls, the
//! flags of a command that reads an IMU log, and the plan argument.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use sinscal::calibration::file::CalibrationFile;
use sinscal::imu::ParamVector;
use sinscal::io::LogFormat;
use sinscal::plan::Plan;

/// A count of at least `N` (for clap: refused while parsing the arguments).
pub fn at_least<const N: usize>(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if n >= N => Ok(n),
        Ok(n) => Err(format!("{n} is too small: expected at least {N}")),
        Err(_) => Err(format!(
            "'{text}' is not a whole number: expected at least {N}"
        )),
    }
}

/// A positive, finite number of seconds (for clap).
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "'{text}' is not a duration: expected a positive finite number of seconds"
        )),
    }
}

/// A positive, finite rate in Hz (for clap).
pub fn positive_rate(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "'{text}' is not a rate: expected a positive number of Hz"
        )),
    }
}

/// A velocity σ ≥ 0, finite, in m/s (for clap).
pub fn velocity_sigma(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "'{text}' is not a velocity σ: expected a finite number of m/s, 0 or more"
        )),
    }
}

/// A log format by name (for clap).
pub fn log_format(text: &str) -> Result<LogFormat, String> {
    LogFormat::from_name(text)
        .ok_or_else(|| format!("'{text}' is not a log format: expected csv, bin or psins"))
}

/// How a command's IMU log is read: its format and its description.
#[derive(clap::Args, Clone, Default)]
pub struct LogArgs {
    /// Log format: csv, bin (sinscal binary) or psins (PSINS float32: 7
    /// columns dθ, dv, t). Default: the log description's, else detected
    /// (the binary magic, a .bin or .psins name, else CSV).
    #[arg(long, value_parser = log_format)]
    pub format: Option<LogFormat>,
    /// Log description (TOML: format, sample rate, CSV column map and
    /// units; docs/formats.md). Default: <log>.toml beside the log, e.g.
    /// imu.csv.toml, when it exists.
    #[arg(long)]
    pub log_spec: Option<PathBuf>,
}

/// The plan of `--plan`, or the built-in default plan.
pub fn load_plan(path: Option<&Path>) -> Result<Plan> {
    Ok(match path {
        Some(p) => Plan::from_path(p)?,
        None => Plan::default_plan(),
    })
}

/// The estimates of the calibration file of `--calibration`, checked by
/// [`CalibrationFile::plausible_estimates`] (with `--force`, a failed
/// check is a warning).
pub fn plausible_estimates(path: &Path, force: bool) -> Result<ParamVector> {
    let file = CalibrationFile::read(path)?;
    for c in file.failed_checks() {
        eprintln!(
            "warning: {}: the calibration failed its self-check ({}): {}",
            path.display(),
            c.check,
            c.message
        );
    }
    match file.plausible_estimates(&path.display().to_string()) {
        Ok(p) => Ok(p),
        Err(e) if force => {
            eprintln!("warning: {e}; used anyway (--force)");
            Ok(*e.estimates)
        }
        Err(e) => bail!("{e}; check the file, or pass --force to use it anyway"),
    }
}
