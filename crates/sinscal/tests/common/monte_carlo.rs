//! Monte Carlo of the calibration: truth drawn from the prior, noise on,
//! normalized errors (estimate − truth)/σ and the bounds of N(0, 1).

use rayon::prelude::*;
use sinscal::calibration::{calibrate_once, CalibrationOptions};
use sinscal::filter::Posterior;
use sinscal::imu::{Param, UnitSpec};
use sinscal::plan::Plan;
use sinscal::sim::{self, Truth};

/// One pass of the filter on a log of the timed `plan` simulated for
/// `unit` with `seed`: the truth and the posterior.
pub fn calibrated_once(plan: &Plan, unit: &UnitSpec, seed: u64) -> (Truth, Posterior) {
    let truth = sim::draw_truth(plan, unit, seed);
    let opts = CalibrationOptions::for_unit(unit);
    let post = sim::with_stream(plan, unit, &truth, seed, |s| {
        calibrate_once(plan, unit, &opts, s, None)
    })
    .expect("calibration of a simulated log");
    (truth, post)
}

/// (estimate − truth)/σ of the first `n` parameters.
pub fn normalized(post: &Posterior, truth: &Truth, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (post.estimate[i] - truth.params[i]) / post.sigma(i))
        .collect()
}

/// Per column, the sample mean and standard deviation of `rows` (one row
/// per run).
pub fn mean_and_std(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = rows.len() as f64;
    let cols = rows[0].len();
    let mean: Vec<f64> = (0..cols)
        .map(|i| rows.iter().map(|r| r[i]).sum::<f64>() / n)
        .collect();
    let std = (0..cols)
        .map(|i| (rows.iter().map(|r| (r[i] - mean[i]).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
        .collect();
    (mean, std)
}

/// Mean and std of the normalized errors of `unit`'s parameters over
/// `runs` one-pass calibrations of the timed `plan`, seeds from `seed0`
/// (printed per parameter).
pub fn normalized_error_stats(
    plan: &Plan,
    unit: &UnitSpec,
    runs: u64,
    seed0: u64,
) -> (Vec<f64>, Vec<f64>) {
    let np = unit.terms.n_params();
    let z: Vec<Vec<f64>> = (0..runs)
        .into_par_iter()
        .map(|s| {
            let (truth, post) = calibrated_once(plan, unit, seed0 + s);
            normalized(&post, &truth, np)
        })
        .collect();
    let (mean, std) = mean_and_std(&z);
    for i in 0..np {
        eprintln!(
            "{} {:12} mean {:+.3} std {:.3}",
            unit.name,
            Param::ALL[i].name(),
            mean[i],
            std[i]
        );
    }
    (mean, std)
}

/// A small Monte Carlo's bounds at the 99.9 % level of N(0, 1) statistics:
/// the mean within 3.29/√N; the std from (N−1)s² ~ χ²(N−1), whose 0.05 %
/// and 99.95 % quantiles (`chi2_lo`, `chi2_hi`) the caller gives.
pub fn assert_standard_normal_small(
    mean: &[f64],
    std: &[f64],
    runs: u64,
    chi2_lo: f64,
    chi2_hi: f64,
) {
    let n = runs as f64;
    let (lo, hi) = ((chi2_lo / (n - 1.0)).sqrt(), (chi2_hi / (n - 1.0)).sqrt());
    for i in 0..mean.len() {
        let name = Param::ALL[i].name();
        assert!(mean[i].abs() < 3.29 / n.sqrt(), "{name}: mean {}", mean[i]);
        assert!(std[i] > lo && std[i] < hi, "{name}: std {}", std[i]);
    }
}

/// The bounds for ≥ 100 runs: |mean| < 0.25, std in [0.8, 1.25].
pub fn assert_standard_normal_100(mean: &[f64], std: &[f64]) {
    for i in 0..mean.len() {
        let name = Param::ALL[i].name();
        assert!(mean[i].abs() < 0.25, "{name}: mean {}", mean[i]);
        assert!(std[i] >= 0.8 && std[i] <= 1.25, "{name}: std {}", std[i]);
    }
}
