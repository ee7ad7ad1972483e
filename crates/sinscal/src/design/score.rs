//! How a selection scores: the objective's value on an information matrix,
//! the order of two scores, and the covariance ↔ information helpers.

use nalgebra::DMatrix;

use super::options::Objective;

/// Exponent of the smooth maximum used to rank greedy steps for `worst`.
const SOFTMAX_POWER: i32 = 8;

/// Symmetric inverse by Cholesky; None when not positive definite.
pub(super) fn spd_inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut inv = m.clone().cholesky()?.inverse();
    symmetrize(&mut inv);
    Some(inv)
}

fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// Scaled covariance D⁻¹PD⁻¹ of an analysis posterior.
pub(super) fn scaled(p: &DMatrix<f64>, sigma: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| {
        p[(i, j)] / (sigma[i] * sigma[j])
    })
}

/// Objective value (violation, primary, smooth surrogate) of an
/// information matrix; `cap` holds the largest allowed σ/prior per
/// included parameter (infinite: none). The violation Σ max(0, σ/cap − 1)
/// is zero when every cap holds.
pub(super) fn evaluate(
    m: &DMatrix<f64>,
    included: &[usize],
    cap: &[f64],
    objective: Objective,
) -> Option<(f64, f64, f64)> {
    let p = spd_inverse(m)?;
    let r: Vec<f64> = included.iter().map(|&i| p[(i, i)].max(0.0)).collect();
    let violation: f64 = r
        .iter()
        .zip(cap)
        .map(|(&v, &c)| (v.sqrt() / c - 1.0).max(0.0))
        .sum();
    let (primary, surrogate) = match objective {
        Objective::Worst => {
            let worst = r.iter().fold(0.0_f64, |a, &b| a.max(b));
            let soft = r
                .iter()
                .map(|&v| (v / worst).powi(SOFTMAX_POWER))
                .sum::<f64>()
                .powf(1.0 / SOFTMAX_POWER as f64)
                * worst;
            (worst.sqrt(), soft.sqrt())
        }
        Objective::Weighted => {
            let rms = (r.iter().sum::<f64>() / r.len() as f64).sqrt();
            (rms, rms)
        }
        Objective::DOptimal => {
            let k = included.len();
            let sub = DMatrix::from_fn(k, k, |a, b| p[(included[a], included[b])]);
            let chol = sub.cholesky()?;
            let logdet: f64 = (0..k).map(|i| chol.l()[(i, i)].ln()).sum::<f64>() * 2.0;
            let g = (logdet / (2.0 * k as f64)).exp();
            (g, g)
        }
    };
    Some((violation, primary, surrogate))
}

/// Lexicographic: smaller violation, then smaller primary, then smaller
/// surrogate, each with a relative tolerance against round-off.
pub(super) fn better(a: (f64, f64, f64), b: (f64, f64, f64)) -> bool {
    if a.0 < b.0 - 1e-9 {
        return true;
    }
    if a.0 > b.0 + 1e-9 {
        return false;
    }
    a.1 < b.1 * (1.0 - 1e-9) || (a.1 <= b.1 * (1.0 + 1e-12) && a.2 < b.2 * (1.0 - 1e-9))
}

/// What a greedy step decreases: the surrogate inflated by the violation.
pub(super) fn greedy_value(v: (f64, f64, f64)) -> f64 {
    v.2 * (1.0 + v.0)
}
