//! A simulation that `calibrate` with the same unit could read: the unit's
//! stated sensor range against the plan's turns before anything is
//! simulated, and every simulated sample against the sensor bounds the
//! calibration applies.

use crate::earth::WGS84_OMEGA;
use crate::imu::UnitSpec;
use crate::io::SampleBounds;
use crate::plan::Plan;
use crate::sample::ImuSample;

/// A unit and plan that contradict each other: the simulated log would be
/// refused by `calibrate` with the same unit.
#[derive(Debug, thiserror::Error)]
pub enum SimulationConflict {
    #[error("unit '{unit}': [range] {field} = {range:.4} {si} is below the plan's {what} of {need:.4} {si} ({place}): a sensor of that range would saturate; expected a range above it, or a plan within it")]
    RangeBelowPlan {
        unit: String,
        field: &'static str,
        range: f64,
        need: f64,
        si: &'static str,
        what: &'static str,
        place: String,
    },
    #[error("unit '{unit}': the simulated sample at t = {t:.3} s has {quantity} = {value:.6e} {si}, beyond the bound {limit:.6e} {si} that calibrate applies with this unit ({basis}): the unit's [truth] values (or its [range]) and the plan contradict each other; expected instrument errors a working unit has")]
    SampleOutOfBounds {
        unit: String,
        t: f64,
        quantity: &'static str,
        value: f64,
        limit: f64,
        si: &'static str,
        basis: String,
    },
}

/// The sensor bounds a simulation of `plan` with `unit` must respect,
/// after checking the unit's stated range against the plan's turns (the
/// fastest coast rate plus the Earth rate, and gravity).
pub fn simulation_bounds(plan: &Plan, unit: &UnitSpec) -> Result<SampleBounds, SimulationConflict> {
    let mut fastest = (0.0f64, String::new());
    for (k, op) in plan.operations.iter().enumerate() {
        for (j, step) in op.steps.iter().enumerate() {
            let w = step.profile.coast_rate.abs();
            if step.profile.angle != 0.0 && w > fastest.0 {
                fastest = (w, format!("operation {}, step {}", k + 1, j + 1));
            }
        }
    }
    if let Some(range) = unit.range.gyro_rate_rad_s {
        let need = fastest.0 + WGS84_OMEGA;
        if fastest.0 > 0.0 && need > range {
            return Err(SimulationConflict::RangeBelowPlan {
                unit: unit.name.clone(),
                field: "gyro",
                range: range.to_degrees(),
                need: need.to_degrees(),
                si: "deg/s",
                what: "fastest turn",
                place: fastest.1,
            });
        }
    }
    if let Some(range) = unit.range.accel_m_s2 {
        if plan.gravity > range {
            return Err(SimulationConflict::RangeBelowPlan {
                unit: unit.name.clone(),
                field: "accel",
                range,
                need: plan.gravity,
                si: "m/s^2",
                what: "gravity",
                place: "every rest".into(),
            });
        }
    }
    Ok(SampleBounds::for_unit(
        plan,
        unit,
        1.0 / plan.sample_rate_hz,
    ))
}

/// The sample against `bounds`, as `calibrate` would check it.
pub fn check_simulated(
    bounds: &SampleBounds,
    unit: &UnitSpec,
    s: &ImuSample,
) -> Result<(), SimulationConflict> {
    match bounds.violation(s) {
        None => Ok(()),
        Some((quantity, value, limit, si)) => Err(SimulationConflict::SampleOutOfBounds {
            unit: unit.name.clone(),
            t: s.t,
            quantity,
            value,
            limit,
            si,
            basis: bounds.basis.clone(),
        }),
    }
}
