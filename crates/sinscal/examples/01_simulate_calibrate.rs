//! Simulate a navigation-grade unit on the default plan, calibrate it with
//! the telescopic Kalman filter, and compare every estimate with the truth.
//!
//! Run: `cargo run --release -p sinscal --example 01_simulate_calibrate [SEED]`

use sinscal::report::tables::constant_unit;
use sinscal::{calibrate, sim, CalibrationOptions, Param, Plan, UnitSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed: u64 = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 7,
    };
    // The default plan at 100 Hz: the same operations, a quarter of the samples.
    let text = sinscal::plan::DEFAULT_PLAN_TOML
        .replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0");
    let plan = sim::timed_plan(&Plan::from_toml_str(&text, "default plan at 100 Hz")?);
    let unit = UnitSpec::preset("nav").expect("built-in preset");

    let truth = sim::draw_truth(&plan, &unit, seed);
    let mut log = Vec::new();
    let run = sim::simulate(&plan, &unit, &truth, seed, |s| {
        log.push(*s);
        Ok::<(), std::convert::Infallible>(())
    })?;
    println!(
        "simulated {} samples of {} operations (seed {seed})",
        run.samples,
        plan.operations.len()
    );

    let opts = CalibrationOptions::for_unit(&unit);
    let result = calibrate(&plan, &unit, &opts, || Ok(log.iter().copied().map(Ok)))?;

    println!(
        "{:<12} {:>8} {:>12} {:>12} {:>10} {:>8}",
        "parameter", "unit", "truth", "estimate", "sigma", "err/sig"
    );
    let mut worst: f64 = 0.0;
    for p in Param::BASE {
        let i = p.index();
        let (u, f) = constant_unit(i);
        let (e, s, t) = (
            result.posterior.estimate[i],
            result.posterior.sigma(i),
            truth.params[i],
        );
        let z = (e - t) / s;
        worst = worst.max(z.abs());
        println!(
            "{:<12} {:>8} {:>12.4} {:>12.4} {:>10.4} {:>+8.2}",
            p.name(),
            u,
            t / f,
            e / f,
            s / f,
            z
        );
    }
    println!("largest |error|/sigma over the 27: {worst:.2}");
    Ok(())
}
