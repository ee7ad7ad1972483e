//! What a run hands out: the outputs, the steps, the observer trait with
//! its hooks, and the stock observers (fan-out, none, a collector).

use nalgebra::{Matrix3, UnitQuaternion};

use super::align::Alignment;
use super::error::NavError;
use crate::io::ImuSample;
use crate::plan::Plan;

/// One navigation output (default 10 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavRecord {
    pub t: f64,
    /// Time since this operation's navigation start (s): since the end of
    /// its last alignment sample, where the navigator starts integrating
    /// (the plan's `nav_start` up to half a sample).
    pub t_nav: f64,
    /// Operation number, from 0 inside the library (files write it from 1).
    pub op: usize,
    pub v_e: f64,
    pub v_n: f64,
    pub x_e: f64,
    pub x_n: f64,
    pub attitude: UnitQuaternion<f64>,
}

/// One strapdown step as seen by an observer (the error model uses it).
pub struct StepView<'a> {
    pub op: usize,
    pub sample: &'a ImuSample,
    /// q_b^n before the step; the matrix C_b^n on demand
    /// ([`StepView::attitude_before`]), so that an observer that needs it
    /// only now and then (the error model at rest: once an output) does
    /// not pay for it on every step.
    pub quaternion_before: UnitQuaternion<f64>,
    /// Time since the navigation start of the operation (end of sample),
    /// as [`NavRecord::t_nav`].
    pub t_nav: f64,
}

impl StepView<'_> {
    /// C_b^n before the step, as [`Navigator::attitude`](super::Navigator::attitude) gives it.
    #[inline]
    pub fn attitude_before(&self) -> Matrix3<f64> {
        self.quaternion_before.to_rotation_matrix().into_inner()
    }
}

/// Hooks into the per-operation run. All have empty defaults. An error
/// from any hook stops the run at once and is what [`run_plan`](super::run_plan) returns.
pub trait NavObserver {
    /// Why the observer stops a run; the navigation's own errors convert
    /// into it.
    type Error: From<NavError>;
    /// Every sample of an alignment interval, in order, before the
    /// alignment itself ([`NavObserver::on_alignment`]) is computed. An
    /// observer that wraps another must pass it on.
    fn on_alignment_sample(&mut self, _op: usize, _sample: &ImuSample) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Whether [`NavObserver::on_step`] is to be called. Asked once per
    /// run; `false` spares every step the attitude matrix handed to
    /// `on_step`. The default is `true`, so an observer that does not say
    /// sees every step; one that wraps another and overrides this must
    /// answer for the wrapped one too.
    fn wants_steps(&self) -> bool {
        true
    }
    /// The navigation time (s since the navigation start of operation `op`,
    /// as [`StepView::t_nav`]) after which this observer needs no more of
    /// the operation's steps. Asked when the operation's navigation starts
    /// (after [`NavObserver::on_alignment`]), of an observer that wants
    /// steps; the default is all of them.
    fn steps_until(&self, _op: usize) -> f64 {
        f64::INFINITY
    }
    fn on_alignment(&mut self, _op: usize, _alignment: &Alignment) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_step(&mut self, _step: &StepView<'_>) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_output(&mut self, _record: &NavRecord) -> Result<(), Self::Error> {
        Ok(())
    }
    fn on_operation_end(&mut self, _op: usize) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Once, at the end of a run that read its log to the end: the samples
    /// no operation used. An observer that wraps another must pass it on.
    fn on_unused(&mut self, _unused: &Unused) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// A run of consecutive samples that no operation used.
#[derive(Debug, Clone, PartialEq)]
pub struct UnusedStretch {
    /// The operation the samples come before (from 0); the number of
    /// operations: after the last one.
    pub before_op: usize,
    pub count: u64,
    /// The first and the last sample's time (s, the end of its interval).
    pub first_t: f64,
    pub last_t: f64,
}

/// The samples of a log that no operation of the plan used (before the
/// first, between operations, after the last), stretch by stretch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Unused {
    pub stretches: Vec<UnusedStretch>,
    /// Why the log was not read to its end after the last operation (a
    /// record it could not read), when it was not.
    pub unread: Option<String>,
}

impl Unused {
    /// Counts `s`, a sample before operation `before_op`.
    pub(super) fn add(&mut self, before_op: usize, s: &ImuSample) {
        match self.stretches.last_mut() {
            Some(u) if u.before_op == before_op => {
                u.count += 1;
                u.last_t = s.t;
            }
            _ => self.stretches.push(UnusedStretch {
                before_op,
                count: 1,
                first_t: s.t,
                last_t: s.t,
            }),
        }
    }

    pub fn total(&self) -> u64 {
        self.stretches.iter().map(|u| u.count).sum()
    }

    /// The stretches worth a warning for a plan of `n_ops` operations,
    /// `gap_s` apart, at the interval `dt`: after the last operation, and
    /// any longer than a re-orientation between operations (`gap_s` and a
    /// sample at either end); before the first, any.
    pub fn unexpected(&self, n_ops: usize, gap_s: f64, dt: f64) -> Vec<&UnusedStretch> {
        self.stretches
            .iter()
            .filter(|u| {
                u.before_op == 0
                    || u.before_op >= n_ops
                    || u.last_t - u.first_t + dt > gap_s + 2.0 * dt
            })
            .collect()
    }
}

impl Unused {
    /// The warning for the samples of `log` that `plan` did not use where
    /// a plan should ([`Unused::unexpected`]), and for a tail that could
    /// not be read; `None` when there is nothing to say.
    pub fn warning(&self, log: &str, plan: &Plan) -> Option<String> {
        let n = plan.operations.len();
        let dt = 1.0 / plan.sample_rate_hz;
        let found = self.unexpected(n, plan.gap_s, dt);
        let mut parts: Vec<String> = found
            .iter()
            .map(|u| {
                let at = if u.before_op == 0 {
                    "before operation 1".to_string()
                } else if u.before_op >= n {
                    format!(
                        "after the last operation (operation {n} ends at {} s)",
                        plan.operations[n - 1].end()
                    )
                } else {
                    format!(
                        "between operations {} and {} (more than the plan's gap_s of {} s)",
                        u.before_op,
                        u.before_op + 1,
                        plan.gap_s
                    )
                };
                format!("{} {at}, t {} s to {} s", u.count, u.first_t, u.last_t)
            })
            .collect();
        if let Some(e) = &self.unread {
            parts.push(format!(
                "the log past the last operation could not be read: {e}"
            ));
        }
        if parts.is_empty() {
            return None;
        }
        let count: u64 = found.iter().map(|u| u.count).sum();
        Some(format!(
            "{log}: {count} sample(s) that no operation of the plan used: {}; the log holds more than the plan (an operation missing from it, or times in another base?)",
            parts.join("; ")
        ))
    }
}

/// Keeps what a run says of the samples no operation used.
#[derive(Debug, Clone, Default)]
pub struct UnusedWatch {
    pub unused: Option<Unused>,
}

impl NavObserver for UnusedWatch {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
    fn on_unused(&mut self, unused: &Unused) -> Result<(), NavError> {
        self.unused = Some(unused.clone());
        Ok(())
    }
}

/// Hands every navigation event to two observers (e.g. the filter's model
/// and the original algorithm, or the model and the noise check), so one
/// navigation feeds both; an error of either stops the run.
pub struct FanOut<'a, A: NavObserver, B: NavObserver> {
    pub first: &'a mut A,
    pub second: &'a mut B,
}

impl<A: NavObserver, B: NavObserver> NavObserver for FanOut<'_, A, B>
where
    B::Error: Into<A::Error>,
{
    type Error = A::Error;
    fn wants_steps(&self) -> bool {
        self.first.wants_steps() || self.second.wants_steps()
    }
    fn steps_until(&self, op: usize) -> f64 {
        let until = |wants: bool, t: f64| if wants { t } else { f64::NEG_INFINITY };
        until(self.first.wants_steps(), self.first.steps_until(op)).max(until(
            self.second.wants_steps(),
            self.second.steps_until(op),
        ))
    }
    fn on_alignment_sample(&mut self, op: usize, s: &ImuSample) -> Result<(), A::Error> {
        self.first.on_alignment_sample(op, s)?;
        self.second.on_alignment_sample(op, s).map_err(Into::into)
    }
    fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), A::Error> {
        self.first.on_alignment(op, a)?;
        self.second.on_alignment(op, a).map_err(Into::into)
    }
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), A::Error> {
        self.first.on_step(step)?;
        self.second.on_step(step).map_err(Into::into)
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), A::Error> {
        self.first.on_output(r)?;
        self.second.on_output(r).map_err(Into::into)
    }
    fn on_operation_end(&mut self, op: usize) -> Result<(), A::Error> {
        self.first.on_operation_end(op)?;
        self.second.on_operation_end(op).map_err(Into::into)
    }
    fn on_unused(&mut self, u: &Unused) -> Result<(), A::Error> {
        self.first.on_unused(u)?;
        self.second.on_unused(u).map_err(Into::into)
    }
}

/// An observer that watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl NavObserver for NoObserver {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
}

/// Collects the outputs (for `navigate` and tests).
#[derive(Default)]
pub struct RecordCollector {
    pub records: Vec<NavRecord>,
    pub alignments: Vec<Alignment>,
}

impl NavObserver for RecordCollector {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
    fn on_alignment(&mut self, _op: usize, a: &Alignment) -> Result<(), NavError> {
        self.alignments.push(*a);
        Ok(())
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
        self.records.push(*r);
        Ok(())
    }
}
