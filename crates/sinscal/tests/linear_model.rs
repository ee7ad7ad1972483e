//! The linear error model of docs/model.md §3, driven by the true parameters,
//! reproduces the nonlinear simulator + navigator velocity error of every
//! operation (noise off) within 3% of its peak magnitude (docs/model.md §7).

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::plan::Plan;

use crate::common::linear_model::{each_alone_at_ten_sigma, linear_model_mismatch};

/// Worst relative mismatch over operations (see `linear_model_mismatch`);
/// the model is linearized about the true p (B at the attitude halfway
/// between computed and true, see `ModelBuilder::linearize_about`).
fn mismatch(plan: &Plan, p: ParamVector) -> (f64, usize) {
    linear_model_mismatch::<28>(plan, &UnitSpec::preset("nav").unwrap(), p)
}

#[test]
fn each_parameter_alone_at_ten_sigma() {
    let nav = UnitSpec::preset("nav").unwrap();
    each_alone_at_ten_sigma::<28>(&Plan::default_plan(), &nav, &Param::BASE);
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
