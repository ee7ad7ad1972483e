//! Shared numerics of the filters, each step written once:
//!
//! - on the reduced state (x_k, c) with its full covariance (the sequential
//!   filter and the smoother's forward pass): [`seed_reduced`],
//!   [`reduced_step`] (predict + velocity update), [`reduced_gravity`], built
//!   on a predict that touches only the active block ([`predict_block`]) and
//!   a Joseph-form update for a measurement of a few states
//!   ([`update_sparse`]);
//! - on the factored state x_k = M c + m + ε (the structured filter and the
//!   information form): [`BlockGivenConstants`] (seed, predict, whitening of
//!   the velocity measurement) and [`ConstantsFilter`] (Joseph update of c
//!   by a whitened measurement).

use std::ops::Range;

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Matrix2, SMatrix, SVector, Vector2};

use super::{FilterError, ScaledGravity, ScaledInterval, ScaledStart};
use crate::errmodel::{Interval, OperationStart};
use crate::telescope::{Mat7, Mat7C, Vec7, VecC, DV_E, DV_N, NC, NX};

/// Predict x_a ← Φ x_a + G x_c (+ noise Q on the a-block) where `a` is the
/// active block (7 states at `a0`) and `c` the constants (at `c0`). Only the
/// rows and columns of `a` change: O(n·(7 + n_c)).
#[allow(clippy::too_many_arguments)]
pub fn predict_block(
    p: &mut DMatrix<f64>,
    x: &mut DVector<f64>,
    a0: usize,
    c0: usize,
    phi: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    live: &[Range<usize>],
) {
    let na = phi.nrows();
    let nc = g.ncols();
    // New rows of the active block: M = Φ P[a, :] + G P[c, :] (live columns
    // only: the rows of blocks not yet started are zero).
    let m = phi * p.rows(a0, na) + g * p.rows(c0, nc);
    // New a-a block: M[:, a] Φᵀ + M[:, c] Gᵀ + Q.
    let maa = m.columns(a0, na) * phi.transpose() + m.columns(c0, nc) * g.transpose() + q;
    for r in live {
        for j in r.clone() {
            for i in 0..na {
                p[(a0 + i, j)] = m[(i, j)];
                p[(j, a0 + i)] = m[(i, j)];
            }
        }
    }
    for i in 0..na {
        for j in 0..na {
            p[(a0 + i, a0 + j)] = 0.5 * (maa[(i, j)] + maa[(j, i)]);
        }
    }
    let xa = phi * x.rows(a0, na) + g * x.rows(c0, nc);
    x.rows_mut(a0, na).copy_from(&xa);
}

/// A measurement z = H x + r whose H is nonzero only on the states `idx`
/// (H = h over those columns), r ~ N(0, R).
pub struct SparseMeasurement<'a> {
    pub idx: &'a [usize],
    pub h: &'a DMatrix<f64>,
    pub z: &'a DVector<f64>,
    pub r: &'a DMatrix<f64>,
}

/// Joseph-form update over the `live` rows and columns (all others are
/// zero). Returns the innovation.
pub fn update_sparse(
    p: &mut DMatrix<f64>,
    x: &mut DVector<f64>,
    meas: &SparseMeasurement<'_>,
    op: usize,
    live: &[Range<usize>],
) -> Result<DVector<f64>, FilterError> {
    let SparseMeasurement { idx, h, z, r } = *meas;
    let n = p.nrows();
    let m = h.nrows();
    // PHᵀ (n×m) from the columns idx.
    let mut pht = DMatrix::zeros(n, m);
    for (jj, &j) in idx.iter().enumerate() {
        for k in 0..m {
            let hk = h[(k, jj)];
            if hk != 0.0 {
                for i in 0..n {
                    pht[(i, k)] += p[(i, j)] * hk;
                }
            }
        }
    }
    let mut hpht = DMatrix::zeros(m, m);
    for (jj, &j) in idx.iter().enumerate() {
        for k in 0..m {
            for l in 0..m {
                hpht[(k, l)] += h[(k, jj)] * pht[(j, l)];
            }
        }
    }
    let s = &hpht + r;
    let chol = cholesky(s.clone(), op, "innovation covariance")?;
    // K = PHᵀ S⁻¹ (solve, never invert).
    let k = chol.solve(&pht.transpose()).transpose();
    let mut hx = DVector::zeros(m);
    for (jj, &j) in idx.iter().enumerate() {
        for l in 0..m {
            hx[l] += h[(l, jj)] * x[j];
        }
    }
    let innovation = z - hx;
    *x += &k * &innovation;
    // Joseph form P' = (I − KH)P(I − KH)ᵀ + KRKᵀ, expanded with U = PHᵀ:
    // P' = P − KUᵀ − UKᵀ + K(HPHᵀ + R)Kᵀ. Valid for any gain; computed over
    // the live rows and columns in contiguous column passes (the rounding
    // asymmetry is removed by [`symmetrize`] at each operation end).
    let ks = &k * &s;
    let data = p.as_mut_slice();
    for l in 0..m {
        let (kl, ul, ksl) = (k.column(l), pht.column(l), ks.column(l));
        let (kl, ul, ksl) = (kl.as_slice(), ul.as_slice(), ksl.as_slice());
        for rj in live {
            for j in rj.clone() {
                let (kj, uj) = (kl[j], ul[j]);
                let col = &mut data[j * n..(j + 1) * n];
                for ri in live {
                    let ri = ri.clone();
                    for ((c, (&ki, &ui)), &ksi) in col[ri.clone()]
                        .iter_mut()
                        .zip(kl[ri.clone()].iter().zip(&ul[ri.clone()]))
                        .zip(&ksl[ri])
                    {
                        *c += ksi * kj - ki * uj - ui * kj;
                    }
                }
            }
        }
    }
    Ok(innovation)
}

/// Eigenvalues and eigenvectors (columns) of a symmetric matrix, each
/// value the Rayleigh quotient vᵀMv of its own vector. nalgebra's
/// `SymmetricEigen` can return a value beside another value's vector
/// (dimforge/nalgebra#1109, an upstream defect; seen here on a 28×28 information matrix whose
/// null vector came out beside a value of 1e-10 but had vᵀMv = 40); the
/// quotient pairs them again.
pub fn symmetric_eigen(m: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    let eig = nalgebra::SymmetricEigen::new(m.clone());
    let vectors = eig.eigenvectors;
    let values = (0..vectors.ncols())
        .map(|k| {
            let v = vectors.column(k);
            (v.transpose() * m * v)[(0, 0)]
        })
        .collect();
    (values, vectors)
}

pub fn symmetrize(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
}

/// The Cholesky factor of a covariance, or the error naming operation
/// `op` (from 0) and what the matrix was.
pub fn cholesky(
    p: DMatrix<f64>,
    op: usize,
    context: &'static str,
) -> Result<Cholesky<f64, Dyn>, FilterError> {
    let finite = p.iter().all(|v| v.is_finite());
    finite
        .then(|| p.cholesky())
        .flatten()
        .ok_or(FilterError::NotPositiveDefinite {
            op: op + 1,
            context,
        })
}

/// Positive definiteness check (Cholesky) of a covariance.
pub fn check_pd(p: &DMatrix<f64>, op: usize, context: &'static str) -> Result<(), FilterError> {
    cholesky(p.clone(), op, context).map(|_| ())
}

/// Seeds block x_k of the reduced state (x_k at 0, c at NX) from the
/// conditional distribution x_k = L c + w at the operation start:
/// Cov(x_k, ·) = L Cov(c, ·), Cov(x_k) = L P_cc Lᵀ + W, x̂_k = L ĉ.
pub fn seed_reduced(p: &mut DMatrix<f64>, x: &mut DVector<f64>, s: &ScaledStart) {
    let nc = s.link.ncols();
    let n = NX + nc;
    let rows = &s.link * p.rows(NX, nc);
    let pbb = rows.columns(NX, nc) * s.link.transpose() + &s.noise;
    for j in 0..n {
        for i in 0..NX {
            p[(i, j)] = rows[(i, j)];
            p[(j, i)] = rows[(i, j)];
        }
    }
    for i in 0..NX {
        for j in 0..NX {
            p[(i, j)] = 0.5 * (pbb[(i, j)] + pbb[(j, i)]);
        }
    }
    let xb = &s.link * x.rows(NX, nc);
    x.rows_mut(0, NX).copy_from(&xb);
}

/// A gravity measurement (an alignment's or a rest's) on the reduced
/// state: a measurement of the constants only.
pub fn reduced_gravity(
    p: &mut DMatrix<f64>,
    x: &mut DVector<f64>,
    g: &ScaledGravity,
    op: usize,
) -> Result<(), FilterError> {
    let n = p.nrows();
    let idx: Vec<usize> = (NX..n).collect();
    let (z, r) = (
        DVector::from_element(1, g.z),
        DMatrix::from_element(1, 1, g.r),
    );
    let meas = SparseMeasurement {
        idx: &idx,
        h: &g.row,
        z: &z,
        r: &r,
    };
    update_sparse(p, x, &meas, op, std::slice::from_ref(&(0..n)))?;
    Ok(())
}

/// One output interval on the reduced state: predict x_k ← Φx_k + Gc, then
/// the velocity update. Returns the innovation.
pub fn reduced_step(
    p: &mut DMatrix<f64>,
    x: &mut DVector<f64>,
    m: &ScaledInterval,
    op: usize,
) -> Result<DVector<f64>, FilterError> {
    let all = 0..p.nrows();
    let live = std::slice::from_ref(&all);
    predict_block(p, x, 0, NX, &m.phi, &m.g, &m.q, live);
    let h = m.h.columns(DV_E, 2).into_owned();
    let meas = SparseMeasurement {
        idx: &[DV_E, DV_N],
        h: &h,
        z: &m.z,
        r: &m.r,
    };
    update_sparse(p, x, &meas, op, live)
}

/// One operation's block given the constants: x_k = M c + m + ε with ε ~
/// N(0, P) independent of c and of every other block (scaled coordinates).
/// Once the operation has ended, (M, m, P) stays valid for good: later data
/// depend on x_k only through c, so the posterior of x_k after any later
/// data is M ĉ + m with covariance M P_cc Mᵀ + P (and Cov(x_k, c) = M P_cc).
#[derive(Debug, Clone, PartialEq)]
pub struct BlockGivenConstants<const C: usize = NC> {
    pub m_c: Mat7C<C>,
    pub m_z: Vec7,
    pub p: Mat7,
}

/// A measurement of the constants alone, e = A c + n, n ~ N(0, S) independent
/// of c and of every other such measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Whitened<const D: usize, const C: usize = NC> {
    pub a: SMatrix<f64, D, C>,
    pub e: SVector<f64, D>,
    pub s: SMatrix<f64, D, D>,
    /// The block's gain K = PHᵀS⁻¹, which does not depend on the data (zero
    /// for a measurement of the constants alone).
    pub gain: SMatrix<f64, NX, D>,
}

impl<const C: usize> BlockGivenConstants<C> {
    /// At the operation start (scaled): M = L, m = 0, P = W.
    pub fn seed(start: &OperationStart<C>) -> Self {
        BlockGivenConstants {
            m_c: start.link,
            m_z: Vec7::zeros(),
            p: start.noise,
        }
    }

    /// x_k ← Φx_k + Gc + w: M ← ΦM + G, m ← Φm, P ← ΦPΦᵀ + Q (scaled).
    pub fn predict(&mut self, m: &Interval<C>) {
        self.predict_with(&m.phi, &m.g, &m.q);
    }

    /// [`BlockGivenConstants::predict`] from Φ, G and Q apart (a filter that
    /// keeps its scaled Φ and Q between intervals need not copy them).
    pub fn predict_with(&mut self, phi: &Mat7, g: &Mat7C<C>, q: &Mat7) {
        // ΦM + G column by column in place (sums over k ascending): fewer
        // instructions than nalgebra's generic loops for these sizes
        // (callgrind), and no 7×C temporaries.
        for (col, g_col) in self
            .m_c
            .as_mut_slice()
            .chunks_exact_mut(NX)
            .zip(g.as_slice().chunks_exact(NX))
        {
            let mut out = [0.0; NX];
            for (k, &m) in col.iter().enumerate() {
                let phi_k = &phi.as_slice()[k * NX..(k + 1) * NX];
                for (o, &p) in out.iter_mut().zip(phi_k) {
                    *o += p * m;
                }
            }
            for ((c, o), &gi) in col.iter_mut().zip(out).zip(g_col) {
                *c = o + gi;
            }
        }
        self.m_z = phi * self.m_z;
        self.p = phi * self.p * phi.transpose() + q;
    }

    /// The velocity measurement z = H x_k + r (H = diag(h) on δV_E, δV_N):
    /// returns it as a measurement of c, e = z − Hm = HM c + (Hε + r), and
    /// conditions (M, m, P) on it, K = PHᵀS⁻¹: M ← M − K·HM, m ← m + K e,
    /// P ← Joseph form.
    pub fn velocity(
        &mut self,
        m: &Interval<C>,
        h: [f64; 2],
        op: usize,
    ) -> Result<Whitened<2, C>, FilterError> {
        self.velocity_with(&m.z, &m.r, h, op)
    }

    /// [`BlockGivenConstants::velocity`] from the measurement z and its R.
    ///
    /// The Joseph form P' = (I − KH)P(I − KH)ᵀ + KRKᵀ is taken expanded
    /// with U = PHᵀ (7×2): P' = P − KUᵀ − UKᵀ + K·S·Kᵀ, valid for any gain
    /// like the product form, in rank-2 products instead of 7×7 ones.
    pub fn velocity_with(
        &mut self,
        z: &Vector2<f64>,
        r: &Matrix2<f64>,
        h: [f64; 2],
        op: usize,
    ) -> Result<Whitened<2, C>, FilterError> {
        let rows = [DV_E, DV_N];
        let a = SMatrix::<f64, 2, C>::from_fn(|r, j| h[r] * self.m_c[(rows[r], j)]);
        let e = Vector2::new(z[0] - h[0] * self.m_z[DV_E], z[1] - h[1] * self.m_z[DV_N]);
        // PHᵀ (7×2) and S = HPHᵀ + R.
        let pht = SMatrix::<f64, NX, 2>::from_fn(|i, r| self.p[(i, rows[r])] * h[r]);
        let s = Matrix2::from_fn(|r, c| h[r] * pht[(rows[r], c)]) + r;
        let chol = Cholesky::new(s).ok_or(FilterError::NotPositiveDefinite {
            op: op + 1,
            context: "innovation covariance",
        })?;
        let k = chol.solve(&pht.transpose()).transpose();
        // M ← M − K·HM column by column in place.
        for (col, aj) in self
            .m_c
            .as_mut_slice()
            .chunks_exact_mut(NX)
            .zip(a.as_slice().chunks_exact(2))
        {
            for (i, c) in col.iter_mut().enumerate() {
                *c -= k[(i, 0)] * aj[0] + k[(i, 1)] * aj[1];
            }
        }
        self.m_z += k * e;
        let kut = k * pht.transpose();
        let p = self.p - kut - kut.transpose() + (k * s) * k.transpose();
        self.p = 0.5 * (p + p.transpose());
        Ok(Whitened { a, e, s, gain: k })
    }

    /// Estimate and covariance of x_k given the constants' (ĉ, P_cc).
    pub fn expand(&self, c: &VecC<C>, p_cc: &SMatrix<f64, C, C>) -> (Vec7, Mat7) {
        let x = self.m_c * c + self.m_z;
        let p = self.m_c * p_cc * self.m_c.transpose() + self.p;
        (x, 0.5 * (p + p.transpose()))
    }
}

/// One measurement's innovation as the filter saw it: r = z − H x̂⁻ and its
/// covariance S = H P⁻ Hᵀ + R (m/s for the velocities, m/s² for gravity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation<const D: usize> {
    pub r: SVector<f64, D>,
    pub s: SMatrix<f64, D, D>,
    /// Normalized innovation squared rᵀS⁻¹r (χ² with D degrees of freedom
    /// when the model is right).
    pub nis: f64,
}

/// The constants c (scaled, all 28; δg inert without the gravity
/// measurement) with their covariance, updated by whitened measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantsFilter<const C: usize = NC> {
    pub c: VecC<C>,
    pub p: SMatrix<f64, C, C>,
}

impl<const C: usize> ConstantsFilter<C> {
    /// Prior: mean `c` (scaled), covariance I.
    pub fn new(c: VecC<C>) -> Self {
        ConstantsFilter {
            c,
            p: SMatrix::identity(),
        }
    }

    /// Joseph-form update by e = A c + n: innovation ρ = e − Aĉ with
    /// covariance S_ρ = A P Aᵀ + S, gain K = P Aᵀ S_ρ⁻¹ (by a solve), and
    /// P ← P − KUᵀ − UKᵀ + K S_ρ Kᵀ with U = P Aᵀ (valid for any gain).
    pub fn update<const D: usize>(
        &mut self,
        w: &Whitened<D, C>,
        op: usize,
    ) -> Result<Innovation<D>, FilterError> {
        let u = self.p * w.a.transpose();
        let s = w.a * u + w.s;
        let s = 0.5 * (s + s.transpose());
        let chol = Cholesky::new(s).ok_or(FilterError::NotPositiveDefinite {
            op: op + 1,
            context: "innovation covariance",
        })?;
        let r = w.e - w.a * self.c;
        let k = chol.solve(&u.transpose()).transpose();
        self.c += k * r;
        let ks = k * s;
        self.p += ks * k.transpose() - k * u.transpose() - u * k.transpose();
        let nis = r.dot(&chol.solve(&r));
        Ok(Innovation { r, s, nis })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each pair is an eigenpair, ‖Mv − λv‖ at rounding level of ‖M‖, on a
    /// matrix whose pairs nalgebra's `SymmetricEigen` is known to mix up
    /// (the 4×4 of dimforge/nalgebra#1109: recomposed from its own pairs it is
    /// 340 % off).
    #[test]
    fn eigenpairs_match_on_a_matrix_nalgebra_mixes_up() {
        #[rustfmt::skip]
        let m = DMatrix::from_row_slice(4, 4, &[
            -19884.07, -10.07188, 11.277279, -188560.63,
            -10.07188, 12.518197, 1.3770627, -102.97504,
            11.277279, 1.3770627, 14.587362, 113.26099,
            -188560.63, -102.97504, 113.26099, -1788112.3,
        ]);
        let norm = m.norm();
        let (values, vectors) = symmetric_eigen(&m);
        for (k, &l) in values.iter().enumerate() {
            let v = vectors.column(k);
            let r = (&m * v - v * l).norm();
            assert!(
                r < 1e-10 * norm,
                "pair {k}: residual {r:e} of ‖M‖ = {norm:e}"
            );
        }
        // And the trace: the values are the spectrum, none repeated.
        let trace: f64 = values.iter().sum();
        assert!(
            (trace - m.trace()).abs() < 1e-9 * norm,
            "{trace} vs {}",
            m.trace()
        );
    }
}
