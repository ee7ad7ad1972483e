//! Closed loop: calibrate a simulated nav-grade unit on the default plan,
//! then compensate a fresh run of the same unit (same instrument errors,
//! new noise) with the estimate and navigate it for an hour. Plus the
//! `apply` command: it writes what the library's compensator computes, and
//! refuses bad calibration files naming the file and the field.
//!
//! What compensation can and cannot remove. The velocity error of a unit at
//! rest has two parts: the systematic part, driven by the instrument errors
//! p, and the part driven by the sensor noise (angle and velocity random
//! walk during the alignment and the navigation), which no calibration
//! touches. The simulator draws noise from streams of its own, so the same
//! seed with p = 0 gives exactly the noise part; navigation is linear in the
//! errors to far below these levels, so the systematic part of a run is its
//! velocity minus that of the error-free run with the same noise. The gain
//! of compensation is asserted on the systematic part; the raw figures are
//! printed beside it.

use crate::common;
use crate::common::*;

use std::path::Path;

use sinscal::calibration::Compensator;
use sinscal::calibration::{calibrate_once, CalibrationOptions};
use sinscal::imu::{InstrumentErrors, Param, ParamVector, UnitSpec};
use sinscal::io::{ImuSample, LogError};
use sinscal::nav::{run_plan, NavOptions, NavRecord, RecordCollector};
use sinscal::plan::Plan;
use sinscal::sim;

/// One operation at 100 Hz: align 300 s in `tilt` (an attitude the default
/// plan never uses), turn `angle` about Up, navigate at rest for an hour.
fn check_plan(tilt: &str, angle_deg: f64) -> Plan {
    let text = format!(
        r#"name = "closed-loop check"
[bench]
sample_rate_hz = 100.0
output_rate_hz = 1.0
gap_s = 0.0
vibration_sigma_m_s = 1e-4

[[operation]]
orientation = "E=+x N=+y U=+z"
tilt = "{tilt}"
align_s = 300.0
turn = {{ axis = "U", angle_deg = {angle_deg} }}
nav_s = 3600.0
"#
    );
    sim::timed_plan(&Plan::from_toml_str(&text, "check").unwrap())
}

/// Navigation output of `plan` simulated for `unit` (noise `seed`),
/// compensated with `estimate` when given.
fn navigate(
    plan: &Plan,
    unit: &UnitSpec,
    seed: u64,
    estimate: Option<&ParamVector>,
) -> Vec<NavRecord> {
    let truth = sim::draw_truth(plan, unit, seed);
    let mut out = RecordCollector::default();
    let opts = NavOptions {
        mode: unit.alignment,
        check_units: true,
    };
    sim::with_stream(plan, unit, &truth, seed, |samples| {
        let mut comp = estimate.map(|p| Compensator::new(InstrumentErrors::new(*p)));
        let stream = samples.map(|s| match comp.as_mut() {
            Some(c) => s.map(|s| c.apply(&s)),
            None => s,
        });
        run_plan(plan, stream, opts, &mut out)
    })
    .unwrap();
    out.records
}

/// Horizontal velocity history (V_E, V_N) of `a − b`, record by record.
fn minus(a: &[NavRecord], b: &[NavRecord]) -> Vec<[f64; 2]> {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(a, b)| [a.v_e - b.v_e, a.v_n - b.v_n])
        .collect()
}

fn velocities(a: &[NavRecord]) -> Vec<[f64; 2]> {
    a.iter().map(|r| [r.v_e, r.v_n]).collect()
}

/// RMS of |V_h| over the run (m/s).
fn rms(v: &[[f64; 2]]) -> f64 {
    (v.iter().map(|x| x[0] * x[0] + x[1] * x[1]).sum::<f64>() / v.len() as f64).sqrt()
}

/// `p` with the three gyro biases replaced by those of `from`.
fn with_gyro_bias(p: &ParamVector, from: &ParamVector) -> ParamVector {
    let mut q = *p;
    for j in 0..3 {
        let i = Param::BGx.index() + j;
        q[i] = from[i];
    }
    q
}

/// The figures of one check scenario (RMS of |V_h| over the hour, m/s).
#[derive(Debug)]
struct Figures {
    /// Navigated as logged, and compensated with the estimate.
    raw: f64,
    compensated: f64,
    /// The same noise with an error-free unit: what no calibration removes.
    noise_only: f64,
    /// Systematic parts (run minus the error-free run with the same noise).
    systematic_raw: f64,
    systematic_compensated: f64,
    /// The systematic parts split by linearity into the gyro biases and the
    /// other 24 parameters, uncompensated and left by the estimate.
    gyro_bias_raw: f64,
    gyro_bias_left: f64,
    others_raw: f64,
    others_left: f64,
    /// Left by compensating with the true parameters (model inversion).
    left_by_truth: f64,
    /// Expected RMS of the gyro-bias part left by the estimate, from the
    /// posterior covariance of the three biases.
    gyro_bias_left_predicted: f64,
}

fn figures(
    plan: &Plan,
    unit: &UnitSpec,
    seed: u64,
    truth: &ParamVector,
    estimate: &ParamVector,
    gyro_bias_cov: &nalgebra::Matrix3<f64>,
) -> Figures {
    let mut ideal = unit.clone();
    ideal.truth = Some(ParamVector::zeros());
    let floor = navigate(plan, &ideal, seed, None);
    let sys = |comp: Option<&ParamVector>| minus(&navigate(plan, unit, seed, comp), &floor);
    let raw = navigate(plan, unit, seed, None);
    let comp = navigate(plan, unit, seed, Some(estimate));
    let zero = ParamVector::zeros();
    // Compensating the 24 others exactly leaves the uncompensated gyro-bias
    // part; compensating the others with the estimate and the biases
    // exactly leaves what the estimate of the others gets wrong.
    let gyro_bias_raw = sys(Some(&with_gyro_bias(truth, &zero)));
    let others_left = sys(Some(&with_gyro_bias(estimate, truth)));
    let systematic_raw = minus(&raw, &floor);
    let systematic_compensated = minus(&comp, &floor);
    let diff = |a: &[[f64; 2]], b: &[[f64; 2]]| -> Vec<[f64; 2]> {
        a.iter()
            .zip(b)
            .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
            .collect()
    };
    // Velocity response to each gyro bias alone (noise off, 1e-7 rad/s),
    // for the prediction E|S δb|² = tr(S P Sᵀ) with P the posterior block.
    let mut quiet = unit.clone();
    quiet.noise = false;
    let response: Vec<Vec<[f64; 2]>> = (0..3)
        .map(|j| {
            let mut p = ParamVector::zeros();
            p[Param::BGx.index() + j] = 1e-7;
            quiet.truth = Some(p);
            velocities(&navigate(plan, &quiet, seed, None))
        })
        .collect();
    let n = floor.len();
    let mut expected = 0.0;
    for j in 0..3 {
        for k in 0..3 {
            let dot: f64 = response[j]
                .iter()
                .zip(&response[k])
                .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
                .sum();
            expected += dot * gyro_bias_cov[(j, k)] / 1e-14;
        }
    }
    Figures {
        raw: rms(&velocities(&raw)),
        compensated: rms(&velocities(&comp)),
        noise_only: rms(&velocities(&floor)),
        systematic_raw: rms(&systematic_raw),
        systematic_compensated: rms(&systematic_compensated),
        gyro_bias_raw: rms(&gyro_bias_raw),
        gyro_bias_left: rms(&diff(&systematic_compensated, &others_left)),
        others_raw: rms(&diff(&systematic_raw, &gyro_bias_raw)),
        others_left: rms(&others_left),
        left_by_truth: rms(&sys(Some(truth))),
        gyro_bias_left_predicted: (expected / n as f64).sqrt(),
    }
}

fn print(label: &str, f: &Figures) {
    eprintln!(
        "{label}: RMS |V_h| over 1 h, m/s\n  raw {:.4}, compensated {:.4} (gain {:.2}x), same noise without errors {:.4}\n  \
         systematic part: raw {:.4}, compensated {:.5} (gain {:.1}x)\n  \
         gyro biases: raw {:.4}, left {:.5} (gain {:.1}x; predicted from the posterior {:.5})\n  \
         other 24 parameters: raw {:.4}, left {:.5} (gain {:.1}x)\n  \
         compensated with the truth: left {:.2e}",
        f.raw,
        f.compensated,
        f.raw / f.compensated,
        f.noise_only,
        f.systematic_raw,
        f.systematic_compensated,
        f.systematic_raw / f.systematic_compensated,
        f.gyro_bias_raw,
        f.gyro_bias_left,
        f.gyro_bias_raw / f.gyro_bias_left,
        f.gyro_bias_left_predicted,
        f.others_raw,
        f.others_left,
        f.others_raw / f.others_left,
        f.left_by_truth
    );
}

/// Calibrates the nav unit whose errors are drawn with `seed` on the
/// default plan; returns the unit (truth fixed), the truth, the estimate
/// and the posterior covariance of the gyro biases.
fn calibrated_unit(seed: u64) -> (UnitSpec, ParamVector, ParamVector, nalgebra::Matrix3<f64>) {
    let plan = Plan::default_plan();
    let mut unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, seed);
    // The same unit in every run: its instrument errors are fixed.
    unit.truth = Some(truth.params);
    let timed = sim::timed_plan(&plan);
    let opts = CalibrationOptions::for_unit(&unit);
    let post = sim::with_stream(&timed, &unit, &truth, seed, |s| {
        calibrate_once(&timed, &unit, &opts, s, None)
    })
    .unwrap();
    // The 27 estimates (the extended entries stay zero).
    let estimate = ParamVector::from_fn(|i, _| if i < 27 { post.estimate[i] } else { 0.0 });
    let b0 = Param::BGx.index();
    let p_bg = nalgebra::Matrix3::from_fn(|j, k| post.covariance[(b0 + j, b0 + k)]);
    (unit, truth.params, estimate, p_bg)
}

/// Compensation against the navigation error it should remove: how much of
/// a tenfold reduction physics supports, and what is asserted.
///
/// Turned: aligned tilted 30° about N and 20° about E (an attitude of no
/// default-plan operation), turned 60° about Up, an hour at rest. The
/// alignment had absorbed the horizontal accelerometer errors into its
/// tilt and the east gyro error into its heading; the turn rotates the
/// errors against that attitude, so they all show. In place: the same
/// without the turn; only what alignment cannot absorb shows: the north
/// and up components of the gyro errors (the gyro biases, plus scale
/// factors and misalignments times the Earth rate, 100× smaller), and the
/// Earth-rate coupling of the accelerometer tilt, Ω·Δf/g (~1e-8 rad/s
/// against biases of 1e-7 rad/s).
///
/// Two floors keep the total gain far under 10× for this unit, whatever the
/// estimator: (1) the angle random walk (0.003 °/√h) during the 300 s
/// alignment (a heading error worth an east drift of ARW/√T_al ≈ 5e-8
/// rad/s) and during the hour of navigation gives 0.14–0.9 m/s RMS by
/// itself (the `noise_only` run, over seeds), the size of the
/// uncompensated error; (2) the default plan (τ = 120 s) determines the
/// gyro biases only to σ/prior ≈ 0.23 (`sinscal analyze`: 0.0047 of
/// 0.02 °/h; 0.085 at τ = 1800 s), and over an hour at rest a gyro-bias
/// error drives a Schuler oscillation of amplitude ≈ R·δω ≈ 0.15 m/s per
/// 2.4e-8 rad/s. What physics does support, and is asserted:
/// - compensating with the true parameters leaves < 1e-3 of the error: the
///   compensator inverts the model, size effect included (what remains is
///   the noise scaled by (I + M)⁻¹ instead of I, ~1e-4 of the noise part);
/// - turned: the error of the 24 parameters other than the gyro biases,
///   which the turn exposes, drops ≥ 10× (they are determined to ≤ 1% of
///   their prior, except the mean accelerometer scale factor, which only
///   scales gravity and leaves no horizontal trace);
/// - the gyro-bias error left by the estimate is what its posterior
///   covariance predicts: a Gaussian quadratic form exceeds its mean by
///   more than the χ²₁ 99.9% factor 10.8 (3.3 in RMS) with probability
///   below 0.1%, whatever its weights; and it bounds what compensation
///   leaves (the others are left at ≤ 1% of prior, ~100× less in velocity).
#[test]
fn compensation_closes_the_loop() {
    let (unit, truth, estimate, p_bg) = calibrated_unit(7);
    let turned = figures(
        &check_plan("N+30 E+20", 60.0),
        &unit,
        99,
        &truth,
        &estimate,
        &p_bg,
    );
    print("turned 60° about U", &turned);
    let in_place = figures(
        &check_plan("N+30 E+20", 0.0),
        &unit,
        99,
        &truth,
        &estimate,
        &p_bg,
    );
    print("in place", &in_place);
    for (label, f) in [("turned", &turned), ("in place", &in_place)] {
        assert!(
            f.left_by_truth < 1e-3 * (f.systematic_raw + f.noise_only),
            "{label}: compensation with the truth leaves {:.2e} m/s of {:.2e} m/s",
            f.left_by_truth,
            f.systematic_raw
        );
        assert!(
            f.gyro_bias_left < 3.3 * f.gyro_bias_left_predicted,
            "{label}: gyro-bias error left {:.4} m/s, posterior predicts {:.4} m/s",
            f.gyro_bias_left,
            f.gyro_bias_left_predicted
        );
        assert!(
            f.gyro_bias_left > f.others_left,
            "{label}: gyro biases leave {:.5} m/s, the others {:.5} m/s",
            f.gyro_bias_left,
            f.others_left
        );
    }
    assert!(
        turned.others_raw > 10.0 * turned.others_left,
        "turned: the 24 non-gyro-bias parameters: {:.4} m/s raw, {:.5} m/s left",
        turned.others_raw,
        turned.others_left
    );
}

/// The same figures over several units (truth seeds), for the record:
/// `cargo test --release -p sinscal-cli --test tests -- --ignored --nocapture apply::closed_loop_over_units`.
#[test]
#[ignore = "study of 6 calibrations and 108 one-hour navigations, ~2 min on 2 cores: cargo test --release -p sinscal-cli --test tests -- --ignored --nocapture apply::closed_loop_over_units"]
fn closed_loop_over_units() {
    for seed in 1..=6u64 {
        let (unit, truth, estimate, p_bg) = calibrated_unit(seed);
        for (label, angle) in [("turned", 60.0), ("in place", 0.0)] {
            let f = figures(
                &check_plan("N+30 E+20", angle),
                &unit,
                100 + seed,
                &truth,
                &estimate,
                &p_bg,
            );
            print(&format!("unit {seed}, {label}"), &f);
        }
    }
}

// ------------------------------------------------------------- the CLI

fn read_all(path: &Path) -> Vec<ImuSample> {
    sinscal::io::open_log(path, Some(0.01))
        .unwrap()
        .collect::<Result<Vec<_>, LogError>>()
        .unwrap()
}

/// A calibration file as `calibrate` writes it (the fields `apply` reads).
fn calibration_doc(p: &ParamVector) -> serde_json::Value {
    let prior = UnitSpec::preset("nav").unwrap().prior_sigma;
    let params: Vec<_> = Param::BASE
        .iter()
        .map(|q| {
            // The nav preset's prior σ, as calibrate writes it (apply
            // refuses estimates beyond 10 prior σ).
            serde_json::json!({"name": q.name(), "unit": q.unit(), "estimate": p[q.index()],
                               "sigma": 1e-9, "prior_sigma": prior[q.index()]})
        })
        .collect();
    serde_json::json!({"schema": "sinscal-calibration", "schema_version": 1, "parameters": params})
}

/// Simulates the short plan with the nav unit (seed 5) into `dir/imu.csv`;
/// returns the truth.
fn short_log(dir: &Path) -> sim::Truth {
    let plan = Plan::from_toml_str(&short_plan(), "short").unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 5);
    let mut w = sinscal::io::ImuCsvWriter::create(&dir.join("imu.csv")).unwrap();
    sim::simulate(&plan, &unit, &truth, 5, |x| w.write(x)).unwrap();
    w.commit().unwrap();
    truth
}

#[test]
fn apply_writes_what_the_compensator_computes() {
    let dir = tempfile::tempdir().unwrap();
    let sim_truth = short_log(dir.path());
    let truth = sim_truth.params;
    let cal = dir.path().join("calibration.json");
    let text = calibration_doc(&truth).to_string();
    std::fs::write(&cal, &text).unwrap();
    // The estimates as serde_json reads them back: without its
    // `float_roundtrip` feature its float parsing may be 1 ulp off the
    // shortest decimal that was written.
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let read_back = ParamVector::from_fn(|i, _| {
        if i < 27 {
            doc["parameters"][i]["estimate"].as_f64().unwrap()
        } else {
            0.0
        }
    });
    assert!((0..27).all(|i| (read_back[i] - truth[i]).abs() <= 2.0 * f64::EPSILON * truth[i].abs()));
    let input = read_all(&dir.path().join("imu.csv"));
    let mut comp = Compensator::new(InstrumentErrors::new(read_back));
    let expected: Vec<ImuSample> = input.iter().map(|x| comp.apply(x)).collect();
    // CSV in, CSV and binary out; binary in (converted) gives the same.
    let bin_in = dir.path().join("imu.bin");
    assert_ok(&sinscal(&[
        "convert",
        "--in",
        s(&dir.path().join("imu.csv")),
        "--out",
        s(&bin_in),
    ]));
    for (from, to) in [
        ("imu.csv", "c.csv"),
        ("imu.csv", "c.bin"),
        ("imu.bin", "d.csv"),
        ("imu.bin", "d.bin"),
    ] {
        let out = dir.path().join(to);
        let run = sinscal_apply(
            &cal,
            &dir.path().join(from),
            &["--sample-rate-hz", "100"],
            &out,
        );
        assert_ok(&run);
        let got = read_all(&out);
        assert_eq!(got.len(), expected.len(), "{from} -> {to}");
        for (a, b) in got.iter().zip(&expected) {
            // Exact: CSV cells are the shortest decimals that read back to
            // the same f64, the binary format stores the bits.
            assert_eq!(a, b, "{from} -> {to}");
        }
    }
    // With --plan (the timed plan as a file): the size effect's ω̇ from the
    // plan, as the library's Compensator::with_plan computes it (exactly),
    // and not the tracker's.
    let plan = Plan::from_toml_str(&short_plan(), "short").unwrap();
    let timed = sim::timed_plan(&plan);
    let plan_file = dir.path().join("timed.toml");
    std::fs::write(&plan_file, timed.to_toml()).unwrap();
    let read_plan = Plan::from_path(&plan_file).unwrap();
    assert!(read_plan.has_times());
    let mut comp = Compensator::new(InstrumentErrors::new(read_back)).with_plan(&read_plan);
    let with_plan: Vec<ImuSample> = input.iter().map(|x| comp.apply(x)).collect();
    let out = dir.path().join("p.bin");
    let run = sinscal_apply(
        &cal,
        &dir.path().join("imu.csv"),
        &["--plan", s(&plan_file), "--sample-rate-hz", "100"],
        &out,
    );
    assert_ok(&run);
    assert!(String::from_utf8_lossy(&run.stdout).contains("ω̇ from the plan"));
    let got = read_all(&out);
    assert_eq!(got.len(), with_plan.len());
    for (a, b) in got.iter().zip(&with_plan) {
        assert!(a == b, "t = {}: {a:?} vs {b:?}", b.t);
    }
    assert_ne!(with_plan, expected, "the plan's ω̇ changes the output");
    // Compensating with the true errors makes the log the error-free unit's
    // up to noise: the mean specific force of the first alignment is
    // gravity to the accelerometer noise (VRW 5e-5 m/s/√s over 30 s:
    // 1e-5 m/s²) instead of the 1e-3 m/s² biases.
    let align_end = timed.operations[0].nav_start();
    let mean = |v: &[ImuSample]| {
        let (sum, n) = v
            .iter()
            .filter(|x| x.t <= align_end)
            .fold((nalgebra::Vector3::zeros(), 0.0), |(a, n), x| {
                (a + x.dv / x.dt, n + 1.0)
            });
        sum / n
    };
    // Body z is up in the first operation; gravity is the simulator's true one.
    let g = nalgebra::Vector3::new(0.0, 0.0, plan.gravity + sim_truth.gravity_error);
    let err_raw = (mean(&input) - g).norm();
    let err_comp = (mean(&expected) - g).norm();
    assert!(
        err_comp < 1e-4 && err_raw > 10.0 * err_comp,
        "raw {err_raw:.2e}, compensated {err_comp:.2e}"
    );
}

#[test]
fn apply_reads_what_calibrate_writes() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan(), "nav", "3");
    assert_ok(&sinscal_on_run("calibrate", &run, &["--json"], &run));
    let out = run.join("comp.bin");
    let r = sinscal_apply(
        &run.join("calibration.json"),
        &run.join("imu.csv"),
        &[],
        &out,
    );
    assert_ok(&r);
    assert!(String::from_utf8_lossy(&r.stdout).contains("compensated"));
    assert_eq!(read_all(&out).len(), read_all(&run.join("imu.csv")).len());
}

#[test]
fn bad_calibration_files_are_refused_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let truth = short_log(dir.path()).params;
    let good = calibration_doc(&truth);
    type Edit = fn(&mut serde_json::Value);
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "wrong schema",
            |d| d["schema"] = "sinscal-plan".into(),
            &[
                "field 'schema'",
                "expected \"sinscal-calibration\", got \"sinscal-plan\"",
            ],
        ),
        (
            "no schema",
            |d| {
                d.as_object_mut().unwrap().remove("schema");
            },
            &["field 'schema': missing"],
        ),
        (
            "version 2",
            |d| d["schema_version"] = 2.into(),
            &["field 'schema_version'", "expected 1", "got 2"],
        ),
        (
            "parameters not an array",
            |d| d["parameters"] = 3.into(),
            &["field 'parameters'", "expected an array"],
        ),
        (
            "a parameter missing",
            |d| {
                d["parameters"].as_array_mut().unwrap().remove(5);
            },
            &["field 'parameters'", "missing s_az"],
        ),
        (
            "a parameter twice",
            |d| d["parameters"][1]["name"] = "b_ax".into(),
            &[
                "field 'parameters[1].name'",
                "\"b_ax\" appears twice (also parameters[0])",
            ],
        ),
        (
            "unknown name",
            |d| d["parameters"][2]["name"] = "b_aw".into(),
            &["field 'parameters[2].name'", "unknown parameter \"b_aw\""],
        ),
        (
            "estimate null (NaN)",
            |d| d["parameters"][3]["estimate"] = serde_json::Value::Null,
            &[
                "field 'parameters[3].estimate'",
                "s_ax: expected a finite number, got null",
            ],
        ),
        (
            "estimate a string",
            |d| d["parameters"][4]["estimate"] = "1e-4".into(),
            &["field 'parameters[4].estimate'", "got \"1e-4\""],
        ),
        (
            "estimate missing",
            |d| {
                d["parameters"][4]
                    .as_object_mut()
                    .unwrap()
                    .remove("estimate");
            },
            &["field 'parameters[4].estimate'", "missing"],
        ),
        (
            "engineering unit",
            |d| d["parameters"][0]["unit"] = "ug".into(),
            &[
                "field 'parameters[0].unit'",
                "b_ax: expected \"m/s^2\"",
                "got \"ug\"",
            ],
        ),
        (
            "negative sigma",
            |d| d["parameters"][15]["sigma"] = (-1.0).into(),
            &[
                "field 'parameters[15].sigma'",
                "b_gx: expected a non-negative σ",
            ],
        ),
        (
            "not an object",
            |d| *d = serde_json::json!([1, 2]),
            &["field '(top level)'", "expected an object"],
        ),
    ];
    let imu = dir.path().join("imu.csv");
    let out = dir.path().join("out.csv");
    for (what, edit, fragments) in cases {
        let mut doc = good.clone();
        edit(&mut doc);
        let cal = dir.path().join("bad.json");
        std::fs::write(&cal, doc.to_string()).unwrap();
        let r = sinscal_apply(&cal, &imu, &[], &out);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{what}: {stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.contains(s(&cal)),
            "{what}: {stderr}"
        );
        for f in fragments {
            assert!(stderr.contains(f), "{what}: {f:?} not in {stderr}");
        }
        assert!(!out.exists(), "{what}: output written");
    }
    // Not JSON at all, a missing file, the input as output.
    let cal = dir.path().join("bad.json");
    std::fs::write(&cal, "{\"schema\": ").unwrap();
    let r = sinscal_apply(&cal, &imu, &[], &out);
    assert!(String::from_utf8_lossy(&r.stderr).contains("not valid JSON"));
    let missing = dir.path().join("none.json");
    let r = sinscal_apply(&missing, &imu, &[], &out);
    assert!(String::from_utf8_lossy(&r.stderr).contains(&format!("{}: cannot read", s(&missing))));
    std::fs::write(&cal, good.to_string()).unwrap();
    let r = sinscal_apply(&cal, &imu, &[], &imu);
    assert!(String::from_utf8_lossy(&r.stderr).contains("is the input log itself"));
    // A log that breaks half-way: no output, no temporary, the old file kept.
    std::fs::write(&out, "keep me").unwrap();
    let text = std::fs::read_to_string(&imu).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2000] = "not,a,sample,at,all,here,x";
    let broken = dir.path().join("broken.csv");
    std::fs::write(&broken, lines.join("\n")).unwrap();
    let r = sinscal_apply(&cal, &broken, &[], &out);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        stderr.contains("line 2001") && stderr.contains("compensating"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");
    assert!(temporaries(dir.path()).is_empty());
}

/// The short two-operation plan of these tests.
fn short_plan() -> String {
    common::short_plan("apply-short", 100.0)
}
