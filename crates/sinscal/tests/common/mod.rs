//! Setup shared by the integration tests: a unit with fixed errors,
//! simulation into memory, navigation of a whole log.
#![allow(dead_code)] // each test file uses a part

pub mod recovery;

use sinscal::imu::{ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::plan::Plan;
use sinscal::sim::{self, SimRun, Truth};

/// A noise-free unit whose instrument errors are exactly `p` (SI).
pub fn unit_with_errors(p: ParamVector) -> UnitSpec {
    let mut unit = UnitSpec::preset("ideal").expect("built-in preset");
    unit.truth = Some(p);
    unit.noise = false;
    unit
}

/// Simulates `plan` with `unit` into memory: the run (with its timed plan),
/// the truth and every sample.
pub fn simulate_to_vec(plan: &Plan, unit: &UnitSpec, seed: u64) -> (SimRun, Truth, Vec<ImuSample>) {
    let truth = sim::draw_truth(plan, unit, seed);
    let mut samples = Vec::new();
    let run = sim::simulate(plan, unit, &truth, seed, |s| {
        samples.push(*s);
        Ok::<(), std::convert::Infallible>(())
    })
    .expect("simulation into memory cannot fail");
    (run, truth, samples)
}

/// Aligns and navigates every operation of `samples` (default options).
pub fn navigate(plan: &Plan, samples: &[ImuSample]) -> RecordCollector {
    let mut out = RecordCollector::default();
    run_plan(
        plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut out,
    )
    .expect("navigation of a simulated log");
    out
}
