//! Kalman filters on the telescopic state (docs/model.md §5). Four filters with the
//! same inputs (a [`ModelSink`] stream) and the same posterior of the
//! constants:
//!
//! - [`structured::StructuredFilter`]: the whole telescopic state with each
//!   block kept as x_k = M c + m + ε and expanded on demand; a step costs
//!   O((7 + n_c)²) whatever the number of operations. The one the tool uses;
//!   it also records the innovations ([`innovation`]).
//! - [`dense::DenseFilter`]: plain n×n matrices from the full P0 (needs the
//!   whole model in advance: it reads a [`StoredModel`]). The reference.
//! - [`sequential::SequentialFilter`]: state (x_k, c) only with its full
//!   covariance, re-initialized from the conditional distribution at each
//!   operation start.
//! - [`information::WindowedInformation`]: the posterior of the constants
//!   in information form at several cut-off times in one pass (the study).
//!
//! Shared numerics are in [`kalman`]. All work in scaled coordinates (see
//! [`crate::telescope::Scaling`]), use the Joseph form, enforce symmetry and
//! check positive definiteness.

pub mod dense;
pub mod information;
pub mod innovation;
pub mod kalman;
pub mod sequential;
pub mod smoother;
pub mod structured;

pub use innovation::{ChiSquareTest, ConsistencyTest, InnovationStats, OperationNis, Outlier};

use nalgebra::{DMatrix, DVector};

use crate::errmodel::{GravityMeasurement, Interval, ModelSink, OperationStart};
use crate::telescope::{Layout, Scaling};
use crate::telescope::{DV_E, DV_N, NC, NX};

/// Numerical failure of a filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("covariance lost positive definiteness in operation {op} ({context}); the prior may be singular or the data inconsistent")]
    NotPositiveDefinite { op: usize, context: &'static str },
    #[error("operation {op} started twice or out of order")]
    OutOfOrder { op: usize },
    #[error("operation {op}: the run's output at {t_nav} s (since navigation start) is not the recorded run's output at {expected} s: the logs are not on the same timeline")]
    OffTimeline {
        op: usize,
        t_nav: f64,
        expected: f64,
    },
    #[error("operation {op} ended before the recorded run's output at {expected} s (since navigation start): the logs are not on the same timeline")]
    MissingOutput { op: usize, expected: f64 },
}

/// Estimate of the constants (p[, δg]) and its covariance, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    pub estimate: DVector<f64>,
    pub covariance: DMatrix<f64>,
}

impl Posterior {
    pub fn sigma(&self, i: usize) -> f64 {
        self.covariance[(i, i)].max(0.0).sqrt()
    }
    pub fn correlation(&self) -> DMatrix<f64> {
        let n = self.estimate.len();
        DMatrix::from_fn(n, n, |i, j| {
            let d = (self.covariance[(i, i)] * self.covariance[(j, j)]).sqrt();
            if d > 0.0 {
                self.covariance[(i, j)] / d
            } else {
                0.0
            }
        })
    }
}

/// Everything a filter needs besides the model stream.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterSetup {
    pub layout: Layout,
    pub scaling: Scaling,
    /// Prior mean of the constants (SI), zero unless iterating.
    pub prior_mean: DVector<f64>,
}

impl FilterSetup {
    pub fn new(layout: Layout, scaling: Scaling) -> Self {
        let nc = layout.n_const();
        FilterSetup {
            layout,
            scaling,
            prior_mean: DVector::zeros(nc),
        }
    }
    fn dc(&self) -> DVector<f64> {
        let nc = self.layout.n_const();
        DVector::from_row_slice(&self.scaling.const_sigma[..nc])
    }
    /// Scaled prior mean of the constants.
    pub fn scaled_prior_mean(&self) -> DVector<f64> {
        self.prior_mean.component_div(&self.dc())
    }
    /// Back to SI.
    pub fn unscale(&self, c: &DVector<f64>, p: &DMatrix<f64>) -> Posterior {
        let dc = self.dc();
        Posterior {
            estimate: c.component_mul(&dc),
            covariance: DMatrix::from_fn(dc.len(), dc.len(), |i, j| p[(i, j)] * dc[i] * dc[j]),
        }
    }
}

/// Operation start in scaled coordinates.
pub struct ScaledStart {
    pub link: DMatrix<f64>,
    pub noise: DMatrix<f64>,
    pub gravity: ScaledGravity,
}

/// A gravity measurement in scaled coordinates: a 1×n_c row, z and r in SI.
pub struct ScaledGravity {
    pub row: DMatrix<f64>,
    pub z: f64,
    pub r: f64,
}

/// Interval in scaled coordinates; H̃ picks δV_E, δV_N times their scales.
pub struct ScaledInterval {
    pub phi: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub h: DMatrix<f64>,
    pub z: DVector<f64>,
    pub r: DMatrix<f64>,
}

impl FilterSetup {
    /// [`OperationStart::scaled`](crate::errmodel::OperationStart::scaled) as dynamic matrices over the n_c constants.
    pub fn scale_start<const C: usize>(&self, start: &OperationStart<C>) -> ScaledStart {
        let nc = self.layout.n_const();
        let s = start.scaled(&self.scaling);
        ScaledStart {
            link: DMatrix::from_fn(NX, nc, |i, j| s.link[(i, j)]),
            noise: DMatrix::from_fn(NX, NX, |i, j| s.noise[(i, j)]),
            gravity: self.scale_gravity(&start.gravity),
        }
    }

    /// [`GravityMeasurement::scaled`] as a dynamic row over the n_c constants.
    pub fn scale_gravity<const C: usize>(&self, m: &GravityMeasurement<C>) -> ScaledGravity {
        let nc = self.layout.n_const();
        let m = m.scaled(&self.scaling);
        ScaledGravity {
            row: DMatrix::from_fn(1, nc, |_, j| m.row[j]),
            z: m.z,
            r: m.r,
        }
    }

    /// [`Interval::scaled`](crate::errmodel::Interval::scaled) as dynamic matrices over the n_c constants.
    pub fn scale_interval<const C: usize>(&self, m: &Interval<C>) -> ScaledInterval {
        let nc = self.layout.n_const();
        let m = m.scaled(&self.scaling);
        let hv = self.scaling.velocity_h();
        let mut h = DMatrix::zeros(2, NX);
        h[(0, DV_E)] = hv[0];
        h[(1, DV_N)] = hv[1];
        ScaledInterval {
            phi: DMatrix::from_fn(NX, NX, |i, j| m.phi[(i, j)]),
            g: DMatrix::from_fn(NX, nc, |i, j| m.g[(i, j)]),
            q: DMatrix::from_fn(NX, NX, |i, j| m.q[(i, j)]),
            h,
            z: DVector::from_column_slice(m.z.as_slice()),
            r: DMatrix::from_column_slice(2, 2, m.r.as_slice()),
        }
    }
}

/// The whole model in memory (for the dense reference filter, the smoother
/// and repeated analyses).
#[derive(Debug, Clone)]
pub struct StoredModel<const C: usize = NC> {
    pub starts: Vec<OperationStart<C>>,
    pub intervals: Vec<Vec<Interval<C>>>,
    /// Per operation, the gravity measurements of its rests.
    pub rests: Vec<Vec<GravityMeasurement<C>>>,
}

impl<const C: usize> Default for StoredModel<C> {
    fn default() -> Self {
        StoredModel {
            starts: Vec::new(),
            intervals: Vec::new(),
            rests: Vec::new(),
        }
    }
}

impl<const C: usize> ModelSink<C> for StoredModel<C> {
    type Error = FilterError;
    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), FilterError> {
        if op != self.starts.len() {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        self.starts.push(start.clone());
        self.intervals.push(Vec::new());
        self.rests.push(Vec::new());
        Ok(())
    }
    fn interval(&mut self, op: usize, interval: &Interval<C>) -> Result<(), FilterError> {
        self.intervals[op].push(interval.clone());
        Ok(())
    }
    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        self.rests[op].push(m.clone());
        Ok(())
    }
}

impl<const C: usize> StoredModel<C> {
    /// Replays the model into a sink.
    pub fn replay<S: ModelSink<C>>(&self, sink: &mut S) -> Result<(), S::Error> {
        for (k, (s, ints)) in self.starts.iter().zip(&self.intervals).enumerate() {
            sink.begin_operation(k, s)?;
            for i in ints {
                sink.interval(k, i)?;
            }
            for m in self.rests.get(k).into_iter().flatten() {
                sink.rest_gravity(k, m)?;
            }
            sink.end_operation(k)?;
        }
        Ok(())
    }
}

/// What every filter offers once the stream has ended.
/// (Each filter is also a [`ModelSink`] for the sizes it supports: the
/// structured one for its own C, the dynamic ones for every C.)
pub trait TelescopicFilter {
    fn posterior(&self) -> Posterior;
}
