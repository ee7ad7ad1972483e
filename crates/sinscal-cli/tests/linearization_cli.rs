//! `calibrate` and the one-pass envelope: with a MEMS prior (gyro bias
//! prior 500 times the nav unit's) it iterates by itself; a single pass
//! forced with `--iterate 1` is a warning naming the parameter, exit code 3
//! and `passes_enough: false` in calibration.json, and with `--strict` exit
//! code 3 and no calibration file; the original algorithm (one pass of
//! linear formulas) gets the same check. The library test
//! (crates/sinscal/tests/linearization.rs) shows why: one pass on the
//! MEMS preset is 8.65 σ off while its innovation test passes.

use crate::common::*;

fn linearization(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("calibration.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["linearization"].clone()
}

#[test]
fn mems_iterates_by_default_and_a_forced_single_pass_is_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan("linearization", 100.0), "mems", "3");
    let (timed, imu) = (run.join("plan.toml"), run.join("imu.csv"));
    let calibrate = |out: &str, extra: &[&str]| {
        let out = dir.path().join(out);
        let mut args = vec![
            "calibrate",
            "--plan",
            s(&timed),
            "--imu",
            s(&imu),
            "--prior",
            "mems",
            "--out",
        ];
        args.push(s(&out));
        args.extend_from_slice(extra);
        (sinscal(&args), out)
    };

    let (auto, out) = calibrate("auto", &[]);
    assert_ok(&auto);
    let stdout = String::from_utf8_lossy(&auto.stdout);
    let passes: usize = stdout
        .lines()
        .find_map(|l| l.strip_prefix("iterations: "))
        .and_then(|l| l.split(';').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no iteration count in {stdout}"));
    assert!((2..=10).contains(&passes), "{passes} passes");
    let stderr = String::from_utf8_lossy(&auto.stderr);
    assert!(!stderr.contains("one pass only"), "{stderr}");
    let lin = linearization(&out);
    assert_eq!(lin["passes_enough"], true, "{lin}");
    assert_eq!(lin["prior_worst"], "b_gx", "{lin}");
    assert!(lin["prior_ratio"].as_f64().unwrap() > 100.0, "{lin}");

    let (one, out) = calibrate("one", &["--iterate", "1"]);
    assert_eq!(one.status.code(), Some(3), "{one:?}");
    let stderr = String::from_utf8_lossy(&one.stderr);
    assert!(
        stderr.contains("one pass only: the prior σ of b_gx is 500.0 times"),
        "{stderr}"
    );
    assert_eq!(linearization(&out)["passes_enough"], false);
    assert!(String::from_utf8_lossy(&one.stdout).contains("iterations: 1;"));
    let text = std::fs::read_to_string(out.join("calibration.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["self_check"]["failed"][0]["check"], "linearization");

    let (strict, out) = calibrate("strict", &["--iterate", "1", "--strict"]);
    assert_eq!(strict.status.code(), Some(3), "{strict:?}");
    let stderr = String::from_utf8_lossy(&strict.stderr);
    // The envelope check, not the innovation test, is what refused it.
    assert!(
        stderr.contains("one pass only") && stderr.contains("--strict: no calibration written"),
        "{stderr}"
    );
    assert!(!stderr.contains("innovation test failed"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn the_original_algorithm_gets_the_same_check() {
    // One pass of linear formulas. The short plan gives it nothing to
    // estimate, so: the default plan at 50 Hz with 60 s alignments.
    let text = sinscal::plan::DEFAULT_PLAN_TOML
        .replace("sample_rate_hz = 400.0", "sample_rate_hz = 50.0")
        .replace("align_s = 300.0", "align_s = 60.0");
    assert!(!text.contains("400.0") && !text.contains("align_s = 300.0"));
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &text, "mems", "3");
    let out = dir.path().join("original");
    let original = sinscal_on_run(
        "calibrate",
        &run,
        &["--prior", "mems", "--algorithm", "original"],
        &out,
    );
    assert_eq!(original.status.code(), Some(3), "{original:?}");
    let stderr = String::from_utf8_lossy(&original.stderr);
    assert!(
        stderr.contains("one pass only (the original algorithm)"),
        "{stderr}"
    );
    assert_eq!(linearization(&out)["passes_enough"], false);
}
