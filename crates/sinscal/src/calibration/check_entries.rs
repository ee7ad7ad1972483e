//! The checks a calibration records in its file and its result documents:
//! the one-pass linearization envelope, the innovation test, the weakest
//! directions of the posterior.

use serde::{Deserialize, Serialize};

use super::{Linearization, WeakDirection};

/// A weak direction: posterior/prior σ ratio along a prior-normalized
/// combination of constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeakDirectionEntry {
    pub ratio: f64,
    pub combination: Vec<CombinationTerm>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CombinationTerm {
    pub name: String,
    pub coefficient: f64,
}

impl WeakDirectionEntry {
    /// The entries of `directions`, in their order.
    pub fn list(directions: &[WeakDirection]) -> Vec<WeakDirectionEntry> {
        directions
            .iter()
            .map(|d| WeakDirectionEntry {
                ratio: d.ratio,
                combination: d
                    .combination
                    .iter()
                    .map(|(n, c)| CombinationTerm {
                        name: n.clone(),
                        coefficient: *c,
                    })
                    .collect(),
            })
            .collect()
    }
}

/// The prior and the estimate against the envelope in which one
/// linearization pass is enough ([`crate::calibration::Linearization`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearizationEntry {
    /// The envelope's half-width, in the nav preset's prior σ.
    pub envelope: f64,
    /// Largest prior σ over the nav preset's, and its parameter.
    pub prior_ratio: f64,
    pub prior_worst: String,
    /// Largest |estimate| over three of the nav preset's prior σ.
    pub estimate_ratio: f64,
    pub estimate_worst: String,
    /// One pass inside the envelope, or passes iterated to convergence: the
    /// estimate stands. `false`: one pass outside it, not to be trusted.
    pub passes_enough: bool,
    /// The automatic iteration was not taken: the first estimate lies
    /// beyond 10 prior σ (data no working unit gives).
    #[serde(default)]
    pub implausible_first: bool,
}

impl LinearizationEntry {
    pub fn new(l: &Linearization) -> Self {
        LinearizationEntry {
            envelope: crate::calibration::ONE_PASS_ENVELOPE,
            prior_ratio: l.prior_ratio,
            prior_worst: l.prior_worst.name().into(),
            estimate_ratio: l.estimate_ratio,
            estimate_worst: l.estimate_worst.name().into(),
            passes_enough: l.passes_enough(),
            implausible_first: l.implausible_first,
        }
    }
}

/// Family-wise significance of the innovation tests written to the file and
/// used by the command line's `--strict`: a clean calibration fails them in
/// at most this fraction of runs.
pub const INNOVATION_SIGNIFICANCE: f64 = 0.01;

/// The innovation test of a calibration (two-sided χ², one family of tests:
/// see [`crate::filter::InnovationStats::family_test`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InnovationEntry {
    /// The family's false-alarm rate (every test together).
    pub significance: f64,
    /// The level of each test, significance / number of tests (absent in
    /// files written before the tests were one family: then each test was
    /// at `significance`).
    #[serde(default)]
    pub per_test_significance: Option<f64>,
    /// All measurements together.
    pub overall: Option<ChiSquareEntry>,
    pub per_operation: Vec<OperationTestEntry>,
    /// The largest normalized innovations (|innovation| / its σ).
    pub worst: Vec<OutlierEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChiSquareEntry {
    pub nis: f64,
    pub dof: usize,
    pub lower: f64,
    pub upper: f64,
    pub passed: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperationTestEntry {
    /// Operation number, from 1.
    pub operation: usize,
    pub nis: f64,
    pub dof: usize,
    pub lower: f64,
    pub upper: f64,
    pub passed: bool,
    pub max_normalized: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutlierEntry {
    /// Operation number, from 1.
    pub operation: usize,
    /// Time since the operation's navigation start (s).
    pub t_nav_s: f64,
    pub measurement: String,
    pub normalized: f64,
}

impl InnovationEntry {
    pub fn new(stats: &crate::filter::InnovationStats, significance: f64) -> Self {
        let test = stats.family_test(significance);
        let chi = |t: &crate::filter::ChiSquareTest| ChiSquareEntry {
            nis: t.nis,
            dof: t.dof,
            lower: t.lower,
            upper: t.upper,
            passed: t.passed(),
        };
        InnovationEntry {
            significance,
            per_test_significance: Some(test.significance),
            overall: test.overall.as_ref().map(chi),
            per_operation: test
                .per_operation
                .iter()
                .map(|(op, t)| OperationTestEntry {
                    operation: op + 1,
                    nis: t.nis,
                    dof: t.dof,
                    lower: t.lower,
                    upper: t.upper,
                    passed: t.passed(),
                    max_normalized: stats
                        .per_operation
                        .iter()
                        .find(|o| o.op == *op)
                        .map_or(0.0, |o| o.max_normalized),
                })
                .collect(),
            worst: stats
                .worst
                .iter()
                .map(|o| OutlierEntry {
                    operation: o.op + 1,
                    t_nav_s: o.t_nav,
                    measurement: o.measurement.name().to_string(),
                    normalized: o.normalized,
                })
                .collect(),
        }
    }

    /// Operations (from 1) whose test failed.
    pub fn failed_operations(&self) -> Vec<usize> {
        self.per_operation
            .iter()
            .filter(|o| !o.passed)
            .map(|o| o.operation)
            .collect()
    }

    /// Whether every test passed.
    pub fn passed(&self) -> bool {
        self.overall.as_ref().is_none_or(|o| o.passed)
            && self.per_operation.iter().all(|o| o.passed)
    }
}
