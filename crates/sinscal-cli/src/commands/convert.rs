//! `sinscal convert`: an IMU log between every format (native CSV and
//! binary, PSINS float32, a CSV by a column map), streamed and written
//! atomically.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use sinscal::io::{LogFormat, LogSpec};

use crate::args::{log_format, positive_rate, LogArgs};
use crate::imu_log::ImuLog;
use crate::output::settle;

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
    #[arg(long, value_parser = log_format)]
    pub to: Option<LogFormat>,
    /// Write a CSV in the layout and units of this log description's
    /// column map (e.g. rates in deg/s and g, time in ms).
    #[arg(long, conflicts_with = "to")]
    pub out_spec: Option<PathBuf>,
    /// Nominal sample rate (Hz), as for `apply` (checked against the time
    /// stamps alike).
    #[arg(long, value_parser = positive_rate)]
    pub sample_rate_hz: Option<f64>,
}

/// `sinscal convert`: between every format, by `--to`, `--out-spec` or
/// the output's extension.
pub fn run(args: ConvertArgs) -> Result<()> {
    let files = [
        Some(args.input.as_path()),
        args.log.log_spec.as_deref(),
        args.out_spec.as_deref(),
        Some(&args.out),
    ];
    settle(&files, &[])?;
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
    let log = ImuLog::resolve(&args.input, &args.log)?;
    let spec_file = log.spec_input();
    let mut inputs = vec![(args.input.as_path(), "log")];
    if let Some((p, w)) = &spec_file {
        inputs.push((p.as_path(), w));
    }
    if let Some(p) = &args.out_spec {
        inputs.push((p.as_path(), "log description"));
    }
    let (n, from) = log
        .transcode(
            &args.out,
            format,
            out_spec.as_ref(),
            args.sample_rate_hz,
            &inputs,
            |s| *s,
        )
        .with_context(|| format!("converting {}", args.input.display()))?;
    log.print_summary();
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
