//! The `sinscal` binary on bad inputs: a non-zero exit, a message on stderr
//! that names the culprit, and no partial or clobbered output file. Plus one
//! happy path: an error-free unit on a short plan, simulated and navigated
//! through the CLI, stays below 1e-5 m/s (docs/model.md §1).

use crate::common;
use crate::common::*;

use std::path::{Path, PathBuf};
use std::process::Output;

const NAV_HEADER: &str = "t,op,v_e,v_n,x_e,x_n,q0,q1,q2,q3";

/// Asserts a failed run: non-zero exit, no panic, stderr with every fragment.
fn assert_fails(out: &Output, fragments: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "expected a failure, got success; stderr:\n{stderr}"
    );
    assert_eq!(out.status.code(), Some(1), "exit status; stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panic:\n{stderr}");
    assert!(stderr.starts_with("error: "), "stderr:\n{stderr}");
    for f in fragments {
        assert!(stderr.contains(f), "stderr lacks {f:?}:\n{stderr}");
    }
    stderr
}

/// Simulates short_plan() with `unit` and seed 3 into `dir/run`; returns
/// the run folder.
fn simulate_short(dir: &Path, unit: &str) -> PathBuf {
    simulate_plan(dir, &short_plan(), unit, "3")
}

/// Rewrites `src` into `dst` with data line `line` (1-based file line)
/// replaced by what `f` makes of it.
fn corrupt_line(src: &Path, dst: &Path, line: usize, f: impl Fn(&str) -> String) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut out = String::with_capacity(text.len());
    for (i, l) in text.lines().enumerate() {
        if i + 1 == line {
            out.push_str(&f(l));
        } else {
            out.push_str(l);
        }
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

/// Data line count of a CSV file (without the header).
fn data_lines(p: &Path) -> usize {
    std::fs::read_to_string(p).unwrap().lines().count() - 1
}

// ------------------------------------------------------------- happy path

#[test]
fn ideal_unit_short_plan_simulate_then_navigate() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_short(dir.path(), "ideal");
    for f in ["imu.csv", "truth.json", "plan.toml"] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["parameters"].as_array().unwrap().len(), 27);
    assert!(truth["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["value"].as_f64() == Some(0.0)));

    let nav = run.join("nav.csv");
    assert_ok(&sinscal_on_run("navigate", &run, &[], &nav));
    assert!(temporaries(&run).is_empty(), "{:?}", temporaries(&run));

    let text = std::fs::read_to_string(&nav).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.join(","), NAV_HEADER);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (it, iop, ive, ivn) = (col("t"), col("op"), col("v_e"), col("v_n"));
    let (iq0, iq3) = (col("q0"), col("q3"));
    let mut rows = 0;
    let mut ops = std::collections::BTreeSet::new();
    let mut worst: f64 = 0.0;
    let mut prev_t = f64::NEG_INFINITY;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c.len(), header.len(), "row {l}");
        let num = |i: usize| c[i].parse::<f64>().unwrap();
        let t = num(it);
        assert!(t > prev_t, "time not increasing at {l}");
        prev_t = t;
        ops.insert(c[iop].parse::<usize>().unwrap());
        let v = num(ive).hypot(num(ivn));
        worst = worst.max(v);
        let qn: f64 = (iq0..=iq3).map(|i| num(i) * num(i)).sum();
        assert!((qn - 1.0).abs() < 1e-9, "quaternion norm² {qn} at {l}");
        rows += 1;
    }
    assert_eq!(
        ops.into_iter().collect::<Vec<_>>(),
        vec![1, 2],
        "op is numbered from 1"
    );
    // Navigation covers turn + 10 s: 6.3 + 10 s (180° at 30°/s, 100°/s²)
    // and 3.3 + 10 s (90°), at 10 Hz with a row at each navigation start.
    assert!(rows >= 296, "only {rows} output rows");
    eprintln!("{rows} rows, worst |v| = {worst:.3e} m/s");
    assert!(worst < 1e-5, "error-free unit: |v| up to {worst} m/s");
}

// ---------------------------------------------------------------- simulate

#[test]
fn simulate_with_a_bad_plan_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("bad.toml");
    std::fs::write(&plan, short_plan().replace("nav_s = 10.0", "nav_s = -10.0")).unwrap();
    let run = dir.path().join("run");
    let out = sinscal(&["simulate", "--plan", s(&plan), "--out", s(&run)]);
    assert_fails(
        &out,
        &[s(&plan), "field 'defaults.nav_s'", "expected a positive"],
    );
    assert!(!run.join("imu.csv").exists());
    assert!(
        !run.exists(),
        "the output folder was created for a failed run"
    );
}

#[test]
fn simulate_with_a_bad_plan_keeps_an_earlier_good_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    let files = ["imu.csv", "truth.json", "plan.toml"];
    for f in files {
        std::fs::write(run.join(f), format!("good {f}\n")).unwrap();
    }
    let plan = dir.path().join("bad.toml");
    std::fs::write(
        &plan,
        short_plan().replace(r#"axis = "E""#, r#"axis = "sideways""#),
    )
    .unwrap();
    let out = sinscal(&["simulate", "--plan", s(&plan), "--out", s(&run)]);
    assert_fails(
        &out,
        &["operation[2].turn.axis", "'sideways'", "expected E, N or U"],
    );
    for f in files {
        assert_eq!(
            std::fs::read_to_string(run.join(f)).unwrap(),
            format!("good {f}\n"),
            "{f} was touched by a failed run"
        );
    }
    assert!(temporaries(&run).is_empty());
}

#[test]
fn simulate_with_a_bad_unit_file_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let unit = dir.path().join("unit.toml");
    std::fs::write(&unit, "[prior]\nb_g = \"3 ug\"\n").unwrap();
    let plan = dir.path().join("short.toml");
    std::fs::write(&plan, short_plan()).unwrap();
    let run = dir.path().join("run");
    let out = sinscal(&[
        "simulate",
        "--plan",
        s(&plan),
        "--unit",
        s(&unit),
        "--out",
        s(&run),
    ]);
    assert_fails(&out, &[s(&unit), "prior.b_g", "'ug'", "deg/h"]);
    assert!(!run.join("imu.csv").exists());
}

#[test]
fn simulate_with_an_unknown_unit_name() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = sinscal(&["simulate", "--unit", "tactical", "--out", s(&run)]);
    assert_fails(&out, &["unknown unit 'tactical'", "nav, mems, ideal"]);
    assert!(!run.join("imu.csv").exists());
}

#[test]
fn simulate_with_a_missing_plan_file() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("nope.toml");
    let run = dir.path().join("run");
    let out = sinscal(&["simulate", "--plan", s(&plan), "--out", s(&run)]);
    assert_fails(&out, &[s(&plan), "cannot read"]);
    assert!(!run.exists());
}

/// A unit that states no sensor noise (the `ideal` preset, for simulation)
/// gives the filter nothing to weigh the data by: calibrate and analyze
/// refuse it by name, before any work, and write nothing.
#[test]
fn calibrate_and_analyze_refuse_a_unit_without_noise() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_short(dir.path(), "nav");
    let out = dir.path().join("cal");
    let r = sinscal_on_run("calibrate", &run, &["--prior", "ideal"], &out);
    assert_fails(&r, &["unit 'ideal'", "no sensor noise", "VRW 0"]);
    assert!(!out.exists());
    let plan = run.join("plan.toml");
    let r = sinscal(&["analyze", "--plan", s(&plan), "--prior", "ideal"]);
    assert_fails(&r, &["unit 'ideal'", "no sensor noise"]);
}

// ---------------------------------------------------------------- navigate

/// A run of short_plan() with the nav unit, shared by the navigate cases.
struct Run {
    _dir: tempfile::TempDir,
    run: PathBuf,
}

fn nav_run() -> Run {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_short(dir.path(), "nav");
    Run { _dir: dir, run }
}

fn navigate(run: &Path, imu: &Path, out: &Path, extra: &[&str]) -> Output {
    let plan = run.join("plan.toml");
    let mut args = vec![
        "navigate",
        "--plan",
        s(&plan),
        "--imu",
        s(imu),
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    sinscal(&args)
}

#[test]
fn navigate_stops_at_a_nan_in_the_middle_and_leaves_no_output() {
    let r = nav_run();
    let imu = r.run.join("imu.csv");
    let n = data_lines(&imu);
    // A line in the middle of the second operation's navigation.
    let line = n - 1000;
    let bad = r.run.join("nan.csv");
    corrupt_line(&imu, &bad, line, |l| {
        let mut c: Vec<&str> = l.split(',').collect();
        c[5] = "NaN";
        c.join(",")
    });
    let out_path = r.run.join("nav.csv");
    let out = navigate(&r.run, &bad, &out_path, &[]);
    assert_fails(
        &out,
        &[
            s(&bad),
            &format!("line {line}"),
            "column 'dv_y'",
            "'NaN'",
            "expected a finite number",
        ],
    );
    assert!(!out_path.exists(), "a partial nav.csv was left behind");
    assert!(temporaries(&r.run).is_empty(), "{:?}", temporaries(&r.run));
}

#[test]
fn a_failed_navigate_keeps_an_earlier_good_output() {
    let r = nav_run();
    let imu = r.run.join("imu.csv");
    let out_path = r.run.join("nav.csv");
    assert_ok(&navigate(&r.run, &imu, &out_path, &[]));
    let good = std::fs::read(&out_path).unwrap();
    assert!(good.starts_with(NAV_HEADER.as_bytes()));

    // Time going backwards near the end, after most rows were written.
    let n = data_lines(&imu);
    let line = n - 10;
    let bad = r.run.join("backwards.csv");
    corrupt_line(&imu, &bad, line, |l| {
        let mut c: Vec<String> = l.split(',').map(String::from).collect();
        c[0] = "1.0".into();
        c.join(",")
    });
    let out = navigate(&r.run, &bad, &out_path, &[]);
    assert_fails(
        &out,
        &[
            s(&bad),
            &format!("line {line}"),
            "column 't'",
            "does not increase",
        ],
    );
    assert_eq!(
        std::fs::read(&out_path).unwrap(),
        good,
        "nav.csv was clobbered"
    );
    assert!(temporaries(&r.run).is_empty(), "{:?}", temporaries(&r.run));
}

#[test]
fn navigate_bad_inputs_leave_no_output() {
    let r = nav_run();
    let imu = r.run.join("imu.csv");
    let text = std::fs::read_to_string(&imu).unwrap();
    let n = data_lines(&imu);

    // A log that stops in the middle of the second operation.
    let truncated = r.run.join("truncated.csv");
    let keep = text.lines().take(n - 2000).collect::<Vec<_>>().join("\n") + "\n";
    std::fs::write(&truncated, keep).unwrap();
    // A log with a short row.
    let short_row = r.run.join("short_row.csv");
    corrupt_line(&imu, &short_row, 100, |l| {
        l.rsplit_once(',').unwrap().0.to_string()
    });
    // A log in g·s instead of m/s (dv divided by 9.80665).
    let in_g = r.run.join("in_g.csv");
    let mut g_text = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            g_text.push_str(l);
        } else {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            g_text.push_str(&format!(
                "{},{:e},{:e},{:e},{:e},{:e},{:e}",
                c[0],
                c[1],
                c[2],
                c[3],
                c[4] / 9.80665,
                c[5] / 9.80665,
                c[6] / 9.80665
            ));
        }
        g_text.push('\n');
    }
    std::fs::write(&in_g, g_text).unwrap();
    let missing = r.run.join("missing.csv");
    let wrong_header = r.run.join("header.csv");
    std::fs::write(&wrong_header, text.replacen("dtheta_x", "gyro_x", 1)).unwrap();

    let short_row_s = s(&short_row).to_string();
    let missing_s = s(&missing).to_string();
    let wrong_header_s = s(&wrong_header).to_string();
    let cases: Vec<(&str, &Path, Vec<&str>, Vec<&str>)> = vec![
        (
            "truncated log",
            &truncated,
            vec![],
            vec!["operation 2", "covers only"],
        ),
        (
            "short row",
            &short_row,
            vec![],
            vec![&short_row_s, "line 100", "6 columns, expected 7"],
        ),
        (
            "log in g",
            &in_g,
            vec![],
            vec!["operation 1", "far from g", "g·s rather than m/s"],
        ),
        (
            "missing log",
            &missing,
            vec![],
            vec![&missing_s, "cannot read"],
        ),
        (
            "wrong header",
            &wrong_header,
            vec![],
            vec![&wrong_header_s, "line 1", "header is 't,gyro_x"],
        ),
    ];
    // A value the argument parser refuses is a usage error: exit code 2.
    let bad_mode = navigate(
        &r.run,
        &imu,
        &r.run.join("nav-mode.csv"),
        &["--alignment", "gyrocompass"],
    );
    let stderr = String::from_utf8_lossy(&bad_mode.stderr);
    assert_eq!(bad_mode.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("'gyrocompass'")
            && stderr.contains("--alignment")
            && stderr.contains("\"self-align\" or \"bench-heading\""),
        "{stderr}"
    );
    assert!(!r.run.join("nav-mode.csv").exists());
    for (what, log, extra, fragments) in cases {
        let out_path = r.run.join(format!("nav-{}.csv", what.replace(' ', "-")));
        let out = navigate(&r.run, log, &out_path, &extra);
        let stderr = assert_fails(&out, &fragments);
        assert!(!out_path.exists(), "{what}: output left behind; {stderr}");
        assert!(
            temporaries(&r.run).is_empty(),
            "{what}: temporaries left: {:?}",
            temporaries(&r.run)
        );
    }
}

#[test]
fn navigate_with_a_bad_plan_leaves_no_output() {
    let r = nav_run();
    let plan = r.run.join("bad-plan.toml");
    std::fs::write(&plan, "[[operation]]\norientation = \"E=+x N=+y U=+z\"\n").unwrap();
    let out_path = r.run.join("nav.csv");
    let out = sinscal(&[
        "navigate",
        "--plan",
        s(&plan),
        "--imu",
        s(&r.run.join("imu.csv")),
        "--out",
        s(&out_path),
    ]);
    assert_fails(&out, &[s(&plan), "line 1", "missing field `turn`"]);
    assert!(!out_path.exists());
}

/// The short two-operation plan of these tests.
fn short_plan() -> String {
    common::short_plan("cli-short", 400.0)
}

// ------------------------------------------------------- general plans

/// `calibrate --algorithm original` refuses a plan with several turns per
/// operation before it reads the log (here there is none), naming the plan
/// and the operation, and writes nothing; `compare` refuses it as well.
#[test]
fn the_original_algorithm_refuses_the_19_position_plan() {
    let dir = tempfile::tempdir().unwrap();
    let plan = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    let out = dir.path().join("cal");
    let r = sinscal(&[
        "calibrate",
        "--algorithm",
        "original",
        "--plan",
        s(&plan),
        "--imu",
        s(&dir.path().join("no-such-log.csv")),
        "--out",
        s(&out),
    ]);
    assert_fails(
        &r,
        &[
            "plan 'multiposition-19'",
            "operation 1 ('19-position') has 18 turns",
        ],
    );
    assert!(!out.exists());
    let r = sinscal(&[
        "compare",
        "--plan",
        s(&plan),
        "--runs",
        "2",
        "--tau",
        "40",
        "--out",
        s(&out),
    ]);
    assert_fails(&r, &["plan 'multiposition-19'", "18 turns"]);
    assert!(!out.join("compare.csv").exists());
}

#[test]
fn bad_steps_name_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("steps.toml");
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml"),
    )
    .unwrap();
    // Turn 3 about a body vector of norm 1.25; the rest after turn 5 negative.
    let text = good
        .replacen(
            r#"axis = "+y", angle_deg"#,
            r#"axis = [0.0, 1.0, 0.75], frame = "body", angle_deg"#,
            3,
        )
        .replacen(
            r#"axis = [0.0, 1.0, 0.75], frame = "body", angle_deg"#,
            r#"axis = "+y", angle_deg"#,
            2,
        );
    std::fs::write(&plan, &text).unwrap();
    let out = sinscal(&["analyze", "--plan", s(&plan)]);
    assert_fails(
        &out,
        &[
            s(&plan),
            "field 'operation[1].step[3].turn.axis'",
            "unit vector",
        ],
    );
    let mut rests = 0;
    let text: String = good
        .lines()
        .map(|l| {
            if l.starts_with("rest_s") {
                rests += 1;
                if rests == 5 {
                    return "rest_s = -40.0".to_string();
                }
            }
            l.to_string()
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&plan, text).unwrap();
    let out = sinscal(&[
        "simulate",
        "--plan",
        s(&plan),
        "--out",
        s(&dir.path().join("run")),
    ]);
    assert_fails(
        &out,
        &[s(&plan), "field 'operation[1].step[5].rest_s'", "got -40"],
    );
}
