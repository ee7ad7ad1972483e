//! The calibration pipeline: IMU log → alignment and navigation per
//! operation → error model → telescopic filter → estimate of the unit's
//! parameters (27, 31 or 46: [`crate::imu::TermSet`]; each set runs a
//! filter compiled for its size), optionally iterated (compensate the log with the estimate and
//! recalibrate) for units whose errors are too large for one linearization.

mod check_entries;
pub mod compensate;
pub mod detailed;
pub mod export;
pub mod file;
pub mod linearization;

use nalgebra::{DMatrix, DVector};

use crate::errmodel::{ModelBuilder, ModelError, ModelNoise, ModelSink};
use crate::filter::kalman::symmetric_eigen;
use crate::filter::structured::StructuredFilter;
use crate::filter::{FilterError, FilterSetup, InnovationStats, Posterior, TelescopicFilter};
use crate::imu::{AlignmentMode, InstrumentErrors, Param, ParamVector, TermSet, UnitSpec};
use crate::io::{ImuSample, LogError};
use crate::nav::{run_plan, FanOut, NavError, NavObserver, NavOptions, NoObserver};
use crate::orientation::{run_checked, GuardError};
use crate::plan::Plan;
use crate::telescope::{Layout, Scaling};
use crate::telescope::{NC, NC_31, NC_46};
pub use compensate::{Compensator, SingularCompensation, RATE_SMOOTHING_HZ};
pub use linearization::{Linearization, AUTO_MAX_ITERATIONS, ONE_PASS_ENVELOPE};

#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error(transparent)]
    Filter(#[from] FilterError),
    #[error("the prior of '{name}' is {value}: every prior σ must be positive and finite")]
    BadPrior { name: String, value: f64 },
    #[error("unit '{unit}' states no sensor noise (VRW {vrw} m/s/√s, ARW {arw} rad/√s): the filter weighs the data by that noise, so it cannot calibrate or analyze with it; give a unit with its noise (a preset such as nav or mems, or the noise-unit.toml that `sinscal noise` writes)")]
    NoSensorNoise { unit: String, vrw: f64, arw: f64 },
    #[error("plan: {0}")]
    BadPlan(String),
    #[error("the iteration did not converge in {0} passes: some parameter still changes by more than the tolerance (0.01 σ) from pass to pass; the unit lies far outside the linear model, or the data do not fit it")]
    NoConvergence(usize),
    #[error(transparent)]
    Orientation(#[from] crate::orientation::OrientationError),
}

impl From<ModelError<FilterError>> for CalibrationError {
    fn from(e: ModelError<FilterError>) -> Self {
        match e {
            ModelError::Nav(e) => CalibrationError::Nav(e),
            ModelError::Sink(e) => CalibrationError::Filter(e),
        }
    }
}

/// Options of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Use |f̄| of each alignment against the site gravity (docs/plan.md);
    /// false: no vertical information at all.
    pub gravity_measurement: bool,
    /// With `gravity_measurement`: also |f̄| of every rest (docs/model.md §3).
    pub rest_gravity: bool,
    pub alignment: AlignmentMode,
    /// 1 = one pass; more = compensate and recalibrate, up to this many
    /// passes, until converged.
    pub max_iterations: usize,
    /// With `max_iterations` 1: iterate (up to [`AUTO_MAX_ITERATIONS`])
    /// when the prior or the first pass's estimate lies outside the
    /// envelope in which one pass is enough ([`Linearization`]), unless
    /// the first estimate is beyond [`file::MAX_PLAUSIBLE_PRIOR_SIGMAS`]
    /// prior σ (broken data: compensating with it would not help).
    pub auto_iterate: bool,
    /// Stop when every parameter changes by less than this fraction of σ.
    pub tolerance_sigma: f64,
    /// Check each operation's orientation and turns in the plan against
    /// the sensors ([`crate::orientation`]), in either alignment mode.
    pub check_orientation: bool,
}

impl CalibrationOptions {
    pub fn for_unit(unit: &UnitSpec) -> Self {
        CalibrationOptions {
            gravity_measurement: true,
            rest_gravity: true,
            alignment: unit.alignment,
            max_iterations: 1,
            auto_iterate: true,
            tolerance_sigma: 0.01,
            check_orientation: true,
        }
    }
}

/// A weak direction of the final information: the normalized combination
/// of constants (scaled by prior σ) whose posterior/prior σ ratio is largest.
#[derive(Debug, Clone, PartialEq)]
pub struct WeakDirection {
    /// posterior σ / prior σ along the direction.
    pub ratio: f64,
    /// (name, coefficient) with |coefficient| ≥ 0.1, largest first.
    pub combination: Vec<(String, f64)>,
}

impl WeakDirection {
    pub fn describe(&self) -> String {
        let terms: Vec<String> = self
            .combination
            .iter()
            .map(|(n, c)| format!("{c:+.3}·{n}"))
            .collect();
        format!("{} (σ/prior = {:.3})", terms.join(" "), self.ratio)
    }
}

/// Result of a calibration (SI).
#[derive(Debug, Clone)]
pub struct CalibrationResult {
    pub posterior: Posterior,
    pub layout: Layout,
    pub prior_sigma: Vec<f64>,
    pub iterations: usize,
    /// The prior and the estimate against the one-pass envelope: with one
    /// pass outside it the estimate is not to be trusted.
    pub linearization: Linearization,
    pub weakest: Vec<WeakDirection>,
    /// Innovations of the last pass (χ² consistency per operation:
    /// [`InnovationStats::chi_square_test`]).
    pub innovations: InnovationStats,
}

impl CalibrationResult {
    /// The parameter estimates; entries of terms the layout lacks are zero.
    pub fn estimate(&self) -> ParamVector {
        let n = self.layout.n_params();
        ParamVector::from_fn(|i, _| {
            if i < n {
                self.posterior.estimate[i]
            } else {
                0.0
            }
        })
    }
    pub fn sigma(&self, p: Param) -> f64 {
        self.posterior.sigma(p.index())
    }
}

/// Model noise of a unit on a plan.
pub fn model_noise(plan: &Plan, unit: &UnitSpec) -> ModelNoise {
    ModelNoise {
        vrw: unit.vrw,
        arw: unit.arw,
        velocity_sigma: plan.vibration_sigma,
        bench_heading_sigma: unit.bench_heading_sigma,
        position_sigma: 1e-3,
    }
}

/// Filter setup: layout, scaling and zero prior mean.
pub fn filter_setup(plan: &Plan, unit: &UnitSpec, gravity: bool) -> FilterSetup {
    let layout = Layout::with_terms(plan.operations.len(), gravity, unit.terms);
    let scaling = Scaling::with_terms(
        &unit.prior_sigma,
        unit.terms,
        plan.gravity_sigma,
        plan.gravity,
        plan.site.lat_rad,
        unit.bench_heading_sigma,
    );
    FilterSetup::new(layout, scaling)
}

/// Checks that the unit states its sensor noise and that every prior σ is
/// positive and finite.
pub fn check_prior(unit: &UnitSpec) -> Result<(), CalibrationError> {
    let stated = |v: f64| v.is_finite() && v > 0.0;
    if !(stated(unit.vrw) && stated(unit.arw)) {
        return Err(CalibrationError::NoSensorNoise {
            unit: unit.name.clone(),
            vrw: unit.vrw,
            arw: unit.arw,
        });
    }
    for &p in unit.terms.params() {
        let v = unit.prior_sigma[p.index()];
        if !(v.is_finite() && v > 0.0) {
            return Err(CalibrationError::BadPrior {
                name: p.name().to_string(),
                value: v,
            });
        }
    }
    Ok(())
}

/// Runs navigation and the error model over `samples` into any sink.
/// `about`: constants to linearize about (None: the computed attitude).
/// C is the number of constants of the unit's term set (parameters + 1).
pub fn build_model<const C: usize, I, S>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    sink: &mut S,
    about: Option<crate::telescope::VecC<C>>,
) -> Result<(), CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    S: ModelSink<C, Error = FilterError>,
{
    build_model_observed::<C, I, S, _>(plan, unit, opts, samples, sink, about, &mut NoObserver)
}

/// [`build_model`], with `extra` watching the same navigation (e.g. the
/// noise check, [`crate::noise::WhiteNoiseCheck`]).
pub fn build_model_observed<const C: usize, I, S, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    sink: &mut S,
    about: Option<crate::telescope::VecC<C>>,
    extra: &mut E,
) -> Result<(), CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    S: ModelSink<C, Error = FilterError>,
    E: NavObserver<Error = NavError>,
{
    let mut builder =
        ModelBuilder::<S, C>::new(plan, opts.alignment, model_noise(plan, unit), sink);
    if let Some(c) = about {
        builder = builder.linearize_about(c);
    }
    if !opts.rest_gravity {
        builder = builder.without_rest_gravity();
    }
    let nav_opts = NavOptions {
        mode: opts.alignment,
        check_units: true,
    };
    let mut builder = FanOut {
        first: &mut builder,
        second: extra,
    };
    if opts.check_orientation {
        run_checked(plan, unit, samples, nav_opts, &mut builder).map_err(|e| match e {
            GuardError::Inner(e) => CalibrationError::from(e),
            GuardError::Orientation(e) => e.into(),
        })?;
    } else {
        run_plan(plan, samples, nav_opts, &mut builder)?;
    }
    Ok(())
}

/// One calibration pass with the structured filter; `prior_mean` is the
/// prior mean of the constants (SI), zero on a first pass.
pub fn calibrate_once<I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    prior_mean: Option<DVector<f64>>,
) -> Result<Posterior, CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    Ok(calibrate_once_with_innovations(plan, unit, opts, samples, prior_mean)?.0)
}

/// [`calibrate_once`], with the filter's innovation statistics.
pub fn calibrate_once_with_innovations<I>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    prior_mean: Option<DVector<f64>>,
) -> Result<(Posterior, InnovationStats), CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    calibrate_once_observed(plan, unit, opts, samples, prior_mean, &mut NoObserver)
}

/// [`calibrate_once_with_innovations`], with `extra` watching the navigation.
pub fn calibrate_once_observed<I, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    prior_mean: Option<DVector<f64>>,
    extra: &mut E,
) -> Result<(Posterior, InnovationStats), CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    E: NavObserver<Error = NavError>,
{
    let mut setup = filter_setup(plan, unit, opts.gravity_measurement);
    if let Some(m) = prior_mean {
        setup.prior_mean = m;
    }
    match unit.terms {
        TermSet::Base => once::<NC, I, E>(plan, unit, opts, samples, setup, extra),
        TermSet::Toolbox31 => once::<NC_31, I, E>(plan, unit, opts, samples, setup, extra),
        TermSet::Full46 => once::<NC_46, I, E>(plan, unit, opts, samples, setup, extra),
    }
}

fn once<const C: usize, I, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    samples: I,
    setup: FilterSetup,
    extra: &mut E,
) -> Result<(Posterior, InnovationStats), CalibrationError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
    E: NavObserver<Error = NavError>,
{
    let mut filter = StructuredFilter::<C>::new(setup);
    build_model_observed::<C, I, _, E>(plan, unit, opts, samples, &mut filter, None, extra)?;
    Ok((filter.posterior(), filter.innovation_stats()))
}

/// Full calibration; `source` opens the log afresh for each iteration.
pub fn calibrate<I, F>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    source: F,
) -> Result<CalibrationResult, CalibrationError>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    F: FnMut() -> Result<I, LogError>,
{
    calibrate_observed(plan, unit, opts, source, &mut NoObserver)
}

/// [`calibrate`], with `first_pass` watching the navigation of the first
/// pass over the log (the raw log, before any compensation).
pub fn calibrate_observed<I, F, E>(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    mut source: F,
    first_pass: &mut E,
) -> Result<CalibrationResult, CalibrationError>
where
    I: Iterator<Item = Result<ImuSample, LogError>>,
    F: FnMut() -> Result<I, LogError>,
    E: NavObserver<Error = NavError>,
{
    check_prior(unit)?;
    let setup = filter_setup(plan, unit, opts.gravity_measurement);
    let nc = setup.layout.n_const();
    let np = setup.layout.n_params();
    let mut total = ParamVector::zeros();
    let mut posterior = None;
    let mut innovations = InnovationStats::default();
    let mut iterations = 0;
    let auto = opts.auto_iterate && opts.max_iterations <= 1;
    let limit = if auto {
        AUTO_MAX_ITERATIONS
    } else {
        opts.max_iterations.max(1)
    };
    // Whether passes after the first are taken: asked for, or (auto) the
    // prior outside the one-pass envelope; else the first estimate decides.
    let mut iterate = opts.max_iterations > 1 || (auto && !Linearization::prior_inside(unit));
    let (mut converged, mut implausible_first) = (false, false);
    for it in 0..limit {
        iterations = it + 1;
        let mut mean = DVector::zeros(nc);
        for i in 0..np {
            mean[i] = -total[i];
        }
        let samples = source().map_err(NavError::from)?;
        let (post, stats) = if it == 0 {
            calibrate_once_observed(plan, unit, opts, samples, None, first_pass)?
        } else {
            let errors = InstrumentErrors::new(total);
            // ω̇ of the size effect from the plan, as the model takes it.
            let mut comp = Compensator::new(errors).with_plan(plan);
            let compensated = samples.map(move |s| s.map(|s| comp.apply(&s)));
            calibrate_once_with_innovations(plan, unit, opts, compensated, Some(mean))?
        };
        innovations = stats;
        let mut change: f64 = 0.0;
        for i in 0..np {
            change = change.max(post.estimate[i].abs() / post.sigma(i).max(f64::MIN_POSITIVE));
            total[i] += post.estimate[i];
        }
        let mut p = post;
        for i in 0..np {
            p.estimate[i] = total[i];
        }
        posterior = Some(p);
        if it == 0 && auto {
            // An estimate beyond what any working unit gives (a spike, a
            // wrong plan or unit) is not one to compensate with: the first
            // pass stands, with its failed checks.
            let plausible = (0..np)
                .all(|i| total[i].abs() <= file::MAX_PLAUSIBLE_PRIOR_SIGMAS * unit.prior_sigma[i]);
            let wanted = iterate || !Linearization::check(unit, &total).one_pass_enough();
            implausible_first = wanted && !plausible;
            iterate = wanted && plausible;
        }
        if !iterate {
            break;
        }
        if change < opts.tolerance_sigma {
            converged = true;
            break;
        }
        if it + 1 == limit {
            return Err(CalibrationError::NoConvergence(limit));
        }
    }
    let posterior = posterior.expect("at least one pass");
    let prior_sigma: Vec<f64> = setup.scaling.const_sigma[..nc].to_vec();
    let weakest = weakest_directions(&posterior.covariance, &prior_sigma, &setup.layout, 3);
    Ok(CalibrationResult {
        posterior,
        layout: setup.layout,
        prior_sigma,
        iterations,
        linearization: Linearization {
            converged,
            implausible_first,
            ..Linearization::check(unit, &total)
        },
        weakest,
        innovations,
    })
}

/// The `count` weakest directions of the posterior, in prior-normalized
/// coordinates (eigenvectors of D⁻¹PD⁻¹ with the largest eigenvalues).
pub fn weakest_directions(
    cov: &DMatrix<f64>,
    prior_sigma: &[f64],
    layout: &Layout,
    count: usize,
) -> Vec<WeakDirection> {
    let n = prior_sigma.len();
    let scaled = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (prior_sigma[i] * prior_sigma[j]));
    let (values, vectors) = symmetric_eigen(&scaled);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    order
        .into_iter()
        .take(count)
        .map(|k| {
            let v = vectors.column(k);
            // Sign: largest component positive.
            let imax = (0..n)
                .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
                .unwrap_or(0);
            let sign = v[imax].signum();
            let mut combination: Vec<(String, f64)> = (0..n)
                .filter(|&i| v[i].abs() >= 0.1)
                .map(|i| (layout.name(layout.constants().start + i), v[i] * sign))
                .collect();
            combination.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            WeakDirection {
                ratio: values[k].max(0.0).sqrt(),
                combination,
            }
        })
        .collect()
}
