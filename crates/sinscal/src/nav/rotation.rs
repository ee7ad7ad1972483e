//! Attitude helpers: the quaternion of a DCM, the rotation quaternion of a
//! sample's angle increment, the cross-product matrix, the attitude error.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Unit quaternion q_b^n of a direction cosine matrix C_b^n that is
/// orthonormal to round-off (TRIAD's is by construction), by Shepperd's
/// method (J. Guidance Control 1, 1978, p. 223): the component of largest
/// magnitude is taken from the diagonal, the other three from the
/// off-diagonal sums and differences divided by it, so no branch divides by
/// a small number (the trace-only formula fails near 180°). A direct
/// conversion, not an iterative nearest-rotation fit: that one, started
/// from the identity, stalls for attitudes 180° away from it.
pub fn quaternion_from_dcm(c: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let tr = c[(0, 0)] + c[(1, 1)] + c[(2, 2)];
    let (w, x, y, z) = if tr >= c[(0, 0)].max(c[(1, 1)]).max(c[(2, 2)]) {
        let w = 0.5 * (1.0 + tr).sqrt();
        let d = 0.25 / w;
        (
            w,
            (c[(2, 1)] - c[(1, 2)]) * d,
            (c[(0, 2)] - c[(2, 0)]) * d,
            (c[(1, 0)] - c[(0, 1)]) * d,
        )
    } else if c[(0, 0)] >= c[(1, 1)] && c[(0, 0)] >= c[(2, 2)] {
        let x = 0.5 * (1.0 + c[(0, 0)] - c[(1, 1)] - c[(2, 2)]).sqrt();
        let d = 0.25 / x;
        (
            (c[(2, 1)] - c[(1, 2)]) * d,
            x,
            (c[(0, 1)] + c[(1, 0)]) * d,
            (c[(0, 2)] + c[(2, 0)]) * d,
        )
    } else if c[(1, 1)] >= c[(2, 2)] {
        let y = 0.5 * (1.0 - c[(0, 0)] + c[(1, 1)] - c[(2, 2)]).sqrt();
        let d = 0.25 / y;
        (
            (c[(0, 2)] - c[(2, 0)]) * d,
            (c[(0, 1)] + c[(1, 0)]) * d,
            y,
            (c[(1, 2)] + c[(2, 1)]) * d,
        )
    } else {
        let z = 0.5 * (1.0 - c[(0, 0)] - c[(1, 1)] + c[(2, 2)]).sqrt();
        let d = 0.25 / z;
        (
            (c[(1, 0)] - c[(0, 1)]) * d,
            (c[(0, 2)] + c[(2, 0)]) * d,
            (c[(1, 2)] + c[(2, 1)]) * d,
            z,
        )
    };
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z))
}

/// exp(v/2) as a unit quaternion, by series for the small angles of one
/// sample: with x² = |v|², 2 terms below x² = 1e-8 (truncation < x⁴/384 <
/// 3e-19), 3 below 1e-5 (< x⁶/46080 < 3e-20), 4 below 1e-4 (< x⁸/1.03e7 <
/// 1e-23), the exact form above.
#[inline]
pub(super) fn rotation_quaternion(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    // Taylor coefficients of cos(x/2) and sin(x/2)/x in x²; multiplied,
    // not divided (a division costs ten multiplications).
    const C1: f64 = -1.0 / 8.0;
    const C2: f64 = 1.0 / 384.0;
    const C3: f64 = -1.0 / 46_080.0;
    const S1: f64 = -1.0 / 48.0;
    const S2: f64 = 1.0 / 3840.0;
    const S3: f64 = -1.0 / 645_120.0;
    let x2 = v.norm_squared();
    let (c, s) = if x2 < 1e-8 {
        (1.0 + C1 * x2, 0.5 + S1 * x2)
    } else if x2 < 1e-5 {
        (1.0 + x2 * (C1 + C2 * x2), 0.5 + x2 * (S1 + S2 * x2))
    } else if x2 < 1e-4 {
        (
            1.0 + x2 * (C1 + x2 * (C2 + C3 * x2)),
            0.5 + x2 * (S1 + x2 * (S2 + S3 * x2)),
        )
    } else {
        return exact_rotation(v);
    };
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c, s * v.x, s * v.y, s * v.z))
}

/// exp(v/2) by sin and cos, for angles above the series' range (turns
/// faster than 1e-2 rad a sample); out of line, so that the step's hot
/// path does not carry it.
#[cold]
#[inline(never)]
fn exact_rotation(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*v)
}

/// The cross-product matrix [v×]: [v×]·w = v × w.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Attitude error φ of a computed attitude against the truth,
/// C̃ = (I − [φ×])·C (small-angle).
pub fn attitude_error(computed: &Matrix3<f64>, truth: &Matrix3<f64>) -> Vector3<f64> {
    let e = computed * truth.transpose();
    // e ≈ I − [φ×]: φ = −vee(skew part).
    -0.5 * Vector3::new(
        e[(2, 1)] - e[(1, 2)],
        e[(0, 2)] - e[(2, 0)],
        e[(1, 0)] - e[(0, 1)],
    )
}
