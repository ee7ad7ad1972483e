//! `sinscal navigate`: align and navigate every operation of a log, and
//! write the output records as CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::{AtomicFile, Outputs};
use sinscal::nav::{NavObserver, NavOptions, NavRecord};
use sinscal::orientation::{run_checked, GuardError};
use sinscal::plan::Plan;

use crate::args::{load_plan, LogArgs};
use crate::imu_log::ImuLog;
use crate::output::{plan_input, refs, settle, unit_input, warn_unchecked_headings, Inputs};

/// Arguments of `sinscal navigate`.
#[derive(clap::Args)]
pub struct NavigateArgs {
    /// Plan file (TOML); the built-in default plan when absent.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// IMU log (CSV, binary or PSINS; see --format); `-` reads standard input.
    #[arg(long)]
    pub imu: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// Alignment: self-align (gyrocompassing) or bench-heading.
    #[arg(long, default_value = "self-align")]
    pub alignment: AlignmentMode,
    /// The unit's prior (a preset or a unit file, as calibrate's): the
    /// bounds of the checks of the plan's orientations and turns against
    /// the sensors. The default, mems, the loosest preset, never refuses
    /// a clean log of a better unit.
    #[arg(long, default_value = "mems")]
    pub prior: String,
    /// Navigation output (CSV): a new or regular file, or a symbolic
    /// link to one (written through); never an input.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace samples beyond the sensor range the plan implies (spikes)
    /// by the previous sample's rates, and count them, instead of
    /// failing.
    #[arg(long)]
    pub reject_outliers: bool,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: NavigateArgs) -> Result<()> {
    let files = [
        args.plan.as_deref(),
        Some(&args.imu),
        args.log.log_spec.as_deref(),
        Some(&args.out),
    ];
    settle(&files, &[])?;
    let mut inputs = plan_input(args.plan.as_deref());
    inputs.push((args.imu.clone(), "log"));
    let log = ImuLog::resolve(&args.imu, &args.log)?;
    inputs.extend(log.spec_input());
    inputs.extend(unit_input(&args.prior));
    let unit = UnitSpec::load(&args.prior)?;
    let plan = load_plan(args.plan.as_deref())?;
    let log = log.for_plan(&plan, None, args.reject_outliers)?;
    // Refuse a bad output before reading anything.
    Outputs::new(&refs(&inputs)).check_planned(&args.out)?;
    let result = log.timed(plan).and_then(|plan| {
        let job = NavigateJob {
            plan: &plan,
            unit: &unit,
            log: &log,
            mode: args.alignment,
            out: &args.out,
            json: args.json,
        };
        navigate(&job, &inputs)
    });
    result.map_err(|e| log.explain(e))?;
    log.print_summary();
    Ok(())
}

struct CsvOutput {
    file: AtomicFile,
    path: PathBuf,
}

impl NavObserver for CsvOutput {
    type Error = anyhow::Error;
    fn wants_steps(&self) -> bool {
        false
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<()> {
        let q = r.attitude.quaternion();
        let values = [r.v_e, r.v_n, r.x_e, r.x_n, q.w, q.i, q.j, q.k];
        // Never a NaN row: a diverged navigation is an error.
        if values.iter().any(|v| !v.is_finite()) {
            anyhow::bail!(
                "operation {}: the navigation diverged at t = {:.6} s (a non-finite velocity, position or attitude): the log is corrupt there",
                r.op + 1,
                r.t
            );
        }
        writeln!(
            self.file,
            "{:.6},{},{:e},{:e},{:e},{:e},{},{},{},{}",
            r.t,
            r.op + 1,
            r.v_e,
            r.v_n,
            r.x_e,
            r.x_n,
            q.w,
            q.i,
            q.j,
            q.k
        )
        .with_context(|| format!("{}: write failed", self.path.display()))
    }
}

/// What one `navigate` run works on.
struct NavigateJob<'a> {
    plan: &'a Plan,
    unit: &'a UnitSpec,
    log: &'a ImuLog,
    mode: AlignmentMode,
    out: &'a Path,
    json: bool,
}

fn navigate(job: &NavigateJob, inputs: &Inputs) -> Result<()> {
    let NavigateJob {
        plan,
        unit,
        log,
        mode,
        out,
        json,
    } = *job;
    let reader = log.open()?;
    let mut outputs = Outputs::new(&refs(inputs));
    let mut file = outputs.create(out)?;
    writeln!(file, "t,op,v_e,v_n,x_e,x_n,q0,q1,q2,q3")?;
    let mut sink = CsvOutput {
        file,
        path: out.to_path_buf(),
    };
    // The plan checked against the sensors as calibrate checks it: an
    // output on a mislabelled plan is not written.
    let opts = NavOptions {
        mode,
        check_units: true,
    };
    run_checked(plan, unit, reader, opts, &mut sink)
        .map_err(|e| match e {
            GuardError::Inner(e) => e,
            GuardError::Orientation(e) => e.into(),
        })
        .with_context(|| format!("navigating {}", log.path().display()))?;
    warn_unchecked_headings(plan, unit);
    outputs.stage(sink.file.finish()?);
    outputs.commit()?;
    if json {
        println!(
            "{}",
            serde_json::json!({"out": out.display().to_string(), "operations": plan.operations.len()})
        );
        return Ok(());
    }
    println!("navigation output -> {}", out.display());
    Ok(())
}
