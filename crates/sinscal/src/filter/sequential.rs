//! The reduced sequential filter: state (x_k, c) only, with its full
//! covariance, re-initialized at each operation start from the conditional
//! distribution x_k = L_k c + w_k.
//!
//! An independent check of the structured filter's factored form: a plain
//! covariance filter on 7 + n_c states. It gives the same estimate and
//! covariance of c (the equivalence test holds them to 1e-9) but not the
//! cross-covariances of finished blocks.

use nalgebra::{DMatrix, DVector};

use super::kalman::{check_pd, reduced_gravity, reduced_step, seed_reduced, symmetrize};
use super::{FilterError, FilterSetup, Posterior, TelescopicFilter};
use crate::errmodel::{GravityMeasurement, Interval, ModelSink, OperationStart};
use crate::telescope::NX;

pub struct SequentialFilter {
    pub setup: FilterSetup,
    /// Scaled covariance of (x_k, c).
    pub p: DMatrix<f64>,
    /// Scaled estimate of (x_k, c).
    pub x: DVector<f64>,
    started: usize,
}

impl SequentialFilter {
    pub fn new(setup: FilterSetup) -> Self {
        let nc = setup.layout.n_const();
        let mut p = DMatrix::zeros(NX + nc, NX + nc);
        let mut x = DVector::zeros(NX + nc);
        for i in NX..NX + nc {
            p[(i, i)] = 1.0;
        }
        x.rows_mut(NX, nc).copy_from(&setup.scaled_prior_mean());
        SequentialFilter {
            setup,
            p,
            x,
            started: 0,
        }
    }
}

impl<const C: usize> ModelSink<C> for SequentialFilter {
    type Error = FilterError;

    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), FilterError> {
        if op != self.started || op >= self.setup.layout.operations {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        self.started += 1;
        let s = self.setup.scale_start(start);
        seed_reduced(&mut self.p, &mut self.x, &s);
        if self.setup.layout.gravity {
            reduced_gravity(&mut self.p, &mut self.x, &s.gravity, op)?;
        }
        Ok(())
    }

    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        if self.setup.layout.gravity {
            let g = self.setup.scale_gravity(m);
            reduced_gravity(&mut self.p, &mut self.x, &g, op)?;
        }
        Ok(())
    }

    fn interval(&mut self, op: usize, m: &Interval<C>) -> Result<(), FilterError> {
        let m = self.setup.scale_interval(m);
        reduced_step(&mut self.p, &mut self.x, &m, op)?;
        Ok(())
    }

    fn end_operation(&mut self, op: usize) -> Result<(), FilterError> {
        symmetrize(&mut self.p);
        check_pd(&self.p, op, "end of operation")
    }
}

impl TelescopicFilter for SequentialFilter {
    fn posterior(&self) -> Posterior {
        let nc = self.setup.layout.n_const();
        let pc = self.p.view((NX, NX), (nc, nc)).into_owned();
        self.setup.unscale(&self.x.rows(NX, nc).into_owned(), &pc)
    }
}
