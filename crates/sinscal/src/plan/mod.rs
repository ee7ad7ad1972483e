//! Calibration plans: a site, a bench, and a list of operations (docs/plan.md),
//! read from TOML and validated at the boundary.
//!
//! Each operation is: alignment at rest (`align_s`), navigation at rest
//! before the first turn (`pre_s`, default 0), then a sequence of steps,
//! each a turn followed by a rest of its own (`rest_s`). The one-turn form
//! (`turn` and `nav_s`, the τ of the article) is the one-step case. A turn
//! is about a bench axis fixed in ENU or about one of the unit's body axes.
//! Operations may carry absolute start times (`start_s`, the alignment
//! start in the log's time base); otherwise they follow each other
//! separated by `bench.gap_s`.

// From the bottom: the file form (`file`), its text fields (`parse`), error
// texts and the size budget; the checked model (`model`); the conversion
// from file to model (`convert`) and the rate limits of a model (`rate`).
mod convert;
mod error;
mod file;
mod model;
mod parse;
mod rate;
mod size;

pub use convert::{time_limit, DEFAULT_PLAN_TOML, TIME_RESOLUTION};
pub use error::PlanError;
pub use file::{
    AttitudeFile, AxisFile, DefaultsFile, OperationFile, PlanFile, RecordingFile, SiteFile,
    StepFile, TurnFile,
};
pub use model::{Operation, Plan, Step};
pub use parse::{parse_axis, parse_orientation, parse_tilts, parse_turn_axis, AXIS_NORM_TOLERANCE};
pub use rate::{
    SampleRateLimit, ACCEL_PHASE_SAMPLES, RATE_NOISE_FLOOR_M_S, RATE_REFUSE_FRACTION,
    RATE_WARN_FRACTION,
};
pub use size::{human_bytes, BYTES_PER_OUTPUT_INTERVAL, MAX_OPERATION_BYTES};

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Vector3};

    use super::*;

    #[test]
    fn default_plan_is_valid_and_has_14_operations() {
        let p = Plan::default_plan();
        assert_eq!(p.operations.len(), 14);
        for w in p.operations.windows(2) {
            assert!(w[1].start >= w[0].end());
        }
    }

    #[test]
    fn orientation_maps_body_axes() {
        let c = parse_orientation("E=+y N=+z U=+x").unwrap();
        assert_eq!(c * Vector3::y(), Vector3::x());
        assert_eq!(c * Vector3::z(), Vector3::y());
        assert_eq!(c * Vector3::x(), Vector3::z());
        assert!(parse_orientation("E=+x N=+y U=-z").is_err());
        assert!(parse_orientation("E=+x N=+x U=+z").is_err());
    }

    #[test]
    fn tilt_about_north_moves_up_towards_east() {
        // +90° about N (right-handed) takes U to E.
        let r = parse_tilts("N+90").unwrap();
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn tilts_are_plain_signed_degrees_within_a_turn() {
        // A missing space must not turn "+45E+30" into 45e30°.
        for bad in [
            "N+45E+30", "N+1e20", "E+4.5e1", "N+", "N+.", "N+361", "U-1000", "N+nan",
        ] {
            assert!(parse_tilts(bad).is_err(), "{bad} accepted");
        }
        let r = parse_tilts("N+45 E-30.5 U+.5").unwrap();
        let expect = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5f64.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), (-30.5f64).to_radians())
            * Rotation3::from_axis_angle(&Vector3::y_axis(), 45f64.to_radians());
        assert!((r.matrix() - expect.matrix()).norm() < 1e-15);
    }

    #[test]
    fn round_trip_with_times() {
        let p = Plan::default_plan();
        let again = Plan::from_toml_str(&p.to_toml(), "round-trip").unwrap();
        for (a, b) in p.operations.iter().zip(&again.operations) {
            assert_eq!(a.start, b.start);
            assert_eq!(a.initial, b.initial);
        }
    }
}
