//! The checks on a segment's increments: the units of the specific force,
//! the gyro rate at rest, and motion (a window mean far from the median).

use super::error::NoiseError;
use super::segment_data::SegmentData;

/// Threshold of the motion check: window-mean rate more than this many
/// noise σ (robust, from the MAD) and more than MOTION_FLOOR from the median.
const MOTION_SIGMAS: f64 = 10.0;
/// 5e-3 rad/s ≈ 0.3 °/s: far below any bench turn, far above the bias
/// wander of a MEMS gyro at rest.
const MOTION_FLOOR_RAD_S: f64 = 5e-3;
const G0: f64 = crate::earth::STANDARD_GRAVITY;

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *m
}

/// Motion and units checks of one segment.
pub(super) fn check_segment(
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
