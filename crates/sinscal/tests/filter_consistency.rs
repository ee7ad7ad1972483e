//! Monte Carlo consistency of the telescopic filter (docs/model.md §7): truth drawn
//! from the prior, noise on; the normalized errors (estimate − truth)/σ
//! must have mean ≈ 0 and standard deviation ≈ 1 for every parameter, and
//! the NEES must sit in its χ² band. This is what makes the reported σ
//! trustworthy.

use rayon::prelude::*;
use sinscal::calibration::{calibrate_once, CalibrationOptions};
use sinscal::imu::{UnitSpec, N_PARAMS};
use sinscal::plan::Plan;
use sinscal::sim;

/// Normalized errors of the 27 parameters and the NEES over p (27 dof).
fn run(plan: &Plan, unit: &UnitSpec, seed: u64) -> (Vec<f64>, f64) {
    let timed = sim::timed_plan(plan);
    let truth = sim::draw_truth(&timed, unit, seed);
    let opts = CalibrationOptions::for_unit(unit);
    let post = sim::with_stream(&timed, unit, &truth, seed, |s| {
        calibrate_once(&timed, unit, &opts, s, None)
    })
    .unwrap();
    let z: Vec<f64> = (0..N_PARAMS)
        .map(|i| (post.estimate[i] - truth.params[i]) / post.sigma(i))
        .collect();
    let e = nalgebra::DVector::from_fn(N_PARAMS, |i, _| post.estimate[i] - truth.params[i]);
    let p = post
        .covariance
        .view((0, 0), (N_PARAMS, N_PARAMS))
        .into_owned();
    let nees = (e.transpose() * p.cholesky().expect("posterior is PD").solve(&e))[0];
    (z, nees)
}

struct Stats {
    mean: Vec<f64>,
    std: Vec<f64>,
    nees: f64,
}

fn monte_carlo(plan: &Plan, unit: &UnitSpec, runs: u64) -> Stats {
    let results: Vec<(Vec<f64>, f64)> = (0..runs)
        .into_par_iter()
        .map(|s| run(plan, unit, 1000 + s))
        .collect();
    let n = runs as f64;
    let mean: Vec<f64> = (0..N_PARAMS)
        .map(|i| results.iter().map(|r| r.0[i]).sum::<f64>() / n)
        .collect();
    let std: Vec<f64> = (0..N_PARAMS)
        .map(|i| {
            (results
                .iter()
                .map(|r| (r.0[i] - mean[i]).powi(2))
                .sum::<f64>()
                / (n - 1.0))
                .sqrt()
        })
        .collect();
    let nees = results.iter().map(|r| r.1).sum::<f64>() / n;
    for i in 0..N_PARAMS {
        eprintln!(
            "{:12} mean {:+.3} std {:.3}",
            sinscal::imu::Param::ALL[i].name(),
            mean[i],
            std[i]
        );
    }
    eprintln!("mean NEES {nees:.2} (dof {N_PARAMS}, runs {runs})");
    Stats { mean, std, nees }
}

/// CI version: 24 runs. With N runs the sample mean of a N(0,1) variable has
/// σ = 1/√N and (N−1)s² ~ χ²(N−1); the bounds are the 99.9% quantiles of
/// those, so that 27 parameters pass together by chance with ≳97%.
#[test]
fn normalized_errors_are_standard_normal_small() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let runs = 24;
    let s = monte_carlo(&plan, &unit, runs);
    let n = runs as f64;
    let mean_bound = 3.29 / n.sqrt();
    // χ²(23) 0.05% and 99.95% quantiles: 7.53 and 51.2 (tables).
    let (lo, hi) = ((7.53 / (n - 1.0)).sqrt(), (51.2 / (n - 1.0)).sqrt());
    for i in 0..N_PARAMS {
        let name = sinscal::imu::Param::ALL[i].name();
        assert!(s.mean[i].abs() < mean_bound, "{name}: mean {}", s.mean[i]);
        assert!(s.std[i] > lo && s.std[i] < hi, "{name}: std {}", s.std[i]);
    }
    // Mean NEES of N runs: N·mean ~ χ²(27N); 99% band by the normal
    // approximation 27 ± 2.576·√(2·27/N).
    let half = 2.576 * (2.0 * 27.0 / n).sqrt();
    assert!((s.nees - 27.0).abs() < half, "mean NEES {}", s.nees);
}

/// The full check: ≥ 200 runs, |mean| < 0.25, std in [0.8, 1.25].
#[test]
#[ignore = "long Monte Carlo (200 runs, ~3 min on 2 cores): cargo test --release -p sinscal --test tests -- --ignored filter_consistency::normalized_errors_are_standard_normal_200_runs"]
fn normalized_errors_are_standard_normal_200_runs() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let runs = 200;
    let s = monte_carlo(&plan, &unit, runs);
    for i in 0..N_PARAMS {
        let name = sinscal::imu::Param::ALL[i].name();
        assert!(s.mean[i].abs() < 0.25, "{name}: mean {}", s.mean[i]);
        assert!(
            s.std[i] >= 0.8 && s.std[i] <= 1.25,
            "{name}: std {}",
            s.std[i]
        );
    }
    // 99% band of the mean NEES over 200 runs: 27 ± 2.576·√(2·27/200).
    let half = 2.576 * (2.0 * 27.0 / runs as f64).sqrt();
    assert!((s.nees - 27.0).abs() < half, "mean NEES {}", s.nees);
}

/// MEMS preset: bench-heading alignment and iteration (compensate, then
/// recalibrate). Returns normalized errors and the iteration count.
fn run_mems(plan: &Plan, unit: &UnitSpec, seed: u64) -> (Vec<f64>, f64, usize) {
    use sinscal::calibration::calibrate;
    let timed = sim::timed_plan(plan);
    let truth = sim::draw_truth(&timed, unit, seed);
    let mut samples = Vec::new();
    sim::simulate(&timed, unit, &truth, seed, |s| {
        samples.push(*s);
        Ok::<(), ()>(())
    })
    .unwrap();
    let mut opts = CalibrationOptions::for_unit(unit);
    opts.max_iterations = 5;
    let r = calibrate(&timed, unit, &opts, || {
        Ok::<_, sinscal::io::LogError>(samples.iter().copied().map(Ok))
    })
    .unwrap();
    let z: Vec<f64> = (0..N_PARAMS)
        .map(|i| (r.posterior.estimate[i] - truth.params[i]) / r.posterior.sigma(i))
        .collect();
    let e = nalgebra::DVector::from_fn(N_PARAMS, |i, _| r.posterior.estimate[i] - truth.params[i]);
    let p = r
        .posterior
        .covariance
        .view((0, 0), (N_PARAMS, N_PARAMS))
        .into_owned();
    let nees = (e.transpose() * p.cholesky().expect("posterior is PD").solve(&e))[0];
    (z, nees, r.iterations)
}

fn mems_monte_carlo(runs: u64) -> (Vec<f64>, Vec<f64>, f64, usize) {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("mems").unwrap();
    let results: Vec<_> = (0..runs)
        .into_par_iter()
        .map(|s| run_mems(&plan, &unit, 5000 + s))
        .collect();
    let n = runs as f64;
    let mean: Vec<f64> = (0..N_PARAMS)
        .map(|i| results.iter().map(|r| r.0[i]).sum::<f64>() / n)
        .collect();
    let std: Vec<f64> = (0..N_PARAMS)
        .map(|i| {
            (results
                .iter()
                .map(|r| (r.0[i] - mean[i]).powi(2))
                .sum::<f64>()
                / (n - 1.0))
                .sqrt()
        })
        .collect();
    let nees = results.iter().map(|r| r.1).sum::<f64>() / n;
    let iterations = results.iter().map(|r| r.2).max().unwrap_or(0);
    for i in 0..N_PARAMS {
        eprintln!(
            "{:12} mean {:+.3} std {:.3}",
            sinscal::imu::Param::ALL[i].name(),
            mean[i],
            std[i]
        );
    }
    eprintln!("MEMS: mean NEES {nees:.2}, max iterations {iterations}, runs {runs}");
    (mean, std, nees, iterations)
}

/// MEMS, CI version (8 runs): the iteration converges within 5 passes and
/// the pooled normalized errors (27 × 8 values) have mean and spread of a
/// standard normal: pooled mean within 3.29/√216, pooled std² within the
/// 99.9% χ²(215)/215 band [0.71, 1.33].
#[test]
fn mems_iteration_converges_and_is_consistent_small() {
    let runs = 8;
    let (mean, std, _nees, iterations) = mems_monte_carlo(runs);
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
#[ignore = "long Monte Carlo (200 MEMS runs with iteration, ~15 min on 2 cores): cargo test --release -p sinscal --test tests -- --ignored filter_consistency::mems_iteration_converges_and_is_consistent_200_runs"]
fn mems_iteration_converges_and_is_consistent_200_runs() {
    let runs = 200;
    let (mean, std, nees, iterations) = mems_monte_carlo(runs);
    assert!(iterations <= 5);
    for i in 0..N_PARAMS {
        let name = sinscal::imu::Param::ALL[i].name();
        assert!(mean[i].abs() < 0.25, "{name}: mean {}", mean[i]);
        assert!(std[i] >= 0.8 && std[i] <= 1.25, "{name}: std {}", std[i]);
    }
    let half = 2.576 * (2.0 * 27.0 / runs as f64).sqrt();
    assert!((nees - 27.0).abs() < half, "mean NEES {nees}");
}
