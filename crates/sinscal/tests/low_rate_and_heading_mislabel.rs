//! What the innovation test and the orientation check must catch: a 10 Hz
//! log of turns at 30°/s fails the innovation test every time. A 90°
//! heading mislabel in the plan does not (measured with the orientation
//! check off, seed 1, MEMS, τ = 30 s: the overall test passes, one
//! operation of 14 fails at α = 0.01); the direct orientation check
//! refuses it every time.

use crate::common;
use sinscal::calibration::CalibrationOptions;
use sinscal::imu::UnitSpec;
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;

/// Failed operations and whether the overall test failed, at α = 0.01.
fn innovation_failures(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: &[ImuSample],
) -> (Vec<usize>, bool) {
    let r = common::calibrate_samples(plan, unit, opts, samples).unwrap_or_else(|e| panic!("{e}"));
    let t = r.innovations.chi_square_test(0.01);
    let overall = t.overall.as_ref().is_some_and(|o| !o.passed());
    (t.failed_operations(), overall)
}

#[test]
fn a_10_hz_log_fails_the_innovation_test_every_time() {
    let unit = UnitSpec::preset("nav").unwrap();
    let mut file = Plan::default_plan().with_nav_time(30.0).unwrap().to_file();
    file.bench.sample_rate_hz = 10.0;
    let plan = sim::timed_plan(&Plan::from_file(file, "10 Hz").unwrap());
    let opts = CalibrationOptions::for_unit(&unit);
    for seed in 1..=4 {
        let (timed, samples) = common::simulated_log(&plan, &unit, seed);
        let (failed, overall) = innovation_failures(&timed, &unit, &opts, &samples);
        eprintln!(
            "seed {seed}: {} operations failed, overall failed: {overall}",
            failed.len()
        );
        assert!(overall && !failed.is_empty(), "seed {seed}: {failed:?}");
    }
}

#[test]
fn a_90_degree_heading_mislabel_is_refused_every_time() {
    let unit = UnitSpec::preset("mems").unwrap();
    let mut file = Plan::default_plan().with_nav_time(30.0).unwrap().to_file();
    file.bench.sample_rate_hz = 100.0;
    let truth_plan = sim::timed_plan(&Plan::from_file(file.clone(), "true").unwrap());
    // Operation 1 written 90° off in heading (x East, y North → y East, x
    // South: the same up axis).
    assert_eq!(file.operations[0].orientation, "E=+x N=+y U=+z");
    file.operations[0].orientation = "E=+y N=-x U=+z".into();
    let opts = CalibrationOptions::for_unit(&unit);
    for seed in 1..=4 {
        let (timed, samples) = common::simulated_log(&truth_plan, &unit, seed);
        let starts: Vec<f64> = timed.operations.iter().map(|o| o.start).collect();
        let wrong = Plan::from_file(file.clone(), "mislabelled")
            .unwrap()
            .with_start_times(&starts)
            .unwrap();
        let e = common::calibrate_samples(&wrong, &unit, &opts, &samples)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains("operation 1"), "seed {seed}: {e}");
        if seed == 1 {
            // Why the direct check is needed: the innovation test alone
            // passes the mislabelled plan overall, and one failed
            // operation of 14 is no verdict on a plan.
            let mut off = opts;
            off.check_orientation = false;
            let (failed, overall) = innovation_failures(&wrong, &unit, &off, &samples);
            eprintln!(
                "orientation check off: failed operations {failed:?}, overall failed: {overall}"
            );
            assert!(failed.len() <= 1 && !overall, "{failed:?} {overall}");
        }
    }
}
