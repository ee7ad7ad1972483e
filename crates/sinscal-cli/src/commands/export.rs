//! `sinscal export`: a calibration in matrix form (JSON, YAML, PSINS text).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use sinscal::calibration::export::CompensationExport;
use sinscal::io::Outputs;

use crate::args::plausible_estimates;
use crate::output::settle;

/// The formats of `sinscal export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    Json,
    Yaml,
    Psins,
}

impl ExportFormat {
    /// The format as a calibration engineer names it.
    fn label(self) -> &'static str {
        match self {
            ExportFormat::Json => "JSON",
            ExportFormat::Yaml => "YAML",
            ExportFormat::Psins => "PSINS clbt text",
        }
    }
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
pub fn run(args: ExportArgs) -> Result<()> {
    settle(&[Some(&args.calibration), Some(&args.out)], &[])?;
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
        "exported {} -> {} ({})",
        args.calibration.display(),
        args.out.display(),
        format.label()
    );
    Ok(())
}
