//! Schuler oscillation: an initial tilt error of an error-free unit at rest
//! makes the velocity error oscillate with the Schuler period 2π√(R/g)
//! (≈ 84.4 min at the default site, `Site::schuler_period_s`).
//!
//! Physics (docs/model.md §3 with δV and φ only): δV̇_N = g φ_E and φ̇_E = −δV_N/R
//! close a loop of frequency ω_s = √(g/R). The Coriolis terms ∓2Ω sinL δV and
//! the Ω sinL φ couplings make it a Foucault pendulum: with u = δV_E + iδV_N
//! the horizontal error obeys, to first order, ü + 2iΩ sinL u̇ + ω_s² u = 0 —
//! two circular modes of frequencies ω' ± Ω sinL with
//! ω' = √(ω_s² + Ω²sin²L). (The full 7-state model of docs/model.md §3 has exactly
//! this pair, split by 2Ω sinL, plus a zero and a 24 h Earth-rate mode; its
//! carrier agrees with ω' to 2e-7 at the default site.) In a fixed channel
//! (V_N alone) the signal is a carrier at ω' under the envelope
//! cos(Ω sinL·t), which changes sign every π/(Ω sinL) ≈ 14.5 h; the plane of
//! oscillation turns clockwise (from above, northern hemisphere) at Ω sinL.
//! So we undo that rotation, W = e^{+iΩ sinL·t}(V_E + iV_N), and take the
//! component of W along the initial direction of oscillation: A·sin(ω't)
//! plus small terms (the 24 h mode excited by the initial tilt, and, because
//! R_M ≠ R_N and the azimuth coupling, slightly elliptical modes that leave
//! sidebands at ω' ± 2Ω sinL).
//!
//! Two measurements over 24 h (17 Schuler periods):
//! - the zero crossings of that component, within 0.5 % of 2π√(R/g);
//! - a least-squares fit of the component with the carrier, its two
//!   sidebands and the slow modes, whose period must match 2π/ω' to 1e-5 —
//!   sharp enough to tell ω' from ω_s (1.2e-3 apart).
//!
//! Without the demodulation, the zero crossings of V_N alone over 24 h give
//! 4807 s, 5 % off: the envelope's sign changes each eat half a period.

use nalgebra::{Complex, DMatrix, DVector, Matrix3, Rotation3, SMatrix, Vector3};
use sinscal::earth::WGS84_OMEGA;
use sinscal::imu::UnitSpec;
use sinscal::nav::Navigator;
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common::plans::{rest, Bench};

/// Ideal unit at rest, z up, sampled at 50 Hz (at rest the increments are
/// exact at any rate and the navigator has no coning or sculling to do),
/// navigating 24 h.
fn plan() -> Plan {
    let bench = Bench::at(50.0).still().gap_align_nav_s(1.0, 1.0, 86400.0);
    bench.plan("test", &[rest("E=+x N=+y U=+z")])
}

/// (t since navigation start, V_E, V_N) every 0.1 s.
fn navigate_with_tilt(plan: &Plan, phi0: Vector3<f64>) -> Vec<(f64, f64, f64)> {
    let unit = UnitSpec::preset("ideal").unwrap();
    let truth = sim::draw_truth(plan, &unit, 5);
    let op = &plan.operations[0];
    assert_eq!(op.start, 0.0, "the plan starts on the sample grid");
    let c_true: Matrix3<f64> = sim::true_attitude(plan, &truth, 0, op.nav_start());
    // C̃ = exp(−[φ₀×])·C, i.e. (I − [φ₀×])C to first order.
    let c0 = Rotation3::from_scaled_axis(-phi0).into_inner() * c_true;
    let check = sinscal::nav::attitude_error(&c0, &c_true);
    assert!((check - phi0).norm() < 1e-12);
    let mut nav = Navigator::new(plan.site, plan.gravity, &c0);
    let t_nav = op.nav_start();
    let mut out = Vec::with_capacity(870_000);
    let mut n = 0usize;
    sim::simulate(plan, &unit, &truth, 5, |s| {
        if s.t > t_nav + 1e-9 {
            nav.step(s);
            n += 1;
            if n.is_multiple_of(5) {
                out.push((s.t - t_nav, nav.v.x, nav.v.y));
            }
        }
        Ok::<(), ()>(())
    })
    .unwrap();
    out
}

/// Zero crossings of y(t) (sign changes), linearly interpolated. Near a
/// zero of A·sin the curvature vanishes, so the interpolation error is
/// ~ω³h³/(12ω) — nothing at h = 0.1 s.
fn zero_crossings(ts: &[f64], ys: &[f64]) -> Vec<f64> {
    let mut z = Vec::new();
    for i in 1..ts.len() {
        let (y0, y1) = (ys[i - 1], ys[i]);
        if (y0 < 0.0) != (y1 < 0.0) && y0 != y1 {
            z.push(ts[i - 1] + (ts[i] - ts[i - 1]) * y0 / (y0 - y1));
        }
    }
    z
}

/// Period from evenly spaced half-period crossings: least-squares slope of
/// t_k against k, times two.
fn period_from_crossings(z: &[f64]) -> f64 {
    let n = z.len() as f64;
    let km = (n - 1.0) / 2.0;
    let tm = z.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, t) in z.iter().enumerate() {
        sxy += (k as f64 - km) * (t - tm);
        sxx += (k as f64 - km).powi(2);
    }
    2.0 * sxy / sxx
}

/// The Schuler-band eigenfrequencies of the docs/model.md §3 7-state model at the
/// site (state δx_E, δx_N, δV_E, δV_N, φ_E, φ_N, φ_U), ascending.
fn model_frequencies(plan: &Plan) -> Vec<f64> {
    let l = plan.site.lat_rad;
    let (s, c) = (WGS84_OMEGA * l.sin(), WGS84_OMEGA * l.cos());
    let (g, rm, rn) = (
        plan.gravity,
        plan.site.r_meridian(),
        plan.site.r_prime_vertical(),
    );
    let mut a = SMatrix::<f64, 7, 7>::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 3)] = 2.0 * s;
    a[(2, 5)] = -g;
    a[(3, 2)] = -2.0 * s;
    a[(3, 4)] = g;
    a[(4, 3)] = -1.0 / rm;
    a[(4, 5)] = s;
    a[(4, 6)] = -c;
    a[(5, 2)] = 1.0 / rn;
    a[(5, 1)] = -s / rm;
    a[(5, 4)] = -s;
    a[(6, 2)] = l.tan() / rn;
    a[(6, 1)] = c / rm;
    a[(6, 4)] = c;
    let ev: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    let ws = (g / (rm * rn).sqrt()).sqrt();
    let mut f: Vec<f64> = ev
        .iter()
        .filter(|e| e.im > 0.0 && (e.im - ws).abs() < 0.2 * ws)
        .map(|e| e.im)
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// Least-squares fit of y(t) by a sinusoid at ω with sidebands at ω + d
/// (d in `side`), sinusoids at the known slow frequencies `slow`, and a
/// constant: returns the ω that minimizes the residual (golden section on
/// ω₀·[0.98, 1.02]; the residual is unimodal there) and the carrier's
/// amplitude. Uses every 50th point (5 s; the carrier period is 5062 s).
fn fit_frequency(ts: &[f64], ys: &[f64], w0: f64, slow: &[f64], side: &[f64]) -> (f64, f64) {
    let idx: Vec<usize> = (0..ts.len()).step_by(50).collect();
    let y = DVector::from_iterator(idx.len(), idx.iter().map(|&i| ys[i]));
    let solve = |w: f64| -> (f64, f64) {
        let mut freqs = vec![w];
        freqs.extend(side.iter().map(|d| w + d));
        freqs.extend_from_slice(slow);
        let a = DMatrix::from_fn(idx.len(), 1 + 2 * freqs.len(), |i, j| {
            let t = ts[idx[i]];
            match j {
                0 => 1.0,
                j if j % 2 == 1 => (freqs[j / 2] * t).sin(),
                j => (freqs[j / 2 - 1] * t).cos(),
            }
        });
        let qr = a.clone().qr();
        let c = qr
            .r()
            .solve_upper_triangular(&(qr.q().transpose() * &y))
            .unwrap();
        ((&y - a * &c).norm_squared(), c[1].hypot(c[2]))
    };
    let (mut lo, mut hi) = (0.98 * w0, 1.02 * w0);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..50 {
        let m1 = hi - gr * (hi - lo);
        let m2 = lo + gr * (hi - lo);
        if solve(m1).0 < solve(m2).0 {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let w = 0.5 * (lo + hi);
    (w, solve(w).1)
}

fn check(label: &str, phi0: Vector3<f64>, along_north: bool) {
    let plan = plan();
    let two_pi = 2.0 * std::f64::consts::PI;
    let os = WGS84_OMEGA * plan.site.lat_rad.sin();
    let rec = navigate_with_tilt(&plan, phi0);
    let ts: Vec<f64> = rec.iter().map(|r| r.0).collect();
    // Component of W = e^{iΩ sinL t}(V_E + iV_N) along the initial direction
    // of oscillation: Im W = V_N cos + V_E sin (a tilt about E drives V_N),
    // Re W = V_E cos − V_N sin (a tilt about N drives V_E).
    let demod: Vec<f64> = rec
        .iter()
        .map(|&(t, ve, vn)| {
            let (sn, cs) = (os * t).sin_cos();
            if along_north {
                vn * cs + ve * sn
            } else {
                ve * cs - vn * sn
            }
        })
        .collect();
    let raw: Vec<f64> = rec
        .iter()
        .map(|r| if along_north { r.2 } else { r.1 })
        .collect();
    let z = zero_crossings(&ts, &demod);
    let t_cross = period_from_crossings(&z);
    let t_raw = period_from_crossings(&zero_crossings(&ts, &raw));
    let t_schuler = plan.site.schuler_period_s();
    let ws = two_pi / t_schuler;
    let w_foucault = (ws * ws + os * os).sqrt();
    let f = model_frequencies(&plan);
    assert_eq!(f.len(), 2, "two Schuler-band modes: {f:?}");
    let w_model = 0.5 * (f[0] + f[1]);
    // The model's split is the Foucault 2Ω sinL and its carrier is ω'.
    assert!(
        ((f[1] - f[0]) - 2.0 * os).abs() < 1e-3 * 2.0 * os,
        "split {f:?}"
    );
    assert!((w_model - w_foucault).abs() < 1e-6 * w_foucault);
    let (w_fit, amp) = fit_frequency(
        &ts,
        &demod,
        ws,
        &[os, WGS84_OMEGA + os, WGS84_OMEGA - os],
        &[2.0 * os, -2.0 * os],
    );
    let t_fit = two_pi / w_fit;
    let amp_pred = plan.gravity * phi0.norm() / w_foucault;
    eprintln!(
        "{label}: period from {} zero crossings {t_cross:.3} s, from the fit {t_fit:.4} s \
         (raw channel crossings {t_raw:.1} s); 2π√(R/g) = {t_schuler:.3} s, \
         2π/√(ω_s² + Ω²sin²L) = {:.4} s, docs/model.md §3 model carrier {:.4} s; \
         amplitude {amp:.6} m/s vs gφ₀/ω' {amp_pred:.6}",
        z.len(),
        two_pi / w_foucault,
        two_pi / w_model,
    );
    assert!(
        z.len() >= 30,
        "17 periods give 34 crossings, got {}",
        z.len()
    );
    // The requirement: the Schuler period within 0.5 %. The physical
    // difference is the Foucault shift, 1.2e-3, and the crossings are moved
    // by the slow mode and the sidebands by up to ~40 s each (5e-5 of the
    // period once averaged over 34 crossings).
    assert!(
        (t_cross - t_schuler).abs() <= 5e-3 * t_schuler,
        "{label}: period {t_cross} s vs Schuler {t_schuler} s"
    );
    // The fit contains every mode of the linear model, so it is limited by
    // what the linear model leaves out: nonlinearity (|φ| ~ 1e-4, δL ~ 1e-4:
    // ~1e-8 relative) and the navigator's round-off. 1e-5 (0.05 s) leaves a
    // margin; the Foucault shift that it resolves is 120 times larger.
    assert!(
        (t_fit - two_pi / w_foucault).abs() <= 1e-5 * t_fit,
        "{label}: fitted period {t_fit} s vs 2π/ω' {} s",
        two_pi / w_foucault
    );
    // Carrier amplitude: δV̇ = gφ with φ(0) = φ₀ gives gφ₀/ω' to first
    // order; 1 %: the share of the other modes in the initial condition
    // (the 24 h mode takes ~(Ω/ω_s)² of it, the sidebands ~1e-3).
    assert!(
        (amp - amp_pred).abs() <= 0.01 * amp_pred,
        "{label}: amplitude {amp} vs {amp_pred}"
    );
}

#[test]
fn tilt_about_east_oscillates_with_schuler_period() {
    check("φ_E = 1e-4", Vector3::new(1e-4, 0.0, 0.0), true);
}

#[test]
fn tilt_about_north_oscillates_with_schuler_period() {
    check("φ_N = 1e-4", Vector3::new(0.0, 1e-4, 0.0), false);
}
