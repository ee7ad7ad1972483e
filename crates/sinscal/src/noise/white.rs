//! The calibration's noise check: ARW and VRW fitted on the alignments
//! against the unit's prior, by a pass of its own or as a navigation observer.

use super::error::NoiseError;
use super::fit::Term;
use super::read::Collector;
use super::report::NoiseOptions;
use super::rests::rest_segments;
use super::sensor::SensorKind;
use crate::io::{ImuSample, LogError};
use crate::plan::Plan;

/// The white-noise coefficient of one sensor from the alignments, against
/// the prior's value.
#[derive(Debug, Clone, PartialEq)]
pub struct WhiteCheck {
    pub sensor: &'static str,
    pub kind: SensorKind,
    /// Fitted white coefficient (rad/√s or m/s/√s) and its σ.
    pub fitted: f64,
    pub sigma: f64,
    /// The prior's ARW or VRW.
    pub prior: f64,
    /// Half-width of the check's interval, [`CHECK_Z`]·σ.
    pub half_width: f64,
    /// Whether the prior lies inside fitted ± `half_width`.
    pub agrees: bool,
}

/// The check's interval, fitted ± z·σ: a prior is accepted unless all six
/// sensors together would lie outside with probability ≤ 1 % on a right
/// prior, Bonferroni over the six two-sided tests: z = Φ⁻¹(1 − 0.01/12).
pub const CHECK_Z: f64 = 3.144;

/// Estimates ARW/VRW from the alignment segments of a timed plan and
/// compares them with the unit's prior values (the calibration's noise
/// model). Sensors without a white fit are left out. The fragment that
/// `sinscal noise` writes states one ARW and one VRW per group (the largest
/// axis); each axis is checked against it. Reads the log; the
/// calibration runs the same check on its own pass ([`WhiteNoiseCheck`]).
pub fn check_white_noise<I>(
    plan: &Plan,
    unit: &crate::imu::UnitSpec,
    samples: I,
    source_name: &str,
) -> Result<Vec<WhiteCheck>, NoiseError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    let mut check = WhiteNoiseCheck::new(plan, unit, source_name);
    for s in samples {
        check.collector.push(&s?);
        if check.collector.is_done() {
            break;
        }
    }
    check.finish()
}

/// [`check_white_noise`] as a [`crate::nav::NavObserver`]: it takes the
/// alignment samples as the navigation passes them
/// ([`crate::nav::NavObserver::on_alignment_sample`]), so the log is read
/// once (and a pipe can be checked). The alignment segments are the ones
/// [`check_white_noise`] reads, with the same membership rule, so the result
/// is the same. It never stops the navigation: a check that cannot run
/// keeps its reason for [`WhiteNoiseCheck::finish`].
#[derive(Debug)]
pub struct WhiteNoiseCheck {
    collector: Collector,
    opts: NoiseOptions,
    arw: f64,
    vrw: f64,
}

impl WhiteNoiseCheck {
    /// The check of `unit`'s ARW and VRW on the alignments of the timed `plan`.
    pub fn new(plan: &Plan, unit: &crate::imu::UnitSpec, source_name: &str) -> Self {
        let segs = rest_segments(plan, true);
        let opts = NoiseOptions {
            nominal_dt: Some(1.0 / plan.sample_rate_hz),
            ..NoiseOptions::default()
        };
        WhiteNoiseCheck {
            collector: Collector::new(source_name, Some(&segs), &opts),
            opts,
            arw: unit.arw,
            vrw: unit.vrw,
        }
    }

    /// The white coefficients against the prior, or why the check could
    /// not run.
    pub fn finish(self) -> Result<Vec<WhiteCheck>, NoiseError> {
        let report = self.collector.finish()?.analyse(&self.opts)?;
        Ok(report
            .sensors
            .iter()
            .filter_map(|s| {
                let c = s.fit.as_ref()?.get(Term::White);
                let prior = match s.kind {
                    SensorKind::Gyro => self.arw,
                    SensorKind::Accel => self.vrw,
                };
                Some(WhiteCheck {
                    sensor: s.name,
                    kind: s.kind,
                    fitted: c.value,
                    sigma: c.sigma,
                    prior,
                    half_width: CHECK_Z * c.sigma,
                    agrees: (prior - c.value).abs() <= CHECK_Z * c.sigma,
                })
            })
            .collect())
    }
}

impl crate::nav::NavObserver for WhiteNoiseCheck {
    type Error = crate::nav::NavError;
    fn on_alignment_sample(&mut self, _op: usize, s: &ImuSample) -> Result<(), Self::Error> {
        if !self.collector.is_done() {
            self.collector.push(s);
        }
        Ok(())
    }
}
