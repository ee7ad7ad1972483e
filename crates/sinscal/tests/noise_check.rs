//! The calibration's noise-model check on its own pass
//! ([`noise::WhiteNoiseCheck`] watching the navigation) gives the same
//! result as the check that reads the log by itself
//! ([`noise::check_white_noise`]): same samples, same segments, so the
//! results must be equal, not merely close. The original algorithm's pass
//! carries the same check.

use crate::common;
use sinscal::calibration::{calibrate_observed, CalibrationOptions};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::noise::{self, WhiteNoiseCheck};
use sinscal::original::calibrate_original_observed;
use sinscal::plan::Plan;
use sinscal::sim;

fn both_ways(unit: &UnitSpec, prior: &UnitSpec, mode: AlignmentMode) {
    let plan = sim::timed_plan(&Plan::default_plan().with_nav_time(20.0).unwrap());
    let samples = common::simulated_samples(&plan, unit, 4);
    let read = noise::check_white_noise(&plan, prior, samples.iter().copied().map(Ok), "log")
        .expect("the alignments are long enough");
    let mut check = WhiteNoiseCheck::new(&plan, prior, "log");
    let mut opts = CalibrationOptions::for_unit(prior);
    opts.alignment = mode;
    calibrate_observed(
        &plan,
        prior,
        &opts,
        || Ok(samples.iter().copied().map(Ok)),
        &mut check,
    )
    .expect("calibrates");
    let watched = check.finish().expect("the same alignments");
    // The original algorithm's pass carries the same check.
    let mut check = WhiteNoiseCheck::new(&plan, prior, "log");
    calibrate_original_observed(
        &plan,
        prior,
        &opts,
        samples.iter().copied().map(Ok),
        &mut check,
    )
    .expect("the original algorithm runs");
    let original = check.finish().expect("the same alignments");
    assert_eq!(read, original);
    // Six sensors, and the check can fail: a prior ten times off is caught.
    assert_eq!(read.len(), 6);
    assert_eq!(read, watched);
    let wrong = read.iter().filter(|c| !c.agrees).count();
    if prior.arw > 5.0 * unit.arw {
        assert!(wrong >= 3, "{read:?}");
    }
}

#[test]
fn the_check_on_the_calibration_pass_equals_the_check_that_reads_the_log() {
    let unit = UnitSpec::preset("nav").unwrap();
    both_ways(&unit, &unit, AlignmentMode::SelfAlign);
    // A prior with ten times the true ARW, the gyros disagree.
    let mut prior = unit.clone();
    prior.arw *= 10.0;
    both_ways(&unit, &prior, AlignmentMode::SelfAlign);
}

#[test]
fn the_check_also_runs_through_the_bench_heading_orientation_guard() {
    let unit = UnitSpec::preset("mems").unwrap();
    both_ways(&unit, &unit, AlignmentMode::BenchHeading);
}
