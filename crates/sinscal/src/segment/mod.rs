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

use crate::io::LogError;
use crate::plan::{Plan, PlanError};

mod detect;
mod matching;

pub use matching::{segment, segment_with};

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
    /// Integrated Δθ − ω̄_rest·dt (body axes, rad): the turn axis times
    /// the angle, for a turn about one axis.
    pub rotation: Vector3<f64>,
    /// Largest |ω − ω̄_rest| (rad/s).
    pub peak_rate: f64,
}

impl FoundTurn {
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
    /// The angle with the sign of the rotation along `axis` (body axes):
    /// the turn's sense about the plan's axis.
    pub fn signed_angle(&self, axis: &Vector3<f64>) -> f64 {
        if self.rotation.dot(axis) < 0.0 {
            -self.angle
        } else {
            self.angle
        }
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
    /// The plan's signed angle of the (first) turn, and the found one's
    /// sign about the plan's axis ([`FoundTurn::signed_angle`]; 0 without
    /// a turn).
    pub planned_angle_deg: f64,
    pub found_angle_deg: f64,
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
    /// One line per operation: found (planned) times in s, angles in deg,
    /// signed about the plan's axis.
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
            let dur = r.turn.map_or(0.0, |t| t.duration());
            writeln!(
                f,
                "{:>3} {:>12.3} {:>12.3} {:>9.3} ({:>7.1}) {:>7.2} ({:>7.1}) {:>6.2} ({:>6.2}) {:>9.3} ({:>7.1})",
                k + 1,
                r.segment.first,
                r.start,
                r.rest_before_s,
                r.planned_rest_before_s,
                r.found_angle_deg,
                r.planned_angle_deg,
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
