//! The true increments of a sample interval spent wholly at rest, in closed
//! form: the fast path of [`super::simulate`] for alignments and rests,
//! which are nearly all of a plan's samples.
//!
//! At rest the bench holds C_b^n fixed (the navigation frame turns with the
//! Earth, which is already in the body rate), so
//!
//! ```text
//! ω_ib^b = Cᵀ ω_ie^n                      (constant)
//! f^b(τ) = Cᵀ (v̇(τ) + 2 ω_ie^n × v(τ) + g·U)
//! ```
//!
//! with v the base-vibration velocity, continuous and piecewise linear
//! between its knots. Over [a, b]: ∫ω = ω·(b − a), ∫ω_iω_j = ω_iω_j·(b − a),
//! Δω = 0, and ∫f = Cᵀ ∫f^n with ∫f^n exact by the midpoint rule on each
//! side of a knot inside the interval (f^n is linear there). v̇ is taken as
//! the knots' slope, not as v(b) − v(a): at τ ≈ 200 s the interpolation
//! weight τ/Δt_knot − m carries a rounding of 1e-13, which in a difference
//! of velocities 0.025 apart would be an error of 1e-16 m/s per sample.
//! These are the integrals of the quadrature path without its per-piece
//! attitude (a rotation from axis and angle) and its cut points. Since the
//! sensor errors are linear in them, the products with the unit's matrices
//! are taken once per phase ([`RestPhase::sensors`]); per sample only ∫f^n
//! and the noise remain.

use nalgebra::{Matrix3, Vector3};

use crate::bench::Kinematics;
use crate::imu::{InstrumentErrors, RateProducts};

/// One rest phase of an operation: the constant attitude and body rate.
#[derive(Debug, Clone, Copy)]
pub(super) struct RestPhase {
    /// The interval (s from the operation start) the phase holds on.
    pub span: (f64, f64),
    /// ω_ib^b (rad/s).
    pub rate: Vector3<f64>,
    /// C_b^nᵀ.
    to_body: Matrix3<f64>,
}

impl RestPhase {
    /// The phase on `span`, from the kinematics at any instant inside it.
    pub fn new(span: (f64, f64), kin: &Kinematics) -> Self {
        RestPhase {
            span,
            rate: kin.rate,
            to_body: kin.attitude.transpose(),
        }
    }

    /// Whether [a, b] lies inside the phase.
    pub fn covers(&self, a: f64, b: f64) -> bool {
        a >= self.span.0 && b <= self.span.1
    }

    /// What the unit's sensors (noise aside) make of the phase's
    /// constant motion, once per phase instead of once per sample: the
    /// increments are linear in the interval length h and in ∫f^n, so
    ///
    /// ```text
    /// Δθ = (I + M_g)·ω·h + b_g·dt,   Δv = (I + M_a)·Cᵀ·∫f^n + b_a·dt + s·h
    /// ```
    ///
    /// with s = ∂Δf_size/∂ρ·ρ at the constant rate per unit time (Δω = 0
    /// inside a rest). The same products as the per-sample form taken in
    /// another order: the increments agree to rounding.
    pub fn sensors(
        &self,
        gyro: &Matrix3<f64>,
        accel: &Matrix3<f64>,
        errors: &InstrumentErrors,
    ) -> RestSensors {
        let zero = Vector3::zeros();
        RestSensors {
            gyro_rate: gyro * self.rate,
            accel_from_nav: accel * self.to_body,
            size_per_s: errors.size_effect(&RateProducts::constant(&self.rate, 1.0), &zero),
        }
    }
}

/// A rest phase as the unit's sensors see it (see [`RestPhase::sensors`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct RestSensors {
    /// (I + M_g)·ω_ib^b (rad/s).
    pub gyro_rate: Vector3<f64>,
    /// (I + M_a)·C_b^nᵀ.
    pub accel_from_nav: Matrix3<f64>,
    /// The size effect of the constant rate per second (m/s²).
    pub size_per_s: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::super::{draw_truth, simulate_with, timed_plan, Integration};
    use crate::imu::{ParamVector, UnitSpec};
    use crate::io::ImuSample;
    use crate::plan::Plan;

    fn run(plan: &Plan, unit: &UnitSpec, how: Integration) -> Vec<ImuSample> {
        let truth = draw_truth(plan, unit, 9);
        let mut out = Vec::new();
        simulate_with(plan, unit, &truth, 9, how, |s| {
            out.push(*s);
            Ok::<(), ()>(())
        })
        .unwrap();
        out
    }

    /// Largest |Δθ| and |Δv| difference of the two integrations over every
    /// increment, and how many increments differ at all.
    fn compare(plan: &Plan, unit: &UnitSpec) -> (f64, f64, usize) {
        let fast = run(plan, unit, Integration::AnalyticRest);
        let slow = run(plan, unit, Integration::Pieces);
        assert_eq!(fast.len(), slow.len());
        let (mut dth, mut dv, mut differ) = (0.0f64, 0.0f64, 0);
        for (f, s) in fast.iter().zip(&slow) {
            assert_eq!((f.t, f.dt), (s.t, s.dt));
            dth = dth.max((f.dtheta - s.dtheta).amax());
            dv = dv.max((f.dv - s.dv).amax());
            differ += usize::from(f.dtheta != s.dtheta || f.dv != s.dv);
        }
        (dth, dv, differ)
    }

    fn plan() -> Plan {
        // Every turn of the default plan, 20 s of rest after each.
        timed_plan(&Plan::default_plan().with_nav_time(20.0).unwrap())
    }

    /// The closed form at rest against the quadrature pieces on error-free
    /// data (issue 12: ≤ 1e-12 m/s per increment). Both integrate the same
    /// function exactly; what is left is rounding of Δv ≈ 0.025 m/s
    /// (ε·0.025 ≈ 5e-18 m/s per operation, summed over a few pieces).
    #[test]
    fn rest_increments_match_the_quadrature_on_error_free_data() {
        let unit = UnitSpec::preset("ideal").unwrap();
        let (dth, dv, differ) = compare(&plan(), &unit);
        eprintln!("error-free: |Δθ| {dth:e} rad, |Δv| {dv:e} m/s, {differ} differ");
        assert!(dv <= 1e-12, "Δv differs by {dv:e} m/s");
        assert!(dth <= 1e-15, "Δθ differs by {dth:e} rad");
        // The comparison compares something: rounding differs somewhere.
        assert!(differ > 0);
    }

    /// The same with instrument errors, base vibration and the noise of a
    /// navigation unit: the random draws are the same in both (same streams,
    /// same order), so the increments still agree to rounding.
    #[test]
    fn rest_increments_match_the_quadrature_with_errors_vibration_and_noise() {
        let mut unit = UnitSpec::preset("nav").unwrap();
        // Ten times the prior σ, so the error terms are not negligible.
        unit.truth = Some(ParamVector::from_fn(|i, _| {
            10.0 * unit.prior_sigma[i] * if i % 2 == 0 { 1.0 } else { -1.0 }
        }));
        let (dth, dv, differ) = compare(&plan(), &unit);
        eprintln!("with errors: |Δθ| {dth:e} rad, |Δv| {dv:e} m/s, {differ} differ");
        assert!(dv <= 1e-12, "Δv differs by {dv:e} m/s");
        assert!(dth <= 1e-15, "Δθ differs by {dth:e} rad");
    }
}
