//! Each step's turn in the plan against the gyros
//! ([`sinscal::orientation::turns`]): a turn written with the wrong sign
//! is refused with its operation and step named, in self-alignment and
//! for body-axis turns; clean logs of the shipped plans pass for every
//! preset; the segmentation's table shows the angles signed about the
//! plan's axis.

use crate::common;
use sinscal::calibration::{CalibrationError, CalibrationOptions};
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::io::{ImuSample, LogError};
use sinscal::orientation::OrientationError;
use sinscal::plan::Plan;
use sinscal::segment::segment;
use sinscal::sim;

fn shipped(name: &str) -> Plan {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../plans")
        .join(name);
    Plan::from_path(&path).unwrap()
}

/// The default plan at 100 Hz with 10 s of navigation, timed.
fn short_default() -> Plan {
    let mut file = Plan::default_plan().to_file();
    file.bench.sample_rate_hz = 100.0;
    file.defaults.nav_s = 10.0;
    sim::timed_plan(&Plan::from_file(file, "turn-check").unwrap())
}

/// `plan` with the angle of operation `k`'s step `j` (from 0) negated.
fn flip(plan: &Plan, k: usize, j: usize) -> Plan {
    let mut file = plan.to_file();
    let o = &mut file.operations[k];
    match (&mut o.turn, &mut o.steps) {
        (Some(t), _) => t.angle_deg = -t.angle_deg,
        (None, Some(steps)) => steps[j].turn.angle_deg = -steps[j].turn.angle_deg,
        _ => panic!("operation {k} has no turn"),
    }
    Plan::from_file(file, "flipped").unwrap()
}

fn refused_turn(err: &CalibrationError) -> (usize, usize, f64, f64) {
    match err {
        CalibrationError::Orientation(OrientationError::Turn {
            op,
            step,
            measured_deg,
            planned_deg,
            ..
        }) => (*op, *step, *measured_deg, *planned_deg),
        e => panic!("not a turn refusal: {e}"),
    }
}

#[test]
fn a_turn_written_with_the_wrong_sign_is_refused_naming_operation_and_step() {
    let plan = short_default();
    let unit = UnitSpec::preset("nav").unwrap();
    assert_eq!(unit.alignment, AlignmentMode::SelfAlign);
    let samples = common::simulated_samples(&plan, &unit, 3);
    // Operation 2 turns +90° about E; the plan says −90°.
    let wrong = flip(&plan, 1, 0);
    let opts = CalibrationOptions::for_unit(&unit);
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    let (op, step, measured, planned) = refused_turn(&err);
    assert_eq!((op, step), (2, 1));
    assert_eq!(planned, -90.0);
    assert!((measured - 90.0).abs() < 0.1, "{measured}");
    assert!(
        msg.contains("operation 2") && msg.contains("step 1"),
        "{msg}"
    );
    // A 180° turn about U the other way round: the same angle in the
    // attitude, but not in the gyros.
    let wrong = flip(&plan, 0, 0);
    let err = common::calibrate_samples(&wrong, &unit, &opts, &samples).unwrap_err();
    let (op, _, measured, planned) = refused_turn(&err);
    assert_eq!(op, 1);
    assert!((measured - 180.0).abs() < 0.1 && planned == -180.0, "{err}");
}

#[test]
fn a_body_axis_turn_with_the_wrong_sign_is_refused_naming_its_step() {
    let plan = sim::timed_plan(&shipped("multiposition-19.toml"));
    let unit = UnitSpec::preset("nav-31").unwrap();
    let samples = common::simulated_samples(&plan, &unit, 4);
    let wrong = flip(&plan, 0, 4);
    let (checks, turns) = common::check_plan(&wrong, &unit, unit.alignment, &samples);
    let err = checks.unwrap_err();
    eprintln!("{err}");
    assert!(
        matches!(err, OrientationError::Turn { op: 1, step: 5, .. }),
        "{err}"
    );
    assert_eq!(turns.iter().filter(|t| !t.passed()).count(), 1, "{turns:?}");
}

/// Clean logs of both shipped plans pass for every preset in its own
/// alignment mode; the largest turn error is printed against its bound.
#[test]
fn clean_logs_of_the_shipped_plans_pass_the_turn_check() {
    let mut default = Plan::default_plan().to_file();
    default.bench.sample_rate_hz = 100.0;
    default.defaults.nav_s = 10.0;
    let plans = [
        sim::timed_plan(&Plan::from_file(default, "default").unwrap()),
        sim::timed_plan(&shipped("multiposition-19.toml")),
    ];
    for plan in &plans {
        for preset in ["nav", "mems", "nav-31", "mems-46"] {
            let unit = UnitSpec::preset(preset).unwrap();
            for seed in [21, 22] {
                let samples = common::simulated_samples(plan, &unit, seed);
                let (checks, turns) = common::check_plan(plan, &unit, unit.alignment, &samples);
                checks.unwrap_or_else(|e| panic!("{} {preset} seed {seed}: {e}", plan.name));
                let worst = turns
                    .iter()
                    .max_by(|a, b| {
                        let e = |t: &sinscal::orientation::TurnResult| {
                            (t.measured_deg - t.planned_deg).abs() / t.bound_deg
                        };
                        e(a).total_cmp(&e(b))
                    })
                    .unwrap();
                eprintln!(
                    "{} {preset} seed {seed}: {} turns, worst op {} step {}: {:+.4}° against {:+.1}° (bound {:.2}°)",
                    plan.name,
                    turns.len(),
                    worst.op,
                    worst.step,
                    worst.measured_deg,
                    worst.planned_deg,
                    worst.bound_deg
                );
                assert!(turns.iter().all(|t| t.passed()), "{turns:?}");
                let steps: usize = plan.operations.iter().map(|o| o.steps.len()).sum();
                assert_eq!(turns.len(), steps);
            }
        }
    }
}

#[test]
fn the_segmentation_table_shows_signed_angles_and_the_check_refuses_a_wrong_sign() {
    let mut file = common::default_geometry(100.0, 100.0, 60.0, 10.0).to_file();
    file.operations.truncate(3);
    // Operation 2 turns −90° about E on the bench.
    file.operations[1].turn.as_mut().unwrap().angle_deg = -90.0;
    let truth = Plan::from_file(file.clone(), "truth").unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let (_, samples): (Plan, Vec<ImuSample>) = common::simulated_log(&truth, &unit, 5);
    let seg = segment(&truth, samples.iter().map(|s| Ok::<_, LogError>(*s))).unwrap();
    let table = seg.to_string();
    eprintln!("{table}");
    let row = table.lines().nth(2).unwrap();
    assert!(row.contains("-90.0") && row.contains("(  -90.0)"), "{row}");
    assert!((seg.operations[1].found_angle_deg + 90.0).abs() < 0.5);
    // The plan says +90°: the table shows the found −90° against it, and
    // the calibration refuses the segmented plan at operation 2, step 1.
    file.operations[1].turn.as_mut().unwrap().angle_deg = 90.0;
    let wrong = Plan::from_file(file, "mislabelled").unwrap();
    let seg = segment(&wrong, samples.iter().map(|s| Ok::<_, LogError>(*s))).unwrap();
    assert!((seg.operations[1].found_angle_deg + 90.0).abs() < 0.5);
    assert_eq!(seg.operations[1].planned_angle_deg, 90.0);
    let opts = CalibrationOptions::for_unit(&unit);
    let err = common::calibrate_samples(&seg.plan, &unit, &opts, &samples).unwrap_err();
    let (op, step, measured, _) = refused_turn(&err);
    assert_eq!((op, step), (2, 1));
    assert!((measured + 90.0).abs() < 0.1, "{err}");
}
