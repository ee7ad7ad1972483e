//! Automatic segmentation: the timeline of a log whose plan gives only the
//! order of the operations, found from the data in one streaming pass.
//!
//! What the data shows of each operation (docs/plan.md): a stretch of samples
//! without gaps, at rest (alignment, then the pre-turn navigation), one turn,
//! at rest again (navigation). Between operations the unit is re-oriented
//! and the log has a gap in its time stamps. So:
//!
//! - **Operations** are the runs of samples between gaps in the time stamps
//!   (a sample whose interval (t − dt, t] starts more than a quarter
//!   interval after the previous sample's t, as in [`crate::nav::run_plan`]).
//! - **Rest and motion.** Each sample's mean rate ω = Δθ/dt is compared with
//!   the mean rate of the rest before the turn, ω̄_rest (Earth rate plus gyro
//!   bias, both constant in the body frame while at rest). A sample moves
//!   when |ω − ω̄_rest| exceeds `k_Ω·Ω + k_σ·σ`: σ is the per-axis noise of
//!   one sample's rate, learnt at rest from successive differences
//!   (var(ω_i − ω_{i−1}) = 2σ² per axis), and the Earth-rate term, with k_Ω = 3,
//!   covers the change of the Earth rate's body components by the turn itself
//!   (at most 2Ω), so that the rest after the turn is not taken for motion.
//!   A turn is detected at the first of `confirm_samples` consecutive
//!   moving samples and ends at the end of the last moving sample followed
//!   by `settle_s` of rest. Its angle is the integrated |Δθ − ω̄_rest·dt|
//!   over it.
//! - **Turn start.** The rate crosses the threshold only some time after
//!   the bench starts: threshold/θ̈, i.e. 62 ms for a MEMS unit at 10 °/s²,
//!   and the whole timeline would shift by that much. The plan's profile
//!   says the rate grows linearly from zero during its acceleration phase,
//!   so the excess rates of the samples in that phase, projected on their
//!   common direction (the turn axis in body axes), are fitted with a
//!   straight line, which is extrapolated back to zero rate. The slope is
//!   fitted (it carries the gyro scale-factor error, 3e-3 for a MEMS unit,
//!   which with the plan's slope would bias the start by 3 ms over a 2 s
//!   phase); the plan's θ̈ is used when the fitted slope is not within a
//!   factor two of it, or when fewer than three samples are available.
//! - **Matching.** Segment k is operation k of the plan: as many turns as
//!   the operation has steps of non-zero angle (none when every angle is
//!   0), in order, each with the planned |angle| within tolerance and a
//!   duration the plan profile's within [`crate::errmodel::TURN_MARGIN_S`]
//!   (the error model's turn windows rely on it), at least
//!   `pre_s + min_align_fraction·align_s` at rest before the first and
//!   `min_nav_fraction·nav_s` after the last (and `min_nav_fraction` of each
//!   planned rest between turns). ω̄_rest is learnt before the first turn;
//!   a body-axis turn changes the Earth rate's body components by at most
//!   2Ω, inside the threshold.
//!
//! The operation start written into the plan is the found first turn start
//! minus `align_s + pre_s` (and the planned zero-angle steps before it), so
//! the plan's turns line up with the data's even when the first samples of
//! an operation are missing; the rest before each later turn is set so that
//! the turn starts where it was found; `nav_s` (the last rest) is shortened
//! where the log ends before the planned end (missing last samples).

use std::fmt;

use nalgebra::Vector3;

use crate::earth::WGS84_OMEGA;
use crate::io::{ImuSample, LogError};
use crate::motion::Shape;
use crate::plan::{Plan, PlanError};

/// Thresholds and tolerances of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// k_Ω: motion threshold in Earth rates (> 2: the turn changes the Earth
    /// rate's body components by up to 2Ω).
    pub earth_rate_multiple: f64,
    /// k_σ: motion threshold in per-sample rate noise σ.
    pub noise_multiple: f64,
    /// Consecutive moving samples that make a turn.
    pub confirm_samples: usize,
    /// Rest after the last moving sample that ends a turn (s).
    pub settle_s: f64,
    /// Rest at the start of an operation used to learn ω̄_rest and σ before
    /// motion is looked for (s; at least 20 samples).
    pub warmup_s: f64,
    /// Least rest before the turn, as a fraction of `align_s` (beyond
    /// `pre_s`). The navigator needs half the alignment: keep it ≥ 0.5.
    pub min_align_fraction: f64,
    /// Least rest after the turn, as a fraction of `nav_s`.
    pub min_nav_fraction: f64,
    /// Turn-angle tolerance: `angle_tol_deg + angle_tol_fraction·|angle|`.
    pub angle_tol_deg: f64,
    pub angle_tol_fraction: f64,
    /// Largest difference between the found and the planned turn duration (s).
    pub turn_duration_tol_s: f64,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            earth_rate_multiple: 3.0,
            noise_multiple: 6.0,
            confirm_samples: 3,
            settle_s: 0.5,
            warmup_s: 0.5,
            min_align_fraction: 0.5,
            min_nav_fraction: 0.5,
            angle_tol_deg: 2.0,
            angle_tol_fraction: 0.03,
            turn_duration_tol_s: crate::errmodel::TURN_MARGIN_S,
        }
    }
}

/// A turn found in the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoundTurn {
    /// Start of the motion (s): the plan's acceleration ramp fitted to the
    /// first moving samples and extrapolated to zero rate (module docs);
    /// the start of the first moving sample's interval without a ramp.
    pub start: f64,
    /// End of the last moving sample (s).
    pub end: f64,
    /// Integrated |Δθ − ω̄_rest·dt| (rad, ≥ 0).
    pub angle: f64,
    /// Largest |ω − ω̄_rest| (rad/s).
    pub peak_rate: f64,
}

impl FoundTurn {
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
}

/// A run of samples between gaps, with what was found in it.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundSegment {
    /// Start of the first sample's interval (s).
    pub first: f64,
    /// End of the last sample (s).
    pub last: f64,
    pub samples: usize,
    /// Interval of the last sample (s).
    pub dt: f64,
    pub turns: Vec<FoundTurn>,
    /// ω̄_rest (body, rad/s): Earth rate plus gyro bias.
    pub rest_rate: Vector3<f64>,
    /// σ of one sample's rate per axis at rest (rad/s).
    pub noise_rate: f64,
    /// The motion threshold used (rad/s).
    pub threshold: f64,
}

impl FoundSegment {
    fn summary(&self) -> String {
        let turns: Vec<String> = self
            .turns
            .iter()
            .map(|t| {
                format!(
                    "turn of {:.1}° at {:.3}–{:.3} s",
                    t.angle.to_degrees(),
                    t.start,
                    t.end
                )
            })
            .collect();
        format!(
            "{:.3}–{:.3} s ({} samples{}{})",
            self.first,
            self.last,
            self.samples,
            if turns.is_empty() { ", no turn" } else { ", " },
            turns.join(", ")
        )
    }
}

/// Found versus planned, for one operation.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationReport {
    pub name: String,
    pub segment: FoundSegment,
    /// The (first) turn matched to the plan's (None for a zero-angle
    /// operation).
    pub turn: Option<FoundTurn>,
    /// Every turn matched, in order.
    pub turns: Vec<FoundTurn>,
    /// Alignment start written into the plan (s).
    pub start: f64,
    /// Rest from the first sample to the turn (s; without a turn, at most
    /// align_s + pre_s) and the plan's align_s + pre_s.
    pub rest_before_s: f64,
    pub planned_rest_before_s: f64,
    pub planned_angle_deg: f64,
    pub planned_turn_s: f64,
    /// Rest from the last turn's end to the last sample (s) and the plan's
    /// nav_s.
    pub rest_after_s: f64,
    pub planned_nav_s: f64,
    /// nav_s written into the plan (shorter when the log ends early).
    pub nav_s: f64,
}

/// The result: the plan with the found timeline, and the report.
#[derive(Debug, Clone)]
pub struct Segmentation {
    pub plan: Plan,
    pub operations: Vec<OperationReport>,
}

impl fmt::Display for Segmentation {
    /// One line per operation: found (planned) times in s, angles in deg.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:>3} {:>12} {:>12} {:>19} {:>17} {:>15} {:>19}",
            "op",
            "first (s)",
            "start (s)",
            "rest before (s)",
            "turn (deg)",
            "turn (s)",
            "rest after (s)"
        )?;
        for (k, r) in self.operations.iter().enumerate() {
            let (angle, dur) = match r.turn {
                Some(t) => (t.angle.to_degrees(), t.duration()),
                None => (0.0, 0.0),
            };
            writeln!(
                f,
                "{:>3} {:>12.3} {:>12.3} {:>9.3} ({:>7.1}) {:>7.2} ({:>7.1}) {:>6.2} ({:>6.2}) {:>9.3} ({:>7.1})",
                k + 1,
                r.segment.first,
                r.start,
                r.rest_before_s,
                r.planned_rest_before_s,
                angle,
                r.planned_angle_deg.abs(),
                dur,
                r.planned_turn_s,
                r.rest_after_s,
                r.planned_nav_s
            )?;
        }
        Ok(())
    }
}

/// What did not match; operations are numbered from 1.
#[derive(Debug, thiserror::Error)]
pub enum SegmentError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("the log has no samples")]
    Empty,
    #[error("found {found} operations (runs of samples between gaps in the time stamps), the plan has {expected}:\n  {}", .segments.join("\n  "))]
    OperationCount {
        found: usize,
        expected: usize,
        /// One line per found run of samples.
        segments: Vec<String>,
    },
    #[error("operation {op}: no turn found in {first:.3}–{last:.3} s, the plan says {planned_deg}° (motion threshold {threshold:.3e} rad/s)")]
    NoTurn {
        op: usize,
        first: f64,
        last: f64,
        planned_deg: f64,
        threshold: f64,
    },
    #[error("operation {op}: found {} turn(s) ({}), the plan says {}", .found_deg.len(), degrees(.found_deg), planned_turns(.planned_deg))]
    TurnCount {
        op: usize,
        found_deg: Vec<f64>,
        /// The plan's non-zero turn angles (deg).
        planned_deg: Vec<f64>,
    },
    #[error("operation {op}{which}: found a turn of {found_deg:.1}°, the plan says {planned_deg}° (tolerance ±{tol_deg:.1}°)")]
    TurnAngle {
        op: usize,
        /// Empty for a one-turn operation, else `, turn j of n`.
        which: String,
        found_deg: f64,
        planned_deg: f64,
        tol_deg: f64,
    },
    #[error("operation {op}{which}: the turn at {start:.3} s lasts {found_s:.2} s, the plan's profile {planned_s:.2} s: give the turn's rate_deg_s, accel_deg_s2 or duration_s in the plan")]
    TurnDuration {
        op: usize,
        which: String,
        start: f64,
        found_s: f64,
        planned_s: f64,
    },
    #[error("operation {op}, turn {turn}: it starts {found_s:.3} s after the end of the previous turn, the plan's rest there is {planned_s} s, which needs at least {needed_s:.3} s")]
    ShortStepRest {
        op: usize,
        turn: usize,
        found_s: f64,
        planned_s: f64,
        needed_s: f64,
    },
    #[error("operation {op}: only {found_s:.3} s at rest before the turn at {turn_start:.3} s; the plan has align_s = {align_s} s and pre_s = {pre_s} s, which needs at least {needed_s:.3} s")]
    ShortRest {
        op: usize,
        turn_start: f64,
        found_s: f64,
        needed_s: f64,
        align_s: f64,
        pre_s: f64,
    },
    #[error("operation {op}: only {found_s:.3} s of data after {after}; the plan has nav_s = {nav_s} s, which needs at least {needed_s:.3} s")]
    ShortNav {
        op: usize,
        /// Where navigation at rest begins in the data.
        after: String,
        found_s: f64,
        needed_s: f64,
        nav_s: f64,
    },
    #[error("operation {op}: its alignment would start at {start:.3} s (align_s + pre_s before the turn), before operation {} ends at {prev_end:.3} s", .op - 1)]
    Overlap {
        op: usize,
        start: f64,
        prev_end: f64,
    },
    #[error("the segmented plan is invalid: {0}")]
    Plan(#[from] PlanError),
}

fn degrees(v: &[f64]) -> String {
    v.iter()
        .map(|d| format!("{d:.1}°"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn planned_turns(deg: &[f64]) -> String {
    match deg {
        [] => "no turn (angle 0)".to_string(),
        [d] => format!("one turn of {d}°"),
        many => format!("{} turns ({})", many.len(), degrees(many)),
    }
}

// ------------------------------------------------------------ detection

/// The turn in progress.
#[derive(Debug, Clone, Copy)]
struct OpenTurn {
    start: f64,
    last_moving: f64,
    angle: f64,
    /// Angle of the rest samples since the last moving one (added back if
    /// motion resumes before `settle_s`).
    pending: f64,
    peak: f64,
}

/// The plan's turn profile where the rate grows linearly: |θ̈| (rad/s²)
/// and the duration of the acceleration phase (s).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ramp {
    accel: f64,
    t_accel: f64,
}

/// Least-squares start of a linear ramp. `samples`: (end time, dt, excess
/// rate vector) of the first moving samples; `guess`: first estimate of the
/// start. Two passes: each keeps the samples wholly inside the acceleration
/// phase of the current estimate (the one straddling the start has a
/// quadratic mean rate and is left out), and fits r = a·(t_mid − t₀).
fn fit_ramp_start(samples: &[(f64, f64, Vector3<f64>)], ramp: Ramp, guess: f64) -> Option<f64> {
    let axis = samples
        .iter()
        .fold(Vector3::zeros(), |a, (_, dt, e)| a + e * *dt)
        .try_normalize(0.0)?;
    let mut t0 = guess;
    for _ in 0..2 {
        let (mut n, mut st, mut sr, mut stt, mut str_) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (t, dt, e) in samples {
            if *t - *dt < t0 || *t > t0 + 0.9 * ramp.t_accel {
                continue;
            }
            let (tm, r) = (*t - 0.5 * *dt, e.dot(&axis));
            n += 1.0;
            st += tm;
            sr += r;
            stt += tm * tm;
            str_ += tm * r;
        }
        if n < 3.0 {
            return None;
        }
        let (mt, mr) = (st / n, sr / n);
        let var_t = stt / n - mt * mt;
        let slope = (str_ / n - mt * mr) / var_t;
        let a = if var_t > 0.0 && slope > 0.5 * ramp.accel && slope < 2.0 * ramp.accel {
            slope
        } else {
            ramp.accel
        };
        t0 = mt - mr / a;
    }
    t0.is_finite().then_some(t0)
}

/// Streaming detector over one run of samples between gaps.
#[derive(Debug, Clone)]
struct Detector {
    opts: SegmentOptions,
    /// The plan's ramp of each of this operation's turns, in order (None:
    /// not a linear ramp).
    ramps: Vec<Option<Ramp>>,
    /// The first moving samples of the current run or turn, for the fit of
    /// its start: (end time, dt, excess rate), at most one ramp long.
    ramp_samples: Vec<(f64, f64, Vector3<f64>)>,
    first: f64,
    last: f64,
    dt: f64,
    samples: usize,
    // Rest statistics (before the first turn).
    n_rest: usize,
    rest_time: f64,
    sum_rate: Vector3<f64>,
    sum_d2: f64,
    n_d: usize,
    prev_rate: Option<Vector3<f64>>,
    // Motion.
    run: usize,
    run_start: f64,
    run_angle: f64,
    run_peak: f64,
    open: Option<OpenTurn>,
    turns: Vec<FoundTurn>,
}

impl Detector {
    fn new(opts: SegmentOptions, ramps: Vec<Option<Ramp>>, s: &ImuSample) -> Self {
        Detector {
            opts,
            ramps,
            ramp_samples: Vec::new(),
            first: s.t - s.dt,
            last: s.t,
            dt: s.dt,
            samples: 0,
            n_rest: 0,
            rest_time: 0.0,
            sum_rate: Vector3::zeros(),
            sum_d2: 0.0,
            n_d: 0,
            prev_rate: None,
            run: 0,
            run_start: 0.0,
            run_angle: 0.0,
            run_peak: 0.0,
            open: None,
            turns: Vec::new(),
        }
    }

    /// The ramp of the turn being looked for (the next one).
    fn ramp(&self) -> Option<Ramp> {
        self.ramps.get(self.turns.len()).copied().flatten()
    }

    fn rest_rate(&self) -> Vector3<f64> {
        if self.n_rest == 0 {
            Vector3::zeros()
        } else {
            self.sum_rate / self.n_rest as f64
        }
    }

    fn noise(&self) -> f64 {
        if self.n_d == 0 {
            0.0
        } else {
            (self.sum_d2 / (6.0 * self.n_d as f64)).sqrt()
        }
    }

    fn threshold(&self) -> f64 {
        self.opts.earth_rate_multiple * WGS84_OMEGA + self.opts.noise_multiple * self.noise()
    }

    fn learn_rest(&mut self, s: &ImuSample, rate: Vector3<f64>) {
        if !self.turns.is_empty() || self.open.is_some() {
            return; // ω̄_rest is the rest before the turn (body frame)
        }
        self.sum_rate += rate;
        self.n_rest += 1;
        self.rest_time += s.dt;
        if let Some(p) = self.prev_rate {
            self.sum_d2 += (rate - p).norm_squared();
            self.n_d += 1;
        }
        self.prev_rate = Some(rate);
    }

    fn add(&mut self, s: &ImuSample) {
        self.samples += 1;
        self.last = s.t;
        self.dt = s.dt;
        let rate = s.dtheta / s.dt;
        let warming = self.n_rest < 20 || self.rest_time < self.opts.warmup_s;
        if warming && self.turns.is_empty() && self.open.is_none() {
            self.learn_rest(s, rate);
            return;
        }
        let rest = self.rest_rate();
        let excess = (rate - rest).norm();
        let angle = (s.dtheta - rest * s.dt).norm();
        let moving = excess > self.threshold();
        if let Some(ramp) = self.ramp() {
            let from = match self.open {
                Some(t) => t.start,
                None if self.run == 0 => s.t - s.dt, // this sample starts a run
                None => self.run_start,
            };
            if (moving || self.open.is_some()) && s.t <= from + ramp.t_accel + s.dt {
                if self.open.is_none() && self.run == 0 {
                    self.ramp_samples.clear(); // a new run starts below
                }
                self.ramp_samples.push((s.t, s.dt, rate - rest));
            }
        }
        if let Some(t) = self.open.as_mut() {
            if moving {
                t.angle += t.pending + angle;
                t.pending = 0.0;
                t.last_moving = s.t;
                t.peak = t.peak.max(excess);
            } else {
                t.pending += angle;
                if s.t - t.last_moving >= self.opts.settle_s {
                    self.close_turn();
                }
            }
            return;
        }
        if moving {
            if self.run == 0 {
                self.run_start = s.t - s.dt;
                self.run_angle = 0.0;
                self.run_peak = 0.0;
            }
            self.run += 1;
            self.run_angle += angle;
            self.run_peak = self.run_peak.max(excess);
            if self.run >= self.opts.confirm_samples.max(1) {
                self.open = Some(OpenTurn {
                    start: self.run_start,
                    last_moving: s.t,
                    angle: self.run_angle,
                    pending: 0.0,
                    peak: self.run_peak,
                });
                self.run = 0;
            }
        } else {
            self.run = 0;
            self.learn_rest(s, rate);
        }
    }

    fn close_turn(&mut self) {
        if let Some(t) = self.open.take() {
            let samples = std::mem::take(&mut self.ramp_samples);
            // Back-extrapolation bounds: the rate cannot have been above the
            // threshold for more than one sample before the detection, and
            // the bench started at most threshold/θ̈ plus a sample earlier
            // (twice that for the fitted slope's error).
            let start = self
                .ramp()
                .and_then(|ramp| {
                    let lag = self.threshold() / ramp.accel;
                    let t0 = fit_ramp_start(&samples, ramp, t.start - lag)?;
                    (t0 <= t.start + self.dt && t0 >= t.start - 2.0 * (lag + self.dt)).then_some(t0)
                })
                .unwrap_or(t.start);
            self.turns.push(FoundTurn {
                start,
                end: t.last_moving,
                angle: t.angle,
                peak_rate: t.peak,
            });
        }
    }

    fn finish(mut self) -> FoundSegment {
        self.close_turn();
        FoundSegment {
            first: self.first,
            last: self.last,
            samples: self.samples,
            dt: self.dt,
            rest_rate: self.rest_rate(),
            noise_rate: self.noise(),
            threshold: self.threshold(),
            turns: self.turns,
        }
    }
}

// -------------------------------------------------------------- matching

/// Finds the timeline of `plan`'s operations in `samples` (one pass, memory
/// independent of the log's length) with the default options.
pub fn segment(
    plan: &Plan,
    samples: impl Iterator<Item = Result<ImuSample, LogError>>,
) -> Result<Segmentation, SegmentError> {
    segment_with(plan, samples, &SegmentOptions::default())
}

/// [`segment`] with explicit thresholds and tolerances.
pub fn segment_with(
    plan: &Plan,
    samples: impl Iterator<Item = Result<ImuSample, LogError>>,
    opts: &SegmentOptions,
) -> Result<Segmentation, SegmentError> {
    let mut segments = Vec::with_capacity(plan.operations.len());
    let mut det: Option<Detector> = None;
    for s in samples {
        let s = s?;
        if let Some(d) = det.as_ref() {
            if s.t - s.dt > d.last + 0.25 * s.dt {
                segments.push(det.take().expect("checked above").finish());
            }
        }
        det.get_or_insert_with(|| {
            let ramps = plan
                .operations
                .get(segments.len())
                .map_or(Vec::new(), |op| {
                    op.steps
                        .iter()
                        .filter(|st| st.profile.angle != 0.0)
                        .map(|st| {
                            let p = &st.profile;
                            (p.t_accel > 0.0 && p.shape == Shape::Trapezoid).then_some(Ramp {
                                accel: p.accel,
                                t_accel: p.t_accel,
                            })
                        })
                        .collect()
                });
            Detector::new(*opts, ramps, &s)
        })
        .add(&s);
    }
    match det {
        Some(d) => segments.push(d.finish()),
        None => return Err(SegmentError::Empty),
    }
    match_plan(plan, segments, opts)
}

fn match_plan(
    plan: &Plan,
    segments: Vec<FoundSegment>,
    opts: &SegmentOptions,
) -> Result<Segmentation, SegmentError> {
    if segments.len() != plan.operations.len() {
        return Err(SegmentError::OperationCount {
            found: segments.len(),
            expected: plan.operations.len(),
            segments: segments
                .iter()
                .enumerate()
                .map(|(i, s)| format!("{}: {}", i + 1, s.summary()))
                .collect(),
        });
    }
    let mut reports = Vec::with_capacity(segments.len());
    let mut rests = Vec::with_capacity(segments.len());
    let mut prev_end = f64::NEG_INFINITY;
    for (k, (op, seg)) in plan.operations.iter().zip(segments).enumerate() {
        let n = k + 1;
        // The planned turns of non-zero angle: (step index, offset of its
        // start from the operation start).
        let mut planned = Vec::new();
        let mut offset = op.align_s + op.pre_s;
        for (j, st) in op.steps.iter().enumerate() {
            if st.profile.angle != 0.0 {
                planned.push((j, offset));
            }
            offset += st.profile.duration() + st.rest_s;
        }
        let planned_deg: Vec<f64> = planned
            .iter()
            .map(|&(j, _)| op.steps[j].profile.angle.to_degrees())
            .collect();
        let first_deg = planned_deg.first().copied().unwrap_or(0.0);
        let before = planned.first().map_or(op.align_s + op.pre_s, |p| p.1);
        if seg.turns.len() != planned.len() {
            if planned.len() == 1 && seg.turns.is_empty() {
                return Err(SegmentError::NoTurn {
                    op: n,
                    first: seg.first,
                    last: seg.last,
                    planned_deg: first_deg,
                    threshold: seg.threshold,
                });
            }
            return Err(SegmentError::TurnCount {
                op: n,
                found_deg: seg.turns.iter().map(|t| t.angle.to_degrees()).collect(),
                planned_deg,
            });
        }
        let which = |i: usize| {
            if planned.len() == 1 {
                String::new()
            } else {
                format!(", turn {} of {}", i + 1, planned.len())
            }
        };
        for (i, (t, &(j, _))) in seg.turns.iter().zip(&planned).enumerate() {
            let p = &op.steps[j].profile;
            let deg = p.angle.to_degrees();
            let tol = opts.angle_tol_deg + opts.angle_tol_fraction * deg.abs();
            if (t.angle.to_degrees() - deg.abs()).abs() > tol {
                return Err(SegmentError::TurnAngle {
                    op: n,
                    which: which(i),
                    found_deg: t.angle.to_degrees(),
                    planned_deg: deg,
                    tol_deg: tol,
                });
            }
            if (t.duration() - p.duration()).abs() > opts.turn_duration_tol_s {
                return Err(SegmentError::TurnDuration {
                    op: n,
                    which: which(i),
                    start: t.start,
                    found_s: t.duration(),
                    planned_s: p.duration(),
                });
            }
        }
        let turn = seg.turns.first().copied();
        // The rest before the turn; without a turn, the part of the run
        // that the plan gives to align_s + pre_s.
        let rest_before = turn.map_or((seg.last - seg.first).min(before), |t| t.start - seg.first);
        let start = match turn {
            Some(t) => {
                // Zero-angle steps before the first turn are rest too.
                let extra: f64 = op
                    .steps
                    .iter()
                    .take_while(|st| st.profile.angle == 0.0)
                    .map(|st| st.rest_s)
                    .sum();
                let needed = op.pre_s + extra + opts.min_align_fraction * op.align_s;
                if rest_before < needed - 0.5 * seg.dt {
                    return Err(SegmentError::ShortRest {
                        op: n,
                        turn_start: t.start,
                        found_s: rest_before,
                        needed_s: needed,
                        align_s: op.align_s,
                        pre_s: op.pre_s,
                    });
                }
                t.start - before
            }
            None => seg.first,
        };
        if start < prev_end {
            return Err(SegmentError::Overlap {
                op: n,
                start,
                prev_end,
            });
        }
        // The rests between turns: each later turn starts where it was
        // found (the rest of the step before it takes the difference).
        let mut op_rests: Vec<f64> = op.steps.iter().map(|st| st.rest_s).collect();
        for i in 1..planned.len() {
            let (j, off) = planned[i];
            let (_, prev_off) = planned[i - 1];
            let shift =
                (seg.turns[i].start - start - off) - (seg.turns[i - 1].start - start - prev_off);
            let planned_rest = op.steps[j - 1].rest_s;
            let rest = planned_rest + shift;
            let needed = opts.min_nav_fraction * planned_rest;
            let found = seg.turns[i].start - seg.turns[i - 1].end;
            if rest < needed || rest < 0.0 {
                return Err(SegmentError::ShortStepRest {
                    op: n,
                    turn: i + 1,
                    found_s: found,
                    planned_s: planned_rest,
                    needed_s: needed,
                });
            }
            op_rests[j - 1] = rest;
        }
        // Navigation after the last turn: the plan's timeline from `start`,
        // cut where the data ends.
        let last_dur = planned
            .last()
            .map_or(0.0, |&(j, _)| op.steps[j].profile.duration());
        let planned_turn_end = match seg.turns.len() {
            0 | 1 => start + before + last_dur,
            m => seg.turns[m - 1].start + last_dur,
        };
        let last_turn = seg.turns.last().copied();
        let rest_after = last_turn.map_or(seg.last - (start + before), |t| seg.last - t.end);
        let available = seg.last - planned_turn_end;
        let planned_nav_s = op.nav_s();
        let needed = opts.min_nav_fraction * planned_nav_s;
        if rest_after.min(available) < needed {
            return Err(SegmentError::ShortNav {
                op: n,
                after: match last_turn {
                    Some(t) => format!("the turn ending at {:.3} s", t.end),
                    None => format!(
                        "align_s + pre_s = {before} s from the start at {:.3} s (no turn)",
                        seg.first
                    ),
                },
                found_s: rest_after.min(available).max(0.0),
                needed_s: needed,
                nav_s: planned_nav_s,
            });
        }
        let nav_s = planned_nav_s.min(available);
        prev_end = planned_turn_end + nav_s;
        rests.push(op_rests);
        reports.push(OperationReport {
            name: op.name.clone(),
            turn,
            turns: seg.turns.clone(),
            start,
            rest_before_s: rest_before,
            planned_rest_before_s: before,
            planned_angle_deg: first_deg,
            planned_turn_s: planned
                .first()
                .map_or(0.0, |&(j, _)| op.steps[j].profile.duration()),
            rest_after_s: rest_after,
            planned_nav_s,
            nav_s,
            segment: seg,
        });
    }
    let mut file = plan.to_file();
    for ((o, r), (op, op_rests)) in file
        .operations
        .iter_mut()
        .zip(&reports)
        .zip(plan.operations.iter().zip(&rests))
    {
        o.start_s = Some(r.start);
        let last = op_rests.len() - 1;
        for (j, (&rest, st)) in op_rests.iter().zip(&op.steps).enumerate().take(last) {
            if rest != st.rest_s {
                o.set_rest(j, rest);
            }
        }
        if r.nav_s < r.planned_nav_s {
            o.set_nav_s(r.nav_s);
        }
    }
    let plan = Plan::from_file(file, &plan.name)?;
    Ok(Segmentation {
        plan,
        operations: reports,
    })
}
