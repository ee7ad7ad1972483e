//! The plan file's form (TOML through serde): its tables and fields as
//! written, before any check.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    #[serde(default)]
    pub name: Option<String>,
    /// The unit's reference point lies on every turn axis (the bench's
    /// axes meet there): velocity is then measured during the turns too.
    /// Default true (a plan that does not say otherwise assumes it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_on_axes: Option<bool>,
    #[serde(default)]
    pub site: SiteFile,
    #[serde(default)]
    pub bench: RecordingFile,
    #[serde(default)]
    pub defaults: DefaultsFile,
    #[serde(rename = "operation")]
    pub operations: Vec<OperationFile>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SiteFile {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub height_m: f64,
    /// Measured site gravity (m/s²); normal gravity when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<f64>,
    /// σ of the site gravity value (m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_sigma_m_s2: Option<f64>,
}

impl Default for SiteFile {
    fn default() -> Self {
        SiteFile {
            lat_deg: 55.75,
            lon_deg: 37.6,
            height_m: 200.0,
            gravity_m_s2: None,
            gravity_sigma_m_s2: None,
        }
    }
}

/// The plan's `[bench]` table: how the bench records the unit (rates, the
/// gap between operations, the base's vibration), not how it turns.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordingFile {
    /// IMU sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Navigation output rate (Hz).
    pub output_rate_hz: f64,
    /// Time between operations (re-orientation), s.
    pub gap_s: f64,
    /// White base-vibration velocity σ seen at the output rate (m/s).
    pub vibration_sigma_m_s: f64,
}

impl Default for RecordingFile {
    fn default() -> Self {
        RecordingFile {
            sample_rate_hz: 400.0,
            output_rate_hz: 10.0,
            gap_s: 60.0,
            vibration_sigma_m_s: 1e-4,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DefaultsFile {
    pub align_s: f64,
    pub nav_s: f64,
    pub rate_deg_s: f64,
    pub accel_deg_s2: f64,
}

impl Default for DefaultsFile {
    fn default() -> Self {
        DefaultsFile {
            align_s: 300.0,
            nav_s: 120.0,
            rate_deg_s: 30.0,
            accel_deg_s2: 100.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperationFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Which body axis points East, North, Up, e.g. `"E=+x N=+y U=+z"`
    /// (empty when `attitude` gives the initial attitude instead).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub orientation: String,
    /// Initial attitude as Euler angles (docs/formats.md), instead of
    /// `orientation`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude: Option<AttitudeFile>,
    /// Tilts applied after the orientation, about nav axes: `"N-45"` or
    /// `"N-45 E+30"` (left to right).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub align_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pre_s: Option<f64>,
    /// The one turn of the one-step form (with `nav_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<TurnFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nav_s: Option<f64>,
    /// The steps of the general form: each a turn and the rest after it.
    #[serde(default, rename = "step", skip_serializing_if = "Option::is_none")]
    pub steps: Option<Vec<StepFile>>,
    /// Absolute alignment start in the log's time base (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
}

/// Euler angles of the initial attitude (deg): yaw ψ about Up, then pitch θ
/// about the turned x, then roll γ about the twice-turned y, i.e.
/// C_b^n = R_U(ψ)·R_E(θ)·R_N(γ) (active right-handed rotations about the
/// ENU axes; all zero: body x East, y North, z Up; ψ = 90° turns body y
/// from North to West).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct AttitudeFile {
    #[serde(default)]
    pub pitch_deg: f64,
    #[serde(default)]
    pub roll_deg: f64,
    #[serde(default)]
    pub yaw_deg: f64,
}

impl AttitudeFile {
    /// C_b^n of these angles.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.roll_deg.to_radians())
    }
}

/// One step of an operation: a turn, then a rest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StepFile {
    pub turn: TurnFile,
    /// Rest after the turn (s); `defaults.nav_s` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_s: Option<f64>,
}

/// A turn axis: a name (`E`, `N`, `U` bench axes; `x`, `y`, `z` body axes;
/// optionally signed) or a unit vector with its `frame`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum AxisFile {
    Name(String),
    Vector([f64; 3]),
}

impl From<&str> for AxisFile {
    fn from(s: &str) -> Self {
        AxisFile::Name(s.to_string())
    }
}

impl From<String> for AxisFile {
    fn from(s: String) -> Self {
        AxisFile::Name(s)
    }
}

impl std::fmt::Display for AxisFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisFile::Name(s) => f.write_str(s),
            AxisFile::Vector(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TurnFile {
    /// `E`, `N`, `U` (bench axes fixed in ENU) or `x`, `y`, `z` (the unit's
    /// body axes), optionally signed (`-N`, `+y`); or a unit vector.
    pub axis: AxisFile,
    /// `enu` or `body`: the frame of a vector axis (a named axis implies it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    pub angle_deg: f64,
    /// `trapezoid` (default) or `smooth` (raised-cosine acceleration).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_deg_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_deg_s2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

impl OperationFile {
    /// Sets the rest after the last turn (`nav_s`, or the last step's
    /// `rest_s`).
    pub fn set_nav_s(&mut self, rest_s: f64) {
        match self.steps.as_mut().and_then(|s| s.last_mut()) {
            Some(last) => last.rest_s = Some(rest_s),
            None => self.nav_s = Some(rest_s),
        }
    }

    /// The rests after the turns as written (None: the default).
    pub fn rests(&self) -> Vec<Option<f64>> {
        match &self.steps {
            Some(steps) => steps.iter().map(|s| s.rest_s).collect(),
            None => vec![self.nav_s],
        }
    }

    /// Sets the rest after turn `j` (from 0).
    pub fn set_rest(&mut self, j: usize, rest_s: f64) {
        match self.steps.as_mut() {
            Some(steps) => {
                if let Some(st) = steps.get_mut(j) {
                    st.rest_s = Some(rest_s);
                }
            }
            None if j == 0 => self.nav_s = Some(rest_s),
            None => {}
        }
    }
}
