//! Alignment at rest: the mean increments of the alignment interval, TRIAD
//! or levelling with the bench's heading, and the check of |f̄| against g.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::error::NavError;
use crate::earth::STANDARD_GRAVITY;
use crate::imu::AlignmentMode;
use crate::io::ImuSample;

/// Accumulates the increments of the alignment interval.
#[derive(Debug, Clone, Default)]
pub struct AlignAccumulator {
    pub sum_dtheta: Vector3<f64>,
    pub sum_dv: Vector3<f64>,
    pub duration: f64,
    pub samples: usize,
}

/// Result of an alignment: C_b^n and the averaged measurements it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    pub attitude: Matrix3<f64>,
    /// Mean specific force f̄ (body, m/s²).
    pub f_mean: Vector3<f64>,
    /// Mean angular rate ω̄ (body, rad/s).
    pub w_mean: Vector3<f64>,
    pub duration: f64,
}

impl AlignAccumulator {
    #[inline]
    pub fn add(&mut self, s: &ImuSample) {
        self.sum_dtheta += s.dtheta;
        self.sum_dv += s.dv;
        self.duration += s.dt;
        self.samples += 1;
    }

    /// TRIAD self-alignment (up = f̄/|f̄|, east ∝ ω̄×f̄, north = up×east), or
    /// levelling plus the bench's nominal heading.
    pub fn finish(&self, mode: AlignmentMode, nominal: &Rotation3<f64>) -> Alignment {
        let f = self.sum_dv / self.duration;
        let w = self.sum_dtheta / self.duration;
        let attitude = match mode {
            AlignmentMode::SelfAlign => {
                let up = f.normalize();
                let east = w.cross(&f).normalize();
                let north = up.cross(&east);
                Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()])
            }
            AlignmentMode::BenchHeading => levelled(&f, nominal),
        };
        Alignment {
            attitude,
            f_mean: f,
            w_mean: w,
            duration: self.duration,
        }
    }
}

/// C_b^n levelled from the mean specific force `f` (body), with the
/// heading of `nominal`: its North axis, in body axes, projected on the
/// horizontal plane. Bench-heading alignment, and what the orientation
/// check compares the Earth rate with in either mode.
pub fn levelled(f: &Vector3<f64>, nominal: &Rotation3<f64>) -> Matrix3<f64> {
    let up = f.normalize();
    let north_nominal = nominal.transpose() * Vector3::y();
    let east = north_nominal.cross(&up).normalize();
    let north = up.cross(&east);
    Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()])
}

pub(super) fn check_units(k: usize, a: &Alignment, g: f64) -> Result<(), NavError> {
    let f = a.f_mean.norm();
    if (f - g).abs() <= 0.05 * g {
        return Ok(());
    }
    let hint = if (f - 1.0).abs() < 0.05 {
        "the accelerometer increments look like g·s rather than m/s: multiply dv by 9.80665"
    } else if (f * STANDARD_GRAVITY - g).abs() < 0.05 * g {
        "dv looks divided by g: the log must be in m/s"
    } else if (f / 1000.0 - g).abs() < 0.05 * g || (f / 100.0 - g).abs() < 0.05 * g {
        "dv looks like mm/s or cm/s: the log must be in m/s"
    } else {
        "check that dv is in m/s (SI) and that the unit is at rest during alignment"
    };
    Err(NavError::Units {
        op: k + 1,
        f_mean: f,
        g,
        hint: hint.to_string(),
    })
}
