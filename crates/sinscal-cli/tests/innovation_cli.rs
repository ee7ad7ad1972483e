//! The calibration checks itself: a velocity step the model cannot explain
//! (one sample with 2 mm/s too much Δv, about 20 times the base-vibration σ
//! of 0.1 mm/s) fails the innovation test. Without `--strict` that is a
//! warning naming the operation and calibration.json records the failed
//! test; with `--strict` it is exit code 3 and no calibration file. Clean
//! data pass (the tests' false-alarm rate is 1% for the whole family, each
//! test at 1%/m; the seed is fixed, and the library's Monte Carlo checks in
//! tests/innovations.rs and tests/innovation_rate.rs hold the rates).

use crate::common::*;

#[test]
fn a_velocity_step_fails_the_innovation_test_and_strict_makes_it_an_error() {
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

    let out = dir.path().join("warned");
    let warned = sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&spiked),
        "--out",
        s(&out),
    ]);
    assert_ok(&warned);
    let stderr = String::from_utf8_lossy(&warned.stderr);
    assert!(
        stderr.contains("warning: the innovation test failed")
            && stderr.contains("operations outside their χ² band: 1"),
        "{stderr}"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(doc["innovations"]["per_operation"][0]["passed"], false);
    assert_eq!(doc["innovations"]["worst"][0]["operation"], 1);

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
}
