//! Setup shared by the integration tests: a unit with fixed errors,
//! simulation into memory, navigation and calibration of a log in memory,
//! test plans written from their settings.

pub mod linear_model;
pub mod monte_carlo;
pub mod plans;
pub mod recovery;
pub mod tables;

use sinscal::calibration::{
    build_model, calibrate, CalibrationError, CalibrationOptions, CalibrationResult,
};
use sinscal::filter::{Posterior, StoredModel};
use sinscal::imu::{ParamVector, UnitSpec};
use sinscal::io::{ImuSample, LogError};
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
    let (run, samples) = simulate_truth_to_vec(plan, unit, &truth, seed);
    (run, truth, samples)
}

/// Simulates `plan` with `unit` and a given `truth` (one drawn and then
/// edited) into memory: the run and every sample.
pub fn simulate_truth_to_vec(
    plan: &Plan,
    unit: &UnitSpec,
    truth: &Truth,
    seed: u64,
) -> (SimRun, Vec<ImuSample>) {
    let mut samples = Vec::new();
    let run = sim::simulate(plan, unit, truth, seed, |s| {
        samples.push(*s);
        Ok::<(), std::convert::Infallible>(())
    })
    .expect("simulation into memory cannot fail");
    (run, samples)
}

/// The timed plan and every sample of a simulation of `plan` with `unit`.
pub fn simulated_log(plan: &Plan, unit: &UnitSpec, seed: u64) -> (Plan, Vec<ImuSample>) {
    let (run, _, samples) = simulate_to_vec(plan, unit, seed);
    (run.plan, samples)
}

/// Every sample of a simulation of `plan` with `unit`.
pub fn simulated_samples(plan: &Plan, unit: &UnitSpec, seed: u64) -> Vec<ImuSample> {
    simulate_to_vec(plan, unit, seed).2
}

/// Calibrates `unit` on `samples` (read again for every iteration).
pub fn calibrate_samples(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: &[ImuSample],
) -> Result<CalibrationResult, CalibrationError> {
    calibrate(plan, unit, opts, || {
        Ok::<_, LogError>(samples.iter().copied().map(Ok))
    })
}

/// The stored linear model (C constants) of `samples`, with `unit`'s
/// default calibration options, linearized about zero errors.
pub fn stored_model<const C: usize>(
    plan: &Plan,
    unit: &UnitSpec,
    samples: &[ImuSample],
) -> StoredModel<C> {
    let opts = CalibrationOptions::for_unit(unit);
    let mut model = StoredModel::<C>::default();
    build_model::<C, _, _>(
        plan,
        unit,
        &opts,
        samples.iter().copied().map(Ok),
        &mut model,
        None,
    )
    .expect("the model of a simulated log");
    model
}

/// Aligns and navigates every operation of `samples` (default options).
pub fn navigate(plan: &Plan, samples: &[ImuSample]) -> RecordCollector {
    navigate_with(plan, samples, NavOptions::default())
}

/// Aligns and navigates every operation of `samples` with `opts`.
pub fn navigate_with(plan: &Plan, samples: &[ImuSample], opts: NavOptions) -> RecordCollector {
    let mut out = RecordCollector::default();
    run_plan(plan, samples.iter().copied().map(Ok), opts, &mut out)
        .expect("navigation of a simulated log");
    out
}

/// The default plan's geometry with the given rate, turn acceleration and
/// durations, without times (the simulator lays them on its sample grid).
pub fn default_geometry(rate_hz: f64, accel_deg_s2: f64, align_s: f64, nav_s: f64) -> Plan {
    let mut file = Plan::default_plan().to_file();
    file.bench.sample_rate_hz = rate_hz;
    file.defaults.accel_deg_s2 = accel_deg_s2;
    file.defaults.align_s = align_s;
    file.defaults.nav_s = nav_s;
    for o in &mut file.operations {
        o.start_s = None;
    }
    Plan::from_file(file, "default geometry").expect("valid plan")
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
pub fn posterior_differences(a: &Posterior, b: &Posterior) -> (f64, f64) {
    let (mut de, mut ds) = (0.0f64, 0.0f64);
    for i in 0..a.estimate.len() {
        de = de.max((a.estimate[i] - b.estimate[i]).abs() / a.sigma(i));
        ds = ds.max((a.sigma(i) / b.sigma(i) - 1.0).abs());
    }
    (de, ds)
}

/// Largest difference of the estimates (in σ of `a`) and of the covariance
/// (relative to σ_iσ_j of `a`) between two posteriors of the same constants.
pub fn estimate_and_covariance_differences(a: &Posterior, b: &Posterior) -> (f64, f64) {
    let n = a.estimate.len();
    let (mut de, mut dp) = (0.0f64, 0.0f64);
    for i in 0..n {
        let s = a.sigma(i);
        de = de.max((a.estimate[i] - b.estimate[i]).abs() / s);
        for j in 0..n {
            dp = dp.max((a.covariance[(i, j)] - b.covariance[(i, j)]).abs() / (s * a.sigma(j)));
        }
    }
    (de, dp)
}

/// The plan checked against `samples` as a calibration checks it
/// ([`sinscal::orientation::OrientationGuard`] around a navigation in
/// `mode`): the orientation checks (or the first refusal) and every turn
/// checked up to where the run stopped.
pub fn check_plan(
    plan: &Plan,
    unit: &UnitSpec,
    mode: sinscal::imu::AlignmentMode,
    samples: &[ImuSample],
) -> (
    Result<Vec<sinscal::orientation::OrientationCheck>, sinscal::orientation::OrientationError>,
    Vec<sinscal::orientation::TurnResult>,
) {
    use sinscal::orientation::{GuardError, OrientationGuard};
    let mut out = RecordCollector::default();
    let mut guard = OrientationGuard::new(plan, unit, &mut out);
    let opts = NavOptions {
        mode,
        check_units: true,
    };
    let run = run_plan(plan, samples.iter().copied().map(Ok), opts, &mut guard);
    let turns = guard.turn_results();
    let checks = match run {
        Ok(()) => guard.finish(),
        Err(GuardError::Orientation(e)) => Err(e),
        Err(GuardError::Inner(e)) => panic!("navigation of a simulated log: {e}"),
    };
    (checks, turns)
}
