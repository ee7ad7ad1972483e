//! The physical bounds a sample of a bench calibration must respect: the
//! sensor range the plan implies, or the unit's stated range.

use crate::earth::WGS84_OMEGA;
use crate::imu::UnitSpec;
use nalgebra::Vector3;

use crate::plan::Plan;
use crate::sample::ImuSample;

/// The largest mean angular rate |Δθ|/dt and specific force |Δv|/dt a
/// sample of a bench calibration can show: anything beyond is a spike, a
/// corrupt record or a unit mistake, never a measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleBounds {
    pub max_rate_rad_s: f64,
    pub max_specific_force_m_s2: f64,
    /// Whether each bound holds per axis (a stated sensor range) rather
    /// than for the vector's norm (the range the plan implies).
    pub rate_per_axis: bool,
    pub force_per_axis: bool,
    /// How the bounds were obtained, for messages.
    pub basis: String,
}

/// Noise multiple in [`SampleBounds::for_plan`]: a sample of white noise
/// exceeds 20 σ with probability ~1e-88, never in any log.
pub const BOUND_NOISE_SIGMAS: f64 = 20.0;

impl SampleBounds {
    /// The sensor range the plan implies, for a unit with velocity and
    /// angle random walks `vrw` (m/s/√s) and `arw` (rad/√s):
    ///
    /// - rate: 1.1·ω_peak + Ω + 20·σ_ω, with ω_peak the fastest turn of the
    ///   plan, 10 % for scale-factor and misalignment errors far beyond any
    ///   prior, Ω the Earth rate and σ_ω = arw/√dt the rate noise of one
    ///   sample;
    /// - specific force: 1.1·g + (ω_peak² + α_peak)·0.1 m + 20·σ_f +
    ///   vibration, with α_peak the largest bench acceleration acting on a
    ///   lever arm of up to 10 cm (proof-mass offsets are ~1 cm), σ_f =
    ///   vrw/√dt, and the base vibration's acceleration
    ///   20·2·σ_vib·f_out (velocity σ_vib interpolated between knots at the
    ///   output rate f_out).
    ///
    /// `dt` is the sample interval (s).
    pub fn for_plan(plan: &Plan, vrw: f64, arw: f64, dt: f64) -> SampleBounds {
        let (mut w, mut a) = (0.0f64, 0.0f64);
        for step in plan.operations.iter().flat_map(|o| &o.steps) {
            if step.profile.angle != 0.0 {
                w = w.max(step.profile.coast_rate);
                a = a.max(step.profile.accel);
            }
        }
        let k = BOUND_NOISE_SIGMAS;
        let dt = dt.max(1e-9);
        let max_rate = 1.1 * w + WGS84_OMEGA + k * arw / dt.sqrt();
        let vib = k * 2.0 * plan.vibration_sigma * plan.output_rate_hz;
        let max_force = 1.1 * plan.gravity + (w * w + a) * 0.1 + k * vrw / dt.sqrt() + vib;
        SampleBounds {
            max_rate_rad_s: max_rate,
            max_specific_force_m_s2: max_force,
            rate_per_axis: false,
            force_per_axis: false,
            basis: format!(
                "the plan's turns (up to {:.1}°/s, {:.0}°/s²), gravity and {k} σ of noise",
                w.to_degrees(),
                a.to_degrees()
            ),
        }
    }

    /// [`SampleBounds::for_plan`] with the unit's stated sensor range,
    /// where it gives one, in place of the implied bound (per axis: a
    /// sensor cannot output more than its range on any axis).
    pub fn for_unit(plan: &Plan, unit: &UnitSpec, dt: f64) -> SampleBounds {
        let mut b = SampleBounds::for_plan(plan, unit.vrw, unit.arw, dt);
        let mut stated = Vec::new();
        if let Some(r) = unit.range.gyro_rate_rad_s {
            b.max_rate_rad_s = r;
            b.rate_per_axis = true;
            stated.push(format!("gyro range {:.3}°/s", r.to_degrees()));
        }
        if let Some(r) = unit.range.accel_m_s2 {
            b.max_specific_force_m_s2 = r;
            b.force_per_axis = true;
            stated.push(format!("accelerometer range {r:.3} m/s²"));
        }
        if !stated.is_empty() {
            b.basis = format!(
                "the unit's {} (per axis), else {}",
                stated.join(", "),
                b.basis
            );
        }
        b
    }

    /// Which bound a sample breaks: (quantity, value, limit, unit).
    pub fn violation(&self, s: &ImuSample) -> Option<(&'static str, f64, f64, &'static str)> {
        let size = |v: &Vector3<f64>, per_axis: bool| {
            if per_axis {
                v.amax()
            } else {
                v.norm()
            }
        };
        // The common case of the norms in squares, without a root or a
        // division.
        if !self.rate_per_axis && !self.force_per_axis {
            let (w, f) = (
                self.max_rate_rad_s * s.dt,
                self.max_specific_force_m_s2 * s.dt,
            );
            if s.dtheta.norm_squared() <= w * w && s.dv.norm_squared() <= f * f {
                return None;
            }
        }
        let rate = size(&s.dtheta, self.rate_per_axis) / s.dt;
        if s.dtheta.iter().any(|x| x.is_nan()) || rate.is_nan() || rate > self.max_rate_rad_s {
            let what = if self.rate_per_axis {
                "angular rate |dtheta_i|/dt on an axis"
            } else {
                "angular rate |dtheta|/dt"
            };
            return Some((what, rate, self.max_rate_rad_s, "rad/s"));
        }
        let force = size(&s.dv, self.force_per_axis) / s.dt;
        if s.dv.iter().any(|x| x.is_nan()) || force.is_nan() || force > self.max_specific_force_m_s2
        {
            let what = if self.force_per_axis {
                "specific force |dv_i|/dt on an axis"
            } else {
                "specific force |dv|/dt"
            };
            return Some((what, force, self.max_specific_force_m_s2, "m/s²"));
        }
        None
    }
}
