//! `sinscal analyze`: the achievable accuracy of a plan without data
//! (covariance analysis), as tables or JSON, over a sweep of τ.

use std::path::PathBuf;

use anyhow::{Context, Result};

use sinscal::analysis::{analyze_sweep, Analysis};
use sinscal::calibration::CalibrationOptions;
use sinscal::imu::UnitSpec;
use sinscal::plan::Plan;
use sinscal::report::tables::analysis_table;
use sinscal::session::AnalysisDocument;

use crate::args::{load_plan, positive_seconds};
use crate::output::{settle, unit_file, warn_unobserved};

/// Arguments of `sinscal analyze`.
#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// Plan file (TOML); the built-in default plan when absent.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Prior: a preset (nav, mems; nav-31, nav-46, mems-31, mems-46 with
    /// the extended terms) or a unit file with [prior] and [noise], as
    /// for calibrate (`--unit` is accepted too).
    #[arg(long, alias = "unit", default_value = "nav")]
    pub prior: String,
    /// Post-turn navigation times to sweep (s), comma separated.
    #[arg(long, value_delimiter = ',', value_parser = positive_seconds)]
    pub tau: Vec<f64>,
    /// The article's pure horizontal model: no |f| measurement at all
    /// (neither at the alignments nor at the rests).
    #[arg(long)]
    pub no_gravity_measurement: bool,
    /// The |f| measurement at the alignments only, not at the rests
    /// between and after the turns (docs/model.md §3).
    #[arg(long, conflicts_with = "no_gravity_measurement")]
    pub alignment_gravity_only: bool,
    /// Print the result as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: AnalyzeArgs) -> Result<()> {
    settle(&[args.plan.as_deref(), unit_file(&args.prior)], &[])?;
    let unit = UnitSpec::load(&args.prior)?;
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.gravity_measurement = !args.no_gravity_measurement;
    opts.rest_gravity = !args.alignment_gravity_only;
    let plan = load_plan(args.plan.as_deref())?;
    // Every τ is checked (size, sample rate) before any is run.
    for &t in &args.tau {
        let p = plan
            .with_nav_time(t)
            .with_context(|| format!("--tau {t}"))?;
        p.check_sample_rate()?;
    }
    if let Some(w) = plan.check_sample_rate()? {
        eprintln!("warning: {w}");
    }
    analyze(&plan, &unit, &opts, &args.tau, args.json)
}

fn analyze(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    taus: &[f64],
    as_json: bool,
) -> Result<()> {
    let taus: Vec<Option<f64>> = if taus.is_empty() {
        vec![None]
    } else {
        taus.iter().map(|&t| Some(t)).collect()
    };
    let runs: Vec<Analysis> = analyze_sweep(plan, unit, opts, &taus)?;
    if as_json {
        let doc = AnalysisDocument::new(plan, &runs);
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    for a in &runs {
        print!("{}", analysis_table(a));
        warn_unobserved(
            unit.terms.n_params(),
            &a.rows.iter().map(|r| r.prior_sigma).collect::<Vec<_>>(),
            |i| a.rows[i].posterior_sigma,
        );
    }
    Ok(())
}
