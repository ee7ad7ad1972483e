//! An output that cannot be written is refused before the work: under a
//! file, or in a folder where no file can be created (`/proc` stands for a
//! read-only or immutable folder, even for root). The log given ends in a
//! corrupt sample, so an error about the log would mean the work ran
//! first.

use crate::common::*;

use std::path::Path;

/// A short simulated run whose log's last line is cut in the middle.
fn run_with_a_corrupt_end(dir: &Path) -> std::path::PathBuf {
    let run = simulate_plan(dir, &two_operations("first", 100.0, 20.0), "nav", "2");
    let log = run.join("imu.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let last = lines.pop().unwrap();
    let cut = format!("{},NaN", &last[..last.len() / 2]);
    lines.push(&cut);
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    run
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_with_a_corrupt_end(dir.path());
    // The work itself fails on the log's last line.
    let r = sinscal_on_run("calibrate", &run, &[], &dir.path().join("ok"));
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("imu.csv"), "{e}");
    let a_file = dir.path().join("a-file");
    std::fs::write(&a_file, "x").unwrap();
    let unwritable = Path::new("/proc/sinscal-none");
    for (base, says) in [
        (a_file.as_path(), "exists and is not a folder"),
        (unwritable, "no file can be created in this folder"),
    ] {
        let out = base.join("new");
        let plan = run.join("plan.toml");
        let imu = run.join("imu.csv");
        let nav = out.join("nav.csv");
        let bench = dir.path().join("bench.toml");
        std::fs::write(&bench, "name = \"one axis\"\n[axes]\nbench = [\"U\"]\n").unwrap();
        let commands: Vec<Vec<&str>> = vec![
            vec![
                "calibrate",
                "--plan",
                s(&plan),
                "--imu",
                s(&imu),
                "--out",
                s(&out),
            ],
            vec![
                "navigate",
                "--plan",
                s(&plan),
                "--imu",
                s(&imu),
                "--out",
                s(&nav),
            ],
            vec![
                "noise",
                "--imu",
                s(&imu),
                "--plan",
                s(&plan),
                "--out",
                s(&out),
            ],
            // A one-axis bench is refused after its candidates are scored.
            vec![
                "design",
                "--unit",
                "nav",
                "--bench",
                s(&bench),
                "--out",
                s(&out),
            ],
            vec!["simulate", "--unit", "nav", "--out", s(&out)],
        ];
        for args in commands {
            let r = sinscal(&args);
            let e = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.status.code(), Some(1), "{args:?}: {e}");
            assert!(e.contains(says), "{args:?}: {e}");
            assert!(!e.contains("NaN") && !e.contains("line"), "{args:?}: {e}");
            assert!(!e.contains("design refused"), "{args:?}: {e}");
        }
    }
    assert!(!a_file.join("new").exists());
}
