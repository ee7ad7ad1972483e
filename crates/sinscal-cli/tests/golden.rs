//! Golden numbers: fixed seeds on the default and the 19-position plans,
//! run through the binary, and every number of the outputs (calibration.json
//! of both algorithms, the export, the analysis, the noise fit, the printed
//! tables, a thinned navigation output) compared with the files committed
//! in `tests/golden/` within 1e-12 relative.
//!
//! This is a guard, not a validation: it proves that a change of structure
//! changes no number the tool gives. Validation against physics lives in
//! the library's tests. When a change is meant to move numbers, regenerate
//! the files on purpose and say why in the commit:
//!
//! ```sh
//! SINSCAL_BLESS=1 cargo test --release -p sinscal-cli --test tests golden::
//! ```

use crate::common::*;

use std::path::{Path, PathBuf};

use serde_json::Value;

/// Relative tolerance of a number against its golden value: a pure move
/// of code changes nothing, so this only admits the last bits of
/// reassociated sums (1e-12 is ~4500 ulp).
const REL_TOL: f64 = 1e-12;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn blessing() -> bool {
    std::env::var_os("SINSCAL_BLESS").is_some_and(|v| v == "1")
}

/// Runs `sinscal` with the words of `args` in `dir` and returns its
/// standard output with the folder's path replaced by `<dir>`, so that the
/// text does not depend on where the test runs.
fn run_in(dir: &Path, args: &str) -> String {
    let args: Vec<&str> = args.split_whitespace().collect();
    let out = std::process::Command::new(BIN)
        .args(&args)
        .current_dir(dir)
        .output()
        .expect("the sinscal binary runs");
    assert!(
        out.status.success(),
        "sinscal {args:?} failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("UTF-8 output");
    text.replace(s(dir), "<dir>")
}

/// Every 200th data row of a navigation CSV (and its header): the golden
/// file stays small while every operation keeps rows.
fn thinned_csv(path: &Path) -> String {
    let text = std::fs::read_to_string(path).expect("read the CSV");
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 || (i - 1) % 200 == 0 {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// Whether `a` matches the golden `b` within [`REL_TOL`].
fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= REL_TOL * a.abs().max(b.abs())
}

/// Differences between JSON values, by path.
fn diff_json(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if !close(x, y) {
                out.push(format!("{path}: {x:e} vs golden {y:e}"));
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                diff_json(&format!("{path}[{i}]"), u, v, out);
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in y {
                match x.get(k) {
                    Some(u) => diff_json(&format!("{path}.{k}"), u, v, out),
                    None => out.push(format!("{path}.{k}: missing")),
                }
            }
            for k in x.keys().filter(|k| !y.contains_key(*k)) {
                out.push(format!("{path}.{k}: not in the golden file"));
            }
        }
        _ if a == b => {}
        _ => out.push(format!("{path}: {a} vs golden {b}")),
    }
}

/// Differences between two texts: lines compared cell by cell (split at
/// commas and white space), numbers within [`REL_TOL`], other cells equal.
fn diff_text(a: &str, b: &str, out: &mut Vec<String>) {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    if la.len() != lb.len() {
        out.push(format!("{} lines vs golden {}", la.len(), lb.len()));
    }
    for (n, (x, y)) in la.iter().zip(&lb).enumerate() {
        let split = |l: &str| -> Vec<String> {
            l.split(|c: char| c == ',' || c.is_whitespace())
                .filter(|c| !c.is_empty())
                .map(str::to_owned)
                .collect()
        };
        let (cx, cy) = (split(x), split(y));
        let same = cx.len() == cy.len()
            && cx
                .iter()
                .zip(&cy)
                .all(|(u, v)| match (u.parse::<f64>(), v.parse::<f64>()) {
                    (Ok(p), Ok(q)) => close(p, q),
                    _ => u == v,
                });
        if !same {
            out.push(format!("line {}: {x:?}\n   golden: {y:?}", n + 1));
        }
    }
}

/// Compares (or, when blessing, writes) one output against its golden file.
fn check(name: &str, actual: &str, failures: &mut Vec<String>) {
    let path = golden_dir().join(name);
    if blessing() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; regenerate with SINSCAL_BLESS=1", path.display()));
    let mut diffs = Vec::new();
    if name.ends_with(".json") {
        let a: Value = serde_json::from_str(actual).expect("the output is JSON");
        let b: Value = serde_json::from_str(&golden).expect("the golden file is JSON");
        diff_json("", &a, &b, &mut diffs);
    } else {
        diff_text(actual, &golden, &mut diffs);
    }
    if !diffs.is_empty() {
        let shown: Vec<_> = diffs.iter().take(12).cloned().collect();
        failures.push(format!(
            "{name}: {} difference(s):\n  {}",
            diffs.len(),
            shown.join("\n  ")
        ));
    }
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).expect("the command wrote its output")
}

fn finish(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "outputs differ from tests/golden (if meant, regenerate with SINSCAL_BLESS=1 and say why):\n{}",
        failures.join("\n")
    );
}

/// The default plan (14 operations, 400 Hz), the navigation-grade unit,
/// seed 7: the telescopic filter, the original algorithm, the export, the
/// navigation output and the analysis.
#[test]
fn default_plan_numbers_are_unchanged() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut failures = Vec::new();
    let mut check = |name: &str, text: &str| check(name, text, &mut failures);
    run_in(dir, "simulate --unit nav --seed 7 --out run");
    let log = "--plan run/plan.toml --imu run/imu.csv";
    let table = run_in(dir, &format!("calibrate {log} --out kf"));
    check("default-nav-7.calibrate.txt", &table);
    check(
        "default-nav-7.calibration.json",
        &read(dir, "kf/calibration.json"),
    );
    run_in(
        dir,
        &format!("calibrate --algorithm original {log} --out original"),
    );
    check(
        "default-nav-7.original.json",
        &read(dir, "original/calibration.json"),
    );
    run_in(
        dir,
        "export --calibration kf/calibration.json --out kf/compensation.json",
    );
    check(
        "default-nav-7.compensation.json",
        &read(dir, "kf/compensation.json"),
    );
    run_in(dir, &format!("navigate {log} --out nav.csv"));
    check("default-nav-7.nav.csv", &thinned_csv(&dir.join("nav.csv")));
    let analysis = run_in(dir, "analyze --prior nav --tau 30,120,600,1800 --json");
    check("default-nav.analyze.json", &analysis);
    finish(failures);
}

/// The 19-position plan (one operation, 18 body-axis turns, 100 Hz): the
/// 31-term unit, seed 12, and the MEMS unit (iterated linearization), seed
/// 22; the analysis and the noise fit of the rests.
#[test]
fn multiposition_plan_numbers_are_unchanged() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    std::fs::copy(shipped, dir.join("multiposition-19.toml")).unwrap();
    let mut failures = Vec::new();
    let mut check = |name: &str, text: &str| check(name, text, &mut failures);
    for (unit, seed) in [("nav-31", "12"), ("mems", "22")] {
        let run = format!("run-{unit}");
        let stem = format!("multiposition-{unit}-{seed}");
        run_in(
            dir,
            &format!(
                "simulate --plan multiposition-19.toml --unit {unit} --seed {seed} --out {run}"
            ),
        );
        let log = format!("--plan {run}/plan.toml --imu {run}/imu.csv");
        let table = run_in(dir, &format!("calibrate {log} --prior {unit} --out {run}"));
        check(&format!("{stem}.calibrate.txt"), &table);
        let calibration = read(dir, &format!("{run}/calibration.json"));
        check(&format!("{stem}.calibration.json"), &calibration);
    }
    let log = "--plan run-nav-31/plan.toml --imu run-nav-31/imu.csv";
    let noise = run_in(dir, &format!("noise {log} --out noise --json"));
    check("multiposition-nav-31-12.noise.json", &noise);
    let analysis = run_in(
        dir,
        "analyze --plan multiposition-19.toml --prior nav-31 --json",
    );
    check("multiposition-nav-31.analyze.json", &analysis);
    finish(failures);
}
