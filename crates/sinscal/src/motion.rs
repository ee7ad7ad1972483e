//! The bench's motion: an Earth-fixed base that turns the unit, one turn after
//! another, each about an axis fixed in the navigation frame (ENU) or about
//! one of the unit's own body axes, with an accelerate / coast / decelerate
//! profile (docs/plan.md): trapezoidal (a step in θ̈ at the phase ends; θ̇
//! continuous) or smoothed (raised-cosine acceleration, θ̈ continuous).
//!
//! During turn j, which starts at attitude C_j, the true attitude is
//! C_b^n(t) = R(a_j, θ_j(t))·C_j with the ENU axis a_j (a body-axis turn
//! about u_b has a_j = C_j·u_b: a body axis does not move while the body
//! turns about it, so both are turns about an axis fixed in ENU). The
//! body's absolute rate is ω_ib^b = Cᵀ(θ̇ a + ω_ie^n), with
//! ω̇_ib^b = Cᵀ θ̈ a − (Cᵀ θ̇ a) × (Cᵀ ω_ie^n).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Why a turn profile cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("{field} must be a positive finite number, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("angle {angle_deg}° cannot be reached in {duration_s} s with acceleration {accel_deg_s2}°/s² (needs at least {min_s:.3} s)")]
    TooShort {
        angle_deg: f64,
        duration_s: f64,
        accel_deg_s2: f64,
        min_s: f64,
    },
    #[error("angle {angle_deg}° in {duration_s} s needs a coast rate of {needed_deg_s:.3}°/s, above the maximum rate {rate_deg_s}°/s")]
    TooFast {
        angle_deg: f64,
        duration_s: f64,
        needed_deg_s: f64,
        rate_deg_s: f64,
    },
}

/// The shape of the rate ramps of a turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shape {
    /// Constant |θ̈| = α during the ramps (rate linear in t).
    #[default]
    Trapezoid,
    /// Raised-cosine acceleration during a ramp of length T_a:
    /// θ̈(t) = (ω_c/T_a)·(1 − cos(2πt/T_a)), so θ̇ = (ω_c/T_a)·(t − sin(2πt/T_a)/(2π/T_a))
    /// and θ = (ω_c/T_a)·(t²/2 − (1 − cos(2πt/T_a))/(2π/T_a)²); θ̈ and θ̇ are
    /// continuous, the jerk is bounded by 2πω_c/T_a², the peak |θ̈| is
    /// 2ω_c/T_a = α. The ramp covers ω_c·T_a/2 as a trapezoid's does.
    RaisedCosine,
}

/// Rate profile θ(t) for one turn, t from the turn start: accelerate,
/// coast, decelerate (symmetric; triangular when no coast is reached).
/// Angles in rad, signed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnProfile {
    /// Signed total angle (rad).
    pub angle: f64,
    /// Peak |θ̈| during acceleration and deceleration (rad/s²): the constant
    /// θ̈ of a trapezoid, the peak of a raised cosine.
    pub accel: f64,
    /// Coast rate reached (rad/s, ≥ 0).
    pub coast_rate: f64,
    /// Duration of the acceleration phase (= deceleration phase) (s).
    pub t_accel: f64,
    /// Duration of the coast phase (s).
    pub t_coast: f64,
    pub shape: Shape,
}

impl TurnProfile {
    /// [`TurnProfile::new`] with a ramp shape. A raised-cosine ramp of peak
    /// acceleration α lasts ω_c/(α/2) and covers ω_c·T_a/2, the timing of a
    /// trapezoid of acceleration α/2, so its phases are that trapezoid's.
    pub fn with_shape(
        angle: f64,
        max_rate: f64,
        accel: f64,
        duration: Option<f64>,
        shape: Shape,
    ) -> Result<Self, ProfileError> {
        match shape {
            Shape::Trapezoid => TurnProfile::new(angle, max_rate, accel, duration),
            Shape::RaisedCosine => {
                let mut p = TurnProfile::new(angle, max_rate, 0.5 * accel, duration).map_err(
                    |e| match e {
                        ProfileError::TooShort {
                            angle_deg,
                            duration_s,
                            min_s,
                            ..
                        } => ProfileError::TooShort {
                            angle_deg,
                            duration_s,
                            accel_deg_s2: accel.to_degrees(),
                            min_s,
                        },
                        ProfileError::NotPositive { field, value } => ProfileError::NotPositive {
                            field,
                            value: if field == "accel_deg_s2" {
                                2.0 * value
                            } else {
                                value
                            },
                        },
                        other => other,
                    },
                )?;
                p.accel = accel;
                p.shape = Shape::RaisedCosine;
                Ok(p)
            }
        }
    }

    /// Fastest trapezoid with max rate and max acceleration, or — when a
    /// duration is prescribed — the one that takes exactly that long.
    pub fn new(
        angle: f64,
        max_rate: f64,
        accel: f64,
        duration: Option<f64>,
    ) -> Result<Self, ProfileError> {
        for (field, value) in [("rate_deg_s", max_rate), ("accel_deg_s2", accel)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ProfileError::NotPositive {
                    field,
                    value: value.to_degrees(),
                });
            }
        }
        let a = angle.abs();
        if a == 0.0 {
            return Ok(TurnProfile {
                angle,
                accel,
                coast_rate: 0.0,
                t_accel: 0.0,
                t_coast: 0.0,
                shape: Shape::Trapezoid,
            });
        }
        let (rate, t_accel, t_coast) = match duration {
            None => {
                if a >= max_rate * max_rate / accel {
                    (
                        max_rate,
                        max_rate / accel,
                        (a - max_rate * max_rate / accel) / max_rate,
                    )
                } else {
                    let peak = (a * accel).sqrt();
                    (peak, peak / accel, 0.0)
                }
            }
            Some(t) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(ProfileError::NotPositive {
                        field: "duration_s",
                        value: t,
                    });
                }
                let disc = accel * accel * t * t - 4.0 * accel * a;
                if disc < 0.0 {
                    return Err(ProfileError::TooShort {
                        angle_deg: angle.to_degrees(),
                        duration_s: t,
                        accel_deg_s2: accel.to_degrees(),
                        min_s: 2.0 * (a / accel).sqrt(),
                    });
                }
                // αT − √(α²T² − 4α|θ|) cancels when 4|θ| ≪ αT² (a large
                // acceleration or duration; ∞ − ∞ once α²T² overflows): there
                // the equal form 2|θ| / (T·(1 + √(1 − 4|θ|/(αT²)))).
                let x = 4.0 * a / (accel * t * t);
                let rate = if x < 1e-3 {
                    2.0 * a / (t * (1.0 + (1.0 - x).sqrt()))
                } else {
                    (accel * t - disc.sqrt()) / 2.0
                };
                if rate > max_rate * (1.0 + 1e-12) {
                    return Err(ProfileError::TooFast {
                        angle_deg: angle.to_degrees(),
                        duration_s: t,
                        needed_deg_s: rate.to_degrees(),
                        rate_deg_s: max_rate.to_degrees(),
                    });
                }
                (rate, rate / accel, (t - 2.0 * rate / accel).max(0.0))
            }
        };
        Ok(TurnProfile {
            angle,
            accel,
            coast_rate: rate,
            t_accel,
            t_coast,
            shape: Shape::Trapezoid,
        })
    }

    pub fn duration(&self) -> f64 {
        2.0 * self.t_accel + self.t_coast
    }

    /// ∫θ̇² dt over the turn (rad²/s): ω_c²·(T_c + 2κ·T_a), where a ramp
    /// contributes κ·ω_c²·T_a: κ = 1/3 for the linear ramp of a trapezoid,
    /// κ = 1/3 + 5/(8π²) for a raised cosine (∫₀^T c²(t − sin(kt)/k)² dt
    /// with c = ω_c/T, k = 2π/T, using ∫₀^T t·sin(kt) dt = −T/k).
    pub fn rate_squared_integral(&self) -> f64 {
        let kappa = match self.shape {
            Shape::Trapezoid => 1.0 / 3.0,
            Shape::RaisedCosine => {
                1.0 / 3.0 + 5.0 / (8.0 * std::f64::consts::PI * std::f64::consts::PI)
            }
        };
        self.coast_rate.powi(2) * (self.t_coast + 2.0 * kappa * self.t_accel)
    }

    /// Times (from turn start) where θ̈ (trapezoid) or its derivative
    /// (raised cosine) jumps.
    pub fn breakpoints(&self) -> [f64; 4] {
        [
            0.0,
            self.t_accel,
            self.t_accel + self.t_coast,
            self.duration(),
        ]
    }

    /// (θ, θ̇, θ̈) at time t from the turn start; constant outside the turn.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let s = self.angle.signum();
        let (ta, tc, al, w) = (self.t_accel, self.t_coast, self.accel, self.coast_rate);
        if self.angle == 0.0 || t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let total = self.duration();
        if t >= total {
            return (self.angle, 0.0, 0.0);
        }
        if self.shape == Shape::RaisedCosine {
            // Ramp r ∈ [0, T_a] of c·(1 − cos kr), c = ω_c/T_a, k = 2π/T_a.
            let c = w / ta;
            let k = 2.0 * std::f64::consts::PI / ta;
            let ramp = |r: f64| {
                let (sn, cs) = (k * r).sin_cos();
                (
                    c * (0.5 * r * r - (1.0 - cs) / (k * k)),
                    c * (r - sn / k),
                    c * (1.0 - cs),
                )
            };
            return if t < ta {
                let (th, om, al) = ramp(t);
                (s * th, s * om, s * al)
            } else if t < ta + tc {
                (s * (0.5 * w * ta + w * (t - ta)), s * w, 0.0)
            } else {
                let (th, om, al) = ramp(total - t);
                (self.angle - s * th, s * om, -s * al)
            };
        }
        let theta_a = 0.5 * al * ta * ta;
        if t < ta {
            (s * 0.5 * al * t * t, s * al * t, s * al)
        } else if t < ta + tc {
            (s * (theta_a + w * (t - ta)), s * w, 0.0)
        } else {
            let r = total - t;
            (self.angle - s * 0.5 * al * r * r, s * al * r, -s * al)
        }
    }
}

/// The axis of one turn: fixed in ENU (a bench axis), or one of the unit's
/// own body axes (the axis of a three-axis table the unit is mounted on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TurnAxis {
    Enu(Unit<Vector3<f64>>),
    Body(Unit<Vector3<f64>>),
}

impl TurnAxis {
    /// The axis in ENU for a turn that starts at attitude C_b^n = `c`.
    pub fn in_enu(&self, c: &Rotation3<f64>) -> Unit<Vector3<f64>> {
        match self {
            TurnAxis::Enu(a) => *a,
            TurnAxis::Body(u) => Unit::new_normalize(c * u.into_inner()),
        }
    }
}

/// One turn of an operation's motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionStep {
    pub axis: TurnAxis,
    pub profile: TurnProfile,
    /// Turn start, seconds from the operation start.
    pub turn_start: f64,
}

/// The nominal motion of one operation on the bench, as a function of the
/// time since the operation start: at rest at `initial`, then the turns of
/// `steps` in time order (each starting where the previous one ended).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchMotion {
    /// Attitude before the first turn, C_b^n (body → ENU).
    pub initial: Rotation3<f64>,
    steps: Vec<MotionStep>,
    /// Per step: attitude at its start and its axis in ENU.
    resolved: Vec<(Rotation3<f64>, Unit<Vector3<f64>>)>,
    /// Earth rate in ENU (rad/s).
    pub earth_rate: Vector3<f64>,
}

/// True body kinematics at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// C_b^n.
    pub attitude: Matrix3<f64>,
    /// ω_ib^b (rad/s).
    pub rate: Vector3<f64>,
    /// ω̇_ib^b (rad/s²), derivative of the body components.
    pub rate_dot: Vector3<f64>,
}

impl BenchMotion {
    /// `steps` in time order, none starting before the previous one ends.
    pub fn new(
        initial: Rotation3<f64>,
        steps: Vec<MotionStep>,
        earth_rate: Vector3<f64>,
    ) -> BenchMotion {
        let mut c = initial;
        let resolved = steps
            .iter()
            .map(|s| {
                let a = s.axis.in_enu(&c);
                let start = c;
                c = Rotation3::from_axis_angle(&a, s.profile.angle) * c;
                (start, a)
            })
            .collect();
        BenchMotion {
            initial,
            steps,
            resolved,
            earth_rate,
        }
    }

    /// The same motion started from `r·initial` (e.g. a bench heading error);
    /// body-axis turns follow the rotated body.
    pub fn rotated(&self, r: &Rotation3<f64>) -> BenchMotion {
        BenchMotion::new(r * self.initial, self.steps.clone(), self.earth_rate)
    }

    pub fn steps(&self) -> &[MotionStep] {
        &self.steps
    }

    /// Attitude at the start of each turn and its axis in ENU.
    pub fn resolved(&self) -> &[(Rotation3<f64>, Unit<Vector3<f64>>)] {
        &self.resolved
    }

    /// Absolute times (from the operation start) where the motion's second
    /// derivative (or, for a raised cosine, its third) jumps, in order;
    /// quadrature must split there.
    pub fn breakpoints(&self) -> Vec<f64> {
        self.steps
            .iter()
            .flat_map(|s| s.profile.breakpoints().map(|b| b + s.turn_start))
            .collect()
    }

    /// Start of the first turn (the end of the motion when there is none).
    pub fn turn_start(&self) -> f64 {
        self.steps.first().map_or(0.0, |s| s.turn_start)
    }

    /// End of the last turn.
    pub fn turn_end(&self) -> f64 {
        self.steps
            .last()
            .map_or(0.0, |s| s.turn_start + s.profile.duration())
    }

    /// ∫ω̇ over [a, b] (s from the operation start): the change of the
    /// nominal body rate, zero outside the turns. What the error model and
    /// the compensator take for the size effect's ω̇ (docs/model.md §2).
    pub fn rate_change(&self, a: f64, b: f64) -> Vector3<f64> {
        if b <= self.turn_start() || a >= self.turn_end() {
            return Vector3::zeros();
        }
        self.kinematics(b).rate - self.kinematics(a).rate
    }

    /// The step whose turn is the latest to start at or before `t`.
    fn step_at(&self, t: f64) -> Option<usize> {
        self.steps
            .partition_point(|s| s.turn_start <= t)
            .checked_sub(1)
    }

    /// Whether the bench turns at `t` (inside some turn, ends excluded).
    pub fn turning(&self, t: f64) -> bool {
        self.step_at(t).is_some_and(|j| {
            let s = &self.steps[j];
            s.profile.angle != 0.0 && t > s.turn_start && t < s.turn_start + s.profile.duration()
        })
    }

    pub fn kinematics(&self, t: f64) -> Kinematics {
        let (c, axis, rate, acc) = match self.step_at(t) {
            None => (self.initial, Vector3::z(), 0.0, 0.0),
            Some(j) => {
                let (c0, a) = self.resolved[j];
                let (theta, rate, acc) = self.steps[j].profile.eval(t - self.steps[j].turn_start);
                (
                    Rotation3::from_axis_angle(&a, theta) * c0,
                    a.into_inner(),
                    rate,
                    acc,
                )
            }
        };
        let ct = c.transpose();
        let a_b = ct * axis;
        let w_e = ct * self.earth_rate;
        Kinematics {
            attitude: c.into_inner(),
            rate: a_b * rate + w_e,
            rate_dot: a_b * acc - (a_b * rate).cross(&w_e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn trapezoid_reaches_its_angle_with_continuous_rate() {
        let p = TurnProfile::new(
            180f64.to_radians(),
            30f64.to_radians(),
            100f64.to_radians(),
            None,
        )
        .unwrap();
        assert!((p.eval(p.duration()).0 - std::f64::consts::PI).abs() < 1e-15);
        // 180° at 30°/s with 0.3 s ramps: 6.3 s.
        assert!((p.duration() - 6.3).abs() < 1e-12);
        for b in p.breakpoints() {
            let before = p.eval(b - 1e-9).1;
            let after = p.eval(b + 1e-9).1;
            assert!((before - after).abs() < 1e-6);
        }
    }

    #[test]
    fn prescribed_duration_is_kept_or_refused() {
        let p = TurnProfile::new(1.0, 1.0, 2.0, Some(3.0)).unwrap();
        assert!((p.duration() - 3.0).abs() < 1e-12);
        assert!((p.eval(3.0).0 - 1.0).abs() < 1e-12);
        assert!(matches!(
            TurnProfile::new(3.0, 10.0, 1.0, Some(1.0)),
            Err(ProfileError::TooShort { .. })
        ));
        assert!(matches!(
            TurnProfile::new(3.0, 0.1, 100.0, Some(10.0)),
            Err(ProfileError::TooFast { .. })
        ));
    }

    #[test]
    fn raised_cosine_reaches_its_angle_smoothly() {
        let (angle, rate, accel) = (90f64.to_radians(), 20f64.to_radians(), 50f64.to_radians());
        let p =
            TurnProfile::with_shape(angle, rate, accel, Some(9.0), Shape::RaisedCosine).unwrap();
        assert!((p.duration() - 9.0).abs() < 1e-12);
        assert!((p.eval(9.0).0 - angle).abs() < 1e-15);
        // θ̇ and θ̈ continuous at every breakpoint; peak θ̈ = α at mid-ramp.
        for b in p.breakpoints() {
            let (x, y) = (p.eval(b - 1e-9), p.eval(b + 1e-9));
            assert!((x.1 - y.1).abs() < 1e-8 && (x.2 - y.2).abs() < 1e-6, "{b}");
        }
        assert!((p.eval(0.5 * p.t_accel).2 - accel).abs() < 1e-12);
        // θ is the integral of θ̇, θ̇ of θ̈ (Simpson on a fine grid).
        let n = 20000;
        let h = p.duration() / n as f64;
        let (mut th, mut om) = (0.0, 0.0);
        for i in 0..n {
            let (a, m, b) = (i as f64 * h, (i as f64 + 0.5) * h, (i + 1) as f64 * h);
            th += h / 6.0 * (p.eval(a).1 + 4.0 * p.eval(m).1 + p.eval(b).1);
            om += h / 6.0 * (p.eval(a).2 + 4.0 * p.eval(m).2 + p.eval(b).2);
            assert!((th - p.eval(b).0).abs() < 1e-9 && (om - p.eval(b).1).abs() < 1e-9);
        }
    }

    #[test]
    fn body_axis_turns_follow_the_body() {
        // +90° about body y, then +90° about body x, from level (x East,
        // y North, z Up): after the first, body x points Down; the second
        // turns about body x, which is now ENU −U.
        let p = TurnProfile::new(FRAC_PI_2, 1.0, 1.0, None).unwrap();
        let steps = vec![
            MotionStep {
                axis: TurnAxis::Body(Vector3::y_axis()),
                profile: p,
                turn_start: 1.0,
            },
            MotionStep {
                axis: TurnAxis::Body(Vector3::x_axis()),
                profile: p,
                turn_start: 1.0 + p.duration() + 1.0,
            },
        ];
        let m = BenchMotion::new(Rotation3::identity(), steps, Vector3::zeros());
        let c1 = m.kinematics(1.0 + p.duration() + 0.5).attitude;
        assert!((c1 * Vector3::x() + Vector3::z()).norm() < 1e-12);
        assert!((m.resolved()[1].1.into_inner() + Vector3::z()).norm() < 1e-12);
        // During the second turn the rate is along body x only.
        let k = m.kinematics(m.turn_end() - 0.5 * p.duration());
        assert!(k.rate.y.abs() < 1e-15 && k.rate.z.abs() < 1e-15 && k.rate.x > 0.0);
        assert!(m.turning(m.turn_end() - 0.1) && !m.turning(m.turn_end() + 0.1));
    }
}
