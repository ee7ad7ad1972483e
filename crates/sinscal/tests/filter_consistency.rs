//! Monte Carlo consistency of the telescopic filter (docs/model.md §7): truth drawn
//! from the prior, noise on; the normalized errors (estimate − truth)/σ
//! must have mean ≈ 0 and standard deviation ≈ 1 for every parameter, and
//! the NEES must sit in its χ² band. This is what makes the reported σ
//! trustworthy.

use rayon::prelude::*;
use sinscal::calibration::CalibrationOptions;
use sinscal::filter::Posterior;
use sinscal::imu::{UnitSpec, N_PARAMS};
use sinscal::plan::Plan;
use sinscal::sim::{self, Truth};

use crate::common;
use crate::common::monte_carlo::{
    assert_standard_normal_100, calibrated_once, mean_and_std, normalized,
};

/// One calibration: the normalized errors of the 27 parameters, the NEES
/// over them (27 dof) and the number of passes.
struct Outcome {
    z: Vec<f64>,
    nees: f64,
    passes: usize,
}

fn outcome(post: &Posterior, truth: &Truth, passes: usize) -> Outcome {
    let e = nalgebra::DVector::from_fn(N_PARAMS, |i, _| post.estimate[i] - truth.params[i]);
    let p = post
        .covariance
        .view((0, 0), (N_PARAMS, N_PARAMS))
        .into_owned();
    let nees = (e.transpose() * p.cholesky().expect("posterior is PD").solve(&e))[0];
    Outcome {
        z: normalized(post, truth, N_PARAMS),
        nees,
        passes,
    }
}

/// One pass of the filter on a simulated log of `plan`.
fn run(plan: &Plan, unit: &UnitSpec, seed: u64) -> Outcome {
    let (truth, post) = calibrated_once(&sim::timed_plan(plan), unit, seed);
    outcome(&post, &truth, 1)
}

struct Stats {
    mean: Vec<f64>,
    std: Vec<f64>,
    nees: f64,
    passes: usize,
}

/// Per parameter the mean and std of the normalized errors, the mean NEES
/// and the most passes over `runs` outcomes of `run` (seeds from `seed0`).
fn monte_carlo(runs: u64, seed0: u64, run: impl Fn(u64) -> Outcome + Sync) -> Stats {
    let results: Vec<Outcome> = (0..runs).into_par_iter().map(|s| run(seed0 + s)).collect();
    let z: Vec<Vec<f64>> = results.iter().map(|r| r.z.clone()).collect();
    let (mean, std) = mean_and_std(&z);
    let nees = results.iter().map(|r| r.nees).sum::<f64>() / runs as f64;
    let passes = results.iter().map(|r| r.passes).max().unwrap_or(0);
    for i in 0..N_PARAMS {
        eprintln!(
            "{:12} mean {:+.3} std {:.3}",
            sinscal::imu::Param::BASE[i].name(),
            mean[i],
            std[i]
        );
    }
    eprintln!("mean NEES {nees:.2} (dof {N_PARAMS}), at most {passes} passes, runs {runs}");
    Stats {
        mean,
        std,
        nees,
        passes,
    }
}

/// The mean NEES of N runs: N·mean ~ χ²(27N); its 99% band by the normal
/// approximation, 27 ± 2.576·√(2·27/N).
fn assert_mean_nees_in_band(nees: f64, runs: u64) {
    let half = 2.576 * (2.0 * 27.0 / runs as f64).sqrt();
    assert!((nees - 27.0).abs() < half, "mean NEES {nees}");
}

/// 200 runs, |mean| < 0.25, std in [0.8, 1.25]: a sample mean of N(0, 1)
/// has σ = 0.07, the sample std σ ≈ 0.05, so each bound is ≳ 3.5σ wide. (24
/// runs, whose 99.9 % bounds are looser, let one of 27 parameters out by
/// chance 3 % of the time; 200 run in ~30 s on 2 cores.)
#[test]
fn normalized_errors_are_standard_normal_200_runs() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let runs = 200;
    let s = monte_carlo(runs, 1000, |seed| run(&plan, &unit, seed));
    assert_standard_normal_100(&s.mean, &s.std);
    assert_mean_nees_in_band(s.nees, runs);
}

/// MEMS preset: bench-heading alignment and iteration (compensate, then
/// recalibrate).
fn run_mems(plan: &Plan, unit: &UnitSpec, seed: u64) -> Outcome {
    let timed = sim::timed_plan(plan);
    let (_, truth, samples) = common::simulate_to_vec(&timed, unit, seed);
    let mut opts = CalibrationOptions::for_unit(unit);
    opts.max_iterations = 5;
    let r = common::calibrate_samples(&timed, unit, &opts, &samples).unwrap();
    outcome(&r.posterior, &truth, r.iterations)
}

fn mems_monte_carlo(runs: u64) -> Stats {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("mems").unwrap();
    monte_carlo(runs, 5000, |seed| run_mems(&plan, &unit, seed))
}

/// MEMS, CI version (8 runs): the iteration converges within 5 passes and
/// the pooled normalized errors (27 × 8 values) have mean and spread of a
/// standard normal: pooled mean within 3.29/√216, pooled std² within the
/// 99.9% χ²(215)/215 band [0.71, 1.33].
#[test]
fn mems_iteration_converges_and_is_consistent_small() {
    let runs = 8;
    let Stats {
        mean,
        std,
        passes: iterations,
        ..
    } = mems_monte_carlo(runs);
    assert!(iterations <= 5, "iterations {iterations}");
    let m = mean.iter().sum::<f64>() / N_PARAMS as f64;
    let var = std.iter().map(|s| s * s).sum::<f64>() / N_PARAMS as f64
        + mean.iter().map(|x| (x - m).powi(2)).sum::<f64>() / N_PARAMS as f64;
    let total = (runs * N_PARAMS as u64) as f64;
    assert!(m.abs() < 3.29 / total.sqrt(), "pooled mean {m}");
    assert!(var > 0.71 && var < 1.33, "pooled variance {var}");
}

/// MEMS, the full check: per parameter |mean| < 0.25 and std in
/// [0.8, 1.25], iteration ≤ 5, NEES in its 99% band, over 200 runs.
///
/// Why 200 and not 50: with 50 runs these bounds are tighter than the
/// sampling spread itself (the mean bound is 1.77/√50-σ, the std bounds
/// about 2σ of a χ²(49)), so a perfectly consistent estimator passes all
/// 27 only 9% of the time (5000 simulated sets of 50 runs drawn from N(0, R)
/// with R this filter's posterior correlation; 5% for independent
/// parameters), and 19% of the time five or more fail, as in the first
/// 50-run set (seeds 5000–5049: b_az, γa_zy, γg_yx, γg_yz std 0.77–0.79,
/// ρ_zy std 1.30 and mean −0.27). The accelerometer biases and
/// misalignments are strongly correlated, so one fluctuation moves the six
/// together: seeds 7000–7049 gave them means of ±0.3 with std 0.88–0.98,
/// seeds 9000–9149 all 27 within |mean| ≤ 0.18, std 0.92–1.07, NEES 27.00.
/// With 200 runs the same bounds are passed with probability 0.99; seeds
/// 5000–5199 (this test): all 27 pass, std 0.865–1.085, |mean| ≤ 0.134,
/// mean NEES 26.57 (band 27 ± 1.34), at most 4 iterations.
#[test]
#[ignore = "Monte Carlo of 200 iterated MEMS calibrations, ~15 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored filter_consistency::mems_iteration_converges_and_is_consistent_200_runs"]
fn mems_iteration_converges_and_is_consistent_200_runs() {
    let runs = 200;
    let Stats {
        mean,
        std,
        nees,
        passes: iterations,
    } = mems_monte_carlo(runs);
    assert!(iterations <= 5);
    assert_standard_normal_100(&mean, &std);
    assert_mean_nees_in_band(nees, runs);
}
