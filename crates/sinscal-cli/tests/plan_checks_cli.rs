//! `navigate` and `calibrate` (both algorithms) check the plan against the log in either
//! alignment mode: an operation whose up axis or heading is mislabelled,
//! or a turn written with the wrong sign, is refused (exit code 1, no
//! output written) with the operation (and step) named; the clean plan
//! passes; a unit whose gyros cannot check the headings is told so.

use std::path::Path;
use std::process::Output;

use crate::common::*;

/// The timed plan of `run` with the `n`-th (from 0) `[[operation]]`
/// section's text passed through `edit`, written to `dir/name`.
fn edited_plan(
    run: &Path,
    dir: &Path,
    name: &str,
    n: usize,
    edit: impl Fn(&str) -> String,
) -> String {
    let text = std::fs::read_to_string(run.join("plan.toml")).unwrap();
    let mut parts: Vec<String> = text.split("[[operation]]").map(str::to_string).collect();
    let edited = edit(&parts[n + 1]);
    assert_ne!(edited, parts[n + 1], "the edit changed nothing");
    parts[n + 1] = edited;
    let path = dir.join(name);
    std::fs::write(&path, parts.join("[[operation]]")).unwrap();
    path.to_str().unwrap().to_string()
}

/// `command` (navigate or calibrate) on the log of `run` with `plan`.
fn on_log(command: &str, plan: &str, run: &Path, out: &Path, extra: &[&str]) -> Output {
    let imu = run.join("imu.csv");
    let mut args = vec![command, "--plan", plan, "--imu", s(&imu), "--out", s(out)];
    args.extend_from_slice(extra);
    sinscal(&args)
}

fn refused(out: &Output, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "no {n:?} in: {stderr}");
    }
    stderr
}

#[test]
fn navigate_and_calibrate_refuse_a_mislabelled_orientation_or_turn() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = simulate_plan(d, &short_plan("plan-checks", 100.0), "nav", "3");
    let clean = run.join("plan.toml");
    let nav_out = d.join("nav.csv");
    // The nav prior, as calibrate's default (navigate's is the loosest,
    // mems, whose gyros cannot check the heading of two 30 s alignments).
    let nav = ["--prior", "nav"];
    for (command, out) in [("navigate", nav_out.clone()), ("calibrate", d.join("kf"))] {
        let ok = on_log(command, s(&clean), &run, &out, &nav);
        assert_ok(&ok);
        let stderr = String::from_utf8_lossy(&ok.stderr);
        assert!(!stderr.contains("cannot check"), "{stderr}");
    }
    std::fs::remove_file(&nav_out).unwrap();

    // Operation 1 is z up; the plan says y up.
    let up = edited_plan(&run, d, "up.toml", 0, |t| {
        t.replacen("E=+x N=+y U=+z", "E=+x N=-z U=+y", 1)
    });
    // Operation 1 (a turn about U) written turned 90° in heading.
    let heading = edited_plan(&run, d, "heading.toml", 0, |t| {
        t.replacen("E=+x N=+y U=+z", "E=-y N=+x U=+z", 1)
    });
    // Operation 2 turns +90° about E; the plan says −90°.
    let sign = edited_plan(&run, d, "sign.toml", 1, |t| {
        t.replacen("angle_deg = 90.0", "angle_deg = -90.0", 1)
    });
    let original = ["--prior", "nav", "--algorithm", "original"];
    for (command, extra) in [
        ("navigate", &nav[..]),
        ("calibrate", &nav[..]),
        ("calibrate", &original[..]),
    ] {
        let out = if command == "navigate" {
            nav_out.clone()
        } else {
            d.join("kf-wrong")
        };
        let e = refused(
            &on_log(command, &up, &run, &out, extra),
            &["operation 1", "accelerometers put up 90.0"],
        );
        eprintln!("{command}: {e}");
        let e = refused(
            &on_log(command, &heading, &run, &out, extra),
            &["operation 1", "from the plan's heading"],
        );
        eprintln!("{command}: {e}");
        let e = refused(
            &on_log(command, &sign, &run, &out, extra),
            &[
                "operation 2",
                "step 1",
                "turned +90.0",
                "the plan says -90.00°",
            ],
        );
        eprintln!("{command}: {e}");
        assert!(!out.exists(), "{command} wrote {}", out.display());
    }
}

#[test]
fn a_prior_whose_gyros_cannot_check_the_heading_says_so() {
    // One operation: the MEMS gyros' bias (10 °/h) is known from the prior
    // alone, against an Earth rate of 8.5 °/h horizontal.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plan = r#"name = "one-operation"

[bench]
sample_rate_hz = 100.0
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 30.0
nav_s = 10.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }
"#;
    let run = simulate_plan(d, plan, "mems", "4");
    let clean = run.join("plan.toml");
    // navigate's default prior is mems; calibrate's given.
    for (command, extra) in [("navigate", vec![]), ("calibrate", vec!["--prior", "mems"])] {
        let out = on_log(command, s(&clean), &run, &d.join(command), &extra);
        assert_ok(&out);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("cannot check the plan's heading of any operation"),
            "{command}: {stderr}"
        );
    }
}
