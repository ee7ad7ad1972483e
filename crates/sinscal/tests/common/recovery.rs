//! Noise-free recovery against the prior pull.
//!
//! On a noise-free log the telescopic filter is a linear estimator with a
//! Gaussian prior N(0, P₀) on the constants; its estimate (MAP) is not the
//! truth p but p + e with e = −P·P₀⁻¹·p, P the posterior covariance (the
//! nuisance states' truth is zero after the alignment link, so only the
//! constants pull). Normalized by the prior σ: ẽ = −P̃·p̃. A parameter the
//! plan determines has P̃ ≈ 0 and no pull; one it does not determine is
//! pulled toward zero by as much as the analysis says. The prediction uses
//! the analysis' covariance (the plan alone, no data), so comparing the
//! calibration's error with it tests the filter, the error model and the
//! data against a prediction the calibration did not make.

use nalgebra::{DMatrix, DVector};
use sinscal::analysis::analyze;
use sinscal::calibration::{calibrate, calibrate_once, CalibrationOptions, WeakDirection};
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::io::LogError;
use sinscal::plan::Plan;
use sinscal::sim;

/// One parameter's recovery, every number in prior σ.
#[derive(Debug, Clone)]
pub struct RecoveryRow {
    pub param: Param,
    /// (estimate − truth) / σ₀.
    pub error: f64,
    /// The prior pull −P̃·p̃ the analysis predicts.
    pub pull: f64,
    /// Posterior σ / σ₀ from the analysis.
    pub ratio: f64,
    /// Posterior σ / σ₀ from the calibration.
    pub cal_ratio: f64,
}

impl RecoveryRow {
    /// Error left once the prior pull is taken off (prior σ).
    pub fn residual(&self) -> f64 {
        self.error - self.pull
    }
}

/// A recovery run: its rows (the unit's parameters in state order), the
/// analysis' weakest directions and the calibration's iterations.
pub struct Recovery {
    pub rows: Vec<RecoveryRow>,
    pub weakest: Vec<WeakDirection>,
    pub iterations: usize,
}

/// The unit's parameters at alternating +1/−1 prior σ (zero beyond its
/// terms).
pub fn alternating_truth(unit: &UnitSpec) -> ParamVector {
    let n = unit.terms.n_params();
    ParamVector::from_fn(|i, _| {
        if i < n {
            unit.prior_sigma[i] * if i % 2 == 0 { 1.0 } else { -1.0 }
        } else {
            0.0
        }
    })
}

/// Calibrates a noise-free log of `plan` simulated with `unit` (its truth
/// set, `noise` false) and compares each error with the prior pull.
/// One pass streams the log; more (`opts.max_iterations`) hold it in
/// memory to compensate and recalibrate.
pub fn recover(plan: &Plan, unit: &UnitSpec, opts: &CalibrationOptions) -> Recovery {
    let truth_p = unit.truth.expect("a recovery needs the unit's truth");
    assert!(!unit.noise, "a recovery is noise-free");
    let n = unit.terms.n_params();
    let timed = sim::timed_plan(plan);
    let (post, iterations) = if opts.max_iterations <= 1 {
        let truth = sim::draw_truth(&timed, unit, 0);
        let post = sim::with_stream(&timed, unit, &truth, 0, |s| {
            calibrate_once(&timed, unit, opts, s, None)
        })
        .expect("calibration of a simulated log");
        (post, 1)
    } else {
        let (_, _, samples) = super::simulate_to_vec(&timed, unit, 0);
        let r = calibrate(&timed, unit, opts, || {
            Ok::<_, LogError>(samples.iter().copied().map(Ok))
        })
        .expect("calibration of a simulated log");
        (r.posterior, r.iterations)
    };
    let analysis = analyze(&timed, unit, opts, None).expect("analysis of the plan");
    let sigma0 = DVector::from_fn(n, |i, _| unit.prior_sigma[i]);
    let cov = &analysis.posterior.covariance;
    let pn = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (sigma0[i] * sigma0[j]));
    let pt = DVector::from_fn(n, |i, _| truth_p[i] / sigma0[i]);
    let pull = -(&pn * &pt);
    let rows = unit
        .terms
        .params()
        .iter()
        .enumerate()
        .map(|(i, &param)| RecoveryRow {
            param,
            error: (post.estimate[i] - truth_p[i]) / sigma0[i],
            pull: pull[i],
            ratio: analysis.rows[i].ratio(),
            cal_ratio: post.sigma(i) / sigma0[i],
        })
        .collect();
    Recovery {
        rows,
        weakest: analysis.weakest,
        iterations,
    }
}

impl Recovery {
    /// Prints every row and the weakest directions (`--nocapture`).
    pub fn print(&self, title: &str) {
        eprintln!("{title} ({} pass(es))", self.iterations);
        for r in &self.rows {
            eprintln!(
                "{:12} error {:+.2e} prior pull {:+.2e} residual {:+.2e} σ/σ0 {:.2e}",
                r.param.name(),
                r.error,
                r.pull,
                r.residual(),
                r.ratio
            );
        }
        for w in &self.weakest {
            eprintln!("weakest: {}", w.describe());
        }
    }
}

impl Recovery {
    /// The recovery criterion (tests/extended_model.rs, tests/multiposition.rs):
    /// each error equals its prior pull to 1e-3 σ plus 10 % of the
    /// posterior σ (the chain is not exactly linear: tests/linear_model.rs
    /// measures a few 1e-3 of the signal; the k2_z/as_z pair of the 46,
    /// collinear at rest where f_z² = g·|f_z| and separated only in the
    /// turns, sits 5.3 % and 6.0 % of its σ from the linear prediction
    /// since the size effect's ω̇ regressor uses nominal rates; every other
    /// parameter within 4.3 %); the analysis' σ agrees with the
    /// calibration's to 5 %; and a parameter not recovered to 1e-3 σ is one
    /// the analysis says the plan does not determine to that level:
    /// σ/σ₀ ≥ 0.02 (its own pull ~(σ/σ₀)² ≥ 4e-4) or a pull above half of
    /// 1e-3 (the other half the chain's nonlinearity: ≤ 4e-4 σ measured on
    /// the default plan's determined parameters). Returns those (name,
    /// σ/σ₀); panics with every failure.
    pub fn undetermined_or_fail(&self) -> Vec<(String, f64)> {
        let mut undetermined = Vec::new();
        let mut failures = Vec::new();
        for r in &self.rows {
            let name = r.param.name();
            if (r.cal_ratio / r.ratio - 1.0).abs() >= 0.05 {
                failures.push(format!(
                    "{name}: analysis σ ratio {:.4e}, calibration {:.4e}",
                    r.ratio, r.cal_ratio
                ));
            }
            if r.residual().abs() > 1e-3 + 0.1 * r.ratio {
                failures.push(format!(
                    "{name}: error {:+.2e}, prior pull {:+.2e}",
                    r.error, r.pull
                ));
            }
            if r.error.abs() > 1e-3 {
                if r.ratio < 0.02 && r.pull.abs() <= 5e-4 {
                    failures.push(format!("{name}: error {:+.2e} not explained", r.error));
                }
                undetermined.push((name.to_string(), r.ratio));
            }
        }
        assert!(failures.is_empty(), "{failures:#?}");
        undetermined
    }
}
