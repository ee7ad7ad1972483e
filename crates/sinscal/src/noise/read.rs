//! Reading a log into per-segment increments, checked as they come (time
//! base) and at the end (motion, units): by one call or sample by sample.

use super::check::check_segment;
use super::error::NoiseError;
use super::report::{NoiseOptions, Segment};
use super::segment_data::SegmentData;
use crate::io::{ImuSample, LogError};

/// A log read into per-segment increments and checked (time base, motion,
/// units): the first half of [`analyse`](super::analyse()).
#[derive(Debug, Clone)]
pub struct Collected {
    pub(super) source_name: String,
    pub(super) segmented: bool,
    pub(super) data: Vec<SegmentData>,
    pub(super) tau0: f64,
    pub(super) total: usize,
    pub(super) warnings: Vec<String>,
}

/// Reads and checks a log (see [`analyse`](super::analyse())); memory: 48 bytes a sample.
pub fn collect<I>(
    samples: I,
    source_name: &str,
    segments: Option<&[Segment]>,
    opts: &NoiseOptions,
) -> Result<Collected, NoiseError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    let mut c = Collector::new(source_name, segments, opts);
    for s in samples {
        c.push(&s?);
        if c.is_done() {
            break;
        }
    }
    c.finish()
}

/// The incremental form of [`collect`]: fed one sample at a time by
/// whatever pass reads the log (a navigation observer, a simulation's
/// sink), so that the noise analysis needs no pass of its own. The first
/// problem found is kept and returned by [`Collector::finish`]; samples
/// after it are ignored.
#[derive(Debug)]
pub struct Collector {
    source_name: String,
    segmented: bool,
    segs: Vec<Segment>,
    data: Vec<SegmentData>,
    tau0: Option<f64>,
    window_len: Option<usize>,
    cur: usize,
    total: usize,
    error: Option<NoiseError>,
}

impl Collector {
    /// All of the log as one static segment (`segments` = `None`) or the
    /// given segments, trimmed by `opts.margin_s` at each end.
    pub fn new(source_name: &str, segments: Option<&[Segment]>, opts: &NoiseOptions) -> Self {
        let whole = [Segment {
            name: "log".to_string(),
            start: f64::NEG_INFINITY,
            end: f64::INFINITY,
        }];
        let mut segs: Vec<Segment> = segments.unwrap_or(&whole).to_vec();
        segs.sort_by(|a, b| a.start.total_cmp(&b.start));
        let data = segs
            .iter()
            .map(|s| {
                SegmentData::new(&Segment {
                    name: s.name.clone(),
                    start: s.start + opts.margin_s,
                    end: s.end - opts.margin_s,
                })
            })
            .collect();
        Collector {
            source_name: source_name.to_string(),
            segmented: segments.is_some(),
            segs,
            data,
            tau0: opts.nominal_dt,
            window_len: opts
                .nominal_dt
                .map(|dt| ((0.1 / dt).round() as usize).max(1)),
            cur: 0,
            total: 0,
            error: None,
        }
    }

    /// Whether no later sample can matter (past the last segment, or a
    /// problem was found).
    pub fn is_done(&self) -> bool {
        self.error.is_some() || self.cur >= self.data.len()
    }

    /// Takes one sample (time-ordered; samples outside the segments are
    /// skipped; a sample belongs to a segment when its interval lies inside).
    pub fn push(&mut self, s: &ImuSample) {
        if self.error.is_none() {
            if let Err(e) = self.push_checked(s) {
                self.error = Some(e);
            }
        }
    }

    fn push_checked(&mut self, s: &ImuSample) -> Result<(), NoiseError> {
        // A quarter interval of slack, as the plan's own membership rule.
        let slack = 0.25 * self.tau0.unwrap_or(s.dt);
        while self.cur < self.data.len() && s.t > self.data[self.cur].end + slack {
            self.cur += 1;
        }
        if self.cur == self.data.len() {
            return Ok(());
        }
        let seg = &mut self.data[self.cur];
        if s.t - s.dt < seg.start - slack {
            return Ok(());
        }
        let non_uniform =
            |seg: &SegmentData, interval_s: f64, expected_s: f64| NoiseError::NonUniform {
                source_name: self.source_name.clone(),
                segment: seg.name.clone(),
                t: s.t,
                interval_s,
                expected_s,
            };
        if let Some(last) = seg.last_t {
            let interval = s.t - last;
            let dt0 = match self.tau0 {
                Some(v) => v,
                None => {
                    self.tau0 = Some(interval);
                    self.window_len = Some(((0.1 / interval).round() as usize).max(1));
                    interval
                }
            };
            if interval.is_nan() || interval <= 0.0 || (interval - dt0).abs() > 0.01 * dt0 {
                return Err(non_uniform(seg, interval, dt0));
            }
        }
        if let Some(dt0) = self.tau0 {
            if (s.dt - dt0).abs() > 0.01 * dt0 {
                return Err(non_uniform(seg, s.dt, dt0));
            }
        }
        seg.push(s, self.window_len.unwrap_or(40));
        self.total += 1;
        Ok(())
    }

    /// The increments read, checked for motion and units; or the first
    /// problem found.
    pub fn finish(self) -> Result<Collected, NoiseError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        let Collector {
            source_name,
            segmented,
            segs,
            mut data,
            tau0,
            total,
            ..
        } = self;
        data.retain(|d| d.n > 0);
        if data.is_empty() {
            return Err(NoiseError::NoSegmentData {
                source_name,
                segments: segs
                    .iter()
                    .map(|s| format!("{} [{}, {}] s", s.name, s.start, s.end))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let tau0 = tau0.unwrap_or(data[0].dt_sum / data[0].n as f64);
        let mut warnings = Vec::new();
        for d in &data {
            check_segment(d, &source_name, &mut warnings)?;
        }
        Ok(Collected {
            source_name,
            segmented,
            data,
            tau0,
            total,
            warnings,
        })
    }
}
