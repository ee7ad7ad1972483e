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

mod calibrate;
mod checks;
mod error;
mod least_squares;
mod result;
mod selection;
mod slopes;

pub use calibrate::{calibrate_original, calibrate_original_observed};
pub use checks::{check_base_terms, check_plan, check_selection};
pub use error::OriginalError;
pub use least_squares::{neglected_slope, slope_variance, solve, OriginalEstimate};
pub use result::OriginalResult;
pub use selection::{
    scaled_regressors, select_identifiable, Alias, Selection, ALIAS_LIMIT, DEFAULT_MAX_CONDITION,
    PIVOT_TIE_TOLERANCE,
};
pub use slopes::{
    slope_variance_integrated_walk, slope_variance_random_walk, LineFit, OperationSlopes,
    SlopeObserver, SLOPES_PER_OPERATION,
};
