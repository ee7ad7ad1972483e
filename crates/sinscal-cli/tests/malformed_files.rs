//! Bad input everywhere: malformed calibration files given to `apply`
//! (table-driven, each with the message it must produce), fuzzing of the
//! TOML readers (plans, unit files) with no panic, and a `calibrate` that
//! fails midway leaving no calibration file and not touching a good one.

use crate::common::*;

use std::path::Path;

use proptest::prelude::*;
use sinscal::imu::{Param, UnitSpec};
use sinscal::plan::Plan;

fn good_calibration() -> serde_json::Value {
    serde_json::json!({
        "schema": "sinscal-calibration",
        "schema_version": 1,
        "parameters": Param::BASE.iter().map(|p| serde_json::json!({"name": p.name(), "unit": p.unit(), "estimate": 0.0, "sigma": 1.0})).collect::<Vec<_>>(),
    })
}

fn tiny_log(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("imu.csv");
    let mut text = String::from("t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z\n");
    for i in 1..=10 {
        text.push_str(&format!("{},0,0,0,0,0,0.0245\n", i as f64 * 0.0025));
    }
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn malformed_calibration_files_are_rejected_with_a_clear_message() {
    type Edit = fn(&mut serde_json::Value);
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "wrong schema",
            |v| v["schema"] = "other".into(),
            &["schema", "sinscal-calibration"],
        ),
        (
            "missing schema",
            |v| drop(v.as_object_mut().unwrap().remove("schema")),
            &["schema", "missing"],
        ),
        (
            "future version",
            |v| v["schema_version"] = 2.into(),
            &["schema_version", "expected 1"],
        ),
        (
            "parameters not an array",
            |v| v["parameters"] = 3.into(),
            &["parameters", "array"],
        ),
        (
            "a parameter missing",
            |v| drop(v["parameters"].as_array_mut().unwrap().pop()),
            &["gamma_g_zy"],
        ),
        (
            "unknown parameter",
            |v| v["parameters"][0]["name"] = "b_qx".into(),
            &["b_qx"],
        ),
        (
            "duplicate parameter",
            |v| v["parameters"][1]["name"] = "b_ax".into(),
            &["b_ax"],
        ),
        (
            "estimate a string",
            |v| v["parameters"][3]["estimate"] = "1e-4".into(),
            &["s_ax", "estimate"],
        ),
        (
            "wrong unit",
            |v| v["parameters"][15]["unit"] = "deg/h".into(),
            &["b_gx", "unit"],
        ),
        (
            "estimate missing",
            |v| {
                drop(
                    v["parameters"][2]
                        .as_object_mut()
                        .unwrap()
                        .remove("estimate"),
                )
            },
            &["b_az", "estimate"],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let log = tiny_log(dir.path());
    let out = dir.path().join("out.csv");
    for (what, edit, expect) in cases {
        let mut doc = good_calibration();
        edit(&mut doc);
        let cal = dir.path().join("cal.json");
        std::fs::write(&cal, serde_json::to_string(&doc).unwrap()).unwrap();
        let o = sinscal_apply(&cal, &log, &[], &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert!(
            err.contains("cal.json"),
            "{what}: message does not name the file: {err}"
        );
        for e in expect {
            assert!(err.contains(e), "{what}: message lacks '{e}': {err}");
        }
        assert!(!out.exists(), "{what}: partial output left behind");
    }
    // Not JSON at all: the parser's line and column.
    let cal = dir.path().join("cal.json");
    std::fs::write(&cal, "{\n \"schema\": \"sinscal-calibration\",\n oops }").unwrap();
    let o = sinscal_apply(&cal, &log, &[], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("cal.json") && err.contains("line 3"), "{err}");
}

#[test]
fn failed_calibrate_leaves_no_file_and_keeps_a_good_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let good = out.join("calibration.json");
    std::fs::write(&good, "previous good calibration").unwrap();
    // A log that stops in the middle of the first operation.
    let log = tiny_log(dir.path());
    let o = sinscal(&[
        "calibrate",
        "--imu",
        log.to_str().unwrap(),
        "--plan",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../plans/default.toml"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&good).unwrap(),
        "previous good calibration"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Arbitrary text (and arbitrary bytes made text) never panics the
    /// plan or unit-file readers; they return Ok or an error that names
    /// the file.
    #[test]
    fn toml_readers_never_panic(text in ".{0,400}") {
        if let Err(e) = Plan::from_toml_str(&text, "fuzz.toml") {
            prop_assert!(e.to_string().starts_with("fuzz.toml: "), "{}", e);
        }
        if let Err(e) = UnitSpec::from_toml_str(&text, "fuzz.toml") {
            prop_assert!(e.to_string().starts_with("fuzz.toml: "), "{}", e);
        }
    }

    /// Mutations of the default plan: plausible TOML with wrong values.
    #[test]
    fn mutated_default_plan_never_panics(pos in 0usize..3000, byte in any::<u8>()) {
        let mut text = sinscal::plan::DEFAULT_PLAN_TOML.as_bytes().to_vec();
        let i = pos % text.len();
        text[i] = byte;
        let text = String::from_utf8_lossy(&text);
        if let Err(e) = Plan::from_toml_str(&text, "fuzz.toml") {
            prop_assert!(e.to_string().starts_with("fuzz.toml: "), "{}", e);
        }
    }
}
