//! `compare --model`: the per-run model (default) and the nominal one on the
//! same runs.

use crate::common::*;

/// The default plan at 50 Hz with 60 s alignments (a run in a fraction of
/// a second), written into `dir`.
fn reduced_plan(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/default.toml"),
    )
    .unwrap();
    let reduced = text
        .replace("sample_rate_hz = 400.0", "sample_rate_hz = 50.0")
        .replace("align_s = 300.0", "align_s = 60.0");
    assert_ne!(reduced, text, "the default plan changed");
    let plan = dir.join("plan.toml");
    std::fs::write(&plan, reduced).unwrap();
    plan
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn both_models_run_the_same_study_and_say_which() {
    let dir = tempfile::tempdir().unwrap();
    let plan = reduced_plan(dir.path());
    let run = |model: Option<&str>, out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "compare",
            "--plan",
            plan.to_str().unwrap(),
            "--runs",
            "3",
            "--tau",
            "10,20",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        let r = sinscal(&args);
        let stdout = String::from_utf8_lossy(&r.stdout).to_string();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (stdout, json(&out.join("compare.json")))
    };
    let (text_default, default) = run(None, "default");
    let (text_per_run, per_run) = run(Some("per-run"), "per-run");
    let (text_nominal, nominal) = run(Some("nominal"), "nominal");
    assert!(text_default.contains("(per-run model)"), "{text_default}");
    assert!(text_per_run.contains("(per-run model)"), "{text_per_run}");
    assert!(text_nominal.contains("(nominal model)"), "{text_nominal}");
    assert!(text_nominal.contains("nominal model: "), "{text_nominal}");
    assert!(!text_per_run.contains("nominal model: "), "{text_per_run}");
    let check = nominal["nominal_check"]["rms_sigma"].as_f64().unwrap();
    assert!(check < 0.5, "{check}");
    assert!(default["nominal_check"].is_null());
    assert_eq!(default["model"], "per-run");
    assert_eq!(nominal["model"], "nominal");
    assert_eq!(
        default["rows"], per_run["rows"],
        "the default is the per-run model"
    );
    let rows = |v: &serde_json::Value| v["rows"].as_array().unwrap().clone();
    let (a, b) = (rows(&per_run), rows(&nominal));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x["name"], y["name"]);
        // σ does not depend on the data; the two models' differ by their
        // linearization point only (second order: 2e-4 on the default plan).
        let (sa, sb) = (
            x["kf_sigma_rel"].as_f64().unwrap(),
            y["kf_sigma_rel"].as_f64().unwrap(),
        );
        assert!(
            (sa / sb - 1.0).abs() < 1e-2,
            "{}: σ {sa} vs {sb}",
            x["name"]
        );
        // The original algorithm does not use the filter's model.
        assert_eq!(x["original_rms_rel"], y["original_rms_rel"]);
    }
}

#[test]
fn an_unknown_model_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let r = sinscal(&[
        "compare",
        "--runs",
        "2",
        "--model",
        "exact",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("per-run") && err.contains("nominal"), "{err}");
    assert!(!out.exists());
}

#[test]
fn the_nominal_model_is_refused_where_its_second_order_terms_are_large() {
    // MEMS errors are large enough that the model's dependence on them is
    // not an approximation any more (1.5 σ RMS measured): refused, and the
    // message says what to do.
    let dir = tempfile::tempdir().unwrap();
    let plan = reduced_plan(dir.path());
    let out = dir.path().join("cmp");
    let r = sinscal(&[
        "compare",
        "--plan",
        plan.to_str().unwrap(),
        "--unit",
        "mems",
        "--runs",
        "2",
        "--tau",
        "20",
        "--model",
        "nominal",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("the nominal model does not hold"), "{err}");
    assert!(err.contains("--model per-run"), "{err}");
    assert!(!out.exists());
}
