//! The errors of the navigation stage: the log's gaps and missing data, and
//! an alignment whose specific force is far from g.

use crate::io::LogError;

/// Errors of the navigation stage.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("operation {op}: the log has no samples for it (expected {start:.3} s to {end:.3} s)")]
    MissingOperation { op: usize, start: f64, end: f64 },
    #[error("operation {op}: the log covers only {covered:.3} s of its {expected:.3} s (ends at {last:.3} s)")]
    Incomplete {
        op: usize,
        covered: f64,
        expected: f64,
        last: f64,
    },
    #[error("operation {op}: gap in the log from {from:.6} s to {to:.6} s inside the operation")]
    Gap { op: usize, from: f64, to: f64 },
    #[error("operation {op}: mean |f| during alignment is {f_mean:.6} m/s², far from g = {g:.4} m/s²; {hint}")]
    Units {
        op: usize,
        f_mean: f64,
        g: f64,
        hint: String,
    },
}
