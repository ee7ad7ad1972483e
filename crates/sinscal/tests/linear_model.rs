//! The linear error model of docs/model.md §3, driven by the true parameters,
//! reproduces the nonlinear simulator + navigator velocity error of every
//! operation (noise off) within 3% of its peak magnitude (docs/model.md §7).

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use sinscal::calibration::{build_model, CalibrationOptions};
use sinscal::filter::StoredModel;
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::telescope::{Vec7, VecC};

/// Worst relative mismatch over operations: max |V_lin − V_nav| / peak |V_nav|.
/// The model is linearized about the true p (B at the attitude halfway
/// between computed and true, see `ModelBuilder::linearize_about`).
fn mismatch(plan: &Plan, p: ParamVector) -> (f64, usize) {
    let mut unit = UnitSpec::preset("ideal").unwrap();
    unit.truth = Some(p);
    let truth = sim::draw_truth(plan, &unit, 0);
    let mut samples: Vec<ImuSample> = Vec::new();
    let run = sim::simulate(plan, &unit, &truth, 0, |s| {
        samples.push(*s);
        Ok::<(), ()>(())
    })
    .unwrap();
    let mut nav = RecordCollector::default();
    run_plan(
        &run.plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut nav,
    )
    .unwrap();
    let nominal = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&nominal);
    let mut model: StoredModel = StoredModel::default();
    let c = VecC::from_fn(|i, _| if i < 27 { p[i] } else { 0.0 });
    build_model(
        &run.plan,
        &nominal,
        &opts,
        samples.iter().copied().map(Ok),
        &mut model,
        Some(c),
    )
    .unwrap();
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

#[test]
fn each_parameter_alone_at_ten_sigma() {
    let plan = Plan::default_plan();
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let mut failures = Vec::new();
    for param in Param::ALL {
        let mut p = ParamVector::zeros();
        p[param.index()] = 10.0 * sigma[param.index()];
        let (w, k) = mismatch(&plan, p);
        eprintln!("{:12} worst {:.4} (op {})", param.name(), w, k + 1);
        if w > 0.03 {
            failures.push((param.name(), w, k + 1));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn all_parameters_together_from_the_prior() {
    let plan = Plan::default_plan();
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..2 {
        let p = ParamVector::from_fn(|i, _| {
            // The 27 only, one draw each in parameter order, whatever the
            // term set.
            if i >= 27 {
                return 0.0;
            }
            let z: f64 = StandardNormal.sample(&mut rng);
            sigma[i] * z
        });
        let (w, k) = mismatch(&plan, p);
        eprintln!("all together: worst {w:.4} (op {})", k + 1);
        assert!(w < 0.03, "worst {w} in op {}", k + 1);
    }
}
