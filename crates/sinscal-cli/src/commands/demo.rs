//! `sinscal demo`: the whole job on a simulated unit, in one command.
//! Simulate the default plan with a navigation-grade unit (seeded truth),
//! calibrate with the telescopic filter (plus smoother) and with the
//! original algorithm, analyse the accuracy against τ, write a report.
//! The outputs are checked first and committed together at the end: a
//! failure leaves no file and no folder behind.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use sinscal::analysis::analyze;
use sinscal::calibration::detailed::calibrate_detailed;
use sinscal::calibration::file::CalibrationFile;
use sinscal::calibration::CalibrationOptions;
use sinscal::imu::{Param, UnitSpec, N_PARAMS};
use sinscal::io::{ImuSample, Outputs};
use sinscal::noise;
use sinscal::original::calibrate_original;
use sinscal::plan::Plan;
use sinscal::report::tables::truth_table;
use sinscal::report::{
    render_html, render_markdown, AccuracySweep, AllanSection, ParamRow, ReportData, SVG_DIR,
};
use sinscal::sim;
use sinscal::sim::truth_file::TruthFile;

use crate::args::positive_seconds;
use crate::output::{settle, spinner};

#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output folder for the report and files.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Seed of the simulated unit's truth and noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Post-turn times for the accuracy sweep in the report (s).
    #[arg(long, value_delimiter = ',', value_parser = positive_seconds, default_value = "30,60,120,300")]
    pub tau: Vec<f64>,
    /// Print a JSON summary (report paths, calibration) instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DemoArgs) -> Result<()> {
    settle(&[], &[Some(&args.out)])?;
    let t0 = Instant::now();
    // Refuse a bad output, or a τ the sweep cannot run, before the work.
    let planned = Outputs::new(&[]);
    for name in ["calibration.json", "truth.json", "report.html", "report.md"] {
        planned.check_planned(&args.out.join(name))?;
    }
    for &t in &args.tau {
        Plan::default_plan()
            .with_nav_time(t)
            .with_context(|| format!("--tau {t}"))?;
    }
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav").expect("built-in preset");
    let opts = CalibrationOptions::for_unit(&unit);
    let truth = sim::draw_truth(&plan, &unit, args.seed);

    let pb = spinner("simulating the default plan (14 operations, 400 Hz)");
    let mut samples: Vec<ImuSample> = Vec::new();
    // The report's Allan section: the rests, collected as the log is made.
    let (rest_segs, noise_opts) = noise::plan_rests(&plan, 1);
    let mut rests = noise::Collector::new("the simulated log", Some(&rest_segs), &noise_opts);
    sim::simulate(&plan, &unit, &truth, args.seed, |s| {
        samples.push(*s);
        rests.push(s);
        Ok::<(), ()>(())
    })
    .map_err(|()| anyhow::anyhow!("simulation failed"))?;
    let allan = AllanSection::new(
        rests.finish().and_then(|c| c.analyse(&noise_opts)),
        unit.arw,
        unit.vrw,
        format!(
            "the {} alignments and rests of the simulated calibration log",
            rest_segs.len()
        ),
    );
    pb.set_message("telescopic Kalman filter and smoother");
    let detailed = calibrate_detailed(&plan, &unit, &opts, samples.iter().copied().map(Ok), 20)?;
    pb.set_message("original algorithm");
    let original = calibrate_original(&plan, &unit, &opts, samples.iter().copied().map(Ok))
        .context("original algorithm")?;
    drop(samples);
    pb.set_message("accuracy against tau (covariance analysis)");
    let sweep: Vec<_> = args
        .tau
        .iter()
        .map(|&t| analyze(&plan, &unit, &opts, Some(t)))
        .collect::<Result<_, _>>()?;
    pb.finish_and_clear();

    let result = &detailed.result;
    let posterior = &result.posterior;
    let prior_sigma = &result.prior_sigma;
    let weakest = &result.weakest;
    let mut outputs = Outputs::new(&[]);
    let cal =
        CalibrationFile::from_telescopic(&plan, &unit, &opts, result, "simulated (sinscal demo)");
    outputs.add(&args.out.join("calibration.json"), cal.to_json().as_bytes())?;
    outputs.add(
        &args.out.join("truth.json"),
        TruthFile::new(&truth, &unit, args.seed)
            .to_json()
            .as_bytes(),
    )?;

    let rows: Vec<ParamRow> = Param::BASE
        .iter()
        .map(|p| {
            let i = p.index();
            ParamRow {
                name: p.name().to_string(),
                unit_dimension: p.group().dimension(),
                truth: Some(truth.params[i]),
                estimate: posterior.estimate[i],
                sigma: posterior.sigma(i),
                prior_sigma: prior_sigma[i],
                original: original.parameter(*p).map(|(e, _)| e),
            }
        })
        .collect();
    let accuracy = AccuracySweep {
        tau: args.tau.clone(),
        ratio: (0..N_PARAMS)
            .map(|i| sweep.iter().map(|a| a.rows[i].ratio()).collect())
            .collect(),
    };
    let plan_operations = plan.describe_operations();
    let data = ReportData {
        title: "sinscal demo: calibration of a simulated navigation-grade SINS".into(),
        tool_version: format!("sinscal {}", env!("CARGO_PKG_VERSION")),
        plan_name: plan.name.clone(),
        plan_operations,
        unit_name: format!("nav preset, truth drawn from the prior with seed {}", args.seed),
        rows,
        history: Some(detailed.sigma_history.clone()),
        residuals: detailed.residuals.clone(),
        weakest: weakest.iter().map(|w| (w.ratio, w.describe())).collect(),
        accuracy: Some(accuracy),
        allan: Some(allan),
        notes: vec![
            format!(
                "The original algorithm estimates {} of the 27 parameters on this plan: {}.",
                original.selection.params.len(),
                original.selection.params.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
            ),
            "σ are the telescopic filter's own; error/σ is (estimate − truth)/σ.".into(),
            "The direction δg ↔ mean accelerometer scale factor stays at its prior: the gravity measurement sees only g·s̄ + δg.".into(),
        ],
    };
    let (md_text, svgs) = render_markdown(&data, SVG_DIR);
    for (name, svg) in &svgs {
        outputs.add(&args.out.join(SVG_DIR).join(name), svg.as_bytes())?;
    }
    let md = args.out.join("report.md");
    outputs.add(&md, md_text.as_bytes())?;
    let html = args.out.join("report.html");
    outputs.add(&html, render_html(&data).as_bytes())?;
    outputs.commit()?;
    let elapsed = t0.elapsed().as_secs_f64();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"report_html": html, "report_md": md, "calibration": cal, "elapsed_s": elapsed})
            )?
        );
        return Ok(());
    }
    print!("{}", truth_table(&data.rows));
    println!(
        "weakest directions: {}",
        weakest.first().map(|w| w.describe()).unwrap_or_default()
    );
    println!("report: {}  ({:.1} s)", html.display(), elapsed);
    println!("        {}", md.display());
    Ok(())
}
