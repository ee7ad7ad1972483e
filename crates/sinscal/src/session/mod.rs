//! One run of a front end (a `sinscal` command, a Python call): the rules
//! both front ends share, so that they read a log, time a plan and hand
//! back their results alike. The front ends parse arguments, print and
//! raise; what they decide from the inputs is here.
//!
//! - [`LogSetup`]: how a run of a plan reads its IMU log (the plan's
//!   sample-rate limit and interval, the sensor range its turns imply).
//! - [`timed_plan`], [`timed_plan_in`]: the plan with absolute times,
//!   found in the log ([`crate::segment`]) when the plan has none.
//! - [`simulation_bounds`], [`check_simulated`]: a simulation refused
//!   where its unit and plan contradict each other (a log `calibrate` with
//!   the same unit would refuse).
//! - [`documents`]: the JSON documents of the analysis, the noise
//!   identification, the design and the comparison, one schema each
//!   (docs/formats.md), built from the library's results.

use std::path::Path;

use crate::imu::UnitSpec;
use crate::io::{is_stream, LogError, LogOptions, LogSummary, SampleBounds};
use crate::plan::{Plan, PlanError};
use crate::sample::ImuSample;
use crate::segment::{segment, SegmentError, Segmentation};

pub mod documents;
mod simulation;

pub use documents::{
    AnalysisDocument, CompareDocument, DesignDocument, DesignSweepDocument, NoiseDocument,
};
pub use simulation::{check_simulated, simulation_bounds, SimulationConflict};

/// How a run of a plan reads its IMU log.
#[derive(Debug, Clone)]
pub struct LogSetup {
    /// The options to open the log with: the plan's interval for a log
    /// whose time stamps cannot give one (PSINS), its lowest sample rate,
    /// the sensor bounds of its turns. The front end adds the log's
    /// description and whether outliers are replaced.
    pub options: LogOptions,
    /// Below this rate (Hz) a log is read with a warning
    /// ([`LogSetup::rate_warning`]).
    pub warn_below_hz: f64,
    /// The warning on the plan's own sample rate (in the band where it is
    /// accepted with a warning), for the front end to show.
    pub plan_warning: Option<String>,
}

impl LogSetup {
    /// For a run of `plan` with `unit` (its noise sets the sensor bounds'
    /// margin; without one, the noisier preset's, mems, a wider bound).
    /// Refuses the plan's own sample rate when it is too low.
    pub fn for_plan(plan: &Plan, unit: Option<&UnitSpec>) -> Result<LogSetup, PlanError> {
        let plan_warning = plan.check_sample_rate()?;
        let mems;
        let unit = match unit {
            Some(u) => u,
            None => {
                mems = UnitSpec::preset("mems").expect("a built-in preset");
                &mems
            }
        };
        let dt = 1.0 / plan.sample_rate_hz;
        let limit = plan.sample_rate_limit();
        Ok(LogSetup {
            options: LogOptions {
                nominal_dt: None,
                nominal_source: None,
                bounds: Some(SampleBounds::for_unit(plan, unit, dt)),
                reject_outliers: false,
                min_rate: (limit.refuse_below_hz > 0.0)
                    .then_some((limit.refuse_below_hz, limit.why)),
                spec: None,
                fallback_dt: Some(dt),
                fallback_source: Some(plan_rate_source(plan)),
            },
            warn_below_hz: limit.warn_below_hz,
            plan_warning,
        })
    }

    /// The warning for a log read at a rate below [`Self::warn_below_hz`].
    pub fn rate_warning(&self, log: &LogSummary) -> Option<String> {
        let rate = 1.0 / log.nominal_dt;
        (rate < self.warn_below_hz).then(|| {
            format!(
                "{}: sample rate {rate:.4} Hz ({}) is below {:.1} Hz: the navigator's residual over the plan's turns reaches a tenth of the velocity noise; the estimates may be biased",
                log.path, log.interval_source, self.warn_below_hz
            )
        })
    }
}

/// How messages name the sample rate `plan` states.
pub fn plan_rate_source(plan: &Plan) -> String {
    format!("sample_rate_hz of the plan '{}'", plan.name)
}

/// A log that can be read only once asked for more passes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{log}: a pipe or standard input can be read only once, and {why} reads the log up to {passes} times: save the log to a file")]
pub struct ReadOnce {
    pub log: String,
    /// What reads it more than once.
    pub why: String,
    pub passes: usize,
}

/// Refuses `passes` > 1 over a log that can be read only once (a pipe,
/// standard input).
pub fn check_passes(log: &Path, passes: usize, why: &str) -> Result<(), ReadOnce> {
    if passes > 1 && is_stream(log) {
        return Err(ReadOnce {
            log: log.display().to_string(),
            why: why.to_string(),
            passes,
        });
    }
    Ok(())
}

/// The plan with absolute times, and where they came from.
#[derive(Debug, Clone)]
pub enum Timeline {
    /// The plan carries its times.
    Given(Plan),
    /// Found in the log: the plan with them, and what was found.
    Found(Segmentation),
}

impl Timeline {
    pub fn plan(&self) -> &Plan {
        match self {
            Timeline::Given(p) => p,
            Timeline::Found(s) => &s.plan,
        }
    }

    pub fn into_plan(self) -> Plan {
        match self {
            Timeline::Given(p) => p,
            Timeline::Found(s) => s.plan,
        }
    }
}

/// Why a plan could not be timed on its log.
#[derive(Debug, thiserror::Error)]
pub enum TimelineError {
    #[error(transparent)]
    ReadOnce(#[from] ReadOnce),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("segmenting {log} against the plan (it has no start_s times)")]
    Segment {
        log: String,
        #[source]
        source: Box<SegmentError>,
    },
}

/// The plan with absolute times: as written when it carries them, else
/// found in the log at `log`, which `open` reads (the rests and turns,
/// checked against the plan). Finding them reads the log once more, so a
/// log that can be read only once is refused.
pub fn timed_plan<I, F>(plan: &Plan, log: &Path, open: F) -> Result<Timeline, TimelineError>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    F: FnOnce() -> Result<I, LogError>,
{
    if plan.has_times() {
        return Ok(Timeline::Given(plan.clone()));
    }
    check_passes(
        log,
        2,
        "finding the operation times (a plan without start_s)",
    )?;
    let samples = open()?;
    segment(plan, samples)
        .map(Timeline::Found)
        .map_err(|source| TimelineError::Segment {
            log: log.display().to_string(),
            source: Box::new(source),
        })
}

/// [`timed_plan`] on samples held in memory.
pub fn timed_plan_in(
    plan: &Plan,
    samples: impl Iterator<Item = Result<ImuSample, LogError>>,
) -> Result<Timeline, SegmentError> {
    if plan.has_times() {
        return Ok(Timeline::Given(plan.clone()));
    }
    segment(plan, samples).map(Timeline::Found)
}
