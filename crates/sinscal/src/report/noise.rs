//! The figures of `sinscal noise`: the report's Allan plots
//! ([`super::allan`]) of a noise analysis, one log–log panel per sensor
//! group with each axis's Allan deviation, its 95 % interval and the
//! fitted model.

use super::allan::{allan_plots, AllanOutcome, AllanSection};
use crate::noise::{adequacy, NoiseReport};

/// `(file name, SVG)` of the gyro and accelerometer plots:
/// `allan-gyro.svg`, `allan-accel.svg`.
pub fn allan_figures(report: &NoiseReport) -> Vec<(String, String)> {
    // The report's renderer, without a prior to draw against.
    let section = AllanSection {
        source: String::new(),
        prior_arw: 0.0,
        prior_vrw: 0.0,
        outcome: AllanOutcome::Shown {
            report: report.clone(),
            adequacy: adequacy(report),
        },
    };
    allan_plots(&section)
        .into_iter()
        .map(|p| {
            let stem = p.id.strip_prefix("plot-").unwrap_or(&p.id).to_string();
            (format!("{stem}.svg"), p.svg)
        })
        .collect()
}
