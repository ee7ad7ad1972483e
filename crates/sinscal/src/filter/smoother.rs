//! Fixed-interval (Rauch–Tung–Striebel) smoother over the telescopic state:
//! the history of each block x_k given all the data.
//!
//! Given c and the data up to T_k, x_k is independent of later data, and
//! x_k is constant after T_k; so the smoothed (x_k(T_k), c) is the final
//! estimate of the structured filter, and an RTS pass backwards over
//! operation k on the reduced state (x_k, c) gives x_k(t). The forward pass
//! of each operation is recomputed from its stored start (memory: one
//! operation's covariances at a time).

use nalgebra::DMatrix;

use super::kalman::{cholesky, reduced_step, symmetrize};
use super::structured::StructuredFilter;
use super::{FilterError, FilterSetup, StoredModel};
use crate::errmodel::ModelSink;
use crate::telescope::{DV_E, DV_N, NX};

/// Smoothed history of one operation's block, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockHistory {
    /// Time since navigation start at each output (s).
    pub t_nav: Vec<f64>,
    /// x_k at each output: [δx_E, δx_N, δV_E, δV_N, φ_E, φ_N, φ_U].
    pub x: Vec<[f64; NX]>,
    /// σ of each component.
    pub sigma: Vec<[f64; NX]>,
    /// Velocity residual z − H x̂ (m/s), E and N.
    pub residual: Vec<[f64; 2]>,
}

/// Smooths every operation of a stored model. Also returns the structured
/// filter that produced the final estimate.
pub fn smooth<const C: usize>(
    setup: &FilterSetup,
    model: &StoredModel<C>,
) -> Result<(StructuredFilter<C>, Vec<BlockHistory>), FilterError> {
    let nc = setup.layout.n_const();
    let n = NX + nc;
    // Forward pass of the full filter, keeping the (x_k, c) state at each
    // operation start (after its gravity measurement).
    let mut filter = StructuredFilter::<C>::new(setup.clone());
    let mut starts = Vec::with_capacity(model.starts.len());
    for (k, (s, ints)) in model.starts.iter().zip(&model.intervals).enumerate() {
        filter.begin_operation(k, s)?;
        starts.push(
            filter
                .block_and_constants_scaled(k)
                .ok_or(FilterError::OutOfOrder { op: k + 1 })?,
        );
        for m in ints {
            filter.interval(k, m)?;
        }
        // The rests' gravity measurements act on the constants only: after
        // the last interval, as the model's replay puts them.
        for m in model.rests.get(k).into_iter().flatten() {
            filter.rest_gravity(k, m)?;
        }
        filter.end_operation(k)?;
    }
    let dx = setup.scaling.block_scale;
    let mut histories = Vec::with_capacity(model.starts.len());
    for (k, ints) in model.intervals.iter().enumerate() {
        // Recompute op k's forward pass on (x_k, c), storing x⁺, P⁺.
        let (mut x, mut p) = starts[k].clone();
        let mut xs = Vec::with_capacity(ints.len());
        let mut ps = Vec::with_capacity(ints.len());
        let scaled: Vec<_> = ints.iter().map(|m| setup.scale_interval(m)).collect();
        for m in &scaled {
            reduced_step(&mut p, &mut x, m, k)?;
            xs.push(x.clone());
            ps.push(p.clone());
        }
        // Terminal condition: the final telescopic estimate of (x_k, c).
        let (mut x_s, mut p_s) = filter
            .block_and_constants_scaled(k)
            .ok_or(FilterError::OutOfOrder { op: k + 1 })?;
        let mut out_x = vec![[0.0; NX]; ints.len()];
        let mut out_s = vec![[0.0; NX]; ints.len()];
        let last = ints.len().saturating_sub(1);
        for m in (0..ints.len()).rev() {
            if m < last {
                let f = transition(&scaled[m + 1].phi, &scaled[m + 1].g, nc);
                let mut qf = DMatrix::zeros(n, n);
                qf.view_mut((0, 0), (NX, NX)).copy_from(&scaled[m + 1].q);
                let p_pred = &f * &ps[m] * f.transpose() + qf;
                let chol = cholesky(p_pred.clone(), k, "smoother prediction")?;
                // J = P⁺ Fᵀ (P⁻)⁻¹, by a solve.
                let j = chol.solve(&(&f * &ps[m])).transpose();
                x_s = &xs[m] + &j * (&x_s - &f * &xs[m]);
                p_s = &ps[m] + &j * (&p_s - &p_pred) * j.transpose();
                symmetrize(&mut p_s);
            }
            for i in 0..NX {
                out_x[m][i] = x_s[i] * dx[i];
                out_s[m][i] = p_s[(i, i)].max(0.0).sqrt() * dx[i];
            }
        }
        let residual = ints
            .iter()
            .zip(&out_x)
            .map(|(m, x)| [m.z[0] - x[DV_E], m.z[1] - x[DV_N]])
            .collect();
        histories.push(BlockHistory {
            t_nav: ints.iter().map(|m| m.t_nav).collect(),
            x: out_x,
            sigma: out_s,
            residual,
        });
    }
    Ok((filter, histories))
}

fn transition(phi: &DMatrix<f64>, g: &DMatrix<f64>, nc: usize) -> DMatrix<f64> {
    let n = NX + nc;
    let mut f = DMatrix::<f64>::identity(n, n);
    f.view_mut((0, 0), (NX, NX)).copy_from(phi);
    f.view_mut((0, NX), (NX, nc)).copy_from(g);
    f
}
