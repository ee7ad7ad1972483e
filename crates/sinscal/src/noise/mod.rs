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

use rayon::prelude::*;

use crate::io::{ImuSample, LogError};
use crate::plan::Plan;

pub use allan::AllanSums;
pub use fit::{Coefficient, NoiseFit, Term};

/// Sensor group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    Gyro,
    Accel,
}

impl SensorKind {
    /// SI unit of each fitted term (JSON `unit`).
    pub fn term_unit(self, t: Term) -> &'static str {
        match (self, t) {
            (SensorKind::Gyro, Term::Quantization) => "rad",
            (SensorKind::Gyro, Term::White) => "rad/sqrt(s)",
            (SensorKind::Gyro, Term::BiasInstability) => "rad/s",
            (SensorKind::Gyro, Term::RandomWalk) => "rad/s/sqrt(s)",
            (SensorKind::Gyro, Term::Ramp) => "rad/s^2",
            (SensorKind::Accel, Term::Quantization) => "m/s",
            (SensorKind::Accel, Term::White) => "m/s/sqrt(s)",
            (SensorKind::Accel, Term::BiasInstability) => "m/s^2",
            (SensorKind::Accel, Term::RandomWalk) => "m/s^2/sqrt(s)",
            (SensorKind::Accel, Term::Ramp) => "m/s^3",
        }
    }

    /// Unit of the Allan deviation (the rate).
    pub fn rate_unit(self) -> &'static str {
        match self {
            SensorKind::Gyro => "rad/s",
            SensorKind::Accel => "m/s^2",
        }
    }

    /// An engineering unit per term and its factor (SI = eng · factor).
    pub fn term_eng_unit(self, t: Term) -> (&'static str, f64) {
        const DEG: f64 = std::f64::consts::PI / 180.0;
        const UG: f64 = 9.806_65e-6;
        match (self, t) {
            (SensorKind::Gyro, Term::Quantization) => ("arcsec", DEG / 3600.0),
            (SensorKind::Gyro, Term::White) => ("deg/sqrt(h)", DEG / 60.0),
            (SensorKind::Gyro, Term::BiasInstability) => ("deg/h", DEG / 3600.0),
            (SensorKind::Gyro, Term::RandomWalk) => ("deg/h/sqrt(h)", DEG / 3600.0 / 60.0),
            (SensorKind::Gyro, Term::Ramp) => ("deg/h^2", DEG / 3600.0 / 3600.0),
            (SensorKind::Accel, Term::Quantization) => ("mm/s", 1e-3),
            (SensorKind::Accel, Term::White) => ("m/s/sqrt(h)", 1.0 / 60.0),
            (SensorKind::Accel, Term::BiasInstability) => ("ug", UG),
            (SensorKind::Accel, Term::RandomWalk) => ("ug/sqrt(h)", UG / 60.0),
            (SensorKind::Accel, Term::Ramp) => ("ug/h", UG / 3600.0),
        }
    }
}

/// The six sensors in output order: names and groups.
pub const SENSORS: [(&str, SensorKind); 6] = [
    ("gyro_x", SensorKind::Gyro),
    ("gyro_y", SensorKind::Gyro),
    ("gyro_z", SensorKind::Gyro),
    ("accel_x", SensorKind::Accel),
    ("accel_y", SensorKind::Accel),
    ("accel_z", SensorKind::Accel),
];

/// A time interval of the log to analyse (absolute times of the log).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub name: String,
    pub start: f64,
    pub end: f64,
}

/// What is wrong with the input of a noise analysis.
#[derive(Debug, thiserror::Error)]
pub enum NoiseError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("{source_name}: {what} has {samples} samples ({duration_s:.1} s): expected at least {needed} samples for {clusters} octave-spaced cluster times with {min_clusters} clusters each at the longest")]
    TooShort {
        source_name: String,
        what: String,
        samples: usize,
        duration_s: f64,
        needed: usize,
        clusters: usize,
        min_clusters: usize,
    },
    #[error("{source_name}: {segment}: non-uniform time base at t = {t} s: interval {interval_s} s, expected {expected_s} s (within 1 %); a log with gaps or jitter must be split into uniform segments")]
    NonUniform {
        source_name: String,
        segment: String,
        t: f64,
        interval_s: f64,
        expected_s: f64,
    },
    #[error("{source_name}: {segment}: motion at t = {t:.3} s: gyro {axis} rate {rate_rad_s:.3e} rad/s away from the segment's median, far above the noise ({noise_rad_s:.3e} rad/s): expected the unit at rest")]
    Motion {
        source_name: String,
        segment: String,
        t: f64,
        axis: char,
        rate_rad_s: f64,
        noise_rad_s: f64,
    },
    #[error("{source_name}: {segment}: mean specific force {f_m_s2:.4} m/s^2, expected about 9.81 m/s^2 at rest: the velocity increments are not in m/s (g·s, mm/s, cm/s?) or the unit was not at rest")]
    Units {
        source_name: String,
        segment: String,
        f_m_s2: f64,
    },
    #[error("{source_name}: no samples inside the segments ({segments}): do the segment times match the log's time base?")]
    NoSegmentData {
        source_name: String,
        segments: String,
    },
}

/// Options of an analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseOptions {
    /// Cluster times per octave (1 = octave spacing).
    pub per_octave: usize,
    /// The longest τ has at least this many non-overlapping clusters.
    pub min_clusters: usize,
    /// Fewest cluster times an analysis accepts.
    pub min_taus: usize,
    /// Nominal sample interval (s); the log's first interval when `None`.
    pub nominal_dt: Option<f64>,
    /// Time trimmed at both ends of each segment (s): turn transients.
    pub margin_s: f64,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        NoiseOptions {
            per_octave: 1,
            min_clusters: 4,
            min_taus: 6,
            nominal_dt: None,
            margin_s: 0.0,
        }
    }
}

/// One sensor's result. `adev_lo`/`adev_hi` is the 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorResult {
    pub name: &'static str,
    pub kind: SensorKind,
    pub tau: Vec<f64>,
    pub adev: Vec<f64>,
    pub adev_lo: Vec<f64>,
    pub adev_hi: Vec<f64>,
    /// EDF used for each interval, and the term whose noise type gave it.
    pub edf: Vec<f64>,
    pub edf_term: Vec<Term>,
    pub fit: Option<NoiseFit>,
}

/// One analysed segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentInfo {
    pub name: String,
    pub start: f64,
    pub end: f64,
    pub samples: usize,
    /// The mean specific force's direction in body axes: "up" at rest.
    pub up_body: [f64; 3],
}

/// The result of an analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseReport {
    pub tau0: f64,
    pub samples: usize,
    pub segments: Vec<SegmentInfo>,
    pub sensors: Vec<SensorResult>,
    /// Findings that do not stop the analysis (e.g. implausible gyro rates).
    pub warnings: Vec<String>,
}

/// Time trimmed at each end of a plan's rest segments against turn
/// transients (s): [`plan_rests`], the report's Allan section.
pub const PLAN_REST_MARGIN_S: f64 = 0.5;

/// Whether a rest of `duration_s` (before trimming [`PLAN_REST_MARGIN_S`]
/// at both ends) at sample interval `tau0` serves the report rule
/// ([`REPORT_MIN_TAUS`]): its own octave cluster times, with
/// [`NoiseOptions::min_clusters`] clusters each, reach
/// [`REPORT_MIN_TAU_S`]. At 100 Hz and at 400 Hz that is a trimmed rest of
/// at least 5.1 s (4 clusters of 1.28 s, the first octave at or above
/// 1 s); a shorter one adds only short-τ terms the alignments already hold.
pub fn rest_long_enough(duration_s: f64, tau0: f64) -> bool {
    let trimmed = duration_s - 2.0 * PLAN_REST_MARGIN_S;
    if !(trimmed > 0.0 && tau0 > 0.0) {
        return false;
    }
    let n = (trimmed / tau0).floor() as usize;
    allan::octave_factors(n + 1, 1, NoiseOptions::default().min_clusters)
        .last()
        .is_some_and(|&m| m as f64 * tau0 >= REPORT_MIN_TAU_S)
}

/// Rest segments of a timed plan: per operation the alignment together
/// with the rest before its first turn ([start, turn_start]), every rest
/// between two turns that is [`rest_long_enough`] at the plan's sample
/// rate, and the rest after the last turn ([turn_end, end]); only the
/// alignments ([start, nav_start]) when `alignments_only`.
pub fn rest_segments(plan: &Plan, alignments_only: bool) -> Vec<Segment> {
    let tau0 = 1.0 / plan.sample_rate_hz;
    let mut out = Vec::new();
    for (k, op) in plan.operations.iter().enumerate() {
        let label = format!("operation {} ({})", k + 1, op.name);
        if alignments_only {
            out.push(Segment {
                name: format!("{label} alignment"),
                start: op.start,
                end: op.nav_start(),
            });
            continue;
        }
        out.push(Segment {
            name: format!("{label} alignment and pre-turn rest"),
            start: op.start,
            end: op.turn_start(),
        });
        let turns = op.turns();
        for (j, pair) in turns.windows(2).enumerate() {
            let (start, end) = (pair[0].1, pair[1].0);
            if rest_long_enough(end - start, tau0) {
                out.push(Segment {
                    name: format!("{label} rest after turn {}", j + 1),
                    start,
                    end,
                });
            }
        }
        if op.end() > op.turn_end() {
            let name = if turns.len() > 1 {
                format!("{label} rest after the last turn ({})", turns.len())
            } else {
                format!("{label} rest after the turn")
            };
            out.push(Segment {
                name,
                start: op.turn_end(),
                end: op.end(),
            });
        }
    }
    out
}

/// The analysis of a calibration log's rests (`sinscal noise --plan`, the
/// report's Allan section): the segments of [`rest_segments`] (alignments,
/// the rests between turns long enough for the report rule, the rests
/// after the last turn), [`PLAN_REST_MARGIN_S`] trimmed at each end
/// against turn transients, at the plan's sample interval. `per_octave` as
/// [`NoiseOptions::per_octave`].
pub fn plan_rests(plan: &Plan, per_octave: usize) -> (Vec<Segment>, NoiseOptions) {
    let opts = NoiseOptions {
        per_octave,
        nominal_dt: Some(1.0 / plan.sample_rate_hz),
        margin_s: PLAN_REST_MARGIN_S,
        ..NoiseOptions::default()
    };
    (rest_segments(plan, false), opts)
}

const CHUNK: usize = 1 << 20;
/// Threshold of the motion check: window-mean rate more than this many
/// noise σ (robust, from the MAD) and more than MOTION_FLOOR from the median.
const MOTION_SIGMAS: f64 = 10.0;
/// 5e-3 rad/s ≈ 0.3 °/s: far below any bench turn, far above the bias
/// wander of a MEMS gyro at rest.
const MOTION_FLOOR_RAD_S: f64 = 5e-3;
const G0: f64 = 9.806_65;

/// Increments of one segment, stored in chunks so that no reallocation
/// doubles the memory of a long log.
#[derive(Debug, Clone)]
struct SegmentData {
    name: String,
    start: f64,
    end: f64,
    n: usize,
    chunks: [Vec<Vec<f64>>; 6],
    sum: [f64; 6],
    dt_sum: f64,
    last_t: Option<f64>,
    first_t: f64,
    window: Vec<[f64; 3]>,
    window_acc: [f64; 3],
    window_dt: f64,
    window_n: usize,
    window_t: Vec<f64>,
}

impl SegmentData {
    fn new(s: &Segment) -> Self {
        SegmentData {
            name: s.name.clone(),
            start: s.start,
            end: s.end,
            n: 0,
            chunks: Default::default(),
            sum: [0.0; 6],
            dt_sum: 0.0,
            last_t: None,
            first_t: f64::NAN,
            window: Vec::new(),
            window_acc: [0.0; 3],
            window_dt: 0.0,
            window_n: 0,
            window_t: Vec::new(),
        }
    }

    fn push(&mut self, s: &ImuSample, window_len: usize) {
        let v = [s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, s.dv.z];
        if self.n.is_multiple_of(CHUNK) {
            for c in &mut self.chunks {
                c.push(Vec::with_capacity(CHUNK));
            }
        }
        for (j, x) in v.iter().enumerate() {
            if let Some(last) = self.chunks[j].last_mut() {
                last.push(*x);
            }
            self.sum[j] += x;
        }
        if self.n == 0 {
            self.first_t = s.t;
        }
        self.n += 1;
        self.dt_sum += s.dt;
        self.last_t = Some(s.t);
        for (acc, x) in self.window_acc.iter_mut().zip(&v) {
            *acc += x;
        }
        self.window_dt += s.dt;
        self.window_n += 1;
        if self.window_n == window_len {
            self.window.push([
                self.window_acc[0] / self.window_dt,
                self.window_acc[1] / self.window_dt,
                self.window_acc[2] / self.window_dt,
            ]);
            self.window_t.push(s.t);
            self.window_acc = [0.0; 3];
            self.window_dt = 0.0;
            self.window_n = 0;
        }
    }

    /// The phase run of channel j into `x` (mean increment removed, which
    /// the second difference ignores but which keeps the sums
    /// well-conditioned), consuming the channel's chunks. `x` is reused
    /// from channel to channel: its pages are touched once per analysis.
    fn take_phase(&mut self, j: usize, x: &mut Vec<f64>) {
        let mean = self.sum[j] / self.n.max(1) as f64;
        x.clear();
        x.reserve(self.n + 1);
        x.push(0.0);
        let mut acc = 0.0;
        for chunk in std::mem::take(&mut self.chunks[j]) {
            x.extend(chunk.iter().map(|v| {
                acc += v - mean;
                acc
            }));
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *m
}

/// Analyses a log: all of it as one static segment (`segments` = `None`)
/// or the given segments, each on its own (samples outside them are
/// skipped; a sample belongs to a segment when its interval lies inside).
pub fn analyse<I>(
    samples: I,
    source_name: &str,
    segments: Option<&[Segment]>,
    opts: &NoiseOptions,
) -> Result<NoiseReport, NoiseError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    collect(samples, source_name, segments, opts)?.analyse(opts)
}

/// A log read into per-segment increments and checked (time base, motion,
/// units): the first half of [`analyse`].
#[derive(Debug, Clone)]
pub struct Collected {
    source_name: String,
    segmented: bool,
    data: Vec<SegmentData>,
    tau0: f64,
    total: usize,
    warnings: Vec<String>,
}

/// Reads and checks a log (see [`analyse`]); memory: 48 bytes a sample.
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

impl Collected {
    /// Allan deviations, intervals and fits (the second half of
    /// [`analyse`]); frees the increments as it goes.
    pub fn analyse(self, opts: &NoiseOptions) -> Result<NoiseReport, NoiseError> {
        let Collected {
            source_name,
            segmented,
            mut data,
            tau0,
            total,
            warnings,
        } = self;
        compute(
            &source_name,
            segmented,
            &mut data,
            tau0,
            total,
            warnings,
            opts,
        )
    }
}

fn compute(
    source_name: &str,
    segmented: bool,
    data: &mut [SegmentData],
    tau0: f64,
    total: usize,
    warnings: Vec<String>,
    opts: &NoiseOptions,
) -> Result<NoiseReport, NoiseError> {
    let longest = data.iter().map(|d| d.n + 1).max().unwrap_or(0);
    let m = allan::octave_factors(longest, opts.per_octave, opts.min_clusters);
    let octaves = allan::octave_factors(longest, 1, opts.min_clusters).len();
    if octaves < opts.min_taus {
        let needed = opts.min_clusters * (1 << (opts.min_taus - 1));
        let d = data.iter().max_by_key(|d| d.n).expect("non-empty");
        return Err(NoiseError::TooShort {
            source_name: source_name.to_string(),
            what: if segmented {
                format!("the longest segment ({})", d.name)
            } else {
                "the log".to_string()
            },
            samples: d.n,
            duration_s: d.n as f64 * tau0,
            needed,
            clusters: opts.min_taus,
            min_clusters: opts.min_clusters,
        });
    }
    // Second-difference sums per channel, segment by segment; each
    // channel's increments are freed as its phase is built.
    let mut sums: Vec<AllanSums> = (0..6).map(|_| AllanSums::new(tau0, m.clone())).collect();
    let mut x = Vec::new();
    for d in data.iter_mut() {
        for (j, s) in sums.iter_mut().enumerate() {
            d.take_phase(j, &mut x);
            let blocks = allan::all_block_sums(&x, &m);
            s.add_blocks(x.len(), &blocks);
        }
    }
    let infos = data
        .iter()
        .map(|d| SegmentInfo {
            name: d.name.clone(),
            start: d.first_t - tau0,
            end: d.last_t.unwrap_or(d.first_t),
            samples: d.n,
            up_body: {
                let f = (d.sum[3].powi(2) + d.sum[4].powi(2) + d.sum[5].powi(2)).sqrt();
                [d.sum[3] / f, d.sum[4] / f, d.sum[5] / f]
            },
        })
        .collect();
    let kernels = fit::Kernels::new(&sums[0]);
    let sensors = sums
        .par_iter()
        .zip(SENSORS.par_iter())
        .map(|(s, &(name, kind))| sensor_result(s, &kernels, name, kind))
        .collect();
    Ok(NoiseReport {
        tau0,
        samples: total,
        segments: infos,
        sensors,
        warnings,
    })
}

/// Motion and units checks of one segment.
fn check_segment(
    d: &SegmentData,
    source_name: &str,
    warnings: &mut Vec<String>,
) -> Result<(), NoiseError> {
    let f = (d.sum[3].powi(2) + d.sum[4].powi(2) + d.sum[5].powi(2)).sqrt() / d.dt_sum;
    if (f - G0).abs() > 0.05 * G0 {
        return Err(NoiseError::Units {
            source_name: source_name.to_string(),
            segment: d.name.clone(),
            f_m_s2: f,
        });
    }
    let w = (d.sum[0].powi(2) + d.sum[1].powi(2) + d.sum[2].powi(2)).sqrt() / d.dt_sum;
    let earth = crate::earth::WGS84_OMEGA;
    if w > 10.0 * earth {
        warnings.push(format!(
            "{source_name}: {}: mean gyro rate {w:.3e} rad/s is {:.0} times the Earth rate at rest: are the angle increments in rad?",
            d.name,
            w / earth
        ));
    }
    if d.window.len() >= 8 {
        for axis in 0..3 {
            let mut v: Vec<f64> = d.window.iter().map(|w| w[axis]).collect();
            let med = median(&mut v);
            let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
            let sigma = 1.4826 * median(&mut dev);
            let limit = (MOTION_SIGMAS * sigma).max(MOTION_FLOOR_RAD_S);
            if let Some((i, w)) = d
                .window
                .iter()
                .enumerate()
                .find(|(_, w)| (w[axis] - med).abs() > limit)
            {
                return Err(NoiseError::Motion {
                    source_name: source_name.to_string(),
                    segment: d.name.clone(),
                    t: d.window_t[i],
                    axis: ['x', 'y', 'z'][axis],
                    rate_rad_s: w[axis] - med,
                    noise_rad_s: sigma,
                });
            }
        }
    }
    Ok(())
}

/// Allan deviation, intervals and fit of one sensor from its pooled sums.
pub fn sensor_result(
    sums: &AllanSums,
    kernels: &fit::Kernels,
    name: &'static str,
    kind: SensorKind,
) -> SensorResult {
    let fit = fit::fit(sums, kernels);
    let avar = sums.avar();
    let tau = sums.tau();
    let mut out = SensorResult {
        name,
        kind,
        tau: Vec::new(),
        adev: Vec::new(),
        adev_lo: Vec::new(),
        adev_hi: Vec::new(),
        edf: Vec::new(),
        edf_term: Vec::new(),
        fit,
    };
    for j in 0..tau.len() {
        if sums.terms[j] == 0 {
            continue;
        }
        let term = out.fit.as_ref().map_or(Term::White, |f| f.dominant(tau[j]));
        let edf = sums.edf(j, term.alpha());
        let (lo, hi) = allan::variance_interval(avar[j], edf, 0.95);
        out.tau.push(tau[j]);
        out.adev.push(avar[j].sqrt());
        out.adev_lo.push(lo.sqrt());
        out.adev_hi.push(hi.sqrt());
        out.edf.push(edf);
        out.edf_term.push(term);
    }
    out
}

/// The rule for the Allan section of a calibration report: the rests are
/// "long enough" when at least [`REPORT_MIN_TAUS`] octave-spaced cluster
/// times have a pooled white-noise EDF (SP 1065 Table 5, white FM, pooled
/// over the segments by Satterthwaite's rule) of at least
/// [`REPORT_MIN_EDF`], and the longest of them is at least
/// [`REPORT_MIN_TAU_S`]. EDF 30 puts the 95 % interval of σ(τ) within
/// −20 % … +34 % of the estimate, so ARW/VRW is known to about ±10 %
/// (the fit pools several τ); τ ≥ 1 s is where ARW/VRW is customarily read
/// and where a bias instability can begin to show. At 400 Hz this needs
/// about 26 s of rest in total, in segments of at least 5 s.
pub const REPORT_MIN_TAUS: usize = 8;
/// See [`REPORT_MIN_TAUS`].
pub const REPORT_MIN_EDF: f64 = 30.0;
/// See [`REPORT_MIN_TAUS`].
pub const REPORT_MIN_TAU_S: f64 = 1.0;

/// How much of an analysis passes the report rule ([`REPORT_MIN_TAUS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adequacy {
    /// Octave cluster times with a pooled white-noise EDF ≥ [`REPORT_MIN_EDF`].
    pub usable_taus: usize,
    /// The longest of them (s); 0 when none.
    pub longest_usable_tau_s: f64,
    pub enough: bool,
}

/// Applies the report rule to the segments of an analysis.
pub fn adequacy(report: &NoiseReport) -> Adequacy {
    let runs: Vec<usize> = report.segments.iter().map(|s| s.samples + 1).collect();
    let longest = runs.iter().copied().max().unwrap_or(0);
    let mut usable = 0;
    let mut tau_max = 0.0f64;
    for m in allan::octave_factors(longest, 1, NoiseOptions::default().min_clusters) {
        if allan::pooled_edf(&runs, m, Term::White.alpha()) >= REPORT_MIN_EDF {
            usable += 1;
            tau_max = tau_max.max(m as f64 * report.tau0);
        }
    }
    Adequacy {
        usable_taus: usable,
        longest_usable_tau_s: tau_max,
        enough: usable >= REPORT_MIN_TAUS && tau_max >= REPORT_MIN_TAU_S,
    }
}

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
    /// Whether the prior lies inside fitted ± 2σ.
    pub agrees: bool,
}

/// Estimates ARW/VRW from the alignment segments of a timed plan and
/// compares them with the unit's prior values (the calibration's noise
/// model). Sensors without a white fit are left out. Reads the log; the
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
                    agrees: (prior - c.value).abs() <= 2.0 * c.sigma,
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

/// Share of the analysed samples in which accelerometer `axis` (0 = x)
/// was horizontal: Σ n_r (1 − u_r²) / Σ n_r, with u_r the axis's
/// component of "up" (the mean specific force) in segment r.
pub fn horizontal_fraction(report: &NoiseReport, axis: usize) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for s in &report.segments {
        let u = s.up_body[axis];
        if u.is_finite() {
            num += s.samples as f64 * (1.0 - u * u);
            den += s.samples as f64;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Quantization-equivalent of a horizontal base vibration: Q_vib² per
/// σ_v² (m/s)². The bench's vibration (the simulator's, and the
/// calibration filter's velocity noise) is a white velocity drawn at the
/// output-rate knots and linear between them; the phase of an
/// accelerometer (Σ Δv) holds that velocity, so at τ a multiple of the
/// knot interval Var(x_{i+2m} − 2x_{i+m} + x_i) = 6σ_v²⟨(1−u)² + u²⟩ =
/// 4σ_v² and σ²(τ) = 2σ_v²/τ², the 3Q²/τ² of quantization with
/// Q² = (2/3)σ_v². On an axis horizontal a share h of the time it is
/// (2/3)·h·σ_v². Between the multiples, from 1.5 knot intervals on, the
/// octave τ agree with it within the fit's interval (tests/allan.rs).
pub const VIBRATION_Q2_PER_SIGMA2: f64 = 2.0 / 3.0;

/// An accelerometer's own quantization: the fitted white phase noise
/// minus the known share of the bench's base vibration (σ_v in m/s; see
/// [`VIBRATION_Q2_PER_SIGMA2`]). `sensor` indexes [`SENSORS`] (3–5).
/// The interval is that of the fitted Q² (σ_v is the bench's stated
/// value, taken as exact).
pub fn quantization_without_vibration(
    report: &NoiseReport,
    sensor: usize,
    vibration_sigma_m_s: f64,
) -> Option<Coefficient> {
    let s = report.sensors.get(sensor)?;
    if s.kind != SensorKind::Accel {
        return None;
    }
    let f = s.fit.as_ref()?;
    let i = Term::Quantization.index();
    let h = horizontal_fraction(report, sensor - 3);
    let c = f.c[i] - VIBRATION_Q2_PER_SIGMA2 * h * vibration_sigma_m_s.powi(2);
    Some(Coefficient::from_square(c, f.c_sigma[i], f.terms[i].fitted))
}

/// The unit-file fragment (TOML, `[noise]` table of docs/formats.md) with
/// the fitted noise: per group the largest value over the three axes (a
/// conservative prior) among those significant at 95 % (value > 2σ);
/// a term significant on no axis is written as 0 (off).
///
/// Base vibration is a velocity noise of the bench, not of the sensor, and
/// belongs to the plan's `[bench] vibration_sigma_m_s`, not to the unit
/// file. On the Allan curve it has the τ⁻² law of quantization, so the
/// curve alone cannot separate the two. With the bench's σ_v given
/// (`vibration_sigma_m_s`), its share is removed from
/// `accel_quantization` ([`quantization_without_vibration`]); without it
/// the fragment says that the term may hold the bench's vibration.
pub fn unit_fragment(
    report: &NoiseReport,
    source_name: &str,
    vibration_sigma_m_s: Option<f64>,
) -> String {
    let significant = |c: Coefficient| (c.value > 2.0 * c.sigma).then_some(c.value);
    let group_max = |kind: SensorKind, t: Term| -> f64 {
        report
            .sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.kind == kind)
            .filter_map(|(k, s)| {
                let c = match (t, vibration_sigma_m_s) {
                    (Term::Quantization, Some(sv)) if kind == SensorKind::Accel => {
                        quantization_without_vibration(report, k, sv)?
                    }
                    _ => s.fit.as_ref()?.get(t),
                };
                significant(c)
            })
            .fold(0.0, f64::max)
    };
    let mut out = String::new();
    out.push_str(&format!(
        "# Noise fitted by sinscal noise from {source_name}: per sensor group the\n# largest of the three axes significant at 95 % (0 = off), SI.\n# Everything else comes from the preset.\n"
    ));
    match vibration_sigma_m_s {
        Some(sv) => out.push_str(&format!(
            "# Bench vibration: sigma_v = {sv:e} m/s (the plan's [bench] vibration_sigma_m_s)\n# is a velocity noise of the bench, not of the sensors. On the Allan\n# curve it is white phase noise, 2*sigma_v^2*h/tau^2 (h: the share of the\n# time an axis is horizontal), the tau^-2 law of quantization; that share\n# was removed from accel_quantization. Horizontal shares x, y, z: {:.3}, {:.3}, {:.3}.\n",
            horizontal_fraction(report, 0),
            horizontal_fraction(report, 1),
            horizontal_fraction(report, 2)
        )),
        None => out.push_str(
            "# accel_quantization is the accelerometers' white phase noise: their\n# quantization and, on a vibrating bench, the bench's base vibration\n# (the same tau^-2 law on the Allan curve, not separable from it). With\n# the bench's vibration sigma given, its share is removed.\n",
        ),
    }
    out.push_str("preset = \"nav\"\n\n[noise]\n");
    out.push_str(&format!(
        "vrw = \"{:e} m/s/sqrt(s)\"\narw = \"{:e} rad/sqrt(s)\"\n",
        group_max(SensorKind::Accel, Term::White),
        group_max(SensorKind::Gyro, Term::White)
    ));
    let rows = [
        (
            "gyro_bias_instability",
            SensorKind::Gyro,
            Term::BiasInstability,
        ),
        (
            "accel_bias_instability",
            SensorKind::Accel,
            Term::BiasInstability,
        ),
        ("gyro_bias_random_walk", SensorKind::Gyro, Term::RandomWalk),
        (
            "accel_bias_random_walk",
            SensorKind::Accel,
            Term::RandomWalk,
        ),
        ("gyro_quantization", SensorKind::Gyro, Term::Quantization),
        ("accel_quantization", SensorKind::Accel, Term::Quantization),
    ];
    for (key, kind, t) in rows {
        out.push_str(&format!(
            "{key} = \"{:e} {}\"\n",
            group_max(kind, t),
            kind.term_unit(t)
        ));
    }
    out
}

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
