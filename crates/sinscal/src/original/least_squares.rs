//! The least squares of the fitted slopes and its σ: the slope noise plus
//! the bound of the terms the short-time model neglects.

use nalgebra::{DMatrix, DVector, SMatrix};

use crate::errmodel::ModelNoise;
use crate::imu::{Param, ParamVector, N_PARAMS};

use super::error::OriginalError;
use super::slopes::{
    slope_variance_integrated_walk, slope_variance_random_walk, LineFit, OperationSlopes,
    SLOPES_PER_OPERATION,
};

/// Noise of the fitted slopes under the short-time model (m/s²)², from the
/// unit's noise: the velocity random walk over the window, the white
/// velocity output noise, the angle random walk accumulated up to the end
/// of the turn and during the window (through ±g·φ), and the averaged
/// accelerometer noise of the alignment (through the tilt it leaves).
pub fn slope_variance(
    fit: &LineFit,
    turn_end: f64,
    align_s: f64,
    noise: &ModelNoise,
    g: f64,
) -> f64 {
    let t = fit.duration().max(f64::MIN_POSITIVE);
    let q_v = noise.vrw * noise.vrw;
    let q_phi = (g * noise.arw).powi(2);
    let white = noise.velocity_sigma.powi(2) / fit.spread().max(f64::MIN_POSITIVE);
    slope_variance_random_walk(q_v, t)
        + white
        + q_phi * turn_end.max(0.0)
        + slope_variance_integrated_walk(q_phi, t)
        + q_v / align_s.max(f64::MIN_POSITIVE)
}

/// Error of one fitted slope that the short-time model neglects, over a
/// window of length τ after the turn (the derivation behind the module
/// docs' list). On [t_r, t_r + τ] the velocity is, to second order in u,
/// V(u) = a + b·u + ½V̈·u² + ⅙V⃛·u³. The least-squares slope of a line
/// through u² on [0, τ] is τ, through u³ it is 0.9·τ², so the fitted slope
/// is b + ½τ·V̈ + 0.15·τ²·V⃛ + …, with
/// - V̈ from [`OperationSlopes::curvature`] (gyro-bias growth: g·Δω_h;
///   Earth-rate coupling: gΩ sinL·φ_h, gΩ cosL·φ_U; Coriolis: 2Ω sinL·V̇),
///   linear in p, plus the parts of the data: 2Ω sinL·a (Coriolis of the
///   velocity at t_r) and, in bench-heading mode, gΩ cosL·ψ with ψ the
///   bench heading noise;
/// - Schuler: V̈ ∋ −ω_s²·V, i.e. −ω_s²·a in V̈ and −ω_s²·b in V⃛.
///
/// Returns (the row m with δb = m·p + …, m/s² per SI unit; the variance of
/// the data-dependent part, (m/s²)²); None when the window has no line. Third-order terms of the p-part
/// (e.g. ω_s²·V̈) are below (ω_s τ)²/20 of the second-order ones.
pub fn neglected_slope(
    op: &OperationSlopes,
    window: usize,
    h: usize,
) -> Option<(SMatrix<f64, 1, N_PARAMS>, f64)> {
    let fits = op.fits.get(window)?;
    let (fit, other) = (&fits[h], &fits[1 - h]);
    let tau = fit.duration();
    let ws2 = op.schuler_rate2;
    let m = op.curvature.row(h) * (0.5 * tau) - op.regressor.row(h) * (0.15 * ws2 * tau * tau);
    // Coriolis of the other channel's velocity at t_r (a slope shift
    // 2Ω sinL·a itself) and Schuler of this one's (½τ·ω_s²·a).
    let coriolis = op.coriolis_rate * other.intercept()?;
    let schuler = 0.5 * tau * ws2 * fit.intercept()?;
    let bench = if h == 1 {
        0.5 * tau * op.bench_curvature_sigma
    } else {
        0.0
    };
    Some((m, coriolis.powi(2) + schuler.powi(2) + bench.powi(2)))
}

/// Least-squares estimate of the original algorithm (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct OriginalEstimate {
    /// The fitted parameters, in state order (aliased ones included: see
    /// [`Selection::aliases`](super::Selection::aliases) for what their estimates stand for).
    pub params: Vec<Param>,
    /// All 27: estimates for `params`, zero for the others.
    pub estimate: ParamVector,
    /// Covariance of `params` (SI, in their order): the noise of the slopes
    /// plus the bound of the terms the short-time model neglects
    /// ([`neglected_slope`]), `noise_covariance + neglected_covariance`.
    pub covariance: DMatrix<f64>,
    /// The least-squares covariance from the slope noise alone, without the
    /// bound of the neglected terms (it understates the error:
    /// tests/baseline_sigma.rs).
    pub noise_covariance: DMatrix<f64>,
    /// The neglected terms' contribution, from the unit's prior and τ.
    pub neglected_covariance: DMatrix<f64>,
    /// RMS of the normalized slope residuals (≈ 1 when the short-time
    /// model holds and the noise is as assumed).
    pub residual_rms: f64,
}

impl OriginalEstimate {
    /// σ of an estimated parameter (noise and neglected terms); None for
    /// one the algorithm leaves out.
    pub fn sigma(&self, p: Param) -> Option<f64> {
        let i = self.params.iter().position(|q| *q == p)?;
        Some(self.covariance[(i, i)].max(0.0).sqrt())
    }

    /// σ of an estimated parameter from the slope noise alone.
    pub fn noise_sigma(&self, p: Param) -> Option<f64> {
        let i = self.params.iter().position(|q| *q == p)?;
        Some(self.noise_covariance[(i, i)].max(0.0).sqrt())
    }
}

/// Weighted least squares of the fitted slopes of window `window` for the
/// parameters `params`, in prior-scaled coordinates (Cholesky of the normal
/// equations: the scaled problem is well conditioned by construction of
/// the subset).
pub fn solve(
    ops: &[OperationSlopes],
    window: usize,
    params: &[Param],
    prior_sigma: &ParamVector,
    noise: &ModelNoise,
    g: f64,
) -> Result<OriginalEstimate, OriginalError> {
    let m = SLOPES_PER_OPERATION * ops.len();
    let n = params.len();
    let mut a = DMatrix::zeros(m, n);
    let mut b = DVector::zeros(m);
    // Neglected terms: δb = M·p + d with p ~ N(0, prior), d of variance v;
    // weighted rows, p in units of its prior σ.
    let mut mz = DMatrix::zeros(m, N_PARAMS);
    let mut v = DVector::zeros(m);
    for (k, op) in ops.iter().enumerate() {
        let fits = op.fits.get(window).ok_or(OriginalError::ShortWindow {
            op: k + 1,
            window: window + 1,
            records: 0,
        })?;
        for (h, fit) in fits.iter().enumerate() {
            let slope = fit.slope().ok_or(OriginalError::ShortWindow {
                op: k + 1,
                window: window + 1,
                records: fit.count,
            })?;
            let w = 1.0 / slope_variance(fit, op.turn_end, op.align_s, noise, g).sqrt();
            let row = SLOPES_PER_OPERATION * k + h;
            for (c, p) in params.iter().enumerate() {
                a[(row, c)] = op.regressor[(h, p.index())] * prior_sigma[p.index()] * w;
            }
            b[row] = slope * w;
            let (mrow, var) = neglected_slope(op, window, h).unwrap_or_default();
            for j in 0..N_PARAMS {
                mz[(row, j)] = mrow[j] * prior_sigma[j] * w;
            }
            v[row] = var * w * w;
        }
    }
    let names = || {
        params
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let normal = a.transpose() * &a;
    let chol = normal
        .cholesky()
        .ok_or_else(|| OriginalError::Singular { params: names() })?;
    let x = chol.solve(&(a.transpose() * &b));
    let cov_scaled = chol.inverse();
    let r = &b - &a * &x;
    let dof = (m as f64 - n as f64).max(1.0);
    let mut estimate = ParamVector::zeros();
    for (c, p) in params.iter().enumerate() {
        estimate[p.index()] = x[c] * prior_sigma[p.index()];
    }
    // The estimate moves by K·(M·p + d), K = (AᵀA)⁻¹Aᵀ.
    let k_gain = &cov_scaled * a.transpose();
    let gp = &k_gain * &mz;
    let kd = &k_gain * DMatrix::from_diagonal(&v.map(f64::sqrt));
    let neglected_scaled = &gp * gp.transpose() + &kd * kd.transpose();
    let si = |c: &DMatrix<f64>| {
        DMatrix::from_fn(n, n, |i, j| {
            c[(i, j)] * prior_sigma[params[i].index()] * prior_sigma[params[j].index()]
        })
    };
    let noise_covariance = si(&cov_scaled);
    let neglected_covariance = si(&neglected_scaled);
    Ok(OriginalEstimate {
        params: params.to_vec(),
        estimate,
        covariance: &noise_covariance + &neglected_covariance,
        noise_covariance,
        neglected_covariance,
        residual_rms: (r.norm_squared() / dof).sqrt(),
    })
}
