//! The JSON the command line writes is the library's documents
//! (`sinscal::session::documents`): each deserializes into its type and
//! serializes back to the same JSON, and the analysis and noise documents
//! equal the ones the library builds from the same inputs.

use crate::common::*;

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use sinscal::analysis::analyze_sweep;
use sinscal::calibration::CalibrationOptions;
use sinscal::io::{open_log_with, LogOptions};
use sinscal::noise;
use sinscal::plan::Plan;
use sinscal::session::{
    AnalysisDocument, CompareDocument, DesignDocument, DesignSweepDocument, NoiseDocument,
};
use sinscal::UnitSpec;

fn stdout_json(args: &[&str]) -> Value {
    let out = sinscal(args);
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn file_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the command wrote it"))
        .expect("a JSON file")
}

/// `v` read as a `T` and written back is `v`: the type holds every field.
fn round_trip<T: Serialize + DeserializeOwned>(v: &Value) -> T {
    let typed: T = serde_json::from_value(v.clone()).expect("the document's type");
    assert_eq!(&serde_json::to_value(&typed).unwrap(), v);
    typed
}

#[test]
fn analysis_json_is_the_library_document() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = dir.path().join("plan.toml");
    std::fs::write(&plan_path, short_plan("short", 100.0)).unwrap();
    let v = stdout_json(&[
        "analyze",
        "--plan",
        s(&plan_path),
        "--prior",
        "nav",
        "--tau",
        "10,20",
        "--json",
    ]);
    let doc: AnalysisDocument = round_trip(&v);
    let plan = Plan::from_path(&plan_path).unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let runs = analyze_sweep(&plan, &unit, &opts, &[Some(10.0), Some(20.0)]).unwrap();
    assert_eq!(doc, AnalysisDocument::new(&plan, &runs));
}

#[test]
fn noise_json_is_the_library_document() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan("short", 100.0), "nav", "3");
    let (imu, plan_path) = (run.join("imu.csv"), run.join("plan.toml"));
    let out = dir.path().join("noise");
    let v = stdout_json(&[
        "noise",
        "--imu",
        s(&imu),
        "--plan",
        s(&plan_path),
        "--out",
        s(&out),
        "--json",
    ]);
    let doc: NoiseDocument = round_trip(&v);
    assert_eq!(file_json(&out.join("noise.json")), v);
    assert_eq!(
        std::fs::read_to_string(out.join("noise-unit.toml")).unwrap(),
        doc.unit_fragment
    );
    let plan = Plan::from_path(&plan_path).unwrap();
    let (segments, opts) = noise::plan_rests(&plan, 1);
    let (samples, _) = open_log_with(&imu, &LogOptions::with_nominal_dt(opts.nominal_dt)).unwrap();
    let report = noise::analyse(samples, s(&imu), Some(&segments), &opts).unwrap();
    assert_eq!(
        doc,
        NoiseDocument::new(&report, s(&imu), Some(plan.vibration_sigma))
    );
}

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

#[test]
fn design_and_sweep_json_are_the_library_documents() {
    let dir = tempfile::tempdir().unwrap();
    let bench = dir.path().join("bench.toml");
    std::fs::write(&bench, SMALL_BENCH).unwrap();
    let out = dir.path().join("sweep");
    assert_ok(&sinscal(&[
        "design",
        "--unit",
        "nav",
        "--bench",
        s(&bench),
        "--budget-s",
        "2500,3000",
        "--exclude",
        "s_a",
        "--max-vs-default",
        "0",
        "--out",
        s(&out),
    ]));
    let sweep: DesignSweepDocument = round_trip(&file_json(&out.join("sweep.json")));
    assert_eq!(sweep.budgets.len(), 2);
    for b in &sweep.budgets {
        let plan = out.join(&b.plan);
        let design: DesignDocument = round_trip(&file_json(&plan.with_file_name("design.json")));
        assert_eq!(design.budget_s, b.budget_s);
        assert_eq!(design.objective_value, b.objective_value);
        assert!(plan.is_file());
    }
}

#[test]
fn compare_json_is_the_library_document() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/default.toml"),
    )
    .unwrap()
    .replace("sample_rate_hz = 400.0", "sample_rate_hz = 50.0")
    .replace("align_s = 300.0", "align_s = 60.0");
    let plan = dir.path().join("plan.toml");
    std::fs::write(&plan, text).unwrap();
    let out = dir.path().join("cmp");
    assert_ok(&sinscal(&[
        "compare",
        "--plan",
        s(&plan),
        "--runs",
        "2",
        "--tau",
        "10,20",
        "--out",
        s(&out),
    ]));
    let doc: CompareDocument = round_trip(&file_json(&out.join("compare.json")));
    assert_eq!((doc.runs, doc.taus.as_slice()), (2, &[10.0, 20.0][..]));
    assert_eq!(doc.tool, sinscal::TOOL);
}
