//! The bench description as written in TOML (serde): what turns, how fast,
//! which mountings exist, and the durations, before any check.

use serde::{Deserialize, Serialize};

use crate::plan::SiteFile;

/// The bench description as written in TOML; every section defaults to
/// today's bench (the one the default plan assumes).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub site: SiteFile,
    #[serde(default)]
    pub log: LogFile,
    #[serde(default)]
    pub axes: AxesFile,
    #[serde(default)]
    pub mounting: MountingFile,
    #[serde(default)]
    pub timing: TimingFile,
}

/// Recording: as the plan's `[bench]` section without the gap.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LogFile {
    pub sample_rate_hz: f64,
    pub output_rate_hz: f64,
    pub vibration_sigma_m_s: f64,
}

impl Default for LogFile {
    fn default() -> Self {
        LogFile {
            sample_rate_hz: 400.0,
            output_rate_hz: 10.0,
            vibration_sigma_m_s: 1e-4,
        }
    }
}

/// Which axes turn and how fast.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AxesFile {
    /// Bench axes fixed in ENU that can turn: any of `E`, `N`, `U`.
    pub bench: Vec<String>,
    /// Unit body axes that can turn (`x`, `y`, `z`); not expressible in the
    /// plan format, so it must stay empty.
    #[serde(default)]
    pub body: Vec<String>,
    pub max_rate_deg_s: f64,
    pub max_accel_deg_s2: f64,
    /// Turn angles the designer may use (deg, non-zero, |angle| ≤ 360).
    pub angles_deg: Vec<f64>,
}

impl Default for AxesFile {
    fn default() -> Self {
        AxesFile {
            bench: vec!["U".into(), "E".into(), "N".into()],
            body: Vec::new(),
            max_rate_deg_s: 30.0,
            max_accel_deg_s2: 100.0,
            angles_deg: vec![90.0, 135.0, 180.0],
        }
    }
}

/// Which mountings exist.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MountingFile {
    /// Unit axes that can point up: `+x`, `-x`, `+y`, `-y`, `+z`, `-z`.
    pub up: Vec<String>,
    /// Nav axes a tilt may be about (`E`, `N`); empty: no tilts.
    pub tilt_axes: Vec<String>,
    /// Largest tilt (deg, < 90) and the step of the allowed tilts (deg).
    pub tilt_max_deg: f64,
    pub tilt_step_deg: f64,
}

impl Default for MountingFile {
    fn default() -> Self {
        MountingFile {
            up: vec!["+z".into(), "+x".into(), "+y".into()],
            tilt_axes: vec!["E".into(), "N".into()],
            tilt_max_deg: 45.0,
            tilt_step_deg: 45.0,
        }
    }
}

/// Durations (s).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimingFile {
    /// Between operations on the same mounting (the bench turns back).
    pub gap_s: f64,
    /// Between operations when the unit is remounted (by hand).
    pub remount_s: f64,
    pub align_min_s: f64,
    pub align_max_s: f64,
    pub rest_min_s: f64,
    pub rest_max_s: f64,
}

impl Default for TimingFile {
    fn default() -> Self {
        TimingFile {
            gap_s: 60.0,
            remount_s: 60.0,
            align_min_s: 60.0,
            align_max_s: 600.0,
            rest_min_s: 30.0,
            rest_max_s: 600.0,
        }
    }
}
