//! The run over a plan: each operation's alignment and navigation over a
//! time-ordered sample stream, the samples' membership, gaps and coverage.

use nalgebra::Vector3;

use super::align::{check_units, AlignAccumulator};
use super::error::NavError;
use super::observer::{NavObserver, NavRecord, StepView, Unused};
use super::strapdown::Navigator;
use crate::imu::AlignmentMode;
use crate::io::{ImuSample, LogError};
use crate::plan::Plan;

/// Options of the per-operation run.
#[derive(Debug, Clone, Copy)]
pub struct NavOptions {
    pub mode: AlignmentMode,
    /// Check |f̄| against g at each alignment (catches unit mistakes).
    pub check_units: bool,
}

impl Default for NavOptions {
    fn default() -> Self {
        NavOptions {
            mode: AlignmentMode::SelfAlign,
            check_units: true,
        }
    }
}

struct OpState {
    align: AlignAccumulator,
    nav: Option<Navigator>,
    last_t: Option<f64>,
    last_dt: f64,
    covered: f64,
    next_out: f64,
    /// Where navigation starts: the end of the last alignment sample.
    t0: f64,
    /// Increments of the last alignment sample (valid once `align` has
    /// one; navigation never starts without).
    last_sample: (Vector3<f64>, Vector3<f64>),
}

/// Runs alignment and navigation for every operation of the plan over a
/// time-ordered stream of samples. Samples outside operations are skipped.
/// Stops at the first error of the log, the navigation or the observer.
///
/// Timing: a sample belongs to the operation, to its alignment or to its
/// navigation by the midpoint of its interval (t − dt/2), so a plan whose
/// times fall on the log's sample instants is half a sample away from
/// every change of which samples are used. The outputs are counted from
/// where navigation starts in the data (the end of the last alignment
/// sample), every `1/output_rate_hz` to the nearest sample: the choice of
/// output samples does not move with the plan's times at all, and the error
/// model's intervals are exactly the integrated ones. (Outputs at
/// `nav_start + m/output_rate_hz` within a quarter sample would all move
/// one sample for a timeline 0.7 ms later at 400 Hz.)
///
/// On x86-64 CPUs with AVX2 the same code (with the strapdown step and
/// whatever of the observer inlines into it) runs compiled for AVX2: its
/// three-operand instructions spare most of SSE2's register copies, and
/// every floating-point operation is the same IEEE operation in the same
/// order (no fused multiply-add), so the navigation is the same bit for bit
/// (`nav::tests::avx2_and_baseline_builds_agree_to_the_bit`).
pub fn run_plan<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { run_plan_avx2(plan, samples, opts, observer) };
        }
    }
    run_plan_body(plan, samples, opts, observer)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_plan_avx2<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    run_plan_body(plan, samples, opts, observer)
}

/// [`run_plan`] as compiled for the baseline x86-64 (SSE2) or for AVX2.
#[inline(always)]
pub(super) fn run_plan_body<I, O>(
    plan: &Plan,
    samples: I,
    opts: NavOptions,
    observer: &mut O,
) -> Result<(), O::Error>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let ops = &plan.operations;
    // (start, navigation start, end) of each operation, once: `end()`
    // walks the operation's turns.
    let bounds: Vec<(f64, f64, f64)> = ops
        .iter()
        .map(|op| (op.start, op.nav_start(), op.end()))
        .collect();
    let wants_steps = observer.wants_steps();
    let out_dt = 1.0 / plan.output_rate_hz;
    let mut k = 0usize;
    let mut st: Option<OpState> = None;
    let new_state = || OpState {
        align: AlignAccumulator::default(),
        nav: None,
        last_t: None,
        last_dt: 0.0,
        covered: 0.0,
        next_out: 0.0,
        t0: 0.0,
        last_sample: (Vector3::zeros(), Vector3::zeros()),
    };
    let mut samples = samples.into_iter();
    let mut unused = Unused::default();
    // A sample handed back by one of the phase loops below (the first it
    // did not take), to go through the full checks here.
    let mut carried: Option<ImuSample> = None;
    loop {
        let s = match carried.take() {
            Some(s) => s,
            None => match samples.next() {
                Some(s) => s.map_err(NavError::from)?,
                None => break,
            },
        };
        if k >= ops.len() {
            unused.add(k, &s);
            break;
        }
        // Gaps: a quarter interval of timing jitter. Boundaries: the
        // sample's midpoint (half an interval).
        let tol = 0.25 * s.dt;
        let half = 0.5 * s.dt;
        // Move past operations that end before this sample.
        while k < ops.len() && s.t > bounds[k].2 + half {
            finish_operation(plan, k, st.take(), observer)?;
            k += 1;
        }
        if k >= ops.len() {
            unused.add(k, &s);
            break;
        }
        let (op_start, nav_start, _) = bounds[k];
        if s.t - s.dt < op_start - half {
            unused.add(k, &s);
            continue; // before this operation (or mostly before its start)
        }
        let state = st.get_or_insert_with(new_state);
        if let Some(prev) = state.last_t {
            if s.t - s.dt > prev + tol {
                return Err(NavError::Gap {
                    op: k + 1,
                    from: prev,
                    to: s.t - s.dt,
                }
                .into());
            }
        }
        state.last_t = Some(s.t);
        state.last_dt = s.dt;
        state.covered += s.dt;
        if s.t <= nav_start + half {
            observer.on_alignment_sample(k, &s)?;
            state.align.add(&s);
            state.last_sample = (s.dtheta, s.dv);
            state.t0 = s.t;
            carried = align_phase(&mut samples, k, bounds[k], state, observer)?;
            continue;
        }
        if state.nav.is_none() {
            let nav = start_navigation(plan, k, state, opts, observer)?;
            state.nav = Some(nav);
        }
        let mut nav = state.nav.take().expect("navigator started above");
        let phase = Phase {
            op: k,
            bounds: bounds[k],
            steps_until: if wants_steps {
                observer.steps_until(k)
            } else {
                f64::NEG_INFINITY
            },
            out_dt,
        };
        let taken = nav_sample(&phase, &s, state, &mut nav, observer)
            .and_then(|()| nav_phase(&mut samples, &phase, state, &mut nav, observer));
        state.nav = Some(nav);
        carried = taken?;
    }
    while k < ops.len() {
        finish_operation(plan, k, st.take(), observer)?;
        k += 1;
    }
    // The rest of the log, counted only: a record past the plan that
    // cannot be read ends the count, not the run.
    for s in samples {
        match s {
            Ok(s) => unused.add(k, &s),
            Err(e) => {
                unused.unread = Some(e.to_string());
                break;
            }
        }
    }
    observer.on_unused(&unused)
}

/// What the phase loops need of the operation they are in.
struct Phase {
    op: usize,
    /// (start, navigation start, end) of the operation.
    bounds: (f64, f64, f64),
    /// The observer sees the steps up to this navigation time
    /// ([`NavObserver::steps_until`]; −∞: none).
    steps_until: f64,
    out_dt: f64,
}

/// Whether `s` is the plain next sample of the phase the operation is in:
/// inside the operation (by its midpoint), no gap after `prev`, and on the
/// alignment side of the navigation start (`align`) or after it. Exactly
/// the tests of [`run_plan`]'s loop, so a sample it refuses goes there and
/// meets the same decision (or error) as it would have.
#[inline(always)]
fn in_phase(
    s: &ImuSample,
    prev: f64,
    (op_start, nav_start, end): (f64, f64, f64),
    align: bool,
) -> bool {
    let half = 0.5 * s.dt;
    let begin = s.t - s.dt;
    // The tests on which the loop acts otherwise; a NaN time fails each of
    // them there and here alike.
    let refused = s.t > end + half
        || begin < op_start - half
        || begin > prev + 0.25 * s.dt
        || (s.t <= nav_start + half) != align;
    !refused
}

/// The alignment samples of operation `k` after its first, until one that
/// is not (returned, for [`run_plan`]'s loop) or the end of the stream.
#[inline(always)]
fn align_phase<I, O>(
    samples: &mut I,
    k: usize,
    bounds: (f64, f64, f64),
    state: &mut OpState,
    observer: &mut O,
) -> Result<Option<ImuSample>, O::Error>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let Some(prev) = state.last_t else {
        return Ok(None); // not reached: the loop has just set it
    };
    // In locals, written back once: the state's fields would be stored at
    // every sample.
    let mut last: Option<ImuSample> = None;
    let mut prev = prev;
    let mut covered = state.covered;
    let mut align = state.align.clone();
    let mut out = None;
    let mut result = Ok(());
    for s in samples.by_ref() {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                result = Err(NavError::from(e).into());
                break;
            }
        };
        if !in_phase(&s, prev, bounds, true) {
            out = Some(s);
            break;
        }
        if let Err(e) = observer.on_alignment_sample(k, &s) {
            result = Err(e);
            break;
        }
        align.add(&s);
        covered += s.dt;
        prev = s.t;
        last = Some(s);
    }
    if let Some(s) = last {
        state.last_sample = (s.dtheta, s.dv);
        state.t0 = s.t;
        state.last_dt = s.dt;
        state.last_t = Some(s.t);
    }
    state.covered = covered;
    state.align = align;
    result.map(|()| out)
}

/// One navigation sample: the step, the observer's view of it, the output
/// when one is due.
#[inline(always)]
fn nav_sample<O: NavObserver + ?Sized>(
    phase: &Phase,
    s: &ImuSample,
    state: &mut OpState,
    nav: &mut Navigator,
    observer: &mut O,
) -> Result<(), O::Error> {
    let t_nav = s.t - state.t0;
    if t_nav <= phase.steps_until {
        let before = nav.quaternion();
        nav.step(s);
        observer.on_step(&StepView {
            op: phase.op,
            sample: s,
            quaternion_before: before,
            t_nav,
        })?;
    } else {
        nav.step(s);
    }
    if t_nav >= state.next_out - 0.5 * s.dt {
        emit(observer, phase.op, s.t, t_nav, nav)?;
        state.next_out += phase.out_dt;
    }
    Ok(())
}

/// The navigation samples of an operation after the one [`run_plan`]'s
/// loop has stepped, until one that is not (returned) or the end of the
/// stream.
#[inline(always)]
fn nav_phase<I, O>(
    samples: &mut I,
    phase: &Phase,
    state: &mut OpState,
    nav: &mut Navigator,
    observer: &mut O,
) -> Result<Option<ImuSample>, O::Error>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    O: NavObserver + ?Sized,
{
    let Some(mut prev) = state.last_t else {
        return Ok(None); // not reached: the loop has just set it
    };
    let mut covered = state.covered;
    let mut last_dt = state.last_dt;
    let mut out = None;
    let mut result = Ok(());
    for s in samples.by_ref() {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                result = Err(NavError::from(e).into());
                break;
            }
        };
        if !in_phase(&s, prev, phase.bounds, false) {
            out = Some(s);
            break;
        }
        last_dt = s.dt;
        covered += s.dt;
        prev = s.t;
        if let Err(e) = nav_sample(phase, &s, state, nav, observer) {
            result = Err(e);
            break;
        }
    }
    state.last_t = Some(prev);
    state.last_dt = last_dt;
    state.covered = covered;
    result.map(|()| out)
}

fn emit<O: NavObserver + ?Sized>(
    observer: &mut O,
    op: usize,
    t: f64,
    t_nav: f64,
    nav: &Navigator,
) -> Result<(), O::Error> {
    let (x_e, x_n) = nav.position_en();
    observer.on_output(&NavRecord {
        t,
        t_nav,
        op,
        v_e: nav.v.x,
        v_n: nav.v.y,
        x_e,
        x_n,
        attitude: nav.quaternion(),
    })
}

fn start_navigation<O: NavObserver + ?Sized>(
    plan: &Plan,
    k: usize,
    state: &mut OpState,
    opts: NavOptions,
    observer: &mut O,
) -> Result<Navigator, O::Error> {
    let op = &plan.operations[k];
    if state.align.samples == 0 || state.align.duration < 0.5 * op.align_s {
        return Err(NavError::Incomplete {
            op: k + 1,
            covered: state.align.duration,
            expected: op.align_s,
            last: state.last_t.unwrap_or(op.start),
        }
        .into());
    }
    let a = state.align.finish(opts.mode, &op.initial);
    if opts.check_units {
        check_units(k, &a, plan.gravity)?;
    }
    observer.on_alignment(k, &a)?;
    let mut nav = Navigator::new(plan.site, plan.gravity, &a.attitude);
    // `align.samples > 0` (checked above), so `last_sample` is set.
    nav.set_previous(state.last_sample.0, state.last_sample.1);
    emit(observer, k, state.t0, 0.0, &nav)?;
    state.next_out = 1.0 / plan.output_rate_hz;
    Ok(nav)
}

fn finish_operation<O: NavObserver + ?Sized>(
    plan: &Plan,
    k: usize,
    state: Option<OpState>,
    observer: &mut O,
) -> Result<(), O::Error> {
    let op = &plan.operations[k];
    let Some(state) = state else {
        return Err(NavError::MissingOperation {
            op: k + 1,
            start: op.start,
            end: op.end(),
        }
        .into());
    };
    let expected = op.end() - op.start;
    let last = state.last_t.unwrap_or(op.start);
    if state.nav.is_none() || last < op.end() - 1.5 * state.last_dt {
        return Err(NavError::Incomplete {
            op: k + 1,
            covered: state.covered,
            expected,
            last,
        }
        .into());
    }
    observer.on_operation_end(k)
}
