//! The original algorithm's σ against its real error on hidden-truth logs:
//! truth drawn from the prior, noise on. The slope noise alone would
//! understate the error 1.6× at τ = 120 s and 3× at τ ≥ 300 s; with the
//! bound of the neglected terms added ([`neglected_slope`]) the normalized
//! errors (estimate − truth)/σ must have an RMS of at most ~1.
//!
//! Default plan at 100 Hz (the slopes at rest do not depend on the rate),
//! navigation-grade unit, self-alignment.

use sinscal::calibration::CalibrationOptions;
use sinscal::imu::UnitSpec;
use sinscal::original::{calibrate_original, neglected_slope};
use sinscal::plan::{Plan, DEFAULT_PLAN_TOML};
use sinscal::sim;

fn plan_100hz(tau: f64) -> Plan {
    let text = DEFAULT_PLAN_TOML.replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0");
    let plan = Plan::from_toml_str(&text, "default plan at 100 Hz").unwrap();
    sim::timed_plan(&plan.with_nav_time(tau).unwrap())
}

/// Pooled RMS of the normalized errors over the parameters the original
/// estimates on its own and over the runs: (with the noise σ, with the
/// total σ), and the worst per-parameter RMS with the total σ.
fn study(tau: f64, runs: u64) -> (f64, f64, f64) {
    use rayon::prelude::*;
    let plan = plan_100hz(tau);
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let per_run: Vec<Vec<(f64, f64)>> = (0..runs)
        .into_par_iter()
        .map(|i| {
            let seed = 300 + i;
            let truth = sim::draw_truth(&plan, &unit, seed);
            let r = sim::with_stream(&plan, &unit, &truth, seed, |s| {
                calibrate_original(&plan, &unit, &opts, s)
            })
            .unwrap();
            r.selection
                .params
                .iter()
                .map(|&p| {
                    let e = r.estimate.estimate[p.index()] - truth.params[p.index()];
                    (
                        e / r.estimate.noise_sigma(p).unwrap(),
                        e / r.estimate.sigma(p).unwrap(),
                    )
                })
                .collect()
        })
        .collect();
    let n = (per_run.len() * per_run[0].len()) as f64;
    let rms = |f: &dyn Fn(&(f64, f64)) -> f64| {
        (per_run.iter().flatten().map(|z| f(z).powi(2)).sum::<f64>() / n).sqrt()
    };
    let worst = (0..per_run[0].len())
        .map(|j| {
            (per_run.iter().map(|r| r[j].1.powi(2)).sum::<f64>() / per_run.len() as f64).sqrt()
        })
        .fold(0.0, f64::max);
    (rms(&|z| z.0), rms(&|z| z.1), worst)
}

fn report(tau: f64, runs: u64) -> (f64, f64, f64) {
    let (old, new, worst) = study(tau, runs);
    eprintln!(
        "τ = {tau} s, {runs} runs: RMS of (est − truth)/σ: {old:.2} with the noise σ, {new:.2} with the bound (worst parameter {worst:.2})"
    );
    (old, new, worst)
}

#[test]
fn neglected_terms_bound_covers_the_error_quick() {
    let (old, new, worst) = report(300.0, 6);
    // The defect being covered is there: the noise σ alone is exceeded.
    assert!(old > 1.5, "noise-only RMS {old}");
    // The bound covers it: pooled RMS ≤ 1.2 (15 parameters × 6 runs, but
    // correlated: the bound leaves room for sampling), and it is not
    // vacuous (≥ 0.3: a σ three times the error would be useless).
    assert!((0.3..=1.2).contains(&new), "RMS with the bound {new}");
    assert!(worst <= 2.0, "worst parameter RMS {worst}");
}

/// Larger version over τ:
/// cargo test --release -p sinscal --test tests -- --ignored --nocapture original_sigma::
#[test]
#[ignore = "Monte Carlo of 4 τ × 30 runs, a few minutes on 2 cores: cargo test --release -p sinscal --test tests -- --ignored --nocapture original_sigma::neglected_terms_bound_covers_the_error_sweep"]
fn neglected_terms_bound_covers_the_error_sweep() {
    for tau in [30.0, 120.0, 300.0, 600.0] {
        let (_, new, worst) = report(tau, 30);
        assert!(new <= 1.15, "τ = {tau}: RMS with the bound {new}");
        assert!(worst <= 1.6, "τ = {tau}: worst parameter RMS {worst}");
    }
}

#[test]
fn neglected_slope_needs_a_line() {
    // No window → no bound (and no panic).
    let plan = plan_100hz(30.0);
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let truth = sim::draw_truth(&plan, &unit, 1);
    let r = sim::with_stream(&plan, &unit, &truth, 1, |s| {
        calibrate_original(&plan, &unit, &opts, s)
    })
    .unwrap();
    assert!(neglected_slope(&r.operations[0], 5, 0).is_none());
    assert!(neglected_slope(&r.operations[0], 0, 0).is_some());
}
