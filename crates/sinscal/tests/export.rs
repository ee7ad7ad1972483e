//! The calibration export: compensating with its matrices, bias vectors
//! and lever arms (written out here from the formulas in
//! docs/formats.md, not with the library's Compensator) reproduces
//! `apply`'s output; JSON and YAML read back exactly; the parameters read
//! back from the matrices compensate like the originals; the PSINS-style
//! text holds the same numbers in PSINS's units, and PSINS's own
//! compensation formula with them agrees with ours to its stated bound.

use nalgebra::{Matrix3, Vector3};
use sinscal::calibration::export::{CompensationExport, PSINS_G0};
use sinscal::imu::{Compensator, InstrumentErrors, ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;

/// A log with turns about three axes (so the size effect acts) from a
/// MEMS-like unit, and estimates of MEMS size to compensate it with.
fn log_and_estimates() -> (Vec<ImuSample>, ParamVector) {
    let plan = three_axis_plan();
    let unit = UnitSpec::preset("mems").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 4);
    let mut log = Vec::new();
    sim::simulate(&plan, &unit, &truth, 4, |s| {
        log.push(*s);
        Ok::<_, ()>(())
    })
    .unwrap();
    // Estimates near (not equal to) the truth, with proof-mass offsets of
    // centimetres so that the size effect is well above rounding.
    let mut p = truth.params;
    for (i, x) in p.iter_mut().enumerate() {
        *x *= 1.0 + 0.01 * (i as f64).sin();
    }
    for i in 9..15 {
        p[i] = 0.02 * ((i as f64) * 0.7).cos();
    }
    (log, p)
}

/// Turns about three axes, one of them with the unit tilted.
fn three_axis_plan() -> Plan {
    Plan::from_toml_str(
        r#"
[bench]
sample_rate_hz = 400.0
output_rate_hz = 10.0
gap_s = 1.0
vibration_sigma_m_s = 1e-4
[defaults]
align_s = 1.0
nav_s = 1.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0
[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }
[[operation]]
orientation = "E=+y N=+z U=+x"
tilt = "N+30"
turn = { axis = "E", angle_deg = 90.0 }
[[operation]]
orientation = "E=+z N=+x U=+y"
turn = { axis = "N", angle_deg = 135.0 }
"#,
        "export-test",
    )
    .unwrap()
}

fn mat(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

/// Δω' of docs/formats.md (`apply` without a plan): the change over each
/// sample of the critically damped α–β tracker of the compensated rates
/// ω' (natural frequency 5 Hz), restarted on the first sample and after a
/// gap, where Δω' = 0.
struct Tracker {
    state: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

impl Tracker {
    fn new() -> Tracker {
        Tracker { state: None }
    }
    fn change(&mut self, w: &Vector3<f64>, t: f64, dt: f64) -> Vector3<f64> {
        let theta = (-2.0 * std::f64::consts::PI * 5.0 * dt).exp();
        let (alpha, beta) = (1.0 - theta * theta, (1.0 - theta).powi(2));
        match self.state {
            Some((x, v, tp)) if (t - tp - dt).abs() < 0.5 * dt => {
                let predicted = x + v * dt;
                let e = w - predicted;
                let x1 = predicted + e * alpha;
                self.state = Some((x1, v + e * (beta / dt), t));
                x1 - x
            }
            _ => {
                self.state = Some((*w, Vector3::zeros(), t));
                Vector3::zeros()
            }
        }
    }
}

/// The compensation of docs/formats.md, from the export's numbers alone.
fn compensate_with(e: &CompensationExport, log: &[ImuSample]) -> Vec<ImuSample> {
    let (mg, ma) = (mat(&e.gyro.matrix), mat(&e.accel.matrix));
    let (bg, ba) = (
        Vector3::from(e.gyro.bias_rad_s),
        Vector3::from(e.accel.bias_m_s2),
    );
    let arms: Vec<Vector3<f64>> = e
        .accel
        .lever_arms_m
        .iter()
        .map(|r| Vector3::from(*r))
        .collect();
    let mut tracker = Tracker::new();
    log.iter()
        .map(|s| {
            let dtheta = mg * (s.dtheta - bg * s.dt);
            let w = dtheta / s.dt;
            let dw = tracker.change(&w, s.t, s.dt);
            let size = Vector3::from_fn(|i, _| {
                let r = arms[i];
                (dw.cross(&r) + w.cross(&w.cross(&r)) * s.dt)[i]
            });
            ImuSample {
                t: s.t,
                dt: s.dt,
                dtheta,
                dv: ma * (s.dv - ba * s.dt - size),
            }
        })
        .collect()
}

fn apply(p: &ParamVector, log: &[ImuSample]) -> Vec<ImuSample> {
    let mut c = Compensator::try_new(InstrumentErrors::new(*p)).unwrap();
    log.iter().map(|s| c.apply(s)).collect()
}

/// Largest |a − b| relative to |b| over all samples and components (with
/// a floor of 1e-300 for exact zeros).
fn worst_relative(a: &[ImuSample], b: &[ImuSample]) -> f64 {
    let rel = |x: &Vector3<f64>, y: &Vector3<f64>| (x - y).amax() / y.amax().max(1e-300);
    a.iter()
        .zip(b)
        .map(|(x, y)| rel(&x.dtheta, &y.dtheta).max(rel(&x.dv, &y.dv)))
        .fold(0.0, f64::max)
}

#[test]
fn the_exported_matrices_reproduce_apply() {
    let (log, p) = log_and_estimates();
    let e = CompensationExport::from_estimates(&p, "cal.json").unwrap();
    let reference = apply(&p, &log);
    // Compensating with the matrices, read back from JSON and from YAML.
    for (what, text) in [("json", e.to_json()), ("yaml", e.to_yaml())] {
        let back = CompensationExport::parse(&text, what).unwrap();
        assert_eq!(back, e, "{what} does not read back exactly");
        let got = compensate_with(&back, &log);
        let worst = worst_relative(&got, &reference);
        println!("{what}: compensation with the exported matrices vs apply: {worst:.2e} relative");
        assert!(worst < 1e-12, "{what}: {worst:e}");
    }
    // The size effect is really exercised: without lever arms the output
    // differs far beyond the tolerance.
    let mut no_arms = e.clone();
    no_arms.accel.lever_arms_m = [[0.0; 3]; 3];
    assert!(worst_relative(&compensate_with(&no_arms, &log), &reference) > 1e-6);
    // Re-import: the parameters from the matrices compensate like the
    // originals (M⁻¹ − I recovers diag(s) + Γ to rounding).
    let q = e.to_estimates("json").unwrap();
    let worst = worst_relative(&apply(&q, &log), &reference);
    println!("re-imported parameters vs apply: {worst:.2e} relative");
    assert!(worst < 1e-12, "{worst:e}");
}

/// A 46-term calibration: the extended terms travel as forward-model
/// coefficients (they are not a matrix), read back exactly, and the
/// re-imported parameters compensate like the originals (`apply` inverts
/// the extended terms itself: time offset first, then fixed-point passes).
#[test]
fn the_extended_terms_read_back_and_compensate_like_apply() {
    let (log, p27) = log_and_estimates();
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("mems-46").unwrap();
    let mut p = sim::draw_truth(&plan, &unit, 9).params;
    for i in 0..27 {
        p[i] = p27[i];
    }
    let e = CompensationExport::from_estimates(&p, "cal.json").unwrap();
    let x = &e.extended;
    assert!(
        x.accel_quadratic_s2_m.is_some()
            && x.accel_scale_asymmetry.is_some()
            && x.gyro_scale_asymmetry.is_some()
            && x.gyro_g_sensitivity_rad_s_per_m_s2.is_some()
            && x.time_offset_s.is_some(),
        "every extended term is written: {x:?}"
    );
    let reference = apply(&p, &log);
    for (what, text) in [("json", e.to_json()), ("yaml", e.to_yaml())] {
        let back = CompensationExport::parse(&text, what).unwrap();
        assert_eq!(back, e, "{what} does not read back exactly");
        let q = back.to_estimates(what).unwrap();
        // The extended coefficients are copied, not computed: exact.
        for i in 27..p.len() {
            assert_eq!(q[i], p[i], "{what}: parameter {i}");
        }
        let worst = worst_relative(&apply(&q, &log), &reference);
        println!("{what}: re-imported 46 parameters vs apply: {worst:.2e} relative");
        assert!(worst < 1e-12, "{what}: {worst:e}");
    }
    // A 27-term calibration writes no extended section.
    let plain = CompensationExport::from_estimates(&p27, "cal.json").unwrap();
    assert!(plain.extended.is_empty() && !plain.to_json().contains("extended"));
}

/// A minimal reader of the `Name = [ … ];` blocks of the PSINS text.
fn psins_blocks(text: &str) -> std::collections::HashMap<String, Vec<Vec<f64>>> {
    let mut out = std::collections::HashMap::new();
    let mut cur: Option<(String, Vec<Vec<f64>>)> = None;
    for line in text.split("\r\n") {
        let l = line.trim();
        if l.starts_with('%') || l.is_empty() {
            continue;
        }
        if let Some(name) = l.strip_suffix("= [") {
            cur = Some((name.trim().to_string(), Vec::new()));
        } else if l.starts_with("];") {
            if let Some((n, rows)) = cur.take() {
                out.insert(n, rows);
            }
        } else if let Some((_, rows)) = cur.as_mut() {
            rows.push(l.split_whitespace().map(|x| x.parse().unwrap()).collect());
        }
    }
    out
}

#[test]
fn the_psins_text_holds_the_same_compensation() {
    let (log, p) = log_and_estimates();
    let e = CompensationExport::from_estimates(&p, "cal.json").unwrap();
    let text = e.to_psins_text();
    assert!(text.contains("Kg = [\r\n\t") && text.contains("]; \t% deg/h\r\n"));
    let b = psins_blocks(&text);
    for k in [
        "Kg", "eb", "Ka", "db", "Ka2", "Kap", "rx", "ry", "rz", "tGA",
    ] {
        assert!(b.contains_key(k), "{k} missing");
    }
    let m3 = |k: &str| Matrix3::from_fn(|i, j| b[k][i][j]);
    let v3 = |k: &str| Vector3::new(b[k][0][0], b[k][0][1], b[k][0][2]);
    let dph = std::f64::consts::PI / 180.0 / 3600.0;
    let ug = 1e-6 * PSINS_G0;
    let (kg, ka) = (m3("Kg"), m3("Ka"));
    let (eb, db) = (v3("eb") * dph, v3("db") * ug);
    let arms = [v3("rx") / 100.0, v3("ry") / 100.0, v3("rz") / 100.0];
    assert_eq!(kg, mat(&e.gyro.matrix));
    assert_eq!(ka, mat(&e.accel.matrix));
    // PSINS: wm' = Kg·wm − eb·ts; vm' = Ka·vm − db·ts − fL·ts, with
    // fL_i = e_i·(ω̇ × r_i + ω × (ω × r_i)) from the compensated rates.
    let reference = apply(&p, &log);
    let mut prev: Option<Vector3<f64>> = None;
    let mut tracker = Tracker::new();
    let mut worst_g: f64 = 0.0;
    let mut excess: f64 = 0.0;
    let ma_minus_i = (ka - Matrix3::identity()).abs().max();
    let arm = arms.iter().map(|r| r.abs().sum()).fold(0.0, f64::max);
    for (s, r) in log.iter().zip(&reference) {
        let wm = kg * s.dtheta - eb * s.dt;
        let w = wm / s.dt;
        let dw = w - prev.unwrap_or(w);
        prev = Some(w);
        let tracked = tracker.change(&w, s.t, s.dt);
        let fl =
            Vector3::from_fn(|i, _| (dw.cross(&arms[i]) + w.cross(&w.cross(&arms[i])) * s.dt)[i]);
        let vm = ka * s.dv - db * s.dt - fl;
        worst_g = worst_g.max((wm - r.dtheta).amax() / r.dtheta.amax());
        // The stated differences: (M_a − I)·Δv_size, bounded by
        // 3·max|M_a − I|·|Δv_size|, and PSINS's ω̇ from differences of
        // the measured rates where `apply` takes the tracked rate's:
        // |r|·|Δω_measured − Δω_tracked| (the gyro noise of single samples
        // that `apply` no longer puts into the accelerometers).
        let allowed =
            3.0 * ma_minus_i * fl.amax() + 1.5 * arm * (dw - tracked).amax() + 1e-12 * r.dv.amax();
        excess = excess.max((vm - r.dv).amax() / allowed);
    }
    println!(
        "PSINS formula: gyro {worst_g:.2e} relative; accel difference / stated bound {excess:.3}"
    );
    assert!(worst_g < 1e-12, "{worst_g:e}");
    assert!(excess <= 1.0, "{excess}");
}

#[test]
fn an_export_that_is_not_one_is_refused() {
    let (_, p) = log_and_estimates();
    let e = CompensationExport::from_estimates(&p, "cal.json").unwrap();
    let text = e
        .to_json()
        .replace("sinscal-compensation", "something-else");
    let err = CompensationExport::parse(&text, "x.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("x.json") && err.contains("field 'schema'"),
        "{err}"
    );
    let mut bad = e.clone();
    bad.accel.lever_arms_m[1][1] = 0.01;
    let err = bad.to_estimates("y.yaml").unwrap_err().to_string();
    assert!(
        err.contains("y.yaml") && err.contains("accel.lever_arms_m[1][1]"),
        "{err}"
    );
    let yaml = e
        .to_yaml()
        .replace("schema_version: 1", "schema_version: 7");
    let err = CompensationExport::parse(&yaml, "z.yaml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("z.yaml") && err.contains("schema_version"),
        "{err}"
    );
}
