//! General plans: the 19-position plan of the toolbox's
//! turntable calibration (one operation, 18 turns about the unit's own
//! axes), body-axis turns with the smoothed profile, many rests per
//! operation in the analysis, segmentation of several turns per operation,
//! and the errors of bad step and axis fields. On the 19-position plan:
//! noise-free recovery of 27, 31 and 46 parameters against the prior pull
//! the analysis predicts (tests/common/recovery.rs), Monte Carlo of the 27
//! and of nav-31, and the compensator's size effect against the
//! simulator's.

use crate::common;
use crate::common::linear_model::linear_model_mismatch;
use crate::common::monte_carlo::{
    assert_standard_normal_100, assert_standard_normal_small, normalized_error_stats,
};

use std::path::PathBuf;

use rayon::prelude::*;
use sinscal::analysis::{analyze, analyze_step_by_step};
use sinscal::calibration::Compensator;
use sinscal::calibration::{calibrate_once, CalibrationOptions};
use sinscal::imu::{InstrumentErrors, Param, ParamVector, UnitSpec, N_PARAMS};
use sinscal::io::ImuSample;
use sinscal::nav::attitude_error;
use sinscal::plan::Plan;
use sinscal::sim;

fn plan_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml")
}

fn plan19() -> Plan {
    Plan::from_path(&plan_path()).expect("the shipped plan is valid")
}

/// A short plan of body-axis turns with the smoothed profile, two
/// operations, the second with an Euler-angle initial attitude. 200 Hz: at
/// 100 Hz the navigator's error at the end of the tilted −z turn is
/// 2.2e-5 m/s, falling as h² (5.4e-6 at 200 Hz): the second-order rotation
/// term of the two-sample update, which `Plan::sample_rate_limit` bounds
/// (tests/smooth_turn.rs).
fn body_turns() -> String {
    common::plans::body_axis_turns(200.0, "trapezoid")
}

fn body_plan() -> Plan {
    Plan::from_toml_str(&body_turns(), "body-turns").unwrap()
}

#[test]
fn the_19_positions_turn_about_the_current_body_axes() {
    let plan = plan19();
    assert_eq!(plan.operations.len(), 1);
    let op = &plan.operations[0];
    assert_eq!(op.steps.len(), 18);
    assert_eq!(op.align_s, 70.0);
    // 70 + 18·9 + 90 + 17·40 = 1002 s.
    assert!((op.end() - op.start - 1002.0).abs() < 1e-9);
    // Each turn is about a body axis: in ENU it is C_j·u for the attitude
    // C_j at its start, so the body sees its rate along one axis only.
    let motion = op.motion(&plan.site);
    let mut ups = Vec::new();
    for (j, (step, turn)) in motion.steps().iter().zip(op.turns()).enumerate() {
        let mid = 0.5 * (turn.0 + turn.1) - op.start;
        let k = motion.kinematics(mid);
        let turning = k.rate - k.attitude.transpose() * plan.site.earth_rate_enu();
        let body_axis = match step.axis {
            sinscal::motion::TurnAxis::Body(u) => u.into_inner(),
            _ => panic!("step {j} is not a body-axis turn"),
        };
        assert!((turning.normalize() - body_axis).norm() < 1e-12, "step {j}");
        let c = motion.kinematics(turn.1 - op.start + 1.0).attitude;
        ups.push(c.transpose() * nalgebra::Vector3::z());
    }
    // The 19 positions put each of ±x, ±y, ±z up at least once.
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            assert!(
                ups.iter().any(|u| (u[axis] * sign - 1.0).abs() < 1e-9),
                "no position with body axis {axis} {sign:+} up"
            );
        }
    }
}

#[test]
fn ideal_unit_navigates_the_19_position_plan() {
    let plan = plan19();
    let unit = UnitSpec::preset("ideal").unwrap();
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 1);
    let out = common::navigate(&run.plan, &samples);
    let (mut worst_v, mut worst_phi) = (0.0f64, 0.0f64);
    for r in &out.records {
        let c_true = sim::true_attitude(&run.plan, &truth, r.op, r.t);
        let phi = attitude_error(&r.attitude.to_rotation_matrix().into_inner(), &c_true).norm();
        worst_v = worst_v.max(r.v_e.hypot(r.v_n));
        worst_phi = worst_phi.max(phi);
    }
    eprintln!("19 positions: worst |V| {worst_v:.3e} m/s, |phi| {worst_phi:.3e} rad");
    // The project's navigation tolerances (docs/model.md §1).
    assert!(out.records.len() > 9300);
    assert!(worst_v < 1e-5, "velocity error {worst_v}");
    assert!(worst_phi < 1e-6, "attitude error {worst_phi}");
}

#[test]
fn ideal_unit_navigates_body_axis_smooth_turns() {
    let plan = body_plan();
    let unit = UnitSpec::preset("ideal").unwrap();
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 1);
    let out = common::navigate(&run.plan, &samples);
    let (mut worst_v, mut worst_phi) = (0.0f64, 0.0f64);
    for r in &out.records {
        let c_true = sim::true_attitude(&run.plan, &truth, r.op, r.t);
        let phi = attitude_error(&r.attitude.to_rotation_matrix().into_inner(), &c_true).norm();
        worst_v = worst_v.max(r.v_e.hypot(r.v_n));
        worst_phi = worst_phi.max(phi);
    }
    eprintln!("body turns: worst |V| {worst_v:.3e} m/s, |phi| {worst_phi:.3e} rad");
    assert!(worst_v < 1e-5, "velocity error {worst_v}");
    assert!(worst_phi < 1e-6, "attitude error {worst_phi}");
}

/// A nav-grade unit whose model noise is 100 times lower (so that the
/// prior pulls only what this plan leaves undetermined), its errors at
/// +σ/−σ in turn, no noise in the data.
fn quiet_unit() -> UnitSpec {
    let mut unit = UnitSpec::preset("nav").unwrap();
    unit.vrw *= 1e-2;
    unit.arw *= 1e-2;
    unit.truth = Some(common::recovery::alternating_truth(&unit));
    unit.noise = false;
    unit
}

/// Noise-free recovery of the 27 on the 19-position plan, against the
/// prior pull (tests/common/recovery.rs). Six parameters (γ_a_yx, γ_g_xy,
/// s_gz, b_g) are not determined to 1e-3 of their prior even at 1/100 of
/// the nav unit's noise, and the Gaussian prior pulls their MAP estimates
/// toward zero by −P·P₀⁻¹·p (up to 0.015 σ for the γ_a_yx/γ_g_xy pair).
/// Asserted: every error equals the predicted pull to 1e-3 σ, and every
/// parameter whose posterior σ is below 1e-3 of its prior is recovered to
/// 1e-3 σ outright. Measured: worst |error − pull| 6.7e-5 σ (s_gz).
///
/// The iteration compensates the log with `Compensator`, which takes ∫ω̇
/// from the plan's nominal motion, as the error model does
/// (`compensating_the_size_effect_has_no_lag` below). ∫ω̇ over a sample
/// taken as the change of the mean rate would be half a sample late
/// (r·ω̇·dt/2 of velocity during every ramp) and leave a floor of 0.033 σ
/// on the weakest direction, all of it from the proof-mass offsets.
#[test]
fn noise_free_19_positions_recover_the_parameters() {
    let unit = quiet_unit();
    // Quiet bench, site gravity known (it is degenerate with the common
    // accelerometer scale factor: the plan's weakest direction).
    let p19 = plan19();
    let mut file = p19.to_file();
    file.bench.vibration_sigma_m_s = 1e-6;
    file.site.gravity_m_s2 = Some(p19.gravity);
    file.site.gravity_sigma_m_s2 = Some(1e-7);
    let plan = sim::timed_plan(&Plan::from_file(file, "quiet-19").unwrap());
    let mut opts = CalibrationOptions::for_unit(&unit);
    // Iterated: one pass leaves the chain's second-order terms (products
    // of the errors, ~p² of the signal), which on this plan's weakest
    // direction came to 0.024 σ at 1/100 of the noise; compensating and
    // recalibrating removes them.
    opts.max_iterations = 4;
    let r = common::recovery::recover(&plan, &unit, &opts);
    r.print("27 parameters, 19 positions, noise 1/100");
    let mut undetermined = Vec::new();
    for row in &r.rows {
        let name = row.param.name();
        // 1e-3 σ: the recovery level, here for what is left once
        // the predicted pull is taken off.
        assert!(
            row.residual().abs() < 1e-3,
            "{name}: error {:+.2e} σ, prior pull {:+.2e} σ",
            row.error,
            row.pull
        );
        if row.ratio > 1e-3 {
            undetermined.push(name);
        } else {
            assert!(row.error.abs() < 1e-3, "{name}: error {:e} σ", row.error);
        }
    }
    eprintln!("not determined by the plan to 1e-3 σ: {undetermined:?}");
    assert!(undetermined.len() <= 8, "{undetermined:?}");
}

/// Noise-free recovery of a preset's 31 or 46 parameters (at the preset's
/// own noise levels) on the 19-position plan: the recovery criterion
/// shared with tests/extended_model.rs (`Recovery::undetermined_or_fail`).
fn recovery_19(preset: &str) -> (common::recovery::Recovery, Vec<(String, f64)>) {
    let mut unit = UnitSpec::preset(preset).unwrap();
    unit.truth = Some(common::recovery::alternating_truth(&unit));
    unit.noise = false;
    let opts = CalibrationOptions::for_unit(&unit);
    let r = common::recovery::recover(&plan19(), &unit, &opts);
    r.print(&format!("{preset}, 19 positions"));
    let undetermined = r.undetermined_or_fail();
    eprintln!("{preset}: not determined by the plan to 1e-3 σ: {undetermined:?}");
    (r, undetermined)
}

/// Whether one of the analysis' weakest directions holds every name in
/// `names` with |coefficient| ≥ 0.5.
fn weak_direction_holds(r: &common::recovery::Recovery, names: &[&str]) -> bool {
    r.weakest.iter().any(|w| {
        names.iter().all(|n| {
            w.combination
                .iter()
                .any(|(m, c)| m.as_str() == *n && c.abs() >= 0.5)
        })
    })
}

/// Besides the criterion: the plan's structural weaknesses are named,
/// whatever the term set: every z turn is about the vertical (s_gz), and
/// the accelerometer y axis against the gyro x axis about z.
#[test]
fn noise_free_19_positions_31_parameters() {
    let (r, undetermined) = recovery_19("nav-31");
    for name in ["s_gz", "gamma_a_yx", "gamma_g_xy", "k2_x", "k2_y", "k2_z"] {
        assert!(undetermined.iter().any(|(n, _)| n == name), "{name}");
    }
    assert!(weak_direction_holds(&r, &["gamma_g_xy", "gamma_a_yx"]));
}

/// With 46: as with 31, and the trace of the gyro g-sensitivity (a
/// vertical-rate error the same in every orientation) is a weakest
/// direction, as on the default plan.
#[test]
fn noise_free_19_positions_46_parameters() {
    let (r, undetermined) = recovery_19("nav-46");
    for name in [
        "s_gz",
        "gamma_a_yx",
        "gamma_g_xy",
        "asg_z",
        "gs_xx",
        "gs_yy",
        "gs_zz",
    ] {
        assert!(undetermined.iter().any(|(n, _)| n == name), "{name}");
    }
    assert!(weak_direction_holds(&r, &["gs_xx", "gs_yy", "gs_zz"]));
}

/// Mean and std of the normalized errors over `runs` seeds from `seed0`.
fn monte_carlo(preset: &str, runs: u64, seed0: u64) -> (Vec<f64>, Vec<f64>) {
    let plan = sim::timed_plan(&plan19());
    normalized_error_stats(&plan, &UnitSpec::preset(preset).unwrap(), runs, seed0)
}

/// CI version, 10 runs: χ²(9) 0.05 % and 99.95 % quantiles 0.97 and
/// 29.67 (tables), so that 27 parameters pass together by chance ≳ 95 %.
#[test]
fn monte_carlo_19_positions_small() {
    let (mean, std) = monte_carlo("nav", 10, 500);
    assert_standard_normal_small(&mean, &std, 10, 0.97, 29.67);
}

/// The acceptance check (≥ 100 runs), with 300 (~1.5 min on 2 cores): the
/// three accelerometer scale factors share one weak common mode with the
/// site gravity, so their means move together; over seeds 500–599 that
/// mode came out at −0.26 (2.6 σ of a 100-run mean), over 500–799 at −0.08.
/// cargo test --release -p sinscal --test tests -- --ignored multiposition::monte_carlo_19_positions_300_runs
#[test]
#[ignore = "Monte Carlo of 300 calibrations, ~1.5 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored multiposition::monte_carlo_19_positions_300_runs"]
fn monte_carlo_19_positions_300_runs() {
    let (mean, std) = monte_carlo("nav", 300, 500);
    assert_standard_normal_100(&mean, &std);
}

/// nav-31 on the 19-position plan, CI version, 16 runs: χ²(15) 0.05 % and
/// 99.95 % quantiles 3.11 and 39.7 (as tests/extended_model.rs), so that 31
/// parameters pass together by chance ≳ 94 %.
#[test]
fn monte_carlo_19_positions_31_small() {
    let (mean, std) = monte_carlo("nav-31", 16, 7000);
    assert_standard_normal_small(&mean, &std, 16, 3.11, 39.7);
}

/// nav-31 on the 19-position plan, the acceptance check with 100 runs.
/// cargo test --release -p sinscal --test tests -- --ignored multiposition::monte_carlo_19_positions_31_100
#[test]
#[ignore = "Monte Carlo of 100 nav-31 calibrations, ~35 s on 2 cores: cargo test --release -p sinscal --test tests -- --ignored multiposition::monte_carlo_19_positions_31_100_runs"]
fn monte_carlo_19_positions_31_100_runs() {
    let (mean, std) = monte_carlo("nav-31", 100, 7000);
    assert_standard_normal_100(&mean, &std);
}

/// Worst relative mismatch of the linear model against simulator +
/// navigator (`linear_model_mismatch`).
fn mismatch(plan: &Plan, p: ParamVector) -> f64 {
    linear_model_mismatch::<28>(plan, &UnitSpec::preset("nav").unwrap(), p).0
}

#[test]
fn linear_model_matches_on_body_axis_turns() {
    let plan = sim::timed_plan(&body_plan());
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let results: Vec<(usize, f64)> = (0..N_PARAMS)
        .into_par_iter()
        .map(|i| {
            let mut p = ParamVector::zeros();
            p[i] = 10.0 * sigma[i];
            (i, mismatch(&plan, p))
        })
        .collect();
    for (i, m) in results {
        eprintln!("{:12} mismatch {:.2}%", Param::BASE[i].name(), 100.0 * m);
        assert!(m < 0.03, "{}: {:.2}%", Param::BASE[i].name(), 100.0 * m);
    }
}

/// The closed-form rests (several per operation) against the plain Riccati
/// recursion over the whole nominal run; with `reference_on_axes = false`
/// too (longer intervals over the turns).
#[test]
fn closed_form_rests_between_turns_equal_step_by_step() {
    for on_axes in [true, false] {
        let text = body_turns().replace(
            "reference_on_axes = true",
            &format!("reference_on_axes = {on_axes}"),
        );
        let plan = Plan::from_toml_str(&text, "body-turns").unwrap();
        let unit = UnitSpec::preset("nav").unwrap();
        let opts = CalibrationOptions::for_unit(&unit);
        let fast = analyze(&plan, &unit, &opts, None).unwrap();
        let slow = analyze_step_by_step(&plan, &unit, &opts, None).unwrap();
        let mut ds: f64 = 0.0;
        for (a, b) in fast.rows.iter().zip(&slow.rows) {
            ds = ds.max((a.posterior_sigma / b.posterior_sigma - 1.0).abs());
        }
        eprintln!("reference_on_axes = {on_axes}: closed form vs step by step {ds:.2e}");
        // The default plan's test holds 1e-9; the dropped rests here are
        // repeated from an interval 2 s after a turn whose attitude equals
        // the dropped ones' to the navigator's rounding.
        assert!(ds < 1e-6, "{ds}");
    }
}

#[test]
fn untimed_19_positions_are_segmented_and_calibrate_like_the_timed_plan() {
    let untimed = plan19();
    assert!(!untimed.has_times());
    let timed = sim::timed_plan(&untimed);
    let unit = UnitSpec::preset("nav").unwrap();
    let (_, _, samples) = common::simulate_to_vec(&timed, &unit, 11);
    let seg = sinscal::segment::segment(&untimed, samples.iter().copied().map(Ok)).unwrap();
    let found = &seg.plan.operations[0];
    let planned = &timed.operations[0];
    for (j, (f, t)) in found.turns().iter().zip(planned.turns()).enumerate() {
        // The ramp fit puts each turn start within a few samples.
        assert!(
            (f.0 - t.0).abs() < 0.05,
            "turn {}: {} vs {}",
            j + 1,
            f.0,
            t.0
        );
    }
    assert_eq!(seg.operations[0].turns.len(), 18);
    let opts = CalibrationOptions::for_unit(&unit);
    let run = |plan: &Plan| {
        calibrate_once(plan, &unit, &opts, samples.iter().copied().map(Ok), None).unwrap()
    };
    let (a, b) = (run(&timed), run(&seg.plan));
    for prm in Param::BASE {
        let i = prm.index();
        let d = (a.estimate[i] - b.estimate[i]).abs() / a.sigma(i);
        // A timeline a few ms off moves the estimates by far less than σ.
        assert!(d < 0.1, "{}: {d} σ", prm.name());
        assert!(
            (a.sigma(i) / b.sigma(i) - 1.0).abs() < 0.01,
            "{}",
            prm.name()
        );
    }
}

fn plan_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let e = Plan::from_path(&path).unwrap_err().to_string();
    assert!(e.contains("bad.toml"), "{e}");
    e
}

#[test]
fn bad_axis_and_negative_rest_name_file_and_field() {
    let e = plan_error(&body_turns().replace("[0.0, 0.6, 0.8]", "[0.0, 0.6, 0.9]"));
    assert!(
        e.contains("field 'operation[1].step[3].turn.axis'") && e.contains("unit vector"),
        "{e}"
    );
    let e = plan_error(&body_turns().replace("rest_s = 20.0", "rest_s = -5.0"));
    assert!(
        e.contains("field 'operation[1].step[3].rest_s'") && e.contains("got -5"),
        "{e}"
    );
    // A rest between turns may be 0, not negative.
    let text = body_turns().replacen(
        "profile = \"smooth\" }\n[[operation.step]]",
        "profile = \"smooth\" }\nrest_s = -1.0\n[[operation.step]]",
        1,
    );
    let e = plan_error(&text);
    assert!(e.contains("field 'operation[1].step[1].rest_s'"), "{e}");
    let e = plan_error(&body_turns().replace("frame = \"body\", ", ""));
    assert!(e.contains("step[3].turn.frame"), "{e}");
    let e = plan_error(&body_turns().replace("axis = \"+x\"", "axis = \"+w\""));
    assert!(
        e.contains("step[2].turn.axis") && e.contains("x, y or z"),
        "{e}"
    );
    let e = plan_error(&body_turns().replace("profile = \"smooth\"", "profile = \"sine\""));
    assert!(
        e.contains("turn.profile") && e.contains("trapezoid or smooth"),
        "{e}"
    );
}

/// `Compensator`'s size effect with the plan's ω̇ (what the iterated
/// calibration uses) against the simulator's, on the 19-position plan with
/// 3 cm proof-mass offsets and nothing else: the compensated log must
/// navigate like the error-free unit's. Beside it, the plain
/// difference of mean rates for ∫ω̇, which lags
/// by half a sample: r·ω̇·dt/2 = 0.03 m · 0.349 rad/s² · 0.005 s ≈ 5e-5 m/s
/// per lever arm during each ramp of 20 °/s² at 100 Hz.
#[test]
fn compensating_the_size_effect_has_no_lag() {
    let plan = plan19();
    let p = ParamVector::from_fn(|i, _| {
        let prm = Param::ALL[i];
        match prm.group() {
            sinscal::imu::Group::ProofMassOffset => 0.03 * if i % 2 == 0 { 1.0 } else { -1.0 },
            _ => 0.0,
        }
    });
    let (run, _, raw) = common::simulate_to_vec(&plan, &common::unit_with_errors(p), 0);
    let (_, _, ideal) =
        common::simulate_to_vec(&plan, &common::unit_with_errors(ParamVector::zeros()), 0);
    let mut comp = Compensator::new(InstrumentErrors::new(p)).with_plan(&run.plan);
    let compensated: Vec<ImuSample> = raw.iter().map(|s| comp.apply(s)).collect();
    // The lagging version: ∫ω̇ as ω̄_k − ω̄_{k−1} (no scale or bias here, so
    // Δθ' = Δθ).
    let errors = InstrumentErrors::new(p);
    let mut prev: Option<nalgebra::Vector3<f64>> = None;
    let lagging: Vec<ImuSample> = raw
        .iter()
        .map(|s| {
            let w = s.dtheta / s.dt;
            let dw = w - prev.unwrap_or(w);
            prev = Some(w);
            let quad = sinscal::imu::RateProducts {
                xy: s.dtheta.x * s.dtheta.y / s.dt,
                xz: s.dtheta.x * s.dtheta.z / s.dt,
                yz: s.dtheta.y * s.dtheta.z / s.dt,
            };
            ImuSample {
                dv: s.dv - errors.size_effect(&quad, &dw),
                ..*s
            }
        })
        .collect();
    let floor = common::navigate(&run.plan, &ideal);
    let diff = |samples: &[ImuSample]| {
        common::navigate(&run.plan, samples)
            .records
            .iter()
            .zip(&floor.records)
            .map(|(a, b)| (a.v_e - b.v_e).hypot(a.v_n - b.v_n))
            .fold(0.0, f64::max)
    };
    let (raw_err, lag_err, comp_err) = (diff(&raw), diff(&lagging), diff(&compensated));
    eprintln!(
        "3 cm offsets, max |ΔV| vs error-free unit: raw {raw_err:.3e}, lagging ∫ω̇ {lag_err:.3e}, compensated {comp_err:.3e} m/s"
    );
    // Measured 9.7e-12 against 7.7e-5 m/s. Bounds: a tenth of the lag, and
    // the navigator's own floor of 1e-5 m/s (docs/model.md §1).
    assert!(comp_err < 0.1 * lag_err, "{comp_err:e} vs {lag_err:e}");
    assert!(comp_err < 1e-5, "{comp_err:e} m/s");
}
