//! Noise identification: the overlapping Allan deviation of the six
//! sensors of a static log (or of the rest segments of a calibration log),
//! with χ² confidence intervals, and a least-squares fit of the noise terms
//! (quantization, angle/velocity random walk, bias instability, rate or
//! acceleration random walk, drift ramp) with their uncertainty.
//!
//! - [`allan`]: the estimator (NIST SP 1065 §5.2.4), the EDF of SP 1065
//!   Table 5 and χ² intervals;
//! - [`fit`]: the IEEE Std 952-1997 Annex C model and its generalised
//!   least-squares fit with the covariance of the estimates;
//! - this module: reading a log into per-segment phase runs, the checks on
//!   the input (length, motion, time base, units) and the per-sensor result.
//!
//! The "phase" of a sensor is its accumulated increment (Σ Δθ in rad,
//! Σ Δv in m/s), the "frequency" its rate (rad/s, m/s²), so σ(τ) is in
//! rad/s or m/s². Segments are analysed each on its own and pooled per τ
//! (sums of squared second differences and their term counts): no second
//! difference spans a gap. The reported interval of σ(τ) is the 95 % χ²
//! interval with the EDF of the term that dominates the fitted model at τ.

pub mod allan;
pub mod fit;

// From the bottom: the sensors, the error, what an analysis takes and gives
// (`report`); the increments of a segment and their checks; reading a log
// (`read`), the Allan deviations and fits of what was read (`compute`); on
// top the report rule, the plan's rests, the calibration's white-noise check
// and the unit-file fragment.
mod check;
mod compute;
mod error;
mod fragment;
mod read;
mod report;
mod report_rule;
mod rests;
mod segment_data;
mod sensor;
mod white;

pub use allan::AllanSums;
pub use compute::{analyse, sensor_result};
pub use error::NoiseError;
pub use fit::{Coefficient, NoiseFit, Term};
pub use fragment::{
    horizontal_fraction, quantization_without_vibration, unit_fragment, VIBRATION_Q2_PER_SIGMA2,
};
pub use read::{collect, Collected, Collector};
pub use report::{NoiseOptions, NoiseReport, Segment, SegmentInfo, SensorResult};
pub use report_rule::{adequacy, Adequacy, REPORT_MIN_EDF, REPORT_MIN_TAUS, REPORT_MIN_TAU_S};
pub use rests::{plan_rests, rest_long_enough, rest_segments, PLAN_REST_MARGIN_S};
pub use sensor::{SensorKind, SENSORS};
pub use white::{check_white_noise, WhiteCheck, WhiteNoiseCheck, CHECK_Z};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::UnitSpec;

    #[test]
    fn unit_fragment_is_accepted_by_the_unit_reader() {
        let mut s = AllanSums::new(0.01, vec![1, 2, 4, 8, 16, 32]);
        // White rate noise of N = 1e-3: σ² = N²/τ exactly.
        let blocks: Vec<Vec<f64>> = (0..6)
            .map(|j| {
                let tau = s.m[j] as f64 * 0.01;
                vec![1e-6 / tau * 2.0 * tau * tau * (10_065 - 2 * s.m[j]) as f64]
            })
            .collect();
        s.add_blocks(10_065, &blocks);
        let k = fit::Kernels::new(&s);
        let sensors = SENSORS
            .iter()
            .map(|&(name, kind)| sensor_result(&s, &k, name, kind))
            .collect();
        let report = NoiseReport {
            tau0: 0.01,
            samples: 10_064,
            segments: vec![],
            sensors,
            warnings: vec![],
        };
        let text = unit_fragment(&report, "test", None);
        let unit = UnitSpec::from_toml_str(&text, "fragment.toml").expect("reader accepts");
        assert!((unit.arw - 1e-3).abs() < 1e-9, "{}", unit.arw);
        assert!((unit.vrw - 1e-3).abs() < 1e-9);
        assert!(!unit.noise_terms.any() || unit.noise_terms.gyro_quantization < 1e-6);
    }
}
