//! The article's comparison (docs/comparison.md, §9): a Monte Carlo on simulated data,
//! truth drawn from the prior and noise on, that runs the telescopic Kalman
//! filter and the original algorithm ([`crate::original`]) on the same data
//! for a sweep of post-turn navigation times τ, and reports for each τ and
//! each parameter the RMS error of both and the filter's own σ, all as
//! fractions of the prior σ.
//!
//! One simulation per run serves every τ. A run simulates the plan with the
//! longest τ; the experiment with a shorter τ is the same experiment with
//! each operation's navigation stopped earlier, because nothing a unit
//! outputs up to a time depends on what comes after it. Each τ window
//! takes, in every operation, exactly the velocity outputs that the plan
//! with that τ would have produced (the last one is the output of the
//! plan's last sample, [`Windows`]). The runs differ in their seeds; the
//! τ windows of one run share its noise, so the differences between τ are
//! measured on common random numbers.
//!
//! The filter is run in information form ([`WindowedInformation`]): x_k =
//! x⁰_k + S_k c splits the state of operation k into a part that does not
//! depend on the constants c and a part linear in them; the innovations of
//! the 7-state Kalman filter of x⁰_k whiten operation k's data, and the
//! information each operation adds about c, Σ Ãᵀ S⁻¹ Ã, is a sum over its
//! outputs that can be read off at every τ cut-off in one pass. The sum of
//! the prior, the gravity measurements and every operation's information is
//! the posterior of the telescopic filter of docs/model.md §5 (the telescopic state's
//! blocks are conditionally independent given c); `tests/compare.rs` holds
//! it to the structured filter on the same data.
//!
//! The runs are spread over threads with rayon and collected in run order;
//! each run's seed is a function of (seed, run index) only, so the result
//! is the same, bit for bit, whatever the number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::calibration::{
    check_prior, filter_setup, model_noise, CalibrationError, CalibrationOptions,
};
use crate::errmodel::{ModelBuilder, ModelError};
use crate::filter::information::NOMINAL_BYTES_PER_OUTPUT;
pub use crate::filter::information::{NominalGains, NominalRun, WindowedInformation};
use crate::filter::{FilterError, Posterior};
use crate::imu::{Param, ParamVector, UnitSpec, N_PARAMS};
use crate::io::{ImuSample, LogError};
pub use crate::nav::FanOut;
use crate::nav::{run_plan, NavError, NavOptions};
use crate::original::{self, OriginalError, Selection, SlopeObserver};
use crate::plan::{Plan, PlanError};
use crate::sim::{self, Truth};

mod result;

pub use result::{CombinationRow, Row, RunErrors, StudyResult, WindowResults};

/// What is wrong with a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("navigation time τ = {0} s: expected a positive finite time")]
    BadTau(f64),
    #[error("no navigation time τ given: expected at least one")]
    NoTau,
    #[error("a Monte Carlo needs at least 2 runs, got {0}")]
    TooFewRuns(usize),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error(transparent)]
    Baseline(#[from] OriginalError),
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error("the nominal model does not hold for this unit: on a noise-free run with errors drawn from its prior it moves the filter's estimates by {rms:.2} σ RMS ({worst:.1} σ at most, {param}) from the run's own model, more than the {limit} σ it may; its second-order terms are too large: use the per-run model (--model per-run)")]
    NominalModelOff {
        rms: f64,
        worst: f64,
        param: &'static str,
        limit: f64,
    },
    #[error("run {run} (seed {seed}): {source}")]
    Run {
        run: usize,
        seed: u64,
        #[source]
        source: Box<StudyError>,
    },
    #[error(transparent)]
    Filter(#[from] FilterError),
}

/// The τ windows of a plan: for each τ (ascending) and each operation, the
/// last navigation time (s since that operation's navigation start) that
/// the plan with that τ outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Windows {
    pub taus: Vec<f64>,
    /// `cutoffs[w][k]`.
    pub cutoffs: Vec<Vec<f64>>,
}

impl Windows {
    /// `taus` must be positive and finite; they are sorted and deduplicated.
    pub fn new(plan: &Plan, taus: &[f64]) -> Result<Windows, StudyError> {
        if taus.is_empty() {
            return Err(StudyError::NoTau);
        }
        if let Some(&t) = taus.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(StudyError::BadTau(t));
        }
        let mut sorted = taus.to_vec();
        sorted.sort_by(f64::total_cmp);
        sorted.dedup();
        let dt = 1.0 / plan.sample_rate_hz;
        let cutoffs = sorted
            .iter()
            .map(|&tau| {
                let p = plan.with_nav_time(tau)?;
                Ok(p.operations
                    .iter()
                    .map(|op| {
                        // The simulator's sample count of the operation
                        // (sim::timed_plan): its last sample ends at n·dt
                        // after the operation start; a quarter sample of
                        // tolerance for the rounding of t_nav.
                        let n = ((op.end() - op.start) / dt - 1e-9).ceil();
                        n * dt - op.align_s + 0.25 * dt
                    })
                    .collect())
            })
            .collect::<Result<Vec<Vec<f64>>, PlanError>>()?;
        Ok(Windows {
            taus: sorted,
            cutoffs,
        })
    }
}

impl From<ModelError<FilterError>> for StudyError {
    fn from(e: ModelError<FilterError>) -> Self {
        match e {
            ModelError::Nav(e) => StudyError::Nav(e),
            ModelError::Sink(e) => StudyError::Filter(e),
        }
    }
}

/// What a comparison is asked to do.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    pub plan: Plan,
    pub unit: UnitSpec,
    pub taus: Vec<f64>,
    pub runs: usize,
    pub seed: u64,
    pub options: CalibrationOptions,
    /// Condition limit of the original algorithm's subset.
    pub max_condition: f64,
    /// Which model the filter of each run takes.
    pub model: StudyModel,
}

/// The error model the study's filter takes.
///
/// `calibrate` builds the model from the log it calibrates: the computed
/// attitude, the measured rates in the turns, the alignment's measured
/// mean f and ω. So does [`StudyModel::PerRun`] (the default): each run is
/// the tool's own one-pass calibration, at the cost of building the model
/// and running the filter's Riccati recursion in every run.
/// [`StudyModel::Nominal`] builds the model once, on the plan's nominal
/// run (error-free, noise-free, as `analyze` does), and every run takes its
/// gains, so a run's filter is a 7-state pass over its outputs. The model
/// then does not follow the run's instrument errors: on the nav unit
/// with 1σ truths the estimates move by 0.2 σ RMS (0.6 σ at most, the gyro
/// misalignments) from the one-pass calibration, which itself is within
/// 0.02 σ of the calibration iterated to convergence (`tests/study_nominal.rs`).
/// The nominal study is the faster approximation, not the tool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyModel {
    /// Each run's own model, as `calibrate` builds it (the default).
    PerRun,
    /// One model for every run, from the nominal run. Falls back to
    /// [`StudyModel::PerRun`] when its recording would exceed
    /// [`NOMINAL_MEMORY_LIMIT`] (τ beyond about three hours on the
    /// default plan).
    Nominal,
}

impl StudyModel {
    pub fn name(self) -> &'static str {
        match self {
            StudyModel::Nominal => "nominal",
            StudyModel::PerRun => "per-run",
        }
    }
}

/// The memory the nominal model may take (bytes): about 600 a velocity
/// output, so 1 GiB is 1.8 M outputs (the default sweep needs 0.55 M).
pub const NOMINAL_MEMORY_LIMIT: usize = 1 << 30;

impl StudyConfig {
    pub fn new(plan: Plan, unit: UnitSpec, taus: Vec<f64>, runs: usize, seed: u64) -> Self {
        let options = CalibrationOptions::for_unit(&unit);
        StudyConfig {
            plan,
            unit,
            taus,
            runs,
            seed,
            options,
            max_condition: original::DEFAULT_MAX_CONDITION,
            model: StudyModel::PerRun,
        }
    }
}

/// A prepared comparison: the plan with the longest τ on the simulator's
/// timeline, the τ windows, and the original algorithm's subset, chosen
/// once from the plan's nominal (error-free, noise-free) run so that every
/// run estimates the same parameters.
#[derive(Debug, Clone)]
pub struct Study {
    pub config: StudyConfig,
    pub windows: Windows,
    pub timed: Plan,
    pub selection: Selection,
    /// The nominal run's filter, when the study takes the nominal model.
    pub nominal: Option<NominalGains>,
    /// Its check ([`NominalCheck`]), when it does.
    pub nominal_check: Option<NominalCheck>,
}

/// How far the nominal model moves the estimates from each run's own: the
/// self-check of [`StudyModel::Nominal`], on one noise-free run of the
/// study's plan with the unit's errors drawn from its prior (noise off, so
/// that the difference is the models' alone), at the longest τ.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalCheck {
    /// RMS over the parameters of (nominal − per-run)/σ.
    pub rms_sigma: f64,
    /// The largest |nominal − per-run|/σ and its parameter.
    pub worst_sigma: f64,
    pub worst: Param,
}

/// The largest RMS difference the check lets the nominal model make (in
/// σ): its second-order error on the nav unit is 0.17–0.23 σ RMS
/// (`tests/study_nominal.rs`); on a MEMS unit 1.5 σ, where it would not be
/// an approximation of the tool's calibration any more.
pub const NOMINAL_MAX_RMS_SIGMA: f64 = 0.5;

impl NominalCheck {
    /// From the check run's posterior with its own model and the nominal one.
    fn between(own: &Posterior, nominal: &Posterior) -> NominalCheck {
        let (mut sum, mut worst, mut which) = (0.0, 0.0f64, Param::BASE[0]);
        for p in Param::BASE {
            let i = p.index();
            let d = (nominal.estimate[i] - own.estimate[i]) / own.sigma(i).max(f64::MIN_POSITIVE);
            sum += d * d;
            if d.abs() > worst {
                (worst, which) = (d.abs(), p);
            }
        }
        NominalCheck {
            rms_sigma: (sum / N_PARAMS as f64).sqrt(),
            worst_sigma: worst,
            worst: which,
        }
    }
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Study {
    pub fn prepare(config: StudyConfig) -> Result<Study, StudyError> {
        if config.runs < 2 {
            return Err(StudyError::TooFewRuns(config.runs));
        }
        // The comparison runs the original algorithm: 27 parameters only.
        original::check_base_terms(&config.unit)?;
        original::check_plan(&config.plan)?;
        check_prior(&config.unit)?;
        let windows = Windows::new(&config.plan, &config.taus)?;
        let longest = *windows.taus.last().expect("at least one τ (checked)");
        let timed = sim::timed_plan(&config.plan.with_nav_time(longest)?);
        // Nominal run for the subset: the shortest τ is enough, the slope
        // regressors do not depend on it.
        let shortest = sim::timed_plan(&config.plan.with_nav_time(windows.taus[0])?);
        let mut nominal = UnitSpec::preset("ideal").expect("built-in preset");
        nominal.truth = Some(ParamVector::zeros());
        let truth = sim::draw_truth(&shortest, &nominal, 0);
        let mode = config.options.alignment;
        let mut observer = SlopeObserver::whole(&shortest, &config.unit, mode);
        let nav = study_nav_options(mode);
        sim::with_stream(&shortest, &nominal, &truth, 0, |s| {
            run_plan(&shortest, s, nav, &mut observer)
        })?;
        let ops = observer.finish()?;
        let selection =
            original::select_identifiable(&ops, &config.unit.prior_sigma, config.max_condition);
        let fits = nominal_outputs(&timed) * NOMINAL_BYTES_PER_OUTPUT <= NOMINAL_MEMORY_LIMIT;
        let mut study = Study {
            config,
            windows,
            timed,
            selection,
            nominal: None,
            nominal_check: None,
        };
        if study.config.model == StudyModel::Nominal && fits {
            // The nominal run and the check run's own calibration do not
            // depend on each other: side by side.
            let (gains, own) = rayon::join(
                || nominal_gains(&study.timed, &study.config, &study.windows),
                || study.check_run(None),
            );
            let gains = gains?;
            let check = NominalCheck::between(&own?, &study.check_run(Some(&gains))?);
            if check.rms_sigma > NOMINAL_MAX_RMS_SIGMA {
                return Err(StudyError::NominalModelOff {
                    rms: check.rms_sigma,
                    worst: check.worst_sigma,
                    param: check.worst.name(),
                    limit: NOMINAL_MAX_RMS_SIGMA,
                });
            }
            study.nominal = Some(gains);
            study.nominal_check = Some(check);
        }
        Ok(study)
    }

    /// The filter's posterior at the longest τ on the nominal model's check
    /// run ([`NominalCheck`]): a noise-free run with the unit's errors drawn
    /// from its prior, with the given nominal gains or (`None`) its own
    /// model.
    fn check_run(&self, gains: Option<&NominalGains>) -> Result<Posterior, StudyError> {
        let mut unit = self.config.unit.clone();
        unit.noise = false;
        // A seed of its own, apart from every run's.
        let seed = splitmix64(self.config.seed ^ 0x6e6f_6d69_6e61_6c21);
        let truth = sim::draw_truth(&self.timed, &unit, seed);
        let r = sim::with_stream(&self.timed, &unit, &truth, seed, |s| match gains {
            Some(g) => self.run_windows_nominal_on(g, s),
            None => self.run_windows_on(s),
        })?;
        Ok(r.kf.last().expect("at least one τ").clone())
    }

    /// The model the runs take.
    pub fn model(&self) -> StudyModel {
        if self.nominal.is_some() {
            StudyModel::Nominal
        } else {
            StudyModel::PerRun
        }
    }

    /// The seed of run `run`: a function of the study seed and the run
    /// index only.
    pub fn run_seed(&self, run: usize) -> u64 {
        splitmix64(splitmix64(self.config.seed) ^ run as u64)
    }

    /// One simulation of the longest-τ plan with the given truth and seed;
    /// the filter (with the study's model, [`Study::model`]) and the
    /// original algorithm for every τ window.
    pub fn run_windows(&self, truth: &Truth, seed: u64) -> Result<WindowResults, StudyError> {
        let (plan, unit) = (&self.timed, &self.config.unit);
        sim::with_stream(plan, unit, truth, seed, |s| match &self.nominal {
            Some(nominal) => self.run_windows_nominal_on(nominal, s),
            None => self.run_windows_on(s),
        })
    }

    /// As [`Study::run_windows_on`] with the nominal run's model
    /// ([`StudyModel::Nominal`]): per run only the data pass of the filter
    /// ([`NominalRun`]).
    pub fn run_windows_nominal_on(
        &self,
        nominal: &NominalGains,
        samples: impl IntoIterator<Item = Result<ImuSample, LogError>>,
    ) -> Result<WindowResults, StudyError> {
        let (plan, unit, opts) = (&self.timed, &self.config.unit, &self.config.options);
        let mut run = NominalRun::new(nominal, plan.gravity);
        let mut slopes =
            SlopeObserver::new(plan, unit, opts.alignment, self.windows.cutoffs.clone());
        let nav = study_nav_options(opts.alignment);
        let mut fan = FanOut {
            first: &mut run,
            second: &mut slopes,
        };
        run_plan(plan, samples, nav, &mut fan)?;
        let kf = (0..self.windows.taus.len())
            .map(|w| run.posterior(w))
            .collect();
        self.with_original(kf, slopes)
    }

    /// The filter (each run's own model, [`StudyModel::PerRun`]) and the
    /// original algorithm for every τ window on a log of the longest-τ
    /// plan ([`Study::timed`]), e.g. one simulated in memory.
    pub fn run_windows_on(
        &self,
        samples: impl IntoIterator<Item = Result<ImuSample, LogError>>,
    ) -> Result<WindowResults, StudyError> {
        let (plan, unit, opts) = (&self.timed, &self.config.unit, &self.config.options);
        let cutoffs = self.windows.cutoffs.clone();
        let setup = filter_setup(plan, unit, opts.gravity_measurement);
        let mut info = WindowedInformation::new(&setup, cutoffs.clone());
        let mut slopes = SlopeObserver::new(plan, unit, opts.alignment, cutoffs);
        let nav = study_nav_options(opts.alignment);
        {
            let mut builder =
                ModelBuilder::new(plan, opts.alignment, model_noise(plan, unit), &mut info)
                    .split_rests_at(&self.windows.cutoffs);
            if !opts.rest_gravity {
                builder = builder.without_rest_gravity();
            }
            let mut fan = FanOut {
                first: &mut builder,
                second: &mut slopes,
            };
            run_plan(plan, samples, nav, &mut fan)?;
        }
        let kf = (0..self.windows.taus.len())
            .map(|w| info.posterior(w))
            .collect::<Result<Vec<_>, FilterError>>()?;
        self.with_original(kf, slopes)
    }

    /// The original algorithm's estimate of every window from its observer.
    fn with_original(
        &self,
        kf: Vec<Posterior>,
        slopes: SlopeObserver,
    ) -> Result<WindowResults, StudyError> {
        let (plan, unit) = (&self.timed, &self.config.unit);
        let ops = slopes.finish()?;
        let noise = model_noise(plan, unit);
        let original = (0..self.windows.taus.len())
            .map(|w| {
                original::solve(
                    &ops,
                    w,
                    &self.selection.fitted,
                    &unit.prior_sigma,
                    &noise,
                    plan.gravity,
                )
            })
            .collect::<Result<Vec<_>, OriginalError>>()?;
        Ok(WindowResults { kf, original })
    }

    fn run_errors(&self, run: usize) -> Result<RunErrors, StudyError> {
        let seed = self.run_seed(run);
        let truth = sim::draw_truth(&self.timed, &self.config.unit, seed);
        let r = self
            .run_windows(&truth, seed)
            .map_err(|e| StudyError::Run {
                run: run + 1,
                seed,
                source: Box::new(e),
            })?;
        let t = &truth.params;
        Ok(RunErrors {
            seed,
            kf_error: r
                .kf
                .iter()
                .map(|p| {
                    ParamVector::from_fn(|i, _| {
                        if i < N_PARAMS {
                            p.estimate[i] - t[i]
                        } else {
                            0.0
                        }
                    })
                })
                .collect(),
            kf_sigma: r
                .kf
                .iter()
                .map(|p| ParamVector::from_fn(|i, _| if i < N_PARAMS { p.sigma(i) } else { 0.0 }))
                .collect(),
            original_error: r.original.iter().map(|o| o.estimate - t).collect(),
        })
    }

    /// All runs, spread over the current rayon pool; `progress` is called
    /// with the number of finished runs after each one.
    pub fn run(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<StudyResult, StudyError> {
        let done = AtomicUsize::new(0);
        let per_run: Vec<RunErrors> = (0..self.config.runs)
            .into_par_iter()
            .map(|run| {
                let r = self.run_errors(run);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                r
            })
            .collect::<Result<_, _>>()?;
        Ok(self.summarize(per_run))
    }

    fn summarize(&self, per_run: Vec<RunErrors>) -> StudyResult {
        let n = per_run.len() as f64;
        let prior = self.config.unit.prior_sigma;
        let rms = |f: &dyn Fn(&RunErrors) -> f64| -> f64 {
            (per_run.iter().map(|r| f(r).powi(2)).sum::<f64>() / n).sqrt()
        };
        let mut rows = Vec::with_capacity(self.windows.taus.len() * N_PARAMS);
        let mut combinations = Vec::new();
        for (w, &tau) in self.windows.taus.iter().enumerate() {
            for p in Param::BASE {
                let i = p.index();
                rows.push(Row {
                    tau,
                    param: p,
                    kf_rms_rel: rms(&|r| r.kf_error[w][i]) / prior[i],
                    kf_sigma_rel: rms(&|r| r.kf_sigma[w][i]) / prior[i],
                    original_rms_rel: self
                        .selection
                        .contains(p)
                        .then(|| rms(&|r| r.original_error[w][i]) / prior[i]),
                });
            }
            for a in &self.selection.aliases {
                // Error of the combination param + Σ c·other: e_j + Σ c·e_o.
                // For the original, which leaves `other` at zero (e_o =
                // −truth_o), that is its estimate minus the combination.
                let combo = |e: &ParamVector| -> f64 {
                    a.terms
                        .iter()
                        .fold(e[a.param.index()], |v, (o, c)| v + c * e[o.index()])
                };
                let i = a.param.index();
                combinations.push(CombinationRow {
                    tau,
                    name: a.describe(),
                    kf_rms_rel: rms(&|r| combo(&r.kf_error[w])) / prior[i],
                    original_rms_rel: rms(&|r| combo(&r.original_error[w])) / prior[i],
                });
            }
        }
        StudyResult {
            taus: self.windows.taus.clone(),
            runs: per_run.len(),
            seed: self.config.seed,
            plan_name: self.config.plan.name.clone(),
            unit_name: self.config.unit.name.clone(),
            model: self.model(),
            nominal_check: self.nominal_check.clone(),
            prior_sigma: prior,
            selection: self.selection.clone(),
            rows,
            combinations,
            per_run,
        }
    }
}

/// How the study navigates: the plan's alignment mode, units checked.
fn study_nav_options(mode: crate::imu::AlignmentMode) -> NavOptions {
    NavOptions {
        mode,
        check_units: true,
    }
}

/// The velocity outputs of a plan's navigation (an upper bound of what the
/// nominal model records).
fn nominal_outputs(plan: &Plan) -> usize {
    plan.operations
        .iter()
        .map(|op| ((op.end() - op.nav_start()) * plan.output_rate_hz).ceil() as usize + 1)
        .sum()
}

/// The filter of the plan's nominal run (the ideal unit, no noise, on the
/// study's timeline) with the study's model noise and prior, recorded for
/// every run to take ([`StudyModel::Nominal`]).
fn nominal_gains(
    timed: &Plan,
    config: &StudyConfig,
    windows: &Windows,
) -> Result<NominalGains, StudyError> {
    let (unit, opts) = (&config.unit, &config.options);
    let mut ideal = UnitSpec::preset("ideal").expect("built-in preset");
    ideal.truth = Some(ParamVector::zeros());
    let truth = sim::draw_truth(timed, &ideal, 0);
    let setup = filter_setup(timed, unit, opts.gravity_measurement);
    let mut info = WindowedInformation::recording(&setup, windows.cutoffs.clone());
    let nav = study_nav_options(opts.alignment);
    {
        let mut builder =
            ModelBuilder::new(timed, opts.alignment, model_noise(timed, unit), &mut info)
                .split_rests_at(&windows.cutoffs);
        if !opts.rest_gravity {
            builder = builder.without_rest_gravity();
        }
        sim::with_stream(timed, &ideal, &truth, 0, |s| {
            run_plan(timed, s, nav, &mut builder)
        })?;
    }
    Ok(info
        .into_nominal()?
        .expect("a recording filter gives its gains"))
}

/// Prepares and runs a comparison.
pub fn compare(
    config: StudyConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<StudyResult, StudyError> {
    Study::prepare(config)?.run(progress)
}
