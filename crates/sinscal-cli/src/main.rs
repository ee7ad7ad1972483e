//! `sinscal` command-line tool: a thin layer over the library.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

use sinscal::calibration::file::Algorithm;
use sinscal::calibration::{CalibrationError, CalibrationOptions};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::{
    is_stream, AtomicFile, ImuCsvWriter, LogError, LogOptions, LogReport, LogSamples, Outputs,
    SampleBounds,
};
use sinscal::nav::{run_plan, NavError, NavObserver, NavOptions, NavRecord};
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::sim::truth_file::TruthFile;

mod cmd_compare;
mod cmd_demo;
mod cmd_design;
mod cmd_noise;
mod cmd_tools;
mod commands;

#[derive(Parser)]
#[command(
    name = "sinscal",
    version,
    about = "Bench calibration of strapdown inertial navigation systems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The whole job on a simulated unit: simulate the default plan with a
    /// navigation-grade unit, calibrate it with the telescopic filter and the
    /// original algorithm, write an HTML/Markdown report.
    ///
    /// Example: sinscal demo --out out/demo --seed 1
    Demo(cmd_demo::DemoArgs),
    /// Simulate a calibration experiment: IMU log, truth and timed plan.
    ///
    /// Example: sinscal simulate --unit nav --seed 7 --out run1
    Simulate {
        /// Plan file (TOML); the built-in default plan when absent.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Unit: a preset (nav, mems, ideal; nav-31, nav-46, mems-31, mems-46
        /// with the extended terms) or a unit file (TOML).
        #[arg(long, default_value = "nav")]
        unit: String,
        /// Seed of the random truth and noise (same seed, same log).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder: imu.csv, truth.json, plan.toml (committed together).
        #[arg(long)]
        out: PathBuf,
        /// Print a JSON summary instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Calibrate: estimate all 27 parameters with the telescopic Kalman filter.
    ///
    /// Example: sinscal calibrate --plan run1/plan.toml --imu run1/imu.csv --out run1
    Calibrate {
        /// Plan file (TOML); the built-in default plan when absent. A plan
        /// without operation times is segmented from the log.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// IMU log (CSV, binary or PSINS; see --format); `-` reads standard input.
        #[arg(long)]
        imu: PathBuf,
        #[command(flatten)]
        log: LogArgs,
        /// Prior: a preset (nav, mems; nav-31, nav-46, mems-31, mems-46 with
        /// the extended terms) or a unit file with [prior] and [noise].
        #[arg(long, default_value = "nav")]
        prior: String,
        /// Output folder: calibration.json.
        #[arg(long)]
        out: PathBuf,
        /// The article's pure horizontal model: no |f| measurement at alignment.
        #[arg(long)]
        no_gravity_measurement: bool,
        /// Compensate and recalibrate, up to N passes in all, until the
        /// estimate converges; 1 = exactly one pass. Without it: one pass
        /// when the prior and the first estimate lie inside the envelope
        /// where one is enough (errors up to twice the nav preset's), else
        /// up to 10 (MEMS units need 3 to 5).
        #[arg(long, value_parser = at_least::<1>)]
        iterate: Option<usize>,
        /// Replace samples beyond the sensor range the plan implies (spikes)
        /// by the previous sample's rates, and count them, instead of
        /// failing.
        #[arg(long)]
        reject_outliers: bool,
        /// Alignment: self-align or bench-heading (default: the prior's).
        #[arg(long)]
        alignment: Option<AlignmentMode>,
        /// Print the result as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// telescopic (the Kalman filter on all 27) or original (the
        /// short-time per-operation algorithm, for comparison).
        #[arg(long, default_value = "telescopic")]
        algorithm: Algorithm,
        /// Treat a failed self-check as an error: exit code 3, no
        /// calibration file written. The checks: the innovation test
        /// (two-sided χ² at 1%, per operation and overall) and, with one
        /// pass, the one-pass envelope (errors up to twice the nav
        /// preset's).
        #[arg(long)]
        strict: bool,
    },
    /// Achievable accuracy of a plan without data (covariance analysis).
    ///
    /// Example: sinscal analyze --unit nav --tau 30,120,600
    Analyze {
        /// Plan file (TOML); the built-in default plan when absent.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Prior: a preset (nav, mems; nav-31, nav-46, mems-31, mems-46 with
        /// the extended terms) or a unit file with [prior] and [noise], as
        /// for calibrate (`--unit` is accepted too).
        #[arg(long, alias = "unit", default_value = "nav")]
        prior: String,
        /// Post-turn navigation times to sweep (s), comma separated.
        #[arg(long, value_delimiter = ',', value_parser = positive_seconds)]
        tau: Vec<f64>,
        /// The article's pure horizontal model: no |f| measurement at alignment.
        #[arg(long)]
        no_gravity_measurement: bool,
        /// Print the result as JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Align and navigate every operation of a log; write the 10 Hz output.
    ///
    /// Example: sinscal navigate --plan run1/plan.toml --imu run1/imu.csv --out run1/nav.csv
    Navigate {
        /// Plan file (TOML); the built-in default plan when absent.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// IMU log (CSV, binary or PSINS; see --format); `-` reads standard input.
        #[arg(long)]
        imu: PathBuf,
        #[command(flatten)]
        log: LogArgs,
        /// Alignment: self-align (gyrocompassing) or bench-heading.
        #[arg(long, default_value = "self-align")]
        alignment: AlignmentMode,
        /// Navigation output (CSV): a new or regular file, or a symbolic
        /// link to one (written through); never an input.
        #[arg(long)]
        out: PathBuf,
        /// Replace samples beyond the sensor range the plan implies (spikes)
        /// by the previous sample's rates, and count them, instead of
        /// failing.
        #[arg(long)]
        reject_outliers: bool,
        /// Print a JSON summary instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Compensate a log with a calibration: invert the error model (size
    /// effect included) with the estimates of calibration.json.
    ///
    /// Example: sinscal apply --calibration run1/calibration.json --imu run2/imu.csv --out run2/imu-comp.csv
    Apply(cmd_tools::ApplyArgs),
    /// Convert an IMU log between CSV, binary, PSINS float32 and a CSV in a
    /// bench's own layout (by --to, --out-spec or the output's extension).
    ///
    /// Example: sinscal convert --in run1/imu.csv --out run1/imu.bin
    Convert(cmd_tools::ConvertArgs),
    /// Export a calibration for firmware and other tools: per sensor a 3×3
    /// matrix M and bias b with corrected = M·(raw − b), the lever arms,
    /// and the extended terms, as JSON, YAML or a PSINS-style text file.
    ///
    /// Example: sinscal export --calibration run1/calibration.json --format yaml --out run1/compensation.yaml
    Export(cmd_tools::ExportArgs),
    /// Monte Carlo comparison of the telescopic filter with the original
    /// algorithm over a sweep of post-turn navigation times τ.
    ///
    /// Example: sinscal compare --unit nav --runs 100 --tau 30,120,600,3600 --seed 1 --out cmp
    Compare(cmd_compare::CompareArgs),
    /// Design the plan that determines the parameters best within a
    /// bench-time budget (covariance analysis of candidate operations).
    ///
    /// Example: sinscal design --unit nav --objective worst --exclude s_a --out des
    Design(cmd_design::DesignArgs),
    /// Noise identification: overlapping Allan deviation of the six sensors
    /// with 95 % intervals, and a fit of quantization, white (ARW/VRW), bias
    /// instability, random walk and ramp, from a static log or the rests of
    /// a calibration log (--plan).
    ///
    /// Example: sinscal noise --imu static.bin --out noise
    Noise(cmd_noise::NoiseArgs),
}

/// A count of at least `N` (for clap: refused while parsing the arguments).
pub fn at_least<const N: usize>(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if n >= N => Ok(n),
        Ok(n) => Err(format!("{n} is too small: expected at least {N}")),
        Err(_) => Err(format!(
            "'{text}' is not a whole number: expected at least {N}"
        )),
    }
}

/// How a command's IMU log is read: its format and its description.
#[derive(clap::Args, Clone, Default)]
pub struct LogArgs {
    /// Log format: csv, bin (sinscal binary) or psins (PSINS float32: 7
    /// columns dθ, dv, t). Default: the log description's, else detected
    /// (the binary magic, a .bin or .psins name, else CSV).
    #[arg(long, value_parser = log_format)]
    pub format: Option<sinscal::io::LogFormat>,
    /// Log description (TOML: format, sample rate, CSV column map and
    /// units; docs/formats.md). Default: <log>.toml beside the log, e.g.
    /// imu.csv.toml, when it exists.
    #[arg(long)]
    pub log_spec: Option<PathBuf>,
}

/// A log format by name (for clap).
pub fn log_format(text: &str) -> Result<sinscal::io::LogFormat, String> {
    sinscal::io::LogFormat::from_name(text)
        .ok_or_else(|| format!("'{text}' is not a log format: expected csv, bin or psins"))
}

static LOG_SPEC: Mutex<Option<sinscal::io::LogSpec>> = Mutex::new(None);

/// Resolves and keeps this run's log description (from --log-spec, the
/// file beside the log, --format); every log this run opens uses it.
pub fn set_log_spec(imu: &Path, args: &LogArgs) -> Result<()> {
    let spec = sinscal::io::LogSpec::resolve(imu, args.log_spec.as_deref(), args.format)?;
    if let Some(s) = &spec {
        if args.log_spec.is_none() && s.source != "the command line" {
            eprintln!(
                "note: {}: read with the log description {}",
                imu.display(),
                s.source
            );
        }
    }
    *LOG_SPEC.lock().unwrap_or_else(|p| p.into_inner()) = spec;
    Ok(())
}

/// This run's log description (see [`set_log_spec`]).
pub fn log_spec() -> Option<sinscal::io::LogSpec> {
    LOG_SPEC.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// Opens a log with this run's description and a nominal interval, no
/// bounds (for the commands that do not configure a plan's bounds).
pub fn open_log_plain(path: &Path, nominal_dt: Option<f64>) -> Result<LogSamples, LogError> {
    let opts = LogOptions {
        nominal_dt,
        spec: log_spec(),
        ..LogOptions::default()
    };
    Ok(sinscal::io::open_log_with(path, &opts)?.0)
}

/// The log description file of a run, as an input no output may replace.
pub fn spec_input(imu: &Path, args: &LogArgs) -> Option<(PathBuf, &'static str)> {
    args.log_spec
        .clone()
        .or_else(|| sinscal::io::LogSpec::beside(imu))
        .map(|p| (p, "log description"))
}

/// A positive, finite number of seconds (for clap).
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!(
            "'{text}' is not a duration: expected a positive finite number of seconds"
        )),
    }
}

fn load_plan(path: &Option<PathBuf>) -> Result<Plan> {
    Ok(match path {
        Some(p) => Plan::from_path(p)?,
        None => Plan::default_plan(),
    })
}

/// How this run reads its IMU log (set once from the arguments and the
/// plan), and the report of the last log opened.
struct LogSetup {
    opts: LogOptions,
    warn_below_hz: f64,
    last: Option<LogReport>,
}

static LOG_SETUP: Mutex<Option<LogSetup>> = Mutex::new(None);

/// Sets how the IMU log of this run is read: the plan's sample-rate limit
/// (refused below it, a warning in the grey zone) and the sensor range its
/// turns imply, for a unit with `noise` (VRW, ARW; default: the noisiest
/// preset, mems). Refuses the plan's own sample rate when too low.
fn configure_log(plan: &Plan, unit: Option<&UnitSpec>, reject_outliers: bool) -> Result<()> {
    if let Some(w) = plan.check_sample_rate()? {
        eprintln!("warning: {w}");
    }
    // Without a unit, the noisier preset's noise (a wider bound).
    let mems = UnitSpec::preset("mems").expect("built-in preset");
    let unit = unit.unwrap_or(&mems);
    let limit = plan.sample_rate_limit();
    let opts = LogOptions {
        spec: log_spec(),
        // A PSINS log's float32 times cannot give the interval: the plan's.
        fallback_dt: Some(1.0 / plan.sample_rate_hz),
        nominal_dt: None,
        bounds: Some(SampleBounds::for_unit(
            plan,
            unit,
            1.0 / plan.sample_rate_hz,
        )),
        reject_outliers,
        min_rate: (limit.refuse_below_hz > 0.0).then_some((limit.refuse_below_hz, limit.why)),
    };
    *LOG_SETUP.lock().unwrap_or_else(|p| p.into_inner()) = Some(LogSetup {
        opts,
        warn_below_hz: limit.warn_below_hz,
        last: None,
    });
    Ok(())
}

/// Opens the IMU log with this run's options (see [`configure_log`]);
/// every command that reads a log opens it through here.
pub fn open_imu(path: &Path) -> Result<LogSamples, LogError> {
    let mut guard = LOG_SETUP.lock().unwrap_or_else(|p| p.into_inner());
    let mut opts = guard.as_ref().map(|s| s.opts.clone()).unwrap_or_default();
    if opts.spec.is_none() {
        opts.spec = log_spec();
    }
    let (samples, report) = sinscal::io::open_log_with(path, &opts)?;
    if let Some(setup) = guard.as_mut() {
        let first = setup.last.is_none();
        let r = report.get();
        let rate = 1.0 / r.nominal_dt;
        if first && rate < setup.warn_below_hz {
            eprintln!(
                "warning: {}: sample rate {rate:.4} Hz ({}) is below {:.1} Hz: the navigator's residual over the plan's turns reaches a tenth of the velocity noise; the estimates may be biased",
                r.path, r.interval_source, setup.warn_below_hz
            );
        }
        setup.last = Some(report);
    }
    Ok(samples)
}

/// The report of the last log opened by [`open_imu`].
fn last_log_report() -> Option<sinscal::io::LogSummary> {
    let guard = LOG_SETUP.lock().unwrap_or_else(|p| p.into_inner());
    guard.as_ref()?.last.as_ref().map(|r| r.get())
}

/// Lines of a capped list, for messages.
fn lines(list: impl Iterator<Item = u64>, total: u64) -> String {
    let shown: Vec<String> = list.take(10).map(|l| l.to_string()).collect();
    let more = total.saturating_sub(shown.len() as u64);
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// Prints what reading the log found (gaps, dropped duplicates, replaced
/// outliers) to stderr.
fn print_log_summary() {
    let Some(r) = last_log_report() else { return };
    let what = match r.place {
        sinscal::io::stream::Place::Line => "line",
        sinscal::io::stream::Place::Record => "record",
    };
    let say = |level: &str, count: u64, at: Vec<u64>, what_happened: &str, why: &str| {
        if count > 0 {
            let at = lines(at.into_iter(), count);
            eprintln!(
                "{level}: {}: {count} {what_happened}, at {what} {at}{why}",
                r.path
            );
        }
    };
    say(
        "note",
        r.gap_count,
        r.gaps.iter().map(|g| g.line).collect(),
        "gap(s) in the time stamps",
        " (allowed between operations; inside one it is an error)",
    );
    say(
        "warning",
        r.duplicate_count,
        r.duplicates.iter().map(|d| d.line).collect(),
        "row(s) identical to the previous one dropped",
        "",
    );
    say(
        "warning",
        r.outlier_count,
        r.outliers.iter().map(|o| o.line).collect(),
        "sample(s) beyond the sensor range replaced by the previous sample's rates",
        "",
    );
}

/// The log's own words on a navigation gap: its line and the samples
/// missing.
fn gap_detail(e: &anyhow::Error) -> Option<String> {
    let to = e.chain().find_map(|c| {
        let nav =
            c.downcast_ref::<NavError>()
                .or_else(|| match c.downcast_ref::<CalibrationError>() {
                    Some(CalibrationError::Nav(n)) => Some(n),
                    _ => None,
                });
        match nav {
            Some(NavError::Gap { to, .. }) => Some(*to),
            _ => None,
        }
    })?;
    let r = last_log_report()?;
    let g = r.gap_ending_at(to)?;
    let what = match r.place {
        sinscal::io::stream::Place::Line => "line",
        sinscal::io::stream::Place::Record => "record",
    };
    Some(format!(
        "{}: the time jumps from {} s to {} s at {what} {}: {} sample(s) missing",
        r.path,
        g.after_t,
        g.before_t + r.nominal_dt,
        g.line,
        g.missing
    ))
}

/// A log that can be read only once may not be asked for `passes` > 1.
fn one_pass(imu: &Path, passes: usize, why: &str) -> Result<()> {
    if passes > 1 && is_stream(imu) {
        bail!(
            "{}: a pipe or standard input can be read only once, and {why} reads the log up to {passes} times: save the log to a file",
            imu.display()
        );
    }
    Ok(())
}

/// The plan with absolute times: as written when it carries them, else
/// found from the log (rest and turn intervals, checked against the plan).
pub fn timed_for_log(plan: Plan, imu: &Path) -> Result<Plan> {
    if plan.has_times() {
        return Ok(plan);
    }
    one_pass(
        imu,
        2,
        "finding the operation times (a plan without start_s)",
    )?;
    let samples = open_imu(imu)?;
    let seg = sinscal::segment::segment(&plan, samples).with_context(|| {
        format!(
            "segmenting {} against the plan (it has no start_s times)",
            imu.display()
        )
    })?;
    eprintln!(
        "{} has no operation times: found them in the log\n{seg}",
        plan.name
    );
    Ok(seg.plan)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if let Some(d) = gap_detail(&e) {
                eprintln!("  {d}");
            }
            if e.downcast_ref::<commands::SelfCheckFailed>().is_some() {
                return ExitCode::from(3);
            }
            ExitCode::from(1)
        }
    }
}

/// The plan file and unit file of a command, as inputs no output may
/// replace.
fn plan_input(plan: &Option<PathBuf>) -> Vec<(PathBuf, &'static str)> {
    plan.iter().map(|p| (p.clone(), "plan")).collect()
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(args) => cmd_demo::run(args),
        Command::Simulate {
            plan,
            unit,
            seed,
            out,
            json,
        } => {
            let mut inputs = plan_input(&plan);
            if Path::new(&unit).is_file() {
                inputs.push((PathBuf::from(&unit), "unit file"));
            }
            let plan = load_plan(&plan)?;
            if let Some(w) = plan.check_sample_rate()? {
                eprintln!("warning: {w}");
            }
            simulate(&plan, &UnitSpec::load(&unit)?, seed, &out, json, &inputs)
        }
        Command::Navigate {
            plan,
            imu,
            log,
            alignment,
            out,
            json,
            reject_outliers,
        } => {
            let mut inputs = plan_input(&plan);
            inputs.push((imu.clone(), "log"));
            inputs.extend(spec_input(&imu, &log));
            set_log_spec(&imu, &log)?;
            let plan = load_plan(&plan)?;
            configure_log(&plan, None, reject_outliers)?;
            // Refuse a bad output before reading anything.
            Outputs::new(&refs(&inputs)).check_planned(&out)?;
            let plan = timed_for_log(plan, &imu)?;
            navigate(&plan, &imu, alignment, &out, json, &inputs)?;
            print_log_summary();
            Ok(())
        }
        Command::Calibrate {
            plan: plan_path,
            imu,
            log,
            prior,
            out,
            no_gravity_measurement,
            iterate,
            reject_outliers,
            alignment,
            json,
            algorithm,
            strict,
        } => {
            let unit = UnitSpec::load(&prior)?;
            let mut opts = CalibrationOptions::for_unit(&unit);
            opts.gravity_measurement = !no_gravity_measurement;
            if let Some(n) = iterate {
                opts.max_iterations = n;
                opts.auto_iterate = false;
            }
            if let Some(a) = alignment {
                opts.alignment = a;
            }
            let mut inputs = plan_input(&plan_path);
            inputs.push((imu.clone(), "log"));
            inputs.extend(spec_input(&imu, &log));
            set_log_spec(&imu, &log)?;
            if Path::new(&prior).is_file() {
                inputs.push((PathBuf::from(&prior), "unit file"));
            }
            let plan = load_plan(&plan_path)?;
            if algorithm == Algorithm::Original {
                // Refused before the log is read (or segmented).
                sinscal::baseline::check_base_terms(&unit)?;
                sinscal::baseline::check_plan(&plan)?;
            }
            configure_log(&plan, Some(&unit), reject_outliers)?;
            Outputs::new(&refs(&inputs)).check_planned(&out.join("calibration.json"))?;
            let passes = match algorithm {
                Algorithm::Telescopic => iterate.unwrap_or(1),
                Algorithm::Original => 1,
            };
            one_pass(&imu, passes, "--iterate")?;
            if is_stream(&imu) {
                // Read once: one pass, and the envelope check warns.
                opts.auto_iterate = false;
            }
            let plan = timed_for_log(plan, &imu)?;
            let job = commands::CalibrateJob {
                plan: &plan,
                unit: &unit,
                opts: &opts,
                imu: &imu,
                out: &out,
                as_json: json,
            };
            match algorithm {
                // The noise check runs on the calibration's own pass.
                Algorithm::Telescopic => commands::calibrate(&job, strict)?,
                Algorithm::Original => commands::calibrate_original(&job, strict)?,
            }
            print_log_summary();
            Ok(())
        }
        Command::Analyze {
            plan,
            prior,
            tau,
            no_gravity_measurement,
            json,
        } => {
            let unit = UnitSpec::load(&prior)?;
            let mut opts = CalibrationOptions::for_unit(&unit);
            opts.gravity_measurement = !no_gravity_measurement;
            let plan = load_plan(&plan)?;
            // Every τ is checked (size, sample rate) before any is run.
            for &t in &tau {
                let p = plan
                    .with_nav_time(t)
                    .with_context(|| format!("--tau {t}"))?;
                p.check_sample_rate()?;
            }
            if let Some(w) = plan.check_sample_rate()? {
                eprintln!("warning: {w}");
            }
            commands::analyze(&plan, &unit, &opts, &tau, json)
        }
        Command::Apply(args) => cmd_tools::run_apply(args),
        Command::Convert(args) => cmd_tools::run_convert(args),
        Command::Export(args) => cmd_tools::run_export(args),
        Command::Compare(args) => cmd_compare::run(args),
        Command::Design(args) => cmd_design::run(args),
        Command::Noise(args) => cmd_noise::run(args),
    }
}

/// `(path, what)` pairs as the library takes them.
pub fn refs<'a>(inputs: &'a [(PathBuf, &'static str)]) -> Vec<(&'a Path, &'static str)> {
    inputs.iter().map(|(p, w)| (p.as_path(), *w)).collect()
}

/// Simulates into `out`: imu.csv, truth.json and plan.toml, committed as
/// one set (a failure leaves the folder as it was).
fn simulate(
    plan: &Plan,
    unit: &UnitSpec,
    seed: u64,
    out: &Path,
    as_json: bool,
    inputs: &[(PathBuf, &'static str)],
) -> Result<()> {
    let mut outputs = Outputs::new(&refs(inputs));
    outputs.folder(out)?;
    let truth = sim::draw_truth(plan, unit, seed);
    let log_path = out.join("imu.csv");
    let mut writer = ImuCsvWriter::create(&outputs.check(&log_path)?)?;
    let run = sim::simulate(plan, unit, &truth, seed, |s| writer.write(s))?;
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

fn navigate(
    plan: &Plan,
    imu: &Path,
    mode: AlignmentMode,
    out: &Path,
    json: bool,
    inputs: &[(PathBuf, &'static str)],
) -> Result<()> {
    let reader = open_imu(imu)?;
    let mut outputs = Outputs::new(&refs(inputs));
    let mut file = outputs.create(out)?;
    writeln!(file, "t,op,v_e,v_n,x_e,x_n,q0,q1,q2,q3")?;
    let mut sink = CsvOutput {
        file,
        path: out.to_path_buf(),
    };
    run_plan(
        plan,
        reader,
        NavOptions {
            mode,
            check_units: true,
        },
        &mut sink,
    )
    .with_context(|| format!("navigating {}", imu.display()))?;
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
