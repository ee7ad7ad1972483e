//! What is wrong with a bench file or a design request.

use crate::calibration::CalibrationError;
use crate::file_error::FileError;
use crate::plan::PlanError;

/// What is wrong with a bench file or a design request.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The bench file: unreadable, not TOML, or a wrong field.
    #[error(transparent)]
    Bench(#[from] FileError),
    #[error("budget {budget_s} s is not positive and finite")]
    BadBudget { budget_s: f64 },
    #[error("budget {budget_s:.0} s is too small for any operation: the shortest candidate takes {cheapest_s:.0} s")]
    BudgetTooSmall { budget_s: f64, cheapest_s: f64 },
    #[error("no plan on this bench can determine {}: {} of their prior variance lies in directions no operation excites", .names.join(", "), .fractions.iter().map(|f| format!("{:.1}%", 100.0 * f)).collect::<Vec<_>>().join(", "))]
    Undeterminable {
        names: Vec<String>,
        fractions: Vec<f64>,
    },
    #[error("every parameter is excluded: nothing to design for")]
    NothingToDesign,
    #[error("unknown parameter group '{name}': expected one of b_a, s_a, gamma_a, rho, b_g, s_g, gamma_g")]
    UnknownGroup { name: String },
    #[error("unknown objective '{name}': expected worst, d-optimal or weighted")]
    UnknownObjective { name: String },
    #[error("unit '{unit}' has {n} parameters: plan design scores the 27-parameter model only")]
    ExtendedTerms { unit: String, n: usize },
    #[error("analysis: {0}")]
    Analysis(#[from] CalibrationError),
    #[error("building a plan: {0}")]
    Plan(PlanError),
}
