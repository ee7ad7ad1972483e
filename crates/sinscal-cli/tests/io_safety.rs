//! The binary on inputs that cannot give a good answer and on outputs that
//! could destroy something (bad plans, units and logs; outputs that would
//! overwrite inputs), each with its exit code and message fragments.
//! Table-driven: one row per case, all rows run, all failures reported.

use crate::common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Two short operations at 400 Hz (about 35 000 samples).
fn plan_text() -> String {
    two_operations("safety", 400.0, 20.0)
}

fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 temp paths").to_string()
}

/// A simulated run: `dir/r/{imu.csv, truth.json, plan.toml}` and a
/// calibration `dir/r/c/calibration.json`.
struct Run {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Run {
    fn new() -> Run {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        std::fs::write(root.join("plan-in.toml"), plan_text()).unwrap();
        let r = root.join("r");
        let out = sinscal(&[
            "simulate",
            "--plan",
            &s(&root.join("plan-in.toml")),
            "--out",
            &s(&r),
            "--seed",
            "4",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        Run { _dir: dir, root }
    }
    fn p(&self, rel: &str) -> String {
        s(&self.root.join(rel))
    }
    fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }
    fn log(&self) -> String {
        std::fs::read_to_string(self.path("r/imu.csv")).unwrap()
    }
    /// Writes the log with `f` applied to its lines (0 = header).
    fn edited(&self, name: &str, f: impl Fn(Vec<String>) -> Vec<String>) -> String {
        let lines: Vec<String> = self.log().lines().map(str::to_string).collect();
        let mut text = f(lines).join("\n");
        text.push('\n');
        std::fs::write(self.path(name), text).unwrap();
        self.p(name)
    }
}

/// Line (0-based, header 0) of the first sample after `t` in the log.
fn line_after(log: &str, t: f64) -> usize {
    log.lines()
        .skip(1)
        .position(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() > t)
        .unwrap()
        + 1
}

struct Case {
    what: String,
    args: Vec<String>,
    code: i32,
    expect: Vec<String>,
}

fn case(what: &str, args: Vec<String>, code: i32, expect: &[&str]) -> Case {
    Case {
        what: what.into(),
        args,
        code,
        expect: expect.iter().map(|e| e.to_string()).collect(),
    }
}

fn argv(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn check(cases: &[Case]) {
    let mut failures = Vec::new();
    for c in cases {
        let args: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let out = sinscal(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.code() != Some(c.code) {
            failures.push(format!(
                "{}: exit {:?}, expected {}: {err}",
                c.what,
                out.status.code(),
                c.code
            ));
            continue;
        }
        if err.contains("panicked") {
            failures.push(format!("{}: panic: {err}", c.what));
        }
        for e in &c.expect {
            if !err.contains(e.as_str()) {
                failures.push(format!("{}: stderr lacks {e:?}:\n{err}", c.what));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn inputs_that_cannot_give_a_good_answer_are_refused() {
    let r = Run::new();
    let plan = r.p("r/plan.toml");
    let log = r.log();
    // t = 20 s is the first operation's nav start: one sample 1 s into
    // navigation.
    let nav_line = line_after(&log, 21.0);
    let cut = {
        let t = &log[..log.len() - 5];
        std::fs::write(r.path("cut.csv"), t).unwrap();
        r.p("cut.csv")
    };
    let spike = r.edited("spike.csv", |mut l| {
        let mut c: Vec<String> = l[nav_line].split(',').map(str::to_string).collect();
        c[4] = format!("{}", c[4].parse::<f64>().unwrap() + 1000.0);
        l[nav_line] = c.join(",");
        l
    });
    let huge = r.edited("huge.csv", |mut l| {
        let mut c: Vec<String> = l[nav_line].split(',').map(str::to_string).collect();
        c[5] = "1e308".into();
        l[nav_line] = c.join(",");
        l
    });
    // `sed 3d` plus one sample missing inside navigation.
    let gaps = r.edited("gaps.csv", |mut l| {
        l.remove(nav_line);
        l.remove(2);
        l
    });
    let nav_gap = r.edited("navgap.csv", |mut l| {
        l.remove(nav_line);
        l
    });
    std::fs::write(
        r.path("p1.toml"),
        plan_text()
            .replace("sample_rate_hz = 400.0", "sample_rate_hz = 1.0")
            .replace("output_rate_hz = 10.0", "output_rate_hz = 1.0"),
    )
    .unwrap();
    std::fs::write(
        r.path("p10.toml"),
        plan_text().replace("sample_rate_hz = 400.0", "sample_rate_hz = 10.0"),
    )
    .unwrap();
    std::fs::write(
        r.path("pa.toml"),
        plan_text().replace("align_s = 20.0", "align_s = 1e12"),
    )
    .unwrap();
    // A log at 10 Hz given with a 400 Hz plan: every 40th sample, times kept.
    let slow = r.edited("slow.csv", |l| {
        l.into_iter()
            .enumerate()
            .filter(|(i, _)| *i == 0 || i % 40 == 0)
            .map(|(_, x)| x)
            .collect()
    });
    let out = r.p("o");
    let nav_out = r.p("o/nav.csv");
    let cases = vec![
        case(
            "cut.csv (head -c -5)",
            argv(&["calibrate", "--plan", &plan, "--imu", &cut, "--out", &out]),
            1,
            &[
                "cut.csv: line",
                "the last, does not end with a newline",
                "cut off",
            ],
        ),
        case(
            "a 1000 m/s spike in navigation",
            argv(&["calibrate", "--plan", &plan, "--imu", &spike, "--out", &out]),
            1,
            &[
                &format!("spike.csv: line {}", nav_line + 1),
                "beyond the sensor range",
                "spike",
            ],
        ),
        case(
            "1e308 in navigation",
            argv(&[
                "navigate", "--plan", &plan, "--imu", &huge, "--out", &nav_out,
            ]),
            1,
            &[
                &format!("huge.csv: line {}", nav_line + 1),
                "beyond the sensor range",
            ],
        ),
        case(
            "sed 3d + a sample missing in navigation",
            argv(&["calibrate", "--plan", &plan, "--imu", &gaps, "--out", &out]),
            1,
            &[
                "operation 1: gap in the log",
                "gaps.csv: the time jumps from 0.0025 s to 0.0075 s at line 3: 1 sample(s) missing",
            ],
        ),
        case(
            "one sample missing in navigation",
            argv(&[
                "navigate", "--plan", &plan, "--imu", &nav_gap, "--out", &nav_out,
            ]),
            1,
            &[
                "operation 1: gap in the log",
                &format!("at line {}: 1 sample(s) missing", nav_line + 1),
            ],
        ),
        case(
            "simulate a plan at 1 Hz",
            argv(&["simulate", "--plan", &r.p("p1.toml"), "--out", &out]),
            1,
            &["bench.sample_rate_hz", "1 Hz is below", "expected at least"],
        ),
        case(
            "analyze a plan at 10 Hz",
            argv(&["analyze", "--plan", &r.p("p10.toml")]),
            1,
            &["bench.sample_rate_hz", "10 Hz is below"],
        ),
        case(
            "a 10 Hz log with a 400 Hz plan",
            argv(&["calibrate", "--plan", &plan, "--imu", &slow, "--out", &out]),
            1,
            &[
                "slow.csv: sample rate 10.0000 Hz",
                "median of the first 64 time differences",
                "is below",
            ],
        ),
        case(
            "analyze --tau 1e9",
            argv(&["analyze", "--tau", "1e9"]),
            1,
            &[
                "--tau 1000000000",
                "operation[1].nav_s",
                "223.5 GiB of memory",
                "limit of 1.0 GiB",
            ],
        ),
        case(
            "align_s = 1e12",
            argv(&["analyze", "--plan", &r.p("pa.toml")]),
            1,
            &["operation[1].align_s", "218.3 TiB"],
        ),
        case(
            "simulate align_s = 1e12",
            argv(&["simulate", "--plan", &r.p("pa.toml"), "--out", &out]),
            1,
            &["operation[1].align_s", "TiB"],
        ),
        case(
            "binary data as CSV",
            argv(&["navigate", "--plan", &plan, "--imu", BIN, "--out", &nav_out]),
            1,
            &["line 1", "binary data?", "not a CSV log"],
        ),
        case(
            "--iterate 0",
            argv(&[
                "calibrate",
                "--plan",
                &plan,
                "--imu",
                &r.p("r/imu.csv"),
                "--out",
                &out,
                "--iterate",
                "0",
            ]),
            2,
            &["--iterate", "expected at least 1"],
        ),
        case(
            "--iterate -1",
            argv(&[
                "calibrate",
                "--plan",
                &plan,
                "--imu",
                &r.p("r/imu.csv"),
                "--out",
                &out,
                "--iterate=-1",
            ]),
            2,
            &["--iterate"],
        ),
        case(
            "compare --runs 0",
            argv(&["compare", "--runs", "0", "--tau", "30", "--out", &out]),
            2,
            &["--runs", "expected at least 2"],
        ),
        case(
            "compare --runs 1",
            argv(&["compare", "--runs", "1", "--tau", "30", "--out", &out]),
            2,
            &["--runs", "expected at least 2"],
        ),
        case(
            "compare --threads 0",
            argv(&[
                "compare",
                "--runs",
                "2",
                "--threads",
                "0",
                "--tau",
                "30",
                "--out",
                &out,
            ]),
            2,
            &["--threads", "expected at least 1"],
        ),
        case(
            "compare --tau 0",
            argv(&["compare", "--runs", "2", "--tau", "0", "--out", &out]),
            2,
            &["--tau", "positive finite number of seconds"],
        ),
        case(
            "analyze --tau -5",
            argv(&["analyze", "--tau=-5"]),
            2,
            &["--tau", "positive finite"],
        ),
        case(
            "analyze --tau nan",
            argv(&["analyze", "--tau", "nan"]),
            2,
            &["--tau"],
        ),
        case(
            "analyze --tau inf",
            argv(&["analyze", "--tau", "inf"]),
            2,
            &["--tau"],
        ),
        case(
            "demo --tau 0",
            argv(&["demo", "--tau", "0", "--out", &out]),
            2,
            &["--tau"],
        ),
        case(
            "apply --sample-rate-hz 0",
            argv(&[
                "apply",
                "--calibration",
                "c.json",
                "--imu",
                "x.csv",
                "--out",
                &out,
                "--sample-rate-hz",
                "0",
            ]),
            2,
            &["--sample-rate-hz", "positive number of Hz"],
        ),
        case(
            "convert --sample-rate-hz -1",
            argv(&[
                "convert",
                "--in",
                "x.csv",
                "--out",
                "y.bin",
                "--sample-rate-hz=-1",
            ]),
            2,
            &["--sample-rate-hz"],
        ),
        case(
            "a pipe with --iterate 2",
            argv(&[
                "calibrate",
                "--plan",
                &plan,
                "--imu",
                "-",
                "--out",
                &out,
                "--iterate",
                "2",
            ]),
            1,
            &[
                "standard input can be read only once",
                "save the log to a file",
            ],
        ),
    ];
    check(&cases);
    // Nothing was left behind by any of them.
    assert!(!r.path("o").exists(), "an output folder was left behind");
}

#[test]
fn spikes_are_replaced_and_counted_with_reject_outliers() {
    let r = Run::new();
    let plan = r.p("r/plan.toml");
    let log = r.log();
    let nav_line = line_after(&log, 21.0);
    let spike = r.edited("spike.csv", |mut l| {
        let mut c: Vec<String> = l[nav_line].split(',').map(str::to_string).collect();
        c[4] = format!("{}", c[4].parse::<f64>().unwrap() + 1000.0);
        l[nav_line] = c.join(",");
        l
    });
    let clean = sinscal(&[
        "navigate",
        "--plan",
        &plan,
        "--imu",
        &r.p("r/imu.csv"),
        "--out",
        &r.p("clean.csv"),
    ]);
    assert!(clean.status.success());
    let out = sinscal(&[
        "navigate",
        "--plan",
        &plan,
        "--imu",
        &spike,
        "--out",
        &r.p("rej.csv"),
        "--reject-outliers",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains(&format!("1 sample(s) beyond the sensor range replaced by the previous sample's rates, at line {}", nav_line + 1)), "{err}");
    // The navigation differs from the clean one by far less than the
    // spike's 1000 m/s: the replaced sample carries the neighbour's rates,
    // an error of one sample's noise (VRW·√dt ~ 2.5e-6 m/s) and its signal
    // change over 2.5 ms at rest.
    let read = |p: &str| -> Vec<f64> {
        std::fs::read_to_string(r.path(p))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
            .collect()
    };
    let (a, b) = (read("clean.csv"), read("rej.csv"));
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "worst difference {worst} m/s");
}

#[test]
fn outputs_never_destroy_anything() {
    let r = Run::new();
    let plan = r.p("r/plan.toml");
    let imu = r.p("r/imu.csv");
    let keep = std::fs::read(r.path("r/imu.csv")).unwrap();
    // A calibration to apply.
    let c = sinscal(&[
        "calibrate",
        "--plan",
        &plan,
        "--imu",
        &imu,
        "--out",
        &r.p("c"),
    ]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    let cal = r.p("c/calibration.json");
    let cal_text = std::fs::read_to_string(&cal).unwrap();
    // The device node, the FIFO and the symlinks.
    let node = r.path("node");
    let made = Command::new("mknod")
        .arg(&node)
        .args(["c", "1", "3"])
        .status();
    let have_node = made.is_ok_and(|s| s.success());
    let fifo = r.path("fifo");
    let have_fifo = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    std::os::unix::fs::symlink("r/imu.csv", r.path("link-to-input.csv")).unwrap();
    std::os::unix::fs::symlink("nowhere/x.csv", r.path("dangling.csv")).unwrap();
    std::fs::hard_link(r.path("r/imu.csv"), r.path("hard.csv")).unwrap();
    std::fs::create_dir(r.path("adir")).unwrap();
    let mut cases = vec![
        case(
            "navigate --out the input",
            argv(&["navigate", "--plan", &plan, "--imu", &imu, "--out", &imu]),
            1,
            &["is the input log itself", "never replaces an input"],
        ),
        case(
            "navigate --out the input via ./..",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("r/./../r/imu.csv"),
            ]),
            1,
            &["is the input log itself"],
        ),
        case(
            "navigate --out a symlink to the input",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("link-to-input.csv"),
            ]),
            1,
            &["is the input log itself"],
        ),
        case(
            "navigate --out a hard link to the input",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("hard.csv"),
            ]),
            1,
            &["is the input log itself"],
        ),
        case(
            "navigate --out the plan",
            argv(&["navigate", "--plan", &plan, "--imu", &imu, "--out", &plan]),
            1,
            &["is the input plan itself"],
        ),
        case(
            "apply --out the calibration",
            argv(&["apply", "--calibration", &cal, "--imu", &imu, "--out", &cal]),
            1,
            &["is the input calibration file itself"],
        ),
        case(
            "apply --out the log",
            argv(&["apply", "--calibration", &cal, "--imu", &imu, "--out", &imu]),
            1,
            &["is the input log itself"],
        ),
        case(
            "convert --out the input",
            argv(&["convert", "--in", &imu, "--out", &imu]),
            1,
            &["is the input log itself"],
        ),
        case(
            "calibrate --out the folder of an input named calibration.json",
            argv(&[
                "calibrate",
                "--plan",
                &plan,
                "--imu",
                &cal,
                "--out",
                &r.p("c"),
            ]),
            1,
            &["is the input log itself"],
        ),
        case(
            "simulate --out the plan's folder",
            argv(&["simulate", "--plan", &plan, "--out", &r.p("r")]),
            1,
            &["is the input plan itself"],
        ),
        case(
            "navigate --out a folder",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("adir"),
            ]),
            1,
            &["adir: is a folder, which an output never replaces"],
        ),
        case(
            "navigate --out .",
            argv(&["navigate", "--plan", &plan, "--imu", &imu, "--out", "."]),
            1,
            &[".: is a folder"],
        ),
        case(
            "navigate --out a dangling symlink",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("dangling.csv"),
            ]),
            1,
            &["dangling.csv: is a symbolic link to nowhere/x.csv, which does not exist"],
        ),
        case(
            "navigate --out under a file",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p("r/imu.csv/x.csv"),
            ]),
            1,
            &["r/imu.csv: exists and is not a folder"],
        ),
        case(
            "calibrate --out /dev/null/x",
            argv(&[
                "calibrate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                "/dev/null/x",
            ]),
            1,
            &["/dev/null: exists and is not a folder"],
        ),
        case(
            "a file name too long",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &r.p(&"a".repeat(300)),
            ]),
            1,
            &[&"a".repeat(300), "File name too long"],
        ),
        case(
            "apply with s_ax = -1",
            argv(&[
                "apply",
                "--calibration",
                &r.p("bad.json"),
                "--imu",
                &imu,
                "--out",
                &r.p("comp.csv"),
            ]),
            1,
            &[
                "bad.json: 1 estimate(s) beyond 10 prior σ",
                "s_ax = -1e0",
                "--force",
            ],
        ),
        case(
            "apply with a gyro bias in deg/h labelled rad/s",
            argv(&[
                "apply",
                "--calibration",
                &r.p("degh.json"),
                "--imu",
                &imu,
                "--out",
                &r.p("comp.csv"),
            ]),
            1,
            &["b_gx", "times its prior σ"],
        ),
        case(
            "apply --force with s_ax = -1: singular",
            argv(&[
                "apply",
                "--calibration",
                &r.p("bad.json"),
                "--imu",
                &imu,
                "--out",
                &r.p("comp.csv"),
                "--force",
            ]),
            1,
            &[
                "warning: --force",
                "cannot compensate with it",
                "accelerometer compensation matrix",
                "singular",
            ],
        ),
    ];
    if have_node {
        cases.push(case(
            "navigate --out a device node (mknod c 1 3)",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &s(&node),
            ]),
            1,
            &["node: is a character device, which an output never replaces"],
        ));
        cases.push(case(
            "convert --out a device node",
            argv(&["convert", "--in", &imu, "--out", &s(&node)]),
            1,
            &["expected a name ending in .csv or .bin"],
        ));
    } else {
        eprintln!("skipped the device-node cases: mknod is not permitted here");
    }
    if have_fifo {
        cases.push(case(
            "navigate --out a FIFO",
            argv(&[
                "navigate",
                "--plan",
                &plan,
                "--imu",
                &imu,
                "--out",
                &s(&fifo),
            ]),
            1,
            &["fifo: is a FIFO (named pipe)"],
        ));
    } else {
        eprintln!("skipped the FIFO case: no mkfifo here");
    }
    let mut doc: serde_json::Value = serde_json::from_str(&cal_text).unwrap();
    for p in doc["parameters"].as_array_mut().unwrap() {
        if p["name"] == "s_ax" {
            p["estimate"] = (-1.0).into();
        }
    }
    std::fs::write(r.path("bad.json"), doc.to_string()).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&cal_text).unwrap();
    for p in doc["parameters"].as_array_mut().unwrap() {
        if p["name"] == "b_gx" {
            let v = p["estimate"].as_f64().unwrap();
            p["estimate"] = (v.to_degrees() * 3600.0 + 1e-3).into();
        }
    }
    std::fs::write(r.path("degh.json"), doc.to_string()).unwrap();
    check(&cases);
    // Nothing was replaced.
    assert_eq!(std::fs::read(r.path("r/imu.csv")).unwrap(), keep);
    assert_eq!(std::fs::read_to_string(&cal).unwrap(), cal_text);
    if have_node {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&node)
            .unwrap()
            .file_type()
            .is_char_device());
    }
    if have_fifo {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo());
    }
    assert!(!r.path("comp.csv").exists());
    // No temporary file anywhere.
    for d in [r.path(""), r.path("r"), r.path("c")] {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            assert!(!n.starts_with(".sinscal-"), "left behind: {n}");
        }
    }
}

#[test]
fn a_symlink_output_is_written_through() {
    let r = Run::new();
    let plan = r.p("r/plan.toml");
    std::fs::write(r.path("target.csv"), "old").unwrap();
    std::os::unix::fs::symlink("target.csv", r.path("link.csv")).unwrap();
    let out = sinscal(&[
        "navigate",
        "--plan",
        &plan,
        "--imu",
        &r.p("r/imu.csv"),
        "--out",
        &r.p("link.csv"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::symlink_metadata(r.path("link.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    let t = std::fs::read_to_string(r.path("target.csv")).unwrap();
    assert!(t.starts_with("t,op,v_e"), "{t:.40}");
}

#[test]
fn simulate_commits_its_set_as_one_unit() {
    let r = Run::new();
    let before: Vec<Vec<u8>> = ["imu.csv", "truth.json", "plan.toml"]
        .iter()
        .map(|f| std::fs::read(r.path(&format!("r/{f}"))).unwrap())
        .collect();
    // plan.toml turned into a folder: the new log and truth are complete
    // but may not be committed beside the old plan.
    std::fs::rename(r.path("r/plan.toml"), r.path("plan-old.toml")).unwrap();
    std::fs::create_dir(r.path("r/plan.toml")).unwrap();
    let out = sinscal(&[
        "simulate",
        "--plan",
        &r.p("plan-in.toml"),
        "--out",
        &r.p("r"),
        "--seed",
        "99",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan.toml: is a folder"), "{err}");
    assert_eq!(
        std::fs::read(r.path("r/imu.csv")).unwrap(),
        before[0],
        "the log was replaced"
    );
    assert_eq!(
        std::fs::read(r.path("r/truth.json")).unwrap(),
        before[1],
        "the truth was replaced"
    );
    let names: Vec<String> = std::fs::read_dir(r.path("r"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with(".sinscal-")),
        "{names:?}"
    );
    // And a fresh folder is removed again after a failure.
    let out = sinscal(&[
        "simulate",
        "--plan",
        &r.p("plan-in.toml"),
        "--unit",
        "no-such-unit",
        "--out",
        &r.p("new/deeper"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!r.path("new").exists());
}

#[test]
fn stale_temporaries_of_a_killed_run_are_cleaned_up() {
    let r = Run::new();
    // A process that has ended: its pid is free (or reused: then the file
    // stays, which is the safe side; the pid of a child we waited for is
    // not reused this quickly).
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale = r.path(&format!("r/.sinscal-{dead}-AbC123.tmp"));
    std::fs::write(&stale, "partial").unwrap();
    // A live one (this test process) is never touched.
    let live = r.path(&format!("r/.sinscal-{}-XyZ789.tmp", std::process::id()));
    std::fs::write(&live, "in progress").unwrap();
    let out = sinscal(&[
        "navigate",
        "--plan",
        &r.p("r/plan.toml"),
        "--imu",
        &r.p("r/imu.csv"),
        "--out",
        &r.p("r/nav.csv"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!stale.exists(), "the stale temporary file is still there");
    assert!(live.exists(), "a live process's temporary file was removed");
}

#[test]
fn a_commit_journal_is_confined_to_its_folder_and_a_stale_one_is_finished_with_a_warning() {
    let r = Run::new();
    let journal = r.path("r/.sinscal-commit.json");
    let secret = r.path("SECRET.txt");
    std::fs::write(&secret, "not sinscal's").unwrap();
    let analyze = || sinscal(&["analyze", "--plan", &r.p("r/plan.toml")]);
    // A journal of a dead writer (no process has an id this large) naming
    // a file outside the folder: refused, naming it; nothing moves.
    let files = [[s(&secret), r.p("r/stolen.txt")]];
    let text =
        serde_json::json!({"schema": "sinscal-commit", "pid": 4_000_000_000u32, "files": files});
    std::fs::write(&journal, text.to_string()).unwrap();
    let out = analyze();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&s(&journal)) && err.contains(&format!("'{}'", s(&secret))),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&secret).unwrap(), "not sinscal's");
    assert!(!r.path("r/stolen.txt").exists());
    // A journal of a process that runs (pid 1), written longer ago than a
    // commit takes: finished, with a warning naming it.
    std::fs::write(r.path("r/.sinscal-1-x.tmp"), "new notes").unwrap();
    let text = serde_json::json!({
        "schema": "sinscal-commit",
        "pid": 1,
        "written_unix_s": 1_000_000_000u64,
        "files": [[".sinscal-1-x.tmp", "notes.txt"]],
    });
    std::fs::write(&journal, text.to_string()).unwrap();
    let out = analyze();
    assert_ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("warning: {}", s(&journal))), "{err}");
    assert_eq!(
        std::fs::read_to_string(r.path("r/notes.txt")).unwrap(),
        "new notes"
    );
    assert!(!journal.exists());
}

#[test]
fn standard_input_and_pipes_read_the_whole_stream() {
    let r = Run::new();
    let imu = std::fs::read(r.path("r/imu.csv")).unwrap();
    let run_stdin = |args: &[&str]| {
        let mut child = Command::new(BIN)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let data = imu.clone();
        let w = std::thread::spawn(move || {
            use std::io::Write;
            let _ = stdin.write_all(&data);
        });
        let out = child.wait_with_output().unwrap();
        w.join().unwrap();
        out
    };
    let out = run_stdin(&["convert", "--in", "-", "--out", &r.p("from-stdin.bin")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = sinscal(&[
        "convert",
        "--in",
        &r.p("r/imu.csv"),
        "--out",
        &r.p("from-file.bin"),
    ]);
    assert!(file.status.success());
    assert_eq!(
        std::fs::read(r.path("from-stdin.bin")).unwrap(),
        std::fs::read(r.path("from-file.bin")).unwrap()
    );
    let out = run_stdin(&[
        "navigate",
        "--plan",
        &r.p("r/plan.toml"),
        "--imu",
        "-",
        "--out",
        &r.p("nav-stdin.csv"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = sinscal(&[
        "navigate",
        "--plan",
        &r.p("r/plan.toml"),
        "--imu",
        &r.p("r/imu.csv"),
        "--out",
        &r.p("nav-file.csv"),
    ]);
    assert!(file.status.success());
    assert_eq!(
        std::fs::read(r.path("nav-stdin.csv")).unwrap(),
        std::fs::read(r.path("nav-file.csv")).unwrap()
    );
}
