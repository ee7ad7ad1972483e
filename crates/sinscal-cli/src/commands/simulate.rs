//! `sinscal simulate`: a calibration experiment on the simulator (IMU log,
//! truth and timed plan), committed together.

use std::path::{Path, PathBuf};

use anyhow::Result;

use sinscal::imu::UnitSpec;
use sinscal::io::{ImuCsvWriter, Outputs};
use sinscal::plan::Plan;
use sinscal::session::{check_simulated, simulation_bounds};
use sinscal::sim;
use sinscal::sim::truth_file::TruthFile;

use crate::args::load_plan;
use crate::output::{plan_input, refs, settle, unit_file, unit_input, Inputs};

/// Arguments of `sinscal simulate`.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Plan file (TOML); the built-in default plan when absent.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Unit: a preset (nav, mems, ideal; nav-31, nav-46, mems-31, mems-46
    /// with the extended terms) or a unit file (TOML).
    #[arg(long, default_value = "nav")]
    pub unit: String,
    /// Seed of the random truth and noise (same seed, same log).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder: imu.csv, truth.json, plan.toml (committed together).
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: SimulateArgs) -> Result<()> {
    settle(
        &[args.plan.as_deref(), unit_file(&args.unit)],
        &[Some(&args.out)],
    )?;
    let mut inputs = plan_input(args.plan.as_deref());
    inputs.extend(unit_input(&args.unit));
    let plan = load_plan(args.plan.as_deref())?;
    if let Some(w) = plan.check_sample_rate()? {
        eprintln!("warning: {w}");
    }
    let unit = UnitSpec::load(&args.unit)?;
    simulate(&plan, &unit, args.seed, &args.out, args.json, &inputs)
}

/// Simulates into `out`: imu.csv, truth.json and plan.toml, committed as
/// one set (a failure leaves the folder as it was).
fn simulate(
    plan: &Plan,
    unit: &UnitSpec,
    seed: u64,
    out: &Path,
    as_json: bool,
    inputs: &Inputs,
) -> Result<()> {
    let mut outputs = Outputs::new(&refs(inputs));
    outputs.check_planned(&out.join("imu.csv"))?;
    outputs.folder(out)?;
    let truth = sim::draw_truth(plan, unit, seed);
    let log_path = out.join("imu.csv");
    let mut writer = ImuCsvWriter::create(&outputs.check(&log_path)?)?;
    // Refused, before and while it runs, where calibrate with this unit
    // would refuse the log.
    let bounds = simulation_bounds(plan, unit)?;
    let run = sim::simulate(plan, unit, &truth, seed, |s| -> Result<()> {
        check_simulated(&bounds, unit, s)?;
        Ok(writer.write(s)?)
    })?;
    outputs.stage(writer.finish()?);
    outputs.add(
        &out.join("truth.json"),
        TruthFile::new(&truth, unit, seed).to_json().as_bytes(),
    )?;
    outputs.add(&out.join("plan.toml"), run.plan.to_toml().as_bytes())?;
    outputs.commit()?;
    if as_json {
        let summary = serde_json::json!({"operations": run.plan.operations.len(), "samples": run.samples, "sample_rate_hz": plan.sample_rate_hz, "out": out.display().to_string()});
        println!("{summary}");
        return Ok(());
    }
    println!(
        "simulated {} operations, {} samples at {} Hz -> {}",
        run.plan.operations.len(),
        run.samples,
        plan.sample_rate_hz,
        out.display()
    );
    Ok(())
}
