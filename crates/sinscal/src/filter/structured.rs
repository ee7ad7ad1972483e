//! The structured telescopic filter: the posterior of the whole telescopic
//! state X = (x_1, …, x_K, c), with the blocks kept in factored form.
//!
//! At its operation start block k is x_k = L_k c + w_k with w_k independent
//! of all earlier data (docs/model.md §5), i.e. x_k = M c + m + ε with M = L_k, m = 0,
//! Cov(ε) = W_k ([`BlockGivenConstants`]). Each velocity measurement of the
//! operation is split into a measurement of c (e = HM c + noise, the noise
//! independent of c and of every earlier measurement) that updates the
//! constants' (ĉ, P_cc) ([`ConstantsFilter`]), and the conditioning of
//! (M, m, P) on it. Once the operation has ended its (M, m, P) is final: x_k
//! depends on later data only through c. The posterior of any block is
//! expanded on demand, x̂_k = M ĉ + m, Cov(x_k) = M P_cc Mᵀ + P,
//! Cov(x_k, c) = M P_cc, Cov(x_j, x_k) = M_j P_cc M_kᵀ: the same numbers as
//! the dense filter on the full P0 (`tests/filters.rs` holds them to 1e-9),
//! at a cost per step of O((7 + n_c)²), whatever the number of operations.

use nalgebra::{DMatrix, DVector, SMatrix};

use super::innovation::{InnovationLog, InnovationStats};
use super::kalman::{BlockGivenConstants, ConstantsFilter, Whitened};
use super::{FilterError, FilterSetup, Posterior, TelescopicFilter};
use crate::errmodel::{GravityMeasurement, Interval, ModelSink, OperationStart};
use crate::telescope::{VecC, NC, NX};

/// C is the number of constants (parameters + δg) of the unit's term set:
/// [`crate::telescope::NC`] (28), `NC_31` or `NC_46`; each is compiled with
/// static matrices.
pub struct StructuredFilter<const C: usize = NC> {
    pub setup: FilterSetup,
    constants: ConstantsFilter<C>,
    /// Every started block, the last one possibly still active.
    blocks: Vec<BlockGivenConstants<C>>,
    active: Option<usize>,
    innovations: InnovationLog,
}

impl<const C: usize> StructuredFilter<C> {
    pub fn new(setup: FilterSetup) -> Self {
        debug_assert_eq!(setup.layout.n_params() + 1, C);
        let mut c = VecC::<C>::zeros();
        for (i, v) in setup.scaled_prior_mean().iter().enumerate() {
            c[i] = *v;
        }
        let k = setup.layout.operations;
        StructuredFilter {
            setup,
            constants: ConstantsFilter::new(c),
            blocks: Vec::with_capacity(k),
            active: None,
            innovations: InnovationLog::new(k),
        }
    }

    /// Every velocity and gravity innovation so far, per operation.
    pub fn innovation_stats(&self) -> InnovationStats {
        self.innovations.stats()
    }

    /// Scaled estimate and covariance of (x_k, c) (7 + n_c), the reduced
    /// state of operation k given all data so far.
    pub fn block_and_constants_scaled(&self, k: usize) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let b = self.blocks.get(k)?;
        let nc = self.setup.layout.n_const();
        let (xb, pbb) = b.expand(&self.constants.c, &self.constants.p);
        let pbc: SMatrix<f64, NX, C> = b.m_c * self.constants.p;
        let n = NX + nc;
        let x = DVector::from_fn(n, |i, _| {
            if i < NX {
                xb[i]
            } else {
                self.constants.c[i - NX]
            }
        });
        let p = DMatrix::from_fn(n, n, |i, j| match (i < NX, j < NX) {
            (true, true) => pbb[(i, j)],
            (true, false) => pbc[(i, j - NX)],
            (false, true) => pbc[(j, i - NX)],
            (false, false) => self.constants.p[(i - NX, j - NX)],
        });
        Some((x, p))
    }

    /// Posterior of block k (SI): estimate and covariance of its 7 states.
    pub fn block_posterior(&self, k: usize) -> Option<Posterior> {
        let b = self.blocks.get(k)?;
        let (x, p) = b.expand(&self.constants.c, &self.constants.p);
        let d = self.setup.scaling.block_scale;
        Some(Posterior {
            estimate: DVector::from_fn(NX, |i, _| x[i] * d[i]),
            covariance: DMatrix::from_fn(NX, NX, |i, j| p[(i, j)] * d[i] * d[j]),
        })
    }

    /// The whole telescopic state's covariance (scaled, n×n), expanded from
    /// the factored blocks; blocks not yet started keep zero rows.
    pub fn full_covariance_scaled(&self) -> DMatrix<f64> {
        let layout = self.setup.layout;
        let (n, nc, c0) = (layout.n(), layout.n_const(), layout.constants().start);
        let pc = &self.constants.p;
        let mut p = DMatrix::zeros(n, n);
        let cross: Vec<SMatrix<f64, NX, C>> = self.blocks.iter().map(|b| b.m_c * pc).collect();
        for (j, bj) in self.blocks.iter().enumerate() {
            for (k, bk) in self.blocks.iter().enumerate() {
                let pjk = if j == k {
                    bj.expand(&self.constants.c, pc).1
                } else {
                    cross[j] * bk.m_c.transpose()
                };
                p.view_mut((NX * j, NX * k), (NX, NX)).copy_from(&pjk);
            }
            for i in 0..NX {
                for l in 0..nc {
                    p[(NX * j + i, c0 + l)] = cross[j][(i, l)];
                    p[(c0 + l, NX * j + i)] = cross[j][(i, l)];
                }
            }
        }
        for i in 0..nc {
            for l in 0..nc {
                p[(c0 + i, c0 + l)] = pc[(i, l)];
            }
        }
        p
    }

    /// The whole telescopic state's estimate (scaled).
    pub fn full_estimate_scaled(&self) -> DVector<f64> {
        let layout = self.setup.layout;
        let mut x = DVector::zeros(layout.n());
        for (k, b) in self.blocks.iter().enumerate() {
            let xb = b.m_c * self.constants.c + b.m_z;
            x.rows_mut(NX * k, NX).copy_from(&xb);
        }
        let c0 = layout.constants().start;
        for i in 0..layout.n_const() {
            x[c0 + i] = self.constants.c[i];
        }
        x
    }

    /// σ of state i of the whole telescopic state (SI).
    pub fn state_sigma(&self, i: usize) -> f64 {
        let layout = self.setup.layout;
        let c0 = layout.constants().start;
        if i >= c0 {
            let j = i - c0;
            return self.constants.p[(j, j)].max(0.0).sqrt() * self.setup.scaling.const_sigma[j];
        }
        let (k, r) = (i / NX, i % NX);
        match self.blocks.get(k) {
            Some(b) => {
                let p = b.expand(&self.constants.c, &self.constants.p).1;
                p[(r, r)].max(0.0).sqrt() * self.setup.scaling.block_scale[r]
            }
            None => f64::NAN,
        }
    }
}

impl<const C: usize> StructuredFilter<C> {
    /// A scaled gravity measurement: an update of the constants alone.
    fn gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        if !self.setup.layout.gravity {
            return Ok(());
        }
        let w = Whitened::<1, C> {
            a: m.row,
            e: SMatrix::from_element(m.z),
            s: SMatrix::from_element(m.r),
            gain: SMatrix::zeros(),
        };
        let inn = self.constants.update(&w, op)?;
        self.innovations.gravity(op, &inn);
        Ok(())
    }
}

impl<const C: usize> ModelSink<C> for StructuredFilter<C> {
    type Error = FilterError;

    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), FilterError> {
        if op != self.blocks.len() || op >= self.setup.layout.operations {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        let s = start.scaled(&self.setup.scaling);
        self.blocks.push(BlockGivenConstants::seed(&s));
        self.active = Some(op);
        self.gravity(op, &s.gravity)
    }

    fn interval(&mut self, op: usize, m: &Interval<C>) -> Result<(), FilterError> {
        if self.active != Some(op) {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        let m = m.scaled(&self.setup.scaling);
        let h = self.setup.scaling.velocity_h();
        let block = &mut self.blocks[op];
        block.predict(&m);
        let w = block.velocity(&m, h, op)?;
        let inn = self.constants.update(&w, op)?;
        self.innovations.velocity(op, m.t_nav, &inn);
        Ok(())
    }

    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        if self.active != Some(op) {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        self.gravity(op, &m.scaled(&self.setup.scaling))
    }

    fn end_operation(&mut self, op: usize) -> Result<(), FilterError> {
        self.active = None;
        let p = &mut self.constants.p;
        *p = 0.5 * (*p + p.transpose());
        let nc = self.setup.layout.n_const();
        let pc = p.view((0, 0), (nc, nc)).into_owned();
        let b = &self.blocks[op];
        if pc.iter().any(|v| !v.is_finite())
            || pc.cholesky().is_none()
            || b.p.iter().any(|v| !v.is_finite())
            || b.p.cholesky().is_none()
        {
            return Err(FilterError::NotPositiveDefinite {
                op: op + 1,
                context: "end of operation",
            });
        }
        Ok(())
    }
}

impl<const C: usize> TelescopicFilter for StructuredFilter<C> {
    fn posterior(&self) -> Posterior {
        let nc = self.setup.layout.n_const();
        let c = DVector::from_fn(nc, |i, _| self.constants.c[i]);
        let p = DMatrix::from_fn(nc, nc, |i, j| self.constants.p[(i, j)]);
        self.setup.unscale(&c, &p)
    }
}
