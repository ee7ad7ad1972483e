//! The extended error model on the command line (docs/model.md §2b):
//! `simulate`/`calibrate`/`analyze` with the `nav-31`/`nav-46` presets,
//! calibration.json with 31 parameters, `apply` of a 46-parameter file,
//! and a unit file with an unknown term.

use crate::common::{
    assert_ok, s, short_plan, simulate_plan, sinscal, sinscal_apply, sinscal_on_run,
};
use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, Param, ParamVector, UnitSpec};
use sinscal::io::{open_log, ImuSample};

fn read_all(path: &std::path::Path) -> Vec<ImuSample> {
    // The short plan's 100 Hz: the interval of the first sample.
    open_log(path, Some(0.01))
        .unwrap()
        .map(|r| r.unwrap())
        .collect::<Vec<_>>()
}

#[test]
fn simulate_and_calibrate_with_31_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan("short", 100.0), "nav-31", "3");
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("truth.json")).unwrap()).unwrap();
    let names: Vec<&str> = truth["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 31);
    assert_eq!(&names[27..], ["k2_x", "k2_y", "k2_z", "tau_ga"]);
    let out = dir.path().join("cal");
    let r = sinscal_on_run("calibrate", &run, &["--prior", "nav-31"], &out);
    assert_ok(&r);
    let table = String::from_utf8_lossy(&r.stdout);
    assert!(
        table.contains("tau_ga") && table.contains("ug/g^2") && table.contains("ms"),
        "{table}"
    );
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap())
            .unwrap();
    let params = cal["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 31);
    assert_eq!(params[30]["name"], "tau_ga");
    assert_eq!(params[30]["unit"], "s");
    assert_eq!(cal["correlation"].as_array().unwrap().len(), 31);
    // The file reads back with its term set.
    let f =
        sinscal::calibration::file::CalibrationFile::read(&out.join("calibration.json")).unwrap();
    assert_eq!(f.terms().n_params(), 31);
}

#[test]
fn analyze_lists_the_46_and_names_the_weakest_combinations() {
    let r = sinscal(&["analyze", "--prior", "nav-46", "--json"]);
    assert_ok(&r);
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let rows = doc["runs"][0]["parameters"].as_array().unwrap();
    // 46 parameters and δg.
    assert_eq!(rows.len(), 47);
    assert_eq!(rows[45]["name"], "gs_zz");
    assert_eq!(rows[46]["name"], "dg");
    assert!(!doc["runs"][0]["weakest"].as_array().unwrap().is_empty());
}

#[test]
fn apply_compensates_every_term_of_a_46_parameter_file() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.toml");
    std::fs::write(&plan, short_plan("short", 100.0)).unwrap();
    // A unit with every extended term at 3σ (truth written in the file).
    let nav46 = UnitSpec::preset("nav-46").unwrap();
    let mut unit_toml = String::from(
        "preset = \"ideal\"\nterms = [\"k2\", \"tau_ga\", \"as\", \"asg\", \"gs\"]\n[truth]\n",
    );
    let p = ParamVector::from_fn(|i, _| {
        3.0 * nav46.prior_sigma[i] * if i % 2 == 0 { 1.0 } else { -1.0 }
    });
    for q in Param::ALL {
        unit_toml.push_str(&format!("{} = {:e}\n", q.name(), p[q.index()]));
    }
    let unit_file = dir.path().join("unit.toml");
    std::fs::write(&unit_file, unit_toml).unwrap();
    let run = dir.path().join("run");
    assert_ok(&sinscal(&[
        "simulate",
        "--plan",
        s(&plan),
        "--unit",
        s(&unit_file),
        "--seed",
        "1",
        "--out",
        s(&run),
    ]));
    // The truth as a calibration file (every parameter, nav-46 priors).
    let params: Vec<_> = Param::ALL
        .iter()
        .map(|q| {
            serde_json::json!({"name": q.name(), "unit": q.unit(), "estimate": p[q.index()],
                               "sigma": 1e-12, "prior_sigma": nav46.prior_sigma[q.index()]})
        })
        .collect();
    let text = serde_json::json!({"schema": "sinscal-calibration", "schema_version": 1, "parameters": params}).to_string();
    let cal = dir.path().join("calibration.json");
    std::fs::write(&cal, &text).unwrap();
    let out = dir.path().join("compensated.csv");
    assert_ok(&sinscal_apply(
        &cal,
        &run.join("imu.csv"),
        &["--sample-rate-hz", "100"],
        &out,
    ));
    // Exactly what the library's compensator computes with the estimates
    // as read back from the JSON text.
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let read_back = ParamVector::from_fn(|i, _| doc["parameters"][i]["estimate"].as_f64().unwrap());
    let input = read_all(&run.join("imu.csv"));
    let mut comp = Compensator::new(InstrumentErrors::new(read_back));
    let expected: Vec<ImuSample> = input.iter().map(|x| comp.apply(x)).collect();
    let got = read_all(&out);
    assert_eq!(got.len(), expected.len());
    let differ = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
    // Exact: CSV cells are the shortest decimals that read back the same.
    assert_eq!(differ, 0, "{differ} of {} samples differ", got.len());
    // And it is the error-free unit's log: at rest in the first alignment
    // the compensated Δv is gravity along the body z axis to the CSV's
    // rounding (17 significant digits), while the raw one carries the
    // 3σ quadratic term, 3·10 µg/g²·g² ≈ 3e-4 m/s², and more.
    let first = &got[10];
    let raw = &input[10];
    let f = first.dv / first.dt;
    let f_raw = raw.dv / raw.dt;
    let ideal_dir = f.normalize();
    let raw_off = (f_raw - f).norm();
    assert!(raw_off > 1e-4, "raw differs by {raw_off:e} only");
    // Horizontal body components of an aligned z-up unit are zero in truth.
    assert!(
        ideal_dir.x.abs() < 1e-12 && ideal_dir.y.abs() < 1e-12,
        "{ideal_dir:?}"
    );
}

#[test]
fn a_unit_file_with_an_unknown_term_is_refused_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let unit_file = dir.path().join("my-unit.toml");
    std::fs::write(&unit_file, "terms = [\"k2\", \"tau\"]\n").unwrap();
    let r = sinscal(&[
        "simulate",
        "--unit",
        s(&unit_file),
        "--out",
        s(&dir.path().join("o")),
    ]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("my-unit.toml") && e.contains("terms[1]") && e.contains("'tau'"),
        "{e}"
    );
}
