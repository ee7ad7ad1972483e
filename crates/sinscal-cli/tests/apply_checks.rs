//! What `apply` and `convert` check of the time in the log they read and
//! write: a `--sample-rate-hz` the time stamps contradict and a `dt`
//! column that contradicts them are errors naming the file (and the line),
//! `apply` lists the log's gaps as `calibrate` and `navigate` do, and a log
//! whose times float32 cannot resolve is not converted to the PSINS
//! float32 layout. A refused run leaves no output behind.

use crate::common::*;

use std::path::{Path, PathBuf};

/// A simulated run of the short plan at 100 Hz (two operations with a 5 s
/// gap between them), its calibration file, and what `calibrate` printed
/// on stderr.
fn calibrated_run(dir: &Path) -> (PathBuf, PathBuf, String) {
    let run = simulate_plan(dir, &short_plan("short", 100.0), "nav", "5");
    let cal_dir = dir.join("cal");
    let calibrated = sinscal_on_run("calibrate", &run, &[], &cal_dir);
    assert_ok(&calibrated);
    (run, cal_dir.join("calibration.json"), stderr(&calibrated))
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts a failed run whose message holds every fragment, and that
/// `out` was not written (nor any temporary beside it).
fn assert_refused(run: &std::process::Output, fragments: &[&str], out: &Path) {
    assert!(!run.status.success(), "expected a failure: {}", stderr(run));
    assert_eq!(run.status.code(), Some(1));
    let msg = stderr(run);
    for f in fragments {
        assert!(msg.contains(f), "'{f}' missing from: {msg}");
    }
    assert!(!out.exists(), "{} written", out.display());
    let dir = out.parent().expect("a folder");
    assert!(temporaries(dir).is_empty(), "{:?}", temporaries(dir));
}

/// A CSV log at rest at 100 Hz from `t0` (sample i at t0 + i/100), with
/// `dt(i)` as a dt column when given.
fn rest_log(path: &Path, n: usize, t0: f64, dt: Option<&dyn Fn(usize) -> String>) {
    let mut text = "t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z".to_string();
    if dt.is_some() {
        text.push_str(",dt");
    }
    text.push('\n');
    for i in 1..=n {
        let t = t0 + i as f64 / 100.0;
        text.push_str(&format!(
            "{t:.6},1e-9,2e-9,7.3e-7,{:e},0,0.0980665",
            1e-7 * (i % 7) as f64
        ));
        if let Some(f) = dt {
            text.push(',');
            text.push_str(&f(i));
        }
        text.push('\n');
    }
    std::fs::write(path, text).expect("write the log");
}

#[test]
fn apply_refuses_a_sample_rate_the_time_stamps_contradict() {
    let dir = tempfile::tempdir().unwrap();
    let (run, cal, _) = calibrated_run(dir.path());
    let imu = run.join("imu.csv");
    // A 100 Hz log stated to be 1000 Hz: each sample would get 1 ms and a
    // tenth of its bias correction.
    let out = dir.path().join("comp.csv");
    let r = sinscal_apply(&cal, &imu, &["--sample-rate-hz", "1000"], &out);
    assert_refused(
        &r,
        &[
            s(&imu),
            "the sample rate 1000 Hz",
            "stated by --sample-rate-hz",
            "100 Hz",
        ],
        &out,
    );
    // Its own rate, or none, is read.
    assert_ok(&sinscal_apply(
        &cal,
        &imu,
        &["--sample-rate-hz", "100"],
        &out,
    ));
    assert_ok(&sinscal_apply(&cal, &imu, &[], &out));
    // convert takes the same flag and checks it alike.
    let bin = dir.path().join("imu.bin");
    let r = sinscal(&[
        "convert",
        "--in",
        s(&imu),
        "--out",
        s(&bin),
        "--sample-rate-hz",
        "400",
    ]);
    assert_refused(&r, &[s(&imu), "400 Hz", "100 Hz"], &bin);
}

#[test]
fn apply_lists_the_gaps_of_its_log() {
    let dir = tempfile::tempdir().unwrap();
    let (run, cal, calibrate_stderr) = calibrated_run(dir.path());
    let imu = run.join("imu.csv");
    let out = dir.path().join("comp.csv");
    // The log has a gap between its two operations; calibrate notes it,
    // and apply names the same line.
    let note = calibrate_stderr
        .lines()
        .find(|l| l.contains("gap(s) in the time stamps"))
        .map(str::to_string)
        .expect("calibrate notes the gap");
    let r = sinscal_apply(&cal, &imu, &[], &out);
    assert_ok(&r);
    assert!(stderr(&r).lines().any(|l| l == note), "{}", stderr(&r));
    assert!(
        note.contains("1 gap(s) in the time stamps, at line "),
        "{note}"
    );
}

#[test]
fn apply_refuses_a_dt_column_that_contradicts_the_time_stamps() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cal, _) = calibrated_run(dir.path());
    let out = dir.path().join("comp.csv");
    for (dt, line, value) in [
        ("0.02", "line 3", "'0.02'"),
        ("0.0101", "line 3", "'0.0101'"),
    ] {
        let imu = dir.path().join("dt.csv");
        rest_log(&imu, 300, 0.0, Some(&|_| dt.to_string()));
        let r = sinscal_apply(&cal, &imu, &[], &out);
        let at = format!("{}: {line}, column 'dt': {value}", s(&imu));
        assert_refused(&r, &[&at, "does not match the time stamps", "0.01 s"], &out);
    }
    // A dt column the stamps agree with is used as written.
    let imu = dir.path().join("good.csv");
    rest_log(&imu, 300, 0.0, Some(&|_| "0.01".to_string()));
    assert_ok(&sinscal_apply(&cal, &imu, &[], &out));
}

#[test]
fn convert_to_psins_refuses_times_float32_cannot_resolve() {
    let dir = tempfile::tempdir().unwrap();
    // At 100 Hz from 131 071.5 s: sample 50 is at 131 072 s, where float32
    // steps by 1/64 s, more than the 0.01 s interval.
    let late = dir.path().join("late.csv");
    rest_log(&late, 100, 131_071.5, None);
    let out = dir.path().join("late.psins");
    let r = sinscal(&["convert", "--in", s(&late), "--out", s(&out)]);
    assert_refused(
        &r,
        &[
            "record 50, field 't'",
            "131072 s",
            "0.015625 s",
            "nothing is written",
        ],
        &out,
    );
    // Below it the log converts, and reads back at its rate.
    let early = dir.path().join("early.csv");
    rest_log(&early, 49, 131_071.5, None);
    let out = dir.path().join("early.psins");
    assert_ok(&sinscal(&["convert", "--in", s(&early), "--out", s(&out)]));
    let back = dir.path().join("back.csv");
    assert_ok(&sinscal(&[
        "convert",
        "--in",
        s(&out),
        "--sample-rate-hz",
        "100",
        "--out",
        s(&back),
    ]));
}
