//! Both checks on a run, as an observer around another: each alignment's
//! up axis as it comes, each step's turn at the end of its operation, the
//! headings once every alignment is in ([`OrientationGuard::finish`]).
//! A failed turn stops what reaches the wrapped observer but not the run:
//! a heading slip also moves a horizontal turn off the plan's axis, and the
//! heading check, which needs every alignment, says so more plainly.

use super::{check_up, verify, OrientationCheck, OrientationError, TurnCheck, TurnResult};
use crate::imu::UnitSpec;
use crate::io::{ImuSample, LogError};
use crate::nav::{
    run_plan, Alignment, NavError, NavObserver, NavOptions, NavRecord, StepView, Unused,
};
use crate::plan::Plan;

/// Why a guarded run stopped: the wrapped observer (or the navigation), or
/// a check.
#[derive(Debug)]
pub enum GuardError<E> {
    Inner(E),
    Orientation(OrientationError),
}

impl<E: From<NavError>> From<NavError> for GuardError<E> {
    fn from(e: NavError) -> Self {
        GuardError::Inner(E::from(e))
    }
}

/// Checks the plan against the sensors while `inner` sees the run; after
/// a mismatch nothing more reaches `inner` (a wrong up axis makes the
/// bench heading degenerate): a wrong up axis stops the run, a wrong turn
/// is reported by [`OrientationGuard::finish`] unless a heading is.
pub struct OrientationGuard<'a, O> {
    inner: &'a mut O,
    plan: &'a Plan,
    unit: &'a UnitSpec,
    alignments: Vec<Alignment>,
    turns: TurnCheck,
    inner_steps: bool,
    /// The navigation time up to which `inner` wants the steps of the
    /// current operation.
    inner_until: f64,
    /// The first turn that did not match.
    failed_turn: Option<OrientationError>,
}

impl<'a, O: NavObserver> OrientationGuard<'a, O> {
    pub fn new(plan: &'a Plan, unit: &'a UnitSpec, inner: &'a mut O) -> Self {
        let inner_steps = inner.wants_steps();
        OrientationGuard {
            inner,
            plan,
            unit,
            alignments: Vec::new(),
            turns: TurnCheck::new(plan, unit),
            inner_steps,
            inner_until: f64::NEG_INFINITY,
            failed_turn: None,
        }
    }

    /// Every step's turn checked so far, in order.
    pub fn turn_results(&self) -> Vec<TurnResult> {
        (0..self.plan.operations.len())
            .flat_map(|k| self.turns.results(k))
            .collect()
    }

    /// The heading checks, once the run is over (they need every
    /// operation's alignment for the common gyro bias).
    pub fn finish(self) -> Result<Vec<OrientationCheck>, OrientationError> {
        let checks = verify(self.plan, self.unit, &self.alignments)?;
        match self.failed_turn {
            Some(e) => Err(e),
            None => Ok(checks),
        }
    }

    /// Whether `inner` still sees the run.
    fn feeding(&self) -> bool {
        self.failed_turn.is_none()
    }
}

impl<O: NavObserver> NavObserver for OrientationGuard<'_, O> {
    type Error = GuardError<O::Error>;
    fn wants_steps(&self) -> bool {
        true
    }
    fn steps_until(&self, op: usize) -> f64 {
        let inner = if self.inner_steps {
            self.inner.steps_until(op)
        } else {
            f64::NEG_INFINITY
        };
        // The turns' windows in navigation time, a sample's slack for
        // where navigation starts (within half a sample of the plan's).
        let nav_start = self.plan.operations.get(op).map_or(0.0, |o| o.nav_start());
        let dt = 1.0 / self.plan.sample_rate_hz;
        inner.max(self.turns.until(op) - nav_start + dt)
    }
    fn on_alignment_sample(&mut self, op: usize, s: &ImuSample) -> Result<(), Self::Error> {
        if !self.feeding() {
            return Ok(());
        }
        self.inner
            .on_alignment_sample(op, s)
            .map_err(GuardError::Inner)
    }
    fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), Self::Error> {
        check_up(self.plan, self.unit, op, a).map_err(GuardError::Orientation)?;
        self.alignments.push(*a);
        if !self.feeding() {
            self.inner_until = f64::NEG_INFINITY;
            return Ok(());
        }
        self.inner.on_alignment(op, a).map_err(GuardError::Inner)?;
        self.inner_until = if self.inner_steps {
            self.inner.steps_until(op)
        } else {
            f64::NEG_INFINITY
        };
        Ok(())
    }
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), Self::Error> {
        self.turns.add(step.op, step.sample);
        if step.t_nav <= self.inner_until {
            self.inner.on_step(step).map_err(GuardError::Inner)?;
        }
        Ok(())
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), Self::Error> {
        if !self.feeding() {
            return Ok(());
        }
        self.inner.on_output(r).map_err(GuardError::Inner)
    }
    fn on_operation_end(&mut self, op: usize) -> Result<(), Self::Error> {
        if let Err(e) = self.turns.verify(op) {
            self.failed_turn.get_or_insert(e);
        }
        if !self.feeding() {
            return Ok(());
        }
        self.inner.on_operation_end(op).map_err(GuardError::Inner)
    }
    fn on_unused(&mut self, unused: &Unused) -> Result<(), Self::Error> {
        if !self.feeding() {
            return Ok(());
        }
        self.inner.on_unused(unused).map_err(GuardError::Inner)
    }
}

/// [`run_plan`] with `observer` inside an [`OrientationGuard`]: the run and
/// its checks, the one way every front end navigates a plan it checks.
pub fn run_checked<I, O>(
    plan: &Plan,
    unit: &UnitSpec,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<Vec<OrientationCheck>, GuardError<O::Error>>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver,
{
    let mut guard = OrientationGuard::new(plan, unit, observer);
    run_plan(plan, samples, opts, &mut guard)?;
    guard.finish().map_err(GuardError::Orientation)
}
