//! The slopes of the velocity after each turn: the line fits, the
//! short-time regressors and the observer that collects both while the
//! navigator runs.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::nav::skew;

use crate::calibration::model_noise;
use crate::earth::{Site, WGS84_OMEGA};
use crate::errmodel::{operation_start, sensitivities, ModelNoise, TURN_MARGIN_S};
use crate::imu::{AlignmentMode, RateProducts, UnitSpec, N_PARAMS};
use crate::nav::{Alignment, NavError, NavObserver, NavRecord, StepView};
use crate::plan::Plan;
use crate::telescope::NC;

use super::error::OriginalError;

/// Slope equations per operation (V_E and V_N).
pub const SLOPES_PER_OPERATION: usize = 2;

/// Running least-squares fit of v = a + b·u (u = time since the end of the
/// turn, s; v in m/s).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LineFit {
    pub count: usize,
    su: f64,
    suu: f64,
    sv: f64,
    suv: f64,
    u_min: f64,
    u_max: f64,
}

impl LineFit {
    pub fn add(&mut self, u: f64, v: f64) {
        if self.count == 0 {
            self.u_min = u;
            self.u_max = u;
        }
        self.count += 1;
        self.su += u;
        self.suu += u * u;
        self.sv += v;
        self.suv += u * v;
        self.u_min = self.u_min.min(u);
        self.u_max = self.u_max.max(u);
    }

    /// Σ(u − ū)².
    pub fn spread(&self) -> f64 {
        let n = self.count as f64;
        if self.count == 0 {
            return 0.0;
        }
        self.suu - self.su * self.su / n
    }

    /// Least-squares slope b (m/s²); None with fewer than 3 points.
    pub fn slope(&self) -> Option<f64> {
        if self.count < 3 {
            return None;
        }
        let n = self.count as f64;
        let sxx = self.spread();
        (sxx > 0.0).then(|| (self.suv - self.su * self.sv / n) / sxx)
    }

    /// Least-squares intercept a (m/s, at u = 0); None with fewer than 3
    /// points.
    pub fn intercept(&self) -> Option<f64> {
        let b = self.slope()?;
        Some((self.sv - b * self.su) / self.count as f64)
    }

    /// Length of the fitted window (s).
    pub fn duration(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.u_max - self.u_min
        }
    }
}

/// Variance of the least-squares slope of a line fitted over a window of
/// length T to a Brownian motion of intensity q (m²/s³): 6q/(5T).
pub fn slope_variance_random_walk(q: f64, t: f64) -> f64 {
    1.2 * q / t
}

/// Variance of the least-squares slope over a window of length T of the
/// integral of a Brownian motion of intensity q: (13/35)·q·T. (The velocity
/// error that angle random walk leaves: δV̇ = ±g·φ, φ a random walk.)
pub fn slope_variance_integrated_walk(q: f64, t: f64) -> f64 {
    13.0 / 35.0 * q * t
}

/// One operation as the original algorithm sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationSlopes {
    /// Slopes as linear functions of p: b = R·p, rows (E, N), m/s² per SI
    /// unit of each parameter.
    pub regressor: SMatrix<f64, SLOPES_PER_OPERATION, N_PARAMS>,
    /// End of the turn, s since the navigation start (t_r).
    pub turn_end: f64,
    /// Alignment time (s).
    pub align_s: f64,
    /// Line fits of (V_E, V_N) after the turn, one pair per window.
    pub fits: Vec<[LineFit; 2]>,
    /// What the short-time model leaves out, at t_r: V̈_h as a linear
    /// function of p (rows E, N; m/s³ per SI unit), from the error model of
    /// docs/model.md §3 with φ(t_r) and Δω^n after the turn (see [`neglected_slope`](super::neglected_slope)).
    pub curvature: SMatrix<f64, SLOPES_PER_OPERATION, N_PARAMS>,
    /// ω_s² = g/R (1/s²), 2Ω sinL (1/s) and, in bench-heading mode, the σ of
    /// V̈_N from the bench heading noise, gΩ cosL·σ_ψ (m/s³; 0 otherwise).
    pub schuler_rate2: f64,
    pub coriolis_rate: f64,
    pub bench_curvature_sigma: f64,
}

/// Per-operation accumulation while the navigator runs.
struct Current {
    /// Coefficients of φ(t) in p (rows E, N, U): the alignment link minus
    /// the gyro errors integrated so far.
    phi: SMatrix<f64, 3, N_PARAMS>,
    /// Computed attitude at the end of the turn, once reached.
    final_attitude: Option<Matrix3<f64>>,
    turn_start: f64,
    turn_end: f64,
    align_s: f64,
    fits: Vec<[LineFit; 2]>,
}

/// A [`NavObserver`] that collects, for every operation, the slope
/// regressors of the short-time model and the line fits of the velocity
/// after the turn over one or more windows.
pub struct SlopeObserver {
    site: Site,
    g: f64,
    mode: AlignmentMode,
    noise: ModelNoise,
    /// Turn start and end (t_nav, s) and alignment time of each operation.
    timing: Vec<(f64, f64, f64)>,
    /// Last t_nav (s) of each window, per window then per operation.
    cutoffs: Vec<Vec<f64>>,
    current: Option<(usize, Current)>,
    pub operations: Vec<OperationSlopes>,
}

impl SlopeObserver {
    /// `cutoffs[w][k]`: the last navigation time (s since the navigation
    /// start of operation k) that window w takes.
    pub fn new(plan: &Plan, unit: &UnitSpec, mode: AlignmentMode, cutoffs: Vec<Vec<f64>>) -> Self {
        SlopeObserver {
            site: plan.site,
            g: plan.gravity,
            mode,
            noise: model_noise(plan, unit),
            timing: plan
                .operations
                .iter()
                .map(|o| {
                    (
                        o.turn_start() - o.nav_start(),
                        o.turn_end() - o.nav_start(),
                        o.align_s,
                    )
                })
                .collect(),
            cutoffs,
            current: None,
            operations: Vec::with_capacity(plan.operations.len()),
        }
    }

    /// One window: everything after the turn.
    pub fn whole(plan: &Plan, unit: &UnitSpec, mode: AlignmentMode) -> Self {
        let k = plan.operations.len();
        SlopeObserver::new(plan, unit, mode, vec![vec![f64::INFINITY; k]])
    }

    /// The operations, once the navigation has ended.
    pub fn finish(mut self) -> Result<Vec<OperationSlopes>, OriginalError> {
        self.close();
        if self.operations.len() != self.timing.len() {
            return Err(OriginalError::NoAlignment {
                op: self.operations.len() + 1,
            });
        }
        for (k, o) in self.operations.iter().enumerate() {
            for (w, f) in o.fits.iter().enumerate() {
                let records = f[0].count;
                if records < 3 {
                    return Err(OriginalError::ShortWindow {
                        op: k + 1,
                        window: w + 1,
                        records,
                    });
                }
            }
        }
        Ok(self.operations)
    }

    fn close(&mut self) {
        let Some((_, cur)) = self.current.take() else {
            return;
        };
        let g = self.g;
        // Attitude after the turn; if the window ended inside the turn (a
        // plan without rest after it) the last computed one is the best.
        let c = cur.final_attitude.unwrap_or(Matrix3::identity());
        let f_b = c.transpose() * Vector3::new(0.0, 0.0, g);
        let w_b = c.transpose() * self.site.earth_rate_enu();
        let quad = RateProducts::constant(&w_b, 1.0);
        let zero = Vector3::zeros();
        let (jf, jw) = sensitivities::<NC>(&c, &f_b, &w_b, &zero, &quad, &zero, 1.0);
        let mut regressor = SMatrix::<f64, SLOPES_PER_OPERATION, N_PARAMS>::zeros();
        for j in 0..N_PARAMS {
            regressor[(0, j)] = -g * cur.phi[(1, j)] + jf[(0, j)];
            regressor[(1, j)] = g * cur.phi[(0, j)] + jf[(1, j)];
        }
        // V̈ at t_r from docs/model.md §3 (δx and δV/R left to the Schuler term):
        // V̈_E = 2Ω sinL·V̇_N + gΩ sinL·φ_E + g·Δω_N,
        // V̈_N = −2Ω sinL·V̇_E + gΩ sinL·φ_N − gΩ cosL·φ_U − g·Δω_E.
        let (sin_l, cos_l) = self.site.lat_rad.sin_cos();
        let (ws, wc) = (WGS84_OMEGA * sin_l, WGS84_OMEGA * cos_l);
        let mut curvature = SMatrix::<f64, SLOPES_PER_OPERATION, N_PARAMS>::zeros();
        for j in 0..N_PARAMS {
            curvature[(0, j)] =
                2.0 * ws * regressor[(1, j)] + g * ws * cur.phi[(0, j)] + g * jw[(1, j)];
            curvature[(1, j)] = -2.0 * ws * regressor[(0, j)] + g * ws * cur.phi[(1, j)]
                - g * wc * cur.phi[(2, j)]
                - g * jw[(0, j)];
        }
        self.operations.push(OperationSlopes {
            regressor,
            turn_end: cur.turn_end,
            align_s: cur.align_s,
            fits: cur.fits,
            curvature,
            schuler_rate2: g / (self.site.r_meridian() * self.site.r_prime_vertical()).sqrt(),
            coriolis_rate: 2.0 * ws,
            bench_curvature_sigma: if self.mode == AlignmentMode::BenchHeading {
                g * wc * self.noise.bench_heading_sigma
            } else {
                0.0
            },
        });
    }
}

impl NavObserver for SlopeObserver {
    type Error = NavError;

    fn on_alignment(&mut self, op: usize, alignment: &Alignment) -> Result<(), NavError> {
        self.close();
        let start = operation_start::<NC>(&self.site, self.g, self.mode, alignment, &self.noise);
        let mut phi = SMatrix::<f64, 3, N_PARAMS>::zeros();
        for i in 0..3 {
            for j in 0..N_PARAMS {
                phi[(i, j)] = start.link[(4 + i, j)];
            }
        }
        let (turn_start, turn_end, align_s) =
            self.timing.get(op).copied().unwrap_or((0.0, 0.0, 0.0));
        self.current = Some((
            op,
            Current {
                phi,
                final_attitude: None,
                turn_start,
                turn_end,
                align_s,
                fits: vec![[LineFit::default(); 2]; self.cutoffs.len()],
            },
        ));
        Ok(())
    }

    fn steps_until(&self, op: usize) -> f64 {
        // The regressors end with the turn; the step after it gives the
        // final attitude (a second's margin covers any sample interval).
        match &self.current {
            Some((k, cur)) if *k == op => cur.turn_end + 1.0,
            _ => f64::INFINITY,
        }
    }

    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
        let Some((_, cur)) = self.current.as_mut() else {
            return Ok(());
        };
        if cur.final_attitude.is_some() {
            return Ok(());
        }
        let s = step.sample;
        let tol = 0.25 * s.dt;
        if step.t_nav - s.dt >= cur.turn_end - tol {
            // First step after the turn: the attitude before it is the
            // attitude at t_r.
            cur.final_attitude = Some(step.attitude_before());
            return Ok(());
        }
        // The gyro regressors as in the filter's model (errmodel::ModelBuilder):
        // midpoint attitude; the measured increments during the turn (from
        // TURN_MARGIN_S before it), the Earth rate in the computed frame at
        // rest before it (measured increments there would put the angle
        // random walk into the regressors). Only the rate part of the
        // sensitivities is used: the specific-force arguments are zero.
        let attitude = step.attitude_before();
        let dtheta = if step.t_nav >= cur.turn_start - TURN_MARGIN_S {
            s.dtheta
        } else {
            attitude.transpose() * self.site.earth_rate_enu() * s.dt
        };
        let c_mid = attitude * (Matrix3::identity() + skew(&(0.5 * dtheta)));
        let zero = Vector3::zeros();
        let (_, jw) = sensitivities::<NC>(
            &c_mid,
            &zero,
            &dtheta,
            &zero,
            &RateProducts::default(),
            &zero,
            s.dt,
        );
        for i in 0..3 {
            for j in 0..N_PARAMS {
                cur.phi[(i, j)] -= jw[(i, j)];
            }
        }
        Ok(())
    }

    fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
        let Some((k, cur)) = self.current.as_mut() else {
            return Ok(());
        };
        // Records at or after the end of the turn (10 Hz grid: tolerance
        // well below one output interval).
        let u = r.t_nav - cur.turn_end;
        if u < -1e-6 {
            return Ok(());
        }
        for (w, fit) in cur.fits.iter_mut().enumerate() {
            let cutoff = self.cutoffs[w].get(*k).copied().unwrap_or(f64::INFINITY);
            if r.t_nav <= cutoff {
                fit[0].add(u, r.v_e);
                fit[1].add(u, r.v_n);
            }
        }
        Ok(())
    }

    fn on_operation_end(&mut self, _op: usize) -> Result<(), NavError> {
        self.close();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact variance of the discrete least-squares slope, wᵀΣw, with Σ
    /// the covariance of the sampled process.
    fn discrete_slope_variance(n: usize, t: f64, cov: impl Fn(f64, f64) -> f64) -> f64 {
        let u: Vec<f64> = (0..n).map(|i| t * i as f64 / (n - 1) as f64).collect();
        let mean = u.iter().sum::<f64>() / n as f64;
        let sxx: f64 = u.iter().map(|x| (x - mean).powi(2)).sum();
        let w: Vec<f64> = u.iter().map(|x| (x - mean) / sxx).collect();
        let mut v = 0.0;
        for i in 0..n {
            for j in 0..n {
                v += w[i] * w[j] * cov(u[i], u[j]);
            }
        }
        v
    }

    #[test]
    fn slope_variance_formulas_match_the_discrete_sums() {
        let (n, t, q) = (2000, 100.0, 2.0);
        // Brownian motion started at the window start: cov = q·min(s, t).
        let bm = discrete_slope_variance(n, t, |a, b| q * a.min(b));
        let f = slope_variance_random_walk(q, t);
        assert!((bm / f - 1.0).abs() < 2e-3, "{bm} vs {f}");
        // Integrated BM: cov(∫W, ∫W)(a, b) = q·(m²M/2 − m³/6), m = min.
        let ibm = discrete_slope_variance(n, t, |a, b| {
            let (m, big) = (a.min(b), a.max(b));
            q * (m * m * big / 2.0 - m * m * m / 6.0)
        });
        let f = slope_variance_integrated_walk(q, t);
        assert!((ibm / f - 1.0).abs() < 2e-3, "{ibm} vs {f}");
    }

    #[test]
    fn line_fit_recovers_a_line() {
        let mut f = LineFit::default();
        for i in 0..50 {
            let u = i as f64 * 0.1;
            f.add(u, 0.3 - 2e-3 * u);
        }
        assert!((f.slope().unwrap() + 2e-3).abs() < 1e-15);
        assert!((f.duration() - 4.9).abs() < 1e-12);
        let mut short = LineFit::default();
        short.add(0.0, 1.0);
        short.add(1.0, 2.0);
        assert!(short.slope().is_none());
    }
}
