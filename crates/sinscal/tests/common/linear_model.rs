//! The linear error model against the nonlinear simulator + navigator.

use sinscal::calibration::{build_model, CalibrationOptions};
use sinscal::filter::StoredModel;
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::plan::Plan;
use sinscal::telescope::{Vec7, VecC};

/// Worst relative mismatch over the operations of `plan` between the linear
/// error model of `model_unit` (C constants, linearized about and driven by
/// the true `p`) and the velocity error of a noise-free unit with errors `p`
/// through the simulator and the navigator: max |V_lin − V_nav| / peak
/// |V_nav|, and the operation where it is.
pub fn linear_model_mismatch<const C: usize>(
    plan: &Plan,
    model_unit: &UnitSpec,
    p: ParamVector,
) -> (f64, usize) {
    let unit = super::unit_with_errors(p);
    let (timed, samples) = super::simulated_log(plan, &unit, 0);
    let nav = super::navigate(&timed, &samples);
    let opts = CalibrationOptions::for_unit(model_unit);
    let mut model = StoredModel::<C>::default();
    let c = VecC::<C>::from_fn(|i, _| if i < C - 1 { p[i] } else { 0.0 });
    build_model::<C, _, _>(
        &timed,
        model_unit,
        &opts,
        samples.iter().copied().map(Ok),
        &mut model,
        Some(c),
    )
    .expect("the model of a simulated log");
    let mut worst: f64 = 0.0;
    let mut worst_op = 0;
    for (k, (start, ints)) in model.starts.iter().zip(&model.intervals).enumerate() {
        let mut x: Vec7 = start.link * c;
        let recs: Vec<_> = nav
            .records
            .iter()
            .filter(|r| r.op == k && r.t_nav > 0.0)
            .collect();
        assert_eq!(recs.len(), ints.len());
        let peak = recs.iter().map(|r| r.v_e.hypot(r.v_n)).fold(0.0, f64::max);
        let mut err: f64 = 0.0;
        for (m, r) in ints.iter().zip(&recs) {
            x = m.phi * x + m.g * c;
            err = err.max((x[2] - r.v_e).hypot(x[3] - r.v_n));
        }
        // Operations where the parameter leaves (almost) no velocity trace are
        // compared against 1e-5 m/s, the navigator's own error floor (docs/model.md §1).
        let rel = err / peak.max(1e-5);
        if rel > worst {
            worst = rel;
            worst_op = k;
        }
    }
    (worst, worst_op)
}

/// Each of `params` alone at 10σ of `model_unit`'s prior: the linear model
/// matches the nonlinear chain within 3 % of the peak velocity error in
/// every operation (docs/model.md §7).
pub fn each_alone_at_ten_sigma<const C: usize>(
    plan: &Plan,
    model_unit: &UnitSpec,
    params: &[Param],
) {
    let mut failures = Vec::new();
    for param in params {
        let mut p = ParamVector::zeros();
        p[param.index()] = 10.0 * model_unit.prior_sigma[param.index()];
        let (w, k) = linear_model_mismatch::<C>(plan, model_unit, p);
        eprintln!("{:12} worst {:.4} (op {})", param.name(), w, k + 1);
        if w > 0.03 {
            failures.push((param.name(), w, k + 1));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
