//! Compensation of a log with estimated instrument errors: the inverse of
//! the error model sample by sample, the size effect's ω̇ from the plan or
//! from a rate tracker.

use nalgebra::{Matrix3, Vector3};

use crate::imu::{InstrumentErrors, RateProducts};
use crate::motion::BenchMotion;
use crate::plan::Plan;
use crate::sample::ImuSample;

/// Inverts the error model sample by sample: the increments an error-free
/// unit would have output, given estimated errors (size effect included).
///
/// **ω̇ of the size effect.** The ω̇ terms ρ·Δω need the change of the body
/// rate over each sample. The difference of measured mean rates between
/// samples would carry the gyro noise of single samples into the
/// accelerometer output, ρ̂·(n_k − n_{k−1}) per sample (1 mg per cm of one
/// offset for the MEMS unit at 400 Hz, as much as its accelerometer noise
/// per sample), the errors-in-variables problem that made
/// the error model take the plan's nominal ω̇ (docs/model.md §6b). So:
/// - with a plan ([`Compensator::with_plan`]), Δω is the change of the
///   plan's nominal body rate over the sample inside each operation, as the
///   error model takes it (`errmodel`): noise-free, and exact where the
///   bench follows the plan; between operations (the gaps, where the plan
///   says nothing) the smoothed rate below;
/// - without one, Δω is the change over the sample of a smoothed rate: a
///   critically damped α–β tracker of the compensated rate with natural
///   frequency [`RATE_SMOOTHING_HZ`] (both poles at e^(−ω_n·dt);
///   α = 1 − θ², β = (1 − θ)²). It follows a constant rate and a constant
///   ω̇ without lag, so rests and the steady parts of a turn are exact; at a
///   jump of ω̇ by Δα (the corners of a trapezoid profile) its rate lags by
///   at most Δα/(e·ω_n) and catches up (20 mrad/s for 100 °/s² at 5 Hz: a
///   velocity transient of 0.2 mm/s per cm of ρ, for about 1/ω_n = 32 ms).
///   The sample noise reaching the accelerometers drops to
///   std(Δx̂)/std(Δn) = 0.106 at 400 Hz (0.37 at 100 Hz: the bandwidth is
///   fixed in Hz; `tests/compensation_noise.rs`).
///
/// The extended terms are inverted by fixed-point iteration (each term is
/// ≲ 1e-3 of the signal, so three passes reach rounding); the time offset
/// by resampling: the accelerometer increment over (t − dt, t] is the one
/// received plus τ/dt times its change from the previous sample (first
/// order in τ; the previous sample is forgotten across a gap in the log).
#[derive(Debug, Clone)]
pub struct Compensator {
    errors: InstrumentErrors,
    inv_accel: Matrix3<f64>,
    inv_gyro: Matrix3<f64>,
    extended: bool,
    /// Previous raw accelerometer increment and its time (time offset).
    prev_dv: Option<(f64, Vector3<f64>)>,
    /// Per operation of the plan: its nominal motion, start and end
    /// (absolute, s); empty without a plan.
    motions: Vec<(BenchMotion, f64, f64)>,
    /// Index into `motions` of the last sample's operation.
    last_op: usize,
    tracker: RateTracker,
}

/// A compensation that cannot be inverted: I + diag(s) + Γ of the
/// accelerometers or gyros is singular (e.g. a scale-factor error of −1).
#[derive(Debug, thiserror::Error)]
#[error("the {triad} compensation matrix I + diag(s) + Γ is singular (smallest singular value {smallest:.3e}, largest {largest:.3e}): the estimates cannot be inverted")]
pub struct SingularCompensation {
    pub triad: &'static str,
    pub smallest: f64,
    pub largest: f64,
}

/// Natural frequency (Hz) of the rate tracker a [`Compensator`] without a
/// plan takes ω̇ from.
pub const RATE_SMOOTHING_HZ: f64 = 5.0;

/// Critically damped α–β tracker of the body rate (see [`Compensator`]).
#[derive(Debug, Clone)]
struct RateTracker {
    omega_n: f64,
    /// Rate estimate, its derivative, and the time of the last sample.
    state: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

impl RateTracker {
    /// Feeds the compensated mean rate of the sample ending at `t`; returns
    /// the change of the smoothed rate over the sample (0 for the first
    /// sample and after a gap: the tracker restarts on the measured rate).
    fn update(&mut self, rate: &Vector3<f64>, t: f64, dt: f64) -> Vector3<f64> {
        match self.state {
            Some((x, v, t_prev)) if (t - t_prev - dt).abs() < 0.5 * dt => {
                let theta = (-self.omega_n * dt).exp();
                let (alpha, beta) = (1.0 - theta * theta, (1.0 - theta) * (1.0 - theta));
                let predicted = x + v * dt;
                let e = rate - predicted;
                let x_new = predicted + e * alpha;
                self.state = Some((x_new, v + e * (beta / dt), t));
                x_new - x
            }
            _ => {
                self.state = Some((*rate, Vector3::zeros(), t));
                Vector3::zeros()
            }
        }
    }
}

impl Compensator {
    /// As [`Compensator::new`], refusing a singular (or numerically
    /// singular: reciprocal condition below 1e-9) compensation matrix.
    pub fn try_new(errors: InstrumentErrors) -> Result<Self, SingularCompensation> {
        for (triad, m) in [
            ("accelerometer", errors.accel_matrix()),
            ("gyro", errors.gyro_matrix()),
        ] {
            let sv = (Matrix3::identity() + m).singular_values();
            let (smallest, largest) = (sv.min(), sv.max());
            if smallest.is_nan() || smallest <= 1e-9 * largest {
                return Err(SingularCompensation {
                    triad,
                    smallest,
                    largest,
                });
            }
        }
        Ok(Compensator::new(errors))
    }

    pub fn new(errors: InstrumentErrors) -> Self {
        let inv = |m: Matrix3<f64>| {
            (Matrix3::identity() + m)
                .try_inverse()
                .unwrap_or_else(Matrix3::identity)
        };
        Compensator {
            inv_accel: inv(errors.accel_matrix()),
            inv_gyro: inv(errors.gyro_matrix()),
            extended: errors.has_extended(),
            errors,
            prev_dv: None,
            motions: Vec::new(),
            last_op: 0,
            tracker: RateTracker {
                omega_n: 2.0 * std::f64::consts::PI * RATE_SMOOTHING_HZ,
                state: None,
            },
        }
    }

    /// Takes ω̇ from `plan`'s nominal motion inside its operations (the
    /// plan must be timed for the log: `start_s`, or the times found by
    /// `segment`).
    pub fn with_plan(mut self, plan: &Plan) -> Self {
        self.motions = plan
            .operations
            .iter()
            .map(|o| (o.motion(&plan.site), o.start, o.end()))
            .collect();
        self
    }

    /// Δω over the sample ending at `t`: nominal inside an operation of the
    /// plan, else the tracker's (which is fed every sample, so that it is
    /// settled when a gap begins).
    fn rate_change(&mut self, rate: &Vector3<f64>, t: f64, dt: f64) -> Vector3<f64> {
        let tracked = self.tracker.update(rate, t, dt);
        let inside =
            |(_, start, end): &(BenchMotion, f64, f64)| t - dt >= *start - 1e-9 && t <= *end + 1e-9;
        // The operation of the last sample first: a log runs through them
        // in order, so the search is rarely needed.
        if !self.motions.get(self.last_op).is_some_and(inside) {
            if let Some(k) = self.motions.iter().position(inside) {
                self.last_op = k;
            } else {
                return tracked;
            }
        }
        let (m, start, _) = &self.motions[self.last_op];
        m.rate_change(t - start - dt, t - start)
    }

    pub fn apply(&mut self, s: &ImuSample) -> ImuSample {
        if self.extended {
            return self.apply_extended(s);
        }
        let dtheta = self.inv_gyro * (s.dtheta - self.errors.gyro_bias() * s.dt);
        let rate = dtheta / s.dt;
        let d_rate = self.rate_change(&rate, s.t, s.dt);
        let quad = RateProducts {
            xy: dtheta.x * dtheta.y / s.dt,
            xz: dtheta.x * dtheta.z / s.dt,
            yz: dtheta.y * dtheta.z / s.dt,
        };
        let dv = self.inv_accel
            * (s.dv - self.errors.accel_bias() * s.dt - self.errors.size_effect(&quad, &d_rate));
        ImuSample {
            t: s.t,
            dt: s.dt,
            dtheta,
            dv,
        }
    }

    /// [`Compensator::apply`] with the extended terms.
    fn apply_extended(&mut self, s: &ImuSample) -> ImuSample {
        let e = &self.errors;
        let dt = s.dt;
        // Undo the time offset on the raw accelerometer increment.
        let tau = e.time_offset();
        let raw_dv = match self.prev_dv {
            Some((t, prev)) if (s.t - t - dt).abs() < 0.5 * dt => s.dv + (s.dv - prev) * (tau / dt),
            _ => s.dv,
        };
        self.prev_dv = Some((s.t, s.dv));
        let (k2, asa, asg, gs) = (
            e.accel_quadratic(),
            e.accel_asymmetry(),
            e.gyro_asymmetry(),
            e.gyro_g_sensitivity(),
        );
        let fixed_dv = raw_dv - e.accel_bias() * dt;
        let fixed_dtheta = s.dtheta - e.gyro_bias() * dt;
        let mut dv = self.inv_accel * fixed_dv;
        let mut dtheta = self.inv_gyro * fixed_dtheta;
        // ω̇ from the rate before the passes: a part in 1e3 of it is below
        // what the tracker (or the plan) resolves.
        let d_rate = self.rate_change(&(dtheta / dt), s.t, dt);
        let e = &self.errors;
        for _ in 0..3 {
            dtheta = self.inv_gyro * (fixed_dtheta - asg.component_mul(&dtheta.abs()) - gs * dv);
            let quad = RateProducts {
                xy: dtheta.x * dtheta.y / dt,
                xz: dtheta.x * dtheta.z / dt,
                yz: dtheta.y * dtheta.z / dt,
            };
            dv = self.inv_accel
                * (fixed_dv
                    - e.size_effect(&quad, &d_rate)
                    - k2.component_mul(&dv.component_mul(&dv)) / dt
                    - asa.component_mul(&dv.abs()));
        }
        ImuSample {
            t: s.t,
            dt,
            dtheta,
            dv,
        }
    }
}
