//! The calibration's white-noise check (`noise::check_white_noise`) on
//! clean simulated runs: a right prior alarms on at most 1 % of runs, a
//! wrong one alarms, and the fragment `sinscal noise` writes, used as the
//! prior, passes.

use std::path::PathBuf;

use crate::common;
use sinscal::imu::UnitSpec;
use sinscal::noise::{self, WhiteCheck};
use sinscal::plan::Plan;
use sinscal::sim;

/// The default plan with 20 s of navigation per operation: the alignments,
/// all the check reads, are the default plan's.
fn default_plan() -> Plan {
    sim::timed_plan(&Plan::default_plan().with_nav_time(20.0).unwrap())
}

fn multiposition_plan() -> Plan {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    sim::timed_plan(&Plan::from_path(&path).expect("the 19-position plan"))
}

fn check(plan: &Plan, truth: &UnitSpec, prior: &UnitSpec, seed: u64) -> Vec<WhiteCheck> {
    let samples = common::simulated_samples(plan, truth, seed);
    noise::check_white_noise(plan, prior, samples.iter().copied().map(Ok), "log")
        .expect("the alignments are long enough")
}

/// Runs (of `seeds`) on which some sensor alarms, with a right prior.
fn alarms(plan: &Plan, preset: &str, seeds: std::ops::RangeInclusive<u64>) -> Vec<String> {
    let unit = UnitSpec::preset(preset).unwrap();
    seeds
        .filter_map(|seed| {
            let bad: Vec<String> = check(plan, &unit, &unit, seed)
                .iter()
                .filter(|c| !c.agrees)
                .map(|c| format!("{} z {:.2}", c.sensor, (c.fitted - c.prior) / c.sigma))
                .collect();
            (!bad.is_empty()).then(|| format!("{preset} seed {seed}: {}", bad.join(", ")))
        })
        .collect()
}

// 36 runs (nav and mems on the default plan, nav on the 19-position plan),
// about 15 s in release. At most one alarm: a true rate of 1 % fails this
// with probability 5 %, a rate of 13 % passes it with probability 5 %
// (binomial); the ignored test below bounds the rate itself.
#[test]
fn clean_runs_rarely_alarm() {
    let mut all = alarms(&default_plan(), "nav", 1..=15);
    all.extend(alarms(&default_plan(), "mems", 1..=15));
    all.extend(alarms(&multiposition_plan(), "nav", 1..=6));
    assert!(all.len() <= 1, "{all:?}");
}

// 200 runs per preset on the default plan. At most 2 alarms of 200 per
// preset (an observed rate ≤ 1 %; a true rate of 3 % passes with
// probability 6 %).
#[test]
#[ignore = "about 3 min: cargo test --release -p sinscal --test tests -- --ignored noise_alarm_rate::clean_runs_rarely_alarm_200"]
fn clean_runs_rarely_alarm_200() {
    let found: Vec<(&str, Vec<String>)> = ["nav", "mems"]
        .into_iter()
        .map(|preset| {
            let t = std::time::Instant::now();
            let found = alarms(&default_plan(), preset, 1..=200);
            eprintln!(
                "{preset}: {} of 200 runs alarm ({:?}): {found:?}",
                found.len(),
                t.elapsed()
            );
            (preset, found)
        })
        .collect();
    assert!(found.iter().all(|f| f.1.len() <= 2), "{found:?}");
}

#[test]
fn an_arw_three_times_too_small_alarms() {
    let unit = UnitSpec::preset("nav").unwrap();
    let mut prior = unit.clone();
    prior.arw /= 3.0;
    for seed in 1..=3 {
        let checks = check(&default_plan(), &unit, &prior, seed);
        let gyros = checks
            .iter()
            .filter(|c| c.kind == noise::SensorKind::Gyro && !c.agrees)
            .count();
        assert_eq!(gyros, 3, "seed {seed}: {checks:?}");
    }
}

/// The advice: `sinscal noise --plan` on the run, its noise-unit.toml as
/// the prior. The fragment states one ARW and one VRW (the largest axis);
/// every axis must accept it.
#[test]
fn the_fragment_of_the_noise_command_clears_the_check() {
    let plan = default_plan();
    for preset in ["nav", "mems"] {
        let unit = UnitSpec::preset(preset).unwrap();
        for seed in [3, 7] {
            let samples = common::simulated_samples(&plan, &unit, seed);
            let (segs, opts) = noise::plan_rests(&plan, 1);
            let report = noise::analyse(samples.iter().copied().map(Ok), "log", Some(&segs), &opts)
                .expect("the rests are long enough");
            let text = noise::unit_fragment(&report, "log", Some(plan.vibration_sigma));
            let prior = UnitSpec::from_toml_str(&text, "noise-unit.toml").expect("reads");
            let checks =
                noise::check_white_noise(&plan, &prior, samples.iter().copied().map(Ok), "log")
                    .expect("the alignments are long enough");
            let bad: Vec<&WhiteCheck> = checks.iter().filter(|c| !c.agrees).collect();
            assert!(bad.is_empty(), "{preset} seed {seed}: {bad:?}\n{text}");
        }
    }
}
