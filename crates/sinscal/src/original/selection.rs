//! Which parameters the slopes identify: column-pivoted QR of the
//! prior-scaled regressors under a condition limit, and the aliases of the
//! fitted ones.

use nalgebra::DMatrix;

use crate::imu::{Param, ParamVector, N_PARAMS};

use super::slopes::{OperationSlopes, SLOPES_PER_OPERATION};

/// Condition-number limit of the prior-scaled slope regressors.
///
/// A parameter whose slope signature, after removing what the parameters
/// already chosen explain, is below 1/κ of the strongest signature moves the
/// slopes by less than 1/κ of what a 1σ accelerometer-bias error does. The
/// terms the short-time model neglects are already a few percent of that
/// strongest signal at short τ (gyro-bias growth and Earth-rate coupling,
/// see the module docs: 1–2% at τ = 30 s), so a parameter weaker than a few
/// percent would be estimated from the model error rather than from the
/// data: κ = 30 keeps what stands above that floor. On the default plan the
/// pivots fall off a cliff (docs/comparison.md): the last one kept is 0.19
/// of the strongest (condition 7.8), the first one left out (b_gz) 7e-4, so
/// any κ from 8 to ~1000 gives the same subset.
pub const DEFAULT_MAX_CONDITION: f64 = 30.0;

/// Largest RMS alias (in units of its prior σ) for which a fitted
/// parameter counts as estimated on its own. The left-out parameters are
/// ~1σ each; a fitted parameter whose estimate they shift by more than a
/// tenth of its prior σ is not determined by the slopes alone but only in
/// combination with them (the accelerometer scale factors: the slopes fix
/// their differences, never their mean, docs/plan.md).
pub const ALIAS_LIMIT: f64 = 0.1;

/// Relative difference below which two pivots of [`select_identifiable`]
/// are a tie: far above the rounding of the Gram–Schmidt sums (~1e-13 on
/// the default plan), far below any difference in signature that means
/// something (the pivots that matter differ by percents).
pub const PIVOT_TIE_TOLERANCE: f64 = 1e-9;

/// A fitted parameter that the slopes determine only in combination with
/// left-out ones: its estimate stands for `param + Σ c·other`.
#[derive(Debug, Clone, PartialEq)]
pub struct Alias {
    pub param: Param,
    /// RMS shift of its estimate by the left-out parameters drawn from the
    /// prior, in units of its prior σ.
    pub rms: f64,
    /// (other, c) in SI (the estimate of `param` is `param + Σ c·other`),
    /// for the terms whose shift is at least 0.05 prior σ, largest first.
    pub terms: Vec<(Param, f64)>,
}

impl Alias {
    /// `s_ax - 1.000·s_ay`.
    pub fn describe(&self) -> String {
        let mut s = self.param.name().to_string();
        for (p, c) in &self.terms {
            s.push_str(&format!(
                " {} {:.3}·{}",
                if *c < 0.0 { '-' } else { '+' },
                c.abs(),
                p.name()
            ));
        }
        s
    }
}

/// The parameters the slopes identify, found from the regressors.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// The columns of the least squares (pivoted QR under the condition
    /// limit), in state order.
    pub fitted: Vec<Param>,
    /// Of those, the ones determined individually (RMS alias ≤
    /// [`ALIAS_LIMIT`]), in state order: what the algorithm estimates.
    pub params: Vec<Param>,
    /// Fitted parameters determined only in combination.
    pub aliases: Vec<Alias>,
    /// Every parameter in pivot order with its pivot (the norm of its
    /// prior-scaled slope signature once the earlier ones are removed),
    /// relative to the first.
    pub pivots: Vec<(Param, f64)>,
    /// Condition number of the fitted prior-scaled columns.
    pub condition: f64,
    pub max_condition: f64,
}

impl Selection {
    /// Whether the algorithm estimates `p` on its own.
    pub fn contains(&self, p: Param) -> bool {
        self.params.contains(&p)
    }
    /// The parameters not estimated on their own, in state order.
    pub fn excluded(&self) -> Vec<Param> {
        Param::BASE
            .iter()
            .copied()
            .filter(|p| !self.contains(*p))
            .collect()
    }
}

/// The stacked slope regressors (2 rows per operation) scaled by the prior
/// σ: column j is the slope signature of a 1σ error of parameter j.
pub fn scaled_regressors(ops: &[OperationSlopes], prior_sigma: &ParamVector) -> DMatrix<f64> {
    let m = SLOPES_PER_OPERATION * ops.len();
    DMatrix::from_fn(m, N_PARAMS, |i, j| {
        ops[i / SLOPES_PER_OPERATION].regressor[(i % SLOPES_PER_OPERATION, j)] * prior_sigma[j]
    })
}

fn condition_number(a: &DMatrix<f64>, cols: &[usize]) -> f64 {
    if cols.len() > a.nrows() {
        return f64::INFINITY; // more unknowns than slope equations
    }
    let sub = a.select_columns(cols);
    let sv = sub.singular_values();
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Column-pivoted QR (modified Gram–Schmidt) of the prior-scaled slope
/// regressors: at each step the parameter with the largest remaining
/// signature; it is fitted while the condition number of the fitted
/// columns stays at or below `max_condition`. The pivot order is completed
/// for the report. Pivots within [`PIVOT_TIE_TOLERANCE`] (relative) of the
/// largest are a tie, broken by the parameter order (`Param::BASE`): on the
/// default plan s_ax and s_ay have the same signature to 13 digits, and the
/// rounding of the sums must not decide which one is fitted. Then the alias matrix M = (A_SᵀA_S)⁻¹A_SᵀA_O tells how
/// the left-out parameters shift each fitted estimate; a fitted parameter
/// counts as estimated when its RMS shift is at most [`ALIAS_LIMIT`].
pub fn select_identifiable(
    ops: &[OperationSlopes],
    prior_sigma: &ParamVector,
    max_condition: f64,
) -> Selection {
    let a = scaled_regressors(ops, prior_sigma);
    let mut residual = a.clone();
    let mut remaining: Vec<usize> = (0..N_PARAMS).collect();
    let mut order: Vec<(usize, f64)> = Vec::with_capacity(N_PARAMS);
    while !remaining.is_empty() {
        let norms: Vec<f64> = remaining
            .iter()
            .map(|&j| residual.column(j).norm())
            .collect();
        let largest = norms.iter().copied().fold(0.0, f64::max);
        // `remaining` stays in parameter order: the first near the largest.
        let pos = norms
            .iter()
            .position(|&n| n >= largest * (1.0 - PIVOT_TIE_TOLERANCE))
            .unwrap_or(0);
        let norm = norms[pos];
        let j = remaining.remove(pos);
        order.push((j, norm));
        if norm > 0.0 {
            let q = residual.column(j) / norm;
            for &i in &remaining {
                let d = q.dot(&residual.column(i));
                let new = residual.column(i) - &q * d;
                residual.set_column(i, &new);
            }
        }
    }
    let first = order.first().map_or(1.0, |o| o.1).max(f64::MIN_POSITIVE);
    let mut kept: Vec<usize> = Vec::new();
    let mut condition = 1.0;
    for &(j, norm) in &order {
        if norm <= 0.0 {
            break;
        }
        let mut trial = kept.clone();
        trial.push(j);
        let c = condition_number(&a, &trial);
        if c > max_condition {
            break;
        }
        kept = trial;
        condition = c;
    }
    kept.sort_unstable();
    let others: Vec<usize> = (0..N_PARAMS).filter(|j| !kept.contains(j)).collect();
    let mut params = Vec::new();
    let mut aliases = Vec::new();
    let a_s = a.select_columns(&kept);
    let alias = (!kept.is_empty() && !others.is_empty())
        .then(|| {
            (a_s.transpose() * &a_s)
                .cholesky()
                .map(|c| c.solve(&(a_s.transpose() * a.select_columns(&others))))
        })
        .flatten();
    for (r, &j) in kept.iter().enumerate() {
        let Some(m) = alias.as_ref() else {
            params.push(Param::BASE[j]);
            continue;
        };
        let row = m.row(r);
        let rms = row.norm();
        if rms <= ALIAS_LIMIT {
            params.push(Param::BASE[j]);
        } else {
            // Sorted by the shift in prior-σ units, reported in SI.
            let mut scaled: Vec<(usize, f64)> = others
                .iter()
                .zip(row.iter())
                .filter(|(_, c)| c.abs() >= 0.05)
                .map(|(&o, &c)| (o, c))
                .collect();
            scaled.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
            let terms = scaled
                .into_iter()
                .map(|(o, c)| (Param::BASE[o], c * prior_sigma[j] / prior_sigma[o]))
                .collect();
            aliases.push(Alias {
                param: Param::BASE[j],
                rms,
                terms,
            });
        }
    }
    Selection {
        fitted: kept.iter().map(|&j| Param::BASE[j]).collect(),
        params,
        aliases,
        pivots: order
            .iter()
            .map(|&(j, n)| (Param::BASE[j], n / first))
            .collect(),
        condition,
        max_condition,
    }
}

#[cfg(test)]
mod tie_tests {
    use super::*;
    use nalgebra::SMatrix;

    /// Three operations whose only signatures are s_ax (rows E) and s_ay
    /// (rows N, scaled by 1 + ε): equal norms when ε = 0.
    fn ops(eps: f64) -> Vec<OperationSlopes> {
        (0..3)
            .map(|k| {
                let mut regressor = SMatrix::<f64, SLOPES_PER_OPERATION, N_PARAMS>::zeros();
                regressor[(0, Param::SAx.index())] = 1.0 + 0.1 * k as f64;
                regressor[(1, Param::SAy.index())] = (1.0 + 0.1 * k as f64) * (1.0 + eps);
                OperationSlopes {
                    regressor,
                    turn_end: 0.0,
                    align_s: 1.0,
                    fits: Vec::new(),
                    curvature: SMatrix::zeros(),
                    schuler_rate2: 0.0,
                    coriolis_rate: 0.0,
                    bench_curvature_sigma: 0.0,
                }
            })
            .collect()
    }

    fn first_pivot(eps: f64) -> Param {
        let s = select_identifiable(&ops(eps), &ParamVector::repeat(1.0), DEFAULT_MAX_CONDITION);
        s.pivots[0].0
    }

    #[test]
    fn a_pivot_tie_is_broken_by_the_parameter_order() {
        // A difference of rounding size either way is a tie: s_ax (first in
        // Param::BASE) is taken, whichever sum rounded up. The largest norm
        // alone took s_ay at ε = +1e-14.
        for eps in [0.0, 1e-14, -1e-14, 3e-10, -3e-10] {
            assert_eq!(first_pivot(eps), Param::SAx, "ε = {eps:e}");
        }
        // A real difference is not a tie.
        assert_eq!(first_pivot(1e-6), Param::SAy);
        assert_eq!(first_pivot(-1e-6), Param::SAx);
        // Both are fitted either way (orthogonal signatures).
        let s = select_identifiable(
            &ops(1e-14),
            &ParamVector::repeat(1.0),
            DEFAULT_MAX_CONDITION,
        );
        assert_eq!(s.fitted, vec![Param::SAx, Param::SAy]);
        assert_eq!(s.pivots[1].0, Param::SAy);
    }
}
