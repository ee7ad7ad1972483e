//! A unit's statistical description: `UnitSpec`, its alignment mode,
//! sensor range and noise terms.

use super::param::{ParamVector, TermSet};
use crate::units::Dimension;

/// How the unit finds its initial attitude in each operation (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlignmentMode {
    /// Analytic TRIAD from averaged increments (gyrocompassing).
    SelfAlign,
    /// Levelling from the accelerometers, heading from the bench's known
    /// orientation (for gyros that cannot gyrocompass).
    BenchHeading,
}

named_choices!(
    AlignmentMode,
    "\"self-align\" or \"bench-heading\"",
    [SelfAlign => "self-align", BenchHeading => "bench-heading"]
);

/// A unit's statistical description: prior σ of each parameter, sensor noise,
/// alignment mode. All SI.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitSpec {
    pub name: String,
    pub prior_sigma: ParamVector,
    /// Velocity random walk (m/s/√s).
    pub vrw: f64,
    /// Angle random walk (rad/√s).
    pub arw: f64,
    pub alignment: AlignmentMode,
    /// σ of the bench's known heading, used in bench-heading alignment (rad).
    pub bench_heading_sigma: f64,
    /// Whether the simulator adds noise (sensor noise and base vibration).
    pub noise: bool,
    /// Noise beyond white (bias instability, bias random walk,
    /// quantization); all zero (off) unless a unit file sets them.
    pub noise_terms: NoiseTerms,
    /// Fixed true parameter values; drawn from the prior when absent.
    pub truth: Option<ParamVector>,
    /// The sensors' stated measurement range (unit file `[range]`); the
    /// log checks use it instead of the range the plan implies.
    pub range: SensorRange,
    /// Which terms the model has (the 27 unless a preset or the unit file
    /// selects more).
    pub terms: TermSet,
}

/// Measurement range of the sensors, per axis, SI; `None`: not stated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorRange {
    /// Largest |ω| a gyro axis measures (rad/s).
    pub gyro_rate_rad_s: Option<f64>,
    /// Largest |f| an accelerometer axis measures (m/s²).
    pub accel_m_s2: Option<f64>,
}

/// Sensor noise beyond the white VRW/ARW, per sensor group, SI, the same on
/// the three axes; 0 switches a term off. The coefficients are those of the
/// IEEE Std 952-1997 (Annex C) Allan-variance model, so a value fitted by
/// [`crate::noise`] reproduces its Allan curve in the simulator:
/// σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)B² + K²τ/3 (Q quantization, N white,
/// B bias instability, K bias random walk). How [`crate::sim`] realises each
/// term is documented there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseTerms {
    /// Gyro bias instability B (rad/s).
    pub gyro_bias_instability: f64,
    /// Accelerometer bias instability B (m/s²).
    pub accel_bias_instability: f64,
    /// Gyro bias random walk ("rate random walk") K (rad/s/√s).
    pub gyro_bias_random_walk: f64,
    /// Accelerometer bias random walk K (m/s²/√s).
    pub accel_bias_random_walk: f64,
    /// Gyro quantization Q (rad); the output step is √12·Q.
    pub gyro_quantization: f64,
    /// Accelerometer quantization Q (m/s); the output step is √12·Q.
    pub accel_quantization: f64,
}

impl NoiseTerms {
    /// Unit-file keys of the `[noise]` table, in field order.
    pub const FIELDS: [&'static str; 6] = [
        "gyro_bias_instability",
        "accel_bias_instability",
        "gyro_bias_random_walk",
        "accel_bias_random_walk",
        "gyro_quantization",
        "accel_quantization",
    ];

    /// The field of a unit-file key and its dimension.
    pub fn field(&mut self, key: &str) -> Option<(&mut f64, Dimension)> {
        Some(match key {
            "gyro_bias_instability" => (&mut self.gyro_bias_instability, Dimension::AngularRate),
            "accel_bias_instability" => (&mut self.accel_bias_instability, Dimension::Acceleration),
            "gyro_bias_random_walk" => (&mut self.gyro_bias_random_walk, Dimension::RateRandomWalk),
            "accel_bias_random_walk" => {
                (&mut self.accel_bias_random_walk, Dimension::AccelRandomWalk)
            }
            "gyro_quantization" => (&mut self.gyro_quantization, Dimension::Angle),
            "accel_quantization" => (&mut self.accel_quantization, Dimension::Velocity),
            _ => return None,
        })
    }

    /// Whether any term is on.
    pub fn any(&self) -> bool {
        *self != NoiseTerms::default()
    }
}
