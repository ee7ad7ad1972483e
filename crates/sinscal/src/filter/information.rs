//! The telescopic filter's posterior of the constants in information form,
//! read off at several cut-off times in one pass (the Monte Carlo study
//! sweeps the post-turn navigation time τ this way, [`crate::study`]).
//!
//! Same factored block as the structured filter ([`BlockGivenConstants`]):
//! per operation k, x_k = M c + m + ε, each velocity output is whitened into
//! a measurement of c, e = Ã c + n (n ~ N(0, S), independent of c and of
//! every other output), and the information it carries is added,
//!
//! ```text
//! J += ÃᵀS⁻¹Ã,   h += ÃᵀS⁻¹e
//! ```
//!
//! Posterior of the scaled constants: Λ = I + ΣJ (+ the gravity rows),
//! ĉ = Λ⁻¹(c̄ + Σh). Because the blocks are conditionally independent given
//! c, the sum over operations is the posterior of the telescopic filter of
//! docs/model.md §5 (`tests/compare.rs` holds it to the structured filter), and the
//! partial sums up to any output are the posterior of the experiment that
//! stops there.

use nalgebra::{Cholesky, DMatrix, DVector, SMatrix, SVector};

use super::kalman::BlockGivenConstants;
use super::{FilterError, FilterSetup, Posterior};
use crate::errmodel::{Interval, Mat7, Mat7C, ModelSink, OperationStart, NC};
use crate::telescope::Scaling;

type MatCC = SMatrix<f64, NC, NC>;
type VecCC = SVector<f64, NC>;

/// Information-form posterior of the constants at several cut-offs (see
/// the module docs). A [`ModelSink`]: it consumes the same model stream as
/// the other filters, in the same scaled coordinates ([`Scaling`]).
pub struct WindowedInformation {
    gravity: bool,
    n_const: usize,
    scaling: Scaling,
    prior_mean: VecCC,
    /// `cutoffs[w][k]`: the last navigation time (s since the navigation
    /// start of operation k) that window w takes.
    cutoffs: Vec<Vec<f64>>,
    /// Information and information vector of each window, all operations
    /// (full symmetric matrices).
    total_j: Vec<MatCC>,
    total_h: Vec<VecCC>,
    // Current operation.
    op: Option<usize>,
    next_window: usize,
    block: Option<BlockGivenConstants>,
    /// The current operation's information, lower triangle only.
    j_op: MatCC,
    h_op: VecCC,
    /// G̃ = D_x⁻¹GD_c entry by entry: G ∘ (dc_j / dx_i).
    g_factor: Mat7C,
    /// The last Φ and Q as they came and scaled ([`Scaling::scale_interval`]):
    /// they depend on the interval length only, so at rest they repeat.
    scaled_transition: Option<(Mat7, Mat7, Mat7, Mat7)>,
}

impl WindowedInformation {
    /// `setup` as for the other filters (its prior mean is used); one window
    /// per entry of `cutoffs`, each with one cut-off per operation.
    pub fn new(setup: &FilterSetup, cutoffs: Vec<Vec<f64>>) -> Self {
        let windows = cutoffs.len();
        let n_const = setup.layout.n_const();
        let mut prior_mean = VecCC::zeros();
        for (i, v) in setup.scaled_prior_mean().iter().enumerate() {
            prior_mean[i] = *v;
        }
        WindowedInformation {
            gravity: setup.layout.gravity,
            n_const,
            scaling: setup.scaling.clone(),
            prior_mean,
            cutoffs,
            total_j: vec![MatCC::zeros(); windows],
            total_h: vec![VecCC::zeros(); windows],
            op: None,
            next_window: 0,
            block: None,
            j_op: MatCC::zeros(),
            h_op: VecCC::zeros(),
            g_factor: Mat7C::from_fn(|i, j| {
                setup.scaling.const_sigma.get(j).copied().unwrap_or(0.0)
                    / setup.scaling.block_scale[i]
            }),
            scaled_transition: None,
        }
    }

    /// Adds the current operation's information to windows up to (not
    /// including) `until`.
    fn close_windows(&mut self, until: usize) {
        if self.next_window >= until {
            return;
        }
        let j_op = self.j_op.lower_triangle() + self.j_op.lower_triangle().transpose()
            - MatCC::from_diagonal(&self.j_op.diagonal());
        while self.next_window < until {
            let w = self.next_window;
            self.total_j[w] += j_op;
            self.total_h[w] += self.h_op;
            self.next_window += 1;
        }
    }

    /// Posterior of the constants (SI, 27 or 28 like the filters) of
    /// window `w`.
    pub fn posterior(&self, w: usize) -> Result<Posterior, FilterError> {
        let mut lambda = self.total_j[w] + MatCC::identity();
        lambda = 0.5 * (lambda + lambda.transpose());
        let chol = Cholesky::new(lambda).ok_or(FilterError::NotPositiveDefinite {
            op: self.cutoffs.get(w).map_or(0, |c| c.len()),
            context: "information matrix",
        })?;
        let cov = chol.inverse();
        let est = chol.solve(&(self.prior_mean + self.total_h[w]));
        let n = self.n_const;
        let dc = &self.scaling.const_sigma;
        Ok(Posterior {
            estimate: DVector::from_fn(n, |i, _| est[i] * dc[i]),
            covariance: DMatrix::from_fn(n, n, |i, j| cov[(i, j)] * dc[i] * dc[j]),
        })
    }
}

impl ModelSink for WindowedInformation {
    type Error = FilterError;

    fn begin_operation(&mut self, op: usize, s: &OperationStart) -> Result<(), FilterError> {
        if self.op.is_some_and(|k| k >= op) || self.cutoffs.iter().any(|c| c.len() <= op) {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        self.op = Some(op);
        self.next_window = 0;
        let s = self.scaling.scale_start(s);
        self.block = Some(BlockGivenConstants::seed(&s));
        self.j_op = MatCC::zeros();
        self.h_op = VecCC::zeros();
        if self.gravity {
            // A direct measurement of the constants, in every window.
            let row = s.gravity_row.transpose();
            let j = row * row.transpose() / s.gravity_r;
            let h = row * (s.gravity_z / s.gravity_r);
            for w in 0..self.total_j.len() {
                self.total_j[w] += j;
                self.total_h[w] += h;
            }
        }
        Ok(())
    }

    fn interval(&mut self, op: usize, m: &Interval) -> Result<(), FilterError> {
        if self.op != Some(op) {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        // Windows that end before this output take what came before it.
        let mut until = self.next_window;
        while until < self.cutoffs.len() && m.t_nav > self.cutoffs[until][op] {
            until += 1;
        }
        self.close_windows(until);
        if self.next_window == self.cutoffs.len() {
            return Ok(()); // beyond the longest window
        }
        // Scaled as by `Scaling::scale_interval`, without a copy of the
        // interval; Φ̃ and Q̃ only when Φ or Q differ from the last ones.
        let fresh = match &self.scaled_transition {
            Some((phi, q, _, _)) => *phi != m.phi || *q != m.q,
            None => true,
        };
        if fresh {
            let (dx, scaled) = (&self.scaling.block_scale, &mut self.scaled_transition);
            *scaled = Some((
                m.phi,
                m.q,
                Mat7::from_fn(|i, j| m.phi[(i, j)] * dx[j] / dx[i]),
                Mat7::from_fn(|i, j| m.q[(i, j)] / (dx[i] * dx[j])),
            ));
        }
        let (_, _, phi, q) = self.scaled_transition.as_ref().expect("set above");
        let g = m.g.component_mul(&self.g_factor);
        let h = self.scaling.velocity_h();
        let block = self
            .block
            .as_mut()
            .ok_or(FilterError::OutOfOrder { op: op + 1 })?;
        block.predict_with(phi, &g, q);
        let w = block.velocity_with(&m.z, &m.r, h, op)?;
        // Whitened by S = LLᵀ: b = L⁻¹Ã, y = L⁻¹e, so ÃᵀS⁻¹Ã = bᵀb and
        // ÃᵀS⁻¹e = bᵀy; two rank-one updates of the lower triangle.
        let not_pd = FilterError::NotPositiveDefinite {
            op: op + 1,
            context: "innovation covariance",
        };
        let l00 = w.s[(0, 0)].sqrt();
        let l10 = w.s[(1, 0)] / l00;
        let d11 = w.s[(1, 1)] - l10 * l10;
        if !(l00 > 0.0 && d11 > 0.0) {
            return Err(not_pd);
        }
        let l11 = d11.sqrt();
        let b0 = w.a.row(0).transpose() / l00;
        let b1 = (w.a.row(1).transpose() - b0 * l10) / l11;
        let y0 = w.e[0] / l00;
        let y1 = (w.e[1] - l10 * y0) / l11;
        // J += b₀b₀ᵀ + b₁b₁ᵀ on the lower triangle, one pass over its
        // columns (nalgebra's `syger` takes six times the instructions).
        let (u, v) = (b0.as_slice(), b1.as_slice());
        for (j, col) in self.j_op.as_mut_slice().chunks_exact_mut(NC).enumerate() {
            let (uj, vj) = (u[j], v[j]);
            for ((x, &ui), &vi) in col[j..].iter_mut().zip(&u[j..]).zip(&v[j..]) {
                *x += ui * uj + vi * vj;
            }
        }
        self.h_op.axpy(y0, &b0, 1.0);
        self.h_op.axpy(y1, &b1, 1.0);
        Ok(())
    }

    fn end_operation(&mut self, _op: usize) -> Result<(), FilterError> {
        self.close_windows(self.cutoffs.len());
        self.block = None;
        Ok(())
    }
}
