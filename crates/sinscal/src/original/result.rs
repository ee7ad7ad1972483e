//! The result of the original algorithm and its calibration file.

use crate::calibration::file::{Algorithm, CalibrationFile, ParameterEstimate};
use crate::imu::{Param, UnitSpec};
use crate::plan::Plan;

use super::least_squares::OriginalEstimate;
use super::selection::Selection;
use super::slopes::OperationSlopes;

/// Result of [`calibrate_original`](super::calibrate_original).
#[derive(Debug, Clone, PartialEq)]
pub struct OriginalResult {
    pub selection: Selection,
    /// The least squares over the fitted columns.
    pub estimate: OriginalEstimate,
    pub operations: Vec<OperationSlopes>,
}

impl OriginalResult {
    /// (estimate, σ) of a parameter the algorithm estimates on its own
    /// (SI); None for the others.
    pub fn parameter(&self, p: Param) -> Option<(f64, f64)> {
        if !self.selection.contains(p) {
            return None;
        }
        Some((self.estimate.estimate[p.index()], self.estimate.sigma(p)?))
    }

    /// The file of an original-algorithm calibration: the parameters it
    /// does not estimate carry `estimated: false`, estimate 0, prior σ.
    pub fn to_file(&self, plan: &Plan, unit: &UnitSpec, log: &str) -> CalibrationFile {
        let parameters = Param::BASE
            .iter()
            .map(|p| {
                let prior = unit.prior_sigma[p.index()];
                let (estimate, sigma, estimated) = match self.parameter(*p) {
                    Some((e, s)) => (e, s, true),
                    None => (0.0, prior, false),
                };
                ParameterEstimate {
                    name: p.name().into(),
                    unit: p.unit().into(),
                    estimate,
                    sigma: Some(sigma),
                    prior_sigma: Some(prior),
                    estimated,
                }
            })
            .collect();
        let mut f = CalibrationFile::new(Algorithm::Original, parameters, plan, log);
        f.estimated = Some(
            self.selection
                .params
                .iter()
                .map(|p| p.name().to_string())
                .collect(),
        );
        f
    }
}
