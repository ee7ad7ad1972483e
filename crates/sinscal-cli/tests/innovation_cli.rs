//! The calibration checks itself: a velocity step the model cannot explain
//! (one sample with 2 mm/s too much Δv, about 20 times the base-vibration σ
//! of 0.1 mm/s) fails the innovation test: exit code 3, a warning naming
//! the operation, and calibration.json written with the failed test and the
//! verdict recorded; with `--strict` exit code 3 and no calibration file;
//! with `--accept-failed-checks` the file and exit code 0; `apply` with
//! such a file warns. Clean
//! data pass (the tests' false-alarm rate is 1% for the whole family, each
//! test at 1%/m; the seed is fixed, and the library's Monte Carlo checks in
//! tests/innovations.rs and tests/innovation_rate.rs hold the rates).

use crate::common::*;

#[test]
fn a_velocity_step_fails_the_innovation_test_with_exit_code_3() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan("innovation", 400.0), "nav", "5");
    let timed = run.join("plan.toml");
    let clean = sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&run.join("imu.csv")),
        "--out",
        s(&dir.path().join("clean")),
        "--strict",
    ]);
    assert_ok(&clean);
    let stdout = String::from_utf8_lossy(&clean.stdout);
    assert!(
        // Two operations and the overall sum: three tests at 1%/3 each.
        stdout
            .contains("innovation test (1% two-sided χ² for all 3 tests together, each at 0.333%)"),
        "{stdout}"
    );

    // One sample in the first operation's navigation (alignment 30 s at
    // 400 Hz: line 14001 is 35 s in) gets 2 mm/s more Δv_x.
    let text = std::fs::read_to_string(run.join("imu.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[14000].split(',').map(str::to_string).collect();
    let dv: f64 = cells[4].parse().unwrap();
    cells[4] = format!("{:e}", dv + 2e-3);
    lines[14000] = cells.join(",");
    let spiked = dir.path().join("spiked.csv");
    std::fs::write(&spiked, lines.join("\n") + "\n").unwrap();

    let out = dir.path().join("recorded");
    let recorded = sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&spiked),
        "--out",
        s(&out),
    ]);
    let stderr = String::from_utf8_lossy(&recorded.stderr);
    assert_eq!(recorded.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("warning: the innovation test failed")
            && stderr.contains("operations outside their χ² band: 1")
            && stderr.contains("with the failure recorded"),
        "{stderr}"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(doc["innovations"]["per_operation"][0]["passed"], false);
    assert_eq!(doc["innovations"]["worst"][0]["operation"], 1);
    assert_eq!(doc["self_check"]["passed"], false);
    assert_eq!(doc["self_check"]["failed"][0]["check"], "innovation_test");

    let applied = sinscal(&[
        "apply",
        "--calibration",
        s(&out.join("calibration.json")),
        "--imu",
        s(&spiked),
        "--out",
        s(&dir.path().join("compensated.csv")),
    ]);
    assert_ok(&applied);
    let stderr = String::from_utf8_lossy(&applied.stderr);
    assert!(
        stderr.contains("the calibration failed its self-check (innovation_test)"),
        "{stderr}"
    );

    let accepted_out = dir.path().join("accepted");
    let accepted = sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&spiked),
        "--out",
        s(&accepted_out),
        "--accept-failed-checks",
    ]);
    assert_ok(&accepted);
    let stderr = String::from_utf8_lossy(&accepted.stderr);
    assert!(
        stderr.contains("warning: the innovation test failed"),
        "{stderr}"
    );
    assert!(accepted_out.join("calibration.json").exists());

    let strict_out = dir.path().join("strict");
    let strict = sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&spiked),
        "--out",
        s(&strict_out),
        "--strict",
    ]);
    let stderr = String::from_utf8_lossy(&strict.stderr);
    assert_eq!(strict.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("--strict: no calibration written"),
        "{stderr}"
    );
    assert!(!strict_out.join("calibration.json").exists());

    // The clean run's file records the verdict too.
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("clean/calibration.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(doc["self_check"]["passed"], true);
}
