//! What `apply` and `convert` check of the time in the log they read and
//! write: a `--sample-rate-hz` (or a plan's rate) the time stamps
//! contradict and a `dt` column that contradicts them are errors naming
//! the file (and the line); both list the log's gaps as `calibrate` and
//! `navigate` do; a log whose times float32 cannot resolve is not
//! converted to the PSINS float32 layout. A refused run leaves no output
//! behind. With the log's own rate, `apply` removes the true errors.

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

/// The rows of a native CSV log: t, the six increments (and dt).
fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .expect("read the log")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().expect("a number")).collect())
        .collect()
}

/// The noise-free short plan at 100 Hz simulated for the nav unit (its
/// errors drawn with seed 5) and for an error-free unit, and a
/// calibration file holding the nav unit's true errors: its run folder,
/// the error-free log, the calibration file.
fn error_free_pair(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let nav = dir.join("nav.toml");
    std::fs::write(&nav, "preset = \"nav\"\nnoise = false\n").unwrap();
    let run = simulate_plan(dir, &short_plan("short", 100.0), s(&nav), "5");
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("truth.json")).unwrap()).unwrap();
    let truth = truth["parameters"].as_array().unwrap().clone();
    let mut zero = "preset = \"nav\"\nnoise = false\n[truth]\n".to_string();
    for p in &truth {
        zero.push_str(&format!("{} = 0.0\n", p["name"].as_str().unwrap()));
    }
    let zero_unit = dir.join("zero.toml");
    std::fs::write(&zero_unit, zero).unwrap();
    let zero_dir = dir.join("zero");
    std::fs::create_dir(&zero_dir).unwrap();
    let error_free = simulate_plan(&zero_dir, &short_plan("short", 100.0), s(&zero_unit), "5");
    // A calibration file as calibrate writes it, its estimates the truth
    // (a noise-free log is far inside the innovation test's band: its
    // failed self-check is accepted).
    let cal_dir = dir.join("cal");
    assert_ok(&sinscal_on_run(
        "calibrate",
        &run,
        &["--accept-failed-checks"],
        &cal_dir,
    ));
    let path = cal_dir.join("calibration.json");
    let mut cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (p, t) in cal["parameters"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .zip(&truth)
    {
        assert_eq!(p["name"], t["name"]);
        p["estimate"] = t["value"].clone();
    }
    let cal_path = dir.join("true.json");
    std::fs::write(&cal_path, serde_json::to_string(&cal).unwrap()).unwrap();
    (run, error_free.join("imu.csv"), cal_path)
}

#[test]
fn apply_removes_the_true_bias_at_the_logs_rate_and_refuses_another() {
    let dir = tempfile::tempdir().unwrap();
    let (run, error_free, cal) = error_free_pair(dir.path());
    let imu = run.join("imu.csv");
    let out = dir.path().join("comp.csv");
    // Stated as 1000 Hz, each sample would get 1 ms, a tenth of its bias
    // correction: refused.
    let r = sinscal_apply(&cal, &imu, &["--sample-rate-hz", "1000"], &out);
    assert_refused(
        &r,
        &[s(&imu), "1000 Hz", "--sample-rate-hz", "100 Hz"],
        &out,
    );
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("truth.json")).unwrap()).unwrap();
    let value = |name: &str| {
        truth["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .and_then(|p| p["value"].as_f64())
            .unwrap()
    };
    let plan = sinscal::plan::Plan::from_path(&run.join("plan.toml")).unwrap();
    let op = &plan.operations[0];
    let (raw, ideal) = (rows(&imu), rows(&error_free));
    for extra in [&["--sample-rate-hz", "100"][..], &[]] {
        assert_ok(&sinscal_apply(&cal, &imu, extra, &out));
        let comp = rows(&out);
        assert_eq!(comp.len(), raw.len());
        // The first alignment (level, x East, y North), a second clear of
        // its ends: mean rates (per 0.01 s) of the raw and compensated
        // logs' errors against the error-free unit's log.
        let rest: Vec<usize> = (0..raw.len())
            .filter(|&i| raw[i][0] >= op.start + 1.0 && raw[i][0] <= op.nav_start() - 1.0)
            .collect();
        let mean = |a: &[Vec<f64>], b: &[Vec<f64>], k: usize| {
            rest.iter()
                .map(|&i| (a[i][k] - b[i][k]) / 0.01)
                .sum::<f64>()
                / rest.len() as f64
        };
        for (k, name) in [(4, "b_ax"), (5, "b_ay")] {
            // Level, the x and y accelerometers sense no force: their
            // error is their bias (the y axis' misalignment γ_a_yx times
            // f_x = 0), so the correction is the true bias, to 1e-6 of it
            // (the f_x of float rounding and of the Earth's rotation).
            let correction = mean(&raw, &comp, k);
            let b = value(name);
            assert!(
                (correction - b).abs() <= 1e-6 * b.abs(),
                "{name}: {correction} vs {b}"
            );
        }
        for (k, name) in [(1, "b_gx"), (2, "b_gy"), (3, "b_gz"), (6, "b_az")] {
            // Every axis ends as the error-free unit's: what is left are
            // products of two errors (≤ 1e-3 of the error, each term below
            // 3σ = 3e-4 of the nav prior) and float rounding of the
            // increments (1e-16 of 0.1 m/s per 0.01 s).
            let error = mean(&raw, &ideal, k);
            let left = mean(&comp, &ideal, k);
            assert!(
                left.abs() <= 1e-3 * error.abs() + 1e-13,
                "{name}: {left} left of {error}"
            );
        }
    }
}

#[test]
fn a_plan_rate_the_time_stamps_contradict_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (run, cal, _) = calibrated_run(dir.path());
    let imu = run.join("imu.csv");
    let text = std::fs::read_to_string(run.join("plan.toml")).unwrap();
    let fast = dir.path().join("fast.toml");
    std::fs::write(
        &fast,
        text.replace("sample_rate_hz = 100.0", "sample_rate_hz = 1000.0"),
    )
    .unwrap();
    let out = dir.path().join("again");
    let r = sinscal(&[
        "calibrate",
        "--plan",
        s(&fast),
        "--imu",
        s(&imu),
        "--out",
        s(&out),
    ]);
    let fragments = [
        s(&imu),
        "the sample rate 1000 Hz",
        "stated by sample_rate_hz of the plan 'short'",
        "100 Hz",
        "[bench] sample_rate_hz",
    ];
    assert_refused(&r, &fragments, &out.join("calibration.json"));
    let comp = dir.path().join("comp.csv");
    let r = sinscal_apply(&cal, &imu, &["--plan", s(&fast)], &comp);
    assert_refused(&r, &fragments, &comp);
    // With its own plan, apply reads the log.
    assert_ok(&sinscal_apply(
        &cal,
        &imu,
        &["--plan", s(&run.join("plan.toml"))],
        &comp,
    ));
}

#[test]
fn apply_and_convert_list_the_gaps_of_their_log() {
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
    let bin = dir.path().join("imu.bin");
    let r = sinscal(&["convert", "--in", s(&imu), "--out", s(&bin)]);
    assert_ok(&r);
    assert!(stderr(&r).lines().any(|l| l == note), "{}", stderr(&r));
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
