//! The calibration with its histories, for reports: one telescopic pass
//! over a stored model, the fixed-interval smoother for each operation's
//! velocity residuals, and the σ of every parameter along the way.

use crate::errmodel::{GravityMeasurement, Interval, ModelSink, OperationStart};
use crate::filter::smoother::smooth;
use crate::filter::structured::StructuredFilter;
use crate::filter::{FilterError, StoredModel, TelescopicFilter};
use crate::imu::{ParamVector, TermSet, UnitSpec};
use crate::io::{ImuSample, LogError};
use crate::plan::Plan;
use crate::telescope::{NC, NC_31, NC_46};

use super::{
    build_model, check_prior, filter_setup, weakest_directions, CalibrationError,
    CalibrationOptions, CalibrationResult, Linearization,
};

/// Posterior σ of each parameter along the calibration (SI).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SigmaHistory {
    /// Time since calibration start (s).
    pub t: Vec<f64>,
    /// Per parameter index (as [`crate::imu::Param::ALL`], the unit's
    /// parameters), same length as `t`.
    pub sigma: Vec<Vec<f64>>,
}

/// Measured velocity and residual of one operation (m/s).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OperationResidual {
    /// Operation number, from 1.
    pub op: usize,
    pub name: String,
    /// Time since the start of this operation's navigation (s).
    pub t_nav: Vec<f64>,
    /// Measured velocity (the SINS's velocity error on a fixed base).
    pub v_e: Vec<f64>,
    pub v_n: Vec<f64>,
    /// Residual velocity after the fit.
    pub res_e: Vec<f64>,
    pub res_n: Vec<f64>,
}

/// A calibration with what a report shows of it.
#[derive(Debug, Clone)]
pub struct DetailedCalibration {
    pub result: CalibrationResult,
    /// σ of the parameters after every `history_stride`-th interval.
    pub sigma_history: SigmaHistory,
    /// Measured velocity and smoothed residual of each operation.
    pub residuals: Vec<OperationResidual>,
}

/// Records σ of the parameters after every `stride`-th interval.
struct SigmaRecorder<const C: usize> {
    filter: StructuredFilter<C>,
    stride: usize,
    count: usize,
    offsets: Vec<f64>,
    op: usize,
    history: SigmaHistory,
}

impl<const C: usize> ModelSink<C> for SigmaRecorder<C> {
    type Error = FilterError;
    fn begin_operation(&mut self, op: usize, s: &OperationStart<C>) -> Result<(), FilterError> {
        self.op = op;
        self.filter.begin_operation(op, s)
    }
    fn interval(&mut self, op: usize, m: &Interval<C>) -> Result<(), FilterError> {
        self.filter.interval(op, m)?;
        self.count += 1;
        if self.count.is_multiple_of(self.stride) {
            let post = self.filter.posterior();
            self.history.t.push(self.offsets[self.op] + m.t_nav);
            for (i, s) in self.history.sigma.iter_mut().enumerate() {
                s.push(post.sigma(i));
            }
        }
        Ok(())
    }
    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        self.filter.rest_gravity(op, m)
    }
    fn end_operation(&mut self, op: usize) -> Result<(), FilterError> {
        self.filter.end_operation(op)
    }
}

/// One telescopic pass (no iteration: `opts.max_iterations` is not used)
/// with its σ history (every `history_stride`-th output interval) and the
/// smoothed residuals. The estimate and σ are those of
/// [`super::calibrate`] with one iteration. The model of the whole log is
/// held in memory (a few tens of MB for the default plan).
pub fn calibrate_detailed<I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    history_stride: usize,
) -> Result<DetailedCalibration, CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    match unit.terms {
        TermSet::Base => detailed::<NC, I>(plan, unit, opts, samples, history_stride),
        TermSet::Toolbox31 => detailed::<NC_31, I>(plan, unit, opts, samples, history_stride),
        TermSet::Full46 => detailed::<NC_46, I>(plan, unit, opts, samples, history_stride),
    }
}

fn detailed<const C: usize, I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    history_stride: usize,
) -> Result<DetailedCalibration, CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    check_prior(unit)?;
    let mut model = StoredModel::<C>::default();
    build_model(plan, unit, opts, samples, &mut model, None)?;
    let setup = filter_setup(plan, unit, opts.gravity_measurement);
    let (filter, histories) = smooth(&setup, &model)?;
    let posterior = filter.posterior();
    let start = plan.operations.first().map_or(0.0, |o| o.start);
    let mut recorder = SigmaRecorder {
        filter: StructuredFilter::<C>::new(setup.clone()),
        stride: history_stride.max(1),
        count: 0,
        offsets: plan
            .operations
            .iter()
            .map(|o| o.nav_start() - start)
            .collect(),
        op: 0,
        history: SigmaHistory {
            t: Vec::new(),
            sigma: vec![Vec::new(); unit.terms.n_params()],
        },
    };
    model.replay(&mut recorder)?;
    let residuals = histories
        .iter()
        .enumerate()
        .map(|(k, h)| OperationResidual {
            op: k + 1,
            name: plan.operations[k].name.clone(),
            t_nav: h.t_nav.clone(),
            v_e: model.intervals[k].iter().map(|m| m.z[0]).collect(),
            v_n: model.intervals[k].iter().map(|m| m.z[1]).collect(),
            res_e: h.residual.iter().map(|r| r[0]).collect(),
            res_n: h.residual.iter().map(|r| r[1]).collect(),
        })
        .collect();
    let nc = setup.layout.n_const();
    let prior_sigma: Vec<f64> = setup.scaling.const_sigma[..nc].to_vec();
    let weakest = weakest_directions(&posterior.covariance, &prior_sigma, &setup.layout, 3);
    let np = setup.layout.n_params();
    let estimate = ParamVector::from_fn(|i, _| if i < np { posterior.estimate[i] } else { 0.0 });
    let linearization = Linearization::check(unit, &estimate);
    Ok(DetailedCalibration {
        result: CalibrationResult {
            posterior,
            layout: setup.layout,
            prior_sigma,
            iterations: 1,
            linearization,
            weakest,
            innovations: filter.innovation_stats(),
        },
        sigma_history: recorder.history,
        residuals,
    })
}
