//! The fast covariance analysis (a short nominal run, rests propagated in
//! closed form) equals the plain Riccati recursion over the whole nominal
//! run, step by step at the output rate.
//!
//! Tolerance: 1e-9 relative on every posterior σ and 1e-9 on every
//! correlation, as between the filters (measured: ~3e-11). The closed form
//! repeats the last rest interval of the short run, while the full run's
//! rest intervals differ by the error-free navigator's attitude drift (below
//! 1e-6 rad over the plan, docs/model.md §1, and far below that over one operation);
//! a 1-output error in the count of rest intervals would change the gyro
//! bias σ by ~1e-3.

use sinscal::analysis::{analyze_step_by_step, analyze_sweep, Analysis};
use sinscal::calibration::CalibrationOptions;
use sinscal::imu::UnitSpec;
use sinscal::plan::Plan;

fn worst(a: &Analysis, b: &Analysis) -> (f64, f64) {
    let mut ds: f64 = 0.0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(ra.name, rb.name);
        ds = ds.max((ra.posterior_sigma / rb.posterior_sigma - 1.0).abs());
    }
    let (ca, cb) = (a.posterior.correlation(), b.posterior.correlation());
    let dc = (ca - cb).abs().max();
    (ds, dc)
}

#[test]
fn closed_form_rests_equal_the_step_by_step_riccati() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let taus = [Some(30.0), Some(120.0), None];
    let fast = analyze_sweep(&plan, &unit, &opts, &taus).unwrap();
    for (a, &tau) in fast.iter().zip(&taus) {
        let slow = analyze_step_by_step(&plan, &unit, &opts, tau).unwrap();
        let (ds, dc) = worst(a, &slow);
        eprintln!("tau {tau:?}: sigma {ds:.2e}, correlation {dc:.2e}");
        assert!(ds < 1e-9 && dc < 1e-9, "tau {tau:?}: {ds} {dc}");
    }
}
