//! What an analysis takes (segments, options) and gives (per-sensor Allan
//! deviations and fits, the analysed segments).

use super::fit::{NoiseFit, Term};
use super::sensor::SensorKind;

/// A time interval of the log to analyse (absolute times of the log).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub name: String,
    pub start: f64,
    pub end: f64,
}

/// Options of an analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseOptions {
    /// Cluster times per octave (1 = octave spacing).
    pub per_octave: usize,
    /// The longest τ has at least this many non-overlapping clusters.
    pub min_clusters: usize,
    /// Fewest cluster times an analysis accepts.
    pub min_taus: usize,
    /// Nominal sample interval (s); the log's first interval when `None`.
    pub nominal_dt: Option<f64>,
    /// Time trimmed at both ends of each segment (s): turn transients.
    pub margin_s: f64,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        NoiseOptions {
            per_octave: 1,
            min_clusters: 4,
            min_taus: 6,
            nominal_dt: None,
            margin_s: 0.0,
        }
    }
}

/// One sensor's result. `adev_lo`/`adev_hi` is the 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorResult {
    pub name: &'static str,
    pub kind: SensorKind,
    pub tau: Vec<f64>,
    pub adev: Vec<f64>,
    pub adev_lo: Vec<f64>,
    pub adev_hi: Vec<f64>,
    /// EDF used for each interval, and the term whose noise type gave it.
    pub edf: Vec<f64>,
    pub edf_term: Vec<Term>,
    pub fit: Option<NoiseFit>,
}

/// One analysed segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentInfo {
    pub name: String,
    pub start: f64,
    pub end: f64,
    pub samples: usize,
    /// The mean specific force's direction in body axes: "up" at rest.
    pub up_body: [f64; 3],
}

/// The result of an analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseReport {
    pub tau0: f64,
    pub samples: usize,
    pub segments: Vec<SegmentInfo>,
    pub sensors: Vec<SensorResult>,
    /// Findings that do not stop the analysis (e.g. implausible gyro rates).
    pub warnings: Vec<String>,
}
