//! The filter's innovations are what its model says they are: on clean
//! simulated data each operation's normalized innovation squared is χ² with
//! its degrees of freedom, so the per-operation test at significance α
//! fails in about a fraction α of the operations; a 1000 m/s spike in one
//! navigation sample of one operation makes that operation fail.

use crate::common;
use sinscal::calibration::{CalibrationOptions, CalibrationResult};
use sinscal::imu::UnitSpec;
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;

fn calibrated(plan: &Plan, unit: &UnitSpec, samples: &[ImuSample]) -> CalibrationResult {
    let opts = CalibrationOptions::for_unit(unit);
    common::calibrate_samples(plan, unit, &opts, samples).unwrap()
}

/// Per-operation failures of the χ² test at `alpha` over `runs` clean runs.
fn clean_failures(runs: u64, alpha: f64, nav_s: f64) -> (usize, usize) {
    let unit = UnitSpec::preset("nav").unwrap();
    let plan = sim::timed_plan(&Plan::default_plan().with_nav_time(nav_s).unwrap());
    let (mut failed, mut tested) = (0, 0);
    for seed in 0..runs {
        let (timed, samples) = common::simulated_log(&plan, &unit, 100 + seed);
        let r = calibrated(&timed, &unit, &samples);
        let test = r.innovations.chi_square_test(alpha);
        for (op, t) in &test.per_operation {
            eprintln!(
                "seed {seed} op {:2}: NIS/dof {:.4} (dof {}, bounds {:.4}..{:.4})",
                op + 1,
                t.ratio(),
                t.dof,
                t.lower / t.dof as f64,
                t.upper / t.dof as f64
            );
        }
        tested += test.per_operation.len();
        failed += test.failed_operations().len();
    }
    (failed, tested)
}

#[test]
fn clean_data_fails_the_per_operation_test_at_about_its_rate() {
    // 2 runs × 14 operations at α = 0.2: 28 tests, expected 5.6 failures;
    // P(X ≥ 14) < 0.001 for a binomial(28, 0.2). A model whose innovation
    // variance were off by 10% would fail nearly every operation (with
    // ~700 degrees of freedom per operation at τ = 30 s the bounds are
    // ±7% of the dof).
    let alpha = 0.2;
    let (failed, tested) = clean_failures(2, alpha, 30.0);
    eprintln!("{failed} of {tested} operations failed at α = {alpha}");
    assert_eq!(tested, 28);
    assert!(failed < 14, "{failed} of {tested}");
}

/// The same over 20 runs (280 tests at α = 0.2: 56 expected, σ 6.7):
/// cargo test --release -p sinscal --test tests -- --ignored innovations::clean_data_failure_rate_over_many_runs
#[test]
#[ignore = "20 simulations, ~10 s (56 of 280 failed at α = 0.2): cargo test --release -p sinscal --test tests -- --ignored innovations::clean_data_failure_rate_over_many_runs"]
fn clean_data_failure_rate_over_many_runs() {
    let alpha = 0.2;
    let (failed, tested) = clean_failures(20, alpha, 30.0);
    let rate = failed as f64 / tested as f64;
    eprintln!("{failed} of {tested} operations failed at α = {alpha}: rate {rate:.3}");
    // ±3σ of the binomial around α.
    let sd = (alpha * (1.0 - alpha) / tested as f64).sqrt();
    assert!((rate - alpha).abs() < 3.0 * sd, "rate {rate}");
}

#[test]
fn a_velocity_spike_fails_its_operation() {
    let unit = UnitSpec::preset("nav").unwrap();
    let plan = sim::timed_plan(&Plan::default_plan().with_nav_time(30.0).unwrap());
    let (timed, mut samples) = common::simulated_log(&plan, &unit, 7);
    // One sample 10 s into the navigation of operation 6 (index 5) gets a
    // Δv of 1000 m/s on its x axis.
    let k = 5;
    let t_spike = timed.operations[k].nav_start() + 10.0;
    let i = samples
        .iter()
        .position(|s| s.t >= t_spike)
        .expect("the log covers operation 6");
    samples[i].dv.x += 1000.0;
    let r = calibrated(&timed, &unit, &samples);
    let test = r.innovations.chi_square_test(0.01);
    let failed = test.failed_operations();
    eprintln!("failed operations (from 0): {failed:?}");
    assert!(failed.contains(&k), "{failed:?}");
    // Earlier operations cannot see it (the innovations are causal).
    assert!(failed.iter().all(|&op| op >= k), "{failed:?}");
    // The largest normalized innovation is in that operation, at or just
    // after the spike.
    let worst = r.innovations.worst[0];
    eprintln!("worst: {worst:?}");
    assert_eq!(worst.op, k);
    assert!(
        worst.t_nav >= 10.0 - 1e-9 && worst.t_nav <= 10.2,
        "{worst:?}"
    );
    assert!(worst.normalized.abs() > 100.0, "{worst:?}");
}
