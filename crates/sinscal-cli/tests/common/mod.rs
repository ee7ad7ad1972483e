//! Setup shared by the command-line tests: running the binary, the short
//! two-operation plan, temporary-file checks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_sinscal");

/// Runs `sinscal` with `args`.
pub fn sinscal(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the sinscal binary runs")
}

/// A temporary path as the &str the command line takes.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("temp paths are UTF-8")
}

/// Asserts a successful run, showing its output otherwise.
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "sinscal failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Writes `plan_text` to `dir/plan.toml` and simulates it with `unit` and
/// `seed` into `dir/run` (imu.csv, truth.json, the timed plan.toml), which
/// it returns.
pub fn simulate_plan(dir: &Path, plan_text: &str, unit: &str, seed: &str) -> PathBuf {
    let plan = dir.join("plan.toml");
    std::fs::write(&plan, plan_text).expect("write the plan");
    let run = dir.join("run");
    assert_ok(&sinscal(&[
        "simulate",
        "--plan",
        s(&plan),
        "--unit",
        unit,
        "--seed",
        seed,
        "--out",
        s(&run),
    ]));
    run
}

/// Runs `sinscal command` on the simulated run in `run` (its plan.toml and
/// imu.csv) with the `extra` arguments, writing to `out`.
pub fn sinscal_on_run(command: &str, run: &Path, extra: &[&str], out: &Path) -> Output {
    let (plan, imu) = (run.join("plan.toml"), run.join("imu.csv"));
    let mut args = vec![command, "--plan", s(&plan), "--imu", s(&imu)];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", s(out)]);
    sinscal(&args)
}

/// Runs `sinscal apply` of the calibration file `cal` to the log `imu` with
/// the `extra` arguments, writing to `out`.
pub fn sinscal_apply(cal: &Path, imu: &Path, extra: &[&str], out: &Path) -> Output {
    let mut args = vec!["apply", "--calibration", s(cal), "--imu", s(imu)];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", s(out)]);
    sinscal(&args)
}

/// Two short operations (align 30 s, nav 10 s; the second tilted so that
/// accelerometer axes leave the vertical), at `rate_hz`.
pub fn short_plan(name: &str, rate_hz: f64) -> String {
    two_operations(name, rate_hz, 30.0)
}

/// [`short_plan`] with alignments of `align_s`.
pub fn two_operations(name: &str, rate_hz: f64, align_s: f64) -> String {
    format!(
        r#"name = "{name}"

[bench]
sample_rate_hz = {rate_hz:?}
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = {align_s:?}
nav_s = 10.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = {{ axis = "U", angle_deg = 180.0 }}

[[operation]]
orientation = "E=+y N=+z U=+x"
tilt = "N+45"
turn = {{ axis = "E", angle_deg = 90.0 }}
"#
    )
}

/// Files in `dir` that look like an atomic writer's temporaries.
pub fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(".sinscal-") || n.ends_with(".tmp"))
                })
                .collect()
        })
        .unwrap_or_default()
}
