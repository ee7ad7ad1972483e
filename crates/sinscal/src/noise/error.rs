//! What is wrong with the input of a noise analysis.

use crate::io::LogError;

/// What is wrong with the input of a noise analysis.
#[derive(Debug, thiserror::Error)]
pub enum NoiseError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("{source_name}: {what} has {samples} samples ({duration_s:.1} s): expected at least {needed} samples for {clusters} octave-spaced cluster times with {min_clusters} clusters each at the longest")]
    TooShort {
        source_name: String,
        what: String,
        samples: usize,
        duration_s: f64,
        needed: usize,
        clusters: usize,
        min_clusters: usize,
    },
    #[error("{source_name}: {segment}: non-uniform time base at t = {t} s: interval {interval_s} s, expected {expected_s} s (within 1 %); a log with gaps or jitter must be split into uniform segments")]
    NonUniform {
        source_name: String,
        segment: String,
        t: f64,
        interval_s: f64,
        expected_s: f64,
    },
    #[error("{source_name}: {segment}: motion at t = {t:.3} s: gyro {axis} rate {rate_rad_s:.3e} rad/s away from the segment's median, far above the noise ({noise_rad_s:.3e} rad/s): expected the unit at rest")]
    Motion {
        source_name: String,
        segment: String,
        t: f64,
        axis: char,
        rate_rad_s: f64,
        noise_rad_s: f64,
    },
    #[error("{source_name}: {segment}: mean specific force {f_m_s2:.4} m/s^2, expected about 9.81 m/s^2 at rest: the velocity increments are not in m/s (g·s, mm/s, cm/s?) or the unit was not at rest")]
    Units {
        source_name: String,
        segment: String,
        f_m_s2: f64,
    },
    #[error("{source_name}: no samples inside the segments ({segments}): do the segment times match the log's time base?")]
    NoSegmentData {
        source_name: String,
        segments: String,
    },
}
