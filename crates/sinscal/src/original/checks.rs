//! What the original algorithm refuses before or after navigating: plans
//! with several turns per operation, extended terms, an empty selection.

use crate::imu::UnitSpec;
use crate::plan::Plan;

use super::error::OriginalError;
use super::selection::Selection;
use super::slopes::SLOPES_PER_OPERATION;

/// The original algorithm takes one turn per operation (the article's
/// plan: a turn, then τ of navigation): a plan with an operation of several
/// turns (the general form of docs/plan.md, such as the 19-position
/// procedure) is refused, naming the plan and the operation, before any
/// navigation. Its slope model would need one slope after each turn with
/// the attitude error carried through the turns and rests between them —
/// not the algorithm of docs/comparison.md, whose σ also covers only the τ
/// after the single turn.
pub fn check_plan(plan: &Plan) -> Result<(), OriginalError> {
    for (k, o) in plan.operations.iter().enumerate() {
        let turns = o.steps.iter().filter(|s| s.profile.angle != 0.0).count();
        if turns > 1 {
            return Err(OriginalError::SeveralTurns {
                plan: plan.name.clone(),
                op: k + 1,
                name: o.name.clone(),
                turns,
            });
        }
    }
    Ok(())
}

/// A selection that estimates nothing is refused: a calibration file with
/// every parameter at zero and "estimated": [] (or a comparison with no
/// parameter of the original's) is a silent empty result. (The study
/// itself accepts such a plan: its windows and its fitted columns are
/// still defined, and tests use one-operation plans.)
pub fn check_selection(plan: &Plan, selection: &Selection) -> Result<(), OriginalError> {
    if selection.params.is_empty() {
        return Err(OriginalError::NothingEstimated {
            plan: plan.name.clone(),
            slopes: SLOPES_PER_OPERATION * plan.operations.len(),
            fitted: selection.fitted.len(),
        });
    }
    Ok(())
}

/// The original algorithm works on the 27 only: a unit with extended terms
/// is refused (not silently reduced), since its slopes would carry terms
/// the short-time formulas do not model.
pub fn check_base_terms(unit: &UnitSpec) -> Result<(), OriginalError> {
    if unit.terms != crate::imu::TermSet::Base {
        return Err(OriginalError::ExtendedTerms {
            unit: unit.name.clone(),
            n: unit.terms.n_params(),
        });
    }
    Ok(())
}
