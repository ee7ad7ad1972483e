//! What a comparison returns: each run's errors per τ, and the rows of
//! RMS error and σ of both algorithms as fractions of the prior σ.

use super::{NominalCheck, StudyModel};
use crate::filter::Posterior;
use crate::imu::{Param, ParamVector, N_PARAMS};
use crate::original::{OriginalEstimate, Selection};

/// The estimates of one run for every τ window.
#[derive(Debug, Clone)]
pub struct WindowResults {
    pub kf: Vec<Posterior>,
    pub original: Vec<OriginalEstimate>,
}

/// Errors of one run, SI, per τ (ascending).
#[derive(Debug, Clone, PartialEq)]
pub struct RunErrors {
    pub seed: u64,
    /// Filter estimate − truth.
    pub kf_error: Vec<ParamVector>,
    /// Filter σ.
    pub kf_sigma: Vec<ParamVector>,
    /// Original estimate − truth (the fitted parameters; zero estimate,
    /// i.e. −truth, for the others).
    pub original_error: Vec<ParamVector>,
}

/// One row of the comparison: relative values are fractions of the prior σ.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub tau: f64,
    pub param: Param,
    pub kf_rms_rel: f64,
    pub kf_sigma_rel: f64,
    /// None where the original does not estimate the parameter.
    pub original_rms_rel: Option<f64>,
}

/// A combination that the original determines only as a whole (its
/// estimate of `param` stands for `param + Σ c·other`), with the RMS error
/// of both algorithms for that combination, relative to `param`'s prior σ.
#[derive(Debug, Clone, PartialEq)]
pub struct CombinationRow {
    pub tau: f64,
    pub name: String,
    pub kf_rms_rel: f64,
    pub original_rms_rel: f64,
}

/// The comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    pub taus: Vec<f64>,
    pub runs: usize,
    pub seed: u64,
    pub plan_name: String,
    pub unit_name: String,
    /// The model the filter took (a nominal request may have fallen back).
    pub model: StudyModel,
    /// The nominal model's self-check, when it was taken.
    pub nominal_check: Option<NominalCheck>,
    pub prior_sigma: ParamVector,
    pub selection: Selection,
    /// τ-major, parameters in state order.
    pub rows: Vec<Row>,
    pub combinations: Vec<CombinationRow>,
    pub per_run: Vec<RunErrors>,
}

impl StudyResult {
    pub fn row(&self, tau_index: usize, p: Param) -> &Row {
        &self.rows[tau_index * N_PARAMS + p.index()]
    }
}
