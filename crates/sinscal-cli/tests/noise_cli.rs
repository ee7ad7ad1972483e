//! `sinscal noise` end to end: JSON shape, output folder, the unit-file
//! fragment read back by `simulate --unit` and `calibrate --prior`, the
//! `--plan` path, bad input, and the noise check of `calibrate`.

use crate::common::*;

use std::path::Path;
use std::process::Output;

use serde_json::Value;

/// Two short operations (alignment 60 s, rest after the turn 20 s).
const SHORT_PLAN: &str = r#"name = "noise-short"

[bench]
sample_rate_hz = 400.0
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 60.0
nav_s = 20.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }

[[operation]]
orientation = "E=+y N=+z U=+x"
turn = { axis = "E", angle_deg = 90.0 }
"#;

/// One operation at rest for 600 s (a static log).
const STATIC_PLAN: &str = r#"name = "static"

[[operation]]
orientation = "E=+x N=+y U=+z"
align_s = 600.0
nav_s = 1.0
turn = { axis = "U", angle_deg = 0.0 }
"#;

/// One operation: 60 s at rest, a 90° turn, 30 s at rest; no gaps.
const ONE_TURN: &str = r#"name = "one-turn"

[[operation]]
orientation = "E=+x N=+y U=+z"
align_s = 60.0
nav_s = 30.0
turn = { axis = "U", angle_deg = 90.0 }
"#;

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn simulate(dir: &Path, plan_text: &str, unit: &str, seed: &str) -> std::path::PathBuf {
    let plan = dir.join("in-plan.toml");
    std::fs::write(&plan, plan_text).unwrap();
    let out = dir.join("run");
    ok(&sinscal(&[
        "simulate",
        "--plan",
        plan.to_str().unwrap(),
        "--unit",
        unit,
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ]));
    out
}

#[test]
fn static_log_json_shape_fragment_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate(dir.path(), STATIC_PLAN, "nav", "5");
    let imu = run.join("imu.csv");
    let out_dir = dir.path().join("noise");
    let out = sinscal(&[
        "noise",
        "--imu",
        imu.to_str().unwrap(),
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    ok(&out);
    let doc: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let sensors = doc["sensors"].as_array().expect("sensors");
    let names: Vec<&str> = sensors
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
    );
    for s in sensors {
        let gyro = s["name"].as_str().unwrap().starts_with("gyro");
        assert_eq!(s["unit"], if gyro { "rad/s" } else { "m/s^2" });
        let n = s["tau"].as_array().unwrap().len();
        assert!(n >= 6);
        for key in ["adev", "adev_lo", "adev_hi"] {
            assert_eq!(s[key].as_array().unwrap().len(), n, "{key}");
        }
        for (j, a) in s["adev"].as_array().unwrap().iter().enumerate() {
            let (lo, hi) = (
                s["adev_lo"][j].as_f64().unwrap(),
                s["adev_hi"][j].as_f64().unwrap(),
            );
            let a = a.as_f64().unwrap();
            assert!(lo <= a && a <= hi, "{}: interval {lo} {a} {hi}", s["name"]);
        }
        for key in ["white", "bias_instability", "random_walk", "quantization"] {
            let t = &s["fit"]["terms"][key];
            assert!(
                t["value"].is_number() && t["sigma"].is_number(),
                "{key}: {t}"
            );
            assert!(t["unit"].is_string());
        }
        assert_eq!(
            s["fit"]["terms"]["white"]["unit"],
            if gyro { "rad/sqrt(s)" } else { "m/s/sqrt(s)" }
        );
        // The simulated unit's white noise (nav preset: ARW 0.003 °/√h,
        // VRW 5e-5 m/s/√s) lies in the 95 % interval value ± 2σ; 12 such
        // intervals in one run: a wrong scale (e.g. √h vs √s) misses by far.
        let truth = if gyro {
            0.003f64.to_radians() / 60.0
        } else {
            5e-5
        };
        let w = &s["fit"]["terms"]["white"];
        let (v, sg) = (w["value"].as_f64().unwrap(), w["sigma"].as_f64().unwrap());
        assert!(
            (v - truth).abs() <= 2.0 * sg,
            "{}: white {v} ± {sg} vs {truth}",
            s["name"]
        );
    }
    for f in [
        "noise.json",
        "noise-unit.toml",
        "allan-gyro.svg",
        "allan-accel.svg",
    ] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let svg = std::fs::read_to_string(out_dir.join("allan-gyro.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("gyro_z"));
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("noise.json")).unwrap())
            .unwrap();
    assert_eq!(written["sensors"], doc["sensors"]);

    // The fragment drives the simulator and the calibration.
    let fragment = out_dir.join("noise-unit.toml");
    let text = std::fs::read_to_string(&fragment).unwrap();
    assert!(text.contains("[noise]") && text.contains("arw =") && text.contains("vrw ="));
    // Without the bench's vibration the white phase noise of the horizontal
    // accelerometers (the bench's σ_v = 1e-4 m/s: √(2/3)·σ_v = 8.2e-5 m/s)
    // stays in accel_quantization, and the fragment says it may be the
    // bench's. With the plan (its bench σ_v) it is removed: the nav unit
    // has no quantization, so what is left is below 3e-5 m/s (a spurious
    // 95 % detection of nothing is about √(2σ_c) ≈ 1.6e-5).
    let q = |t: &str| {
        sinscal::imu::UnitSpec::from_toml_str(t, "f")
            .unwrap()
            .noise_terms
            .accel_quantization
    };
    assert!(q(&text) > 7e-5, "{text}");
    assert!(text.contains("not separable"), "{text}");
    let with_plan = dir.path().join("noise-plan");
    let out = sinscal(&[
        "noise",
        "--imu",
        imu.to_str().unwrap(),
        "--plan",
        run.join("plan.toml").to_str().unwrap(),
        "--json",
        "--out",
        with_plan.to_str().unwrap(),
    ]);
    ok(&out);
    let doc2: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc2["vibration_sigma_m_s"], 1e-4);
    assert!(doc2["sensors"][3]["sensor_quantization"]["value"].is_number());
    let text2 = std::fs::read_to_string(with_plan.join("noise-unit.toml")).unwrap();
    assert!(q(&text2) < 3e-5, "{text2}");
    assert!(text2.contains("vibration_sigma_m_s"), "{text2}");
    // The fragment measured with the plan (the one without counts the
    // bench's vibration again as quantization) drives a simulation and its
    // calibration, which passes its self-check.
    let fragment = with_plan.join("noise-unit.toml");
    let short = dir.path().join("short");
    std::fs::create_dir_all(&short).unwrap();
    let run2 = simulate(&short, SHORT_PLAN, fragment.to_str().unwrap(), "6");
    let cal = sinscal(&[
        "calibrate",
        "--plan",
        run2.join("plan.toml").to_str().unwrap(),
        "--imu",
        run2.join("imu.csv").to_str().unwrap(),
        "--prior",
        fragment.to_str().unwrap(),
        "--out",
        run2.to_str().unwrap(),
        "--json",
    ]);
    ok(&cal);
}

#[test]
fn plan_mode_uses_rests_and_calibrate_warns_on_a_wrong_prior() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate(dir.path(), SHORT_PLAN, "nav", "8");
    let (imu, plan) = (run.join("imu.csv"), run.join("plan.toml"));
    // Without the plan the gaps between operations break the time base.
    let out = sinscal(&["noise", "--imu", imu.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("non-uniform time base"), "{err}");
    // One operation without gaps but with a turn: the motion is found.
    let one = dir.path().join("one");
    std::fs::create_dir_all(&one).unwrap();
    let turn = simulate(&one, ONE_TURN, "nav", "9");
    let out = sinscal(&["noise", "--imu", turn.join("imu.csv").to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("motion at t = ") && err.contains(": log:"),
        "{err}"
    );
    // With the plan: alignments and rests only, four segments.
    let out = sinscal(&[
        "noise",
        "--imu",
        imu.to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
        "--json",
    ]);
    ok(&out);
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["segments"].as_array().unwrap().len(), 4);
    // A prior with 10 times the true ARW: calibrate warns, naming sensors.
    let prior = dir.path().join("prior.toml");
    std::fs::write(
        &prior,
        "preset = \"nav\"\n[noise]\narw = \"0.03 deg/sqrt(h)\"\n",
    )
    .unwrap();
    let cal = sinscal(&[
        "calibrate",
        "--plan",
        plan.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--prior",
        prior.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    ok(&cal);
    let err = String::from_utf8_lossy(&cal.stderr);
    for g in ["gyro_x", "gyro_y", "gyro_z"] {
        assert!(err.contains(&format!("warning: {g}: white noise")), "{err}");
    }
    assert!(err.contains("sinscal noise"), "{err}");
}

fn static_csv(gap: bool, dv_scale: f64) -> String {
    let mut csv = String::from("t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z\n");
    let dt = 0.0025;
    for i in 1..=20_000 {
        if gap && (5000..5004).contains(&i) {
            continue; // a gap of 4 samples
        }
        let t = i as f64 * dt;
        let w = 1e-9 * ((i * 7919) % 1000) as f64;
        csv += &format!("{t},{w:e},0,1.8e-7,{w:e},0,{:e}\n", 9.81 * dt * dv_scale);
    }
    csv
}

#[test]
fn gaps_and_wrong_units_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let gap = dir.path().join("gap.csv");
    std::fs::write(&gap, static_csv(true, 1.0)).unwrap();
    let out = sinscal(&["noise", "--imu", gap.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("non-uniform time base") && err.contains("gap.csv"),
        "{err}"
    );
    // Δv in mm/s instead of m/s.
    let mm = dir.path().join("mm.csv");
    std::fs::write(&mm, static_csv(false, 1000.0)).unwrap();
    let out = sinscal(&["noise", "--imu", mm.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("mm.csv") && err.contains("not in m/s"),
        "{err}"
    );
}

/// A vibration σ that is not a finite velocity ≥ 0 is a usage error (exit
/// 2, the flag named), before the log is opened.
#[test]
fn a_vibration_sigma_that_is_not_a_velocity_is_a_usage_error() {
    for bad in ["NaN", "-1e-4", "inf", "fast"] {
        let flag = format!("--vibration-sigma-m-s={bad}");
        let r = sinscal(&["noise", "--imu", "no-such-log.csv", &flag]);
        let e = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{bad}: {e}");
        assert!(e.contains("--vibration-sigma-m-s"), "{bad}: {e}");
        assert!(e.contains("not a velocity σ"), "{bad}: {e}");
        assert!(!e.contains("no-such-log"), "{bad}: {e}");
    }
}
