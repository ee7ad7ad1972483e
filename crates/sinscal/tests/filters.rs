//! The three filters on the telescopic state agree (docs/model.md §5): the structured
//! filter (blocks kept as x_k = M c + m + ε, expanded on demand), the dense
//! reference (plain matrices from the full P0) and the reduced sequential
//! filter give the same estimate and covariance of the constants to 1e-9
//! relative, and the structured filter's expanded blocks match the dense
//! filter's whole 126-state estimate and covariance to the same tolerance.
//! (1e-9: the three compute the same posterior by different roundings; the
//! prior spans ~10 orders of magnitude in SI but is O(1) scaled, so
//! differences of ~1e-10 of σ are rounding.)

use sinscal::calibration::filter_setup;
use sinscal::filter::dense::DenseFilter;
use sinscal::filter::sequential::SequentialFilter;
use sinscal::filter::structured::StructuredFilter;
use sinscal::filter::{StoredModel, TelescopicFilter};
use sinscal::imu::UnitSpec;
use sinscal::plan::Plan;

use crate::common;

#[test]
fn structured_dense_and_sequential_agree_on_the_default_plan() {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 5);
    let model: StoredModel = common::stored_model(&run.plan, &unit, &samples);
    let setup = filter_setup(&run.plan, &unit, true);
    // The timings are the bench's (benches/filters.rs): a test shares its
    // process with the others.
    let mut structured = StructuredFilter::new(setup.clone());
    model.replay(&mut structured).unwrap();
    let mut sequential = SequentialFilter::new(setup.clone());
    model.replay(&mut sequential).unwrap();
    let mut dense = DenseFilter::new(setup.clone(), &model.starts);
    model.replay(&mut dense).unwrap();
    let s = structured.posterior();
    let (e1, p1) = common::estimate_and_covariance_differences(&s, &sequential.posterior());
    let (e2, p2) = common::estimate_and_covariance_differences(&s, &dense.posterior());
    eprintln!("structured vs sequential: estimate {e1:.2e}, covariance {p1:.2e}");
    eprintln!("structured vs dense:      estimate {e2:.2e}, covariance {p2:.2e}");
    // The whole telescopic state, blocks included (scaled coordinates).
    let (xs, ps) = (
        structured.full_estimate_scaled(),
        structured.full_covariance_scaled(),
    );
    let n = xs.len();
    let (mut ex, mut px): (f64, f64) = (0.0, 0.0);
    for i in 0..n {
        let si = dense.p[(i, i)].sqrt();
        // Relative to σ + |x̂|: the position errors end tens of metres from
        // zero with σ ~1 mm, where 1e-9 of σ is below double precision.
        ex = ex.max((xs[i] - dense.x[i]).abs() / (si + xs[i].abs()));
        for j in 0..n {
            let sij = si * dense.p[(j, j)].sqrt();
            px = px.max((ps[(i, j)] - dense.p[(i, j)]).abs() / sij);
        }
    }
    eprintln!("whole state vs dense:     estimate {ex:.2e}, covariance {px:.2e}");
    // One block expanded on demand, in SI (the accessors a user calls).
    let d = setup.scaling.block_scale;
    let (mut eb, mut sb): (f64, f64) = (0.0, 0.0);
    for k in 0..run.plan.operations.len() {
        let b = structured
            .block_posterior(k)
            .expect("every block has started");
        for (i, di) in d.iter().enumerate() {
            let j = 7 * k + i;
            let sigma = dense.p[(j, j)].sqrt() * di;
            let x = dense.x[j] * di;
            eb = eb.max((b.estimate[i] - x).abs() / (sigma + x.abs()));
            sb = sb.max((b.covariance[(i, i)].sqrt() - sigma).abs() / sigma);
            sb = sb.max((structured.state_sigma(j) - sigma).abs() / sigma);
        }
    }
    eprintln!("blocks on demand vs dense: estimate {eb:.2e}, σ {sb:.2e}");
    for (name, v) in [
        ("seq est", e1),
        ("seq cov", p1),
        ("dense est", e2),
        ("dense cov", p2),
        ("whole-state est", ex),
        ("whole-state cov", px),
        ("block est", eb),
        ("block σ", sb),
    ] {
        assert!(v < 1e-9, "{name}: {v}");
    }
    // Without the gravity measurement (27 constants, δg not a state).
    let setup27 = filter_setup(&run.plan, &unit, false);
    let mut s27 = StructuredFilter::new(setup27.clone());
    model.replay(&mut s27).unwrap();
    let mut q27 = SequentialFilter::new(setup27);
    model.replay(&mut q27).unwrap();
    let (e3, p3) = common::estimate_and_covariance_differences(&s27.posterior(), &q27.posterior());
    eprintln!("no gravity measurement, structured vs sequential: {e3:.2e}, {p3:.2e}");
    assert_eq!(s27.posterior().estimate.len(), 27);
    assert!(e3 < 1e-9 && p3 < 1e-9, "{e3} {p3}");
    // And the estimate is honest: normalized errors of the 27 parameters.
    for i in 0..27 {
        let z = (s.estimate[i] - truth.params[i]) / s.sigma(i);
        eprintln!(
            "{:12} truth {:+.3e} est {:+.3e} sigma {:.3e} prior {:.3e} z {:+.2}",
            sinscal::imu::Param::BASE[i].name(),
            truth.params[i],
            s.estimate[i],
            s.sigma(i),
            unit.prior_sigma[i],
            z
        );
    }
}
