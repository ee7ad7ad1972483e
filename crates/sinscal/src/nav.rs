//! What the SINS itself does (docs/model.md §1): alignment at rest and strapdown
//! navigation, operation by operation, from a stream of IMU samples.
//!
//! Conventions: navigation frame ENU at the bench site; attitude is
//! C_b^n (body → ENU), stored as a Hamilton unit quaternion q_b^n (scalar
//! first when written to files). The attitude error φ is defined by
//! C̃ = (I − [φ×])·C.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::earth::{Site, WGS84_OMEGA};
use crate::imu::AlignmentMode;
use crate::io::{ImuSample, LogError};
use crate::plan::Plan;

/// Errors of the navigation stage.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("operation {op}: the log has no samples for it (expected {start:.3} s to {end:.3} s)")]
    MissingOperation { op: usize, start: f64, end: f64 },
    #[error("operation {op}: the log covers only {covered:.3} s of its {expected:.3} s (ends at {last:.3} s)")]
    Incomplete {
        op: usize,
        covered: f64,
        expected: f64,
        last: f64,
    },
    #[error("operation {op}: gap in the log from {from:.6} s to {to:.6} s inside the operation")]
    Gap { op: usize, from: f64, to: f64 },
    #[error("operation {op}: mean |f| during alignment is {f_mean:.6} m/s², far from g = {g:.4} m/s²; {hint}")]
    Units {
        op: usize,
        f_mean: f64,
        g: f64,
        hint: String,
    },
}

/// Accumulates the increments of the alignment interval.
#[derive(Debug, Clone, Default)]
pub struct AlignAccumulator {
    pub sum_dtheta: Vector3<f64>,
    pub sum_dv: Vector3<f64>,
    pub duration: f64,
    pub samples: usize,
}

/// Result of an alignment: C_b^n and the averaged measurements it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    pub attitude: Matrix3<f64>,
    /// Mean specific force f̄ (body, m/s²).
    pub f_mean: Vector3<f64>,
    /// Mean angular rate ω̄ (body, rad/s).
    pub w_mean: Vector3<f64>,
    pub duration: f64,
}

impl AlignAccumulator {
    #[inline]
    pub fn add(&mut self, s: &ImuSample) {
        self.sum_dtheta += s.dtheta;
        self.sum_dv += s.dv;
        self.duration += s.dt;
        self.samples += 1;
    }

    /// TRIAD self-alignment (up = f̄/|f̄|, east ∝ ω̄×f̄, north = up×east), or
    /// levelling plus the bench's nominal heading.
    pub fn finish(&self, mode: AlignmentMode, nominal: &Rotation3<f64>) -> Alignment {
        let f = self.sum_dv / self.duration;
        let w = self.sum_dtheta / self.duration;
        let up = f.normalize();
        let east = match mode {
            AlignmentMode::SelfAlign => w.cross(&f).normalize(),
            AlignmentMode::BenchHeading => {
                let north_nominal = nominal.transpose() * Vector3::y();
                north_nominal.cross(&up).normalize()
            }
        };
        let north = up.cross(&east);
        let attitude = Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()]);
        Alignment {
            attitude,
            f_mean: f,
            w_mean: w,
            duration: self.duration,
        }
    }
}

/// Unit quaternion q_b^n of a direction cosine matrix C_b^n that is
/// orthonormal to round-off (TRIAD's is by construction), by Shepperd's
/// method (J. Guidance Control 1, 1978, p. 223): the component of largest
/// magnitude is taken from the diagonal, the other three from the
/// off-diagonal sums and differences divided by it, so no branch divides by
/// a small number (the trace-only formula fails near 180°). A direct
/// conversion, not an iterative nearest-rotation fit: that one, started
/// from the identity, stalls for attitudes 180° away from it.
pub fn quaternion_from_dcm(c: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let tr = c[(0, 0)] + c[(1, 1)] + c[(2, 2)];
    let (w, x, y, z) = if tr >= c[(0, 0)].max(c[(1, 1)]).max(c[(2, 2)]) {
        let w = 0.5 * (1.0 + tr).sqrt();
        let d = 0.25 / w;
        (
            w,
            (c[(2, 1)] - c[(1, 2)]) * d,
            (c[(0, 2)] - c[(2, 0)]) * d,
            (c[(1, 0)] - c[(0, 1)]) * d,
        )
    } else if c[(0, 0)] >= c[(1, 1)] && c[(0, 0)] >= c[(2, 2)] {
        let x = 0.5 * (1.0 + c[(0, 0)] - c[(1, 1)] - c[(2, 2)]).sqrt();
        let d = 0.25 / x;
        (
            (c[(2, 1)] - c[(1, 2)]) * d,
            x,
            (c[(0, 1)] + c[(1, 0)]) * d,
            (c[(0, 2)] + c[(2, 0)]) * d,
        )
    } else if c[(1, 1)] >= c[(2, 2)] {
        let y = 0.5 * (1.0 - c[(0, 0)] + c[(1, 1)] - c[(2, 2)]).sqrt();
        let d = 0.25 / y;
        (
            (c[(0, 2)] - c[(2, 0)]) * d,
            (c[(0, 1)] + c[(1, 0)]) * d,
            y,
            (c[(1, 2)] + c[(2, 1)]) * d,
        )
    } else {
        let z = 0.5 * (1.0 - c[(0, 0)] - c[(1, 1)] + c[(2, 2)]).sqrt();
        let d = 0.25 / z;
        (
            (c[(1, 0)] - c[(0, 1)]) * d,
            (c[(0, 2)] + c[(2, 0)]) * d,
            (c[(1, 2)] + c[(2, 1)]) * d,
            z,
        )
    };
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z))
}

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

/// exp(v/2) as a unit quaternion, by series for the small angles of one
/// sample: with x² = |v|², 2 terms below x² = 1e-8 (truncation < x⁴/384 <
/// 3e-19), 3 below 1e-5 (< x⁶/46080 < 3e-20), 4 below 1e-4 (< x⁸/1.03e7 <
/// 1e-23), the exact form above.
#[inline]
fn rotation_quaternion(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    // Taylor coefficients of cos(x/2) and sin(x/2)/x in x²; multiplied,
    // not divided (a division costs ten multiplications).
    const C1: f64 = -1.0 / 8.0;
    const C2: f64 = 1.0 / 384.0;
    const C3: f64 = -1.0 / 46_080.0;
    const S1: f64 = -1.0 / 48.0;
    const S2: f64 = 1.0 / 3840.0;
    const S3: f64 = -1.0 / 645_120.0;
    let x2 = v.norm_squared();
    let (c, s) = if x2 < 1e-8 {
        (1.0 + C1 * x2, 0.5 + S1 * x2)
    } else if x2 < 1e-5 {
        (1.0 + x2 * (C1 + C2 * x2), 0.5 + x2 * (S1 + S2 * x2))
    } else if x2 < 1e-4 {
        (
            1.0 + x2 * (C1 + x2 * (C2 + C3 * x2)),
            0.5 + x2 * (S1 + x2 * (S2 + S3 * x2)),
        )
    } else {
        return exact_rotation(v);
    };
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c, s * v.x, s * v.y, s * v.z))
}

/// exp(v/2) by sin and cos, for angles above the series' range (turns
/// faster than 1e-2 rad a sample); out of line, so that the step's hot
/// path does not carry it.
#[cold]
#[inline(never)]
fn exact_rotation(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*v)
}

/// The cross-product matrix [v×]: [v×]·w = v × w.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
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
    /// Always inlined: [`run_plan`]'s AVX2 loop compiles it for AVX2.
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

/// Attitude error φ of a computed attitude against the truth,
/// C̃ = (I − [φ×])·C (small-angle).
pub fn attitude_error(computed: &Matrix3<f64>, truth: &Matrix3<f64>) -> Vector3<f64> {
    let e = computed * truth.transpose();
    // e ≈ I − [φ×]: φ = −vee(skew part).
    -0.5 * Vector3::new(
        e[(2, 1)] - e[(1, 2)],
        e[(0, 2)] - e[(2, 0)],
        e[(1, 0)] - e[(0, 1)],
    )
}

/// One navigation output (default 10 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavRecord {
    pub t: f64,
    /// Time since this operation's navigation start (s): since the end of
    /// its last alignment sample, where the navigator starts integrating
    /// (the plan's `nav_start` up to half a sample).
    pub t_nav: f64,
    /// Operation number, from 0 inside the library (files write it from 1).
    pub op: usize,
    pub v_e: f64,
    pub v_n: f64,
    pub x_e: f64,
    pub x_n: f64,
    pub attitude: UnitQuaternion<f64>,
}

/// One strapdown step as seen by an observer (the error model uses it).
pub struct StepView<'a> {
    pub op: usize,
    pub sample: &'a ImuSample,
    /// q_b^n before the step; the matrix C_b^n on demand
    /// ([`StepView::attitude_before`]), so that an observer that needs it
    /// only now and then (the error model at rest: once an output) does
    /// not pay for it on every step.
    pub quaternion_before: UnitQuaternion<f64>,
    /// Time since the navigation start of the operation (end of sample),
    /// as [`NavRecord::t_nav`].
    pub t_nav: f64,
}

impl StepView<'_> {
    /// C_b^n before the step, as [`Navigator::attitude`] gives it.
    #[inline]
    pub fn attitude_before(&self) -> Matrix3<f64> {
        self.quaternion_before.to_rotation_matrix().into_inner()
    }
}

/// Hooks into the per-operation run. All have empty defaults. An error
/// from any hook stops the run at once and is what [`run_plan`] returns.
pub trait NavObserver {
    /// Why the observer stops a run; the navigation's own errors convert
    /// into it.
    type Error: From<NavError>;
    /// Every sample of an alignment interval, in order, before the
    /// alignment itself ([`NavObserver::on_alignment`]) is computed. An
    /// observer that wraps another must pass it on.
    fn on_alignment_sample(&mut self, _op: usize, _sample: &ImuSample) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Whether [`NavObserver::on_step`] is to be called. Asked once per
    /// run; `false` spares every step the attitude matrix handed to
    /// `on_step`. The default is `true`, so an observer that does not say
    /// sees every step; one that wraps another and overrides this must
    /// answer for the wrapped one too.
    fn wants_steps(&self) -> bool {
        true
    }
    /// The navigation time (s since the navigation start of operation `op`,
    /// as [`StepView::t_nav`]) after which this observer needs no more of
    /// the operation's steps. Asked when the operation's navigation starts
    /// (after [`NavObserver::on_alignment`]), of an observer that wants
    /// steps; the default is all of them.
    fn steps_until(&self, _op: usize) -> f64 {
        f64::INFINITY
    }
    fn on_alignment(&mut self, _op: usize, _alignment: &Alignment) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_step(&mut self, _step: &StepView<'_>) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_output(&mut self, _record: &NavRecord) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_operation_end(&mut self, _op: usize) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Hands every navigation event to two observers (e.g. the filter's model
/// and the original algorithm, or the model and the noise check), so one
/// navigation feeds both; an error of either stops the run.
pub struct FanOut<'a, A: NavObserver, B: NavObserver> {
    pub first: &'a mut A,
    pub second: &'a mut B,
}

impl<A: NavObserver, B: NavObserver> NavObserver for FanOut<'_, A, B>
where
    B::Error: Into<A::Error>,
{
    type Error = A::Error;
    fn wants_steps(&self) -> bool {
        self.first.wants_steps() || self.second.wants_steps()
    }
    fn steps_until(&self, op: usize) -> f64 {
        let until = |wants: bool, t: f64| if wants { t } else { f64::NEG_INFINITY };
        until(self.first.wants_steps(), self.first.steps_until(op)).max(until(
            self.second.wants_steps(),
            self.second.steps_until(op),
        ))
    }
    fn on_alignment_sample(&mut self, op: usize, s: &ImuSample) -> Result<(), A::Error> {
        self.first.on_alignment_sample(op, s)?;
        self.second.on_alignment_sample(op, s).map_err(Into::into)
    }
    fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), A::Error> {
        self.first.on_alignment(op, a)?;
        self.second.on_alignment(op, a).map_err(Into::into)
    }
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), A::Error> {
        self.first.on_step(step)?;
        self.second.on_step(step).map_err(Into::into)
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), A::Error> {
        self.first.on_output(r)?;
        self.second.on_output(r).map_err(Into::into)
    }
    fn on_operation_end(&mut self, op: usize) -> Result<(), A::Error> {
        self.first.on_operation_end(op)?;
        self.second.on_operation_end(op).map_err(Into::into)
    }
}

/// An observer that watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl NavObserver for NoObserver {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
}

/// Collects the outputs (for `navigate` and tests).
#[derive(Default)]
pub struct RecordCollector {
    pub records: Vec<NavRecord>,
    pub alignments: Vec<Alignment>,
}

impl NavObserver for RecordCollector {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
    fn on_alignment(&mut self, _op: usize, a: &Alignment) -> Result<(), NavError> {
        self.alignments.push(*a);
        Ok(())
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
        self.records.push(*r);
        Ok(())
    }
}

/// Options of the per-operation run.
#[derive(Debug, Clone, Copy)]
pub struct NavOptions {
    pub mode: AlignmentMode,
    /// Check |f̄| against g at each alignment (catches unit mistakes).
    pub check_units: bool,
}

impl Default for NavOptions {
    fn default() -> Self {
        NavOptions {
            mode: AlignmentMode::SelfAlign,
            check_units: true,
        }
    }
}

struct OpState {
    align: AlignAccumulator,
    nav: Option<Navigator>,
    last_t: Option<f64>,
    last_dt: f64,
    covered: f64,
    next_out: f64,
    /// Where navigation starts: the end of the last alignment sample.
    t0: f64,
    /// Increments of the last alignment sample (valid once `align` has
    /// one; navigation never starts without).
    last_sample: (Vector3<f64>, Vector3<f64>),
}

/// Runs alignment and navigation for every operation of the plan over a
/// time-ordered stream of samples. Samples outside operations are skipped.
/// Stops at the first error of the log, the navigation or the observer.
///
/// Timing: a sample belongs to the operation, to its alignment or to its
/// navigation by the midpoint of its interval (t − dt/2), so a plan whose
/// times fall on the log's sample instants is half a sample away from
/// every change of which samples are used. The outputs are counted from
/// where navigation starts in the data (the end of the last alignment
/// sample), every `1/output_rate_hz` to the nearest sample: the choice of
/// output samples does not move with the plan's times at all, and the error
/// model's intervals are exactly the integrated ones. (Outputs at
/// `nav_start + m/output_rate_hz` within a quarter sample would all move
/// one sample for a timeline 0.7 ms later at 400 Hz.)
///
/// On x86-64 CPUs with AVX2 the same code (with the strapdown step and
/// whatever of the observer inlines into it) runs compiled for AVX2: its
/// three-operand instructions spare most of SSE2's register copies, and
/// every floating-point operation is the same IEEE operation in the same
/// order (no fused multiply-add), so the navigation is the same bit for bit
/// (`nav::tests::avx2_and_baseline_builds_agree_to_the_bit`).
pub fn run_plan<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { run_plan_avx2(plan, samples, opts, observer) };
        }
    }
    run_plan_body(plan, samples, opts, observer)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_plan_avx2<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    run_plan_body(plan, samples, opts, observer)
}

/// [`run_plan`] as compiled for the baseline x86-64 (SSE2) or for AVX2.
#[inline(always)]
fn run_plan_body<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let ops = &plan.operations;
    // (start, navigation start, end) of each operation, once: `end()`
    // walks the operation's turns.
    let bounds: Vec<(f64, f64, f64)> = ops
        .iter()
        .map(|op| (op.start, op.nav_start(), op.end()))
        .collect();
    let wants_steps = observer.wants_steps();
    let out_dt = 1.0 / plan.output_rate_hz;
    let mut k = 0usize;
    let mut st: Option<OpState> = None;
    let new_state = || OpState {
        align: AlignAccumulator::default(),
        nav: None,
        last_t: None,
        last_dt: 0.0,
        covered: 0.0,
        next_out: 0.0,
        t0: 0.0,
        last_sample: (Vector3::zeros(), Vector3::zeros()),
    };
    let mut samples = samples.into_iter();
    // A sample handed back by one of the phase loops below (the first it
    // did not take), to go through the full checks here.
    let mut carried: Option<ImuSample> = None;
    loop {
        let s = match carried.take() {
            Some(s) => s,
            None => match samples.next() {
                Some(s) => s.map_err(NavError::from)?,
                None => break,
            },
        };
        if k >= ops.len() {
            break;
        }
        // Gaps: a quarter interval of timing jitter. Boundaries: the
        // sample's midpoint (half an interval).
        let tol = 0.25 * s.dt;
        let half = 0.5 * s.dt;
        // Move past operations that end before this sample.
        while k < ops.len() && s.t > bounds[k].2 + half {
            finish_operation(plan, k, st.take(), observer)?;
            k += 1;
        }
        if k >= ops.len() {
            break;
        }
        let (op_start, nav_start, _) = bounds[k];
        if s.t - s.dt < op_start - half {
            continue; // before this operation (or mostly before its start)
        }
        let state = st.get_or_insert_with(new_state);
        if let Some(prev) = state.last_t {
            if s.t - s.dt > prev + tol {
                return Err(NavError::Gap {
                    op: k + 1,
                    from: prev,
                    to: s.t - s.dt,
                }
                .into());
            }
        }
        state.last_t = Some(s.t);
        state.last_dt = s.dt;
        state.covered += s.dt;
        if s.t <= nav_start + half {
            observer.on_alignment_sample(k, &s)?;
            state.align.add(&s);
            state.last_sample = (s.dtheta, s.dv);
            state.t0 = s.t;
            carried = align_phase(&mut samples, k, bounds[k], state, observer)?;
            continue;
        }
        if state.nav.is_none() {
            let nav = start_navigation(plan, k, state, opts, observer)?;
            state.nav = Some(nav);
        }
        let mut nav = state.nav.take().expect("navigator started above");
        let phase = Phase {
            op: k,
            bounds: bounds[k],
            steps_until: if wants_steps {
                observer.steps_until(k)
            } else {
                f64::NEG_INFINITY
            },
            out_dt,
        };
        let taken = nav_sample(&phase, &s, state, &mut nav, observer)
            .and_then(|()| nav_phase(&mut samples, &phase, state, &mut nav, observer));
        state.nav = Some(nav);
        carried = taken?;
    }
    while k < ops.len() {
        finish_operation(plan, k, st.take(), observer)?;
        k += 1;
    }
    Ok(())
}

/// What the phase loops need of the operation they are in.
struct Phase {
    op: usize,
    /// (start, navigation start, end) of the operation.
    bounds: (f64, f64, f64),
    /// The observer sees the steps up to this navigation time
    /// ([`NavObserver::steps_until`]; −∞: none).
    steps_until: f64,
    out_dt: f64,
}

/// Whether `s` is the plain next sample of the phase the operation is in:
/// inside the operation (by its midpoint), no gap after `prev`, and on the
/// alignment side of the navigation start (`align`) or after it. Exactly
/// the tests of [`run_plan`]'s loop, so a sample it refuses goes there and
/// meets the same decision (or error) as it would have.
#[inline(always)]
fn in_phase(
    s: &ImuSample,
    prev: f64,
    (op_start, nav_start, end): (f64, f64, f64),
    align: bool,
) -> bool {
    let half = 0.5 * s.dt;
    let begin = s.t - s.dt;
    // The tests on which the loop acts otherwise; a NaN time fails each of
    // them there and here alike.
    let refused = s.t > end + half
        || begin < op_start - half
        || begin > prev + 0.25 * s.dt
        || (s.t <= nav_start + half) != align;
    !refused
}

/// The alignment samples of operation `k` after its first, until one that
/// is not (returned, for [`run_plan`]'s loop) or the end of the stream.
#[inline(always)]
fn align_phase<I, O>(
    samples: &mut I,
    k: usize,
    bounds: (f64, f64, f64),
    state: &mut OpState,
    observer: &mut O,
) -> Result<Option<ImuSample>, O::Error>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let Some(prev) = state.last_t else {
        return Ok(None); // not reached: the loop has just set it
    };
    // In locals, written back once: the state's fields would be stored at
    // every sample.
    let mut last: Option<ImuSample> = None;
    let mut prev = prev;
    let mut covered = state.covered;
    let mut align = state.align.clone();
    let mut out = None;
    let mut result = Ok(());
    for s in samples.by_ref() {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                result = Err(NavError::from(e).into());
                break;
            }
        };
        if !in_phase(&s, prev, bounds, true) {
            out = Some(s);
            break;
        }
        if let Err(e) = observer.on_alignment_sample(k, &s) {
            result = Err(e);
            break;
        }
        align.add(&s);
        covered += s.dt;
        prev = s.t;
        last = Some(s);
    }
    if let Some(s) = last {
        state.last_sample = (s.dtheta, s.dv);
        state.t0 = s.t;
        state.last_dt = s.dt;
        state.last_t = Some(s.t);
    }
    state.covered = covered;
    state.align = align;
    result.map(|()| out)
}

/// One navigation sample: the step, the observer's view of it, the output
/// when one is due.
#[inline(always)]
fn nav_sample<O: NavObserver + ?Sized>(
    phase: &Phase,
    s: &ImuSample,
    state: &mut OpState,
    nav: &mut Navigator,
    observer: &mut O,
) -> Result<(), O::Error> {
    let t_nav = s.t - state.t0;
    if t_nav <= phase.steps_until {
        let before = nav.quaternion();
        nav.step(s);
        observer.on_step(&StepView {
            op: phase.op,
            sample: s,
            quaternion_before: before,
            t_nav,
        })?;
    } else {
        nav.step(s);
    }
    if t_nav >= state.next_out - 0.5 * s.dt {
        emit(observer, phase.op, s.t, t_nav, nav)?;
        state.next_out += phase.out_dt;
    }
    Ok(())
}

/// The navigation samples of an operation after the one [`run_plan`]'s
/// loop has stepped, until one that is not (returned) or the end of the
/// stream.
#[inline(always)]
fn nav_phase<I, O>(
    samples: &mut I,
    phase: &Phase,
    state: &mut OpState,
    nav: &mut Navigator,
    observer: &mut O,
) -> Result<Option<ImuSample>, O::Error>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let Some(mut prev) = state.last_t else {
        return Ok(None); // not reached: the loop has just set it
    };
    let mut covered = state.covered;
    let mut last_dt = state.last_dt;
    let mut out = None;
    let mut result = Ok(());
    for s in samples.by_ref() {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                result = Err(NavError::from(e).into());
                break;
            }
        };
        if !in_phase(&s, prev, phase.bounds, false) {
            out = Some(s);
            break;
        }
        last_dt = s.dt;
        covered += s.dt;
        prev = s.t;
        if let Err(e) = nav_sample(phase, &s, state, nav, observer) {
            result = Err(e);
            break;
        }
    }
    state.last_t = Some(prev);
    state.last_dt = last_dt;
    state.covered = covered;
    result.map(|()| out)
}

fn emit<O: NavObserver + ?Sized>(
    observer: &mut O,
    op: usize,
    t: f64,
    t_nav: f64,
    nav: &Navigator,
) -> Result<(), O::Error> {
    let (x_e, x_n) = nav.position_en();
    observer.on_output(&NavRecord {
        t,
        t_nav,
        op,
        v_e: nav.v.x,
        v_n: nav.v.y,
        x_e,
        x_n,
        attitude: nav.quaternion(),
    })
}

fn start_navigation<O: NavObserver + ?Sized>(
    plan: &Plan,
    k: usize,
    state: &mut OpState,
    opts: NavOptions,
    observer: &mut O,
) -> Result<Navigator, O::Error> {
    let op = &plan.operations[k];
    if state.align.samples == 0 || state.align.duration < 0.5 * op.align_s {
        return Err(NavError::Incomplete {
            op: k + 1,
            covered: state.align.duration,
            expected: op.align_s,
            last: state.last_t.unwrap_or(op.start),
        }
        .into());
    }
    let a = state.align.finish(opts.mode, &op.initial);
    if opts.check_units {
        check_units(k, &a, plan.gravity)?;
    }
    observer.on_alignment(k, &a)?;
    let mut nav = Navigator::new(plan.site, plan.gravity, &a.attitude);
    // `align.samples > 0` (checked above), so `last_sample` is set.
    nav.set_previous(state.last_sample.0, state.last_sample.1);
    emit(observer, k, state.t0, 0.0, &nav)?;
    state.next_out = 1.0 / plan.output_rate_hz;
    Ok(nav)
}

fn check_units(k: usize, a: &Alignment, g: f64) -> Result<(), NavError> {
    let f = a.f_mean.norm();
    if (f - g).abs() <= 0.05 * g {
        return Ok(());
    }
    let hint = if (f - 1.0).abs() < 0.05 {
        "the accelerometer increments look like g·s rather than m/s: multiply dv by 9.80665"
    } else if (f * 9.80665 - g).abs() < 0.05 * g {
        "dv looks divided by g: the log must be in m/s"
    } else if (f / 1000.0 - g).abs() < 0.05 * g || (f / 100.0 - g).abs() < 0.05 * g {
        "dv looks like mm/s or cm/s: the log must be in m/s"
    } else {
        "check that dv is in m/s (SI) and that the unit is at rest during alignment"
    };
    Err(NavError::Units {
        op: k + 1,
        f_mean: f,
        g,
        hint: hint.to_string(),
    })
}

fn finish_operation<O: NavObserver + ?Sized>(
    plan: &Plan,
    k: usize,
    state: Option<OpState>,
    observer: &mut O,
) -> Result<(), O::Error> {
    let op = &plan.operations[k];
    let Some(state) = state else {
        return Err(NavError::MissingOperation {
            op: k + 1,
            start: op.start,
            end: op.end(),
        }
        .into());
    };
    let expected = op.end() - op.start;
    let last = state.last_t.unwrap_or(op.start);
    if state.nav.is_none() || last < op.end() - 1.5 * state.last_dt {
        return Err(NavError::Incomplete {
            op: k + 1,
            covered: state.covered,
            expected,
            last,
        }
        .into());
    }
    observer.on_operation_end(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 24 proper signed permutation matrices (axis-aligned attitudes).
    fn axis_aligned() -> Vec<Matrix3<f64>> {
        let perms = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let mut out = Vec::new();
        for p in perms {
            for signs in 0..8 {
                let mut c = Matrix3::zeros();
                for (row, &col) in p.iter().enumerate() {
                    c[(row, col)] = if signs & (1 << row) != 0 { -1.0 } else { 1.0 };
                }
                if c.determinant() > 0.0 {
                    out.push(c);
                }
            }
        }
        out
    }

    /// Records every step and the outputs; wants the steps.
    #[derive(Default)]
    struct StepCounter {
        inner: RecordCollector,
        steps: Vec<usize>,
    }

    impl NavObserver for StepCounter {
        type Error = NavError;
        fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
            // The attitude handed over is the navigator's before the step:
            // a rotation matrix to rounding.
            let c = step.attitude_before();
            assert!((c * c.transpose() - Matrix3::identity()).abs().max() < 1e-14);
            self.steps.push(step.op);
            Ok(())
        }
        fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), NavError> {
            self.inner.on_alignment(op, a)
        }
        fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
            self.inner.on_output(r)
        }
    }

    #[test]
    fn step_hook_sees_every_navigation_sample_and_changes_nothing() {
        let (plan, samples) = simulated_default_plan(2.0, 3, f64::INFINITY);
        let mut plain = RecordCollector::default();
        assert!(!plain.wants_steps() && !NoObserver.wants_steps());
        run_plan(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut plain,
        )
        .unwrap();
        let mut counted = StepCounter::default();
        let mut none = NoObserver;
        let mut fan = FanOut {
            first: &mut counted,
            second: &mut none,
        };
        assert!(fan.wants_steps());
        run_plan(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut fan,
        )
        .unwrap();
        // Whether `on_step` is called or not, the navigation is the same.
        assert_eq!(plain.records, counted.inner.records);
        assert_eq!(plain.alignments, counted.inner.alignments);
        // One step per sample whose midpoint lies in (nav_start, end]: on
        // the sample grid, (end − nav_start)·rate of them per operation.
        for (k, op) in plan.operations.iter().enumerate() {
            let expected = ((op.end() - op.nav_start()) * plan.sample_rate_hz).round() as usize;
            let got = counted.steps.iter().filter(|&&o| o == k).count();
            assert_eq!(got, expected, "operation {k}");
        }
    }

    /// An observer that wants the steps up to a navigation time only.
    #[derive(Default)]
    struct StepsUntil {
        until: f64,
        seen: Vec<(usize, f64)>,
    }

    impl NavObserver for StepsUntil {
        type Error = NavError;
        fn steps_until(&self, _op: usize) -> f64 {
            self.until
        }
        fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
            self.seen.push((step.op, step.t_nav));
            Ok(())
        }
    }

    #[test]
    fn an_observer_sees_the_steps_up_to_the_time_it_asks_for() {
        let (plan, samples) = simulated_default_plan(2.0, 3, f64::INFINITY);
        let until = 1.5;
        let mut all = StepsUntil {
            until: f64::INFINITY,
            ..Default::default()
        };
        run_plan(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut all,
        )
        .unwrap();
        let mut part = StepsUntil {
            until,
            ..Default::default()
        };
        run_plan(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut part,
        )
        .unwrap();
        // Exactly the steps at or before the time, in every operation.
        let expected: Vec<_> = all.seen.iter().copied().filter(|s| s.1 <= until).collect();
        assert!(!expected.is_empty() && expected.len() < all.seen.len());
        assert_eq!(part.seen, expected);
        // A fan-out asks for what either of the observers that want steps asks.
        let (mut a, mut b) = (
            StepsUntil {
                until: 1.0,
                ..Default::default()
            },
            StepsUntil {
                until: 3.0,
                ..Default::default()
            },
        );
        let fan = FanOut {
            first: &mut a,
            second: &mut b,
        };
        assert_eq!(fan.steps_until(0), 3.0);
        let (mut a, mut none) = (
            StepsUntil {
                until: 1.0,
                ..Default::default()
            },
            NoObserver,
        );
        let fan = FanOut {
            first: &mut a,
            second: &mut none,
        };
        assert_eq!(fan.steps_until(0), 1.0);
        let (mut x, mut y) = (NoObserver, NoObserver);
        assert_eq!(
            FanOut {
                first: &mut x,
                second: &mut y
            }
            .steps_until(0),
            f64::NEG_INFINITY
        );
    }

    /// The default plan with `nav_time` s of navigation, the nav unit simulated
    /// with `seed`: the timed plan and the samples up to time `until`.
    fn simulated_default_plan(
        nav_time: f64,
        seed: u64,
        until: f64,
    ) -> (crate::plan::Plan, Vec<ImuSample>) {
        let plan = crate::plan::Plan::default_plan()
            .with_nav_time(nav_time)
            .unwrap();
        let unit = crate::imu::UnitSpec::preset("nav").unwrap();
        let truth = crate::sim::draw_truth(&plan, &unit, seed);
        let mut samples = Vec::new();
        let run = crate::sim::simulate(&plan, &unit, &truth, seed, |s| {
            if s.t <= until {
                samples.push(*s);
            }
            Ok::<(), ()>(())
        })
        .unwrap();
        (run.plan, samples)
    }

    /// The default plan with `nav_time` s of navigation, simulated for the
    /// nav unit with `seed`, cut to its first two operations: the timed plan
    /// and the samples up to 1 s after the second operation's end.
    fn first_two_operations(nav_time: f64, seed: u64) -> (crate::plan::Plan, Vec<ImuSample>) {
        let plan = crate::plan::Plan::default_plan()
            .with_nav_time(nav_time)
            .unwrap();
        let end = crate::sim::timed_plan(&plan).operations[1].end() + 1.0;
        let (mut plan, samples) = simulated_default_plan(nav_time, seed, end);
        plan.operations.truncate(2);
        (plan, samples)
    }

    /// The AVX2 build of `run_plan` (taken on this CPU when it has AVX2)
    /// against the baseline x86-64 build of the same code: every record,
    /// alignment and the attitude handed to every step are the same bit for
    /// bit, over the first two operations of the default plan (their turns
    /// and 30 s of rest each). Without AVX2 both calls take the baseline
    /// build and the test shows nothing; it says so.
    #[test]
    fn avx2_and_baseline_builds_agree_to_the_bit() {
        #[derive(Default)]
        struct Everything {
            inner: RecordCollector,
            attitudes: Vec<Matrix3<f64>>,
        }
        impl NavObserver for Everything {
            type Error = NavError;
            fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
                self.attitudes.push(step.attitude_before());
                Ok(())
            }
            fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), NavError> {
                self.inner.on_alignment(op, a)
            }
            fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
                self.inner.on_output(r)
            }
        }
        let (plan, samples) = first_two_operations(30.0, 5);
        let mut fast = Everything::default();
        run_plan(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut fast,
        )
        .unwrap();
        let mut base = Everything::default();
        run_plan_body(
            &plan,
            samples.iter().copied().map(Ok),
            NavOptions::default(),
            &mut base,
        )
        .unwrap();
        #[cfg(target_arch = "x86_64")]
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: both runs took the baseline build");
        }
        assert_eq!(fast.inner.alignments.len(), 2);
        assert!(fast.attitudes.len() > 20_000, "{}", fast.attitudes.len());
        assert_eq!(fast.inner.records, base.inner.records);
        assert_eq!(fast.inner.alignments, base.inner.alignments);
        assert_eq!(fast.attitudes, base.attitudes);
    }

    /// The log's faults are found wherever they fall, with the alignment
    /// and the navigation running in loops of their own: a gap inside
    /// the alignment and inside the navigation (with the times around it),
    /// a log that stops inside an operation, an operation with no samples.
    #[test]
    fn gaps_and_missing_data_are_found_in_either_phase() {
        let (plan, samples) = first_two_operations(5.0, 2);
        let run_on = |log: &[ImuSample]| {
            run_plan(
                &plan,
                log.iter().copied().map(Ok),
                NavOptions::default(),
                &mut NoObserver,
            )
        };
        run_on(&samples).expect("the whole log navigates");
        let op = &plan.operations[0];
        let index_at = |t: f64| samples.iter().position(|s| s.t >= t).unwrap();
        // Ten samples taken out in the middle of the alignment, then in the
        // middle of the navigation (after the turn).
        for t in [op.start + 0.5 * op.align_s, op.end() - 2.0] {
            let i = index_at(t);
            let mut log = samples.clone();
            log.drain(i..i + 10);
            match run_on(&log) {
                Err(NavError::Gap { op: 1, from, to }) => {
                    assert_eq!(from, samples[i - 1].t);
                    assert_eq!(to, samples[i + 10].t - samples[i + 10].dt);
                }
                other => panic!("gap at {t} s: {other:?}"),
            }
        }
        // The log stops 1 s before the end of the first operation.
        let log = &samples[..index_at(op.end() - 1.0)];
        assert!(
            matches!(run_on(log), Err(NavError::Incomplete { op: 1, .. })),
            "{:?}",
            run_on(log)
        );
        // The log stops before the second operation starts.
        let log = &samples[..index_at(op.end() + 0.1)];
        assert!(
            matches!(run_on(log), Err(NavError::MissingOperation { op: 2, .. })),
            "{:?}",
            run_on(log)
        );
    }

    #[test]
    fn shepperd_round_trips_every_axis_aligned_attitude() {
        let all = axis_aligned();
        assert_eq!(all.len(), 24);
        for c in all {
            let back = quaternion_from_dcm(&c).to_rotation_matrix().into_inner();
            // Exact entries 0, ±1: only the rounding of √ and the products.
            assert!((back - c).abs().max() < 1e-15, "{c} -> {back}");
        }
    }

    #[test]
    fn shepperd_round_trips_rotations_near_180_degrees() {
        // Angles within 1e-9 rad of 180° about assorted axes, where the
        // trace is -1 and the scalar part vanishes.
        for (i, axis) in [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -0.8, 0.52),
            Vector3::new(-0.1, 0.2, 0.97),
        ]
        .iter()
        .enumerate()
        {
            for angle in [std::f64::consts::PI, std::f64::consts::PI - 1e-9, 3.0] {
                let c = Rotation3::from_scaled_axis(axis.normalize() * angle).into_inner();
                let back = quaternion_from_dcm(&c).to_rotation_matrix().into_inner();
                assert!((back - c).abs().max() < 1e-15, "case {i}, angle {angle}");
            }
        }
    }
}
