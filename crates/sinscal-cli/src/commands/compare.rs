//! The `compare` command: the Monte Carlo comparison of the telescopic
//! Kalman filter with the original algorithm over a sweep of τ
//! ([`sinscal::compare`]). Prints the tables, writes compare.csv,
//! compare.json and one SVG plot per parameter group into the output
//! folder, committed together at the end: a failure leaves no file and no
//! folder behind (`sinscal::io::Outputs`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use sinscal::calibration::{Linearization, ONE_PASS_ENVELOPE};
use sinscal::compare::{Study, StudyConfig, StudyModel};
use sinscal::imu::UnitSpec;
use sinscal::io::Outputs;
use sinscal::original::DEFAULT_MAX_CONDITION;
use sinscal::report::compare::{compare_charts, compare_csv, compare_tables};
use sinscal::session::CompareDocument;

use crate::args::{at_least, load_plan, positive_seconds};
use crate::output::{plan_input, progress_bar, refs, settle, unit_file, unit_input};

/// Arguments of `sinscal compare`.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// Plan file (TOML); the built-in default plan when absent.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Unit: a preset (nav, mems) or a unit file; the truth of each run is
    /// drawn from its prior, with its noise.
    #[arg(long, default_value = "nav")]
    pub unit: String,
    /// Monte Carlo runs (each one simulation that serves every τ). The
    /// default sweep (100 runs × 8 τ) needs about 5.5 CPU minutes (under 3
    /// minutes on 2 free cores; with `--model nominal` 3.2 and under 2).
    #[arg(long, default_value_t = 100, value_parser = at_least::<2>)]
    pub runs: usize,
    /// Post-turn navigation times to sweep (s), comma separated.
    #[arg(
        long,
        value_delimiter = ',', value_parser = positive_seconds,
        default_values_t = [30.0, 60.0, 120.0, 300.0, 600.0, 1200.0, 2400.0, 3600.0]
    )]
    pub tau: Vec<f64>,
    /// Seed of the study (run i uses a seed derived from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder: compare.csv, compare.json, compare-<group>.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: one per core); the result does not depend
    /// on it.
    #[arg(long, value_parser = at_least::<1>)]
    pub threads: Option<usize>,
    /// The article's pure horizontal model: no |f| measurement, neither at
    /// the alignments nor at the rests (the filter only; the original never
    /// uses it).
    #[arg(long)]
    pub no_gravity_measurement: bool,
    /// Condition-number limit for the original algorithm's subset.
    #[arg(long, default_value_t = DEFAULT_MAX_CONDITION)]
    pub max_condition: f64,
    /// The filter's error model: `per-run` builds it from each run's own
    /// data, as `calibrate` does; `nominal` builds it once on the plan's
    /// error-free run and every run takes its gains: faster, but the
    /// estimates move by second-order terms (0.2 σ RMS on the nav unit,
    /// docs/comparison.md).
    #[arg(long, value_enum, default_value_t = ModelArg::PerRun)]
    pub model: ModelArg,
}

/// `--model`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ModelArg {
    PerRun,
    Nominal,
}

pub fn run(args: CompareArgs) -> Result<()> {
    settle(
        &[args.plan.as_deref(), unit_file(&args.unit)],
        &[Some(&args.out)],
    )?;
    let plan = load_plan(args.plan.as_deref())?;
    let unit = UnitSpec::load(&args.unit)?;
    if !(args.max_condition.is_finite() && args.max_condition >= 1.0) {
        anyhow::bail!(
            "--max-condition: expected a finite number ≥ 1, got {}",
            args.max_condition
        );
    }
    if args.threads == Some(0) {
        anyhow::bail!("--threads: expected at least 1");
    }
    let mut config = StudyConfig::new(plan, unit, args.tau.clone(), args.runs, args.seed);
    config.options.gravity_measurement = !args.no_gravity_measurement;
    config.max_condition = args.max_condition;
    config.model = match args.model {
        ModelArg::Nominal => StudyModel::Nominal,
        ModelArg::PerRun => StudyModel::PerRun,
    };
    let mut inputs = plan_input(args.plan.as_deref());
    inputs.extend(unit_input(&args.unit));
    // A bad output is refused before the long work; nothing is created
    // until the results are there.
    Outputs::new(&refs(&inputs)).check_planned(&args.out.join("compare.csv"))?;

    let started = Instant::now();
    let requested = config.model;
    let study = Study::prepare(config)?;
    if study.model() != requested {
        eprintln!(
            "compare: the nominal model of this plan would take more than {} MiB; each run builds its own (--model per-run)",
            sinscal::compare::NOMINAL_MEMORY_LIMIT >> 20
        );
    }
    // A comparison in which the original estimates nothing is refused.
    sinscal::original::check_selection(&study.config.plan, &study.selection)?;
    // Each run's filter is one pass; `calibrate` iterates outside the
    // one-pass envelope, so the table would not be its accuracy.
    let (prior_ratio, prior_worst) = Linearization::prior_ratio(&study.config.unit);
    let one_pass_inside = Linearization::prior_inside(&study.config.unit);
    if !one_pass_inside {
        eprintln!(
            "warning: compare: each run's filter is one linearization pass, and the prior σ of {} is {prior_ratio:.1} times the nav preset's (one pass is validated up to {ONE_PASS_ENVELOPE}): the filter's RMS and σ columns are those of a single pass, not of `calibrate`, which iterates for this unit",
            prior_worst.name()
        );
    }
    let bar = progress_bar(
        "{prefix} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
        args.runs as u64,
    );
    bar.set_prefix("compare");
    // Not a terminal (a log, CI): one line with the expected duration, once
    // the first round of runs (one per worker thread) has finished.
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let eta_line = if bar.is_hidden() {
        Some(EtaLine::new(args.runs, threads.min(args.runs)))
    } else {
        None
    };
    let progress = |done: usize| {
        bar.set_position(done as u64);
        if let Some(line) = &eta_line {
            line.report(done);
        }
    };
    let result = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")?
            .install(|| study.run(&progress)),
        None => study.run(&progress),
    }?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();

    print!("{}", compare_tables(&result));
    if let Some(c) = &result.nominal_check {
        println!(
            "nominal model: {:.2} σ RMS from each run's own model on a noise-free check run ({:.2} σ at most, {}; limit {} σ RMS)",
            c.rms_sigma,
            c.worst_sigma,
            c.worst.name(),
            sinscal::compare::NOMINAL_MAX_RMS_SIGMA
        );
    }
    let mut outputs = Outputs::new(&refs(&inputs));
    let csv_path = args.out.join("compare.csv");
    outputs.add(&csv_path, compare_csv(&result)?.as_bytes())?;
    let json_path = args.out.join("compare.json");
    let doc = CompareDocument::new(&result, &study.config.unit);
    outputs.add(&json_path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    let charts = compare_charts(&result);
    for (name, svg) in &charts {
        outputs.add(&args.out.join(name), svg.as_bytes())?;
    }
    outputs.commit()?;
    let plots = charts.len();
    println!(
        "{} runs × {} τ ({} model) in {:.1} s on {} threads -> {}, {}, {} plots",
        result.runs,
        result.taus.len(),
        result.model.name(),
        elapsed,
        args.threads.unwrap_or_else(rayon::current_num_threads),
        csv_path.display(),
        json_path.display(),
        plots
    );
    Ok(())
}

/// The one-line estimate of how long the runs take, for a log.
struct EtaLine {
    runs: usize,
    first_round: usize,
    started: Instant,
    printed: std::sync::Once,
}

impl EtaLine {
    fn new(runs: usize, first_round: usize) -> Self {
        EtaLine {
            runs,
            first_round: first_round.max(1),
            started: Instant::now(),
            printed: std::sync::Once::new(),
        }
    }

    /// Called with the number of finished runs; prints once.
    fn report(&self, done: usize) {
        if done < self.first_round || done >= self.runs {
            return;
        }
        self.printed.call_once(|| {
            let elapsed = self.started.elapsed().as_secs_f64();
            let left = elapsed / done as f64 * (self.runs - done) as f64;
            eprintln!(
                "compare: {done} of {} runs in {}, about {} left",
                self.runs,
                duration(elapsed),
                duration(left)
            );
        });
    }
}

/// "4.2 s", "42 s", "3 min 05 s".
fn duration(s: f64) -> String {
    if s < 9.95 {
        return format!("{s:.1} s");
    }
    let s = s.round() as u64;
    if s < 60 {
        format!("{s} s")
    } else {
        format!("{} min {:02} s", s / 60, s % 60)
    }
}
