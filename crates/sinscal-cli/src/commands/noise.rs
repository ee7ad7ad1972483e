//! `sinscal noise`: Allan deviation and fitted noise terms of a static log
//! or of the rest segments of a calibration log.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use plotters::prelude::*;

use sinscal::io::write_atomic;
use sinscal::noise::{self, NoiseOptions, NoiseReport, SensorKind, SensorResult, Term};
use sinscal::plan::Plan;
use sinscal::session::NoiseDocument;

use crate::args::LogArgs;
use crate::imu_log::ImuLog;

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
    #[arg(long)]
    pub vibration_sigma_m_s: Option<f64>,
}

pub fn run(args: NoiseArgs) -> Result<()> {
    let mut opts = NoiseOptions {
        per_octave: if args.dense { 4 } else { 1 },
        nominal_dt: args.sample_rate_hz.map(|r| 1.0 / r),
        ..NoiseOptions::default()
    };
    let source = args.imu.display().to_string();
    let log = ImuLog::resolve(&args.imu, &args.log)?;
    let mut vibration = args.vibration_sigma_m_s;
    if let Some(v) = vibration {
        anyhow::ensure!(
            v.is_finite() && v >= 0.0,
            "--vibration-sigma-m-s {v}: expected a velocity σ ≥ 0 in m/s"
        );
    }
    let segments = match &args.plan {
        Some(p) => {
            let plan = log.timed(Plan::from_path(p)?)?;
            let (segs, o) = noise::plan_rests(&plan, opts.per_octave);
            opts = o;
            vibration = vibration.or(Some(plan.vibration_sigma));
            Some(segs)
        }
        None => None,
    };
    let (samples, _) = log.open_plain(opts.nominal_dt)?;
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
    for kind in [SensorKind::Gyro, SensorKind::Accel] {
        let svg = plot_group(r, kind)?;
        let name = match kind {
            SensorKind::Gyro => "allan-gyro.svg",
            SensorKind::Accel => "allan-accel.svg",
        };
        write(name, svg.as_bytes())?;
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

const AXIS_COLORS: [RGBColor; 3] = [
    RGBColor(200, 30, 30),
    RGBColor(20, 120, 40),
    RGBColor(30, 60, 200),
];

/// Log–log plot of one sensor group: one panel per axis with the Allan
/// deviation, its 95 % interval, the fitted model and each fitted term.
fn plot_group(r: &NoiseReport, kind: SensorKind) -> Result<String> {
    let sensors: Vec<&SensorResult> = r.sensors.iter().filter(|s| s.kind == kind).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 1260)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((sensors.len().max(1), 1));
        for (i, (s, area)) in sensors.iter().zip(panels.iter()).enumerate() {
            let color = AXIS_COLORS[i % 3];
            let vals: Vec<f64> = s
                .adev_lo
                .iter()
                .chain(&s.adev_hi)
                .chain(&s.adev)
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect();
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(0.0, f64::max);
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo / 3.0, hi * 3.0)
            } else {
                (1e-12, 1.0)
            };
            let x_lo = s.tau.first().copied().unwrap_or(1e-3) / 1.5;
            let x_hi = s.tau.last().copied().unwrap_or(1.0) * 1.5;
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!(
                        "{}: overlapping Allan deviation ({}), 95 % interval, fitted terms",
                        s.name,
                        s.kind.rate_unit()
                    ),
                    ("sans-serif", 15),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(80)
                .build_cartesian_2d((x_lo..x_hi).log_scale(), (lo..hi).log_scale())?;
            chart
                .configure_mesh()
                .x_desc("cluster time τ (s)")
                .y_desc(format!("σ(τ) ({})", s.kind.rate_unit()))
                .x_label_formatter(&|v| format!("{v:.3}"))
                .y_label_formatter(&|v| format!("{v:.1e}"))
                .draw()?;
            // Confidence band as error bars, data as points.
            chart.draw_series(s.tau.iter().enumerate().map(|(j, &t)| {
                PathElement::new(
                    vec![(t, s.adev_lo[j].max(lo)), (t, s.adev_hi[j].min(hi))],
                    color.mix(0.6).stroke_width(3),
                )
            }))?;
            chart
                .draw_series(
                    s.tau
                        .iter()
                        .zip(&s.adev)
                        .map(|(&t, &a)| Circle::new((t, a), 3, color.filled())),
                )?
                .label("data (95 % interval)")
                .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
            if let Some(fit) = &s.fit {
                let grid: Vec<f64> = (0..=200)
                    .map(|k| x_lo * (x_hi / x_lo).powf(k as f64 / 200.0))
                    .collect();
                let total: Vec<(f64, f64)> = grid
                    .iter()
                    .map(|&t| (t, fit.avar(t).sqrt().clamp(lo, hi)))
                    .collect();
                chart
                    .draw_series(LineSeries::new(total, BLACK.stroke_width(2)))?
                    .label("fitted model")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2))
                    });
                for (n, t) in Term::ALL.iter().enumerate() {
                    let c = fit.c[t.index()];
                    if c <= 0.0 {
                        continue;
                    }
                    let style = Palette99::pick(n + 3).stroke_width(1);
                    let pts: Vec<(f64, f64)> = grid
                        .iter()
                        .map(|&x| (x, (c * t.basis(x)).sqrt()))
                        .filter(|(_, y)| *y >= lo && *y <= hi)
                        .collect();
                    if pts.is_empty() {
                        continue;
                    }
                    let coef = fit.get(*t);
                    let (eu, f) = s.kind.term_eng_unit(*t);
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, style))?
                        .label(format!("{} {:.3e} {}", t.key(), coef.value / f, eu))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}
