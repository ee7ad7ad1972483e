//! The lowest sample rates at which a plan's turns are resolved (coning and
//! sculling residual, acceleration phase) and the check of the plan's own rate.

use super::error::PlanError;
use super::model::Plan;

/// The sample rates below which the plan's turns break the navigation
/// model ([`Plan::sample_rate_limit`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRateLimit {
    /// Below this rate (Hz) a calibration is refused.
    pub refuse_below_hz: f64,
    /// Below this rate (Hz) it is allowed with a warning.
    pub warn_below_hz: f64,
    /// The operation that sets the limit (from 1) and what breaks there.
    pub why: String,
}

/// The velocity error the navigator may make over a turn, relative to the
/// velocity noise of the bench, above which a log is refused.
pub const RATE_REFUSE_FRACTION: f64 = 1.0;
/// … and above which it is accepted with a warning.
pub const RATE_WARN_FRACTION: f64 = 0.1;
/// Samples the acceleration phase of a turn must span (refuse, warn).
pub const ACCEL_PHASE_SAMPLES: (f64, f64) = (2.0, 4.0);
/// The velocity noise below which the reference is not lowered (m/s).
pub const RATE_NOISE_FLOOR_M_S: f64 = 1e-5;

/// The sample rate r = 1/h at which k2·h² + k3·h³ equals `target` (both
/// terms ≥ 0, decreasing in r: bisection between 0 and a rate at which
/// each term alone is at most half of it).
fn residual_rate(k2: f64, k3: f64, target: f64) -> f64 {
    let f = |r: f64| k2 / (r * r) + k3 / (r * r * r);
    let mut hi = (2.0 * k2 / target).sqrt() + (2.0 * k3 / target).cbrt();
    if hi == 0.0 {
        return 0.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

impl Plan {
    /// The lowest sample rates at which the plan's turns are resolved.
    ///
    /// Two things break as the sample interval h grows:
    ///
    /// 1. **Coning and sculling.** The navigator's two-sample coning and
    ///    sculling corrections are exact to second order in the rotation
    ///    per sample ωh; the residual, for a turn about an axis with a
    ///    horizontal part, is a velocity error
    ///    δV(h) ≤ g_⊥·ω³·h³·T_turn,
    ///    with ω the turn's coast rate, T_turn its duration and g_⊥ the part
    ///    of gravity across the turn axis (g times the horizontal part of the
    ///    axis, at least 5 % of g, for the tilted axes of a vertical turn).
    ///    The h³ law and the bound were measured with the simulator and the
    ///    navigator on an error-free unit (7 rates from 5 to 400 Hz, rates
    ///    15–60°/s, accelerations 50–1000°/s², angles 90–720°): the bound
    ///    exceeds the measured error by 5–25 times. The filter models none
    ///    of it, so it must stay below the velocity noise the filter does
    ///    model: σ_v = max(`vibration_sigma_m_s`, 1e-5 m/s). A log is
    ///    refused where δV > σ_v and warned about where δV > 0.1·σ_v. For
    ///    the default turns (180° at 30°/s, 100°/s², σ_v = 1e-4 m/s) that
    ///    is 40.7 Hz and 87.8 Hz (set by the 135° turns, the longest); at
    ///    10 Hz δV reaches ~1e-3 m/s and the
    ///    estimates move by several σ.
    ///
    ///    **(1b) The second-order rotation term.** The two-sample update
    ///    keeps ½Δθ×Δv and the sculling term, which together are ∫α×f to
    ///    O(h⁴), but not ½∫α×(α×f), which in a steady turn at rate ω is
    ///    (h³/6)·ω×(ω×f) per sample, the same in the navigation frame at
    ///    every sample: over the turn a velocity error
    ///    δV₂(h) = (h²/6)·g·|a_U|·|a_H|·∫θ̇² dt,
    ///    with a_U and a_H the vertical and horizontal parts of the turn axis
    ///    in ENU (ω×(ω×g) has the horizontal part (ω·g)·ω_H). It vanishes for
    ///    the bench's vertical and horizontal axes (for a horizontal axis
    ///    it is vertical, outside the navigated channels), so the default
    ///    plan's limits are those above; a body-axis turn from a tilted
    ///    attitude has it (a −z turn from pitch 30°, roll −20°: 2.2e-5 m/s at
    ///    100 Hz, tests/smooth_turn.rs, where the formula matches the
    ///    navigator to 0.1% for trapezoid and raised cosine alike). The
    ///    limit takes δV = δV₂ + δV(h) above.
    /// 2. **The turn's resolution.** The acceleration phase ω/α, during
    ///    which the size effect (ρ, driven by ω̇) acts, must span at least
    ///    2 samples (refused below), 4 to pass without a warning.
    pub fn sample_rate_limit(&self) -> SampleRateLimit {
        let sigma = self.vibration_sigma.max(RATE_NOISE_FLOOR_M_S);
        let mut limit = SampleRateLimit {
            refuse_below_hz: 0.0,
            warn_below_hz: 0.0,
            why: String::new(),
        };
        for (k, op) in self.operations.iter().enumerate() {
            for (j, step) in op.steps.iter().enumerate() {
                let p = &step.profile;
                if p.angle == 0.0 {
                    continue;
                }
                let axis = &step.enu_axis;
                let horizontal = (axis.x * axis.x + axis.y * axis.y).sqrt();
                let g_perp = self.gravity * horizontal.max(0.05);
                let w = p.coast_rate;
                let k3 = g_perp * w.powi(3) * p.duration();
                // The second-order rotation term (1b above): horizontal for
                // an axis with both a vertical and a horizontal part.
                let k2 = self.gravity * axis.z.abs() * horizontal * p.rate_squared_integral() / 6.0;
                // δV(h) = k2·h² + k3·h³ = fraction·σ, solved for the rate 1/h.
                let sculling = |fraction: f64| residual_rate(k2, k3, fraction * sigma);
                let resolve = |samples: f64| samples / p.t_accel;
                let refuse = sculling(RATE_REFUSE_FRACTION).max(resolve(ACCEL_PHASE_SAMPLES.0));
                let warn = sculling(RATE_WARN_FRACTION).max(resolve(ACCEL_PHASE_SAMPLES.1));
                if refuse > limit.refuse_below_hz {
                    limit.refuse_below_hz = refuse;
                    let which = if op.steps.len() == 1 {
                        format!("{}", k + 1)
                    } else {
                        format!("{}, step {},", k + 1, j + 1)
                    };
                    limit.why = format!(
                        "operation {} turns {:.1}° at {:.1}°/s and {:.1}°/s²; below {:.1} Hz the \
                     navigator's coning/sculling residual over that turn exceeds the bench's \
                     velocity noise of {:.1e} m/s, or its {:.3} s acceleration phase spans fewer \
                     than {} samples",
                        which,
                        p.angle.to_degrees(),
                        w.to_degrees(),
                        p.accel.to_degrees(),
                        refuse,
                        sigma,
                        p.t_accel,
                        ACCEL_PHASE_SAMPLES.0
                    );
                }
                limit.warn_below_hz = limit.warn_below_hz.max(warn);
            }
        }
        limit
    }

    /// Refuses the plan's own sample rate below [`Plan::sample_rate_limit`];
    /// a warning (text) in the grey zone.
    pub fn check_sample_rate(&self) -> Result<Option<String>, PlanError> {
        let l = self.sample_rate_limit();
        let rate = self.sample_rate_hz;
        if rate < l.refuse_below_hz {
            return Err(PlanError::field(
                &self.name,
                "bench.sample_rate_hz",
                format!(
                    "{rate} Hz is below {:.1} Hz, the lowest at which the plan's turns are \
                     resolved: {}; expected at least {:.1} Hz (or slower turns)",
                    l.refuse_below_hz, l.why, l.refuse_below_hz
                ),
            ));
        }
        Ok((rate < l.warn_below_hz).then(|| {
            format!(
                "{}: sample rate {rate} Hz is below {:.1} Hz: the navigator's residual over the \
                 turns reaches a tenth of the velocity noise; the estimates may be biased \
                 (at least {:.1} Hz recommended)",
                self.name, l.warn_below_hz, l.warn_below_hz
            )
        }))
    }
}
