//! The calibration export: compensating with its matrices, bias vectors
//! and lever arms (written out here from the formulas in
//! docs/formats.md, not with the library's Compensator) reproduces
//! `apply`'s output; JSON and YAML read back exactly; the parameters read
//! back from the matrices compensate like the originals; the PSINS-style
//! text holds the same numbers in PSINS's units, and PSINS's own
//! compensation formula with them agrees with ours to its stated bound.

use nalgebra::{Matrix3, Vector3};
use sinscal::calibration::export::{CompensationExport, PSINS_G0};
use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common;
use crate::common::plans::{turn, Bench};

/// A log with turns about three axes (so the size effect acts) from a
/// MEMS-like unit, and estimates of MEMS size to compensate it with.
fn log_and_estimates() -> (Vec<ImuSample>, ParamVector) {
    let plan = three_axis_plan();
    let unit = UnitSpec::preset("mems").unwrap();
    let (_, truth, log) = common::simulate_to_vec(&plan, &unit, 4);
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
    let bench = Bench::at(400.0).gap_align_nav_s(1.0, 1.0, 1.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0),
        turn("E=+y N=+z U=+x", "E", 90.0).tilt("N+30"),
        turn("E=+z N=+x U=+y", "N", 135.0),
    ];
    bench.plan("export-test", &ops)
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
        // that `apply` keeps out of the accelerometers).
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

/// PSINS's compensation of raw increments with the numbers of its
/// calibration file, written here from the toolbox's documented equations
/// (`imuclbt` with `imuadderr` for the terms it passes on, `imulvS` for the
/// lever arms): per sample,
///
/// ```text
/// v1 = vm − Ka2∘vm²/ts             (quadratic, on the raw increment)
/// v2 = v1 − Kap∘|v1|               (asymmetry)
/// wm' = Kg·wm − eb·ts − gSens·v2   (g-sensitivity from v2)
/// v3 = Ka·v2 − db·ts
/// fb = v3/ts − fL − tGA·(wb × v3/ts),  wb = wm'/ts   (from the second sample)
/// fL_i = e_i·(ẇb × r_i + wb × (wb × r_i)),  ẇb = (wm'_k − wm'_{k−1})/ts²
/// ```
///
/// `sign` multiplies Ka2, Kap, gSens, tGA (a wrong sign must be seen);
/// `transpose_gsens` reads the gSens rows as columns.
#[derive(Clone, Copy)]
struct PsinsFile {
    kg: Matrix3<f64>,
    eb: Vector3<f64>,
    ka: Matrix3<f64>,
    db: Vector3<f64>,
    ka2: Vector3<f64>,
    kap: Vector3<f64>,
    r: [Vector3<f64>; 3],
    tga: f64,
    gsens: Matrix3<f64>,
}

impl PsinsFile {
    /// From the text, back to SI with PSINS's units (glv.dph, glv.ug,
    /// glv.ugpg2 = ug/g0², glv.ppm, cm, ms, glv.dphpg = dph/g0).
    fn parse(text: &str) -> PsinsFile {
        let b = psins_blocks(text);
        let m3 = |k: &str| Matrix3::from_fn(|i, j| b[k][i][j]);
        let v3 = |k: &str| Vector3::new(b[k][0][0], b[k][0][1], b[k][0][2]);
        let dph = std::f64::consts::PI / 180.0 / 3600.0;
        let ug = 1e-6 * PSINS_G0;
        PsinsFile {
            kg: m3("Kg"),
            eb: v3("eb") * dph,
            ka: m3("Ka"),
            db: v3("db") * ug,
            ka2: v3("Ka2") * (ug / (PSINS_G0 * PSINS_G0)),
            kap: v3("Kap") * 1e-6,
            r: [v3("rx") / 100.0, v3("ry") / 100.0, v3("rz") / 100.0],
            tga: b["tGA"][0][0] * 1e-3,
            gsens: if b.contains_key("gSens") {
                m3("gSens") * (dph / PSINS_G0)
            } else {
                Matrix3::zeros()
            },
        }
    }

    fn compensate(&self, log: &[ImuSample]) -> Vec<ImuSample> {
        let mut prev: Option<Vector3<f64>> = None;
        log.iter()
            .map(|s| {
                let ts = s.dt;
                let v1 = s.dv - self.ka2.component_mul(&s.dv.component_mul(&s.dv)) / ts;
                let v2 = v1 - self.kap.component_mul(&v1.abs());
                let wm = self.kg * s.dtheta - self.eb * ts - self.gsens * v2;
                let v3 = self.ka * v2 - self.db * ts;
                let dv = match prev {
                    None => v3,
                    Some(wm_prev) => {
                        let (wb, fb) = (wm / ts, v3 / ts);
                        let dwb = (wm - wm_prev) / (ts * ts);
                        let fl = Vector3::from_fn(|i, _| {
                            (dwb.cross(&self.r[i]) + wb.cross(&wb.cross(&self.r[i])))[i]
                        });
                        (fb - fl - self.tga * wb.cross(&fb)) * ts
                    }
                };
                prev = Some(wm);
                ImuSample {
                    t: s.t,
                    dt: ts,
                    dtheta: wm,
                    dv,
                }
            })
            .collect()
    }
}

/// ∞-norm (largest row sum) of a 3×3.
fn norm_inf(m: &Matrix3<f64>) -> f64 {
    (0..3).map(|i| m.row(i).abs().sum()).fold(0.0, f64::max)
}

/// The largest ratio, over the samples after the first (PSINS leaves the
/// first uncompensated for the lever arms and tGA) that follow their
/// predecessor by dt (PSINS assumes even sampling), of |PSINS − apply| to the bound its first-order approximations
/// leave, gyro and accelerometer separately. The bound (∞-norms, per
/// sample, Δv units; f' = Δv'/dt, ω' = Δθ'/dt of `apply`, Δṽ raw,
/// A = |M_a − I|, size_k = Δv_size of the sample, q_k = k2∘Δv'²/dt + as∘|Δv'|):
/// - lever arms after Ka instead of before M_a: A·|size_k|;
/// - Ka2, Kap on the raw increment instead of the compensated one and
///   before Ka: A·|q_k| + (|k2|·(|Δṽ| + |Δv'|)/dt + |as|)·|Δṽ − Δv'|;
/// - tGA as −τ·ω×f, the rotation of a constant specific force, where the
///   raw signal also changes by the size effect and the nonlinear terms, the
///   Earth rate turns it too, and the increment lags half a sample:
///   τ/dt·(|size_k − size_{k−1}| + |q_k − q_{k−1}|) + τ·|ω_ie|·|Δv'|
///   + τ·|ω'_k × Δv'_k − ω'_{k−1} × Δv'_{k−1}| + τ·A·|ω' × Δv'|
///   + τ²/2·(|ω'|² + |Δω'|/dt)·|Δv'|;
/// - gSens on v2 instead of the compensated Δv': |M_g·G|·|v2 − Δv'|;
/// - ω̇ from differences of measured rates where `apply` (no plan) takes
///   the tracked rate's: |r|·|Δω' − Δω'_tracked| (|r| the largest row sum);
///
/// each leading term doubled (for the products of the neglected terms),
/// plus 1e-12 of the increment for rounding.
fn psins_excess(
    psins: &PsinsFile,
    e: &CompensationExport,
    log: &[ImuSample],
    reference: &[ImuSample],
) -> (f64, f64) {
    let got = psins.compensate(log);
    let x = &e.extended;
    let ma = mat(&e.accel.matrix);
    let a = norm_inf(&(ma - Matrix3::identity()));
    let k2 = Vector3::from(x.accel_quadratic_s2_m.unwrap_or([0.0; 3]));
    let asym = Vector3::from(x.accel_scale_asymmetry.unwrap_or([0.0; 3]));
    let g = mat(&x.gyro_g_sensitivity_rad_s_per_m_s2.unwrap_or([[0.0; 3]; 3]));
    let mgg = norm_inf(&(mat(&e.gyro.matrix) * g));
    let tau = x.time_offset_s.unwrap_or(0.0).abs();
    let arms: Vec<Vector3<f64>> = e
        .accel
        .lever_arms_m
        .iter()
        .map(|r| Vector3::from(*r))
        .collect();
    let w_ie = 7.292_115e-5;
    let arm = arms.iter().map(|r| r.abs().sum()).fold(0.0, f64::max);
    let mut tracker = Tracker::new();
    let (mut worst_g, mut worst_a) = (0.0f64, 0.0f64);
    // The previous sample's ω', size effect, q and ω' × Δv'.
    let mut last: Option<[Vector3<f64>; 4]> = None;
    for k in 0..log.len() {
        let (s, r) = (&log[k], &reference[k]);
        let dt = s.dt;
        let w = r.dtheta / dt;
        let q = k2.component_mul(&r.dv.component_mul(&r.dv)) / dt + asym.component_mul(&r.dv.abs());
        let wxf = w.cross(&r.dv);
        let even = k > 0 && ((s.t - log[k - 1].t) - dt).abs() < 1e-6 * dt;
        let [w_prev, size_prev, q_prev, wxf_prev] = last.unwrap_or([w, Vector3::zeros(), q, wxf]);
        let dw = w - w_prev;
        let tracked = tracker.change(&w, s.t, dt);
        let size =
            Vector3::from_fn(|i, _| (dw.cross(&arms[i]) + w.cross(&w.cross(&arms[i])) * dt)[i]);
        last = Some([w, size, q, wxf]);
        if !even {
            continue;
        }
        let raw_minus = (s.dv - r.dv).amax();
        let ts = dt;
        let v1 = s.dv - psins.ka2.component_mul(&s.dv.component_mul(&s.dv)) / ts;
        let v2 = v1 - psins.kap.component_mul(&v1.abs());
        let bound_a = 2.0
            * (a * size.amax()
                + a * q.amax()
                + (k2.amax() * (s.dv.amax() + r.dv.amax()) / dt + asym.amax()) * raw_minus
                + tau / dt * ((size - size_prev).amax() + (q - q_prev).amax())
                + tau * w_ie * r.dv.amax()
                + tau * (wxf - wxf_prev).amax()
                + tau * a * wxf.amax()
                + 0.5 * tau * tau * (w.norm_squared() + dw.amax() / dt) * r.dv.amax()
                + arm * (dw - tracked).amax())
            + 1e-12 * r.dv.amax();
        let bound_g = 2.0 * mgg * (v2 - r.dv).amax() + 1e-12 * r.dtheta.amax();
        worst_a = worst_a.max((got[k].dv - r.dv).amax() / bound_a);
        worst_g = worst_g.max((got[k].dtheta - r.dtheta).amax() / bound_g);
    }
    (worst_g, worst_a)
}

/// The signs and order of PSINS's Ka2, Kap, tGA and gSens: a log of a unit
/// with every term PSINS has (noise-free, so that the bounds are those of
/// the formulas), compensated by PSINS's formula with the exported text,
/// matches `apply` within the bound of PSINS's first-order
/// approximations; with any one of the four signs flipped, or gSens
/// transposed, it does not.
#[test]
fn psins_own_compensation_with_the_extended_terms_matches_apply() {
    let plan = three_axis_plan();
    let mut unit = UnitSpec::preset("mems-46").unwrap();
    unit.noise = false;
    let mut truth = sim::draw_truth(&plan, &unit, 11);
    let p = &mut truth.params;
    for i in 9..15 {
        p[i] = 0.015 * ((i as f64) * 1.3).sin();
    }
    // Extended terms a few times the MEMS priors, of mixed signs, G
    // asymmetric so that a transposed block shows; no gyro asymmetry
    // (PSINS's file has no field for it).
    let ug_g2 = 1e-6 / PSINS_G0;
    let dph_g = std::f64::consts::PI / 180.0 / 3600.0 / PSINS_G0;
    let set = |p: &mut ParamVector, name: &str, v: f64| {
        p[sinscal::imu::Param::from_name(name).unwrap().index()] = v
    };
    for (n, v) in [("k2_x", 300.0), ("k2_y", -200.0), ("k2_z", 250.0)] {
        set(p, n, v * ug_g2);
    }
    for (n, v) in [("as_x", 600.0), ("as_y", -500.0), ("as_z", 400.0)] {
        set(p, n, v * 1e-6);
    }
    for n in ["asg_x", "asg_y", "asg_z"] {
        set(p, n, 0.0);
    }
    let gs = [30.0, -10.0, 5.0, 20.0, -25.0, 15.0, -40.0, 8.0, 12.0];
    let gi = sinscal::imu::Param::GsXx.index();
    for (k, v) in gs.iter().enumerate() {
        p[gi + k] = v * dph_g;
    }
    set(p, "tau_ga", 1.5e-3);
    let p = truth.params;
    let (_, log) = common::simulate_truth_to_vec(&plan, &unit, &truth, 11);
    let e = CompensationExport::from_estimates(&p, "cal.json").unwrap();
    let text = e.to_psins_text();
    let psins = PsinsFile::parse(&text);
    let reference = apply(&p, &log);
    let (g, a) = psins_excess(&psins, &e, &log, &reference);
    println!("PSINS formula vs apply, difference / stated bound: gyro {g:.3}, accel {a:.3}");
    assert!(g <= 1.0 && a <= 1.0, "gyro {g}, accel {a}");
    // Each sign and the gSens layout matter: the wrong one is far outside.
    let mut wrong = Vec::new();
    for what in ["Ka2", "Kap", "tGA", "gSens", "gSens'"] {
        let mut f = psins;
        match what {
            "Ka2" => f.ka2 = -f.ka2,
            "Kap" => f.kap = -f.kap,
            "tGA" => f.tga = -f.tga,
            "gSens" => f.gsens = -f.gsens,
            _ => f.gsens = f.gsens.transpose(),
        }
        let (g, a) = psins_excess(&f, &e, &log, &reference);
        println!("{what} wrong: gyro {g:.1}, accel {a:.1} times the bound");
        if g.max(a) <= 3.0 {
            wrong.push(what);
        }
    }
    assert!(wrong.is_empty(), "not distinguished: {wrong:?}");
}
