//! A plan whose orientation of one operation does not match the log, in
//! bench-heading alignment: caught by the direct check of the
//! aligned attitude against the plan ([`sinscal::orientation`]), with the
//! operation named; clean logs pass.
//!
//! Default plan geometry at 100 Hz with the full 300 s alignments (the
//! heading check needs them for a MEMS unit: σ_δ ≈ 7° at 300 s, 16° at
//! 60 s, which is beyond the check's limit) and 10 s of navigation.

use crate::common;
use sinscal::calibration::{CalibrationError, CalibrationOptions};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::orientation::{check, heading_bounds, verify, OrientationError};
use sinscal::plan::Plan;
use sinscal::sim;

fn short_plan() -> Plan {
    let mut file = Plan::default_plan().to_file();
    file.bench.sample_rate_hz = 100.0;
    file.defaults.nav_s = 10.0;
    sim::timed_plan(&Plan::from_file(file, "orientation-check").unwrap())
}

/// The plan with operation `k` (from 0) given another orientation.
fn relabel(plan: &Plan, k: usize, orientation: &str) -> Plan {
    let mut file = plan.to_file();
    file.operations[k].orientation = orientation.to_string();
    file.operations[k].tilt = None;
    Plan::from_file(file, "mislabelled").unwrap()
}

fn alignments(plan: &Plan, samples: &[ImuSample]) -> Vec<sinscal::nav::Alignment> {
    let mut out = RecordCollector::default();
    let opts = NavOptions {
        mode: AlignmentMode::BenchHeading,
        ..NavOptions::default()
    };
    run_plan(plan, samples.iter().map(|s| Ok(*s)), opts, &mut out).unwrap();
    out.alignments
}

fn mems() -> UnitSpec {
    let mut u = UnitSpec::preset("mems").unwrap();
    u.alignment = AlignmentMode::BenchHeading;
    u
}

#[test]
fn clean_mems_logs_pass_and_every_heading_is_checked() {
    let plan = short_plan();
    let unit = mems();
    for seed in [1, 2, 3] {
        let samples = common::simulated_samples(&plan, &unit, seed);
        let checks = check(&plan, &unit, &alignments(&plan, &samples));
        for c in &checks {
            let h = c.heading_deg.expect("14 operations of 300 s determine b_g");
            eprintln!(
                "seed {seed} op {:2}: up {:.3}° (bound {:.2}°), heading {h:+.2}° ± {:.2}°",
                c.op, c.up_deg, c.up_bound_deg, c.heading_sigma_deg
            );
            assert!(c.passed(), "false alarm: {c:?}");
            // The σ is a bound (the constant scale/misalignment terms are
            // counted as independent noise): the heading stays within 4σ.
            assert!(h.abs() < 4.0 * c.heading_sigma_deg, "{c:?}");
        }
        // Without a slip the up axis is off by the levelling error only:
        // MEMS accelerometer errors (~2e-2 m/s²) give a few mrad.
        assert!(checks.iter().all(|c| c.up_deg < 1.0));
    }
}

/// With the 46 terms the gyro g-sensitivity G (prior 10 °/h/g for mems)
/// adds G·f, a rate that differs from one orientation to the next, to what
/// the heading check takes for Earth rate: ~10 °/h against Ω·cosL = 8.5 °/h,
/// some 70° of heading. The check counts it (its σ then says the heading
/// cannot be checked), so a clean log with G at +2σ on every entry passes;
/// before it counted G, the heading check refused all 24 clean default-plan
/// runs of mems-46 of tests/innovation_rate.rs (|heading| 43°–172° against
/// bounds near 38°).
#[test]
fn the_gyro_g_sensitivity_of_46_terms_is_in_the_heading_sigma() {
    let plan = short_plan();
    let mut unit = UnitSpec::preset("mems-46").unwrap();
    unit.alignment = AlignmentMode::BenchHeading;
    let mut p = sim::draw_truth(&plan, &unit, 6).params;
    for j in 0..9 {
        let i = sinscal::imu::Param::GsXx.index() + j;
        p[i] = 2.0 * unit.prior_sigma[i];
    }
    unit.truth = Some(p);
    let samples = common::simulated_samples(&plan, &unit, 6);
    let checks = check(&plan, &unit, &alignments(&plan, &samples));
    for c in &checks {
        eprintln!(
            "op {:2}: heading {:?} ± {:.1}°",
            c.op, c.heading_deg, c.heading_sigma_deg
        );
        assert!(c.passed(), "false alarm: {c:?}");
        assert!(c.heading_sigma_deg > 50.0, "{c:?}");
    }
}

#[test]
fn a_90_degree_heading_slip_is_caught_and_names_the_operation() {
    let plan = short_plan();
    let unit = mems();
    let samples = common::simulated_samples(&plan, &unit, 4);
    // Operation 3 is "E=+x N=+y U=+z"; labelled as turned 90° about U.
    assert_eq!(plan.to_file().operations[2].orientation, "E=+x N=+y U=+z");
    let wrong = relabel(&plan, 2, "E=-y N=+x U=+z");
    let checks = check(&wrong, &unit, &alignments(&wrong, &samples));
    let c = &checks[2];
    eprintln!("slipped op: {c:?}");
    // The Earth rate puts North 90° (of either sign) from the plan's North.
    assert!((c.heading_deg.unwrap().abs() - 90.0).abs() < 5.0 * c.heading_sigma_deg);
    assert!(!c.passed());
    assert!(checks.iter().filter(|c| !c.passed()).count() == 1);
    // Through the calibration: an error naming operation 3.
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.alignment = AlignmentMode::BenchHeading;
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(
        matches!(
            err,
            CalibrationError::Orientation(OrientationError::Heading { op: 3, .. })
        ),
        "{msg}"
    );
    assert!(
        msg.contains("operation 3") && msg.contains("heading"),
        "{msg}"
    );
}

#[test]
fn a_wrong_up_axis_is_caught_at_its_alignment() {
    let plan = short_plan();
    let unit = mems();
    let samples = common::simulated_samples(&plan, &unit, 5);
    // Operation 4 is mounted x up; the plan says z up.
    assert_eq!(plan.to_file().operations[3].orientation, "E=+y N=+z U=+x");
    let wrong = relabel(&plan, 3, "E=+x N=+y U=+z");
    let err = verify(&wrong, &unit, &alignments(&wrong, &samples)).unwrap_err();
    assert!(
        matches!(err, OrientationError::Up { op: 4, up_deg, .. } if (up_deg - 90.0).abs() < 1.0),
        "{err}"
    );
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.alignment = AlignmentMode::BenchHeading;
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    assert!(err.to_string().contains("operation 4"), "{err}");
}

#[test]
fn a_navigation_grade_unit_is_held_to_a_tight_heading() {
    // 0.02 °/h gyros: σ_δ is ~0.1°, the bound ~1.5°; a 90° slip is far out.
    let plan = short_plan();
    let mut unit = UnitSpec::preset("nav").unwrap();
    unit.alignment = AlignmentMode::BenchHeading;
    let samples = common::simulated_samples(&plan, &unit, 6);
    let ok = check(&plan, &unit, &alignments(&plan, &samples));
    assert!(ok.iter().all(|c| c.passed()), "{ok:?}");
    assert!(ok.iter().all(|c| c.heading_bound_deg < 2.0), "{ok:?}");
    let wrong = relabel(&plan, 2, "E=-y N=+x U=+z");
    let err = verify(&wrong, &unit, &alignments(&wrong, &samples)).unwrap_err();
    assert!(
        matches!(err, OrientationError::Heading { op: 3, .. }),
        "{err}"
    );
}

/// The alignments of a self-aligned navigation of `samples` on `plan`.
fn self_alignments(plan: &Plan, samples: &[ImuSample]) -> Vec<sinscal::nav::Alignment> {
    let mut out = RecordCollector::default();
    run_plan(
        plan,
        samples.iter().map(|s| Ok(*s)),
        NavOptions::default(),
        &mut out,
    )
    .unwrap();
    out.alignments
}

#[test]
fn self_alignment_refuses_a_wrong_up_axis_naming_the_operation() {
    // The nav unit self-aligns; operation 1 is z up, the plan says y up.
    let plan = short_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    assert_eq!(unit.alignment, AlignmentMode::SelfAlign);
    let samples = common::simulated_samples(&plan, &unit, 8);
    assert_eq!(plan.to_file().operations[0].orientation, "E=+x N=+y U=+z");
    let wrong = relabel(&plan, 0, "E=+x N=-z U=+y");
    let opts = CalibrationOptions::for_unit(&unit);
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    eprintln!("{err}");
    assert!(
        matches!(
            err,
            CalibrationError::Orientation(OrientationError::Up { op: 1, up_deg, .. })
                if (up_deg - 90.0).abs() < 1.0
        ),
        "{err}"
    );
    assert!(err.to_string().contains("operation 1"), "{err}");
}

#[test]
fn self_alignment_refuses_a_90_degree_heading_slip_naming_the_operation() {
    let plan = short_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let samples = common::simulated_samples(&plan, &unit, 9);
    let opts = CalibrationOptions::for_unit(&unit);
    // Operation 2 turns about E: its heading against the gyrocompass.
    assert_eq!(plan.to_file().operations[1].orientation, "E=+x N=+y U=+z");
    let wrong = relabel(&plan, 1, "E=-y N=+x U=+z");
    let checks = check(&wrong, &unit, &self_alignments(&wrong, &samples));
    let c = &checks[1];
    eprintln!("slipped op: {c:?}");
    assert!((c.heading_deg.unwrap().abs() - 90.0).abs() < 1.0, "{c:?}");
    assert!(!c.passed());
    assert_eq!(checks.iter().filter(|c| !c.passed()).count(), 1);
    // Through the calibration: its turn about E is then not about the
    // plan's E either, but the heading is what is reported.
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    eprintln!("{err}");
    assert!(
        matches!(
            err,
            CalibrationError::Orientation(OrientationError::Heading { op: 2, .. })
        ),
        "{err}"
    );
    // Operation 1 turns about U, which a heading slip leaves alone: only
    // the heading check can see it.
    let wrong = relabel(&plan, 0, "E=-y N=+x U=+z");
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    eprintln!("{err}");
    assert!(
        matches!(
            err,
            CalibrationError::Orientation(OrientationError::Heading { op: 1, .. })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("operation 1"), "{err}");
}

/// Every preset in either mode passes on clean logs (three seeds each);
/// the heading σ of each, measured against the prediction from the plan
/// alone ([`heading_bounds`]).
#[test]
fn clean_logs_pass_in_either_alignment_mode_for_every_preset() {
    let plan = short_plan();
    for preset in ["nav", "mems", "nav-46", "mems-46"] {
        let predicted = heading_bounds(&plan, &UnitSpec::preset(preset).unwrap());
        for mode in [AlignmentMode::SelfAlign, AlignmentMode::BenchHeading] {
            let mut unit = UnitSpec::preset(preset).unwrap();
            unit.alignment = mode;
            for seed in [11, 12, 13] {
                let samples = common::simulated_samples(&plan, &unit, seed);
                let (checks, turns) = common::check_plan(&plan, &unit, mode, &samples);
                let checks =
                    checks.unwrap_or_else(|e| panic!("{preset} {mode:?} seed {seed}: {e}"));
                let worst = checks
                    .iter()
                    .filter_map(|c| c.heading_deg.map(|h| h.abs() / c.heading_sigma_deg))
                    .fold(0.0, f64::max);
                let worst_turn = turns
                    .iter()
                    .map(|t| (t.measured_deg - t.planned_deg).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "{preset} {mode:?} seed {seed}: heading σ {:.2}° (predicted {:.2}°), bound {:.2}°, checked {}, largest |heading|/σ {worst:.2}; up {:.3}° (bound {:.2}°); largest turn error {worst_turn:.3}° (bound ≥ {:.2}°)",
                    checks[0].heading_sigma_deg,
                    predicted[0].sigma_deg,
                    checks[0].heading_bound_deg,
                    checks.iter().filter(|c| c.heading_deg.is_some()).count(),
                    checks.iter().map(|c| c.up_deg).fold(0.0, f64::max),
                    checks[0].up_bound_deg,
                    turns.iter().map(|t| t.bound_deg).fold(f64::INFINITY, f64::min),
                );
                assert!(checks.iter().all(|c| c.passed()), "{checks:?}");
                assert!(turns.iter().all(|t| t.passed()), "{turns:?}");
                assert_eq!(turns.len(), plan.operations.len());
                // The prediction from the plan is the σ the data get.
                for (c, p) in checks.iter().zip(&predicted) {
                    assert!((c.heading_sigma_deg / p.sigma_deg - 1.0).abs() < 0.05);
                    assert_eq!(c.heading_deg.is_some(), p.checked);
                }
            }
        }
        // The gyros of the 27 terms check every heading of 14 operations;
        // the mems-46 g-sensitivity (~70° of heading) leaves them unchecked.
        assert_eq!(
            predicted.iter().all(|p| p.checked),
            preset != "mems-46",
            "{preset}: {predicted:?}"
        );
    }
}

#[test]
fn one_mems_operation_leaves_the_heading_unchecked_and_says_so() {
    // One operation: b_g from the prior alone, 10 °/h against Ω·cosL.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    let plan = Plan::from_path(&path).unwrap();
    let mems = heading_bounds(&plan, &UnitSpec::preset("mems").unwrap());
    let nav = heading_bounds(&plan, &UnitSpec::preset("nav").unwrap());
    eprintln!("mems {mems:?}\nnav {nav:?}");
    assert!(!mems[0].checked && mems[0].sigma_deg > 30.0);
    assert!(nav[0].checked && nav[0].bound_deg < 2.0);
}
