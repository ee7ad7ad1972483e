//! Linearized SINS error model of one operation (docs/model.md §3), built from the
//! unit's own computed attitude and measured increments, so that the same
//! code runs on simulated and on real logs.
//!
//! State x ∈ R⁷ = [δx_E, δx_N, δV_E, δV_N, φ_E, φ_N, φ_U] with C̃ = (I − [φ×])C.
//! Constants c ∈ R^C = (p, δg): the instrument parameters of the unit's
//! [`crate::imu::TermSet`] (27, 31 or 46) and, last, the error of the site
//! gravity value (it only enters the gravity measurement). C is a const
//! generic (default [`NC`] = 28) so that each supported set gets static
//! matrices: the 27-parameter path pays nothing for the larger sets.
//!
//! ```text
//! ẋ = A x + B(t) p + noise,   B: δV̇_h += (C·Δf_b)_h,  φ̇ += −C·Δω_b
//! ```
//!
//! Over each output interval [t_m, t_m + T] the model is discretized as
//! x_{m+1} = Φ x_m + G c + w with Φ = e^{AT} (exact), and
//! G = Φ(T)·Σ_i Φ(−u_i) ΔB_i, where ΔB_i is B integrated over IMU step i from
//! its increments and u_i its midpoint in the interval; Φ(−u) is expanded to
//! second order (the third-order term is ~(ω_s·T)²·gT ≈ 1e-8 relative). The
//! ω̇ terms of the size effect are integrated as rate differences
//! (integration by parts): the change of the plan's nominal body rate over
//! each step, which telescopes exactly over a turn. Not the measured rates:
//! their differences telescope to the gyro noise of the one sample that
//! ends each output interval (1.7e-3 rad/s for a MEMS unit at 400 Hz), a
//! regressor the filter took for information on ρ (docs/model.md §6 (b)).
//!
//! The vertical information (the gravity measurement of every alignment and
//! rest) is in `vertical`.

mod vertical;

pub use vertical::{
    rest_spans, split_spans, vertical_row, GravityMeasurement, RestMeans, RestSpan, SpanSum,
};

use nalgebra::{Matrix2, Matrix3, SMatrix, UnitQuaternion, Vector2, Vector3};

use crate::motion::BenchMotion;
use crate::nav::skew;

use crate::earth::{Site, WGS84_OMEGA};
use crate::imu::{size_effect_jacobian, AlignmentMode, Param, RateProducts};
use crate::nav::{Alignment, NavError, NavObserver, NavRecord, StepView};
use crate::plan::Plan;
use crate::telescope::{
    Layout, Mat7, Mat7C, Scaling, VecC, DV_E, DV_N, DX_E, DX_N, NC, NX, PHI_E, PHI_N, PHI_U,
};

/// Margin around the planned turn inside which measured rates are used (s).
pub const TURN_MARGIN_S: f64 = 1.0;

/// Statistical settings of the model (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelNoise {
    /// Velocity random walk (m/s/√s).
    pub vrw: f64,
    /// Angle random walk (rad/√s).
    pub arw: f64,
    /// White velocity measurement noise (base vibration), m/s.
    pub velocity_sigma: f64,
    /// σ of the bench heading in bench-heading alignment (rad).
    pub bench_heading_sigma: f64,
    /// Prior σ of the initial position error (m): the bench is surveyed.
    pub position_sigma: f64,
}

/// The continuous system matrix A on a fixed base (docs/model.md §3).
pub fn system_matrix(site: &Site, g: f64) -> Mat7 {
    let (s, c) = site.lat_rad.sin_cos();
    let (ws, wc) = (WGS84_OMEGA * s, WGS84_OMEGA * c);
    let (rm, rn) = (site.r_meridian(), site.r_prime_vertical());
    let mut a = Mat7::zeros();
    a[(DX_E, DV_E)] = 1.0;
    a[(DX_N, DV_N)] = 1.0;
    a[(DV_E, DV_N)] = 2.0 * ws;
    a[(DV_E, PHI_N)] = -g;
    a[(DV_N, DV_E)] = -2.0 * ws;
    a[(DV_N, PHI_E)] = g;
    a[(PHI_E, DV_N)] = -1.0 / rm;
    a[(PHI_E, PHI_N)] = ws;
    a[(PHI_E, PHI_U)] = -wc;
    a[(PHI_N, DV_E)] = 1.0 / rn;
    a[(PHI_N, DX_N)] = -ws / rm;
    a[(PHI_N, PHI_E)] = -ws;
    a[(PHI_U, DV_E)] = s / c / rn;
    a[(PHI_U, DX_N)] = wc / rm;
    a[(PHI_U, PHI_E)] = wc;
    a
}

/// e^{A t} by scaling and squaring of a Taylor series.
pub fn expm(a: &Mat7, t: f64) -> Mat7 {
    let m = a * t;
    let norm = m.abs().row_sum().max();
    let squarings = if norm > 0.05 {
        (norm / 0.05).log2().ceil() as i32
    } else {
        0
    };
    let ms = m / 2f64.powi(squarings);
    let mut term = Mat7::identity();
    let mut sum = Mat7::identity();
    for k in 1..=10 {
        term = term * ms / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// Sensitivity of the nav-frame specific-force error (rows E, N, U) and of
/// the nav-frame rate error to the constants, for body quantities integrated
/// over an interval: `dv` = ∫f̃, `dtheta` = ∫ω̃, `dtheta_nav` = ∫ω_nb (the
/// rotation relative to the navigation frame, for the time offset),
/// `quad` = ∫ω_iω_j, `d_rate` = ∫ω̇, `dt` = duration, `c` = C_b^n. Returns
/// (∂∫Δf^n/∂c, ∂∫Δω^n/∂c) over the C − 1 parameters (δg, the last
/// column, is zero here).
///
/// Extended terms (when C − 1 > 27), with f and ω taken constant over the
/// interval: k2_i → f_i²·dt, as_i → |f_i|·dt, asg_i → |ω_i|·dt, G_ij →
/// f_j·dt in gyro i, and τ → ω_nb × f·dt: the accelerometer lags by τ, so
/// it reads f(t − τ) ≈ f − τḟ, and on a fixed base ḟ^b = −ω_nb × f^b.
#[allow(clippy::too_many_arguments)]
pub fn sensitivities<const C: usize>(
    c: &Matrix3<f64>,
    dv: &Vector3<f64>,
    dtheta: &Vector3<f64>,
    dtheta_nav: &Vector3<f64>,
    quad: &RateProducts,
    d_rate: &Vector3<f64>,
    dt: f64,
) -> (SMatrix<f64, 3, C>, SMatrix<f64, 3, C>) {
    let mut jf = SMatrix::<f64, 3, C>::zeros();
    let mut jw = SMatrix::<f64, 3, C>::zeros();
    let col = |j: usize| c.column(j).into_owned();
    for j in 0..3 {
        jf.set_column(Param::BAx.index() + j, &(col(j) * dt));
        jf.set_column(Param::SAx.index() + j, &(col(j) * dv[j]));
        jw.set_column(Param::BGx.index() + j, &(col(j) * dt));
        jw.set_column(Param::SGx.index() + j, &(col(j) * dtheta[j]));
    }
    jf.set_column(Param::GammaAYx.index(), &(col(1) * dv.x));
    jf.set_column(Param::GammaAZx.index(), &(col(2) * dv.x));
    jf.set_column(Param::GammaAZy.index(), &(col(2) * dv.y));
    let size = c * size_effect_jacobian(quad, d_rate);
    for j in 0..6 {
        jf.set_column(Param::RhoXy.index() + j, &size.column(j).into_owned());
    }
    for (p, i, j) in [
        (Param::GammaGXy, 0, 1),
        (Param::GammaGXz, 0, 2),
        (Param::GammaGYx, 1, 0),
        (Param::GammaGYz, 1, 2),
        (Param::GammaGZx, 2, 0),
        (Param::GammaGZy, 2, 1),
    ] {
        jw.set_column(p.index(), &(col(i) * dtheta[j]));
    }
    let n = C - 1;
    if n > Param::TauGa.index() {
        for j in 0..3 {
            jf.set_column(Param::K2x.index() + j, &(col(j) * (dv[j] * dv[j] / dt)));
        }
        jf.set_column(Param::TauGa.index(), &(c * dtheta_nav.cross(dv) / dt));
    }
    if n > Param::GsZz.index() {
        for j in 0..3 {
            jf.set_column(Param::AsX.index() + j, &(col(j) * dv[j].abs()));
            jw.set_column(Param::AsgX.index() + j, &(col(j) * dtheta[j].abs()));
        }
        for i in 0..3 {
            for j in 0..3 {
                jw.set_column(Param::GsXx.index() + 3 * i + j, &(col(i) * dv[j]));
            }
        }
    }
    (jf, jw)
}

/// Start of an operation: x_k(0) = L c + w, w ~ N(0, W); the gravity
/// measurement of the alignment z_g = h_g·c + n_g.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationStart<const C: usize = NC> {
    pub link: Mat7C<C>,
    pub noise: Mat7,
    pub gravity: GravityMeasurement<C>,
}

impl<const C: usize> OperationStart<C> {
    /// An operation start in scaled coordinates X̃ = D⁻¹X: L̃ = D_x⁻¹ L D_c,
    /// W̃ = D_x⁻¹ W D_x⁻¹, h̃_g = h_g D_c (all 28 constants; without the
    /// gravity measurement the δg column is zero and stays inert).
    /// C must be the number of parameters + 1.
    pub fn scaled(&self, scaling: &Scaling) -> OperationStart<C> {
        let (s, dx, dc) = (self, &scaling.block_scale, &scaling.const_sigma[..C]);
        OperationStart {
            link: Mat7C::<C>::from_fn(|i, j| s.link[(i, j)] * dc[j] / dx[i]),
            noise: Mat7::from_fn(|i, j| s.noise[(i, j)] / (dx[i] * dx[j])),
            gravity: s.gravity.scaled(scaling),
        }
    }
}

/// One output interval: x⁺ = Φx + Gc + w (w ~ N(0, Q)), then z = Hx + r
/// with H picking δV_E, δV_N.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval<const C: usize = NC> {
    pub phi: Mat7,
    pub g: Mat7C<C>,
    pub q: Mat7,
    pub z: Vector2<f64>,
    pub r: Matrix2<f64>,
    /// Time since navigation start at the end of the interval (s).
    pub t_nav: f64,
}

impl<const C: usize> Interval<C> {
    /// An output interval in scaled coordinates: Φ̃ = D_x⁻¹ΦD_x,
    /// G̃ = D_x⁻¹GD_c, Q̃ = D_x⁻¹QD_x⁻¹; z and R stay in m/s (the scale of the
    /// velocity states goes into H, [`Scaling::velocity_h`]).
    pub fn scaled(&self, scaling: &Scaling) -> Interval<C> {
        let (m, dx, dc) = (self, &scaling.block_scale, &scaling.const_sigma[..C]);
        Interval {
            phi: Mat7::from_fn(|i, j| m.phi[(i, j)] * dx[j] / dx[i]),
            g: Mat7C::<C>::from_fn(|i, j| m.g[(i, j)] * dc[j] / dx[i]),
            q: Mat7::from_fn(|i, j| m.q[(i, j)] / (dx[i] * dx[j])),
            z: m.z,
            r: m.r,
            t_nav: m.t_nav,
        }
    }
}

/// The navigation-time windows (from the navigation start) in which the
/// error model uses measured rates: each turn widened by
/// [`TURN_MARGIN_S`] on both sides.
pub fn turn_windows(op: &crate::plan::Operation) -> Vec<(f64, f64)> {
    let mut from = op.pre_s;
    op.steps
        .iter()
        .map(|s| {
            let w = (
                from - TURN_MARGIN_S,
                from + s.profile.duration() + TURN_MARGIN_S,
            );
            from += s.profile.duration() + s.rest_s;
            w
        })
        .collect()
}

/// Consumer of the model as it is built (the filters).
pub trait ModelSink<const C: usize = NC> {
    type Error;
    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), Self::Error>;
    fn interval(&mut self, op: usize, interval: &Interval<C>) -> Result<(), Self::Error>;
    /// The gravity measurement of one rest of operation `op`, after its
    /// last interval: a measurement of the constants alone, so where in the
    /// operation it is taken does not change the posterior.
    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), Self::Error>;
    fn end_operation(&mut self, _op: usize) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The alignment links of docs/model.md §3, to first order:
/// φ_E = −Δf_N/g, φ_N = Δf_E/g, φ_U = tanL·Δf_E/g − Δω_E/(Ω cosL)
/// (self-alignment) or independent bench-heading noise.
pub fn operation_start<const C: usize>(
    site: &Site,
    g: f64,
    mode: AlignmentMode,
    alignment: &Alignment,
    noise: &ModelNoise,
) -> OperationStart<C> {
    let c = alignment.attitude;
    let w = alignment.w_mean;
    let quad = RateProducts::constant(&w, 1.0);
    // At rest the unit does not turn relative to the navigation frame.
    let zero = Vector3::zeros();
    let (jf, jw) = sensitivities::<C>(&c, &alignment.f_mean, &w, &zero, &quad, &zero, 1.0);
    let tan_l = site.lat_rad.tan();
    let wc = WGS84_OMEGA * site.lat_rad.cos();
    let mut link = Mat7C::<C>::zeros();
    let (fe, fn_, fu) = (jf.row(0), jf.row(1), jf.row(2));
    link.set_row(PHI_E, &(-fn_ / g));
    link.set_row(PHI_N, &(fe / g));
    // Averaged noise of the alignment: n̄_a ~ VRW²/T, n̄_g ~ ARW²/T per nav axis.
    let t = alignment.duration;
    let (va, vg) = (noise.vrw * noise.vrw / t, noise.arw * noise.arw / t);
    let mut wn = Mat7::zeros();
    wn[(DX_E, DX_E)] = noise.position_sigma.powi(2);
    wn[(DX_N, DX_N)] = noise.position_sigma.powi(2);
    wn[(DV_E, DV_E)] = noise.velocity_sigma.powi(2);
    wn[(DV_N, DV_N)] = noise.velocity_sigma.powi(2);
    wn[(PHI_E, PHI_E)] = va / (g * g);
    wn[(PHI_N, PHI_N)] = va / (g * g);
    match mode {
        AlignmentMode::SelfAlign => {
            link.set_row(PHI_U, &(fe * (tan_l / g) - jw.row(0) / wc));
            wn[(PHI_N, PHI_U)] = va * tan_l / (g * g);
            wn[(PHI_U, PHI_N)] = wn[(PHI_N, PHI_U)];
            wn[(PHI_U, PHI_U)] = va * (tan_l / g).powi(2) + vg / (wc * wc);
        }
        AlignmentMode::BenchHeading => {
            wn[(PHI_U, PHI_U)] = noise.bench_heading_sigma.powi(2);
        }
    }
    let mut row = fu.into_owned();
    row[Layout::dg_column(C)] = 1.0;
    OperationStart {
        link,
        noise: wn,
        gravity: GravityMeasurement {
            row,
            z: alignment.f_mean.norm() - g,
            r: mean_variance(noise, t),
            t_s: t,
            rest: None,
        },
    }
}

/// Variance of a mean specific force over `t` seconds: VRW²/t per axis.
pub fn mean_variance(noise: &ModelNoise, t: f64) -> f64 {
    (noise.vrw * noise.vrw / t).max(1e-24)
}

/// Why building the model stopped: the navigation failed, or the sink (a
/// filter) did.
#[derive(Debug, thiserror::Error)]
pub enum ModelError<E: std::error::Error + 'static> {
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error(transparent)]
    Sink(E),
}

/// Builds the model while the navigator runs (a [`NavObserver`]) and hands
/// it to a [`ModelSink`] operation by operation.
pub struct ModelBuilder<'a, S: ModelSink<C>, const C: usize = NC> {
    pub sink: &'a mut S,
    site: Site,
    g: f64,
    a: Mat7,
    a2: Mat7,
    mode: AlignmentMode,
    noise: ModelNoise,
    q_c: Mat7,
    // Moments Σ u^j ΔB_i over the current interval (rows δV_E..φ_U).
    s: [Mat7C<C>; 3],
    /// Whether `s` holds anything this interval (else the interval is one
    /// rest stretch, whose G needs one product instead of three).
    s_used: bool,
    /// ΦA and ΦA²/2 for the cached Φ (same T).
    phi_powers: Option<(f64, Mat7, Mat7)>,
    t_start: f64,
    cache: Option<(f64, Mat7, Mat7)>,
    /// Constants to linearize about (see [`ModelBuilder::linearize_about`]).
    about: Option<VecC<C>>,
    /// Rotation applied to the computed attitude before evaluating B.
    correction: Matrix3<f64>,
    /// Per operation, the navigation-time windows that contain its turns.
    turn_windows: Vec<Vec<(f64, f64)>>,
    windows: Vec<(f64, f64)>,
    /// The same windows on the plan's timeline (absolute, s): the gyro
    /// regressors use the plan's times, not the navigation's, so a turn is
    /// where the plan puts it whichever sample navigation starts at.
    plan_windows: Vec<Vec<(f64, f64)>>,
    moving_windows: Vec<(f64, f64)>,
    /// Velocity is measured inside the turn windows too (the reference
    /// point lies on every turn axis).
    measure_in_turns: bool,
    /// Per operation, the nominal motion and the operation start (its time
    /// origin, absolute s), for the ω̇ regressor.
    motions: Vec<(BenchMotion, f64)>,
    motion: Option<(BenchMotion, f64)>,
    earth_rate: Vector3<f64>,
    /// Rest steps not yet added: (Σdt, Σu·dt, Σu²·dt) and the attitude
    /// before the last of them.
    rest: (f64, f64, f64),
    rest_attitude: UnitQuaternion<f64>,
    was_resting: bool,
    /// Per operation, the rest spans whose mean specific force is a
    /// gravity measurement, and the current operation's sums.
    rest_spans: Vec<Vec<RestSpan>>,
    rest_means: RestMeans,
}

impl<'a, S: ModelSink<C>, const C: usize> ModelBuilder<'a, S, C> {
    pub fn new(plan: &Plan, mode: AlignmentMode, noise: ModelNoise, sink: &'a mut S) -> Self {
        let a = system_matrix(&plan.site, plan.gravity);
        let mut q_c = Mat7::zeros();
        q_c[(DV_E, DV_E)] = noise.vrw * noise.vrw;
        q_c[(DV_N, DV_N)] = noise.vrw * noise.vrw;
        for i in [PHI_E, PHI_N, PHI_U] {
            q_c[(i, i)] = noise.arw * noise.arw;
        }
        ModelBuilder {
            sink,
            site: plan.site,
            g: plan.gravity,
            a,
            a2: a * a,
            mode,
            noise,
            q_c,
            s: [Mat7C::<C>::zeros(); 3],
            s_used: false,
            phi_powers: None,
            t_start: 0.0,
            cache: None,
            about: None,
            correction: Matrix3::identity(),
            turn_windows: plan.operations.iter().map(turn_windows).collect(),
            windows: Vec::new(),
            plan_windows: plan
                .operations
                .iter()
                .map(|o| {
                    let t0 = o.nav_start();
                    turn_windows(o)
                        .iter()
                        .map(|w| (t0 + w.0, t0 + w.1))
                        .collect()
                })
                .collect(),
            moving_windows: Vec::new(),
            measure_in_turns: plan.reference_on_axes,
            motions: plan
                .operations
                .iter()
                .map(|o| (o.motion(&plan.site), o.start))
                .collect(),
            motion: None,
            earth_rate: plan.site.earth_rate_enu(),
            rest: (0.0, 0.0, 0.0),
            rest_attitude: UnitQuaternion::identity(),
            was_resting: false,
            rest_spans: plan.operations.iter().map(rest_spans).collect(),
            rest_means: RestMeans::default(),
        }
    }

    /// The gravity measurement at the alignments only: no rest spans.
    pub fn without_rest_gravity(mut self) -> Self {
        self.rest_spans.iter_mut().for_each(Vec::clear);
        self
    }

    /// Splits each operation's rest spans at navigation times
    /// (`at[w][k]`: time w of operation k), so that a filter that reads its
    /// posterior at those cut-offs takes only the rests before them (the
    /// study's τ windows, [`crate::compare`]).
    pub fn split_rests_at(mut self, at: &[Vec<f64>]) -> Self {
        for (k, spans) in self.rest_spans.iter_mut().enumerate() {
            let cuts: Vec<f64> = at.iter().filter_map(|w| w.get(k).copied()).collect();
            *spans = split_spans(spans, &cuts);
        }
        self
    }

    /// Linearize about known constants c (second-order accurate): B and the
    /// alignment links are evaluated at the attitude halfway between the
    /// computed one and the true one, (I + ½[φ₀×])·C̃ with φ₀ = L·c the
    /// alignment error. The exact attitude-error kinematics
    /// φ̇ = −C̃δω + ½φ×(C̃δω) + … (Bortz) make the midpoint the right place;
    /// with C̃ alone, a 1° heading error from a 10σ gyro bias doubles the
    /// second-order drift of operations whose first-order signal is zero.
    pub fn linearize_about(mut self, c: VecC<C>) -> Self {
        self.about = Some(c);
        self
    }

    /// Φ(T) and Q_d(T) = ∫₀ᵀ Φ(s) Q_c Φ(s)ᵀ ds (Simpson, 16 panels; the
    /// integrand varies on the scale 1/g ≫ T/16), cached by T.
    fn transition(&mut self, t: f64) -> (Mat7, Mat7) {
        if let Some((tc, phi, q)) = self.cache {
            // Relative: output times accumulate rounding at long τ.
            if (tc - t).abs() <= 1e-9 * t.abs() {
                return (phi, q);
            }
        }
        let n = 16;
        let mut q = Mat7::zeros();
        for i in 0..=n {
            let s = t * i as f64 / n as f64;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let p = expm(&self.a, s);
            q += p * self.q_c * p.transpose() * w;
        }
        q *= t / (3.0 * n as f64);
        let q = 0.5 * (q + q.transpose());
        let phi = expm(&self.a, t);
        self.cache = Some((t, phi, q));
        (phi, q)
    }
}

impl<S: ModelSink<C>, const C: usize> ModelBuilder<'_, S, C> {
    /// ∫ω̇ over the step ending at `t` (absolute, s): the change of the
    /// plan's nominal body rate (zero outside the turn). The timeline
    /// enters continuously: a start found a millisecond off moves it by
    /// ω̇·1 ms during the ramps only.
    fn nominal_rate_change(&self, t: f64, dt: f64) -> Vector3<f64> {
        let Some((m, start)) = &self.motion else {
            return Vector3::zeros();
        };
        m.rate_change(t - start - dt, t - start)
    }

    /// A step whose regressor is added on its own (in a turn, or the first
    /// at rest): kept out of line, so that the rest steps' accumulation
    /// inlines into the navigator's loop.
    #[inline(never)]
    fn regressor_step(&mut self, step: &StepView<'_>, moving: bool, u: f64) {
        let s = step.sample;
        self.flush_rest();
        self.was_resting = !moving;
        let attitude = step.attitude_before();
        let dtheta = if moving {
            s.dtheta
        } else {
            attitude.transpose() * self.earth_rate * s.dt
        };
        let d_rate = self.nominal_rate_change(s.t, s.dt);
        let db = self.step_regressor(&attitude, &dtheta, &d_rate, s.dt);
        self.s[0] += db;
        self.s[1] += db * u;
        self.s[2] += db * (u * u);
        self.s_used = true;
    }

    /// B integrated over one step from the gyro increments used (measured
    /// or nominal), the rate change `d_rate` = ∫ω̇ and the computed attitude
    /// before the step.
    fn step_regressor(
        &mut self,
        attitude_before: &Matrix3<f64>,
        dtheta: &Vector3<f64>,
        d_rate: &Vector3<f64>,
        dt: f64,
    ) -> Mat7C<C> {
        let quad = RateProducts {
            xy: dtheta.x * dtheta.y / dt,
            xz: dtheta.x * dtheta.z / dt,
            yz: dtheta.y * dtheta.z / dt,
        };
        let half = 0.5 * dtheta;
        let c_mid = self.correction * attitude_before * (Matrix3::identity() + skew(&half));
        // On a fixed base with the reference point on the turn axis the
        // specific force is gravity: f_b·dt = C̃ᵀ(0, 0, g)·dt. The measured Δv
        // would put the base vibration and the VRW noise into the regressor
        // of the scale factors, the very noise the filter treats as
        // measurement noise (errors in variables: in a Monte Carlo that
        // biases the mean scale factor by 2σ).
        let f_dt = c_mid.transpose() * Vector3::new(0.0, 0.0, self.g * dt);
        let dtheta_nav = dtheta - c_mid.transpose() * self.earth_rate * dt;
        let (jf, jw) = sensitivities::<C>(&c_mid, &f_dt, dtheta, &dtheta_nav, &quad, d_rate, dt);
        let mut db = Mat7C::<C>::zeros();
        // Rows δV_E, δV_N take Δf_E, Δf_N; rows φ_E..φ_U take −Δω.
        db.fixed_rows_mut::<2>(DV_E)
            .copy_from(&jf.fixed_rows::<2>(0));
        db.fixed_rows_mut::<3>(PHI_E).copy_from(&(-jw));
        db
    }

    /// The accumulated rest steps, taken out: the regressor of a nominal
    /// step of length h at the last attitude, and the moments Σdt, Σu·dt,
    /// Σu²·dt divided by h (so that regressor × moment is the regressor per
    /// unit time × moment, with three divisions instead of one per entry).
    fn take_rest(&mut self) -> Option<(Mat7C<C>, (f64, f64, f64))> {
        let (m0, m1, m2) = std::mem::replace(&mut self.rest, (0.0, 0.0, 0.0));
        if m0 == 0.0 {
            return None;
        }
        let c = self.rest_attitude.to_rotation_matrix().into_inner();
        // Evaluated over a nominal 1 ms step (the half-step rotation in
        // `step_regressor` must stay a sample's, not a second's).
        let h = 1e-3;
        let dtheta = c.transpose() * self.earth_rate * h;
        Some((
            self.step_regressor(&c, &dtheta, &Vector3::zeros(), h),
            (m0 / h, m1 / h, m2 / h),
        ))
    }

    /// Adds the accumulated rest steps to the moments `s`.
    fn flush_rest(&mut self) {
        if let Some((rate_db, (m0, m1, m2))) = self.take_rest() {
            self.s[0] += rate_db * m0;
            self.s[1] += rate_db * m1;
            self.s[2] += rate_db * m2;
            self.s_used = true;
        }
    }

    /// G of the interval that ends at `t` (from its start) with transition Φ.
    /// An interval that is one rest stretch (the common case) has
    /// s_j = R·m_j for one regressor R, so G = (m₀Φ − m₁ΦA + ½m₂ΦA²)·R: one
    /// 7×7 by 7×NC product instead of three, and of that only the columns
    /// δV_E…φ_U of the 7×7 factor, since R's position rows are zero
    /// ([`ModelBuilder::step_regressor`] sets rows δV_E…φ_U only).
    fn interval_g(&mut self, t: f64, phi: &Mat7) -> Mat7C<C> {
        if self.s_used {
            self.flush_rest();
            return phi * (self.s[0] - self.a * self.s[1] + 0.5 * self.a2 * self.s[2]);
        }
        let Some((rate_db, (m0, m1, m2))) = self.take_rest() else {
            return Mat7C::<C>::zeros();
        };
        // Keyed like Φ itself: by the T of `transition`'s cache.
        let key = self.cache.map_or(t, |c| c.0);
        let (pa, pa2) = match self.phi_powers {
            Some((tc, pa, pa2)) if tc == key => (pa, pa2),
            _ => {
                let (pa, pa2) = (phi * self.a, 0.5 * phi * self.a2);
                self.phi_powers = Some((key, pa, pa2));
                (pa, pa2)
            }
        };
        const ROWS: usize = NX - DV_E;
        debug_assert!(rate_db.fixed_rows::<DV_E>(0).iter().all(|v| *v == 0.0));
        let factor = phi * m0 - pa * m1 + pa2 * m2;
        factor.fixed_columns::<ROWS>(DV_E) * rate_db.fixed_rows::<ROWS>(DV_E)
    }
}

impl<S: ModelSink<C>, const C: usize> NavObserver for ModelBuilder<'_, S, C>
where
    S::Error: std::error::Error + 'static,
{
    type Error = ModelError<S::Error>;

    fn on_alignment(&mut self, op: usize, alignment: &Alignment) -> Result<(), Self::Error> {
        let mut start = operation_start::<C>(&self.site, self.g, self.mode, alignment, &self.noise);
        self.correction = Matrix3::identity();
        if let Some(c) = self.about {
            let phi0 = start.link * c;
            let half = 0.5 * Vector3::new(phi0[PHI_E], phi0[PHI_N], phi0[PHI_U]);
            self.correction = Matrix3::identity() + skew(&half);
            let mut corrected = *alignment;
            corrected.attitude = self.correction * alignment.attitude;
            start = operation_start::<C>(&self.site, self.g, self.mode, &corrected, &self.noise);
        }
        self.s = [Mat7C::<C>::zeros(); 3];
        self.s_used = false;
        self.t_start = 0.0;
        self.windows = self
            .turn_windows
            .get(op)
            .cloned()
            .unwrap_or_else(|| vec![(0.0, f64::INFINITY)]);
        self.moving_windows = self
            .plan_windows
            .get(op)
            .cloned()
            .unwrap_or_else(|| vec![(f64::NEG_INFINITY, f64::INFINITY)]);
        self.motion = self.motions.get(op).cloned();
        self.rest = (0.0, 0.0, 0.0);
        self.was_resting = false;
        self.rest_means = RestMeans::new(self.rest_spans.get(op).cloned().unwrap_or_default());
        self.sink
            .begin_operation(op, &start)
            .map_err(ModelError::Sink)
    }

    #[inline]
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), Self::Error> {
        let s = step.sample;
        let correction = self.correction;
        self.rest_means.step(step.t_nav, s.dt, &s.dv, || {
            correction * step.attitude_before()
        });
        // Gyro regressors: the measured increments during the turn (its
        // window from the plan, widened by a margin), the Earth rate in the
        // computed frame at rest. As with f below, measured increments at
        // rest would put the angle random walk into the regressors of the
        // gyro scale factors and proof-mass offsets (errors in variables:
        // z-scores of 4–6 for a MEMS unit).
        let moving = self
            .moving_windows
            .iter()
            .any(|w| s.t >= w.0 && s.t - s.dt <= w.1);
        let u = step.t_nav - 0.5 * s.dt - self.t_start;
        if !moving && self.was_resting {
            // At rest the regressors depend on the (nearly constant) computed
            // attitude only: accumulate the time moments and evaluate once
            // per output interval (the attitude drifts < 1e-5 rad in 0.1 s).
            self.rest.0 += s.dt;
            self.rest.1 += u * s.dt;
            self.rest.2 += u * u * s.dt;
            self.rest_attitude = step.quaternion_before;
            return Ok(());
        }
        self.regressor_step(step, moving, u);
        Ok(())
    }

    fn on_output(&mut self, r: &NavRecord) -> Result<(), Self::Error> {
        let t_nav = r.t_nav;
        if t_nav <= 0.0 {
            return Ok(()); // the navigation start itself: V = 0 by construction
        }
        if !self.measure_in_turns && self.windows.iter().any(|w| t_nav > w.0 && t_nav < w.1) {
            // The reference point moves during the turn: no velocity
            // measurement; the interval goes on to the next output (its
            // moments keep their origin `t_start`).
            self.flush_rest();
            return Ok(());
        }
        let t = t_nav - self.t_start;
        let (phi, q) = self.transition(t);
        let g = self.interval_g(t, &phi);
        let sig = self.noise.velocity_sigma.max(1e-7);
        let interval = Interval {
            phi,
            g,
            q,
            z: Vector2::new(r.v_e, r.v_n),
            r: Matrix2::identity() * (sig * sig),
            t_nav,
        };
        if self.s_used {
            self.s = [Mat7C::<C>::zeros(); 3];
            self.s_used = false;
        }
        self.t_start = t_nav;
        self.sink
            .interval(r.op, &interval)
            .map_err(ModelError::Sink)
    }

    fn on_operation_end(&mut self, op: usize) -> Result<(), Self::Error> {
        for sum in std::mem::take(&mut self.rest_means).finish() {
            let m = GravityMeasurement {
                row: vertical_row::<C>(&sum.attitude, self.g, &self.earth_rate),
                z: sum.z(self.g),
                r: mean_variance(&self.noise, sum.dt),
                t_s: sum.dt,
                rest: Some(sum.span),
            };
            self.sink.rest_gravity(op, &m).map_err(ModelError::Sink)?;
        }
        self.sink.end_operation(op).map_err(ModelError::Sink)
    }
}
