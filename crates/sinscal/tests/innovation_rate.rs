//! How often the calibration's innovation χ² test fails on clean simulated
//! data of the default plan, for the 27, 31 and 46 terms of the nav and
//! mems presets.
//!
//! When the model is right the overall NIS is χ²(dof), so its
//! standardized value z = (NIS − dof)/√(2 dof) is N(0, 1) (dof is some
//! 30 000 here, where the χ² is normal to 1e-2), and the overall test at
//! significance α fails in a fraction α of the runs. The mean and spread
//! of z over seeds are the sharper check: a model mismatch shows there
//! long before it shows in the count of failures.

use rayon::prelude::*;
use sinscal::calibration::file::INNOVATION_SIGNIFICANCE;
use sinscal::calibration::{calibrate_once_with_innovations, CalibrationOptions};
use sinscal::imu::{Param, UnitSpec};
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common;
use crate::common::plans::{turn, Bench};

/// z of the overall NIS, overall test passed, failed operations, operations
/// tested.
type RunTest = (f64, bool, usize, usize);

/// One clean run: (z of the overall NIS, overall test passed, failed
/// operations, operations tested) at `alpha` per test, and whether the
/// family of tests at `alpha` family-wise (the calibration file's `passed`)
/// passed.
fn run(plan: &Plan, unit: &UnitSpec, seed: u64, alpha: f64) -> (RunTest, bool) {
    let truth = sim::draw_truth(plan, unit, seed);
    let opts = CalibrationOptions::for_unit(unit);
    let (_, stats) = sim::with_stream(plan, unit, &truth, seed, |s| {
        calibrate_once_with_innovations(plan, unit, &opts, s, None)
    })
    .expect("calibration of a simulated log");
    let test = stats.chi_square_test(alpha);
    let overall = test.overall.expect("the default plan has measurements");
    let z = (overall.nis - overall.dof as f64) / (2.0 * overall.dof as f64).sqrt();
    let family = stats.family_test(alpha);
    let family_passed =
        family.failed_operations().is_empty() && family.overall.is_some_and(|t| t.passed());
    (
        (
            z,
            overall.passed(),
            test.failed_operations().len(),
            test.per_operation.len(),
        ),
        family_passed,
    )
}

/// Summary over `seeds` of one preset: (mean z, std z, overall failures,
/// per-operation failures, per-operation tests, runs whose family of tests
/// failed).
struct Rate {
    mean: f64,
    std: f64,
    op_failed: usize,
    family_failed: usize,
}

fn rate(preset: &str, seeds: std::ops::Range<u64>, alpha: f64) -> Rate {
    let unit = UnitSpec::preset(preset).expect("built-in preset");
    let plan = sim::timed_plan(&Plan::default_plan());
    let runs: Vec<_> = seeds
        .clone()
        .into_par_iter()
        .map(|seed| (seed, run(&plan, &unit, seed, alpha)))
        .collect();
    for (seed, ((z, passed, f, n), family)) in &runs {
        eprintln!(
            "{preset:8} seed {seed:3}: overall z {z:+.2} ({}), {f} of {n} operations failed; family {}",
            if *passed { "inside" } else { "OUTSIDE" },
            if *family { "passed" } else { "FAILED" }
        );
    }
    let n = runs.len() as f64;
    let z = |r: &(u64, (RunTest, bool))| r.1 .0 .0;
    let mean = runs.iter().map(z).sum::<f64>() / n;
    let std = (runs.iter().map(|r| (z(r) - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let overall_failed = runs.iter().filter(|r| !r.1 .0 .1).count();
    let op_failed = runs.iter().map(|r| r.1 .0 .2).sum();
    let op_tested: usize = runs.iter().map(|r| r.1 .0 .3).sum();
    let family_failed = runs.iter().filter(|r| !r.1 .1).count();
    eprintln!(
        "{preset:8}: z mean {mean:+.3} std {std:.3} over {} seeds; overall failed {overall_failed}; \
         operations failed {op_failed} of {op_tested} at α = {alpha}; \
         family (α = {alpha} in all) failed in {family_failed} runs",
        runs.len()
    );
    Rate {
        mean,
        std,
        op_failed,
        family_failed,
    }
}

/// The rate for each preset over 24 seeds (144 default-plan calibrations):
/// cargo test --release -p sinscal --test tests -- --ignored --nocapture innovation_rate::
///
/// Bounds: with N = 24 the mean of z is N(0, 1/N), |mean| < 3.29/√N at
/// 99.9%; (N−1)s² ~ χ²(23), whose 0.05% and 99.95% quantiles are 6.92 and
/// 52.0 (regularized incomplete gamma function); per-operation failures are
/// binomial(14N, α) at α = 0.01 (expected 3.4, P(X ≥ 12) = 2e-4).
///
/// Measured: z mean +0.12, +0.12, +0.11, +0.07, +0.06, +0.06 and std 0.89,
/// 0.89, 0.88, 0.91, 0.91, 0.91 for nav, nav-31, nav-46, mems, mems-31,
/// mems-46; the overall test failed in 0 of 24 runs of each (nominal 0.24),
/// the per-operation tests in 7, 6, 7, 5, 5, 5 of 336 (nominal 3.4).
/// The file's `passed` (overall and all 14 operations inside) is one family
/// of 15 tests, each at 1%/15
/// ([`sinscal::filter::InnovationStats::family_test`]): with each at 1% the
/// family would fail at 1 − 0.99¹⁵ ≈ 14% (measured 7, 6, 7, 4, 4, 4 of 24);
/// as one family it failed in 0, 0, 1, 0, 0, 0 of 24 (1 of 144; nominal
/// ≤ 1.44).
#[test]
#[ignore = "144 default-plan calibrations, ~6 min on 2 busy cores: cargo test --release -p sinscal --test tests -- --ignored --nocapture innovation_rate::clean_data_innovation_test_rate_27_31_46"]
fn clean_data_innovation_test_rate_27_31_46() {
    let alpha = INNOVATION_SIGNIFICANCE;
    let seeds = 0..24u64;
    let n = seeds.end as f64;
    let mut bad = Vec::new();
    let mut family_failed = 0;
    for preset in ["nav", "nav-31", "nav-46", "mems", "mems-31", "mems-46"] {
        let r = rate(preset, seeds.clone(), alpha);
        let (lo, hi) = ((6.92 / (n - 1.0)).sqrt(), (52.0 / (n - 1.0)).sqrt());
        if r.mean.abs() > 3.29 / n.sqrt() || r.std < lo || r.std > hi || r.op_failed >= 12 {
            bad.push(format!(
                "{preset}: z mean {:+.3} std {:.3}, {} operations failed",
                r.mean, r.std, r.op_failed
            ));
        }
        family_failed += r.family_failed;
    }
    // The family at α = 1% in all fails in at most 1% of clean runs
    // (Bonferroni): binomial(144, ≤ 0.01), expected ≤ 1.44, P(X ≥ 7) < 1e-3.
    // 15 tests each at 1% failed 32 of these 144 runs.
    assert!(
        family_failed < 7,
        "the family failed in {family_failed} of 144 runs"
    );
    assert!(bad.is_empty(), "{bad:?}");
}

/// The cause of the low NIS of the 31 and 46 terms: the simulator's base
/// vibration must be, at the instants where the accelerometer samples the
/// velocity, the white noise of σ_vib that the filter's velocity
/// measurement assumes (docs/model.md §3), also when the accelerometer
/// runs τ behind the gyros. A noise-free unit with only τ = 10 ms at rest:
/// the accumulated Δv at each output is v(t − τ) − v(−τ). Its variance
/// over the 600 s rest (2 axes × 6000 outputs) is σ_vib² within 5σ of the
/// sample variance (√(2/N) = 1.3%), its lag-1 correlation 0 within 5/√N.
/// With the vibration's knots on the sample clock instead, it was the
/// mixture (1 − u)e_j + u·e_(j+1), u = τ/0.1 s: variance 0.82 σ², lag-1
/// correlation 0.11.
#[test]
fn the_vibration_is_white_at_the_accelerometer_sampling_instants() {
    // One operation with a long rest before its turn.
    let bench = Bench::at(200.0).gap_align_nav_s(10.0, 600.0, 10.0);
    let plan = sim::timed_plan(&bench.plan("rest-600", &[turn("E=+x N=+y U=+z", "U", 90.0)]));
    let mut unit = UnitSpec::preset("nav-31").unwrap();
    unit.vrw = 0.0;
    unit.arw = 0.0;
    let mut p = sinscal::imu::ParamVector::zeros();
    p[Param::TauGa.index()] = 0.01;
    unit.truth = Some(p);
    let (run, _, samples) = common::simulate_to_vec(&plan, &unit, 3);
    let op = &run.plan.operations[0];
    let per_output = (plan.sample_rate_hz / plan.output_rate_hz).round() as usize;
    let sigma2 = plan.vibration_sigma.powi(2);
    let (mut ratio, mut rho) = (Vec::new(), Vec::new());
    for axis in 0..2 {
        let mut v = Vec::new();
        let mut acc = 0.0;
        for (i, s) in samples.iter().enumerate() {
            if s.t > op.turn_start() {
                break;
            }
            acc += s.dv[axis];
            if (i + 1) % per_output == 0 {
                v.push(acc);
            }
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let d: Vec<f64> = v.iter().map(|x| x - mean).collect();
        let var = d.iter().map(|x| x * x).sum::<f64>() / (n - 1.0);
        let lag1 = d.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1.0) / var;
        eprintln!(
            "axis {axis}: {} outputs, variance / σ_vib² {:.4}, lag-1 correlation {lag1:+.4}",
            v.len(),
            var / sigma2
        );
        ratio.push(var / sigma2);
        rho.push(lag1);
    }
    let n: f64 = 6000.0 * 2.0;
    let bound = 5.0 * (2.0 / n).sqrt();
    let mean_ratio = 0.5 * (ratio[0] + ratio[1]);
    assert!((mean_ratio - 1.0).abs() < bound, "variance ratio {ratio:?}");
    for r in rho {
        assert!(r.abs() < 5.0 / (n / 2.0).sqrt(), "lag-1 correlation {r}");
    }
}

/// The calibration's overall innovation test with nav-31 on two seeds
/// whose time offset is set to ±2 ms (2σ of the prior; the other
/// parameters drawn): z of the overall NIS within ±3.29 (99.9%). With the
/// vibration on the sample clock z fell by about 2.5 per ms of |τ|
/// (measured over the 24 seeds of the ignored test: seed 9, τ = −1.67 ms,
/// z = −4.08; the same seed with τ = 0 gave +0.18).
#[test]
fn nav_31_innovations_are_consistent_with_a_large_time_offset() {
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav-31").unwrap();
    let z: Vec<f64> = [(9u64, -2e-3), (4, 2e-3)]
        .par_iter()
        .map(|&(seed, tau)| {
            let mut u = unit.clone();
            let mut p = sim::draw_truth(&plan, &unit, seed).params;
            p[Param::TauGa.index()] = tau;
            u.truth = Some(p);
            run(&plan, &u, seed, INNOVATION_SIGNIFICANCE).0 .0
        })
        .collect();
    eprintln!("overall z: {z:?}");
    for z in z {
        assert!(z.abs() < 3.29, "z {z}");
    }
}
