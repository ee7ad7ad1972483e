//! The log formats and the export from the command line: `convert` into
//! the PSINS layout and into a rate CSV by a log description, `navigate`
//! and `calibrate` reading them (`--format`, `--log-spec`, the description
//! beside the log), and `export` in its three formats.

use crate::common::*;

use std::path::Path;

fn read_nav(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn every_format_navigates_alike_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plan = d.join("plan.toml");
    std::fs::write(&plan, short_plan("formats", 100.0)).unwrap();
    let run = d.join("run");
    assert_ok(&sinscal(&[
        "simulate",
        "--plan",
        s(&plan),
        "--unit",
        "nav",
        "--seed",
        "2",
        "--out",
        s(&run),
    ]));
    let csv = run.join("imu.csv");
    let timed = run.join("plan.toml");

    // PSINS float32, named .dat so that only --format says what it is.
    let ps = d.join("imu.dat");
    assert_ok(&sinscal(&[
        "convert",
        "--in",
        s(&csv),
        "--out",
        s(&ps),
        "--to",
        "psins",
    ]));
    assert_eq!(std::fs::metadata(&ps).unwrap().len() % 28, 0);
    // Rates in deg/s and g, time in ms, by a description.
    let spec = d.join("rates.toml");
    std::fs::write(
        &spec,
        "samples = \"rates\"\ntime = { column = \"t_ms\", unit = \"ms\" }\ngyro = { columns = [\"wx\", \"wy\", \"wz\"], unit = \"deg/s\" }\naccel = { columns = [\"fx\", \"fy\", \"fz\"], unit = \"g\" }\n",
    )
    .unwrap();
    let rates = d.join("rates.csv");
    assert_ok(&sinscal(&[
        "convert",
        "--in",
        s(&csv),
        "--out",
        s(&rates),
        "--out-spec",
        s(&spec),
    ]));
    assert!(std::fs::read_to_string(&rates)
        .unwrap()
        .starts_with("t_ms,wx,wy,wz,fx,fy,fz\n"));

    let nav = |imu: &Path, extra: &[&str], out: &str| {
        let o = d.join(out);
        let mut args = vec![
            "navigate",
            "--plan",
            s(&timed),
            "--imu",
            s(imu),
            "--out",
            s(&o),
        ];
        args.extend_from_slice(extra);
        let r = sinscal(&args);
        assert_ok(&r);
        (
            read_nav(&o),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };
    let (a, _) = nav(&csv, &[], "a.csv");
    let (b, _) = nav(&ps, &["--format", "psins"], "b.csv");
    let (c, _) = nav(&rates, &["--log-spec", s(&spec)], "c.csv");
    std::fs::copy(&spec, d.join("rates.csv.toml")).unwrap();
    let (c2, note) = nav(&rates, &[], "c2.csv");
    assert!(note.contains("rates.csv.toml"), "{note}");
    assert_eq!(c, c2);
    assert_eq!(a.len(), b.len());
    assert_eq!(a.len(), c.len());
    // Velocities (columns 2, 3): float32 rounding of Δv (≤ 3.7e-9 m/s a
    // sample, 4000 samples) stays below 1e-5 m/s; the rate CSV is the same
    // samples to decimal rounding.
    let worst = |x: &[Vec<f64>]| {
        a.iter()
            .zip(x)
            .map(|(p, q)| (p[2] - q[2]).abs().max((p[3] - q[3]).abs()))
            .fold(0.0, f64::max)
    };
    assert!(worst(&b) < 1e-5, "psins: {}", worst(&b));
    assert!(worst(&c) < 1e-9, "rates: {}", worst(&c));

    // A .dat log without --format is read as CSV and refused as such.
    let r = sinscal(&[
        "navigate",
        "--plan",
        s(&timed),
        "--imu",
        s(&ps),
        "--out",
        s(&d.join("x.csv")),
    ]);
    assert!(!r.status.success());

    // Calibrate, then export in the three formats.
    let cal = d.join("cal");
    assert_ok(&sinscal(&[
        "calibrate",
        "--plan",
        s(&timed),
        "--imu",
        s(&ps),
        "--format",
        "psins",
        "--out",
        s(&cal),
    ]));
    let cj = cal.join("calibration.json");
    for (name, fmt, needle, label) in [
        ("c.json", "json", "\"lever_arms_m\"", "(JSON)"),
        ("c.yaml", "yaml", "lever_arms_m:", "(YAML)"),
        ("clbt.m", "psins", "Kg = [", "(PSINS clbt text)"),
    ] {
        let out = d.join(name);
        let r = sinscal(&[
            "export",
            "--calibration",
            s(&cj),
            "--format",
            fmt,
            "--out",
            s(&out),
        ]);
        assert_ok(&r);
        assert!(
            std::fs::read_to_string(&out).unwrap().contains(needle),
            "{name}"
        );
        // The format as it is called, not a Rust enum's spelling.
        let said = String::from_utf8_lossy(&r.stdout);
        assert!(said.trim_end().ends_with(label), "{said}");
    }
    // The calibration file is an input: never an export target.
    let r = sinscal(&[
        "export",
        "--calibration",
        s(&cj),
        "--format",
        "json",
        "--out",
        s(&cj),
    ]);
    assert!(!r.status.success());
}
