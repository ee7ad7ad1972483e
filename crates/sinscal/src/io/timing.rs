//! What a log's time stamps say about its sample interval, and the checks
//! against them: a stated sample rate (the caller's, a log description's,
//! the plan's for a PSINS log) must match the interval of the first
//! records; a `dt` read from each record must match the time since the
//! previous record, or that step must be a gap; and the dt since the last
//! gap must add up to the time the stamps advance.
//!
//! The tolerances come from how precisely the stamps and dt are written
//! ([`RawRecord::t_res`]: half a unit in the last digit of a text, half a
//! float32 ulp, the shortest decimal of an f64), so a log whose stamps are
//! rounded (to 1 ms at 400 Hz, say) is not refused for that rounding,
//! while a log whose stamps carry the digits is held to them. The sum
//! catches what one step cannot: stamps written to 0.01 s cannot tell a
//! dt of 0.0101 s from 0.01 s, but a hundred such dt are 0.01 s too long.

use super::error::RateMismatch;
use super::record::{significant, Place, RawRecord};

/// Number of first time differences whose median is the nominal interval.
pub const MEDIAN_OF: usize = 64;
/// A time difference above this many nominal intervals is a gap.
pub const GAP_FACTOR: f64 = 1.5;
/// How far (relative) a stated interval may be from the mean interval of
/// the first records, beyond the stamps' rounding: ten times the rate
/// error of a crystal oscillator (1e-4), so that a sensor clock drifting
/// against the clock that stamps its samples is not refused, and a 24th of
/// the smallest confusion between nominal rates in use (1000 against
/// 1024 Hz, 2.4 %; 100 against 1000 Hz, the usual slip, is a factor 10).
pub const RATE_TOLERANCE: f64 = 1e-3;

/// The time differences of a log's first records.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FirstDifferences {
    /// The median of the positive differences (the nominal interval when
    /// none is stated), and how many there are.
    pub median: f64,
    pub count: usize,
    /// The mean of the differences that are no gap (at most
    /// [`GAP_FACTOR`] medians), how many, and how far the stamps' writing
    /// may move it: each run of consecutive differences telescopes to its
    /// last stamp minus its first, so the rounding of those two, over the
    /// count.
    pub mean: f64,
    pub mean_of: usize,
    pub uncertainty: f64,
}

/// The differences of `records` (in order), or `None` when no two of them
/// step forward.
pub(crate) fn first_differences<'a>(
    records: impl Iterator<Item = &'a RawRecord> + Clone,
) -> Option<FirstDifferences> {
    let steps = || {
        records
            .clone()
            .zip(records.clone().skip(1))
            .map(|(a, b)| (a, b, b.t - a.t))
    };
    let mut d: Vec<f64> = steps()
        .map(|(_, _, d)| d)
        .filter(|d| *d > 0.0 && d.is_finite())
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let (count, median) = (d.len(), d[d.len() / 2]);
    let (mut sum, mut mean_of, mut rounding) = (0.0, 0usize, 0.0);
    let mut run_end: Option<&RawRecord> = None;
    let mut t_max = 0.0f64;
    for (a, b, d) in steps() {
        t_max = t_max.max(b.t.abs());
        if d > 0.0 && d <= GAP_FACTOR * median {
            if run_end.is_none() {
                rounding += a.t_res();
            }
            sum += d;
            mean_of += 1;
            run_end = Some(b);
        } else if let Some(end) = run_end.take() {
            rounding += end.t_res();
        }
    }
    if let Some(end) = run_end {
        rounding += end.t_res();
    }
    let mean_of_f = mean_of.max(1) as f64;
    Some(FirstDifferences {
        median,
        count,
        mean: sum / mean_of_f,
        mean_of,
        uncertainty: rounding / mean_of_f + 4.0 * f64::EPSILON * t_max,
    })
}

/// Who states an interval, which says how to mend a mismatch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stated {
    /// The caller or a log description, for a log whose stamps can give it.
    Caller,
    /// The caller or a log description, for a PSINS log, which needs one.
    Psins,
    /// The plan the log was recorded for.
    Plan,
}

/// Refuses a stated interval `stated_dt` (s) that the first differences
/// contradict: farther from their mean than [`RATE_TOLERANCE`] of itself
/// plus the stamps' rounding.
pub(crate) fn check_stated(
    path: &str,
    stated: Stated,
    stated_dt: f64,
    stated_by: &str,
    first: &FirstDifferences,
) -> Result<(), Box<RateMismatch>> {
    let tolerance_s = RATE_TOLERANCE * stated_dt + first.uncertainty;
    if first.mean_of == 0 || (first.mean - stated_dt).abs() <= tolerance_s {
        return Ok(());
    }
    let hint = match stated {
        Stated::Psins => {
            "state the log's own rate (a PSINS log needs one: every record gets its interval)"
        }
        Stated::Caller => "state the log's own rate, or leave the rate out: it is then the median of the first 64 time differences",
        Stated::Plan => "give the plan the rate the log was recorded at ([bench] sample_rate_hz), or read the log with the plan it was recorded for",
    };
    Err(Box::new(RateMismatch {
        path: path.to_string(),
        stated_hz: 1.0 / stated_dt,
        stated_dt,
        stated_by: stated_by.to_string(),
        measured_dt: first.mean,
        measured_hz: 1.0 / first.mean,
        count: first.mean_of,
        tolerance_s,
        hint,
    }))
}

/// How a record with its own `dt` follows the previous one.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Step {
    /// Its interval starts where the previous record ends.
    Contiguous,
    /// Time no sample covers, after a step of more than [`GAP_FACTOR`]
    /// nominal intervals.
    Gap,
    /// Its `dt` contradicts the stamps.
    Mismatch(DtMismatch),
}

/// A record's `dt` that does not match the time since the previous record
/// (and that step is no gap), or with which the dt since the last gap no
/// longer add up to the stamps.
#[derive(Debug, Clone, PartialEq)]
pub struct DtMismatch {
    pub dt: f64,
    /// The time since the previous record, from `prev_t` to `t`.
    pub spacing: f64,
    pub prev_t: f64,
    pub t: f64,
    /// How far they may differ: the written precision of the stamps and
    /// of dt, and float rounding (and clock drift for a sum).
    pub tolerance: f64,
    /// The nominal interval (s).
    pub nominal: f64,
    /// For a sum: where it starts and what the dt add up to.
    pub sum: Option<DtSum>,
}

/// The dt of the records after `from_line` (time `from_t`) up to a record,
/// added up.
#[derive(Debug, Clone, PartialEq)]
pub struct DtSum {
    pub from_line: u64,
    pub from_t: f64,
    pub total: f64,
}

impl DtMismatch {
    /// The message after the value, as the format's error shows it
    /// (`place` names its records).
    pub fn message(&self, place: Place) -> String {
        if let Some(sum) = &self.sum {
            let span = self.t - sum.from_t;
            let (word, by) = if sum.total > span {
                ("long", sum.total / span - 1.0)
            } else {
                ("short", 1.0 - sum.total / span)
            };
            return format!(
                "does not add up with the time stamps: the dt after {} (t = {} s) up to here sum to {} s, while the stamps advance {} s; expected the two to agree to within {:.1e} s (the written precision of the stamps and of each dt, {} % of the time for clock drift, and float rounding): dt is {} % too {word}",
                place.at(sum.from_line),
                sum.from_t,
                significant(sum.total, 9),
                significant(span, 9),
                self.tolerance,
                significant(100.0 * RATE_TOLERANCE, 3),
                significant(100.0 * by, 3),
            );
        }
        let what = if self.dt > self.spacing {
            "longer, so the samples' intervals overlap".to_string()
        } else {
            format!(
                "shorter, and a step of {} s is no gap (more than {GAP_FACTOR} nominal intervals of {} s)",
                significant(self.spacing, 9),
                significant(self.nominal, 9)
            )
        };
        format!(
            "does not match the time stamps: expected the time since the previous sample (t {} s → {} s), {} s, to within {:.1e} s (the written precision of the two stamps and of dt, and float rounding); it is {what}",
            self.prev_t,
            self.t,
            significant(self.spacing, 9),
            self.tolerance
        )
    }
}

/// How record `r`, whose interval is its own `dt` (written to `dt_res`),
/// follows `prev`, with `nominal` the log's interval: contiguous when the
/// time since `prev` is `dt` to the precision both are written with; a gap
/// when time is left uncovered after a step of more than [`GAP_FACTOR`]
/// nominal intervals; otherwise a mismatch.
pub(crate) fn judge_step(
    prev: &RawRecord,
    r: &RawRecord,
    dt: f64,
    dt_res: f64,
    nominal: f64,
) -> Step {
    let spacing = r.t - prev.t;
    // Each stamp and dt to half a unit of their last digit; the writer's
    // and this subtraction's rounding a few ulp of t.
    let tolerance = r.t_res() + prev.t_res() + dt_res + 4.0 * f64::EPSILON * (r.t.abs() + dt);
    let uncovered = spacing - dt;
    if uncovered.abs() <= tolerance {
        Step::Contiguous
    } else if uncovered > 0.0 && spacing > GAP_FACTOR * nominal {
        Step::Gap
    } else {
        Step::Mismatch(DtMismatch {
            dt,
            spacing,
            prev_t: prev.t,
            t: r.t,
            tolerance,
            nominal,
            sum: None,
        })
    }
}

/// The records since the last gap of a log whose records carry their dt:
/// their dt must add up to the time the stamps advance, to the rounding of
/// the two stamps at the ends and of every dt, plus [`RATE_TOLERANCE`] of
/// the time (a sensor clock drifting against the clock that stamps it).
#[derive(Debug, Clone, Default)]
pub(crate) struct DtRun {
    /// The first record: its line, time and the rounding of its stamp.
    start: Option<(u64, f64, f64)>,
    total: f64,
    rounding: f64,
}

impl DtRun {
    /// Starts the run at `r` (the first record, or the first after a gap).
    pub fn start(&mut self, r: &RawRecord) {
        *self = DtRun {
            start: Some((r.line, r.t, r.t_res())),
            total: 0.0,
            rounding: 0.0,
        };
    }

    /// Adds `r`, contiguous with the previous record `prev` (see
    /// [`judge_step`]; the run starts at `prev` when none has started), of
    /// interval `dt` written to `dt_res`; the mismatch when the sum no
    /// longer agrees with the stamps.
    pub fn add(
        &mut self,
        prev: &RawRecord,
        r: &RawRecord,
        dt: f64,
        dt_res: f64,
        nominal: f64,
    ) -> Option<DtMismatch> {
        if self.start.is_none() {
            self.start(prev);
        }
        let (from_line, from_t, from_res) = self.start?;
        self.total += dt;
        self.rounding += dt_res;
        let span = r.t - from_t;
        let tolerance = from_res
            + r.t_res()
            + self.rounding
            + RATE_TOLERANCE * span
            + 4.0 * f64::EPSILON * (r.t.abs() + self.total);
        ((self.total - span).abs() > tolerance).then_some(DtMismatch {
            dt,
            spacing: span,
            prev_t: from_t,
            t: r.t,
            tolerance,
            nominal,
            sum: Some(DtSum {
                from_line,
                from_t,
                total: self.total,
            }),
        })
    }
}
