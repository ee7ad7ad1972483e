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
//! and the noise remain. On each piece between two knots f^n is linear in
//! t, so (I + M_a)·Cᵀ·f^n is two coefficients found once per piece
//! ([`Vibration::piece`]), and a sample finds its knot and pieces through a
//! cursor ([`KnotCursor`]) instead of a floor and a division of its own.

use nalgebra::{Matrix3, Vector3};

use crate::imu::{InstrumentErrors, RateProducts};
use crate::motion::Kinematics;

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

    /// The last sample index j in `first..=n` whose interval
    /// ((j − 1)·dt, j·dt] the phase covers, given that it covers `first`'s:
    /// the same test as [`RestPhase::covers`] (a ≥ span.0 holds for every
    /// later sample since a grows), taken once per phase instead of per
    /// sample.
    pub fn last_sample(&self, first: usize, n: usize, dt: f64) -> usize {
        let end = self.span.1;
        if end >= n as f64 * dt {
            return n;
        }
        // A guess from the quotient, then the exact test on b = j·dt.
        let mut j = ((end / dt) as usize).clamp(first, n);
        while j < n && (j + 1) as f64 * dt <= end {
            j += 1;
        }
        while j > first && j as f64 * dt > end {
            j -= 1;
        }
        j
    }
}

/// One piece of the base vibration between two knots, as the sensors of a
/// rest phase see it: the body-frame specific force (I + M_a)·Cᵀ·f^n(t) is
/// linear on the piece, `at_origin + rate·(t − origin)`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Piece {
    /// The piece's index (it runs from knot m to knot m + 1).
    m: usize,
    /// The time (s from the operation start) of knot m.
    origin: f64,
    at_origin: Vector3<f64>,
    rate: Vector3<f64>,
}

impl Piece {
    /// (I + M_a)·Cᵀ·∫f^n over an interval of length `h` inside the piece
    /// with midpoint `mid` (f^n is linear there: the midpoint rule is exact).
    #[inline]
    fn integral(&self, mid: f64, h: f64) -> Vector3<f64> {
        (self.at_origin + self.rate * (mid - self.origin)) * h
    }
}

/// The base vibration of an operation: velocity (ENU) linear between white
/// knots on the accelerometer's clock, the knot j at j·knot_dt − τ.
pub(super) struct Vibration<'a> {
    pub knots: &'a [Vector3<f64>],
    /// (knots\[m + 1\] − knots\[m\]) / knot_dt.
    pub slopes: &'a [Vector3<f64>],
    pub knot_dt: f64,
    /// The accelerometer's time offset τ (s).
    pub tau: f64,
    /// ω_ie^n (rad/s).
    pub earth_rate: Vector3<f64>,
    /// True gravity (m/s²).
    pub gravity: f64,
}

impl Vibration<'_> {
    /// The first knot after t (to rounding: a knot within rounding of t may
    /// come out as t).
    #[inline]
    pub fn next_knot(&self, t: f64) -> f64 {
        (((t + self.tau) / self.knot_dt).floor() + 1.0) * self.knot_dt - self.tau
    }

    /// The piece that holds s = t + τ: the cast is the floor for s ≥ 0 and
    /// 0 just below 0 (where the first piece extends, s ≥ −|τ|), without a
    /// call to libm's floor.
    #[inline]
    fn piece_at(&self, t: f64) -> (usize, f64) {
        let q = (t + self.tau) / self.knot_dt;
        let m = (q as usize).min(self.knots.len() - 2);
        (m, q - m as f64)
    }

    /// The specific force f^n = v̇ + 2ω_ie × v + g·U at t.
    #[inline]
    pub fn force_n(&self, t: f64) -> Vector3<f64> {
        let (m, u) = self.piece_at(t);
        let v = self.knots[m] * (1.0 - u) + self.knots[m + 1] * u;
        self.slopes[m] + 2.0 * self.earth_rate.cross(&v) + Vector3::new(0.0, 0.0, self.gravity)
    }

    /// Piece m as the accelerometers of a rest phase see it (`accel` is
    /// [`RestSensors::accel_from_nav`]): v = knots\[m\] + v̇·(t − origin), so
    /// f^n = (v̇ + 2ω × knots\[m\] + g·U) + 2ω × v̇·(t − origin).
    fn piece(&self, m: usize, accel: &Matrix3<f64>) -> Piece {
        let slope = self.slopes[m];
        let at_origin = slope
            + 2.0 * self.earth_rate.cross(&self.knots[m])
            + Vector3::new(0.0, 0.0, self.gravity);
        Piece {
            m,
            origin: m as f64 * self.knot_dt - self.tau,
            at_origin: accel * at_origin,
            rate: accel * (2.0 * self.earth_rate.cross(&slope)),
        }
    }
}

/// Where the rest samples stand among the vibration knots: the next knot
/// and the pieces on either side of it, found once per knot instead of a
/// floor and a division per sample.
pub(super) struct KnotCursor {
    /// [`Vibration::next_knot`] of the sample start it was found for.
    next: f64,
    /// The pieces before and after `next`.
    before: Piece,
    after: Piece,
}

/// How close (s) a sample's start may come to the cursor's knot before the
/// cursor is found again. Far above the rounding of (t + τ)/knot_dt
/// (≈ 1e-12 s at t ≈ 10⁴ s), so the knot a sample sees is
/// [`Vibration::next_knot`] of its start, value for value; far below dt.
const CURSOR_MARGIN_S: f64 = 1e-9;

/// Knots closer than this (s) to a sample's end are not cut at (the
/// quadrature path's rule).
const KNOT_CUT_S: f64 = 1e-12;

impl KnotCursor {
    /// A cursor that is found afresh at the next sample (a new phase: the
    /// pieces depend on its attitude).
    pub fn new() -> Self {
        let none = Piece {
            m: usize::MAX,
            origin: 0.0,
            at_origin: Vector3::zeros(),
            rate: Vector3::zeros(),
        };
        KnotCursor {
            next: f64::NEG_INFINITY,
            before: none,
            after: none,
        }
    }

    /// (I + M_a)·Cᵀ·∫f^n over the sample interval (a, b] of a rest phase
    /// whose accelerometers see the navigation frame through `accel`.
    /// ∫f^n is exact by the midpoint rule on each side of a knot inside.
    #[inline]
    pub fn accel_integral(
        &mut self,
        vib: &Vibration,
        accel: &Matrix3<f64>,
        a: f64,
        b: f64,
    ) -> Vector3<f64> {
        if a + CURSOR_MARGIN_S >= self.next {
            self.find(vib, accel, a, b);
        }
        let knot = self.next;
        if cuts(knot, a, b) {
            self.before.integral(0.5 * (a + knot), knot - a)
                + self.after.integral(0.5 * (knot + b), b - knot)
        } else {
            self.before.integral(0.5 * (a + b), b - a)
        }
    }

    /// The knot after a and its pieces. Each piece is the one
    /// [`Vibration::force_n`] finds at the midpoint it is used for: this
    /// sample's, and for a later sample of the same piece a midpoint on the
    /// same side of the knot (≥ h/2 inside while no knot is cut; a
    /// midpoint beside a cut knot lies ≥ 5e-13 s inside its piece).
    #[cold]
    fn find(&mut self, vib: &Vibration, accel: &Matrix3<f64>, a: f64, b: f64) {
        let next = vib.next_knot(a);
        let (before_mid, after_mid) = if cuts(next, a, b) {
            (0.5 * (a + next), 0.5 * (next + b))
        } else {
            (0.5 * (a + b), next + 0.5 * (b - a))
        };
        let (before, after) = (vib.piece_at(before_mid).0, vib.piece_at(after_mid).0);
        self.next = next;
        self.before = if self.after.m == before {
            self.after
        } else {
            vib.piece(before, accel)
        };
        self.after = if after == before {
            self.before
        } else {
            vib.piece(after, accel)
        };
    }
}

/// Whether the sample interval (a, b] is cut at `knot`: a knot strictly
/// inside, farther than [`KNOT_CUT_S`] from either end.
#[inline]
pub(super) fn cuts(knot: f64, a: f64, b: f64) -> bool {
    knot > a + KNOT_CUT_S && knot < b - KNOT_CUT_S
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
    /// data (goal: ≤ 1e-12 m/s per increment). Both integrate the same
    /// function exactly; what is left is rounding of Δv ≈ 0.025 m/s
    /// (ε·0.025 ≈ 5e-18 m/s per operation, summed over a few pieces).
    /// Without errors and vibration both take Cᵀ·(g·U)·h in the same order
    /// and agree bit for bit; that the two are different integrations shows
    /// in the next test.
    #[test]
    fn rest_increments_match_the_quadrature_on_error_free_data() {
        let unit = UnitSpec::preset("ideal").unwrap();
        let (dth, dv, differ) = compare(&plan(), &unit);
        eprintln!("error-free: |Δθ| {dth:e} rad, |Δv| {dv:e} m/s, {differ} differ");
        assert!(dv <= 1e-12, "Δv differs by {dv:e} m/s");
        assert!(dth <= 1e-15, "Δθ differs by {dth:e} rad");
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
        // The comparison compares something: rounding differs somewhere
        // (the closed form multiplies by (I + M_a)·Cᵀ in another order).
        assert!(differ > 0);
    }

    /// The same where the vibration knots fall inside sample intervals:
    /// the default plan's knots (10 Hz) lie on its 400 Hz grid, so the
    /// cursor's cut at a knot inside an interval and the pieces on either
    /// side are met only with a knot rate that does not divide the sample
    /// rate (7 Hz: 400/7 samples a knot, so nearly every knot falls strictly
    /// inside an interval). Cutting wrongly there is an error of ~1e-5 m/s.
    #[test]
    fn rest_increments_match_the_quadrature_with_knots_inside_samples() {
        let mut unit = UnitSpec::preset("nav").unwrap();
        unit.truth = Some(ParamVector::from_fn(|i, _| {
            10.0 * unit.prior_sigma[i] * if i % 2 == 0 { 1.0 } else { -1.0 }
        }));
        let mut plan = plan();
        plan.output_rate_hz = 7.0;
        // 400/7 is not a whole number: the knot j/7 s is off the grid.
        let knot_dt = 1.0 / plan.output_rate_hz;
        let inside = (1..100)
            .filter(|&j| {
                let q = j as f64 * knot_dt * plan.sample_rate_hz;
                (q - q.round()).abs() > 1e-6
            })
            .count();
        assert!(inside > 80, "{inside} of 99 knots off the grid");
        let (dth, dv, differ) = compare(&plan, &unit);
        eprintln!("knots inside: |Δθ| {dth:e} rad, |Δv| {dv:e} m/s, {differ} differ");
        assert!(dv <= 1e-12, "Δv differs by {dv:e} m/s");
        assert!(dth <= 1e-15, "Δθ differs by {dth:e} rad");
    }
}
