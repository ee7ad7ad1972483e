//! Each step's turn in the plan against the gyros: the angle turned about
//! the plan's axis, sign included, must be the plan's. The error model
//! takes the turns from the plan, so a turn written −90° where the bench
//! turned +90° (or 90° where it turned 180°) would otherwise give estimates
//! tens of σ off with no more than an innovation warning elsewhere.
//!
//! The measured angle of step j is ∫ u_b·ω̃ dt − (ω_ie·u_n)·T over a window
//! around the planned turn: the turn's span widened by
//! [`TURN_WINDOW_MARGIN_S`] on each side (at most half the rest there),
//! so that a timeline a few samples off still holds the whole turn. u_n is
//! the turn axis in ENU and u_b = C_jᵀ u_n the same axis in body axes on
//! the plan's attitude C_j at the step's start; a rotation about u leaves
//! both constant, for a bench (ENU) axis and a body axis alike, so the sum
//! is exact for the nominal motion whatever the heading of the
//! navigation. The Earth rate along the axis is taken out.
//!
//! What else the gyros add over the window, from the unit's prior (the
//! largest σ of each group): the scale factor and misalignment times the
//! angle, the bias and g-sensitivity (times g) times T, the angle random
//! walk ARW·√T, the asymmetry times the angle. A step fails when
//! |measured − planned| > 5σ + [`TURN_TOLERANCE_DEG`]; a sign or a 90°
//! slip is far beyond for every preset (MEMS, 90° turn: 5σ ≈ 2°).

use nalgebra::Vector3;

use super::{OrientationError, SIGMA_MULTIPLE};
use crate::imu::{Param, UnitSpec};
use crate::io::ImuSample;
use crate::motion::TurnAxis;
use crate::plan::Plan;

/// Half-width added on each side of a planned turn (s), at most half the
/// rest on that side: several samples of timeline error (the segmentation
/// places turns within a few ms) without reaching the next turn.
pub const TURN_WINDOW_MARGIN_S: f64 = 2.0;
/// Added to every turn bound (deg): the bench's positioning and the
/// mounting of the unit on it (as [`super::MOUNTING_TOLERANCE_DEG`]).
pub const TURN_TOLERANCE_DEG: f64 = 1.0;

/// One step's turn: the window, the axis and the planned angle.
#[derive(Debug, Clone)]
struct Window {
    from: f64,
    to: f64,
    axis_body: Vector3<f64>,
    /// ω_ie·u_n (rad/s).
    earth_along: f64,
    planned: f64,
    bound: f64,
    axis: String,
}

/// What the gyros say of one step's turn (angles in deg).
#[derive(Debug, Clone, PartialEq)]
pub struct TurnResult {
    /// Operation and step numbers, from 1.
    pub op: usize,
    pub step: usize,
    pub name: String,
    /// The plan's turn axis, as "E", "-U", "body +y".
    pub axis: String,
    pub measured_deg: f64,
    pub planned_deg: f64,
    pub bound_deg: f64,
}

impl TurnResult {
    pub fn passed(&self) -> bool {
        (self.measured_deg - self.planned_deg).abs() <= self.bound_deg
    }
}

/// The turn check of a run: fed the navigation samples, it sums each
/// window's rate about the plan's axis.
#[derive(Debug, Clone)]
pub struct TurnCheck {
    windows: Vec<Vec<Window>>,
    /// Per operation and step: (∫ u_b·Δθ, ∫ dt) over the window.
    sums: Vec<Vec<(f64, f64)>>,
    names: Vec<String>,
}

/// "E", "-U", "body +y", or the components of an oblique axis.
fn axis_name(axis: &TurnAxis) -> String {
    let (v, labels, prefix) = match axis {
        TurnAxis::Enu(a) => (a.into_inner(), ["E", "N", "U"], ""),
        TurnAxis::Body(u) => (u.into_inner(), ["x", "y", "z"], "body "),
    };
    for (j, l) in labels.iter().enumerate() {
        if (v[j].abs() - 1.0).abs() < 1e-9 {
            let sign = if v[j] > 0.0 { "+" } else { "-" };
            return format!("{prefix}{sign}{l}");
        }
    }
    format!("{prefix}({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

impl TurnCheck {
    pub fn new(plan: &Plan, unit: &UnitSpec) -> Self {
        let w_ie = plan.site.earth_rate_enu();
        let s = |p: Param, n: usize| {
            (0..n)
                .map(|j| unit.prior_sigma[p.index() + j])
                .fold(0.0, f64::max)
        };
        let (sg, gamma, bg) = (s(Param::SGx, 3), s(Param::GammaGXy, 6), s(Param::BGx, 3));
        let (gs, asg) = (s(Param::GsXx, 9), s(Param::AsgX, 3));
        let windows = plan
            .operations
            .iter()
            .map(|op| {
                let spans = op.turns();
                let axes = op.step_body_axes();
                let mut rest_before = op.pre_s;
                op.steps
                    .iter()
                    .zip(spans.iter().zip(&axes))
                    .map(|(st, (&(start, end), &axis_body))| {
                        let from = start - TURN_WINDOW_MARGIN_S.min(0.5 * rest_before);
                        let to = end + TURN_WINDOW_MARGIN_S.min(0.5 * st.rest_s);
                        rest_before = st.rest_s;
                        let u_n = st.enu_axis.into_inner();
                        let angle = st.profile.angle;
                        let t = to - from;
                        let var = (angle * sg).powi(2)
                            + (angle * gamma).powi(2)
                            + (angle * asg).powi(2)
                            + ((bg + gs * plan.gravity) * t).powi(2)
                            + unit.arw * unit.arw * t;
                        Window {
                            from,
                            to,
                            axis_body,
                            earth_along: w_ie.dot(&u_n),
                            planned: angle,
                            bound: SIGMA_MULTIPLE * var.sqrt() + TURN_TOLERANCE_DEG.to_radians(),
                            axis: axis_name(&st.axis),
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>();
        let sums = windows.iter().map(|w| vec![(0.0, 0.0); w.len()]).collect();
        TurnCheck {
            windows,
            sums,
            names: plan.operations.iter().map(|o| o.name.clone()).collect(),
        }
    }

    /// The end of operation `op`'s last window (absolute, s).
    pub fn until(&self, op: usize) -> f64 {
        self.windows
            .get(op)
            .and_then(|w| w.last())
            .map_or(f64::NEG_INFINITY, |w| w.to)
    }

    /// One navigation sample of operation `op` (by its midpoint).
    #[inline]
    pub fn add(&mut self, op: usize, s: &ImuSample) {
        let (Some(windows), Some(sums)) = (self.windows.get(op), self.sums.get_mut(op)) else {
            return;
        };
        let mid = s.t - 0.5 * s.dt;
        for (w, sum) in windows.iter().zip(sums.iter_mut()) {
            if mid >= w.from && mid < w.to {
                sum.0 += w.axis_body.dot(&s.dtheta);
                sum.1 += s.dt;
            }
        }
    }

    /// Every step of operation `op` so far.
    pub fn results(&self, op: usize) -> Vec<TurnResult> {
        let (Some(windows), Some(sums)) = (self.windows.get(op), self.sums.get(op)) else {
            return Vec::new();
        };
        windows
            .iter()
            .zip(sums)
            .enumerate()
            .map(|(j, (w, &(sum, t)))| TurnResult {
                op: op + 1,
                step: j + 1,
                name: self.names[op].clone(),
                axis: w.axis.clone(),
                measured_deg: (sum - w.earth_along * t).to_degrees(),
                planned_deg: w.planned.to_degrees(),
                bound_deg: w.bound.to_degrees(),
            })
            .collect()
    }

    /// [`TurnCheck::results`], failing at the first step that does not
    /// match.
    pub fn verify(&self, op: usize) -> Result<Vec<TurnResult>, OrientationError> {
        let results = self.results(op);
        if let Some(r) = results.iter().find(|r| !r.passed()) {
            return Err(OrientationError::Turn {
                op: r.op,
                name: r.name.clone(),
                step: r.step,
                axis: r.axis.clone(),
                measured_deg: r.measured_deg,
                planned_deg: r.planned_deg,
                bound_deg: r.bound_deg,
            });
        }
        Ok(results)
    }
}
