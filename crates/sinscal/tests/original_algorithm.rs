//! The original algorithm (docs/comparison.md) against the nonlinear chain: the
//! short-time slope model must reproduce the slopes that the simulator and
//! the navigator produce when τ is short, the subset it estimates must be
//! what the physics allows, and on noise-free data it must recover the
//! parameters it claims to the accuracy of its own neglected terms.
//!
//! The plan is the default one at 100 Hz instead of 400 Hz (the slopes at
//! rest do not depend on the sample rate; the turns are still resolved to
//! 0.3° per sample), to keep the test time small.

use sinscal::calibration::CalibrationOptions;
use sinscal::imu::{Group, Param, ParamVector, UnitSpec};
use sinscal::nav::{run_plan, NavOptions};
use sinscal::original::{
    calibrate_original, select_identifiable, OperationSlopes, SlopeObserver, DEFAULT_MAX_CONDITION,
};
use sinscal::plan::{Plan, DEFAULT_PLAN_TOML};
use sinscal::sim;

use crate::common::plans::{turn, Bench};

fn plan_100hz(tau: f64) -> Plan {
    let text = DEFAULT_PLAN_TOML.replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0");
    assert_ne!(
        text, DEFAULT_PLAN_TOML,
        "the default plan's sample rate line moved"
    );
    let plan = Plan::from_toml_str(&text, "default plan at 100 Hz").unwrap();
    sim::timed_plan(&plan.with_nav_time(tau).unwrap())
}

/// Slopes and regressors of every operation for a unit with fixed truth.
fn slopes(plan: &Plan, truth_p: ParamVector, noise: bool) -> Vec<OperationSlopes> {
    let prior = UnitSpec::preset("nav").unwrap();
    let mut unit = prior.clone();
    unit.truth = Some(truth_p);
    unit.noise = noise;
    let truth = sim::draw_truth(plan, &unit, 3);
    let mut obs = SlopeObserver::whole(plan, &prior, prior.alignment);
    sim::with_stream(plan, &unit, &truth, 3, |s| {
        run_plan(plan, s, NavOptions::default(), &mut obs)
    })
    .unwrap();
    obs.finish().unwrap()
}

#[test]
fn short_time_model_reproduces_the_slopes_of_the_nonlinear_chain() {
    // Each fitted parameter alone at 1σ, noise off, τ = 30 s: the fitted
    // slopes of all 28 equations must match R·p. What the model neglects
    // at 30 s: the Coriolis coupling of the velocities (2Ω sinL·τ/2 ≈
    // 1.8e-3), Schuler ((ω_s·τ)²/10 ≈ 1.4e-4), Earth-rate coupling of the
    // heading error the alignment leaves (tanL·Δf_E/g here, no gyro bias),
    // second-order terms of 1e-4 rad errors: below 1% together (0.2–0.35%
    // measured).
    let plan = plan_100hz(30.0);
    let unit = UnitSpec::preset("nav").unwrap();
    let nominal = slopes(&plan, ParamVector::zeros(), false);
    let selection = select_identifiable(&nominal, &unit.prior_sigma, DEFAULT_MAX_CONDITION);
    for &p in &selection.fitted {
        let mut truth = ParamVector::zeros();
        truth[p.index()] = unit.prior_sigma[p.index()];
        let ops = slopes(&plan, truth, false);
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for op in &ops {
            let predicted = op.regressor * truth.fixed_rows::<27>(0);
            for h in 0..2 {
                let fitted = op.fits[0][h].slope().unwrap();
                num += (fitted - predicted[h]).powi(2);
                den += predicted[h].powi(2);
            }
        }
        let rel = (num / den).sqrt();
        eprintln!("{:12} slope model error {:.4}", p.name(), rel);
        assert!(rel < 0.01, "{}: short-time slopes off by {rel}", p.name());
    }
}

#[test]
fn the_subset_is_what_the_physics_allows() {
    // Proof-mass offsets act only while the bench turns and leave the
    // attitude alone: no trace in the slopes after the turn. Gyro biases
    // act on φ only during the few seconds of the turn (the heading they
    // cause in gyrocompassing is not in [f×φ]_h): ~1e-3 of the strongest
    // signature. The mean accelerometer scale factor is unobservable from
    // horizontal velocity (docs/plan.md): the three s_a are fitted, but only their
    // differences are determined.
    let plan = plan_100hz(30.0);
    let unit = UnitSpec::preset("nav").unwrap();
    let ops = slopes(&plan, ParamVector::zeros(), false);
    let s = select_identifiable(&ops, &unit.prior_sigma, DEFAULT_MAX_CONDITION);
    eprintln!(
        "estimated {}: {:?}",
        s.params.len(),
        s.params.iter().map(|p| p.name()).collect::<Vec<_>>()
    );
    for (p, r) in &s.pivots {
        eprintln!("  pivot {:12} {:.2e}", p.name(), r);
    }
    for a in &s.aliases {
        eprintln!("  combination: {}", a.describe());
    }
    for p in Param::BASE {
        let expected = matches!(
            p.group(),
            Group::AccelBias
                | Group::AccelMisalignment
                | Group::GyroScale
                | Group::GyroMisalignment
        );
        assert_eq!(s.contains(p), expected, "{}", p.name());
        if matches!(p.group(), Group::ProofMassOffset | Group::GyroBias) {
            assert!(!s.fitted.contains(&p), "{} fitted", p.name());
        }
    }
    assert_eq!(s.params.len(), 15);
    // Two s_a fitted, each standing for a difference with the third.
    assert_eq!(s.aliases.len(), 2);
    for a in &s.aliases {
        assert_eq!(a.param.group(), Group::AccelScale);
        assert_eq!(a.terms.len(), 1);
        assert_eq!(a.terms[0].0.group(), Group::AccelScale);
        assert!((a.terms[0].1 + 1.0).abs() < 1e-3, "{}", a.describe());
    }
    // A clear gap: the kept pivots stand well above the limit, the first
    // rejected one far below it.
    let first_out = s.pivots[s.fitted.len()].1;
    let last_in = s.pivots[s.fitted.len() - 1].1;
    assert!(last_in > 3.0 / DEFAULT_MAX_CONDITION, "{last_in}");
    assert!(first_out < 0.1 / DEFAULT_MAX_CONDITION, "{first_out}");
}

#[test]
fn noise_free_estimates_are_within_the_neglected_terms() {
    // Truth drawn from the prior, noise off, τ = 30 s: the estimates of the
    // 15 parameters are off only by what the short-time model neglects
    // (gyro-bias growth g·b_g·τ/2 and Earth-rate coupling of the heading
    // error, ~1e-5 m/s² against ~1e-3 m/s² signatures of 1σ errors): a
    // few percent of the prior σ.
    let plan = plan_100hz(30.0);
    let prior = UnitSpec::preset("nav").unwrap();
    let mut unit = prior.clone();
    unit.noise = false;
    let truth = sim::draw_truth(&plan, &unit, 21);
    let opts = CalibrationOptions::for_unit(&prior);
    let r = sim::with_stream(&plan, &unit, &truth, 21, |s| {
        calibrate_original(&plan, &prior, &opts, s)
    })
    .unwrap();
    assert_eq!(r.selection.params.len(), 15);
    for p in Param::BASE {
        let i = p.index();
        match r.parameter(p) {
            Some((est, sigma)) => {
                let rel = (est - truth.params[i]) / prior.prior_sigma[i];
                eprintln!(
                    "{:12} error {:+.4} of prior σ (formal σ {:.4})",
                    p.name(),
                    rel,
                    sigma / prior.prior_sigma[i]
                );
                assert!(rel.abs() < 0.1, "{}: {rel}", p.name());
                assert!(sigma > 0.0 && sigma < prior.prior_sigma[i]);
            }
            None => assert!(!r.selection.contains(p)),
        }
    }
}

/// A plan with several turns in one operation (the 19-position procedure)
/// is refused by the original algorithm before any sample is read, with
/// the plan, the operation and the reason named; the comparison study
/// (`sinscal compare`) refuses it the same way.
#[test]
fn a_plan_with_several_turns_per_operation_is_refused() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    let plan = Plan::from_path(&path).unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let never_read = std::iter::from_fn(|| -> Option<Result<sinscal::io::ImuSample, _>> {
        panic!("the log was read")
    });
    let err = calibrate_original(&plan, &unit, &opts, never_read).unwrap_err();
    let text = err.to_string();
    eprintln!("{text}");
    assert!(
        matches!(
            err,
            sinscal::original::OriginalError::SeveralTurns {
                op: 1,
                turns: 18,
                ..
            }
        ),
        "{err:?}"
    );
    for part in [
        "plan 'multiposition-19'",
        "operation 1 ('19-position')",
        "18 turns",
        "telescopic filter",
    ] {
        assert!(text.contains(part), "{part:?} not in: {text}");
    }
    let study = sinscal::compare::Study::prepare(sinscal::compare::StudyConfig::new(
        plan,
        unit,
        vec![40.0],
        2,
        1,
    ));
    let text = match study {
        Ok(_) => panic!("the study took the plan"),
        Err(e) => e.to_string(),
    };
    assert!(
        text.contains("plan 'multiposition-19'") && text.contains("18 turns"),
        "{text}"
    );
}

/// A plan whose slopes determine no parameter on its own (one operation,
/// one turn: two slope equations) is refused rather than written as a
/// calibration with nothing estimated.
#[test]
fn a_plan_whose_slopes_estimate_nothing_is_refused() {
    let bench = Bench::at(100.0).gap_align_nav_s(10.0, 60.0, 30.0);
    let plan = sim::timed_plan(&bench.plan("one-turn", &[turn("E=+x N=+y U=+z", "U", 180.0)]));
    let prior = UnitSpec::preset("nav").unwrap();
    let mut unit = prior.clone();
    unit.noise = false;
    let truth = sim::draw_truth(&plan, &unit, 5);
    let opts = CalibrationOptions::for_unit(&prior);
    let err = sim::with_stream(&plan, &unit, &truth, 5, |s| {
        calibrate_original(&plan, &prior, &opts, s)
    })
    .unwrap_err();
    let text = err.to_string();
    eprintln!("{text}");
    assert!(
        matches!(
            err,
            sinscal::original::OriginalError::NothingEstimated { slopes: 2, .. }
        ),
        "{err:?}"
    );
    assert!(
        text.contains("plan 'one-turn'") && text.contains("none of the 27"),
        "{text}"
    );
}
