//! `simulate` refuses a unit and plan that contradict each other, so that
//! it never writes a log that `calibrate` with the same unit refuses: a
//! gyro range below the plan's fastest turn (named with its operation and
//! step) before anything is simulated, and instrument errors that put a
//! sample beyond the calibration's sensor bounds (an accelerometer bias of
//! 1e6 g) at the first such sample. Nothing is written either way.

use crate::common::*;

fn refused(dir: &std::path::Path, unit: &str, wanted: &[&str]) {
    let unit_path = dir.join("unit.toml");
    std::fs::write(&unit_path, unit).unwrap();
    let plan_path = dir.join("plan.toml");
    std::fs::write(&plan_path, short_plan("refusals", 100.0)).unwrap();
    let out = dir.join("run");
    let run = sinscal(&[
        "simulate",
        "--plan",
        s(&plan_path),
        "--unit",
        s(&unit_path),
        "--out",
        s(&out),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    for w in wanted {
        assert!(stderr.contains(w), "{w:?} not in {stderr}");
    }
    assert!(!out.join("imu.csv").exists() && temporaries(&out).is_empty());
}

#[test]
fn a_gyro_range_below_the_plans_turns_is_refused_up_front() {
    // The short plan turns at 30°/s; a 10°/s gyro would saturate.
    let dir = tempfile::tempdir().unwrap();
    refused(
        dir.path(),
        "name = \"slow-gyro\"\n[range]\ngyro = \"10 deg/s\"\n",
        &[
            "[range] gyro = 10.0000 deg/s",
            "fastest turn of 30.00",
            "operation 1, step 1",
        ],
    );
}

#[test]
fn instrument_errors_beyond_the_sensor_bounds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    refused(
        dir.path(),
        "name = \"huge-bias\"\n[truth]\nb_ax = \"1e6 g\"\n",
        &["huge-bias", "t = 0.010 s", "specific force", "[truth]"],
    );
}

#[test]
fn a_range_that_holds_the_plan_simulates() {
    // 40°/s and 2 g hold the plan's 30°/s turns and 1 g; calibrate with
    // the same unit then reads the log (its bounds are the same range).
    let dir = tempfile::tempdir().unwrap();
    let unit_path = dir.path().join("unit.toml");
    std::fs::write(
        &unit_path,
        "name = \"ranged\"\n[range]\ngyro = \"40 deg/s\"\naccel = \"2 g\"\n",
    )
    .unwrap();
    let run = simulate_plan(dir.path(), &short_plan("ranged", 100.0), s(&unit_path), "3");
    let out = dir.path().join("cal");
    let cal = sinscal_on_run("calibrate", &run, &["--prior", s(&unit_path)], &out);
    assert_ok(&cal);
}
