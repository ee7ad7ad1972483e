//! Setup shared by the integration tests: a unit with fixed errors,
//! simulation into memory, navigation of a whole log.
#![allow(dead_code)] // each test file uses a part

pub mod recovery;

use sinscal::imu::{ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::plan::{Plan, DEFAULT_PLAN_TOML};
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

/// The default plan at 100 Hz with 100 s alignments (a study in seconds);
/// the first `ops` operations.
pub fn reduced_default_plan(ops: usize) -> Plan {
    let text = DEFAULT_PLAN_TOML
        .replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0")
        .replace("align_s = 300.0", "align_s = 100.0");
    assert!(
        !text.contains("400.0") && !text.contains("300.0"),
        "the default plan changed"
    );
    let mut file = Plan::from_toml_str(&text, "reduced").unwrap().to_file();
    file.operations.truncate(ops);
    for o in &mut file.operations {
        o.start_s = None;
    }
    Plan::from_file(file, "reduced").unwrap()
}

/// Largest difference of the estimates (in σ of `a`) and of σ (relative)
/// between two posteriors of the same constants.
pub fn posterior_differences(
    a: &sinscal::filter::Posterior,
    b: &sinscal::filter::Posterior,
) -> (f64, f64) {
    let (mut de, mut ds) = (0.0f64, 0.0f64);
    for i in 0..a.estimate.len() {
        de = de.max((a.estimate[i] - b.estimate[i]).abs() / a.sigma(i));
        ds = ds.max((a.sigma(i) / b.sigma(i) - 1.0).abs());
    }
    (de, ds)
}
