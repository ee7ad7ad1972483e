//! The dense reference filter: plain n×n matrices, the full P0 of docs/model.md §5
//! built from every operation's alignment links before the first step.
//! O(n³) per step; it exists to check the structured filter.

use nalgebra::{DMatrix, DVector};

use super::kalman::check_pd;
use super::ScaledGravity;
use super::{FilterError, FilterSetup, Posterior, TelescopicFilter};
use crate::errmodel::{GravityMeasurement, Interval, ModelSink, OperationStart};
use crate::telescope::NX;

pub struct DenseFilter {
    pub setup: FilterSetup,
    pub p: DMatrix<f64>,
    pub x: DVector<f64>,
    started: usize,
}

impl DenseFilter {
    /// P0 = [L P_c Lᵀ + W, L P_c; P_c Lᵀ, P_c] from all operation starts.
    pub fn new<const C: usize>(setup: FilterSetup, starts: &[OperationStart<C>]) -> Self {
        let layout = setup.layout;
        let (n, nc, c0) = (layout.n(), layout.n_const(), layout.constants().start);
        // T = [L; I] maps c to (x_1..x_K, c); P0 = T P_c Tᵀ + blockdiag(W).
        let mut t = DMatrix::zeros(n, nc);
        let mut w = DMatrix::zeros(n, n);
        for (k, s) in starts.iter().enumerate() {
            let s = setup.scale_start(s);
            t.view_mut((NX * k, 0), (NX, nc)).copy_from(&s.link);
            w.view_mut((NX * k, NX * k), (NX, NX)).copy_from(&s.noise);
        }
        t.view_mut((c0, 0), (nc, nc)).fill_with_identity();
        let p_c = DMatrix::<f64>::identity(nc, nc);
        let p = &t * p_c * t.transpose() + w;
        let x = &t * setup.scaled_prior_mean();
        DenseFilter {
            setup,
            p,
            x,
            started: 0,
        }
    }

    fn update(
        &mut self,
        h: &DMatrix<f64>,
        z: &DVector<f64>,
        r: &DMatrix<f64>,
        op: usize,
    ) -> Result<(), FilterError> {
        let n = self.p.nrows();
        let pht = &self.p * h.transpose();
        let s = h * &pht + r;
        let chol = super::kalman::cholesky(s, op, "innovation covariance")?;
        let k = chol.solve(&pht.transpose()).transpose();
        self.x += &k * (z - h * &self.x);
        let i_kh = DMatrix::<f64>::identity(n, n) - &k * h;
        let p = &i_kh * &self.p * i_kh.transpose() + &k * r * k.transpose();
        self.p = 0.5 * (&p + p.transpose());
        Ok(())
    }
}

impl DenseFilter {
    /// A gravity measurement: a row on the constants only.
    fn gravity(&mut self, g: &ScaledGravity, op: usize) -> Result<(), FilterError> {
        let layout = self.setup.layout;
        if !layout.gravity {
            return Ok(());
        }
        let mut h = DMatrix::zeros(1, layout.n());
        h.view_mut((0, layout.constants().start), (1, layout.n_const()))
            .copy_from(&g.row);
        self.update(
            &h,
            &DVector::from_element(1, g.z),
            &DMatrix::from_element(1, 1, g.r),
            op,
        )
    }
}

impl<const C: usize> ModelSink<C> for DenseFilter {
    type Error = FilterError;

    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), FilterError> {
        if op != self.started {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        self.started += 1;
        let s = self.setup.scale_start(start);
        self.gravity(&s.gravity, op)
    }

    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        let g = self.setup.scale_gravity(m);
        self.gravity(&g, op)
    }

    fn interval(&mut self, op: usize, m: &Interval<C>) -> Result<(), FilterError> {
        let m = self.setup.scale_interval(m);
        let layout = self.setup.layout;
        let n = layout.n();
        let (b, c0, nc) = (
            layout.block(op).start,
            layout.constants().start,
            layout.n_const(),
        );
        let mut f = DMatrix::<f64>::identity(n, n);
        f.view_mut((b, b), (NX, NX)).copy_from(&m.phi);
        f.view_mut((b, c0), (NX, nc)).copy_from(&m.g);
        let mut q = DMatrix::zeros(n, n);
        q.view_mut((b, b), (NX, NX)).copy_from(&m.q);
        self.p = &f * &self.p * f.transpose() + q;
        self.x = &f * &self.x;
        let mut h = DMatrix::zeros(2, n);
        h.view_mut((0, b), (2, NX)).copy_from(&m.h);
        self.update(&h, &m.z, &m.r, op)
    }

    fn end_operation(&mut self, op: usize) -> Result<(), FilterError> {
        check_pd(&self.p, op, "end of operation")
    }
}

impl TelescopicFilter for DenseFilter {
    fn posterior(&self) -> Posterior {
        let c = self.setup.layout.constants();
        let pc = self
            .p
            .view((c.start, c.start), (c.len(), c.len()))
            .into_owned();
        self.setup
            .unscale(&self.x.rows(c.start, c.len()).into_owned(), &pc)
    }
}
