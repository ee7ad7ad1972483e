//! More safety at the command line: `compare` and `demo` leave no
//! folder after a failure; a unit file's stated sensor range is the bound
//! a sample is checked against. Each case with its exit code and message.

use crate::common::*;

use std::path::Path;

fn run_case(args: &[&str], code: i32, expect: &[&str]) -> String {
    let out = sinscal(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: stderr lacks {e:?}:\n{err}");
    }
    err
}

#[test]
fn failed_compare_and_demo_leave_no_folder() {
    let dir = tempfile::tempdir().unwrap();
    let p = |rel: &str| dir.path().join(rel).to_str().unwrap().to_string();
    // A τ the plan cannot run is found before the output folder is
    // created (compare: in the study's preparation; demo: up front).
    run_case(
        &[
            "compare",
            "--runs",
            "2",
            "--tau",
            "1e9",
            "--out",
            &p("cmp/deep"),
        ],
        1,
        &["which would need", "of memory"],
    );
    assert!(!Path::new(&p("cmp")).exists(), "compare left a folder");
    run_case(
        &["demo", "--tau", "30,1e9", "--out", &p("demo/deep")],
        1,
        &["--tau 1000000000", "which would need"],
    );
    assert!(!Path::new(&p("demo")).exists(), "demo left a folder");
    // An output under a regular file: refused before any work, nothing made.
    std::fs::write(p("file"), "x").unwrap();
    for cmd in [vec!["compare", "--runs", "2", "--tau", "30"], vec!["demo"]] {
        let mut args = cmd.clone();
        let out = p("file/sub");
        args.extend(["--out", &out]);
        run_case(&args, 1, &["exists and is not a folder"]);
    }
    assert_eq!(std::fs::read_to_string(p("file")).unwrap(), "x");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("file")]);
}

#[test]
fn a_stated_sensor_range_is_the_bound_of_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let p = |rel: &str| dir.path().join(rel).to_str().unwrap().to_string();
    std::fs::write(p("plan-in.toml"), short_plan("range", 200.0)).unwrap();
    let sim = sinscal(&[
        "simulate",
        "--plan",
        &p("plan-in.toml"),
        "--out",
        &p("r"),
        "--unit",
        "mems",
    ]);
    assert_ok(&sim);
    // One navigation sample of operation 1 (t ≈ 35 s, after its turn) at
    // `deg_s` about x.
    let log = std::fs::read_to_string(p("r/imu.csv")).unwrap();
    let edited = |deg_s: f64| -> String {
        let mut lines: Vec<String> = log.lines().map(str::to_string).collect();
        let i = lines
            .iter()
            .skip(1)
            .position(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() > 35.0)
            .unwrap()
            + 1;
        let mut f: Vec<String> = lines[i].split(',').map(str::to_string).collect();
        f[1] = format!("{:e}", deg_s.to_radians() * 0.005);
        lines[i] = f.join(",");
        let name = format!("spike{deg_s}.csv");
        std::fs::write(p(&name), lines.join("\n") + "\n").unwrap();
        p(&name)
    };
    std::fs::write(
        p("unit.toml"),
        "preset = \"mems\"\n[range]\ngyro = \"400 deg/s\"\naccel = \"8 g\"\n",
    )
    .unwrap();
    let calibrate = |imu: &str, prior: &str, out: &str| -> Vec<String> {
        [
            "calibrate",
            "--plan",
            &p("r/plan.toml"),
            "--imu",
            imu,
            "--prior",
            prior,
            "--out",
            &p(out),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let args = |v: &[String]| -> Vec<String> { v.to_vec() };
    // 100°/s: beyond the range the plan implies (30°/s turns), refused with
    // the preset; within the stated 400°/s.
    let a = args(&calibrate(&edited(100.0), "mems", "c1"));
    run_case(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        1,
        &["angular rate |dtheta|/dt", "the plan's turns"],
    );
    let a = args(&calibrate(&edited(100.0), &p("unit.toml"), "c2"));
    let out = sinscal(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("beyond"), "{err}");
    assert!(
        Path::new(&p("c2/calibration.json")).exists() || out.status.code() == Some(3),
        "{err}"
    );
    // 500°/s: beyond the stated range on an axis; named with the range.
    let a = args(&calibrate(&edited(500.0), &p("unit.toml"), "c3"));
    run_case(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        1,
        &["on an axis", "the unit's gyro range 400"],
    );
    assert!(!Path::new(&p("c3")).exists());
}
