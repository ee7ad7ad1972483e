//! The unit's output: one IMU sample (increments over one interval), the
//! physical bounds a sample must respect, and the error of a stream of
//! samples. At the bottom of the data flow: the simulator makes samples,
//! the log readers ([`crate::io`]) parse and check them, the navigator
//! consumes them.

use nalgebra::Vector3;

use crate::earth::WGS84_OMEGA;
use crate::plan::Plan;

/// One IMU sample: increments over (t − dt, t].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// End of the interval (s).
    pub t: f64,
    /// Interval length (s).
    pub dt: f64,
    /// Δθ = ∫ω̃ dt, body axes (rad).
    pub dtheta: Vector3<f64>,
    /// Δv = ∫f̃ dt, body axes (m/s).
    pub dv: Vector3<f64>,
}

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
    pub fn for_unit(plan: &Plan, unit: &crate::imu::UnitSpec, dt: f64) -> SampleBounds {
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

/// What is wrong with a log file; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{path}: cannot read: {err}")]
    Io { path: String, err: std::io::Error },
    #[error(
        "{path}: line 1: header is '{found}', expected '{expected}' (optionally followed by ',dt'); a CSV in another layout needs a log description with its column map ({path}.toml)"
    )]
    Header {
        path: String,
        found: String,
        expected: String,
    },
    #[error("{path}: line {line}: {found} columns, expected {expected} (as in the header)")]
    ColumnCount {
        path: String,
        line: u64,
        found: usize,
        expected: usize,
    },
    #[error("{path}: line {line}, column '{column}': '{value}' {message}")]
    Cell {
        path: String,
        line: u64,
        column: String,
        value: String,
        message: String,
    },
    #[error("{path}: line {line}, column 't': time {t} does not increase: expected a time after the previous sample's {prev}")]
    NonIncreasing {
        path: String,
        line: u64,
        t: f64,
        prev: f64,
    },
    #[error("{path}: the log has no samples (expected at least one line after the header)")]
    Empty { path: String },
    #[error("{path}: line {line}, the last, does not end with a newline: the file looks cut off, so its last value '{value}' may be incomplete (expected every line, the last one included, to end with a newline)")]
    CutOff {
        path: String,
        line: u64,
        value: String,
    },
    #[error("{path}: line {line}: {what}: not a CSV log (expected the header 't,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z') nor a binary log (expected the magic SINSLOG1)")]
    NotText {
        path: String,
        line: u64,
        what: String,
    },
    #[error(transparent)]
    OutOfRange(Box<OutOfRange>),
    #[error(transparent)]
    RateTooLow(Box<RateTooLow>),
    /// A log description, or a log read through one (column map, units).
    #[error(transparent)]
    Spec(Box<crate::io::spec::LogSpecError>),
    #[error("{path}: standard input can be read only once, and a second pass over the log was asked for: save the log to a file")]
    Reread { path: String },
}

/// A sample beyond the sensor range (boxed in [`LogError`] to keep it small).
#[derive(Debug, thiserror::Error)]
#[error("{path}: {place}: {quantity} = {value:.4e} {unit} is beyond the sensor range of {limit:.4e} {unit} implied by {basis}: a spike or a corrupt sample")]
pub struct OutOfRange {
    pub path: String,
    /// `line N` (CSV) or `record N` (binary).
    pub place: String,
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
    pub unit: &'static str,
    pub basis: String,
}

/// A log sampled too slowly for the plan (boxed in [`LogError`]).
#[derive(Debug, thiserror::Error)]
#[error("{path}: sample rate {rate_hz:.4} Hz (interval {interval_s:.6} s, {source_of}) is below {min_hz:.1} Hz, the lowest at which the plan's turns are resolved: {why}")]
pub struct RateTooLow {
    pub path: String,
    pub rate_hz: f64,
    pub interval_s: f64,
    pub source_of: String,
    pub min_hz: f64,
    pub why: String,
}
