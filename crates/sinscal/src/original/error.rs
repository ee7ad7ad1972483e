//! The error of a baseline estimation.

use crate::calibration::CalibrationError;
use crate::nav::NavError;

/// What is wrong with a baseline estimation.
#[derive(Debug, thiserror::Error)]
pub enum OriginalError {
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error("operation {op}: only {records} velocity outputs after the turn in window {window}; a line fit needs at least 3")]
    ShortWindow {
        op: usize,
        window: usize,
        records: usize,
    },
    #[error("operation {op}: no alignment was seen (the navigation did not start)")]
    NoAlignment { op: usize },
    #[error("the slope equations do not determine the chosen parameters ({params}): least squares is singular")]
    Singular { params: String },
    #[error("unit '{unit}' has {n} parameters: the original algorithm is the article's 27-parameter method and refuses extended terms (use the telescopic filter, or a unit without them)")]
    ExtendedTerms { unit: String, n: usize },
    #[error("plan '{plan}': operation {op} ('{name}') has {turns} turns; the original algorithm fits one line to the velocity after an operation's single turn, and its short-time model has no formulas for the turns before the last one (their slopes would be read as errors of the last): use the telescopic filter (the default algorithm), or a plan with one turn per operation")]
    SeveralTurns {
        plan: String,
        op: usize,
        name: String,
        turns: usize,
    },
    #[error("plan '{plan}': the slopes of its {slopes} equations determine none of the 27 parameters on their own ({fitted} fitted, each only in combination with parameters left out); the original algorithm has nothing to estimate on this plan: use the telescopic filter (the default algorithm)")]
    NothingEstimated {
        plan: String,
        slopes: usize,
        fitted: usize,
    },
}
