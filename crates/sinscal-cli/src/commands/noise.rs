//! `sinscal noise`: Allan deviation and fitted noise terms of a static log
//! or of the rest segments of a calibration log.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use sinscal::io::{write_atomic, Outputs};
use sinscal::noise::{self, NoiseOptions, NoiseReport, Term};
use sinscal::plan::Plan;
use sinscal::report::noise::allan_figures;
use sinscal::session::{self, NoiseDocument};

use crate::args::{velocity_sigma, LogArgs};
use crate::imu_log::ImuLog;
use crate::output::settle;

/// Arguments of `sinscal noise`.
#[derive(clap::Args)]
pub struct NoiseArgs {
    /// IMU log (CSV or binary). Without --plan the whole log must be one
    /// static, uniformly sampled record.
    #[arg(long)]
    pub imu: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Calibration plan: analyse only its alignments and rests, each segment
    /// on its own (gaps and turns are never bridged).
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Output folder: noise.json, noise-unit.toml (for --prior / --unit),
    /// allan-gyro.svg, allan-accel.svg.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the JSON document instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Four cluster times per octave instead of one.
    #[arg(long)]
    pub dense: bool,
    /// Nominal sample rate (Hz) of a log without --plan; default: the log's
    /// first time difference.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
    /// The bench's base-vibration velocity σ (m/s), as the plan's [bench]
    /// vibration_sigma_m_s (the default with --plan): its share of the
    /// accelerometers' white phase noise is kept out of noise-unit.toml's
    /// accel_quantization.
    #[arg(long, value_parser = velocity_sigma)]
    pub vibration_sigma_m_s: Option<f64>,
}

pub fn run(args: NoiseArgs) -> Result<()> {
    let files = [
        Some(args.imu.as_path()),
        args.log.log_spec.as_deref(),
        args.plan.as_deref(),
    ];
    settle(&files, &[args.out.as_deref()])?;
    if let Some(out) = &args.out {
        let inputs: Vec<(&Path, &'static str)> =
            files.iter().flatten().map(|p| (*p, "input")).collect();
        Outputs::new(&inputs).check_planned(&out.join("noise.json"))?;
    }
    let mut opts = NoiseOptions {
        per_octave: if args.dense { 4 } else { 1 },
        nominal_dt: args.sample_rate_hz.map(|r| 1.0 / r),
        ..NoiseOptions::default()
    };
    let source = args.imu.display().to_string();
    let log = ImuLog::resolve(&args.imu, &args.log)?;
    let mut vibration = args.vibration_sigma_m_s;
    let mut stated_by = "--sample-rate-hz".to_string();
    let segments = match &args.plan {
        Some(p) => {
            let plan = log.timed(Plan::from_path(p)?)?;
            let (segs, o) = noise::plan_rests(&plan, opts.per_octave);
            opts = o;
            vibration = vibration.or(Some(plan.vibration_sigma));
            stated_by = session::plan_rate_source(&plan);
            Some(segs)
        }
        None => None,
    };
    let (samples, _) = log.open_plain(opts.nominal_dt, &stated_by)?;
    let report = noise::analyse(samples, &source, segments.as_deref(), &opts)
        .with_context(|| format!("noise analysis of {source}"))?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let doc = NoiseDocument::new(&report, &source, vibration);
    if let Some(out) = &args.out {
        write_outputs(&report, &doc, out)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    print_tables(&report);
    if let Some(out) = &args.out {
        println!(
            "noise -> {} (noise.json, noise-unit.toml, allan-gyro.svg, allan-accel.svg)",
            out.display()
        );
    }
    Ok(())
}

fn write_outputs(r: &NoiseReport, doc: &NoiseDocument, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create folder", out.display()))?;
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = out.join(name);
        write_atomic(&p, bytes).with_context(|| format!("{}: write failed", p.display()))
    };
    write("noise.json", serde_json::to_string_pretty(doc)?.as_bytes())?;
    write("noise-unit.toml", doc.unit_fragment.as_bytes())?;
    for (name, svg) in allan_figures(r) {
        write(&name, svg.as_bytes())?;
    }
    Ok(())
}

fn print_tables(r: &NoiseReport) {
    println!(
        "{} samples at {} Hz in {} segment(s); 95 % intervals (value ± 2σ)",
        r.samples,
        1.0 / r.tau0,
        r.segments.len()
    );
    if r.segments.len() > 1 {
        for g in &r.segments {
            println!(
                "  {}: {:.2} … {:.2} s, {} samples",
                g.name, g.start, g.end, g.samples
            );
        }
    }
    for s in &r.sensors {
        println!("{} (Allan deviation in {}):", s.name, s.kind.rate_unit());
        let Some(fit) = &s.fit else {
            println!("  no fit");
            continue;
        };
        for t in Term::ALL {
            let c = fit.get(t);
            let (eu, f) = s.kind.term_eng_unit(t);
            println!(
                "  {:<17} {:>12.4e} ± {:<10.2e} {:<14} = {:>10.4} ± {:<8.2} {}{}",
                t.key(),
                c.value,
                2.0 * c.sigma,
                s.kind.term_unit(t),
                c.value / f,
                2.0 * c.sigma / f,
                eu,
                if c.fitted { "" } else { "  (not in the fit)" }
            );
        }
    }
}
