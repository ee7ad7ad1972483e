//! The strapdown navigator: two-sample coning and sculling, the frame rate
//! from Taylor series in the latitude, the vertical channel held.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::rotation::{quaternion_from_dcm, rotation_quaternion};
use crate::earth::{Site, WGS84_OMEGA};
use crate::io::ImuSample;

/// Strapdown navigator in ENU with the vertical channel held at the known
/// height: two-sample coning, rotation and sculling compensation (Savage,
/// "Strapdown Analytics", §7), frame rate ω_ie + ω_en, site gravity.
///
/// No transcendental function per step: the latitude moves by micro-radians
/// on a bench, so sin L, cos L and the radius terms follow Taylor series
/// about the latitude where they were last evaluated, refreshed once it has
/// moved by [`LAT_REFRESH_RAD`] (truncation: sin/cos ≤ δ³/6 < 2e-19, the
/// radius terms < 1e-11 relative); the body's rotation quaternion uses a
/// series (`rotation_quaternion`), the frame's its first order (see the
/// step); the attitude quaternion is renormalized by one Newton step of
/// 1/√|q|² (the norm before it is off by rounding and |ζ|²/8 only).
#[derive(Debug, Clone)]
pub struct Navigator {
    pub site: Site,
    /// Site gravity (m/s²). With V_U held at 0 it enters no horizontal
    /// equation, so the step does not use it.
    gravity: f64,
    q: UnitQuaternion<f64>,
    /// Velocity ENU (m/s); V_U held at 0.
    pub v: Vector3<f64>,
    pub lat: f64,
    pub lon: f64,
    prev: Option<(Vector3<f64>, Vector3<f64>)>,
    frame: LatitudeTerms,
}

/// How far the latitude may move before the latitude terms of the
/// navigator are evaluated afresh (rad, ≈ 6 m).
pub const LAT_REFRESH_RAD: f64 = 1e-6;

/// Latitude-dependent terms of the navigation equations as Taylor series
/// about `lat0`: Ω sin L and Ω cos L to second order, the radius terms to first
/// order (their second derivatives relative to themselves are below 10, so
/// the truncation is < 10·δ² < 1e-11 relative at δ = [`LAT_REFRESH_RAD`]).
#[derive(Debug, Clone, Copy)]
struct LatitudeTerms {
    lat0: f64,
    /// Ω sin L and Ω cos L at `lat0` (the Earth's rate's up and north
    /// components).
    w_sin0: f64,
    w_cos0: f64,
    /// 1/R_M, 1/R_N, 1/(R_N cos L), tan L/R_N at `lat0` and their
    /// derivatives with respect to L.
    terms: [f64; 4],
    slopes: [f64; 4],
}

impl LatitudeTerms {
    /// Out of line and cold: taken once per [`LAT_REFRESH_RAD`] of latitude
    /// (on a bench, about once an operation), so the step's hot path keeps
    /// its registers.
    #[cold]
    #[inline(never)]
    fn at(lat: f64, height_m: f64) -> Self {
        let (sin0, cos0) = lat.sin_cos();
        let rm = crate::earth::meridian_radius(lat) + height_m;
        let rn = crate::earth::prime_vertical_radius(lat) + height_m;
        let tan0 = sin0 / cos0;
        // d ln R_N/dL = e² sinL cosL/(1 − e² sin²L), d ln R_M/dL three times
        // that (height neglected: it changes them by 3e-5 relative).
        let e2 = crate::earth::e2();
        let dln_rn = e2 * sin0 * cos0 / (1.0 - e2 * sin0 * sin0);
        let dln_rm = 3.0 * dln_rn;
        let terms = [1.0 / rm, 1.0 / rn, 1.0 / (rn * cos0), tan0 / rn];
        let slopes = [
            -terms[0] * dln_rm,
            -terms[1] * dln_rn,
            terms[2] * (tan0 - dln_rn),
            terms[1] / (cos0 * cos0) - terms[3] * dln_rn,
        ];
        LatitudeTerms {
            lat0: lat,
            w_sin0: WGS84_OMEGA * sin0,
            w_cos0: WGS84_OMEGA * cos0,
            terms,
            slopes,
        }
    }
    /// (Ω sin L, Ω cos L, [1/R_M, 1/R_N, 1/(R_N cos L), tan L/R_N]) at `lat`.
    #[inline]
    fn eval(&self, lat: f64) -> (f64, f64, [f64; 4]) {
        let d = lat - self.lat0;
        let h = 0.5 * d * d;
        let t = &self.terms;
        let k = &self.slopes;
        (
            self.w_sin0 + self.w_cos0 * d - self.w_sin0 * h,
            self.w_cos0 - self.w_sin0 * d - self.w_cos0 * h,
            [
                t[0] + k[0] * d,
                t[1] + k[1] * d,
                t[2] + k[2] * d,
                t[3] + k[3] * d,
            ],
        )
    }
}

impl Navigator {
    pub fn new(site: Site, gravity: f64, attitude: &Matrix3<f64>) -> Self {
        Navigator {
            site,
            gravity,
            q: quaternion_from_dcm(attitude),
            v: Vector3::zeros(),
            lat: site.lat_rad,
            lon: site.lon_rad,
            prev: None,
            frame: LatitudeTerms::at(site.lat_rad, site.height_m),
        }
    }

    /// Increments of the previous sample, for the coning and sculling terms
    /// of the first navigation step.
    pub fn set_previous(&mut self, dtheta: Vector3<f64>, dv: Vector3<f64>) {
        self.prev = Some((dtheta, dv));
    }

    #[inline(always)]
    pub fn attitude(&self) -> Matrix3<f64> {
        self.q.to_rotation_matrix().into_inner()
    }

    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        self.q
    }

    /// The site gravity the navigator was given (m/s²).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Position relative to the site: (east, north) in metres.
    pub fn position_en(&self) -> (f64, f64) {
        (
            (self.lon - self.site.lon_rad) * self.site.r_prime_vertical() * self.site.lat_rad.cos(),
            (self.lat - self.site.lat_rad) * self.site.r_meridian(),
        )
    }

    /// One strapdown step over (t − dt, t].
    ///
    /// Written out in scalars, with the vertical channel's components left
    /// out: V_U is held at 0, so gravity and the vertical components of the
    /// Coriolis term and of Δv^n never reach the state. The remaining
    /// components are those of the vector form (nalgebra's quaternion
    /// product and rotation) but for the frame's rotation to first order
    /// and the sculling term's two cross products as one, which change the
    /// numbers at the level of rounding (bounds below).
    ///
    /// Always inlined: [`run_plan`](super::run_plan)'s AVX2 loop compiles it for AVX2.
    #[inline(always)]
    pub fn step(&mut self, s: &ImuSample) {
        let (a, u, dt) = (s.dtheta, s.dv, s.dt);
        let (b, u_prev) = self.prev.unwrap_or((a, u));
        self.prev = Some((a, u));
        const TWELFTH: f64 = 1.0 / 12.0;
        let phi = a + b.cross(&a) * TWELFTH;
        // u + ½ a×u + (b×u + u_prev×a)/12, with ½ a×u + b×u/12 as one
        // cross product.
        let dv_b = u + ((a * 6.0 + b).cross(&u) + u_prev.cross(&a)) * TWELFTH;

        if (self.lat - self.frame.lat0).abs() > LAT_REFRESH_RAD {
            self.frame = LatitudeTerms::at(self.lat, self.site.height_m);
        }
        let (wie_z, wie_y, [inv_rm, inv_rn, inv_rn_cos, tan_over_rn]) = self.frame.eval(self.lat);
        let (vx, vy) = (self.v.x, self.v.y);
        // ω_ie = (0, Ω cos L, Ω sin L), ω_en = (−V_N/R_M, V_E/R_N, V_E tan L/R_N).
        let (wen_x, wen_y, wen_z) = (-vy * inv_rm, vx * inv_rn, vx * tan_over_rn);
        // ρ = ζ/2 with ζ = (ω_ie + ω_en)·dt (ω_ie's east component is 0);
        // halving dt is exact, so ρ is ζ/2 to the bit.
        let half_dt = 0.5 * dt;
        let (rx, ry, rz) = (
            wen_x * half_dt,
            (wie_y + wen_y) * half_dt,
            (wie_z + wen_z) * half_dt,
        );
        // C·Δv_b with the quaternion: t = 2 q_v × Δv, C·Δv = w t + q_v × t + Δv.
        let q = self.q.quaternion();
        let (qw, qx, qy, qz) = (q.w, q.i, q.j, q.k);
        let tx = (qy * dv_b.z - qz * dv_b.y) * 2.0;
        let ty = (qz * dv_b.x - qx * dv_b.z) * 2.0;
        let tz = (qx * dv_b.y - qy * dv_b.x) * 2.0;
        let cx = tx * qw + (qy * tz - qz * ty) + dv_b.x;
        let cy = ty * qw + (qz * tx - qx * tz) + dv_b.y;
        let cz = tz * qw + (qx * ty - qy * tx) + dv_b.z;
        // Δv^n = (I − ½[ζ×])·(C Δv_b) = C Δv_b − ρ × C Δv_b, east and north.
        let dvn_x = cx - (ry * cz - rz * cy);
        let dvn_y = cy - (rz * cx - rx * cz);
        // Coriolis (2ω_ie + ω_en) × V with V_U = 0: (−Ω_U V_N, Ω_U V_E).
        let om_z = 2.0 * wie_z + wen_z;
        let om_dt = om_z * dt;
        let vx_new = vx + dvn_x + om_dt * vy;
        let vy_new = vy + dvn_y - om_dt * vx;
        self.lat += (vy + vy_new) * (inv_rm * half_dt);
        self.lon += (vx + vx_new) * (inv_rn_cos * half_dt);
        self.v = Vector3::new(vx_new, vy_new, 0.0);
        // q ← exp(−ζ/2) ⊗ q ⊗ exp(φ/2), the frame's rotation to first
        // order: (1, −ρ) is exp(−ζ/2) scaled by 1/cos(|ζ|/2) and turned by
        // |ζ|³/12 less (2·atan(|ζ|/2) = |ζ| − |ζ|³/12 + …). The scale
        // (1 + |ζ|²/8, ≤ 1.3e-11 for |ζ| ≤ 1e-5 rad: the Earth's rate over
        // 0.1 s) goes with the renormalization below, whose one Newton step
        // leaves (3/8)(|ζ|²/4)² ≤ 3e-22 of it; the turn, ≤ 1e-16 rad a
        // step at that rate (5e-22 at 400 Hz), is far below rounding.
        let (pw, px, py, pz) = (
            qw + rx * qx + ry * qy + rz * qz,
            qx - rx * qw - ry * qz + rz * qy,
            qy + rx * qz - ry * qw - rz * qx,
            qz - rx * qy + ry * qx - rz * qw,
        );
        let e = rotation_quaternion(&phi);
        let e = e.quaternion();
        let (ew, ex, ey, ez) = (e.w, e.i, e.j, e.k);
        let nw = pw * ew - px * ex - py * ey - pz * ez;
        let nx = pw * ex + px * ew + py * ez - pz * ey;
        let ny = pw * ey - px * ez + py * ew + pz * ex;
        let nz = pw * ez + px * ey - py * ex + pz * ew;
        // |q|² = 1 + ε with ε at rounding level: q/√(1 + ε) ≈ q(1.5 − ½|q|²).
        let k = 1.5 - 0.5 * ((nx * nx + nz * nz) + (ny * ny + nw * nw));
        self.q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
            nw * k,
            nx * k,
            ny * k,
            nz * k,
        ));
    }
}
