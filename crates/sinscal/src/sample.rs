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
        for op in &plan.operations {
            if op.profile.angle != 0.0 {
                w = w.max(op.profile.coast_rate);
                a = a.max(op.profile.accel);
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
            basis: format!(
                "the plan's turns (up to {:.1}°/s, {:.0}°/s²), gravity and {k} σ of noise",
                w.to_degrees(),
                a.to_degrees()
            ),
        }
    }

    /// Which bound a sample breaks: (quantity, value, limit, unit).
    pub fn violation(&self, s: &ImuSample) -> Option<(&'static str, f64, f64, &'static str)> {
        // The common case in squares, without a root or a division.
        let (w, f) = (
            self.max_rate_rad_s * s.dt,
            self.max_specific_force_m_s2 * s.dt,
        );
        if s.dtheta.norm_squared() <= w * w && s.dv.norm_squared() <= f * f {
            return None;
        }
        let rate = s.dtheta.norm() / s.dt;
        if rate.is_nan() || rate > self.max_rate_rad_s {
            return Some((
                "angular rate |dtheta|/dt",
                rate,
                self.max_rate_rad_s,
                "rad/s",
            ));
        }
        let force = s.dv.norm() / s.dt;
        if force.is_nan() || force > self.max_specific_force_m_s2 {
            return Some((
                "specific force |dv|/dt",
                force,
                self.max_specific_force_m_s2,
                "m/s²",
            ));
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
