//! The one-pass envelope (`calibration::linearization`): inside it one pass
//! is taken and is consistent with the truth; outside it (the MEMS preset)
//! one pass is wrong by many σ, which the envelope says before the run, and
//! the default options iterate until the estimate converges.

use crate::common;

use sinscal::calibration::{
    calibrate, CalibrationOptions, CalibrationResult, AUTO_MAX_ITERATIONS, ONE_PASS_ENVELOPE,
};
use sinscal::imu::UnitSpec;
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim::{self, Truth};

fn run(plan: &Plan, unit: &UnitSpec, seed: u64) -> (Plan, Truth, Vec<ImuSample>) {
    let timed = sim::timed_plan(plan);
    let (_, truth, samples) = common::simulate_to_vec(&timed, unit, seed);
    (timed, truth, samples)
}

fn calibrated(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: &[ImuSample],
) -> CalibrationResult {
    calibrate(plan, unit, opts, || {
        Ok::<_, sinscal::io::LogError>(samples.iter().copied().map(Ok))
    })
    .unwrap()
}

/// Largest |estimate − truth|/σ over the unit's parameters.
fn worst_z(r: &CalibrationResult, truth: &Truth, unit: &UnitSpec) -> f64 {
    unit.terms
        .params()
        .iter()
        .map(|p| {
            let i = p.index();
            ((r.posterior.estimate[i] - truth.params[i]) / r.posterior.sigma(i)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn nav_prior_takes_one_pass_inside_the_envelope() {
    let unit = UnitSpec::preset("nav").unwrap();
    let (plan, truth, samples) = run(&Plan::default_plan(), &unit, 31);
    let r = calibrated(&plan, &unit, &CalibrationOptions::for_unit(&unit), &samples);
    assert_eq!(r.iterations, 1);
    assert!(r.linearization.one_pass_enough(), "{:?}", r.linearization);
    // A draw from the nav prior: every estimate within 4σ of the truth
    // (27 normal errors: P(max > 4) ≈ 0.2 %).
    let z = worst_z(&r, &truth, &unit);
    assert!(z < 4.0, "largest normalized error {z}");
}

#[test]
fn mems_one_pass_is_wrong_and_the_default_iterates() {
    let unit = UnitSpec::preset("mems").unwrap();
    let (plan, truth, samples) = run(&Plan::default_plan(), &unit, 22);
    let mut one = CalibrationOptions::for_unit(&unit);
    one.auto_iterate = false;
    let r1 = calibrated(&plan, &unit, &one, &samples);
    assert_eq!(r1.iterations, 1);
    let why = r1
        .linearization
        .outside()
        .expect("MEMS prior outside the envelope");
    assert!(why.contains("b_g"), "{why}");
    // What the check is for: the estimate is off by many σ (measured 15.7σ
    // for this seed). The innovation test need not see it: it did not with
    // the gravity measurement at the alignments only; with that of every
    // rest it fails operations 9 and 13 and overall.
    let test = r1.innovations.family_test(0.01);
    eprintln!(
        "one pass: failed operations {:?}, overall passed {:?}",
        test.failed_operations(),
        test.overall.as_ref().map(|o| o.passed())
    );
    let z1 = worst_z(&r1, &truth, &unit);
    eprintln!("one pass: largest normalized error {z1:.2}");
    assert!(z1 > 5.0, "one pass: largest normalized error {z1}");

    let auto = calibrated(&plan, &unit, &CalibrationOptions::for_unit(&unit), &samples);
    assert!(
        (2..=AUTO_MAX_ITERATIONS).contains(&auto.iterations),
        "{} passes",
        auto.iterations
    );
    let z = worst_z(&auto, &truth, &unit);
    eprintln!(
        "{} passes: largest normalized error {z:.2}",
        auto.iterations
    );
    // 27 normal errors: P(max > 4) ≈ 0.2 % (measured 2.0 σ on rho_zy).
    assert!(z < 4.0, "iterated: largest normalized error {z}");
    // The default is the iteration to convergence asked for explicitly.
    let mut explicit = CalibrationOptions::for_unit(&unit);
    explicit.max_iterations = AUTO_MAX_ITERATIONS;
    explicit.auto_iterate = false;
    let e = calibrated(&plan, &unit, &explicit, &samples);
    assert_eq!(e.iterations, auto.iterations);
    assert_eq!(e.posterior.estimate, auto.posterior.estimate);
}

#[test]
fn a_nav_prior_with_errors_far_outside_it_iterates() {
    // 7σ errors on a nav prior: the first estimate leaves the envelope
    // (7/3 > 2) but stays within the 10 prior σ that any working unit
    // gives, so the default takes more passes.
    let unit = UnitSpec::preset("nav").unwrap();
    let mut big = unit.clone();
    big.truth = Some(7.0 * unit.prior_sigma);
    let (plan, truth, samples) = run(&common::reduced_default_plan(4), &big, 5);
    let r = calibrated(&plan, &unit, &CalibrationOptions::for_unit(&unit), &samples);
    assert!(r.iterations >= 2, "{} passes", r.iterations);
    assert!(r.linearization.converged && r.linearization.outside().is_none());
    assert!(
        r.linearization.estimate_ratio > ONE_PASS_ENVELOPE,
        "{:?}",
        r.linearization
    );
    // Iterated, the estimate is consistent with its σ; the single pass
    // for comparison.
    let mut one = CalibrationOptions::for_unit(&unit);
    one.auto_iterate = false;
    let r1 = calibrated(&plan, &unit, &one, &samples);
    // Over the parameters this short plan determines (posterior σ below
    // 5 % of the prior): there the prior's pull on a 7σ truth is at most
    // 7 × 0.05 = 0.35 σ; elsewhere the estimate stays near the prior mean.
    let determined = |r: &CalibrationResult| {
        let mut z: f64 = 0.0;
        for p in unit.terms.params() {
            let i = p.index();
            if r.posterior.sigma(i) < 0.05 * unit.prior_sigma[i] {
                let zi = (r.posterior.estimate[i] - truth.params[i]) / r.posterior.sigma(i);
                z = z.max(zi.abs());
            }
        }
        z
    };
    let (z1, z) = (determined(&r1), determined(&r));
    eprintln!(
        "7σ errors, determined parameters: largest normalized error one pass {z1:.2}, {} passes {z:.2}",
        r.iterations
    );
    assert!(z < 4.0, "iterated: largest normalized error {z}");
    // The comparison: 7σ is outside the one-pass envelope but not so far
    // that one pass breaks; the extra passes are the envelope's margin.
    assert!(z1 < 4.0, "one pass: largest normalized error {z1}");
}
