//! The plan checked against the unit's own sensors, in either alignment
//! mode: each operation's orientation at rest, and each step's turn.
//! Bench-heading alignment levels from the accelerometers but takes its
//! heading from the plan, and self-alignment takes everything from the
//! data but the error model still takes the turns' axes and the
//! orientation from the plan: either way an operation mislabelled in the
//! plan (a 90° heading slip moved MEMS gyro biases by 1.7σ; a wrong up
//! axis in self-alignment put estimates 26σ off) would otherwise calibrate
//! silently to a wrong answer.
//!
//! Two checks per operation k, from the alignment's averages:
//!
//! - **Up axis.** The accelerometers' up, f̄/|f̄| in body axes, against the
//!   plan's, C₀ᵀ·U. They differ by the levelling error, at most a few
//!   (b_a + g·s_a + g·γ_a)/g: the bound is 5σ of that from the prior plus
//!   [`MOUNTING_TOLERANCE_DEG`].
//! - **Heading.** The attitude levelled from f̄ with the plan's heading
//!   ([`crate::nav::levelled`]; in bench-heading mode the alignment
//!   itself) is compared with the gyros: they see ω̄_k = C_kᵀ ω_ie + b_g +
//!   n_k at rest, with the
//!   same bias b_g in every operation. b_g is estimated from the other
//!   operations (least squares with its prior; leave-one-out, so that a
//!   mislabelled operation does not hide itself), and the remaining rate
//!   C_k(ω̄_k − b̂_g) in the levelled frame must point North: its East
//!   component over its North one is the heading error δ_k of the plan,
//!   the gyrocompassed heading (with b̂_g taken out) minus the plan's. Its
//!   σ is the rate noise over Ω·cosL (operations that fail are left out
//!   of the other operations' b̂_g, worst first, until none fails); n_k bounds the angle random walk of
//!   the alignment (ARW²/T), the scale factors and misalignments times Ω,
//!   the levelling error times Ω, the bench heading σ and, with the
//!   extended terms, the gyro g-sensitivity times g and the asymmetry times
//!   Ω, all from the unit's prior. For a MEMS unit (10 °/h gyros, 0.3 °/√h, 300 s, 14
//!   operations) σ_δ ≈ 7°, so a 90° slip is ~12σ; for the nav unit
//!   (0.02 °/h) σ_δ ≈ 0.1°. With one operation the
//!   prior alone leaves a MEMS unit σ_δ ≈ 47° (`multiposition-19`, 34°
//!   latitude) and the heading is not checked
//!   ([`HEADING_CHECK_LIMIT_DEG`]; [`heading_bounds`] says which from the
//!   plan alone); nor is it for `mems-46`, whose
//!   10 °/h/g g-sensitivity alone is ~70° of heading at 55.75° latitude.
//!
//! An operation fails when |angle| > 5σ + tolerance (a false alarm below
//! ~1e-6 per operation for Gaussian errors). The turns: [`turns`]; both
//! checks on a run: [`OrientationGuard`].

mod guard;
pub mod turns;

pub use guard::{run_checked, GuardError, OrientationGuard};
pub use turns::{TurnCheck, TurnResult, TURN_TOLERANCE_DEG, TURN_WINDOW_MARGIN_S};

use nalgebra::Vector3;

use crate::earth::WGS84_OMEGA;
use crate::imu::{Param, UnitSpec};
use crate::nav::{levelled, Alignment};
use crate::plan::Plan;

/// Mounting tolerance of the bench fixture added to every bound (deg).
pub const MOUNTING_TOLERANCE_DEG: f64 = 1.0;
/// The heading is checked only when its bound is below this (deg): at
/// σ_δ ≈ 9° (bound 45°) a 90° slip is still twice the bound; beyond, the
/// gyros cannot tell.
pub const HEADING_CHECK_LIMIT_DEG: f64 = 45.0;
/// Bounds are this many σ plus the tolerance.
pub const SIGMA_MULTIPLE: f64 = 5.0;

/// What the sensors say of one operation's orientation (angles in deg).
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationCheck {
    /// Operation number, from 1.
    pub op: usize,
    pub name: String,
    /// Angle between the accelerometers' up and the plan's (deg).
    pub up_deg: f64,
    pub up_bound_deg: f64,
    /// Heading of the Earth rate's North relative to the plan's, with its σ
    /// (deg); None when the gyros cannot tell (bound above the limit).
    pub heading_deg: Option<f64>,
    pub heading_sigma_deg: f64,
    pub heading_bound_deg: f64,
}

impl OrientationCheck {
    pub fn passed(&self) -> bool {
        let heading_ok = match self.heading_deg {
            Some(h) => h.abs() <= self.heading_bound_deg,
            None => true,
        };
        self.up_deg <= self.up_bound_deg && heading_ok
    }
}

/// The heading check an operation will get, from the plan's alignment
/// times and the unit's prior alone (no data): its σ and bound, and
/// whether the gyros can tell at all.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingBound {
    /// Operation number, from 1.
    pub op: usize,
    pub name: String,
    pub sigma_deg: f64,
    pub bound_deg: f64,
    /// False when the bound is above [`HEADING_CHECK_LIMIT_DEG`].
    pub checked: bool,
}

/// An operation or turn in the plan that does not match the log.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrientationError {
    #[error("operation {op} ('{name}'): the accelerometers put up {up_deg:.2}° away from the plan's orientation (bound {bound_deg:.2}°): the plan's orientation of this operation does not match the log")]
    Up {
        op: usize,
        name: String,
        up_deg: f64,
        bound_deg: f64,
    },
    #[error("operation {op} ('{name}'): the Earth rate seen by the gyros puts North {heading_deg:+.1}° ± {sigma_deg:.1}° from the plan's heading (bound {bound_deg:.1}°): the plan's orientation or heading of this operation does not match the log (or the prior's gyro bias σ is too small for this unit)")]
    Heading {
        op: usize,
        name: String,
        heading_deg: f64,
        sigma_deg: f64,
        bound_deg: f64,
    },
    #[error("operation {op} ('{name}'), step {step}: the gyros turned {measured_deg:+.2}° about the plan's axis {axis}, the plan says {planned_deg:+.2}° (bound ±{bound_deg:.2}°): the plan's turn of this step (its sign, angle or axis) does not match the log")]
    Turn {
        op: usize,
        name: String,
        /// Step number within the operation, from 1.
        step: usize,
        axis: String,
        measured_deg: f64,
        planned_deg: f64,
        bound_deg: f64,
    },
}

/// The unit's error terms a check needs, from its prior (SI).
struct Prior<'a> {
    unit: &'a UnitSpec,
}

impl Prior<'_> {
    fn s(&self, p: Param, j: usize) -> f64 {
        self.unit.prior_sigma[p.index() + j]
    }
    /// The largest σ of `n` consecutive entries from `p`.
    fn max(&self, p: Param, n: usize) -> f64 {
        (0..n).map(|j| self.s(p, j)).fold(0.0, f64::max)
    }
    /// Levelling error per horizontal axis (rad).
    fn tilt(&self, g: f64) -> f64 {
        (self.max(Param::BAx, 3).powi(2)
            + g * g
                * (self.max(Param::SAx, 3).powi(2) + 2.0 * self.max(Param::GammaAYx, 3).powi(2)))
        .sqrt()
            / g
    }
    /// Variance of the rate at rest that is not the common b_g, averaged
    /// over an alignment of `duration` s (rad²/s², isotropic bound).
    fn rest_rate_var(&self, plan: &Plan, duration: f64) -> f64 {
        let g = plan.gravity;
        let wc = WGS84_OMEGA * plan.site.lat_rad.cos();
        let tilt = self.tilt(g);
        // Extended terms at rest: the g-sensitivity G·f (|f| = g, a
        // different rate in each orientation, so not part of the common
        // b_g) and the asymmetry asg·|ω| (|ω| ≤ Ω); zero for a unit
        // without them.
        let gs = self.max(Param::GsXx, 9);
        let asg = self.max(Param::AsgX, 3);
        let unit = self.unit;
        unit.arw * unit.arw / duration.max(f64::MIN_POSITIVE)
            + WGS84_OMEGA.powi(2)
                * (self.max(Param::SGx, 3).powi(2)
                    + 2.0 * self.max(Param::GammaGXy, 6).powi(2)
                    + tilt * tilt)
            + (unit.bench_heading_sigma * wc).powi(2)
            + (gs * g).powi(2)
            + (asg * WGS84_OMEGA).powi(2)
    }
}

/// The up-axis bound (rad).
fn up_bound(plan: &Plan, unit: &UnitSpec) -> f64 {
    SIGMA_MULTIPLE * Prior { unit }.tilt(plan.gravity) + MOUNTING_TOLERANCE_DEG.to_radians()
}

/// The angle between the accelerometers' up and the plan's for operation
/// `k` (rad; NaN for a NaN force).
fn up_angle(plan: &Plan, k: usize, a: &Alignment) -> f64 {
    let up_plan = plan
        .operations
        .get(k)
        .map_or(Vector3::z(), |o| o.initial.transpose() * Vector3::z());
    let up = a.f_mean.normalize();
    up.cross(&up_plan).norm().atan2(up.dot(&up_plan))
}

/// The leave-one-out estimate of b_g for operation `k` from the rates
/// `ys` of the others not `excluded`, and the largest variance of its
/// axes; `noise[i]` is operation i's rate variance.
fn bias_without(
    prior: &Prior<'_>,
    k: usize,
    ys: &[Vector3<f64>],
    noise: &[f64],
    excluded: &[bool],
) -> (Vector3<f64>, f64) {
    let mut b = Vector3::zeros();
    let mut var: f64 = 0.0;
    for j in 0..3 {
        let (mut info, mut sum) = (1.0 / prior.s(Param::BGx, j).powi(2), 0.0);
        for (i, y) in ys.iter().enumerate() {
            if i != k && !excluded[i] {
                info += 1.0 / noise[i];
                sum += y[j] / noise[i];
            }
        }
        b[j] = sum / info;
        var = var.max(1.0 / info);
    }
    (b, var)
}

/// The heading σ and bound of every operation, without data: the plan's
/// alignment times for the alignments' (what [`check`] will give on a
/// clean log). For a front end to say which headings the gyros cannot
/// check.
pub fn heading_bounds(plan: &Plan, unit: &UnitSpec) -> Vec<HeadingBound> {
    let prior = Prior { unit };
    let wc = WGS84_OMEGA * plan.site.lat_rad.cos();
    let noise: Vec<f64> = plan
        .operations
        .iter()
        .map(|o| prior.rest_rate_var(plan, o.align_s))
        .collect();
    let ys = vec![Vector3::zeros(); noise.len()];
    let excluded = vec![false; noise.len()];
    plan.operations
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let (_, var) = bias_without(&prior, k, &ys, &noise, &excluded);
            let sigma = ((noise[k] + var).sqrt() / wc).min(std::f64::consts::PI);
            let bound = SIGMA_MULTIPLE * sigma + MOUNTING_TOLERANCE_DEG.to_radians();
            HeadingBound {
                op: k + 1,
                name: o.name.clone(),
                sigma_deg: sigma.to_degrees(),
                bound_deg: bound.to_degrees(),
                checked: bound.to_degrees() <= HEADING_CHECK_LIMIT_DEG,
            }
        })
        .collect()
}

/// The checks of every operation; `alignments[k]` is operation k's, in
/// either alignment mode.
pub fn check(plan: &Plan, unit: &UnitSpec, alignments: &[Alignment]) -> Vec<OrientationCheck> {
    let prior = Prior { unit };
    let w_ie = plan.site.earth_rate_enu();
    let wc = WGS84_OMEGA * plan.site.lat_rad.cos();
    let tol = MOUNTING_TOLERANCE_DEG.to_radians();
    let up_bound = up_bound(plan, unit);
    let noise: Vec<f64> = alignments
        .iter()
        .map(|a| prior.rest_rate_var(plan, a.duration))
        .collect();
    // The attitude with the plan's heading, levelled from the data: in
    // bench-heading mode the alignment's own, in self-alignment not the
    // gyrocompassed one (whose heading is what is to be checked).
    let attitudes: Vec<_> = alignments
        .iter()
        .enumerate()
        .map(|(k, a)| {
            plan.operations
                .get(k)
                .map_or(a.attitude, |o| levelled(&a.f_mean, &o.initial))
        })
        .collect();
    let ys: Vec<Vector3<f64>> = alignments
        .iter()
        .zip(&attitudes)
        .map(|(a, c)| a.w_mean - c.transpose() * w_ie)
        .collect();
    let headings = |excluded: &[bool]| -> Vec<(f64, f64)> {
        alignments
            .iter()
            .zip(&attitudes)
            .enumerate()
            .map(|(k, (a, c))| {
                let (b, var) = bias_without(&prior, k, &ys, &noise, excluded);
                let w = c * (a.w_mean - b);
                let sigma = ((noise[k] + var).sqrt() / wc).min(std::f64::consts::PI);
                (w.x.atan2(w.y), sigma)
            })
            .collect()
    };
    // A slipped operation would bias b_g for the others (by 1/13 of its
    // 12 °/h for a 14-operation plan: 6° of heading, beyond a navigation
    // unit's bound): leave out the worst failing one and repeat.
    let mut excluded = vec![false; alignments.len()];
    let result = loop {
        let h = headings(&excluded);
        let worst = (0..h.len())
            .filter(|&k| !excluded[k])
            .map(|k| (k, h[k].0.abs() / (SIGMA_MULTIPLE * h[k].1 + tol)))
            .filter(|&(k, r)| {
                r > 1.0 && (SIGMA_MULTIPLE * h[k].1 + tol).to_degrees() <= HEADING_CHECK_LIMIT_DEG
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((k, _)) => excluded[k] = true,
            None => break h,
        }
    };
    alignments
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let op = plan.operations.get(k);
            let up_angle = up_angle(plan, k, a);
            let (heading, sigma) = result[k];
            let bound = SIGMA_MULTIPLE * sigma + tol;
            OrientationCheck {
                op: k + 1,
                name: op.map_or_else(String::new, |o| o.name.clone()),
                up_deg: up_angle.to_degrees(),
                up_bound_deg: up_bound.to_degrees(),
                heading_deg: (bound.to_degrees() <= HEADING_CHECK_LIMIT_DEG)
                    .then(|| heading.to_degrees()),
                heading_sigma_deg: sigma.to_degrees(),
                heading_bound_deg: bound.to_degrees(),
            }
        })
        .collect()
}

/// The up-axis check of operation k alone (at its alignment, before a
/// mislabelled up axis reaches the navigator and the filter).
pub fn check_up(
    plan: &Plan,
    unit: &UnitSpec,
    k: usize,
    alignment: &Alignment,
) -> Result<(), OrientationError> {
    let bound = up_bound(plan, unit);
    let up = up_angle(plan, k, alignment);
    if up.is_nan() || up > bound {
        return Err(OrientationError::Up {
            op: k + 1,
            name: plan
                .operations
                .get(k)
                .map_or_else(String::new, |o| o.name.clone()),
            up_deg: up.to_degrees(),
            bound_deg: bound.to_degrees(),
        });
    }
    Ok(())
}

/// [`check`], failing at the first operation that does not match (up
/// checks first: a wrong up axis spoils the bias estimate of the others).
pub fn verify(
    plan: &Plan,
    unit: &UnitSpec,
    alignments: &[Alignment],
) -> Result<Vec<OrientationCheck>, OrientationError> {
    let checks = check(plan, unit, alignments);
    if let Some(c) = checks.iter().find(|c| c.up_deg > c.up_bound_deg) {
        return Err(OrientationError::Up {
            op: c.op,
            name: c.name.clone(),
            up_deg: c.up_deg,
            bound_deg: c.up_bound_deg,
        });
    }
    if let Some(c) = checks.iter().find(|c| !c.passed()) {
        return Err(OrientationError::Heading {
            op: c.op,
            name: c.name.clone(),
            heading_deg: c.heading_deg.unwrap_or(f64::NAN),
            sigma_deg: c.heading_sigma_deg,
            bound_deg: c.heading_bound_deg,
        });
    }
    Ok(checks)
}
