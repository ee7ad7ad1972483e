//! The original algorithm on a log: navigate, fit the slopes, select,
//! solve.

use crate::calibration::{check_prior, model_noise, CalibrationError, CalibrationOptions};
use crate::imu::UnitSpec;
use crate::io::{ImuSample, LogError};
use crate::nav::{run_plan, FanOut, NavError, NavObserver, NavOptions, NoObserver};
use crate::orientation::{run_checked, GuardError};
use crate::plan::Plan;

use super::checks::{check_base_terms, check_plan, check_selection};
use super::error::OriginalError;
use super::least_squares::solve;
use super::result::OriginalResult;
use super::selection::{select_identifiable, DEFAULT_MAX_CONDITION};
use super::slopes::SlopeObserver;

/// The original algorithm on a log: navigate every operation, fit the
/// slopes over everything after each turn, select the identifiable
/// parameters by [`select_identifiable`] with [`DEFAULT_MAX_CONDITION`],
/// and solve. Uses `opts.alignment` (the gravity measurement plays no part
/// in it). Estimates and σ are SI; parameters outside the subset are zero
/// with no σ.
pub fn calibrate_original<I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
) -> Result<OriginalResult, OriginalError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    calibrate_original_observed(plan, unit, opts, samples, &mut NoObserver)
}

/// [`calibrate_original`] with a second observer on the same pass over the
/// log (the CLI's noise-model check), so the log is read once.
pub fn calibrate_original_observed<I, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    also: &mut E,
) -> Result<OriginalResult, OriginalError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    E: NavObserver<Error = NavError>,
{
    check_base_terms(unit)?;
    check_plan(plan)?;
    check_prior(unit)?;
    let mut observer = SlopeObserver::whole(plan, unit, opts.alignment);
    let mut fan = FanOut {
        first: &mut observer,
        second: also,
    };
    let nav_opts = NavOptions {
        mode: opts.alignment,
        check_units: true,
    };
    if opts.check_orientation {
        // The plan against the sensors, as the filter's calibration checks it.
        run_checked(plan, unit, samples, nav_opts, &mut fan).map_err(|e| match e {
            GuardError::Inner(e) => OriginalError::from(e),
            GuardError::Orientation(e) => CalibrationError::from(e).into(),
        })?;
    } else {
        run_plan(plan, samples, nav_opts, &mut fan)?;
    }
    let operations = observer.finish()?;
    let selection = select_identifiable(&operations, &unit.prior_sigma, DEFAULT_MAX_CONDITION);
    check_selection(plan, &selection)?;
    let estimate = solve(
        &operations,
        0,
        &selection.fitted,
        &unit.prior_sigma,
        &model_noise(plan, unit),
        plan.gravity,
    )?;
    Ok(OriginalResult {
        selection,
        estimate,
        operations,
    })
}
