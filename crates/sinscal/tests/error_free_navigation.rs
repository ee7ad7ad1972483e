//! An error-free, noise-free unit navigates the whole default plan: the
//! navigator's own errors (coning, sculling, frame rates, quadrature of the
//! truth) must stay below 1e-5 m/s and 1e-6 rad (docs/model.md §1).

use crate::common;

use sinscal::imu::UnitSpec;
use sinscal::nav::attitude_error;
use sinscal::plan::Plan;
use sinscal::sim;

#[test]
fn ideal_unit_default_plan_velocity_and_attitude() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("ideal").unwrap();
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 1);
    let out = common::navigate(&run.plan, &samples);
    assert_eq!(out.alignments.len(), 14);
    let mut worst_v: f64 = 0.0;
    let mut worst_phi: f64 = 0.0;
    for r in &out.records {
        let v = (r.v_e * r.v_e + r.v_n * r.v_n).sqrt();
        let c_true = sim::true_attitude(&run.plan, &truth, r.op, r.t);
        let phi = attitude_error(&r.attitude.to_rotation_matrix().into_inner(), &c_true).norm();
        worst_v = worst_v.max(v);
        worst_phi = worst_phi.max(phi);
    }
    eprintln!(
        "worst |V| = {worst_v:.3e} m/s, worst |phi| = {worst_phi:.3e} rad over {} outputs",
        out.records.len()
    );
    assert!(out.records.len() > 14 * 1200);
    assert!(worst_v < 1e-5, "velocity error {worst_v}");
    assert!(worst_phi < 1e-6, "attitude error {worst_phi}");
}
