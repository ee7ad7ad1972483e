//! `sinscal` command-line tool: parses the arguments and runs the command.
//! Each command (`commands/`) resolves its arguments once and passes the
//! values down; the helpers they share are `args` (argument types),
//! `imu_log` (how a run reads its log), `output` (printing) and `exit`
//! (how a failed run ends).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod args;
mod commands;
mod exit;
mod imu_log;
mod output;

use commands::{analyze, apply, calibrate, compare, convert, demo, design, export};
use commands::{navigate, noise, simulate};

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
    Demo(demo::DemoArgs),
    /// Simulate a calibration experiment: IMU log, truth and timed plan.
    ///
    /// Example: sinscal simulate --unit nav --seed 7 --out run1
    Simulate(simulate::SimulateArgs),
    /// Calibrate: estimate all 27 parameters with the telescopic Kalman filter.
    ///
    /// Example: sinscal calibrate --plan run1/plan.toml --imu run1/imu.csv --out run1
    Calibrate(calibrate::CalibrateArgs),
    /// Achievable accuracy of a plan without data (covariance analysis).
    ///
    /// Example: sinscal analyze --unit nav --tau 30,120,600
    Analyze(analyze::AnalyzeArgs),
    /// Align and navigate every operation of a log; write the 10 Hz output.
    ///
    /// Example: sinscal navigate --plan run1/plan.toml --imu run1/imu.csv --out run1/nav.csv
    Navigate(navigate::NavigateArgs),
    /// Compensate a log with a calibration: invert the error model (size
    /// effect included) with the estimates of calibration.json.
    ///
    /// Example: sinscal apply --calibration run1/calibration.json --imu run2/imu.csv --out run2/imu-comp.csv
    Apply(apply::ApplyArgs),
    /// Convert an IMU log between CSV, binary, PSINS float32 and a CSV in a
    /// bench's own layout (by --to, --out-spec or the output's extension).
    ///
    /// Example: sinscal convert --in run1/imu.csv --out run1/imu.bin
    Convert(convert::ConvertArgs),
    /// Export a calibration for firmware and other tools: per sensor a 3×3
    /// matrix M and bias b with corrected = M·(raw − b), the lever arms,
    /// and the extended terms, as JSON, YAML or a PSINS-style text file.
    ///
    /// Example: sinscal export --calibration run1/calibration.json --format yaml --out run1/compensation.yaml
    Export(export::ExportArgs),
    /// Monte Carlo comparison of the telescopic filter with the original
    /// algorithm over a sweep of post-turn navigation times τ.
    ///
    /// Example: sinscal compare --unit nav --runs 100 --tau 30,120,600,3600 --seed 1 --out cmp
    Compare(compare::CompareArgs),
    /// Design the plan that determines the parameters best within a
    /// bench-time budget (covariance analysis of candidate operations).
    ///
    /// Example: sinscal design --unit nav --objective worst --exclude s_a --out des
    Design(design::DesignArgs),
    /// Noise identification: overlapping Allan deviation of the six sensors
    /// with 95 % intervals, and a fit of quantization, white (ARW/VRW), bias
    /// instability, random walk and ramp, from a static log or the rests of
    /// a calibration log (--plan).
    ///
    /// Example: sinscal noise --imu static.bin --out noise
    Noise(noise::NoiseArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Demo(args) => demo::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Navigate(args) => navigate::run(args),
        Command::Apply(args) => apply::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Export(args) => export::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Design(args) => design::run(args),
        Command::Noise(args) => noise::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => exit::fail(&e),
    }
}
