//! The `apply`, `convert` and `export` commands: compensate a log with the
//! estimates of a calibration file, convert logs between every format
//! (native CSV and binary, PSINS float32, a CSV by a column map), and
//! export a calibration in matrix form. Logs stream (never held in
//! memory); every output is written atomically.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use sinscal::calibration::export::CompensationExport;
use sinscal::calibration::file::CalibrationFile;
use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, ParamVector};
use sinscal::io::{open_log_with, LogFormat, LogOptions, LogSpec, LogWriter, Outputs};

use crate::LogArgs;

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
    /// differences.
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
    #[arg(long)]
    pub plan: Option<PathBuf>,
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

/// Arguments of `sinscal convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input log (any format, see --format); `-` reads standard input.
    #[arg(long = "in")]
    pub input: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Output log.
    #[arg(long)]
    pub out: PathBuf,
    /// Output format: csv, bin or psins; default: by the output's
    /// extension (.csv, .bin, .psins).
    #[arg(long, value_parser = crate::log_format)]
    pub to: Option<LogFormat>,
    /// Write a CSV in the layout and units of this log description's
    /// column map (e.g. rates in deg/s and g, time in ms).
    #[arg(long, conflicts_with = "to")]
    pub out_spec: Option<PathBuf>,
    /// Nominal sample rate (Hz), as for `apply`.
    #[arg(long, value_parser = positive_rate)]
    pub sample_rate_hz: Option<f64>,
}

/// The estimates of a calibration file, checked by
/// [`CalibrationFile::plausible_estimates`] (with `force`, a failed check is
/// a warning).
fn plausible_estimates(path: &Path, force: bool) -> Result<ParamVector> {
    let file = CalibrationFile::read(path)?;
    match file.plausible_estimates(&path.display().to_string()) {
        Ok(p) => Ok(p),
        Err(e) if force => {
            eprintln!("warning: --force: {e}; check the file, or pass --force to use it anyway");
            Ok(*e.estimates)
        }
        Err(e) => bail!("{e}; check the file, or pass --force to use it anyway"),
    }
}

/// Streams `input` through `map` into `out` (format by extension), the
/// input read once (a pipe or `-` works); returns the number of samples
/// and the input's format.
fn transcode(
    input: &Path,
    out: &Path,
    out_format: LogFormat,
    out_spec: Option<&LogSpec>,
    rate: Option<f64>,
    inputs: &[(&Path, &'static str)],
    mut map: impl FnMut(&sinscal::io::ImuSample) -> sinscal::io::ImuSample,
) -> Result<(u64, LogFormat)> {
    let mut outputs = Outputs::new(inputs);
    let target = outputs.check(out)?;
    let opts = LogOptions {
        nominal_dt: rate.map(|r| 1.0 / r),
        spec: crate::log_spec(),
        ..LogOptions::default()
    };
    let (samples, report) = open_log_with(input, &opts)?;
    let (with_dt, from) = {
        let r = report.get();
        (r.has_dt, r.format)
    };
    let mapped_dt = out_spec
        .and_then(|s| s.columns.as_ref())
        .is_some_and(|m| m.dt.is_some());
    if with_dt && out_format == LogFormat::Csv && !mapped_dt {
        eprintln!(
            "warning: {} stores each sample's dt; the CSV output has no dt column, so readers derive dt from the time stamps",
            input.display()
        );
    }
    let mut writer = match out_spec {
        Some(spec) => LogWriter::create_mapped(&target, spec)?,
        None => LogWriter::create(&target, out_format, with_dt)?,
    };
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
    let p = plausible_estimates(&args.calibration, args.force)?;
    let format = LogFormat::from_extension(&args.out).unwrap_or(LogFormat::Csv);
    let mut comp = Compensator::try_new(InstrumentErrors::new(p))
        .with_context(|| format!("{}: cannot compensate with it", args.calibration.display()))?;
    crate::set_log_spec(&args.imu, &args.log)?;
    let spec_file = crate::spec_input(&args.imu, &args.log);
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
            let plan = crate::timed_for_log(sinscal::plan::Plan::from_path(path)?, &args.imu)?;
            comp = comp.with_plan(&plan);
            format!("size-effect ω̇ from the plan {}", plan.name)
        }
        None => format!(
            "size-effect ω̇ from the rate tracked at {} Hz (no --plan)",
            sinscal::calibration::RATE_SMOOTHING_HZ
        ),
    };
    let (n, _) = transcode(
        &args.imu,
        &args.out,
        format,
        None,
        args.sample_rate_hz,
        &inputs,
        |s| comp.apply(s),
    )
    .with_context(|| format!("compensating {}", args.imu.display()))?;
    println!(
        "compensated {n} samples with {} -> {} ({}; {rate_source})",
        args.calibration.display(),
        args.out.display(),
        format.name()
    );
    Ok(())
}

/// `sinscal convert`: between every format, by `--to`, `--out-spec` or
/// the output's extension.
pub fn run_convert(args: ConvertArgs) -> Result<()> {
    let out_spec = match &args.out_spec {
        Some(p) => {
            let s = LogSpec::from_path(p)?;
            if s.columns.is_none() {
                bail!(
                    "{}: has no column map (time, gyro, accel) to write the CSV by",
                    p.display()
                );
            }
            Some(s)
        }
        None => None,
    };
    let format = match (&out_spec, args.to, LogFormat::from_extension(&args.out)) {
        (Some(_), _, _) => LogFormat::Csv,
        (None, Some(f), _) => f,
        (None, None, Some(f)) => f,
        (None, None, None) => bail!(
            "--out {}: expected a name ending in .csv or .bin or .psins (the output format), or --to",
            args.out.display()
        ),
    };
    crate::set_log_spec(&args.input, &args.log)?;
    let spec_file = crate::spec_input(&args.input, &args.log);
    let mut inputs = vec![(args.input.as_path(), "log")];
    if let Some((p, w)) = &spec_file {
        inputs.push((p.as_path(), w));
    }
    if let Some(p) = &args.out_spec {
        inputs.push((p.as_path(), "log description"));
    }
    let (n, from) = transcode(
        &args.input,
        &args.out,
        format,
        out_spec.as_ref(),
        args.sample_rate_hz,
        &inputs,
        |s| *s,
    )
    .with_context(|| format!("converting {}", args.input.display()))?;
    let to = match &out_spec {
        Some(s) => format!("CSV by {}", s.source),
        None => format.name().to_string(),
    };
    println!(
        "converted {n} samples: {} ({}) -> {} ({to})",
        args.input.display(),
        from.name(),
        args.out.display(),
    );
    Ok(())
}

/// The formats of `sinscal export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    Json,
    Yaml,
    Psins,
}

/// Arguments of `sinscal export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// Calibration file written by `sinscal calibrate` (calibration.json).
    #[arg(long)]
    pub calibration: PathBuf,
    /// json or yaml (the matrix form, docs/formats.md), or psins (a text
    /// file laid out like PSINS's calibration file). Default: by the
    /// output's extension (.json, .yaml/.yml, .m).
    #[arg(long, value_enum)]
    pub format: Option<ExportFormat>,
    /// Output file; never an input.
    #[arg(long)]
    pub out: PathBuf,
    /// Export estimates beyond 10 times their prior σ (refused otherwise,
    /// as by `apply`).
    #[arg(long)]
    pub force: bool,
}

/// `sinscal export`: the compensation in matrix form.
pub fn run_export(args: ExportArgs) -> Result<()> {
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let format = match (args.format, ext.as_deref()) {
        (Some(f), _) => f,
        (None, Some("json")) => ExportFormat::Json,
        (None, Some("yaml" | "yml")) => ExportFormat::Yaml,
        (None, Some("m")) => ExportFormat::Psins,
        (None, _) => bail!(
            "--out {}: expected a name ending in .json, .yaml, .yml or .m, or --format",
            args.out.display()
        ),
    };
    let mut outputs = Outputs::new(&[(args.calibration.as_path(), "calibration file")]);
    outputs.check_planned(&args.out)?;
    let p = plausible_estimates(&args.calibration, args.force)?;
    let export = CompensationExport::from_estimates(&p, &args.calibration.display().to_string())
        .with_context(|| format!("{}: cannot export it", args.calibration.display()))?;
    let text = match format {
        ExportFormat::Json => export.to_json() + "\n",
        ExportFormat::Yaml => export.to_yaml(),
        ExportFormat::Psins => export.to_psins_text(),
    };
    outputs.add(&args.out, text.as_bytes())?;
    outputs.commit()?;
    println!(
        "exported {} -> {} ({format:?})",
        args.calibration.display(),
        args.out.display()
    );
    Ok(())
}
