//! The original algorithm (docs/comparison.md), reconstructed as the baseline against
//! which the telescopic filter is judged: per operation, a straight line is
//! fitted to each horizontal output velocity after the turn; a short-time
//! model makes each slope linear in the parameters; one least squares over
//! the slopes of all operations estimates the parameters that the plan makes
//! identifiable. It uses what the unit itself knows (its alignment, its
//! computed attitude, its increments, its velocity output), never the truth.
//!
//! Short-time model of operation k (t_r = end of the turn, f^n = (0, 0, g)):
//!
//! ```text
//! V_h(t) ≈ a_h + b_h·(t − t_r)                 t ∈ [t_r, t_r + τ]
//! b = [f^n × φ(t_r) + Δf'^n]_h = (−g φ_N + Δf'_E,  g φ_E + Δf'_N)
//! φ(t_r) = L_k p − ∫_0^{t_r} Δω^n dt
//! ```
//!
//! L_k is the alignment link of docs/model.md §3 ([`crate::errmodel::operation_start`]),
//! ∫Δω^n the gyro errors integrated from the navigation start to the end of
//! the turn on the computed attitude and the measured increments, Δf'^n the
//! accelerometer error in the attitude after the turn. All three come from
//! [`crate::errmodel::sensitivities`], the same regressors the filter's model uses.
//!
//! What the short-time model leaves out is exactly what the error model of
//! docs/model.md §3 adds after the turn, each growing with τ:
//! - gyro-bias growth: φ̇ = −Δω^n after t_r bends V_h into a parabola; the
//!   fitted slope is off by ≈ ∓g·Δω_h·τ/2;
//! - Earth-rate coupling: φ̇_E = −Ω cosL φ_U, with φ_U the heading error of
//!   gyrocompassing (≈ Δω_E/(Ω cosL), milliradians for a navigation-grade
//!   unit); the slope of V_N is off by ≈ −g·Ω cosL·φ_U·τ/2;
//! - Schuler feedback: φ̇ = (−δV_N/R, δV_E/R): the velocity is a piece of an
//!   84-minute sine, the slope of the line through it falls short by a
//!   fraction ≈ (ω_s τ)²/10 and is meaningless once τ nears the period.
//!
//! These terms are not in the estimate (that is the original algorithm),
//! but they are in its σ: [`neglected_slope`] writes each fitted slope's
//! neglected part as M·p plus data terms, and [`solve`] adds their effect
//! on the estimate, K·M·P_p·MᵀKᵀ with the unit's prior P_p, to the noise
//! covariance. Without it the σ understated the real error 1.6× at
//! τ = 120 s and 3× at τ ≥ 300 s on hidden-truth logs.
//!
//! Which parameters it can estimate is decided by the data, not by hand:
//! [`select_identifiable`] orders the parameters by column-pivoted QR of the
//! stacked slope regressors in units of each prior σ and keeps them while
//! the condition number stays below [`DEFAULT_MAX_CONDITION`]; the others
//! are left at zero, as the original did.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::nav::skew;

use crate::calibration::file::{Algorithm, CalibrationFile, ParameterEstimate};
use crate::calibration::{check_prior, model_noise, CalibrationError, CalibrationOptions};
use crate::earth::{Site, WGS84_OMEGA};
use crate::errmodel::{operation_start, sensitivities, ModelNoise, TURN_MARGIN_S};
use crate::imu::{AlignmentMode, Param, ParamVector, RateProducts, UnitSpec, N_PARAMS};
use crate::io::{ImuSample, LogError};
use crate::nav::{
    run_plan, Alignment, FanOut, NavError, NavObserver, NavOptions, NavRecord, NoObserver, StepView,
};
use crate::plan::Plan;
use crate::telescope::NC;

/// Slope equations per operation (V_E and V_N).
pub const SLOPES_PER_OPERATION: usize = 2;

/// Condition-number limit of the prior-scaled slope regressors.
///
/// A parameter whose slope signature, after removing what the parameters
/// already chosen explain, is below 1/κ of the strongest signature moves the
/// slopes by less than 1/κ of what a 1σ accelerometer-bias error does. The
/// terms the short-time model neglects are already a few percent of that
/// strongest signal at short τ (gyro-bias growth and Earth-rate coupling,
/// see the module docs: 1–2% at τ = 30 s), so a parameter weaker than a few
/// percent would be estimated from the model error rather than from the
/// data: κ = 30 keeps what stands above that floor. On the default plan the
/// pivots fall off a cliff (docs/comparison.md): the last one kept is 0.19
/// of the strongest (condition 7.8), the first one left out (b_gz) 7e-4, so
/// any κ from 8 to ~1000 gives the same subset.
pub const DEFAULT_MAX_CONDITION: f64 = 30.0;

/// What is wrong with a baseline estimation.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error("operation {op}: only {records} velocity outputs after the turn in window {window}; a line fit needs at least 3")]
    ShortWindow {
        op: usize,
        window: usize,
        records: usize,
    },
    #[error("operation {op}: no alignment was seen (the navigation did not start)")]
    NoAlignment { op: usize },
    #[error("the slope equations do not determine the chosen parameters ({params}): least squares is singular")]
    Singular { params: String },
    #[error("unit '{unit}' has {n} parameters: the original algorithm is the article's 27-parameter method and refuses extended terms (use the telescopic filter, or a unit without them)")]
    ExtendedTerms { unit: String, n: usize },
    #[error("plan '{plan}': operation {op} ('{name}') has {turns} turns; the original algorithm fits one line to the velocity after an operation's single turn, and its short-time model has no formulas for the turns before the last one (their slopes would be read as errors of the last): use the telescopic filter (the default algorithm), or a plan with one turn per operation")]
    SeveralTurns {
        plan: String,
        op: usize,
        name: String,
        turns: usize,
    },
    #[error("plan '{plan}': the slopes of its {slopes} equations determine none of the 27 parameters on their own ({fitted} fitted, each only in combination with parameters left out); the original algorithm has nothing to estimate on this plan: use the telescopic filter (the default algorithm)")]
    NothingEstimated {
        plan: String,
        slopes: usize,
        fitted: usize,
    },
}

/// The original algorithm takes one turn per operation (the article's
/// plan: a turn, then τ of navigation): a plan with an operation of several
/// turns (the general form of docs/plan.md, such as the 19-position
/// procedure) is refused, naming the plan and the operation, before any
/// navigation. Its slope model would need one slope after each turn with
/// the attitude error carried through the turns and rests between them —
/// not the algorithm of docs/comparison.md, whose σ also covers only the τ
/// after the single turn.
pub fn check_plan(plan: &Plan) -> Result<(), BaselineError> {
    for (k, o) in plan.operations.iter().enumerate() {
        let turns = o.steps.iter().filter(|s| s.profile.angle != 0.0).count();
        if turns > 1 {
            return Err(BaselineError::SeveralTurns {
                plan: plan.name.clone(),
                op: k + 1,
                name: o.name.clone(),
                turns,
            });
        }
    }
    Ok(())
}

/// A selection that estimates nothing is refused: a calibration file with
/// every parameter at zero and "estimated": [] (or a comparison with no
/// parameter of the original's) is a silent empty result. (The study
/// itself accepts such a plan: its windows and its fitted columns are
/// still defined, and tests use one-operation plans.)
pub fn check_selection(plan: &Plan, selection: &Selection) -> Result<(), BaselineError> {
    if selection.params.is_empty() {
        return Err(BaselineError::NothingEstimated {
            plan: plan.name.clone(),
            slopes: SLOPES_PER_OPERATION * plan.operations.len(),
            fitted: selection.fitted.len(),
        });
    }
    Ok(())
}

/// The original algorithm works on the 27 only: a unit with extended terms
/// is refused (not silently reduced), since its slopes would carry terms
/// the short-time formulas do not model.
pub fn check_base_terms(unit: &UnitSpec) -> Result<(), BaselineError> {
    if unit.terms != crate::imu::TermSet::Base {
        return Err(BaselineError::ExtendedTerms {
            unit: unit.name.clone(),
            n: unit.terms.n_params(),
        });
    }
    Ok(())
}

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
    /// docs/model.md §3 with φ(t_r) and Δω^n after the turn (see [`neglected_slope`]).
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
    pub fn finish(mut self) -> Result<Vec<OperationSlopes>, BaselineError> {
        self.close();
        if self.operations.len() != self.timing.len() {
            return Err(BaselineError::NoAlignment {
                op: self.operations.len() + 1,
            });
        }
        for (k, o) in self.operations.iter().enumerate() {
            for (w, f) in o.fits.iter().enumerate() {
                let records = f[0].count;
                if records < 3 {
                    return Err(BaselineError::ShortWindow {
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

/// Largest RMS alias (in units of its prior σ) for which a fitted
/// parameter counts as estimated on its own. The left-out parameters are
/// ~1σ each; a fitted parameter whose estimate they shift by more than a
/// tenth of its prior σ is not determined by the slopes alone but only in
/// combination with them (the accelerometer scale factors: the slopes fix
/// their differences, never their mean, docs/plan.md).
pub const ALIAS_LIMIT: f64 = 0.1;

/// Relative difference below which two pivots of [`select_identifiable`]
/// are a tie: far above the rounding of the Gram–Schmidt sums (~1e-13 on
/// the default plan), far below any difference in signature that means
/// something (the pivots that matter differ by percents).
pub const PIVOT_TIE_TOLERANCE: f64 = 1e-9;

/// A fitted parameter that the slopes determine only in combination with
/// left-out ones: its estimate stands for `param + Σ c·other`.
#[derive(Debug, Clone, PartialEq)]
pub struct Alias {
    pub param: Param,
    /// RMS shift of its estimate by the left-out parameters drawn from the
    /// prior, in units of its prior σ.
    pub rms: f64,
    /// (other, c) in SI (the estimate of `param` is `param + Σ c·other`),
    /// for the terms whose shift is at least 0.05 prior σ, largest first.
    pub terms: Vec<(Param, f64)>,
}

impl Alias {
    /// `s_ax - 1.000·s_ay`.
    pub fn describe(&self) -> String {
        let mut s = self.param.name().to_string();
        for (p, c) in &self.terms {
            s.push_str(&format!(
                " {} {:.3}·{}",
                if *c < 0.0 { '-' } else { '+' },
                c.abs(),
                p.name()
            ));
        }
        s
    }
}

/// The parameters the slopes identify, found from the regressors.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// The columns of the least squares (pivoted QR under the condition
    /// limit), in state order.
    pub fitted: Vec<Param>,
    /// Of those, the ones determined individually (RMS alias ≤
    /// [`ALIAS_LIMIT`]), in state order: what the algorithm estimates.
    pub params: Vec<Param>,
    /// Fitted parameters determined only in combination.
    pub aliases: Vec<Alias>,
    /// Every parameter in pivot order with its pivot (the norm of its
    /// prior-scaled slope signature once the earlier ones are removed),
    /// relative to the first.
    pub pivots: Vec<(Param, f64)>,
    /// Condition number of the fitted prior-scaled columns.
    pub condition: f64,
    pub max_condition: f64,
}

impl Selection {
    /// Whether the algorithm estimates `p` on its own.
    pub fn contains(&self, p: Param) -> bool {
        self.params.contains(&p)
    }
    /// The parameters not estimated on their own, in state order.
    pub fn excluded(&self) -> Vec<Param> {
        Param::ALL
            .iter()
            .copied()
            .filter(|p| !self.contains(*p))
            .collect()
    }
}

/// The stacked slope regressors (2 rows per operation) scaled by the prior
/// σ: column j is the slope signature of a 1σ error of parameter j.
pub fn scaled_regressors(ops: &[OperationSlopes], prior_sigma: &ParamVector) -> DMatrix<f64> {
    let m = SLOPES_PER_OPERATION * ops.len();
    DMatrix::from_fn(m, N_PARAMS, |i, j| {
        ops[i / SLOPES_PER_OPERATION].regressor[(i % SLOPES_PER_OPERATION, j)] * prior_sigma[j]
    })
}

fn condition_number(a: &DMatrix<f64>, cols: &[usize]) -> f64 {
    if cols.len() > a.nrows() {
        return f64::INFINITY; // more unknowns than slope equations
    }
    let sub = a.select_columns(cols);
    let sv = sub.singular_values();
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Column-pivoted QR (modified Gram–Schmidt) of the prior-scaled slope
/// regressors: at each step the parameter with the largest remaining
/// signature; it is fitted while the condition number of the fitted
/// columns stays at or below `max_condition`. The pivot order is completed
/// for the report. Pivots within [`PIVOT_TIE_TOLERANCE`] (relative) of the
/// largest are a tie, broken by the parameter order (`Param::ALL`): on the
/// default plan s_ax and s_ay have the same signature to 13 digits, and the
/// rounding of the sums must not decide which one is fitted. Then the alias matrix M = (A_SᵀA_S)⁻¹A_SᵀA_O tells how
/// the left-out parameters shift each fitted estimate; a fitted parameter
/// counts as estimated when its RMS shift is at most [`ALIAS_LIMIT`].
pub fn select_identifiable(
    ops: &[OperationSlopes],
    prior_sigma: &ParamVector,
    max_condition: f64,
) -> Selection {
    let a = scaled_regressors(ops, prior_sigma);
    let mut residual = a.clone();
    let mut remaining: Vec<usize> = (0..N_PARAMS).collect();
    let mut order: Vec<(usize, f64)> = Vec::with_capacity(N_PARAMS);
    while !remaining.is_empty() {
        let norms: Vec<f64> = remaining
            .iter()
            .map(|&j| residual.column(j).norm())
            .collect();
        let largest = norms.iter().copied().fold(0.0, f64::max);
        // `remaining` stays in parameter order: the first near the largest.
        let pos = norms
            .iter()
            .position(|&n| n >= largest * (1.0 - PIVOT_TIE_TOLERANCE))
            .unwrap_or(0);
        let norm = norms[pos];
        let j = remaining.remove(pos);
        order.push((j, norm));
        if norm > 0.0 {
            let q = residual.column(j) / norm;
            for &i in &remaining {
                let d = q.dot(&residual.column(i));
                let new = residual.column(i) - &q * d;
                residual.set_column(i, &new);
            }
        }
    }
    let first = order.first().map_or(1.0, |o| o.1).max(f64::MIN_POSITIVE);
    let mut kept: Vec<usize> = Vec::new();
    let mut condition = 1.0;
    for &(j, norm) in &order {
        if norm <= 0.0 {
            break;
        }
        let mut trial = kept.clone();
        trial.push(j);
        let c = condition_number(&a, &trial);
        if c > max_condition {
            break;
        }
        kept = trial;
        condition = c;
    }
    kept.sort_unstable();
    let others: Vec<usize> = (0..N_PARAMS).filter(|j| !kept.contains(j)).collect();
    let mut params = Vec::new();
    let mut aliases = Vec::new();
    let a_s = a.select_columns(&kept);
    let alias = (!kept.is_empty() && !others.is_empty())
        .then(|| {
            (a_s.transpose() * &a_s)
                .cholesky()
                .map(|c| c.solve(&(a_s.transpose() * a.select_columns(&others))))
        })
        .flatten();
    for (r, &j) in kept.iter().enumerate() {
        let Some(m) = alias.as_ref() else {
            params.push(Param::ALL[j]);
            continue;
        };
        let row = m.row(r);
        let rms = row.norm();
        if rms <= ALIAS_LIMIT {
            params.push(Param::ALL[j]);
        } else {
            // Sorted by the shift in prior-σ units, reported in SI.
            let mut scaled: Vec<(usize, f64)> = others
                .iter()
                .zip(row.iter())
                .filter(|(_, c)| c.abs() >= 0.05)
                .map(|(&o, &c)| (o, c))
                .collect();
            scaled.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
            let terms = scaled
                .into_iter()
                .map(|(o, c)| (Param::ALL[o], c * prior_sigma[j] / prior_sigma[o]))
                .collect();
            aliases.push(Alias {
                param: Param::ALL[j],
                rms,
                terms,
            });
        }
    }
    Selection {
        fitted: kept.iter().map(|&j| Param::ALL[j]).collect(),
        params,
        aliases,
        pivots: order
            .iter()
            .map(|&(j, n)| (Param::ALL[j], n / first))
            .collect(),
        condition,
        max_condition,
    }
}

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
    /// [`Selection::aliases`] for what their estimates stand for).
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
) -> Result<OriginalEstimate, BaselineError> {
    let m = SLOPES_PER_OPERATION * ops.len();
    let n = params.len();
    let mut a = DMatrix::zeros(m, n);
    let mut b = DVector::zeros(m);
    // Neglected terms: δb = M·p + d with p ~ N(0, prior), d of variance v;
    // weighted rows, p in units of its prior σ.
    let mut mz = DMatrix::zeros(m, N_PARAMS);
    let mut v = DVector::zeros(m);
    for (k, op) in ops.iter().enumerate() {
        let fits = op.fits.get(window).ok_or(BaselineError::ShortWindow {
            op: k + 1,
            window: window + 1,
            records: 0,
        })?;
        for (h, fit) in fits.iter().enumerate() {
            let slope = fit.slope().ok_or(BaselineError::ShortWindow {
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
        .ok_or_else(|| BaselineError::Singular { params: names() })?;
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

/// Result of [`calibrate_original`].
#[derive(Debug, Clone, PartialEq)]
pub struct OriginalResult {
    pub selection: Selection,
    /// The least squares over the fitted columns.
    pub estimate: OriginalEstimate,
    pub operations: Vec<OperationSlopes>,
}

impl OriginalResult {
    /// (estimate, σ) of a parameter the algorithm estimates on its own
    /// (SI); None for the others.
    pub fn parameter(&self, p: Param) -> Option<(f64, f64)> {
        if !self.selection.contains(p) {
            return None;
        }
        Some((self.estimate.estimate[p.index()], self.estimate.sigma(p)?))
    }

    /// The file of an original-algorithm calibration: the parameters it
    /// does not estimate carry `estimated: false`, estimate 0, prior σ.
    pub fn to_file(&self, plan: &Plan, unit: &UnitSpec, log: &str) -> CalibrationFile {
        let parameters = Param::ALL
            .iter()
            .map(|p| {
                let prior = unit.prior_sigma[p.index()];
                let (estimate, sigma, estimated) = match self.parameter(*p) {
                    Some((e, s)) => (e, s, true),
                    None => (0.0, prior, false),
                };
                ParameterEstimate {
                    name: p.name().into(),
                    unit: p.unit().into(),
                    estimate,
                    sigma: Some(sigma),
                    prior_sigma: Some(prior),
                    estimated,
                }
            })
            .collect();
        let mut f = CalibrationFile::new(Algorithm::Original, parameters, plan, log);
        f.estimated = Some(
            self.selection
                .params
                .iter()
                .map(|p| p.name().to_string())
                .collect(),
        );
        f
    }
}

/// The original algorithm on a log: navigate every operation, fit the
/// slopes over everything after each turn, select the identifiable
/// parameters by [`select_identifiable`] with [`DEFAULT_MAX_CONDITION`],
/// and solve. Uses `opts.alignment` (the gravity measurement plays no part
/// in it). Estimates and σ are SI; parameters outside the subset are zero
/// with no σ.
pub fn calibrate_original<I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
) -> Result<OriginalResult, BaselineError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    calibrate_original_observed(plan, unit, opts, samples, &mut NoObserver)
}

/// [`calibrate_original`] with a second observer on the same pass over the
/// log (the CLI's noise-model check), so the log is read once.
pub fn calibrate_original_observed<I, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    also: &mut E,
) -> Result<OriginalResult, BaselineError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    E: NavObserver<Error = NavError>,
{
    check_base_terms(unit)?;
    check_plan(plan)?;
    check_prior(unit)?;
    let mut observer = SlopeObserver::whole(plan, unit, opts.alignment);
    let mut fan = FanOut {
        first: &mut observer,
        second: also,
    };
    run_plan(
        plan,
        samples,
        NavOptions {
            mode: opts.alignment,
            check_units: true,
        },
        &mut fan,
    )?;
    let operations = observer.finish()?;
    let selection = select_identifiable(&operations, &unit.prior_sigma, DEFAULT_MAX_CONDITION);
    check_selection(plan, &selection)?;
    let estimate = solve(
        &operations,
        0,
        &selection.fitted,
        &unit.prior_sigma,
        &model_noise(plan, unit),
        plan.gravity,
    )?;
    Ok(OriginalResult {
        selection,
        estimate,
        operations,
    })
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

#[cfg(test)]
mod tie_tests {
    use super::*;

    /// Three operations whose only signatures are s_ax (rows E) and s_ay
    /// (rows N, scaled by 1 + ε): equal norms when ε = 0.
    fn ops(eps: f64) -> Vec<OperationSlopes> {
        (0..3)
            .map(|k| {
                let mut regressor = SMatrix::<f64, SLOPES_PER_OPERATION, N_PARAMS>::zeros();
                regressor[(0, Param::SAx.index())] = 1.0 + 0.1 * k as f64;
                regressor[(1, Param::SAy.index())] = (1.0 + 0.1 * k as f64) * (1.0 + eps);
                OperationSlopes {
                    regressor,
                    turn_end: 0.0,
                    align_s: 1.0,
                    fits: Vec::new(),
                    curvature: SMatrix::zeros(),
                    schuler_rate2: 0.0,
                    coriolis_rate: 0.0,
                    bench_curvature_sigma: 0.0,
                }
            })
            .collect()
    }

    fn first_pivot(eps: f64) -> Param {
        let s = select_identifiable(&ops(eps), &ParamVector::repeat(1.0), DEFAULT_MAX_CONDITION);
        s.pivots[0].0
    }

    #[test]
    fn a_pivot_tie_is_broken_by_the_parameter_order() {
        // A difference of rounding size either way is a tie: s_ax (first in
        // Param::ALL) is taken, whichever sum rounded up. The largest norm
        // alone took s_ay at ε = +1e-14.
        for eps in [0.0, 1e-14, -1e-14, 3e-10, -3e-10] {
            assert_eq!(first_pivot(eps), Param::SAx, "ε = {eps:e}");
        }
        // A real difference is not a tie.
        assert_eq!(first_pivot(1e-6), Param::SAy);
        assert_eq!(first_pivot(-1e-6), Param::SAx);
        // Both are fitted either way (orthogonal signatures).
        let s = select_identifiable(
            &ops(1e-14),
            &ParamVector::repeat(1.0),
            DEFAULT_MAX_CONDITION,
        );
        assert_eq!(s.fitted, vec![Param::SAx, Param::SAy]);
        assert_eq!(s.pivots[1].0, Param::SAy);
    }
}
