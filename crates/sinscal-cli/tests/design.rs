//! `sinscal design` through the binary: the written plan is a normal plan
//! that `analyze` reads and agrees with; refusals exit non-zero, name the
//! cause and write no plan.

use crate::common::*;

use std::path::Path;

/// Today's bench with one turn angle and fixed alignment and rest (few
/// candidates, about a second).
const SMALL_BENCH: &str = r#"name = "small"
[axes]
bench = ["U", "E", "N"]
max_rate_deg_s = 30.0
max_accel_deg_s2 = 100.0
angles_deg = [180.0]

[timing]
gap_s = 60.0
remount_s = 300.0
align_min_s = 60.0
align_max_s = 60.0
rest_min_s = 120.0
rest_max_s = 120.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// design.json's σ for the designed plan equals `analyze --plan` on the
/// written plan.toml (both exact analyses of the same file; 1e-9 is the
/// JSON round trip of the numbers), the budget holds, and the remount
/// time shows in the plan's start times.
#[test]
fn designed_plan_is_a_normal_plan_that_analyze_confirms() {
    let dir = tempfile::tempdir().unwrap();
    let bench = write(dir.path(), "bench.toml", SMALL_BENCH);
    let out = dir.path().join("des");
    let o = sinscal(&[
        "design",
        "--unit",
        "nav",
        "--bench",
        &bench,
        "--budget-s",
        "2500",
        "--exclude",
        "s_a",
        "--max-vs-default",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let design: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("design.json")).unwrap()).unwrap();
    assert_eq!(design["objective"], "worst");
    assert_eq!(design["budget_s"], 2500.0);
    assert!(design["plan_duration_s"].as_f64().unwrap() <= 2500.0);
    assert!(out.join("report.md").exists() && out.join("design.svg").exists());
    let plan = out.join("plan.toml");
    let text = std::fs::read_to_string(&plan).unwrap();
    assert!(
        text.contains("start_s"),
        "remount_s ≠ gap_s needs start times"
    );
    let a = sinscal(&[
        "analyze",
        "--plan",
        plan.to_str().unwrap(),
        "--unit",
        "nav",
        "--json",
    ]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let analysis: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let rows = analysis["runs"][0]["parameters"].as_array().unwrap();
    let params = design["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 27);
    for p in params {
        for key in [
            "name",
            "prior_sigma",
            "posterior_sigma",
            "default_plan_sigma",
        ] {
            assert!(!p[key].is_null(), "{key} missing");
        }
        let r = rows.iter().find(|r| r["name"] == p["name"]).unwrap();
        let (a, b) = (
            r["posterior_sigma"].as_f64().unwrap(),
            p["posterior_sigma"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * a, "{}: {a} vs {b}", p["name"]);
    }
}

#[test]
fn budget_sweep_writes_the_curve() {
    let dir = tempfile::tempdir().unwrap();
    let bench = write(dir.path(), "bench.toml", SMALL_BENCH);
    let out = dir.path().join("sweep");
    let o = sinscal(&[
        "design",
        "--bench",
        &bench,
        "--budget-s",
        "1500,3000",
        "--exclude",
        "s_a",
        "--max-vs-default",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let b = sweep["budgets"].as_array().unwrap();
    assert_eq!(b.len(), 2);
    // More time cannot hurt: the larger budget's search space contains the
    // smaller one's plan.
    assert!(b[1]["objective_value"].as_f64() <= b[0]["objective_value"].as_f64());
    assert!(out.join("budget-1500/plan.toml").exists());
    assert!(out.join("budget-3000/plan.toml").exists());
    assert!(out.join("sweep.svg").exists());
}

#[test]
fn refusals_write_no_plan() {
    let dir = tempfile::tempdir().unwrap();
    let bench = write(dir.path(), "bench.toml", SMALL_BENCH);
    let out = dir.path().join("small-budget");
    let o = sinscal(&[
        "design",
        "--bench",
        &bench,
        "--budget-s",
        "100",
        "--exclude",
        "s_a",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("too small"), "{err}");
    assert!(!out.join("plan.toml").exists());

    let single = write(
        dir.path(),
        "single.toml",
        &SMALL_BENCH
            .replace(r#"bench = ["U", "E", "N"]"#, r#"bench = ["U"]"#)
            .replace(
                "[timing]",
                "[mounting]\nup = [\"+z\"]\ntilt_axes = []\ntilt_max_deg = 0.0\ntilt_step_deg = 0.0\n\n[timing]",
            ),
    );
    let out = dir.path().join("single");
    let o = sinscal(&["design", "--bench", &single, "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("b_az") && err.contains("--exclude"), "{err}");
    assert!(!out.join("plan.toml").exists());

    let bad = write(
        dir.path(),
        "bad.toml",
        &SMALL_BENCH.replace("align_min_s = 60.0", "align_min_s = 90.0"),
    );
    let o = sinscal(&["design", "--bench", &bad, "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("timing.align_min_s"), "{err}");
}
