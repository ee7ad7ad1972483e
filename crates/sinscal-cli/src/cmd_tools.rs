//! The `apply` and `convert` commands: compensate a log with the estimates
//! of a calibration file, and convert logs between CSV and binary. Both
//! stream (the log is never held in memory) and write atomically.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use sinscal::calibration::file::CalibrationFile;
use sinscal::imu::{Compensator, InstrumentErrors, Param, ParamVector, UnitSpec};
use sinscal::io::{open_log_with, LogFormat, LogOptions, LogWriter, Outputs};

/// Arguments of `sinscal apply`.
#[derive(clap::Args)]
pub struct ApplyArgs {
    /// Calibration file written by `sinscal calibrate` (calibration.json).
    #[arg(long)]
    pub calibration: PathBuf,
    /// IMU log to compensate (CSV, or binary: by its magic or a .bin
    /// name); `-` reads standard input.
    #[arg(long)]
    pub imu: PathBuf,
    /// Compensated log; binary when named .bin, CSV otherwise. Never an
    /// input; a symbolic link is written through.
    #[arg(long)]
    pub out: PathBuf,
    /// Nominal sample rate (Hz): the interval of the first sample and of a
    /// sample after a gap; default: the median of the log's first time
    /// differences.
    #[arg(long, value_parser = positive_rate)]
    pub sample_rate_hz: Option<f64>,
    /// Use estimates beyond 10 times their prior σ (refused otherwise: a
    /// value in the wrong unit, or a failed calibration).
    #[arg(long)]
    pub force: bool,
}

/// A positive, finite rate in Hz (for clap).
fn positive_rate(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "'{text}' is not a rate: expected a positive number of Hz"
        )),
    }
}

/// How many prior σ an estimate may be from zero before `apply` refuses it.
pub const APPLY_MAX_PRIOR_SIGMAS: f64 = 10.0;

/// Arguments of `sinscal convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input log (CSV, or binary: by its magic or a .bin name).
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Output log: .csv or .bin.
    #[arg(long)]
    pub out: PathBuf,
    /// Nominal sample rate (Hz), as for `apply`.
    #[arg(long, value_parser = positive_rate)]
    pub sample_rate_hz: Option<f64>,
}

/// Refuses estimates beyond [`APPLY_MAX_PRIOR_SIGMAS`] prior σ (the file's
/// `prior_sigma`, else the widest preset's, `mems`): a gyro bias written
/// in °/h but labelled rad/s is 200 000 σ, a scale factor of −1 is 10 000 σ.
fn check_plausible(path: &Path, p: &ParamVector, priors: &[Option<f64>]) -> Result<()> {
    // With every extended term, so that none of them has a zero σ.
    let wide = UnitSpec::preset("mems-46").expect("built-in preset");
    let bad: Vec<String> = Param::EXTENDED
        .iter()
        .filter_map(|q| {
            let i = q.index();
            let (sigma, whose) = match priors[i] {
                Some(s) => (s, "prior σ"),
                None => (wide.prior_sigma[i], "mems prior σ"),
            };
            let ratio = p[i].abs() / sigma;
            (ratio > APPLY_MAX_PRIOR_SIGMAS).then(|| {
                format!(
                    "{} = {:e} {} is {ratio:.0} times its {whose} of {:e}",
                    q.name(),
                    p[i],
                    q.unit(),
                    sigma
                )
            })
        })
        .collect();
    if !bad.is_empty() {
        bail!(
            "{}: {} estimate(s) beyond {APPLY_MAX_PRIOR_SIGMAS} prior σ, which no calibration of a working unit gives (a wrong unit, or a failed calibration): {}; check the file, or pass --force to use it anyway",
            path.display(),
            bad.len(),
            bad.join("; ")
        );
    }
    Ok(())
}

/// Streams `input` through `map` into `out` (format by extension), the
/// input read once (a pipe or `-` works); returns the number of samples
/// and the input's format.
fn transcode(
    input: &Path,
    out: &Path,
    out_format: LogFormat,
    rate: Option<f64>,
    inputs: &[(&Path, &'static str)],
    mut map: impl FnMut(&sinscal::io::ImuSample) -> sinscal::io::ImuSample,
) -> Result<(u64, LogFormat)> {
    let mut outputs = Outputs::new(inputs);
    let target = outputs.check(out)?;
    let opts = LogOptions {
        nominal_dt: rate.map(|r| 1.0 / r),
        ..LogOptions::default()
    };
    let (samples, report) = open_log_with(input, &opts)?;
    let (with_dt, from) = {
        let r = report.get();
        (r.has_dt, r.format)
    };
    if with_dt && out_format == LogFormat::Csv {
        eprintln!(
            "warning: {} stores each sample's dt; the CSV output has no dt column, so readers derive dt from the time stamps",
            input.display()
        );
    }
    let mut writer = LogWriter::create(&target, out_format, with_dt)?;
    let mut n = 0u64;
    for s in samples {
        let s = s?;
        writer.write(&map(&s))?;
        n += 1;
    }
    if n == 0 {
        bail!("{}: the log has no samples", input.display());
    }
    outputs.stage(writer.finish()?);
    outputs.commit()?;
    Ok((n, from))
}

/// `sinscal apply`: the log an error-free unit would have written, by
/// inverting the error model (size effect and every extended term the file
/// carries included) with the estimates.
pub fn run_apply(args: ApplyArgs) -> Result<()> {
    let file = CalibrationFile::read(&args.calibration)?;
    let p = file.estimates();
    let mut priors = vec![None; Param::EXTENDED.len()];
    for e in &file.parameters {
        if let Some(q) = Param::from_name(&e.name) {
            priors[q.index()] = e.prior_sigma.filter(|s| *s > 0.0);
        }
    }
    if args.force {
        if let Err(e) = check_plausible(&args.calibration, &p, &priors) {
            eprintln!("warning: --force: {e:#}");
        }
    } else {
        check_plausible(&args.calibration, &p, &priors)?;
    }
    let format = LogFormat::from_extension(&args.out).unwrap_or(LogFormat::Csv);
    let mut comp = Compensator::try_new(InstrumentErrors::new(p))
        .with_context(|| format!("{}: cannot compensate with it", args.calibration.display()))?;
    let inputs = [
        (args.imu.as_path(), "log"),
        (args.calibration.as_path(), "calibration file"),
    ];
    let (n, _) = transcode(
        &args.imu,
        &args.out,
        format,
        args.sample_rate_hz,
        &inputs,
        |s| comp.apply(s),
    )
    .with_context(|| format!("compensating {}", args.imu.display()))?;
    println!(
        "compensated {n} samples with {} -> {} ({})",
        args.calibration.display(),
        args.out.display(),
        format.name()
    );
    Ok(())
}

/// `sinscal convert`: CSV ↔ binary by the output's extension.
pub fn run_convert(args: ConvertArgs) -> Result<()> {
    let Some(format) = LogFormat::from_extension(&args.out) else {
        bail!(
            "--out {}: expected a name ending in .csv or .bin (the output format)",
            args.out.display()
        );
    };
    let inputs = [(args.input.as_path(), "log")];
    let (n, from) = transcode(
        &args.input,
        &args.out,
        format,
        args.sample_rate_hz,
        &inputs,
        |s| *s,
    )
    .with_context(|| format!("converting {}", args.input.display()))?;
    println!(
        "converted {n} samples: {} ({}) -> {} ({})",
        args.input.display(),
        from.name(),
        args.out.display(),
        format.name()
    );
    Ok(())
}
