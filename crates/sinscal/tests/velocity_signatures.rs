//! Velocity signatures of each parameter group, against closed-form
//! first-order physics (docs/model.md §3 error equations, docs/model.md §2 error model).
//!
//! Every case: self-alignment at rest (which absorbs the at-rest horizontal
//! specific-force error into the tilt, φ_N = Δf_E/g, φ_E = −Δf_N/g, and the
//! east gyro error into the heading), then a turn on the bench, then rest.
//! The velocity the unit outputs is its error. Each case is checked twice:
//!
//! - against the textbook closed form (e.g. slope −2b after a 180° turn
//!   of a horizontal accelerometer bias), with a tolerance that bounds what
//!   the closed form leaves out over the fit window — Schuler (a constant
//!   slope a becomes a·sin(ω_s t)/ω_s: a least-squares line over [0, T] sees
//!   a(1 − 0.15(ω_s T)²), 8e-4 short for T = 60 s) and the Earth-rate
//!   couplings (Coriolis 2Ω sinL δV, Ω sinL φ, Ω cosL φ_U: ~Ω sinL·T ≈ 4e-3 of
//!   the signal into the other channel);
//! - against the same closed form with those first-order terms added
//!   explicitly (`Earth::rest_slope`, the drift of the tilt in the rotating
//!   frame, the heading's rotation of the step), which leaves only second-
//!   order terms and allows tolerances of ~1e-4 of the signal.
//!
//! The expected numbers are derived in the comments of each test.

use crate::common;
use crate::common::plans::{turn, Bench};

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use sinscal::earth::WGS84_OMEGA;
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::nav::{attitude_error, NavRecord};
use sinscal::plan::Plan;
use sinscal::sim::{self, Truth};

/// Bound of the worst |slope − first order| / |step| over the accelerometer
/// cases: the second-order terms left out of `Earth::rest_slope` (each
/// ≤ 3e-5 of the step) and of the step's resolution (|φ|² ~ 1e-6).
const ACCEL_RELATIVE: f64 = 1e-4;

/// Bound of the worst |slope − first order| / |g Δφ| over the gyro cases
/// (10σ errors, 90° turns): second order in the attitude error, |φ|²/|Δφ|
/// ≤ 2e-3 (|φ| ≤ 1.6e-3 rad), and the Earth-rate couplings during the
/// turn, Ω·T_turn ≈ 2.4e-4.
const GYRO_RELATIVE: f64 = 3e-3;

/// Ten times the nav-grade prior σ of a parameter.
fn ten_sigma(q: Param) -> f64 {
    10.0 * UnitSpec::preset("nav").unwrap().prior_sigma[q.index()]
}

struct Run {
    plan: Plan,
    truth: Truth,
    records: Vec<NavRecord>,
}

fn simulate_and_navigate(plan: Plan, truth_p: ParamVector) -> Run {
    let unit = common::unit_with_errors(truth_p);
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 3);
    let out = common::navigate(&run.plan, &samples);
    Run {
        plan: run.plan,
        truth,
        records: out.records,
    }
}

fn one(q: Param, value: f64) -> ParamVector {
    let mut p = ParamVector::zeros();
    p[q.index()] = value;
    p
}

/// Horizontal velocity (E, N) of the record of operation k nearest to t.
fn velocity_at(run: &Run, k: usize, t: f64) -> Vector3<f64> {
    let r = run
        .records
        .iter()
        .filter(|r| r.op == k)
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .unwrap();
    assert!(
        (r.t - t).abs() < 1e-6,
        "no output at t = {t} (nearest {})",
        r.t
    );
    Vector3::new(r.v_e, r.v_n, 0.0)
}

/// Attitude error φ (nav frame) of the record of operation k nearest to t.
fn phi_at(run: &Run, k: usize, t: f64) -> Vector3<f64> {
    let r = run
        .records
        .iter()
        .filter(|r| r.op == k)
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .unwrap();
    assert!(
        (r.t - t).abs() < 1e-6,
        "no output at t = {t} (nearest {})",
        r.t
    );
    let c_true = sim::true_attitude(&run.plan, &run.truth, k, r.t);
    attitude_error(&r.attitude.to_rotation_matrix().into_inner(), &c_true)
}

/// Least-squares polynomial fit of degree `deg` to V_E and V_N of operation
/// k over t ∈ [t0, t1], in τ = t − t0. Returns the coefficients (E, N).
fn fit(run: &Run, k: usize, t0: f64, t1: f64, deg: usize) -> (DVector<f64>, DVector<f64>) {
    let rs: Vec<&NavRecord> = run
        .records
        .iter()
        .filter(|r| r.op == k && r.t >= t0 - 1e-9 && r.t <= t1 + 1e-9)
        .collect();
    assert!(rs.len() > 10 * (deg + 1));
    let a = DMatrix::from_fn(rs.len(), deg + 1, |i, j| (rs[i].t - t0).powi(j as i32));
    let ve = DVector::from_iterator(rs.len(), rs.iter().map(|r| r.v_e));
    let vn = DVector::from_iterator(rs.len(), rs.iter().map(|r| r.v_n));
    let qr = a.qr();
    let solve = |b: &DVector<f64>| {
        let qtb = qr.q().transpose() * b;
        qr.r().solve_upper_triangular(&qtb).unwrap()
    };
    (solve(&ve), solve(&vn))
}

// ------------------------------------------------------------------------
// First-order physics shared by the cases.

/// Instrument errors (f̃ − f, ω̃ − ω) in body axes from the docs/model.md §2 model,
/// written out term by term, for a body at rest (ω̇ = 0).
fn body_errors_at_rest(
    v: &ParamVector,
    f: &Vector3<f64>,
    w: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    use Param::*;
    let p = |q: Param| v[q.index()];
    let df = Vector3::new(
        p(BAx) + p(SAx) * f.x + p(RhoXy) * w.x * w.y + p(RhoXz) * w.x * w.z,
        p(BAy) + p(SAy) * f.y + p(GammaAYx) * f.x + p(RhoYx) * w.y * w.x + p(RhoYz) * w.y * w.z,
        p(BAz)
            + p(SAz) * f.z
            + p(GammaAZx) * f.x
            + p(GammaAZy) * f.y
            + p(RhoZx) * w.z * w.x
            + p(RhoZy) * w.z * w.y,
    );
    let dw = Vector3::new(
        p(BGx) + p(SGx) * w.x + p(GammaGXy) * w.y + p(GammaGXz) * w.z,
        p(BGy) + p(SGy) * w.y + p(GammaGYx) * w.x + p(GammaGYz) * w.z,
        p(BGz) + p(SGz) * w.z + p(GammaGZx) * w.x + p(GammaGZy) * w.y,
    );
    (df, dw)
}

/// The bench site's numbers the error equations need.
struct Earth {
    g: f64,
    /// Ω sinL, Ω cosL.
    os: f64,
    oc: f64,
    tan_l: f64,
    /// Schuler ω² of the E channel (g/R_N) and of the N channel (g/R_M).
    ws2_e: f64,
    ws2_n: f64,
}

impl Earth {
    fn of(plan: &Plan) -> Earth {
        let l = plan.site.lat_rad;
        Earth {
            g: plan.gravity,
            os: WGS84_OMEGA * l.sin(),
            oc: WGS84_OMEGA * l.cos(),
            tan_l: l.tan(),
            ws2_e: plan.gravity / plan.site.r_prime_vertical(),
            ws2_n: plan.gravity / plan.site.r_meridian(),
        }
    }

    /// Nav-frame errors (Δf, Δω) at rest in attitude `c`.
    fn nav_errors(&self, p: &ParamVector, c: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let w_ie = Vector3::new(0.0, self.oc, self.os);
        let (df, dw) = body_errors_at_rest(
            p,
            &(c.transpose() * Vector3::new(0.0, 0.0, self.g)),
            &(c.transpose() * w_ie),
        );
        (c * df, c * dw)
    }

    /// docs/model.md §3 alignment links (verified in tests/alignment.rs).
    fn aligned_phi(&self, df: &Vector3<f64>, dw: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            -df.y / self.g,
            df.x / self.g,
            self.tan_l * df.x / self.g - dw.x / self.oc,
        )
    }

    /// φ̇ at rest with δV = δx = 0 (docs/model.md §3):
    /// (Ω sinL φ_N − Ω cosL φ_U − Δω_E, −Ω sinL φ_E − Δω_N, Ω cosL φ_E − Δω_U).
    fn tilt_rate(&self, phi: &Vector3<f64>, dw: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.os * phi.y - self.oc * phi.z - dw.x,
            -self.os * phi.x - dw.y,
            self.oc * phi.x - dw.z,
        )
    }

    /// δV̇_h = (−g φ_N, g φ_E) for a tilt (or tilt rate).
    fn accel_of_tilt(&self, phi: &Vector3<f64>) -> [f64; 2] {
        [-self.g * phi.y, self.g * phi.x]
    }

    /// Least-squares slope over a rest window [0, T] after the turn, to first
    /// order in Ω and ω_s², for δV(τ) driven by the constant acceleration `a`
    /// plus `d`·τ (a tilt drifting at constant rate), from δV(0) = `v0`:
    ///
    /// - the line's slope is a + d·T/2 (a least-squares line sees τ² as T·τ);
    /// - Schuler: φ picks up ∫δV/R, so δV̇_E −= ω_s²∫δV_E: slope
    ///   −ω_s²(v0·T/2 + 0.15·a·T²) (τ³ is seen as 0.9T²·τ);
    /// - Coriolis δV̇_E = +2Ω sinL δV_N, δV̇_N = −2Ω sinL δV_E: slope
    ///   ±(2Ω sinL v0 + Ω sinL a T) from the other channel.
    ///
    /// Left out (second order): Ω²T², ω_s²Ω T³, (ω_s T)⁴ — all below 1e-4 of
    /// the main term over 60 s — and the δx terms (Ω sinL δx_N/R ~ 1e-11 rad/s).
    fn rest_slope(&self, a: [f64; 2], d: [f64; 2], v0: [f64; 2], t: f64) -> [f64; 2] {
        [
            a[0] + d[0] * t / 2.0 - self.ws2_e * (v0[0] * t / 2.0 + 0.15 * a[0] * t * t)
                + 2.0 * self.os * v0[1]
                + self.os * a[1] * t,
            a[1] + d[1] * t / 2.0
                - self.ws2_n * (v0[1] * t / 2.0 + 0.15 * a[1] * t * t)
                - 2.0 * self.os * v0[0]
                - self.os * a[0] * t,
        ]
    }
}

/// First record of operation k at or after t.
fn first_record_from(run: &Run, k: usize, t: f64) -> &NavRecord {
    run.records
        .iter()
        .find(|r| r.op == k && r.t >= t - 1e-9)
        .unwrap()
}

// ------------------------------------------------------------------------
// Accelerometer errors: a 180° turn about the vertical.
//
// A turn about U leaves the body-frame specific force (gravity along the
// axis) and hence δf_b unchanged, while the horizontal rows of C change sign:
// Δf_h(after) = −Δf_h(before). The alignment set −g×φ to cancel
// Δf_h(before), and φ does not move through the turn (exact gyros), so after
// the turn
//     δV̇_h = Δf_h(after) − Δf_h(before) = −2 Δf_h(before)  =: s.
// Exactly (E = C̃Cᵀ constant, the computed up along f̃ before the turn), the
// step is resolved in the computed frame: δV̇_h = [E s]_h, and with
// E ≈ I − [φ×] the heading error φ_U rotates it into the other channel:
// (s_E + φ_U s_N, s_N − φ_U s_E). This is the second-order term that matters
// here (φ_U = tanL·Δf_E/g ~ 1.5e-3).
//
// The tilt φ(0) is not at rest in the rotating Earth frame: φ̇_N = −Ω sinL φ_E
// with φ_E(0) = −Δf_N/g drifts from the navigation start t₀ on (the Δf_E part
// does not drift: the tanL term of φ_U(0) cancels Ω sinL φ_N in φ̇_E). So
// before the turn δV_E = −Ω sinL Δf_N (t − t₀)²/2, and after it the slope
// gains d·(t_e − t₀ + T/2) with d = (−g φ̇_N, g φ̇_E).

/// The bench of the single-turn cases: no base vibration, 60 s
/// alignments, `nav_s` of navigation.
fn still_bench(nav_s: f64) -> Bench {
    Bench::at(400.0).still().gap_align_nav_s(1.0, 60.0, nav_s)
}

fn vertical_turn_plan(orientation: &str, tilt: Option<&str>) -> Plan {
    let op = turn(orientation, "U", 180.0).pre_s(10.0);
    let op = match tilt {
        Some(t) => op.tilt(t),
        None => op,
    };
    still_bench(60.0).plan("test", &[op])
}

/// Runs a vertical-turn case: checks the closed-form slope `closed` (E, N)
/// against the first-order one built from the analytic Δf, the
/// velocity before the turn, and the post-turn slope with its Earth-rate
/// and Schuler terms.
fn check_vertical_turn(
    label: &str,
    orientation: &str,
    tilt: Option<&str>,
    p: ParamVector,
    closed: [f64; 2],
    worst: &mut f64,
) {
    let run = simulate_and_navigate(vertical_turn_plan(orientation, tilt), p);
    let e = Earth::of(&run.plan);
    let op = &run.plan.operations[0];
    let c0: Matrix3<f64> = op.initial.into_inner();
    let c1 = Rotation3::from_axis_angle(&op.steps[0].enu_axis, op.steps[0].profile.angle)
        .into_inner()
        * c0;
    let (df0, dw0) = e.nav_errors(&p, &c0);
    let (df1, _) = e.nav_errors(&p, &c1);
    let phi0 = e.aligned_phi(&df0, &dw0);
    let s = [df1.x - df0.x, df1.y - df0.y];
    // The closed form is the first-order step s itself.
    let scale = closed[0].hypot(closed[1]);
    assert!(
        (s[0] - closed[0]).abs() <= 1e-9 * scale + 1e-12
            && (s[1] - closed[1]).abs() <= 1e-9 * scale + 1e-12,
        "{label}: analytic step {s:?} is not the closed form {closed:?}"
    );
    let d = e.accel_of_tilt(&e.tilt_rate(&phi0, &dw0));

    // Before the turn: δV = d (t − t₀)²/2.
    let t_pre = op.turn_start() - op.nav_start();
    let v_pre = velocity_at(&run, 0, op.turn_start());
    let v_pre_pred = [d[0] * t_pre * t_pre / 2.0, d[1] * t_pre * t_pre / 2.0];
    // 1 % of it (Coriolis acting on it, Ω sinL·t ~ 1e-3, and Ω²t²), plus the
    // second-order tilt drift Ω|φ(0)|² (e.g. φ̇ ∋ Ω φ_N φ_U), which moves the
    // velocity by g·Ω|φ(0)|²·t²/2 (1.2e-7 m/s for b_ax at 10σ over 10 s).
    let phi2 = phi0.norm_squared();
    for i in 0..2 {
        let tol =
            0.01 * v_pre_pred[i].abs() + e.g * WGS84_OMEGA * phi2 * t_pre * t_pre / 2.0 + 1e-10;
        assert!(
            (v_pre[i] - v_pre_pred[i]).abs() <= tol,
            "{label}: V before turn {v_pre:?}, predicted {v_pre_pred:?}, tol {tol:.2e}"
        );
    }

    let r0 = first_record_from(&run, 0, op.turn_end());
    let (ce, cn) = fit(&run, 0, r0.t, op.end(), 1);
    let window = op.end() - r0.t;
    let v0 = [ce[0], cn[0]];
    let since_t0 = r0.t - op.nav_start();
    let a = [
        s[0] + phi0.z * s[1] + d[0] * since_t0,
        s[1] - phi0.z * s[0] + d[1] * since_t0,
    ];
    let pred = e.rest_slope(a, d, v0, window);
    let slope = [ce[1], cn[1]];
    let err = (slope[0] - pred[0]).hypot(slope[1] - pred[1]);
    eprintln!(
        "{label}: slope E {:+.6e} N {:+.6e}; closed form {:+.6e} {:+.6e}; first order {:+.6e} {:+.6e} m/s² (|diff| {err:.2e}); V before turn {:+.3e} {:+.3e}",
        slope[0], slope[1], closed[0], closed[1], pred[0], pred[1], v_pre[0], v_pre[1]
    );
    // 1e-4 of the step: the second-order terms left out of `rest_slope`
    // (each ≤ 3e-5 of it here, see there) and of the step's resolution
    // (|φ|² ~ 1e-6); 2e-7 m/s²: the Ω² drift of the tilt over the 130 s of
    // navigation, Ω²·|Δf|/g·g·t ≈ 5e-9·1e-2·130 ≈ 7e-9, and the navigator's
    // own error, with margin.
    let tol = 1e-4 * scale + 2e-7;
    assert!(err <= tol, "{label}: slope {slope:?}, first-order prediction {pred:?} (closed form {closed:?}), |diff| {err:.3e} > {tol:.3e}");
    // The closed form alone: what it leaves out is the Schuler shortening
    // 0.15(ω_s T)² = 8e-4 of it, the cross-channel Coriolis Ω sinL·T·|s|
    // ≈ 3.6e-3 of it and the heading rotation φ_U·|s|; 1 % bounds them.
    let err_closed = (slope[0] - closed[0]).hypot(slope[1] - closed[1]);
    assert!(
        err_closed <= 0.01 * scale + 2e-7,
        "{label}: slope {slope:?} vs closed form {closed:?}"
    );
    if scale > 0.0 {
        *worst = worst.max(err / scale);
    }
}

#[test]
fn accelerometer_bias_doubles_after_vertical_turn() {
    let b = ten_sigma(Param::BAx);
    let mut worst: f64 = 0.0;
    // z up, x east: Δf_E(before) = b_ax → slope_E = −2 b_ax.
    check_vertical_turn(
        "b_ax z-up",
        "E=+x N=+y U=+z",
        None,
        one(Param::BAx, b),
        [-2.0 * b, 0.0],
        &mut worst,
    );
    // z up, y north: Δf_N(before) = b_ay → slope_N = −2 b_ay.
    check_vertical_turn(
        "b_ay z-up",
        "E=+x N=+y U=+z",
        None,
        one(Param::BAy, b),
        [0.0, -2.0 * b],
        &mut worst,
    );
    // x up, z north: Δf_N(before) = b_az → slope_N = −2 b_az.
    check_vertical_turn(
        "b_az x-up",
        "E=+y N=+z U=+x",
        None,
        one(Param::BAz, b),
        [0.0, -2.0 * b],
        &mut worst,
    );
    // The vertical accelerometer's bias leaves no horizontal trace.
    check_vertical_turn(
        "b_az z-up",
        "E=+x N=+y U=+z",
        None,
        one(Param::BAz, b),
        [0.0, 0.0],
        &mut worst,
    );
    eprintln!("accelerometer biases: worst |slope − first order| / |step| = {worst:.2e}");
    assert!(
        worst < ACCEL_RELATIVE,
        "accelerometer biases: {worst:.2e} of the step"
    );
}

#[test]
fn accelerometer_scale_factors_need_a_tilted_axis() {
    let s = ten_sigma(Param::SAx);
    let g = vertical_turn_plan("E=+x N=+y U=+z", None).gravity;
    let mut worst: f64 = 0.0;
    // z up tilted +45° about N: body z = (sin45, 0, cos45), body x =
    // (cos45, 0, −sin45) in ENU; f_b = g(−sin45, 0, cos45).
    // s_ax: δf_b = −s g sin45 e_x → Δf_E(before) = −s g sin45 cos45 = −s g/2
    //       → slope_E = +g s_ax.
    // s_az: δf_b = s g cos45 e_z → Δf_E(before) = +s g/2 → slope_E = −g s_az.
    // s_ay: body y is horizontal (N) and senses no gravity → nothing.
    let (o, t) = ("E=+x N=+y U=+z", Some("N+45"));
    check_vertical_turn(
        "s_ax tilted",
        o,
        t,
        one(Param::SAx, s),
        [g * s, 0.0],
        &mut worst,
    );
    check_vertical_turn(
        "s_ay tilted",
        o,
        t,
        one(Param::SAy, s),
        [0.0, 0.0],
        &mut worst,
    );
    check_vertical_turn(
        "s_az tilted",
        o,
        t,
        one(Param::SAz, s),
        [-g * s, 0.0],
        &mut worst,
    );
    // A common scale factor only rescales gravity, which is vertical
    // (docs/plan.md): no trace for any attitude. Here g(s_ax − s_az) = 0.
    let mut common = ParamVector::zeros();
    for q in [Param::SAx, Param::SAy, Param::SAz] {
        common[q.index()] = s;
    }
    check_vertical_turn("common s_a tilted", o, t, common, [0.0, 0.0], &mut worst);
    // Axis-aligned (z up): no scale factor has a trace.
    check_vertical_turn(
        "s_az z-up",
        "E=+x N=+y U=+z",
        None,
        one(Param::SAz, s),
        [0.0, 0.0],
        &mut worst,
    );
    eprintln!("accelerometer scale factors: worst |slope − first order| / |step| = {worst:.2e}");
    assert!(
        worst < ACCEL_RELATIVE,
        "accelerometer scale factors: {worst:.2e} of the step"
    );
}

#[test]
fn accelerometer_misalignments_after_vertical_turn() {
    let gam = ten_sigma(Param::GammaAYx);
    let g = vertical_turn_plan("E=+x N=+y U=+z", None).gravity;
    let mut worst: f64 = 0.0;
    // x up (E=+y N=+z U=+x): f_b = (g, 0, 0).
    // γa_yx: accel y reads γ f_x = γ g; y points E → Δf_E = γ g → slope_E = −2γg.
    check_vertical_turn(
        "gamma_a_yx x-up",
        "E=+y N=+z U=+x",
        None,
        one(Param::GammaAYx, gam),
        [-2.0 * gam * g, 0.0],
        &mut worst,
    );
    // γa_zx: accel z reads γ g; z points N → slope_N = −2γg.
    check_vertical_turn(
        "gamma_a_zx x-up",
        "E=+y N=+z U=+x",
        None,
        one(Param::GammaAZx, gam),
        [0.0, -2.0 * gam * g],
        &mut worst,
    );
    // y up (E=+z N=+x U=+y): f_b = (0, g, 0). γa_zy: accel z reads γ g;
    // z points E → slope_E = −2γg.
    check_vertical_turn(
        "gamma_a_zy y-up",
        "E=+z N=+x U=+y",
        None,
        one(Param::GammaAZy, gam),
        [-2.0 * gam * g, 0.0],
        &mut worst,
    );
    eprintln!("accelerometer misalignments: worst |slope − first order| / |step| = {worst:.2e}");
    assert!(
        worst < ACCEL_RELATIVE,
        "accelerometer misalignments: {worst:.2e} of the step"
    );
}

// ------------------------------------------------------------------------
// Gyro scale factors and misalignments: a 90° turn about a horizontal axis.
//
// With exact accelerometers, φ̇ = −Δω plus the Earth-rate couplings of
// `Earth::tilt_rate`. The turn adds Δφ_turn = −∫_turn C(t)(ω̃ − ω)_turn dt
// (closed form per case below; the Earth-rate part of ω̃ − ω is the at-rest
// Δω, averaged between its values before and after the turn). After the
// turn φ = φ(0) + φ̇_pre·(t_s − t₀) + Δφ_turn − Δω̄·T_turn, the velocity
// slope is δV̇_E = −g φ_N, δV̇_N = g φ_E, and φ keeps drifting at
// `tilt_rate(φ, Δω_after)`.

fn check_horizontal_turn(
    label: &str,
    orientation: &str,
    axis: &str,
    p: ParamVector,
    dphi_turn: Vector3<f64>,
    worst: &mut f64,
) {
    let plan = still_bench(60.0).plan("test", &[turn(orientation, axis, 90.0).pre_s(1.0)]);
    let run = simulate_and_navigate(plan, p);
    let e = Earth::of(&run.plan);
    let op = &run.plan.operations[0];
    let c0: Matrix3<f64> = op.initial.into_inner();
    let c1 = Rotation3::from_axis_angle(&op.steps[0].enu_axis, op.steps[0].profile.angle)
        .into_inner()
        * c0;
    let (df0, dw0) = e.nav_errors(&p, &c0);
    let (_, dw1) = e.nav_errors(&p, &c1);
    let phi0 = e.aligned_phi(&df0, &dw0);
    let t_turn = op.turn_end() - op.turn_start();
    let pre = op.turn_start() - op.nav_start();
    let phi_e = phi0 + e.tilt_rate(&phi0, &dw0) * pre + dphi_turn - (dw0 + dw1) * 0.5 * t_turn;
    let phi = phi_at(&run, 0, op.turn_end());
    // φ: left out are the Earth-rate couplings during the turn, ≤ Ω·|Δφ_turn|
    // ·T_turn (2.4e-7 rad for 1.6e-3 rad over 3.3 s), the error of averaging
    // the at-rest Δω over the turn (≤ |Δω_after − Δω_before|·T_turn/4), and
    // second order, |φ|² (2.5e-6 rad² → 2.5e-6 rad of 1.6e-3).
    let tol_phi = WGS84_OMEGA * dphi_turn.norm() * t_turn
        + (dw1 - dw0).norm() * t_turn / 4.0
        + phi_e.norm_squared()
        + 1e-9;
    eprintln!(
        "{label}: φ after turn {:+.6e} {:+.6e} {:+.6e}; predicted {:+.6e} {:+.6e} {:+.6e} (|diff| {:.2e}, tol {tol_phi:.2e})",
        phi.x, phi.y, phi.z, phi_e.x, phi_e.y, phi_e.z, (phi - phi_e).norm()
    );
    assert!(
        (phi - phi_e).norm() <= tol_phi,
        "{label}: φ {phi:?}, predicted {phi_e:?}"
    );

    let r0 = first_record_from(&run, 0, op.turn_end());
    let (ce, cn) = fit(&run, 0, r0.t, op.end(), 1);
    let window = op.end() - r0.t;
    let a = e.accel_of_tilt(&phi_e);
    let d = e.accel_of_tilt(&e.tilt_rate(&phi_e, &dw1));
    let pred = e.rest_slope(a, d, [ce[0], cn[0]], window);
    let closed = e.accel_of_tilt(&dphi_turn);
    let slope = [ce[1], cn[1]];
    let scale = closed[0].hypot(closed[1]);
    let err = (slope[0] - pred[0]).hypot(slope[1] - pred[1]);
    eprintln!(
        "{label}: slope E {:+.6e} N {:+.6e}; closed form {:+.6e} {:+.6e}; first order {:+.6e} {:+.6e} (|diff| {err:.2e})",
        slope[0], slope[1], closed[0], closed[1], pred[0], pred[1]
    );
    // g·tol_phi carries the tilt's tolerance into the slope; 1e-4 of the
    // slope and 2e-7 m/s² as for the accelerometer cases.
    let tol = e.g * tol_phi + 1e-4 * scale + 2e-7;
    assert!(
        err <= tol,
        "{label}: slope {slope:?}, first-order prediction {pred:?}, |diff| {err:.3e} > {tol:.3e}"
    );
    // Closed form alone (−g Δφ_N, g Δφ_E): 1 % covers Schuler (8e-4) and the
    // Earth-rate couplings over the window (Ω T ≈ 4e-3).
    let err_closed = (slope[0] - closed[0]).hypot(slope[1] - closed[1]);
    assert!(
        err_closed <= 0.01 * scale,
        "{label}: slope {slope:?} vs closed form {closed:?}"
    );
    *worst = worst.max(err / scale);
}

#[test]
fn gyro_scale_factor_over_a_horizontal_turn() {
    let s = ten_sigma(Param::SGx);
    let half_pi = std::f64::consts::FRAC_PI_2;
    let mut worst: f64 = 0.0;
    // z up, turn +90° about E = body x: gyro x reads θ̇(1 + s), so the
    // computed attitude turns s·π/2 too far about E: φ_E = −s π/2
    // (C̃ = R(E, sπ/2)C = (I − [φ×])C). Slope_N = g φ_E = −g s π/2.
    check_horizontal_turn(
        "s_gx z-up about E",
        "E=+x N=+y U=+z",
        "E",
        one(Param::SGx, s),
        Vector3::new(-s * half_pi, 0.0, 0.0),
        &mut worst,
    );
    // z up, turn about N = body y: φ_N = −s π/2, slope_E = +g s π/2. Gyro y
    // also sees Ω cosL (1 + s) throughout: a drift φ̇_N = −s Ω cosL that the
    // alignment does not see (docs/model.md §3 φ_U(0) uses Δω_E only).
    check_horizontal_turn(
        "s_gy z-up about N",
        "E=+x N=+y U=+z",
        "N",
        one(Param::SGy, s),
        Vector3::new(0.0, -s * half_pi, 0.0),
        &mut worst,
    );
    // x up (E=+y N=+z U=+x), turn about N = body z: φ_N = −s π/2.
    check_horizontal_turn(
        "s_gz x-up about N",
        "E=+y N=+z U=+x",
        "N",
        one(Param::SGz, s),
        Vector3::new(0.0, -s * half_pi, 0.0),
        &mut worst,
    );
    eprintln!("gyro scale factors: worst |slope − first order| / |g Δφ| = {worst:.2e}");
    assert!(
        worst < GYRO_RELATIVE,
        "gyro scale factors: {worst:.2e} of g·Δφ"
    );
}

#[test]
fn gyro_misalignment_over_a_horizontal_turn() {
    let gam = ten_sigma(Param::GammaGYx);
    let mut worst: f64 = 0.0;
    // z up, turn θ: 0 → 90° about E = body x, ω_x = θ̇ (the Earth rate has
    // no E component). R(E, θ) takes N to (0, cosθ, sinθ) and U to
    // (0, −sinθ, cosθ).
    // γg_yx: gyro y reads γ θ̇, Δω = γ θ̇ (0, cosθ, sinθ),
    //   ∫ = γ (0, 1, 1) → Δφ = (0, −γ, −γ); slope_E = −g φ_N = +g γ.
    check_horizontal_turn(
        "gamma_g_yx z-up about E",
        "E=+x N=+y U=+z",
        "E",
        one(Param::GammaGYx, gam),
        Vector3::new(0.0, -gam, -gam),
        &mut worst,
    );
    // γg_zx: gyro z reads γ θ̇, Δω = γ θ̇ (0, −sinθ, cosθ),
    //   ∫ = γ (0, −1, 1) → Δφ = (0, γ, −γ); slope_E = −g γ.
    check_horizontal_turn(
        "gamma_g_zx z-up about E",
        "E=+x N=+y U=+z",
        "E",
        one(Param::GammaGZx, gam),
        Vector3::new(0.0, gam, -gam),
        &mut worst,
    );
    // z up, turn about N = body y (ω_y = θ̇ + Ω cosL): R(N, θ) takes E to
    // (cosθ, 0, −sinθ), U to (sinθ, 0, cosθ).
    // γg_xy: gyro x reads γ ω_y. Its Earth-rate part γ Ω cosL is an east
    // gyro error at rest, seen by the alignment: φ_U(0) = −γ, and
    // compensated (φ̇_E = −Ω cosL φ_U − Δω_E = 0). The turn part
    // Δω = γ θ̇ (cosθ, 0, −sinθ), ∫ = γ (1, 0, −1), adds Δφ = (−γ, 0, γ):
    // after the turn φ = (−γ, 0, 0) — the heading error is undone. Gyro x
    // then points Down: Δω_E = 0 and φ_U = 0, so φ̇_E = 0 again.
    // Slope_N = g φ_E = −g γ.
    check_horizontal_turn(
        "gamma_g_xy z-up about N",
        "E=+x N=+y U=+z",
        "N",
        one(Param::GammaGXy, gam),
        Vector3::new(-gam, 0.0, gam),
        &mut worst,
    );
    eprintln!("gyro misalignments: worst |slope − first order| / |g Δφ| = {worst:.2e}");
    assert!(
        worst < GYRO_RELATIVE,
        "gyro misalignments: {worst:.2e} of g·Δφ"
    );
}

// ------------------------------------------------------------------------
// Gyro biases: the velocity grows quadratically.

/// A level unit at rest for `pre_s`, then a turn of `angle_deg` about U.
fn rest_and_turn(pre_s: f64, angle_deg: f64) -> Plan {
    still_bench(120.0).plan(
        "test",
        &[turn("E=+x N=+y U=+z", "U", angle_deg).pre_s(pre_s)],
    )
}

/// Least-squares quadratic coefficient of the Schuler response. For
/// δV̇ = g φ, φ̇ = −δV/R + r (r constant), δV = (g r/ω_s²)(1 − cos ω_s t) =
/// (g r/2) t²(1 − ω_s² t²/12 + …). The best quadratic to t⁴ on [0, T] has
/// t²-coefficient (12/7)T² (shifted Legendre P₄), so the fitted quadratic
/// coefficient is (g r/2)(1 − (ω_s T)²/7): −3.2e-3 relative for T = 120 s.
/// The next term, (ω_s t)⁴/360, is < 1e-5.
fn schuler_quadratic_factor(ws: f64, window: f64) -> f64 {
    1.0 - (ws * window).powi(2) / 7.0
}

#[test]
fn north_gyro_bias_gives_quadratic_east_velocity() {
    // z up, no turn. b_gy: Δω_N = b (the alignment does not see it: φ_U(0)
    // depends on Δω_E only). φ̇_N = −b → φ_N = −b t, δV̇_E = −g φ_N = g b t,
    // δV_E = (g b/2) t² (Schuler-corrected as above with R = R_N).
    let b = ten_sigma(Param::BGy);
    let run = simulate_and_navigate(rest_and_turn(0.0, 0.0), one(Param::BGy, b));
    let op = &run.plan.operations[0];
    let g = run.plan.gravity;
    let window = op.end() - op.nav_start();
    let ws = (g / run.plan.site.r_prime_vertical()).sqrt();
    let (ce, cn) = fit(&run, 0, op.nav_start(), op.end(), 2);
    let expected = 0.5 * g * b * schuler_quadratic_factor(ws, window);
    eprintln!(
        "b_gy: quadratic coefficient of V_E {:.6e}, expected {expected:.6e} m/s³ (rel {:.2e}); V_N: {:.3e}",
        ce[2],
        (ce[2] - expected) / expected,
        cn[2]
    );
    // Left out: the Earth-rate feedback on V_E, (Ω T)²-relative ≈ 8e-5, and
    // the navigator's own error; 0.1 % bounds both with margin. Without the
    // Schuler factor the error would be 0.32 %: the test resolves it.
    assert!((ce[2] - expected).abs() <= 1e-3 * expected.abs());
    // Cross channel, first order in Ω: φ̇_E = Ω sinL φ_N = −Ω sinL b t gives
    // δV̇_N = g φ_E → δV_N = −g Ω sinL b t³/6, and the Coriolis term
    // δV̇_N = −2Ω sinL δV_E = −Ω sinL g b t² adds −g Ω sinL b t³/3: in all
    // δV_N = −g Ω sinL b t³/2. A least-squares quadratic sees t³ as 1.5T·t²,
    // so its t² coefficient is −0.75 g Ω sinL b T. 2 %: Schuler on it
    // ((ω_s T)²/7·… ≈ 0.3 %) and second order in Ω.
    let cross = -0.75 * g * WGS84_OMEGA * run.plan.site.lat_rad.sin() * b * window;
    eprintln!(
        "b_gy: quadratic coefficient of V_N {:.6e}, expected {cross:.6e}",
        cn[2]
    );
    assert!(
        (cn[2] - cross).abs() <= 0.02 * cross.abs(),
        "V_N quadratic {} vs {cross}",
        cn[2]
    );
}

#[test]
fn east_gyro_bias_hidden_at_rest_revealed_by_vertical_turn() {
    // z up, b_gx: Δω_E = b. The alignment sets φ_U(0) = −b/(Ω cosL), so at
    // rest φ̇_E = −Ω cosL φ_U − Δω_E = b − b = 0: no velocity (30 s here).
    // After a 180° turn about U, gyro x points West: Δω_E = −b, and
    // φ̇_E = b + b = 2b. During the turn φ̇_E = b − b cosθ(t), and ∫cosθ = 0
    // over a symmetric 0 → π profile, so φ_E(turn end) = b·T_turn. After:
    // δV_N = g φ_E integrated: quadratic coefficient g b (Schuler-corrected,
    // R = R_M), linear coefficient g b T_turn.
    let b = ten_sigma(Param::BGx);
    let run = simulate_and_navigate(rest_and_turn(30.0, 180.0), one(Param::BGx, b));
    let op = &run.plan.operations[0];
    let g = run.plan.gravity;
    let pre = op.turn_start() - op.nav_start();
    let v_pre = velocity_at(&run, 0, op.turn_start());
    // To first order nothing moves. Exactly, the TRIAD puts the computed
    // north along the measured horizontal rate (b, Ω cosL) (E, N), so in the
    // computed frame the measured rate exceeds the modelled Earth rate by
    // ε = √(Ω²cos²L + b²) − Ω cosL ≈ b²/(2Ω cosL) about north: with E = C̃Cᵀ,
    // Ė = [(E(ω_ie + Δω) − ω_ie)×]E = [ε e_N×]E, i.e. φ̇_N = −ε, and
    // δV_E = g ε t²/2 = 5.1e-5 m/s after 30 s: 1.2 % (= ψ/2, ψ = b/(Ω cosL))
    // of the uncompensated g b t²/2. 2 % of it: Coriolis and Schuler acting
    // on it over 30 s (Ω sinL·t ≈ 2e-3) and third order (ψ² ≈ 6e-4).
    let uncompensated = 0.5 * g * b * pre * pre;
    let oc = WGS84_OMEGA * run.plan.site.lat_rad.cos();
    let eps = (oc * oc + b * b).sqrt() - oc;
    let v_e_pred = 0.5 * g * eps * pre * pre;
    eprintln!(
        "b_gx: V at the end of 30 s rest ({:+.4e}, {:+.4e}) m/s; second-order prediction V_E = {v_e_pred:+.4e} (uncompensated would be {uncompensated:.3e})",
        v_pre.x, v_pre.y
    );
    assert!((v_pre.x - v_e_pred).abs() <= 0.02 * v_e_pred);
    // V_N: Coriolis on V_E, 2Ω sinL·g ε t³/6 ≈ 4e-8 m/s; bound 1e-7.
    assert!(v_pre.y.abs() <= 1e-7, "V_N before turn {}", v_pre.y);
    let window = op.end() - op.turn_end();
    let ws = (g / run.plan.site.r_meridian()).sqrt();
    let (ce, cn) = fit(&run, 0, op.turn_end(), op.end(), 2);
    // Exactly, after the turn the measured horizontal rate (−b, Ω cosL) is
    // seen in the computed frame (rotated by ψ = atan(b/(Ω cosL))) at 2ψ from
    // north: the east tilt rate is 2b·cos ψ (1 − ψ²/2 = 1 − 2.8e-4).
    let psi = (b / (WGS84_OMEGA * run.plan.site.lat_rad.cos())).atan();
    let expected = g * b * psi.cos() * schuler_quadratic_factor(ws, window);
    eprintln!(
        "b_gx: quadratic coefficient of V_N {:.6e}, expected {expected:.6e} m/s³ (rel {:.2e}); V_E: {:.3e}",
        cn[2],
        (cn[2] - expected) / expected,
        ce[2]
    );
    // 0.1 %: as for the north gyro, plus the Coriolis feed from V_E: the
    // turn leaves φ_N = −∫_turn b sinθ dt ≈ −0.6 b T_turn, δV_E grows at
    // −g φ_N, and −2Ω sinL δV_E adds to δV_N a t² term −0.6 Ω sinL T_turn·g b,
    // 2.3e-4 of g b.
    assert!((cn[2] - expected).abs() <= 1e-3 * expected.abs());
    // Linear term: g b T_turn, plus the Schuler shortening of the quadratic
    // part seen by the linear coefficient: −g b ω_s² t⁴/12, and t⁴ projects
    // on t as −(64/70)T³·t, so +g b ω_s² T³·0.076 ≈ 3 % of g b T_turn for
    // T = 120 s, T_turn = 6.3 s; and the φ_E the Earth rate adds during the
    // turn. A 10 % tolerance checks the sign and size of the turn's part.
    let t_turn = op.turn_end() - op.turn_start();
    let lin = g * b * t_turn;
    eprintln!(
        "b_gx: linear coefficient of V_N {:.6e}, expected ≈ {lin:.6e}",
        cn[1]
    );
    assert!(
        (cn[1] - lin).abs() <= 0.1 * lin,
        "linear {} vs {lin}",
        cn[1]
    );
}

// ------------------------------------------------------------------------
// Proof-mass offsets: the transient during the turn.
//
// Accelerometer i sits at ρ_i (own-axis component zero) and senses
// e_i·(ω̇×ρ_i + ω×(ω×ρ_i)) (docs/model.md §2). On the bench, C(t) = R(a, θ(t))C₀ with
// a fixed in ENU; the body rate is ω = Cᵀ(θ̇ a + ω_ie), its derivative
// ω̇ = Cᵀθ̈ a − (Cᵀθ̇ a)×(Cᵀω_ie). So the size effect has a centripetal part
// ∝ θ̇² (needs ω with components along both e_i and ρ_i: a turn axis oblique
// in the body) and a tangential part ∝ θ̈ (impulsive at the abrupt starts and
// stops). At rest the effect is ρΩ² ~ 5e-10 m/s², absorbed by the alignment,
// and the gyros are exact, so φ does not move. Hence, to first order,
//     δV(t) − δV(t_s) = ∫_{t_s}^{t} C(τ) Δf_size(τ) dτ   (horizontal part)
// plus the Coriolis term −2Ω sinL e_U × ∫δV (≈ 7e-4 of the transient over
// 8 s: it is included), and after the turn δV stays constant.

fn rho_plan() -> Plan {
    let bench = Bench::at(400.0)
        .still()
        .gap_align_nav_s(1.0, 30.0, 20.0)
        .turn_rate_accel(30.0, 97.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0)
            .tilt("N+45 E+30")
            .pre_s(1.0),
        turn("E=+y N=+z U=+x", "N", 135.0).tilt("U+30").pre_s(1.0),
    ];
    bench.plan("test", &ops)
}

/// docs/model.md §2 size effect in body axes, written out.
fn size_effect(rho: &[f64; 6], w: &Vector3<f64>, wd: &Vector3<f64>) -> Vector3<f64> {
    let [xy, xz, yx, yz, zx, zy] = *rho;
    Vector3::new(
        xy * (w.x * w.y - wd.z) + xz * (w.x * w.z + wd.y),
        yx * (w.y * w.x + wd.z) + yz * (w.y * w.z - wd.x),
        zx * (w.z * w.x - wd.y) + zy * (w.z * w.y + wd.x),
    )
}

/// Predicted ∫_{t_s}^{t} C Δf_size dτ at each of the times `ts` (ascending,
/// absolute), by 4-point Gauss–Legendre on 1 ms pieces split at the profile's
/// breakpoints (the integrand is smooth between them).
fn predicted_size_transient(run: &Run, k: usize, rho: &[f64; 6], ts: &[f64]) -> Vec<Vector3<f64>> {
    const X: [f64; 4] = [
        -0.861_136_311_594_052_6,
        -0.339_981_043_584_856_3,
        0.339_981_043_584_856_3,
        0.861_136_311_594_052_6,
    ];
    const W: [f64; 4] = [
        0.347_854_845_137_453_9,
        0.652_145_154_862_546_1,
        0.652_145_154_862_546_1,
        0.347_854_845_137_453_9,
    ];
    let op = &run.plan.operations[k];
    let t_s = op.turn_start();
    let a = op.steps[0].enu_axis.into_inner();
    let w_ie = run.plan.site.earth_rate_enu();
    let integrand = |t: f64| -> Vector3<f64> {
        let (theta, rate, acc) = op.steps[0].profile.eval(t - t_s);
        let c: Matrix3<f64> =
            (Rotation3::from_axis_angle(&op.steps[0].enu_axis, theta) * op.initial).into_inner();
        let ct = c.transpose();
        let w = ct * (a * rate + w_ie);
        let wd = ct * a * acc - (ct * a * rate).cross(&(ct * w_ie));
        c * size_effect(rho, &w, &wd)
    };
    let mut cuts: Vec<f64> = op.steps[0]
        .profile
        .breakpoints()
        .iter()
        .map(|b| b + t_s)
        .collect();
    cuts.extend_from_slice(ts);
    cuts.push(t_s);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let os = w_ie.z;
    let mut acc = Vector3::zeros();
    let mut int_v = Vector3::zeros();
    let mut out = Vec::with_capacity(ts.len());
    let mut next = 0;
    for win in cuts.windows(2) {
        let (lo, hi) = (win[0], win[1]);
        if hi <= t_s {
            continue;
        }
        let n = ((hi - lo) / 1e-3).ceil().max(1.0) as usize;
        let h = (hi - lo) / n as f64;
        for i in 0..n {
            let mid = lo + (i as f64 + 0.5) * h;
            let before = acc;
            for j in 0..4 {
                acc += integrand(mid + 0.5 * h * X[j]) * 0.5 * h * W[j];
            }
            // ∫δV dτ by the trapezoid rule on 1 ms pieces (δV is smooth:
            // error ~ h²·δV̈ ~ 1e-7 of it), for the Coriolis term.
            int_v += (before + acc) * 0.5 * h;
        }
        while next < ts.len() && (ts[next] - hi).abs() < 1e-12 {
            // Coriolis, first order in Ω: δV̇_E = 2Ω sinL δV_N,
            // δV̇_N = −2Ω sinL δV_E, driven by the transient itself.
            out.push(acc + Vector3::new(2.0 * os * int_v.y, -2.0 * os * int_v.x, 0.0));
            next += 1;
        }
    }
    assert_eq!(out.len(), ts.len());
    out
}

fn check_rho(label: &str, rho: [f64; 6], worst: &mut f64) -> f64 {
    let mut p = ParamVector::zeros();
    for (i, r) in rho.iter().enumerate() {
        p[Param::RhoXy.index() + i] = *r;
    }
    let run = simulate_and_navigate(rho_plan(), p);
    let mut largest: f64 = 0.0;
    for k in 0..run.plan.operations.len() {
        let op = &run.plan.operations[k];
        let t_s = op.turn_start();
        let v0 = velocity_at(&run, k, t_s);
        let recs: Vec<&NavRecord> = run
            .records
            .iter()
            .filter(|r| r.op == k && r.t > t_s + 1e-9 && r.t <= op.turn_end() + 2.0)
            .collect();
        let ts: Vec<f64> = recs.iter().map(|r| r.t).collect();
        let pred = predicted_size_transient(&run, k, &rho, &ts);
        let peak = pred.iter().map(|v| v.xy().norm()).fold(0.0, f64::max);
        largest = largest.max(peak);
        let mut worst_op: f64 = 0.0;
        for (r, dv) in recs.iter().zip(&pred) {
            let meas = Vector3::new(r.v_e, r.v_n, 0.0) - v0;
            let err = (meas.xy() - dv.xy()).norm();
            worst_op = worst_op.max(err);
            // Left out of the prediction: Schuler, φ = ∫δV/R then δV̇ = gφ:
            // for a ramp to the peak over t ≈ 8 s, g·peak·t²/(6R) ≈ 1.7e-5 of
            // the peak; second order in Ω (Coriolis on the Coriolis term,
            // (2Ω sinL t)² ~ 1e-6); the navigator's own error through a
            // turn (docs/model.md §1 bound 1e-5 m/s over a whole plan). Bound: 1e-4
            // of the peak plus 1e-6 m/s.
            let tol = 1e-4 * peak + 1e-6;
            assert!(
                err <= tol,
                "{label}, op {k}, t − t_s = {:.2}: ΔV meas {:?}, pred {:?}, |diff| {err:.3e} > {tol:.3e}",
                r.t - t_s,
                meas.xy(),
                dv.xy()
            );
        }
        // After the turn the velocity holds (no size effect at rest): the
        // slope is only Coriolis and Schuler acting on the held velocity,
        // (2Ω sinL + ω_s² T/2)|δV| ≲ 1.4e-4·|δV| 1/s; bound 2e-4·|δV| + 1e-7.
        let r0 = first_record_from(&run, k, op.turn_end());
        let (ce, cn) = fit(&run, k, r0.t, op.end(), 1);
        let v_end = ce[0].hypot(cn[0]);
        let slope = ce[1].hypot(cn[1]);
        assert!(
            slope <= 2e-4 * v_end + 1e-7,
            "{label}, op {k}: slope after turn {slope:.3e} with |V| {v_end:.3e}"
        );
        if peak > 0.0 {
            *worst = worst.max(worst_op / peak);
        }
        eprintln!(
            "{label}, op {k}: peak |ΔV| predicted {peak:.4e} m/s, worst |meas − pred| {worst_op:.3e} m/s; slope after {slope:.2e}"
        );
    }
    largest
}

#[test]
fn proof_mass_offsets_transient_during_turn() {
    let r = ten_sigma(Param::RhoXy);
    let mut worst: f64 = 0.0;
    for i in 0..6 {
        let mut rho = [0.0; 6];
        rho[i] = r;
        let name = Param::BASE[Param::RhoXy.index() + i].name();
        let peak = check_rho(name, rho, &mut worst);
        // Non-vacuous: each offset leaves a transient of at least ~1 cm/s in
        // one of the two turns (ρθ̇² ~ 0.1·0.27 m/s² over seconds).
        assert!(peak > 3e-3, "{name}: transient only {peak:.3e} m/s");
    }
    // All six at once, mixed signs.
    let mixed = [r, -0.7 * r, 0.4 * r, 0.9 * r, -0.5 * r, 0.6 * r];
    check_rho("all rho", mixed, &mut worst);
    eprintln!("proof-mass transient: worst |meas − pred| / peak = {worst:.3e}");
    // Relative to each turn's peak (≥ 1.8e-2 m/s here, where the 1e-6 m/s
    // allowance per sample is 5.5e-5 of it) the prediction leaves out
    // Schuler, 1.7e-5 of the peak, second-order Coriolis, ~1e-6, and the
    // navigator's own error through the turn: 1e-4 of the peak bounds them.
    assert!(
        worst < 1e-4,
        "proof-mass transient: {worst:.3e} of the peak"
    );
}
