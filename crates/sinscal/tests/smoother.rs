//! The fixed-interval smoother's attitude-error history agrees with the
//! truth (the navigator's attitude against the simulator's) within its own
//! σ, and its velocity residuals are at the measurement-noise level.

use sinscal::calibration::detailed::calibrate_detailed;
use sinscal::calibration::{filter_setup, CalibrationOptions};
use sinscal::filter::smoother::smooth;
use sinscal::filter::StoredModel;
use sinscal::imu::UnitSpec;
use sinscal::nav::attitude_error;
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::telescope::PHI_E;

use crate::common;

#[test]
fn smoothed_attitude_history_matches_the_truth() {
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav").unwrap();
    let (_, truth, samples) = common::simulate_to_vec(&plan, &unit, 9);
    let model: StoredModel = common::stored_model(&plan, &unit, &samples);
    let nav = common::navigate(&plan, &samples);
    let (_filter, hist) = smooth(&filter_setup(&plan, &unit, true), &model).unwrap();
    let mut z2 = 0.0;
    let mut count = 0.0;
    let mut res2 = 0.0;
    for (k, h) in hist.iter().enumerate() {
        let recs: Vec<_> = nav
            .records
            .iter()
            .filter(|r| r.op == k && r.t_nav > 0.0)
            .collect();
        assert_eq!(recs.len(), h.x.len());
        for ((r, x), s) in recs.iter().zip(&h.x).zip(&h.sigma) {
            let c_true = sim::true_attitude(&plan, &truth, k, r.t);
            let phi = attitude_error(&r.attitude.to_rotation_matrix().into_inner(), &c_true);
            for i in 0..3 {
                z2 += ((x[PHI_E + i] - phi[i]) / s[PHI_E + i]).powi(2);
                count += 1.0;
            }
        }
        for r in &h.residual {
            res2 += r[0] * r[0] + r[1] * r[1];
        }
    }
    let rms_z = (z2 / count).sqrt();
    let rms_res = (res2 / (count / 3.0 * 2.0)).sqrt();
    eprintln!("attitude: RMS normalized error {rms_z:.3}; velocity residual RMS {rms_res:.3e} m/s");
    // Normalized errors are strongly correlated in time, so the RMS over one
    // run scatters; 0.5–1.5 brackets a consistent smoother.
    assert!(rms_z > 0.5 && rms_z < 1.5, "{rms_z}");
    // Residuals: the base vibration σ (1e-4 m/s) is the measurement noise.
    assert!(rms_res > 0.5e-4 && rms_res < 1.5e-4, "{rms_res}");
}

/// The detailed calibration (smoother, σ history) ends with the one-pass
/// calibration's estimate and σ: the same measurements, the rests' gravity
/// included, in the same filter (1e-9 relative: the same arithmetic in
/// another order of calls).
#[test]
fn detailed_calibration_ends_at_the_one_pass_estimate() {
    let plan = sim::timed_plan(&common::reduced_default_plan(4));
    let unit = UnitSpec::preset("nav").unwrap();
    let (_, _, samples) = common::simulate_to_vec(&plan, &unit, 3);
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.auto_iterate = false;
    assert!(opts.rest_gravity);
    let one = common::calibrate_samples(&plan, &unit, &opts, &samples).unwrap();
    let detailed =
        calibrate_detailed(&plan, &unit, &opts, samples.iter().copied().map(Ok), 50).unwrap();
    let (a, b) = (&one.posterior, &detailed.result.posterior);
    for p in unit.terms.params() {
        let i = p.index();
        let (sa, sb) = (a.sigma(i), b.sigma(i));
        assert!(
            (sa - sb).abs() <= 1e-9 * sa,
            "{}: σ {sa:e} vs {sb:e}",
            p.name()
        );
        let (ea, eb) = (a.estimate[i], b.estimate[i]);
        assert!(
            (ea - eb).abs() <= 1e-9 * sa,
            "{}: {ea:e} vs {eb:e}",
            p.name()
        );
        // The history ends where the filter does, before the last
        // operation's rests are measured: never below the final σ.
        let last = detailed.sigma_history.sigma[i].last().copied().unwrap();
        assert!(
            last >= sb * (1.0 - 1e-12),
            "{}: history {last:e} < {sb:e}",
            p.name()
        );
    }
}
