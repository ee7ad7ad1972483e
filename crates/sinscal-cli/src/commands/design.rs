//! `sinscal design`: the plan that determines the parameters best within a
//! bench-time budget (library: `sinscal::design`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use sinscal::calibration::CalibrationOptions;
use sinscal::design::{
    design_sweep, parse_group, Bench, Candidates, Design, DesignError, DesignOptions, Objective,
    Stage,
};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::{write_atomic, Outputs};
use sinscal::report::design::{design_markdown, design_svg, sweep_markdown, sweep_svg};
use sinscal::session::documents::sweep_folder;
use sinscal::session::{DesignDocument, DesignSweepDocument};

use crate::output::{progress_bar, settle, unit_file};

#[derive(clap::Args)]
pub struct DesignArgs {
    /// Unit: a preset (nav, mems) or a unit file (TOML).
    #[arg(long, default_value = "nav")]
    pub unit: String,
    /// Bench description (TOML, docs/design.md); today's bench when absent.
    #[arg(long)]
    pub bench: Option<PathBuf>,
    /// Bench-time budget(s) (s), comma separated for a sweep; default: the
    /// default plan's duration on this bench.
    #[arg(long, value_delimiter = ',')]
    pub budget_s: Vec<f64>,
    /// worst (largest σ/prior), d-optimal or weighted (RMS σ/prior).
    #[arg(long, default_value = "worst")]
    pub objective: String,
    /// Parameter groups the objective ignores (b_a s_a gamma_a rho b_g s_g gamma_g).
    #[arg(long, num_args = 1.., value_delimiter = ',')]
    pub exclude: Vec<String>,
    /// Alignment: self-align or bench-heading (default: the unit's).
    #[arg(long)]
    pub alignment: Option<AlignmentMode>,
    /// Seed of the random starts of the exchange search.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Keep every parameter of the objective within this factor of its σ
    /// in the default plan (0: no such constraint). 1.08 leaves a margin
    /// under the 10% that the designer promises.
    #[arg(long, default_value_t = 1.08)]
    pub max_vs_default: f64,
    /// Seeded random starts of the exchange search besides the greedy one.
    #[arg(long, default_value_t = 1)]
    pub restarts: usize,
    /// Worker threads (default: one per core); the plan does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output folder: plan.toml, design.json, report.md, design.svg.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: DesignArgs) -> Result<()> {
    match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")?
            .install(|| run_inner(&args)),
        None => run_inner(&args),
    }
}

fn run_inner(args: &DesignArgs) -> Result<()> {
    settle(
        &[args.bench.as_deref(), unit_file(&args.unit)],
        &[Some(&args.out)],
    )?;
    let inputs: Vec<(&Path, &'static str)> = [
        (args.bench.as_deref(), "bench file"),
        (unit_file(&args.unit), "unit file"),
    ]
    .into_iter()
    .filter_map(|(p, w)| p.map(|p| (p, w)))
    .collect();
    Outputs::new(&inputs).check_planned(&args.out.join("plan.toml"))?;
    let started = Instant::now();
    let unit = UnitSpec::load(&args.unit)?;
    let bench = match &args.bench {
        Some(p) => Bench::from_path(p)?,
        None => Bench::default_bench(),
    };
    let mut calibration = CalibrationOptions::for_unit(&unit);
    if let Some(a) = args.alignment {
        calibration.alignment = a;
    }
    let opts = DesignOptions {
        objective: Objective::parse(&args.objective)?,
        exclude: args
            .exclude
            .iter()
            .map(|g| parse_group(g))
            .collect::<Result<_, _>>()?,
        seed: args.seed,
        calibration,
        cap_vs_default: (args.max_vs_default > 0.0).then_some(args.max_vs_default),
        restarts: args.restarts,
    };
    let bar = progress_bar("{prefix} [{bar:40}] {pos}/{len}, {elapsed}", 1);
    let progress = |stage: Stage, done: usize, total: usize| {
        bar.set_prefix(match stage {
            Stage::Candidates => "scoring candidates",
            Stage::Search => "searching",
        });
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let cands = Candidates::prepare(&bench, &unit, &calibration, &progress)?;
    let scored_s = started.elapsed().as_secs_f64();
    let budgets = if args.budget_s.is_empty() {
        vec![cands.default_duration_s]
    } else {
        args.budget_s.clone()
    };
    let designs = match design_sweep(&cands, &budgets, &opts, &progress) {
        Ok(d) => d,
        Err(e @ DesignError::Undeterminable { .. }) => {
            bar.finish_and_clear();
            return Err(anyhow::Error::new(e).context(
                "design refused (no plan written); leave these parameters' groups out of the objective with --exclude, or give the bench more axes or mountings",
            ));
        }
        Err(e) => {
            bar.finish_and_clear();
            return Err(e).context("design refused (no plan written)");
        }
    };
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create folder", args.out.display()))?;
    let single = designs.len() == 1;
    for d in &designs {
        let dir = if single {
            args.out.clone()
        } else {
            args.out.join(sweep_folder(d.budget_s))
        };
        write_design(&cands, d, &dir)?;
    }
    if !single {
        write_sweep(&cands, &designs, &args.out)?;
    }
    for d in &designs {
        if !d.above_cap.is_empty() {
            eprintln!(
                "warning: budget {:.0} s: {} stay above {} × their σ in the default plan (no plan in this budget met the cap; the search minimized the excess first)",
                d.budget_s,
                d.above_cap.join(", "),
                args.max_vs_default
            );
        }
        println!(
            "budget {:.0} s: {} operations, {:.0} s; {} σ/prior {:.2}% (default plan, {:.0} s: {:.2}%)",
            d.budget_s,
            d.plan.operations.len(),
            d.duration_s,
            d.objective.name(),
            100.0 * d.objective_value,
            cands.default_duration_s,
            100.0 * d.default_objective_value
        );
    }
    println!(
        "{} candidate operations scored in {:.1} s; design written to {} in {:.1} s (wall clock)",
        cands.candidates.len(),
        scored_s,
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn write_design(c: &Candidates, d: &Design, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    write_atomic(&dir.join("plan.toml"), d.plan.to_toml().as_bytes())?;
    write_atomic(
        &dir.join("design.json"),
        serde_json::to_string_pretty(&DesignDocument::new(c, d))?.as_bytes(),
    )?;
    write_atomic(&dir.join("report.md"), design_markdown(c, d).as_bytes())?;
    write_atomic(&dir.join("design.svg"), design_svg(c, d).as_bytes())?;
    Ok(())
}

/// The accuracy-vs-bench-time curve: sweep.json and sweep.svg.
fn write_sweep(c: &Candidates, designs: &[Design], dir: &Path) -> Result<()> {
    let json = DesignSweepDocument::new(c, designs);
    write_atomic(
        &dir.join("sweep.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    write_atomic(&dir.join("sweep.svg"), sweep_svg(c, designs).as_bytes())?;
    write_atomic(
        &dir.join("report.md"),
        sweep_markdown(c, designs).as_bytes(),
    )?;
    Ok(())
}
