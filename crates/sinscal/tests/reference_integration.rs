//! The strapdown navigator against an independent reference integration of
//! the same motion.
//!
//! The navigator sees only the simulator's 400 Hz increments Δθ, Δv and runs
//! a two-sample coning / sculling algorithm. The reference here never sees
//! an increment: it integrates the continuous navigation equations of the
//! same mechanization (ENU frame, rate ω_ie + ω_en, Coriolis 2ω_ie + ω_en,
//! site gravity, V_U held at zero)
//!
//! ```text
//! Ċ   = C[ω̃×] − [(ω_ie + ω_en)×]C
//! V̇   = C f̃ − (2ω_ie + ω_en)×V + (0, 0, −g),   V̇_U := 0
//! L̇   = V_N/(R_M + h),   λ̇ = V_E/((R_N + h) cos L)
//! ```
//!
//! with classical RK4 at 1 ms steps (0.1 ms through the turns), split at the
//! profile's breakpoints (where θ̈ and with it ω̇ jump), directly from the
//! analytic body rate ω, its derivative ω̇ and the specific force
//! f = C_trueᵀ(0, 0, g) of `motion::BenchMotion::kinematics`, with the
//! instrument errors applied analytically (docs/model.md §2, written out here):
//! ω̃ = ω + b_g + (diag s_g + Γ_g)ω, f̃ = f + b_a + (diag s_a + Γ_a)f +
//! Δf_size(ω, ω̇). Both start from the navigator's own alignment (the same
//! initial condition), so what is compared is integration only.

use crate::common;
use crate::common::plans::{turn, Bench};

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use sinscal::earth::{meridian_radius, prime_vertical_radius, WGS84_OMEGA};
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::nav::attitude_error;
use sinscal::plan::Plan;
use sinscal::sim;

/// Two turning operations: a 180° turn about the vertical of a generically
/// tilted unit and a 135° turn about North; θ̈ = 97 °/s² puts the profile's
/// breakpoints between samples (0.3093 s ramps).
fn plan() -> Plan {
    let bench = Bench::at(400.0)
        .still()
        .gap_align_nav_s(1.0, 30.0, 40.0)
        .turn_rate_accel(30.0, 97.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0)
            .tilt("N+30 E+20")
            .pre_s(2.0),
        turn("E=+y N=+z U=+x", "N", 135.0)
            .tilt("U+25 E-15")
            .pre_s(2.0),
    ];
    bench.plan("test", &ops)
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Sensor outputs from the true motion, docs/model.md §2 term by term.
fn sensed(
    p: &ParamVector,
    f: &Vector3<f64>,
    w: &Vector3<f64>,
    wd: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    use Param::*;
    let q = |x: Param| p[x.index()];
    let f_err = Vector3::new(
        q(BAx) + q(SAx) * f.x,
        q(BAy) + q(SAy) * f.y + q(GammaAYx) * f.x,
        q(BAz) + q(SAz) * f.z + q(GammaAZx) * f.x + q(GammaAZy) * f.y,
    );
    let size = Vector3::new(
        q(RhoXy) * (w.x * w.y - wd.z) + q(RhoXz) * (w.x * w.z + wd.y),
        q(RhoYx) * (w.y * w.x + wd.z) + q(RhoYz) * (w.y * w.z - wd.x),
        q(RhoZx) * (w.z * w.x - wd.y) + q(RhoZy) * (w.z * w.y + wd.x),
    );
    let w_err = Vector3::new(
        q(BGx) + q(SGx) * w.x + q(GammaGXy) * w.y + q(GammaGXz) * w.z,
        q(BGy) + q(SGy) * w.y + q(GammaGYx) * w.x + q(GammaGYz) * w.z,
        q(BGz) + q(SGz) * w.z + q(GammaGZx) * w.x + q(GammaGZy) * w.y,
    );
    (f + f_err + size, w + w_err)
}

#[derive(Clone, Copy)]
struct State {
    c: Matrix3<f64>,
    v: Vector3<f64>,
    lat: f64,
    lon: f64,
}

impl State {
    fn axpy(&self, h: f64, d: &State) -> State {
        State {
            c: self.c + d.c * h,
            v: self.v + d.v * h,
            lat: self.lat + d.lat * h,
            lon: self.lon + d.lon * h,
        }
    }
}

struct Reference<'a> {
    plan: &'a Plan,
    k: usize,
    p: ParamVector,
    /// Step (s) through the turn; ten times larger at rest.
    h_turn: f64,
}

impl Reference<'_> {
    /// Time derivative of the navigation state at absolute time t.
    fn deriv(&self, t: f64, s: &State) -> State {
        let op = &self.plan.operations[self.k];
        let site = self.plan.site;
        let kin = op.motion(&site).kinematics(t - op.start);
        let f_true = kin.attitude.transpose() * Vector3::new(0.0, 0.0, self.plan.gravity);
        let (f, w) = sensed(&self.p, &f_true, &kin.rate, &kin.rate_dot);
        let h = site.height_m;
        let rm = meridian_radius(s.lat) + h;
        let rn = prime_vertical_radius(s.lat) + h;
        let (sl, cl) = s.lat.sin_cos();
        let w_ie = Vector3::new(0.0, WGS84_OMEGA * cl, WGS84_OMEGA * sl);
        let w_en = Vector3::new(-s.v.y / rm, s.v.x / rn, s.v.x * sl / (cl * rn));
        let c_dot = s.c * skew(&w) - skew(&(w_ie + w_en)) * s.c;
        let mut v_dot =
            s.c * f - (2.0 * w_ie + w_en).cross(&s.v) + Vector3::new(0.0, 0.0, -self.plan.gravity);
        v_dot.z = 0.0;
        State {
            c: c_dot,
            v: v_dot,
            lat: s.v.y / rm,
            lon: s.v.x / (rn * cl),
        }
    }

    /// One RK4 step inside a smooth piece (lo, hi) of the motion. The end
    /// stages are evaluated 1e-9 s inside the piece: at a breakpoint θ̈ jumps,
    /// and the profile returns its value on the far side (a 1e-9 s shift
    /// changes θ̇ by 2e-9 rad/s, 1e-13 of a step's integral).
    fn rk4(&self, t: f64, h: f64, s: &State, lo: f64, hi: f64) -> State {
        let at = |x: f64| x.clamp(lo + 1e-9, hi - 1e-9);
        let k1 = self.deriv(at(t), s);
        let k2 = self.deriv(t + h / 2.0, &s.axpy(h / 2.0, &k1));
        let k3 = self.deriv(t + h / 2.0, &s.axpy(h / 2.0, &k2));
        let k4 = self.deriv(at(t + h), &s.axpy(h, &k3));
        State {
            c: s.c + (k1.c + 2.0 * k2.c + 2.0 * k3.c + k4.c) * (h / 6.0),
            v: s.v + (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v) * (h / 6.0),
            lat: s.lat + (k1.lat + 2.0 * k2.lat + 2.0 * k3.lat + k4.lat) * (h / 6.0),
            lon: s.lon + (k1.lon + 2.0 * k2.lon + 2.0 * k3.lon + k4.lon) * (h / 6.0),
        }
    }

    /// Integrates from the navigation start to each of the (ascending,
    /// absolute) times `ts`, splitting at the profile's breakpoints.
    fn run(&self, c0: &Matrix3<f64>, ts: &[f64]) -> Vec<State> {
        let op = &self.plan.operations[self.k];
        let mut cuts: Vec<f64> = op
            .motion(&self.plan.site)
            .breakpoints()
            .iter()
            .map(|b| b + op.start)
            .collect();
        cuts.extend_from_slice(ts);
        cuts.push(op.nav_start());
        cuts.retain(|&t| t >= op.nav_start() - 1e-12);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let mut s = State {
            c: *c0,
            v: Vector3::zeros(),
            lat: self.plan.site.lat_rad,
            lon: self.plan.site.lon_rad,
        };
        let mut out = Vec::with_capacity(ts.len());
        let mut next = 0;
        if next < ts.len() && (ts[next] - cuts[0]).abs() < 1e-12 {
            out.push(s);
            next += 1;
        }
        for win in cuts.windows(2) {
            let (lo, hi) = (win[0], win[1]);
            let moving = hi > op.turn_start() && lo < op.turn_end();
            let h_max = if moving {
                self.h_turn
            } else {
                10.0 * self.h_turn
            };
            let n = ((hi - lo) / h_max).ceil().max(1.0) as usize;
            let h = (hi - lo) / n as f64;
            for i in 0..n {
                s = self.rk4(lo + i as f64 * h, h, &s, lo, hi);
            }
            while next < ts.len() && (ts[next] - hi).abs() < 1e-12 {
                out.push(s);
                next += 1;
            }
        }
        assert_eq!(out.len(), ts.len());
        out
    }
}

#[test]
fn navigator_matches_rk4_reference_through_turns() {
    let plan = plan();
    // All 27 errors at 10× a draw from the nav prior: large enough that the
    // velocity error reaches ~1 m/s and the attitude error ~1e-2 rad, so
    // that the comparison exercises the nonlinear equations.
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let mut r = ChaCha8Rng::seed_from_u64(2024);
    let p = ParamVector::from_fn(|i, _| {
        // The 27 only (the extended terms follow and stay zero), one draw
        // each in parameter order, whatever the term set.
        if i >= 27 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut r);
        10.0 * sigma[i] * z
    });
    let unit = common::unit_with_errors(p);
    let (run, truth, samples) = common::simulate_to_vec(&plan, &unit, 9);
    assert!(truth.heading_errors.iter().all(|h| *h == 0.0));
    let out = common::navigate(&run.plan, &samples);

    for k in 0..run.plan.operations.len() {
        let op = &run.plan.operations[k];
        let recs: Vec<_> = out.records.iter().filter(|r| r.op == k).collect();
        let ts: Vec<f64> = recs.iter().map(|r| r.t).collect();
        let reference = Reference {
            plan: &run.plan,
            k,
            p,
            h_turn: 1e-4,
        };
        let states = reference.run(&out.alignments[k].attitude, &ts);
        // The reference's own error: RK4 is O(h⁴), so halving the step
        // changes the result by 15/16 of its error; it must be far below the
        // bounds checked against the navigator.
        let coarse = Reference {
            h_turn: 2e-4,
            ..reference
        }
        .run(&out.alignments[k].attitude, &ts);
        let (mut self_dv, mut self_dphi): (f64, f64) = (0.0, 0.0);
        for (a, b) in states.iter().zip(&coarse) {
            self_dv = self_dv.max((a.v - b.v).norm());
            self_dphi = self_dphi.max(attitude_error(&a.c, &b.c).norm());
        }
        assert!(
            self_dv < 1e-9 && self_dphi < 1e-11,
            "reference not converged: {self_dv:.2e} m/s, {self_dphi:.2e} rad"
        );
        let (mut dv_max, mut dphi_max, mut dx_max): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let (mut v_max, mut phi_true_max): (f64, f64) = (0.0, 0.0);
        let (rm, rn) = (run.plan.site.r_meridian(), run.plan.site.r_prime_vertical());
        for (rec, s) in recs.iter().zip(&states) {
            let c_nav = rec.attitude.to_rotation_matrix().into_inner();
            let dphi = attitude_error(&c_nav, &s.c).norm();
            let dv = (rec.v_e - s.v.x).hypot(rec.v_n - s.v.y);
            let x_ref = (
                (s.lon - run.plan.site.lon_rad) * rn * run.plan.site.lat_rad.cos(),
                (s.lat - run.plan.site.lat_rad) * rm,
            );
            let dx = (rec.x_e - x_ref.0).hypot(rec.x_n - x_ref.1);
            dv_max = dv_max.max(dv);
            dphi_max = dphi_max.max(dphi);
            dx_max = dx_max.max(dx);
            v_max = v_max.max(s.v.x.hypot(s.v.y));
            let c_true = sim::true_attitude(&run.plan, &truth, k, rec.t);
            phi_true_max = phi_true_max.max(attitude_error(&s.c, &c_true).norm());
        }
        // Orthonormality of the RK4 matrix (a check on the reference).
        let last = states.last().unwrap();
        let ortho = (last.c * last.c.transpose() - Matrix3::identity()).norm();
        eprintln!(
            "op {k}: {} outputs to t = {:.1} s; navigator − reference: |ΔV| ≤ {dv_max:.3e} m/s, \
             |Δφ| ≤ {dphi_max:.3e} rad, |Δx| ≤ {dx_max:.3e} m; the errors compared: |V| up to \
             {v_max:.3e} m/s, |φ| up to {phi_true_max:.3e} rad; reference ‖CCᵀ − I‖ = {ortho:.1e}, \
             its step-halving change {self_dv:.1e} m/s, {self_dphi:.1e} rad",
            recs.len(),
            op.end() - op.nav_start()
        );
        assert!(ortho < 1e-12);
        // Non-vacuous: the motion and the errors are far from trivial.
        assert!(v_max > 0.1 && phi_true_max > 1e-3);
        assert!(ts.iter().any(|&t| t > op.turn_start() && t < op.turn_end()));
        // Bounds. Attitude: the coning algorithm is exact for a rate of
        // fixed direction; what varies the direction of ω̃ here is the
        // Earth rate and bias beside θ̇ (|b + Ω|/θ̇ ~ 1e-4), and the frame
        // rotation is applied once per step with its value at the step start
        // (ω_en changes by ~1e-7 rad/s over the run: ½·dt·that ~ 1e-10 rad).
        // 1e-8 rad bounds both with a wide margin.
        assert!(
            dphi_max < 1e-8,
            "op {k}: attitude difference {dphi_max:.3e} rad"
        );
        // Velocity: Coriolis and gravity are taken at the step start
        // (first order): the global error is ½·dt·(change of the Coriolis
        // acceleration) ≈ ½·2.5e-3·2Ω sinL·|ΔV| ≈ 1.5e-7 m/s for |ΔV| ~ 1 m/s,
        // plus the sculling algorithm's error through the abrupt starts.
        // Bound: 1e-6 m/s.
        assert!(
            dv_max < 1e-6,
            "op {k}: velocity difference {dv_max:.3e} m/s"
        );
        // Position: the integral of the velocity difference over 45 s.
        assert!(dx_max < 5e-5, "op {k}: position difference {dx_max:.3e} m");
    }
}
