//! The plan's orientation of each operation checked against the unit's own
//! sensors at rest. Bench-heading alignment levels from the accelerometers
//! but takes its heading from the plan, so an operation whose orientation
//! is mislabelled in the plan (a 90° heading slip moved MEMS gyro biases
//! by 1.7σ) would otherwise calibrate silently to a wrong answer.
//!
//! Two checks per operation k, from the alignment's averages:
//!
//! - **Up axis.** The accelerometers' up, f̄/|f̄| in body axes, against the
//!   plan's, C₀ᵀ·U. They differ by the levelling error, at most a few
//!   (b_a + g·s_a + g·γ_a)/g: the bound is 5σ of that from the prior plus
//!   [`MOUNTING_TOLERANCE_DEG`].
//! - **Heading.** The gyros see ω̄_k = C_kᵀ ω_ie + b_g + n_k at rest, with the
//!   same bias b_g in every operation. b_g is estimated from the other
//!   operations (least squares with its prior; leave-one-out, so that a
//!   mislabelled operation does not hide itself), and the remaining rate
//!   C_k(ω̄_k − b̂_g) in the aligned frame must point North: its East
//!   component over its North one is the heading error δ_k of the plan. Its
//!   σ is the rate noise over Ω·cosL (operations that fail are left out
//!   of the other operations' b̂_g, worst first, until none fails); n_k bounds the angle random walk of
//!   the alignment (ARW²/T), the scale factors and misalignments times Ω,
//!   the levelling error times Ω, the bench heading σ and, with the
//!   extended terms, the gyro g-sensitivity times g and the asymmetry times
//!   Ω, all from the unit's prior. For a MEMS unit (10 °/h gyros, 0.3 °/√h, 300 s, 14
//!   operations) σ_δ ≈ 7°, so a 90° slip is ~12σ; with one operation the
//!   prior alone leaves σ_δ ≈ 70° and the heading is not checked
//!   ([`HEADING_CHECK_LIMIT_DEG`]); nor is it for `mems-46`, whose
//!   10 °/h/g g-sensitivity alone is ~70° of heading at 55.75° latitude.
//!
//! An operation fails when |angle| > 5σ + tolerance (a false alarm below
//! ~1e-6 per operation for Gaussian errors).

use nalgebra::Vector3;

use crate::earth::WGS84_OMEGA;
use crate::imu::{Param, UnitSpec};
use crate::nav::Alignment;
use crate::plan::Plan;

/// Mounting tolerance of the bench fixture added to every bound (deg).
pub const MOUNTING_TOLERANCE_DEG: f64 = 1.0;
/// The heading is checked only when its bound is below this (deg).
pub const HEADING_CHECK_LIMIT_DEG: f64 = 45.0;
/// Bounds are this many σ plus the mounting tolerance.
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

/// An operation whose orientation in the plan does not match the log.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrientationError {
    #[error("operation {op} ('{name}'): the accelerometers put up {up_deg:.2}° away from the plan's orientation (bound {bound_deg:.2}°): the plan's orientation of this operation does not match the log")]
    Up {
        op: usize,
        name: String,
        up_deg: f64,
        bound_deg: f64,
    },
    #[error("operation {op} ('{name}'): the Earth rate seen by the gyros puts North {heading_deg:+.1}° ± {sigma_deg:.1}° from the plan's heading (bound {bound_deg:.1}°): the plan's orientation or heading of this operation does not match the log")]
    Heading {
        op: usize,
        name: String,
        heading_deg: f64,
        sigma_deg: f64,
        bound_deg: f64,
    },
}

/// The checks of every operation; `alignments[k]` is operation k's.
pub fn check(plan: &Plan, unit: &UnitSpec, alignments: &[Alignment]) -> Vec<OrientationCheck> {
    let g = plan.gravity;
    let (sin_l, cos_l) = plan.site.lat_rad.sin_cos();
    let w_ie = Vector3::new(0.0, WGS84_OMEGA * cos_l, WGS84_OMEGA * sin_l);
    let wc = WGS84_OMEGA * cos_l;
    let s = |p: Param, j: usize| unit.prior_sigma[p.index() + j];
    let max3 = |p: Param| (0..3).map(|j| s(p, j)).fold(0.0, f64::max);
    // Levelling error per horizontal axis from the accelerometer prior.
    let tilt = (max3(Param::BAx).powi(2)
        + g * g * (max3(Param::SAx).powi(2) + 2.0 * max3(Param::GammaAYx).powi(2)))
    .sqrt()
        / g;
    let gyro_gamma = (0..6)
        .map(|j| unit.prior_sigma[Param::GammaGXy.index() + j])
        .fold(0.0, f64::max);
    // Extended terms at rest: the g-sensitivity G·f (|f| = g, a different
    // rate in each orientation, so not part of the common b_g) and the
    // asymmetry asg·|ω| (|ω| ≤ Ω); zero for a unit without them.
    let gs = (0..9)
        .map(|j| unit.prior_sigma[Param::GsXx.index() + j])
        .fold(0.0, f64::max);
    let asg = max3(Param::AsgX);
    let tol = MOUNTING_TOLERANCE_DEG.to_radians();
    let up_bound = SIGMA_MULTIPLE * tilt + tol;
    // Per-operation rate noise variance (rad²/s²), isotropic bound.
    let noise: Vec<f64> = alignments
        .iter()
        .map(|a| {
            unit.arw * unit.arw / a.duration.max(f64::MIN_POSITIVE)
                + WGS84_OMEGA.powi(2)
                    * (max3(Param::SGx).powi(2) + 2.0 * gyro_gamma.powi(2) + tilt * tilt)
                + (unit.bench_heading_sigma * wc).powi(2)
                + (gs * g).powi(2)
                + (asg * WGS84_OMEGA).powi(2)
        })
        .collect();
    let ys: Vec<Vector3<f64>> = alignments
        .iter()
        .map(|a| a.w_mean - a.attitude.transpose() * w_ie)
        .collect();
    let headings = |excluded: &[bool]| -> Vec<(f64, f64)> {
        alignments
            .iter()
            .enumerate()
            .map(|(k, a)| {
                // b_g from the other operations, per body axis, with its prior.
                let mut b = Vector3::zeros();
                let mut var: f64 = 0.0;
                for j in 0..3 {
                    let (mut info, mut sum) = (1.0 / s(Param::BGx, j).powi(2), 0.0);
                    for (i, y) in ys.iter().enumerate() {
                        if i != k && !excluded[i] {
                            info += 1.0 / noise[i];
                            sum += y[j] / noise[i];
                        }
                    }
                    b[j] = sum / info;
                    var = var.max(1.0 / info);
                }
                let w = a.attitude * (a.w_mean - b);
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
            let up_plan = op.map_or(Vector3::z(), |o| o.initial.transpose() * Vector3::z());
            let up = a.f_mean.normalize();
            let up_angle = up.cross(&up_plan).norm().atan2(up.dot(&up_plan));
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
    let c = check(plan, unit, std::slice::from_ref(alignment))
        .pop()
        .expect("one alignment, one check");
    let name = plan
        .operations
        .get(k)
        .map_or_else(String::new, |o| o.name.clone());
    let up_plan = plan
        .operations
        .get(k)
        .map_or(Vector3::z(), |o| o.initial.transpose() * Vector3::z());
    let up = alignment.f_mean.normalize();
    let up_deg = up
        .cross(&up_plan)
        .norm()
        .atan2(up.dot(&up_plan))
        .to_degrees();
    if up_deg.is_nan() || up_deg > c.up_bound_deg {
        return Err(OrientationError::Up {
            op: k + 1,
            name,
            up_deg,
            bound_deg: c.up_bound_deg,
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
