//! The extended error model (docs/model.md §2b): accelerometer quadratic
//! terms, scale asymmetry of both triads, gyro g-sensitivity and the
//! accelerometer–gyro time offset, through simulator, error model, filter,
//! analysis and compensation.
//!
//! - the linear model with each new term alone at 10σ matches the
//!   nonlinear simulator + navigator within 3% (as tests/linear_model.rs
//!   does for the 27);
//! - noise-free logs with all 31 (46) parameters at ±1 prior σ: every
//!   parameter recovered to 1e-3 of its prior σ, or named as not
//!   determined by the plan (its analysis σ ratio), and the error of every
//!   parameter equals the pull of the prior that the linear estimator must
//!   show, −P P₀⁻¹ p, to 1e-3 σ;
//! - Monte Carlo with noise (nav-31): normalized errors N(0, 1);
//! - compensating a log with the true extended errors gives an error-free
//!   unit's navigation;
//! - the three filters agree for 32 and 47 constants;
//! - unit files: unknown terms and terms a unit lacks are refused by
//!   file and field.
//!
//! Long versions are `#[ignore]`d with their command.

use crate::common;
use crate::common::linear_model::each_alone_at_ten_sigma;
use crate::common::monte_carlo::{
    assert_standard_normal_100, assert_standard_normal_small, normalized_error_stats,
};
use crate::common::plans::{turn, Bench};

use sinscal::calibration::Compensator;
use sinscal::calibration::{filter_setup, CalibrationOptions};
use sinscal::filter::dense::DenseFilter;
use sinscal::filter::sequential::SequentialFilter;
use sinscal::filter::structured::StructuredFilter;
use sinscal::filter::TelescopicFilter;
use sinscal::imu::{InstrumentErrors, Param, ParamVector, TermSet, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::telescope::{NC_31, NC_46};

/// A short plan with the default plan's kinds of turns (vertical and
/// horizontal axes, tilted start), for the quick checks.
fn short_plan() -> Plan {
    let bench = Bench::at(400.0).gap_align_nav_s(10.0, 60.0, 30.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0),
        turn("E=+x N=+y U=+z", "E", 90.0).tilt("N-45"),
        turn("E=+y N=+z U=+x", "N", 135.0),
    ];
    bench.plan("short-3", &ops)
}

// ---------------------------------------------------------------------
// Linear model against the nonlinear chain.

fn each_new_term_alone(plan: &Plan) {
    let unit = UnitSpec::preset("nav-46").unwrap();
    each_alone_at_ten_sigma::<NC_46>(plan, &unit, &Param::ALL[27..]);
}

#[test]
fn each_new_term_alone_at_ten_sigma_short_plan() {
    each_new_term_alone(&short_plan());
}

/// cargo test --release -p sinscal --test tests -- --ignored extended_model::each_new_term_alone_at_ten_sigma_default_plan_linear
#[test]
#[ignore = "19 runs of the default plan, ~2 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored extended_model::each_new_term_alone_at_ten_sigma_default_plan_linear"]
fn each_new_term_alone_at_ten_sigma_default_plan_linear() {
    each_new_term_alone(&Plan::default_plan());
}

// ---------------------------------------------------------------------
// Noise-free recovery.

/// Recovery of a unit preset's parameters set to alternating ±1 prior σ
/// on a noise-free log of `plan`, against the prior pull the analysis
/// predicts (tests/common/recovery.rs, shared with tests/multiposition.rs).
/// Returns the undetermined parameters (name, analysis σ ratio).
fn recovery(plan: &Plan, preset: &str) -> Vec<(String, f64)> {
    let mut unit = UnitSpec::preset(preset).unwrap();
    unit.truth = Some(common::recovery::alternating_truth(&unit));
    unit.noise = false;
    let opts = CalibrationOptions::for_unit(&unit);
    let r = common::recovery::recover(plan, &unit, &opts);
    r.print(&format!("{preset} on {}", plan.name));
    let undetermined = r.undetermined_or_fail();
    eprintln!(
        "not determined by {} to 1e-3 σ: {undetermined:?}",
        plan.name
    );
    undetermined
}

/// A default-plan calibration and analysis: ~3 s.
#[test]
fn recovery_31_default_plan() {
    recovery(&Plan::default_plan(), "nav-31");
}

#[test]
fn recovery_46_default_plan() {
    recovery(&Plan::default_plan(), "nav-46");
}

// ---------------------------------------------------------------------
// Monte Carlo with noise, nav-31.

fn monte_carlo(plan: &Plan, runs: u64) -> (Vec<f64>, Vec<f64>) {
    let unit = UnitSpec::preset("nav-31").unwrap();
    normalized_error_stats(&sim::timed_plan(plan), &unit, runs, 5000)
}

/// CI version, 16 runs of the default plan (~40 s on 2 cores): the bounds
/// are the 99.9% two-sided quantiles of the sample mean (σ = 1/√N) and of
/// the sample std ((N−1)s² ~ χ²(N−1); χ²(15) 0.05% and 99.95%: 3.11 and
/// 39.7, from the regularized incomplete gamma function), so 31 parameters
/// pass together by chance with ≳ 94%.
#[test]
fn monte_carlo_nav_31_small() {
    let (mean, std) = monte_carlo(&Plan::default_plan(), 16);
    assert_standard_normal_small(&mean, &std, 16, 3.11, 39.7);
}

/// The full check: ≥ 100 runs, |mean| < 0.25, std in [0.8, 1.25].
/// cargo test --release -p sinscal --test tests -- --ignored extended_model::monte_carlo_nav_31_100
#[test]
#[ignore = "Monte Carlo of 100 default-plan calibrations, ~3 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored extended_model::monte_carlo_nav_31_100_runs"]
fn monte_carlo_nav_31_100_runs() {
    let (mean, std) = monte_carlo(&Plan::default_plan(), 100);
    assert_standard_normal_100(&mean, &std);
}

// ---------------------------------------------------------------------
// Compensation round trip.

/// Max horizontal velocity (m/s) and its difference from a reference run.
fn velocities(plan: &Plan, samples: &[ImuSample]) -> Vec<(f64, f64)> {
    common::navigate(plan, samples)
        .records
        .iter()
        .map(|r| (r.v_e, r.v_n))
        .collect()
}

#[test]
fn compensating_with_the_true_extended_errors_gives_an_error_free_unit() {
    let plan = short_plan();
    let nav46 = UnitSpec::preset("nav-46").unwrap();
    // Every term at 3σ with alternating signs, the time offset at 3 ms.
    let p = ParamVector::from_fn(|i, _| {
        3.0 * nav46.prior_sigma[i] * if i % 3 == 0 { -1.0 } else { 1.0 }
    });
    let (timed, raw) = common::simulated_log(&plan, &common::unit_with_errors(p), 0);
    let (_, ideal) =
        common::simulated_log(&plan, &common::unit_with_errors(ParamVector::zeros()), 0);
    // The size effect's ω̇ from the plan (as apply --plan and the iteration).
    let mut comp = Compensator::new(InstrumentErrors::new(p)).with_plan(&timed);
    let compensated: Vec<ImuSample> = raw.iter().map(|s| comp.apply(s)).collect();
    let floor = velocities(&timed, &ideal);
    let diff = |v: &[(f64, f64)]| {
        v.iter()
            .zip(&floor)
            .map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1))
            .fold(0.0, f64::max)
    };
    let raw_err = diff(&velocities(&timed, &raw));
    let comp_err = diff(&velocities(&timed, &compensated));
    // Only the 27: what the extended terms alone leave uncompensated.
    let mut base_only = p;
    for i in 27..p.len() {
        base_only[i] = 0.0;
    }
    let mut comp27 = Compensator::new(InstrumentErrors::new(base_only)).with_plan(&timed);
    let partial: Vec<ImuSample> = raw.iter().map(|s| comp27.apply(s)).collect();
    let partial_err = diff(&velocities(&timed, &partial));
    eprintln!(
        "max |ΔV| vs error-free unit: raw {raw_err:.3e}, 27 compensated {partial_err:.3e}, all compensated {comp_err:.3e} m/s"
    );
    let (_, raw27) = common::simulated_log(&plan, &common::unit_with_errors(base_only), 0);
    let mut c27 = Compensator::new(InstrumentErrors::new(base_only)).with_plan(&timed);
    let comp27: Vec<ImuSample> = raw27.iter().map(|s| c27.apply(s)).collect();
    let base_err = diff(&velocities(&timed, &comp27));
    eprintln!(
        "the 27 alone: raw {:.3e}, compensated {base_err:.3e} m/s",
        diff(&velocities(&timed, &raw27))
    );
    // The floor allowed below: rounding and the time grid, ~1e-8 m/s.
    assert!(base_err < 1e-7, "the 27 alone left {base_err:e} m/s");
    let mut left_alone = 0.0;
    for g in &sinscal::imu::Group::ALL[7..] {
        let one = ParamVector::from_fn(|i, _| {
            if Param::ALL[i].group() == *g {
                p[i]
            } else {
                0.0
            }
        });
        let (_, raw) = common::simulated_log(&plan, &common::unit_with_errors(one), 0);
        let mut comp = Compensator::new(InstrumentErrors::new(one)).with_plan(&timed);
        let c: Vec<ImuSample> = raw.iter().map(|s| comp.apply(s)).collect();
        let (r, e) = (
            diff(&velocities(&timed, &raw)),
            diff(&velocities(&timed, &c)),
        );
        eprintln!("{:7} alone: raw {r:.3e}, compensated {e:.3e} m/s", g.key());
        // Each term alone: < 1e-3 of its own trace (tests/apply.rs's bound
        // for the 27); the time offset's first-order resampling leaves
        // ~τ·dt/2·|ḟ| during turns (~5e-5 of its trace at 3 ms).
        assert!(e < 1e-3 * r, "{}: {e:e} of {r:e} m/s", g.key());
        left_alone += e;
    }
    // What compensating the 27 alone leaves is the floor (with the plan's
    // ω̇ it is rounding and the time grid, 1e-8 m/s; with ω̇ from rate
    // differences between samples it would be ~1e-4 m/s for 3 cm offsets,
    // with the 5 Hz tracker of a plan-less apply ~4e-4 m/s). All terms
    // together must leave no more than the floor plus what each term leaves
    // alone (the time offset's resampling, 3.8e-6 m/s, below what rate
    // differences would leave), plus 1e-6 m/s for their interaction.
    assert!(
        comp_err < base_err + left_alone + 1e-6,
        "compensated: {comp_err:e} m/s, the 27 alone {base_err:e}, each term alone {left_alone:e} in all"
    );
    assert!(
        comp_err < 1e-3 * raw_err,
        "compensated: {comp_err:e} of {raw_err:e} m/s"
    );
    assert!(
        partial_err > 100.0 * comp_err,
        "the extended terms left a trace of {partial_err:e} m/s only"
    );
}

// ---------------------------------------------------------------------
// Filters agree with 32 and 47 constants.

fn filters_agree<const C: usize>(preset: &str) {
    let plan = short_plan();
    let unit = UnitSpec::preset(preset).unwrap();
    assert_eq!(unit.terms.n_params() + 1, C);
    let (timed, samples) = common::simulated_log(&plan, &unit, 5);
    let model = common::stored_model::<C>(&timed, &unit, &samples);
    let setup = filter_setup(&timed, &unit, true);
    let mut structured = StructuredFilter::<C>::new(setup.clone());
    model.replay(&mut structured).unwrap();
    let mut sequential = SequentialFilter::new(setup.clone());
    model.replay(&mut sequential).unwrap();
    let mut dense = DenseFilter::new(setup, &model.starts);
    model.replay(&mut dense).unwrap();
    let (s, q, d) = (
        structured.posterior(),
        sequential.posterior(),
        dense.posterior(),
    );
    assert_eq!(s.estimate.len(), C);
    for (name, other) in [("sequential", &q), ("dense", &d)] {
        let (de, dp) = common::estimate_and_covariance_differences(&s, other);
        eprintln!("{preset}: structured vs {name}: estimate {de:.1e} σ, covariance {dp:.1e}");
        // Same tolerance as tests/filters.rs: rounding of different orders.
        assert!(de < 1e-9 && dp < 1e-9, "{name}: {de:e} {dp:e}");
    }
}

#[test]
fn the_three_filters_agree_with_31_and_46_parameters() {
    filters_agree::<NC_31>("nav-31");
    filters_agree::<NC_46>("nav-46");
}

// ---------------------------------------------------------------------
// Unit files and presets.

#[test]
fn presets_and_unit_files_select_terms() {
    for (name, n) in [
        ("nav", 27),
        ("nav-31", 31),
        ("mems-46", 46),
        ("mems-31", 31),
    ] {
        assert_eq!(
            UnitSpec::preset(name).unwrap().terms.n_params(),
            n,
            "{name}"
        );
    }
    let u = UnitSpec::from_toml_str(
        "preset = \"mems\"\nterms = [\"tau_ga\", \"k2\"]\n[prior]\nk2 = \"50 ug/g^2\"\ntau_ga = \"2 ms\"\n",
        "u.toml",
    )
    .unwrap();
    assert_eq!(u.terms, TermSet::Toolbox31);
    // 50 µg/g²: 50e-6·g0 per g0², in s²/m.
    assert!((u.prior_sigma[Param::K2y.index()] - 50e-6 / 9.806_65).abs() < 1e-18);
    assert!((u.prior_sigma[Param::TauGa.index()] - 2e-3).abs() < 1e-15);
}

#[test]
fn unknown_or_unselected_terms_are_refused_by_file_and_field() {
    let cases = [
        ("terms = [\"k2\", \"k3\"]\n", "terms[1]", "k3"),
        ("terms = [\"as\"]\n", "terms", "supported"),
        ("[prior]\nk2 = 1e-6\n", "prior.k2", "terms"),
        (
            "terms = [\"k2\", \"tau_ga\"]\n[truth]\ngs_xy = 1e-9\n",
            "truth.gs_xy",
            "terms",
        ),
    ];
    for (text, field, word) in cases {
        let e = UnitSpec::from_toml_str(text, "bad-unit.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad-unit.toml") && e.contains(field) && e.contains(word),
            "{text:?}: {e}"
        );
    }
}

#[test]
fn the_original_algorithm_refuses_extended_terms() {
    let plan = short_plan();
    let unit = UnitSpec::preset("nav-31").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let e = sinscal::original::calibrate_original(&plan, &unit, &opts, std::iter::empty())
        .unwrap_err()
        .to_string();
    assert!(e.contains("31") && e.contains("27"), "{e}");
}
