//! What both log formats share once a record is parsed: the nominal
//! sample interval (the median of the first differences), each sample's
//! dt, the time order, exact duplicate rows, gaps, and the physical bounds
//! of a sample. Every irregularity is counted and listed with its line (CSV)
//! or record (binary) in a [`LogSummary`], shared through a [`LogReport`]
//! handle while the samples stream.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

pub use super::record::{Place, RawRecord, Written};
use super::spec::SampleKind;
use super::timing::{self, Stated, Step};
pub use super::timing::{DtMismatch, GAP_FACTOR, MEDIAN_OF, RATE_TOLERANCE};
use super::unit_check::UnitCheck;
use super::LogFormat;
use super::{LogError, OutOfRange, RateTooLow, SampleBounds};
use crate::sample::ImuSample;

/// Who states [`LogOptions::fallback_dt`] when its source is not given.
pub const PLAN_RATE: &str = "the plan's sample_rate_hz";
/// How many gaps, duplicates and outliers a summary lists (all are counted).
pub const LIST_CAP: usize = 100;

/// A source of parsed records (the CSV rows or the binary records): what
/// one log format adds to the checks every log gets.
pub trait RawSource {
    fn next_raw(&mut self) -> Result<Option<RawRecord>, LogError>;
    /// The error of a time that does not increase at record `n`.
    fn non_increasing(&self, n: u64, t: f64, prev: f64) -> LogError;
    /// The error of a sample interval column that is not positive.
    fn bad_dt(&self, n: u64, dt: f64) -> LogError;
    /// The error of a sample interval column that contradicts the time
    /// stamps at record `n`.
    fn dt_mismatch(&self, n: u64, m: &DtMismatch) -> LogError;
    /// What the six values of a record are: increments (Δθ, Δv), or mean
    /// rates (ω̄, f̄), which the stream multiplies by each sample's dt.
    fn kind(&self) -> SampleKind {
        SampleKind::Increments
    }
}

/// Streaming reader of a log in the format of its record source `S`: the
/// samples after the checks of `SampleStream`, and the log's report.
/// Stops after the first error: a stream cannot resynchronise.
pub struct LogReader<S: RawSource> {
    stream: SampleStream<S>,
}

impl<S: RawSource> LogReader<S> {
    pub(crate) fn new(source: S, summary: LogSummary, opts: &LogOptions) -> Result<Self, LogError> {
        LogReader::with_check(source, summary, opts, None)
    }

    /// As [`Self::new`], judging the units on the first second of the log
    /// (see [`UnitCheck`]) before any sample is handed out.
    pub(crate) fn with_check(
        source: S,
        summary: LogSummary,
        opts: &LogOptions,
        check: Option<UnitCheck>,
    ) -> Result<Self, LogError> {
        Ok(LogReader {
            stream: SampleStream::new(source, summary, opts, check)?,
        })
    }

    pub fn path(&self) -> &str {
        &self.stream.path
    }

    pub fn nominal_dt(&self) -> f64 {
        self.stream.nominal_dt
    }

    pub fn report(&self) -> LogReport {
        self.stream.report.clone()
    }

    /// The format's own record source (its header, its columns).
    pub fn source(&self) -> &S {
        &self.stream.source
    }
}

impl<S: RawSource> Iterator for LogReader<S> {
    type Item = Result<ImuSample, LogError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.stream.next_item()
    }
}

/// Where the nominal interval came from.
#[derive(Debug, Clone, PartialEq)]
pub enum IntervalSource {
    /// Given by the caller.
    Given,
    /// Median of this many first time differences.
    Median(usize),
    /// Too few samples to tell: 1 s, or the first sample's dt.
    Default,
}

impl std::fmt::Display for IntervalSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntervalSource::Given => write!(f, "as given"),
            IntervalSource::Median(n) => write!(f, "the median of the first {n} time differences"),
            IntervalSource::Default => write!(f, "too few samples to tell"),
        }
    }
}

/// A run of missing samples: the time jumps from `after_t` (the previous
/// sample) to the interval start `t − dt` of the sample on `line`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    pub line: u64,
    pub after_t: f64,
    pub before_t: f64,
    /// Missing samples at the nominal interval.
    pub missing: u64,
}

/// A row identical to the previous one (time and values), dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct Duplicate {
    pub line: u64,
    pub t: f64,
}

/// A sample beyond the physical bounds, replaced (see [`LogOptions`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Outlier {
    pub line: u64,
    pub t: f64,
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// What reading a log found: the samples, the interval, and every
/// irregularity (the first [`LIST_CAP`] of each kind listed, all counted).
#[derive(Debug, Clone, PartialEq)]
pub struct LogSummary {
    pub path: String,
    pub format: super::LogFormat,
    pub place: Place,
    pub has_dt: bool,
    pub samples: u64,
    pub nominal_dt: f64,
    pub interval_source: IntervalSource,
    pub gaps: Vec<Gap>,
    pub gap_count: u64,
    pub duplicates: Vec<Duplicate>,
    pub duplicate_count: u64,
    pub outliers: Vec<Outlier>,
    pub outlier_count: u64,
    /// Whether the whole log was read.
    pub finished: bool,
}

impl LogSummary {
    /// The gap that ends at the interval start `before_t` (to 1 µs).
    pub fn gap_ending_at(&self, before_t: f64) -> Option<&Gap> {
        self.gaps
            .iter()
            .find(|g| (g.before_t - before_t).abs() < 1e-6)
    }
}

/// A handle on the summary of a log being read (shared with the stream,
/// which may run on another thread).
#[derive(Debug, Clone)]
pub struct LogReport(Arc<Mutex<LogSummary>>);

impl LogReport {
    pub(crate) fn new(summary: LogSummary) -> Self {
        LogReport(Arc::new(Mutex::new(summary)))
    }
    /// The summary so far (complete once the stream has ended).
    pub fn get(&self) -> LogSummary {
        self.0
            .lock()
            .map(|s| s.clone())
            .unwrap_or_else(|p| p.into_inner().clone())
    }
    fn with(&self, f: impl FnOnce(&mut LogSummary)) {
        match self.0.lock() {
            Ok(mut s) => f(&mut s),
            Err(p) => f(&mut p.into_inner()),
        }
    }
}

/// How to read a log.
#[derive(Debug, Clone, Default)]
pub struct LogOptions {
    /// The nominal interval (s); `None`: the median of the first
    /// [`MEDIAN_OF`] time differences. A stated interval must match the
    /// mean of those differences (to [`RATE_TOLERANCE`] and the stamps'
    /// rounding).
    pub nominal_dt: Option<f64>,
    /// Who stated `nominal_dt`, for messages (`--sample-rate-hz`, a log
    /// description's `sample_rate_hz`); `None`: "the caller".
    pub nominal_source: Option<String>,
    /// The physical bounds of a sample; `None`: not checked.
    pub bounds: Option<SampleBounds>,
    /// Beyond the bounds, replace the sample's increments by the previous
    /// sample's rates times its dt (and count it) instead of failing. The
    /// time slot is kept, so navigation sees no gap.
    pub reject_outliers: bool,
    /// The lowest acceptable sample rate (Hz) and why, checked on the
    /// nominal interval before any sample is handed out.
    pub min_rate: Option<(f64, String)>,
    /// The log's description (format, column map, units); `None`: the
    /// description beside the log (`<log>.toml`) when there is one, else
    /// the format detected from the log.
    pub spec: Option<super::spec::LogSpec>,
    /// The interval (s) of the plan the log was recorded for: the nominal
    /// interval of a log whose time stamps cannot give it (the PSINS
    /// float32 layout) when neither `nominal_dt` nor the description's
    /// sample rate is given; like a stated one it must match the first
    /// differences (checked after `min_rate`, whose message says more).
    pub fallback_dt: Option<f64>,
    /// Who states `fallback_dt`, for messages (`sample_rate_hz of the
    /// plan 'x'`); `None`: "the plan's sample_rate_hz".
    pub fallback_source: Option<String>,
}

impl LogOptions {
    /// No checks beyond the format's, with this nominal interval (or the
    /// median when `None`).
    pub fn with_nominal_dt(nominal_dt: Option<f64>) -> LogOptions {
        LogOptions {
            nominal_dt,
            ..LogOptions::default()
        }
    }
}

/// Checks and completes the records of a [`RawSource`] (see the module doc).
struct SampleStream<S: RawSource> {
    source: S,
    path: String,
    place: Place,
    ahead: VecDeque<RawRecord>,
    /// An error met while looking ahead, returned after the records before it.
    ahead_err: Option<LogError>,
    nominal_dt: f64,
    prev: Option<RawRecord>,
    /// Rates (Δθ/dt, Δv/dt) of the last good sample, for replacements.
    last_rates: Option<(Vector3<f64>, Vector3<f64>)>,
    bounds: Option<SampleBounds>,
    reject: bool,
    report: LogReport,
    /// Samples handed out (copied into the report now and then).
    count: u64,
    done: bool,
    /// The records are mean rates, to be multiplied by dt.
    rates: bool,
    /// The records since the last gap, when they carry their dt.
    dt_run: timing::DtRun,
    /// For a log read through a description: what to say of its units
    /// when a sample is beyond the sensor range.
    units_hint: Option<String>,
}

impl<S: RawSource> SampleStream<S> {
    fn new(
        mut source: S,
        summary: LogSummary,
        opts: &LogOptions,
        check: Option<UnitCheck>,
    ) -> Result<Self, LogError> {
        let path = summary.path.clone();
        let mut ahead = VecDeque::new();
        let mut ahead_err = None;
        // The first records' differences give the nominal interval, or
        // check the stated one.
        while ahead.len() <= MEDIAN_OF {
            match source.next_raw() {
                Ok(Some(r)) => ahead.push_back(r),
                Ok(None) => break,
                Err(e) => {
                    ahead_err = Some(e);
                    break;
                }
            }
        }
        let first = timing::first_differences(ahead.iter());
        let (nominal_dt, interval_source) = match opts.nominal_dt {
            Some(d) => {
                if let Some(f) = &first {
                    let by = opts.nominal_source.as_deref().unwrap_or("the caller");
                    let stated = match summary.format {
                        LogFormat::Psins => Stated::Psins,
                        _ => Stated::Caller,
                    };
                    timing::check_stated(&path, stated, d, by, f)
                        .map_err(LogError::RateMismatch)?;
                }
                (d, IntervalSource::Given)
            }
            None => {
                if ahead.is_empty() && ahead_err.is_none() {
                    return Err(LogError::Empty { path });
                }
                match &first {
                    Some(f) => (f.median, IntervalSource::Median(f.count)),
                    None => {
                        let first = ahead.front().and_then(|r| r.dt).filter(|d| *d > 0.0);
                        (first.map_or(1.0, |d| d.min(1.0)), IntervalSource::Default)
                    }
                }
            }
        };
        if let Some((min_hz, why)) = &opts.min_rate {
            let rate = 1.0 / nominal_dt;
            if interval_source != IntervalSource::Default && rate < *min_hz {
                return Err(LogError::RateTooLow(Box::new(RateTooLow {
                    path,
                    rate_hz: rate,
                    interval_s: nominal_dt,
                    source_of: interval_source.to_string(),
                    min_hz: *min_hz,
                    why: why.clone(),
                })));
            }
        }
        if let (Some(d), Some(f)) = (opts.fallback_dt, &first) {
            // The plan's rate, unless it already is the nominal one.
            if opts.nominal_dt != Some(d) {
                let by = opts.fallback_source.as_deref().unwrap_or(PLAN_RATE);
                timing::check_stated(&path, Stated::Plan, d, by, f)
                    .map_err(LogError::RateMismatch)?;
            }
        }
        let place = summary.place;
        if let Some(check) = &check {
            // Read ahead to the end of the first second.
            while ahead_err.is_none() {
                let span = match (ahead.front(), ahead.back()) {
                    (Some(a), Some(b)) => b.t - a.t + nominal_dt,
                    _ => 0.0,
                };
                if span >= super::unit_check::CHECK_WINDOW_S {
                    break;
                }
                match source.next_raw() {
                    Ok(Some(r)) => ahead.push_back(r),
                    Ok(None) => break,
                    Err(e) => ahead_err = Some(e),
                }
            }
            check
                .judge(ahead.iter(), nominal_dt, source.kind(), place)
                .map_err(|e| LogError::Spec(Box::new(e)))?;
        }
        let units_hint = check.as_ref().map(|c| {
            format!(
                "; or the units of {} (field '{}' for an angular rate, '{}' for a specific force) do not match the log",
                c.spec, c.gyro_field, c.accel_field
            )
        });
        let rates = source.kind() == SampleKind::Rates;
        let report = LogReport::new(LogSummary {
            nominal_dt,
            interval_source,
            ..summary
        });
        Ok(SampleStream {
            source,
            path,
            place,
            ahead,
            ahead_err,
            nominal_dt,
            prev: None,
            last_rates: None,
            bounds: opts.bounds.clone(),
            reject: opts.reject_outliers,
            report,
            count: 0,
            done: false,
            rates,
            dt_run: timing::DtRun::default(),
            units_hint,
        })
    }

    fn next_record(&mut self) -> Result<Option<RawRecord>, LogError> {
        if let Some(r) = self.ahead.pop_front() {
            return Ok(Some(r));
        }
        if let Some(e) = self.ahead_err.take() {
            return Err(e);
        }
        self.source.next_raw()
    }

    /// The next sample, with the format's errors for a time that does not
    /// increase and a non-positive dt.
    fn next_sample(&mut self) -> Result<Option<ImuSample>, LogError> {
        loop {
            let r = match self.next_record() {
                Ok(Some(r)) => r,
                Ok(None) => {
                    let n = self.count;
                    self.report.with(|s| {
                        s.samples = n;
                        s.finished = true;
                    });
                    return Ok(None);
                }
                Err(e) => {
                    let n = self.count;
                    self.report.with(|s| s.samples = n);
                    return Err(e);
                }
            };
            if let Some(p) = self.prev {
                if r.t == p.t && r.v == p.v && r.dt == p.dt {
                    self.report.with(|s| {
                        s.duplicate_count += 1;
                        if s.duplicates.len() < LIST_CAP {
                            s.duplicates.push(Duplicate {
                                line: r.line,
                                t: r.t,
                            });
                        }
                    });
                    continue;
                }
                if r.t <= p.t {
                    return Err(self.source.non_increasing(r.line, r.t, p.t));
                }
            }
            let dt = match r.dt {
                Some(d) if d > 0.0 => d,
                Some(d) => return Err(self.source.bad_dt(r.line, d)),
                None => match self.prev {
                    Some(p) if r.t - p.t <= GAP_FACTOR * self.nominal_dt => r.t - p.t,
                    _ => self.nominal_dt,
                },
            };
            if let Some(p) = self.prev {
                // A dt of the record's own is held to the stamps.
                let gap = match r.dt_res() {
                    Some(dt_res) => match timing::judge_step(&p, &r, dt, dt_res, self.nominal_dt) {
                        Step::Contiguous => {
                            if let Some(m) = self.dt_run.add(&p, &r, dt, dt_res, self.nominal_dt) {
                                return Err(self.source.dt_mismatch(r.line, &m));
                            }
                            false
                        }
                        Step::Gap => {
                            self.dt_run.start(&r);
                            true
                        }
                        Step::Mismatch(m) => return Err(self.source.dt_mismatch(r.line, &m)),
                    },
                    None => r.t - dt > p.t + 0.25 * dt,
                };
                if gap {
                    let missing =
                        (((r.t - p.t) / self.nominal_dt).round() as u64).saturating_sub(1);
                    self.report.with(|s| {
                        s.gap_count += 1;
                        if s.gaps.len() < LIST_CAP {
                            s.gaps.push(Gap {
                                line: r.line,
                                after_t: p.t,
                                before_t: r.t - dt,
                                missing,
                            });
                        }
                    });
                }
            }
            let mut s = ImuSample {
                t: r.t,
                dt,
                dtheta: Vector3::new(r.v[0], r.v[1], r.v[2]),
                dv: Vector3::new(r.v[3], r.v[4], r.v[5]),
            };
            if self.rates {
                // Each rate sample is the mean over its interval.
                s.dtheta *= dt;
                s.dv *= dt;
            }
            self.prev = Some(r);
            if let Some(b) = &self.bounds {
                if let Some((quantity, value, limit, unit)) = b.violation(&s) {
                    let out_of_range = || {
                        LogError::OutOfRange(Box::new(OutOfRange {
                            path: self.path.clone(),
                            place: self.place.at(r.line),
                            quantity,
                            value,
                            limit,
                            unit,
                            basis: b.basis.clone(),
                            hint: self.units_hint.clone().unwrap_or_default(),
                        }))
                    };
                    // Rejecting holds the previous rates over this interval
                    // (at rest, the noise level; in a turn, the rate a
                    // sample ago). The first sample has nothing to hold.
                    let held = if self.reject { self.last_rates } else { None };
                    let Some((w, f)) = held else {
                        return Err(out_of_range());
                    };
                    s.dtheta = w * dt;
                    s.dv = f * dt;
                    self.report.with(|sum| {
                        sum.outlier_count += 1;
                        if sum.outliers.len() < LIST_CAP {
                            sum.outliers.push(Outlier {
                                line: r.line,
                                t: r.t,
                                quantity,
                                value,
                                limit,
                            });
                        }
                    });
                }
            }
            self.last_rates = Some((s.dtheta / dt, s.dv / dt));
            self.count += 1;
            if self.count.is_multiple_of(4096) {
                let n = self.count;
                self.report.with(|sum| sum.samples = n);
            }
            return Ok(Some(s));
        }
    }

    /// As [`Self::next_sample`], stopping for good after the first error.
    fn next_item(&mut self) -> Option<Result<ImuSample, LogError>> {
        if self.done {
            return None;
        }
        let r = self.next_sample().transpose();
        if !matches!(r, Some(Ok(_))) {
            self.done = true;
        }
        r
    }
}

impl LogSummary {
    /// An empty summary of a log about to be read.
    pub fn start(path: &str, format: super::LogFormat, place: Place, has_dt: bool) -> Self {
        LogSummary {
            path: path.to_string(),
            format,
            place,
            has_dt,
            samples: 0,
            nominal_dt: f64::NAN,
            interval_source: IntervalSource::Default,
            gaps: Vec::new(),
            gap_count: 0,
            duplicates: Vec::new(),
            duplicate_count: 0,
            outliers: Vec::new(),
            outlier_count: 0,
            finished: false,
        }
    }
}
