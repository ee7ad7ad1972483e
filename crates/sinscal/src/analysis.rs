//! Covariance analysis (achievable accuracy) of a plan without data: the
//! Riccati equation of the telescopic filter along the nominal motion. The
//! nominal motion is the simulator's error-free, noise-free run of the plan;
//! the model's noise comes from the unit. No random numbers are involved.
//!
//! At rest the model is time-invariant: the unit's attitude is constant in
//! the local-level frame, so every output interval after the turn has the
//! same (Φ, G, Q, H, R). [`NominalModel`] therefore runs the nominal chain
//! (simulator, navigator, error model) only over a short version of each
//! operation (1 s of alignment, which on error-free data gives the same
//! averages as the full one; the turn; [`REST_SIMULATED_S`] of rest), and
//! propagates the rest of the post-turn time in closed form. An operation
//! of several steps has a rest after each turn: the rests before the last
//! turn are simulated for [`MID_REST_SIMULATED_S`] (a whole number of output
//! intervals shorter, so that the turns keep their place on the output
//! grid), and the dropped intervals are put back in closed form
//! [`REST_SIMULATED_S`] after the turn's end, where the intervals are pure
//! rest, identical to the dropped ones. The N identical
//! steps of the Kalman filter on (x_k, c) are one element of the associative
//! filtering recursion (Särkkä & García-Fernández, "Temporal
//! parallelization of Bayesian smoothers", IEEE TAC 2021, covariance part),
//! raised to the N-th power by squaring in O(log N) products of 35×35
//! matrices. Cost and memory do not depend on τ; a τ sweep shares the
//! nominal run. [`analyze_step_by_step`] is the plain Riccati recursion
//! over the full nominal run that `tests/analysis.rs` holds it to.

use nalgebra::{DMatrix, DVector};

use crate::calibration::{
    build_model, filter_setup, model_noise, weakest_directions, CalibrationError,
    CalibrationOptions, WeakDirection,
};
use crate::errmodel::{
    mean_variance, rest_spans, GravityMeasurement, Interval, ModelBuilder, ModelError, ModelNoise,
    ModelSink, OperationStart, RestSpan,
};
use crate::filter::kalman::{check_pd, reduced_gravity, reduced_step, seed_reduced, symmetrize};
use crate::filter::structured::StructuredFilter;
use crate::filter::{
    FilterError, FilterSetup, Posterior, ScaledInterval, StoredModel, TelescopicFilter,
};
use crate::imu::{ParamVector, TermSet, UnitSpec};
use crate::io::ImuSample;
use crate::nav::{run_plan, Alignment, NavObserver, NavOptions, NavRecord, StepView};
use crate::plan::Plan;
use crate::sim;
use crate::telescope::Layout;
use crate::telescope::{NC, NC_31, NC_46, NX};

/// Rest after the turn that the nominal run simulates (s); the remainder is
/// propagated in closed form. The error model uses measured rates up to
/// [`crate::errmodel::TURN_MARGIN_S`] (1 s) after the turn, so the last
/// intervals of 2 s are pure rest.
pub const REST_SIMULATED_S: f64 = 2.0;
/// Least rest between two turns that the nominal run simulates (s): the
/// error model's 1 s margins after the turn and before the next, and the
/// pure-rest intervals between them from which the closed form repeats.
pub const MID_REST_SIMULATED_S: f64 = 4.0;
/// Alignment that the nominal run simulates (s); the model's alignment
/// noise uses the plan's own alignment time.
const ALIGN_SIMULATED_S: f64 = 1.0;

/// One constant's prior and achievable σ (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyRow {
    pub name: String,
    pub unit: &'static str,
    pub prior_sigma: f64,
    pub posterior_sigma: f64,
}

impl AccuracyRow {
    pub fn ratio(&self) -> f64 {
        self.posterior_sigma / self.prior_sigma
    }
}

/// Achievable accuracy of a plan for one navigation time τ.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub tau_s: Option<f64>,
    pub rows: Vec<AccuracyRow>,
    pub weakest: Vec<WeakDirection>,
    /// Posterior of the constants (SI); the estimate is zero (no data).
    pub posterior: Posterior,
}

/// Number of velocity outputs (t_nav > 0) of an operation whose navigation
/// lasts `nav_total_s` (pre-turn rest + turn + post-turn time), as
/// [`crate::nav::run_plan`] emits them on the sample grid.
fn output_count(nav_total_s: f64, sample_dt: f64, out_dt: f64) -> usize {
    let samples = (nav_total_s / sample_dt - 1e-9).ceil();
    ((samples * sample_dt + 0.25 * sample_dt) / out_dt + 1e-9).floor() as usize
}

/// The nominal model of a plan for a covariance analysis at any τ: the
/// error model of a short error-free run (see the module docs).
#[derive(Debug, Clone)]
pub struct NominalModel {
    plan: Plan,
    setup: FilterSetup,
    model: AnyModel,
    /// Per operation: outputs of the short run, and its post-turn time.
    short_outputs: Vec<usize>,
    /// Per operation, the rests before the last turn put back in closed
    /// form: (navigation time in the short run after which, intervals).
    mid_rests: Vec<Vec<(f64, usize)>>,
    /// The unit's model noise (the rests' gravity measurements take the
    /// full plan's averaging times).
    noise: ModelNoise,
}

/// Output intervals of a rest between turns that the short run leaves out
/// (a whole number of output intervals; 0 when the rest is short).
fn dropped_intervals(rest_s: f64, out_dt: f64) -> usize {
    if rest_s > MID_REST_SIMULATED_S {
        ((rest_s - MID_REST_SIMULATED_S) / out_dt + 1e-9).floor() as usize
    } else {
        0
    }
}

/// Hands the navigation events to the model builder with each alignment's
/// duration set to the plan's (the short run aligns for 1 s).
struct AlignmentTime<'a, O: NavObserver> {
    inner: &'a mut O,
    align_s: Vec<f64>,
    /// Velocity outputs (t_nav > 0) per operation, with those the model
    /// takes no measurement at (inside turns, `reference_on_axes = false`).
    outputs: Vec<usize>,
}

impl<O: NavObserver> NavObserver for AlignmentTime<'_, O> {
    type Error = O::Error;
    fn on_alignment_sample(&mut self, op: usize, s: &ImuSample) -> Result<(), O::Error> {
        self.inner.on_alignment_sample(op, s)
    }
    fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), O::Error> {
        let mut a = *a;
        if let Some(&t) = self.align_s.get(op) {
            a.duration = t;
        }
        self.inner.on_alignment(op, &a)
    }
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), O::Error> {
        self.inner.on_step(step)
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), O::Error> {
        if r.t_nav > 0.0 {
            if self.outputs.len() <= r.op {
                self.outputs.resize(r.op + 1, 0);
            }
            self.outputs[r.op] += 1;
        }
        self.inner.on_output(r)
    }
    fn on_operation_end(&mut self, op: usize) -> Result<(), O::Error> {
        self.inner.on_operation_end(op)
    }
    fn on_unused(&mut self, u: &crate::nav::Unused) -> Result<(), O::Error> {
        self.inner.on_unused(u)
    }
}

/// The stored nominal model at the size of the unit's term set.
#[derive(Debug, Clone)]
enum AnyModel {
    Base(StoredModel<NC>),
    Toolbox31(StoredModel<NC_31>),
    Full46(StoredModel<NC_46>),
}

impl AnyModel {
    fn replay(&self, r: &mut Riccati) -> Result<(), FilterError> {
        match self {
            AnyModel::Base(m) => m.replay(r),
            AnyModel::Toolbox31(m) => m.replay(r),
            AnyModel::Full46(m) => m.replay(r),
        }
    }
}

/// The short nominal run's model with C constants, and its velocity
/// outputs per operation (t_nav > 0, measured or not).
fn short_model<const C: usize>(
    short: &Plan,
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
) -> Result<(StoredModel<C>, Vec<usize>), CalibrationError> {
    let mut nominal = UnitSpec::preset("ideal").expect("built-in preset");
    nominal.truth = Some(ParamVector::zeros());
    let truth = sim::draw_truth(short, &nominal, 0);
    let mut model = StoredModel::<C>::default();
    let outputs;
    {
        let mut builder =
            ModelBuilder::<_, C>::new(short, opts.alignment, model_noise(plan, unit), &mut model);
        if !opts.rest_gravity {
            builder = builder.without_rest_gravity();
        }
        let mut observer = AlignmentTime {
            inner: &mut builder,
            align_s: plan.operations.iter().map(|o| o.align_s).collect(),
            outputs: vec![0; plan.operations.len()],
        };
        let nav = NavOptions {
            mode: opts.alignment,
            check_units: true,
        };
        sim::with_stream(short, &nominal, &truth, 0, |samples| {
            run_plan(short, samples, nav, &mut observer)
        })
        .map_err(|e: ModelError<FilterError>| CalibrationError::from(e))?;
        outputs = observer.outputs;
    }
    Ok((model, outputs))
}

fn plan_error(e: crate::plan::PlanError) -> CalibrationError {
    CalibrationError::BadPlan(e.to_string())
}

impl NominalModel {
    /// Runs the short nominal chain of `plan` for `unit`.
    pub fn build(
        plan: &Plan,
        unit: &UnitSpec,
        opts: &CalibrationOptions,
    ) -> Result<NominalModel, CalibrationError> {
        crate::calibration::check_prior(unit)?;
        let mut file = plan.to_file();
        let out_dt = 1.0 / plan.output_rate_hz;
        let mut mid_rests = Vec::with_capacity(plan.operations.len());
        for (o, op) in file.operations.iter_mut().zip(&plan.operations) {
            o.align_s = Some(ALIGN_SIMULATED_S.min(op.align_s));
            o.start_s = None;
            let last = op.steps.len() - 1;
            let mut t_nav = op.pre_s;
            let mut mids = Vec::new();
            for (j, st) in op.steps.iter().enumerate().take(last) {
                let n = dropped_intervals(st.rest_s, out_dt);
                let rest = st.rest_s - n as f64 * out_dt;
                t_nav += st.profile.duration();
                if n > 0 {
                    o.set_rest(j, rest);
                    mids.push((t_nav + REST_SIMULATED_S, n));
                }
                t_nav += rest;
            }
            o.set_nav_s(REST_SIMULATED_S.min(op.nav_s()));
            mid_rests.push(mids);
        }
        file.bench.gap_s = 0.0;
        let short = sim::timed_plan(&Plan::from_file(file, &plan.name).map_err(plan_error)?);
        let (model, short_outputs) = match unit.terms {
            TermSet::Base => {
                let (m, o) = short_model(&short, plan, unit, opts)?;
                (AnyModel::Base(m), o)
            }
            TermSet::Toolbox31 => {
                let (m, o) = short_model(&short, plan, unit, opts)?;
                (AnyModel::Toolbox31(m), o)
            }
            TermSet::Full46 => {
                let (m, o) = short_model(&short, plan, unit, opts)?;
                (AnyModel::Full46(m), o)
            }
        };
        Ok(NominalModel {
            plan: plan.clone(),
            setup: filter_setup(plan, unit, opts.gravity_measurement),
            model,
            short_outputs,
            mid_rests,
            noise: model_noise(plan, unit),
        })
    }

    /// Posterior of the constants (SI) for the plan with every post-turn
    /// time set to `tau_s` (None: the plan's own times).
    pub fn posterior(&self, tau_s: Option<f64>) -> Result<Posterior, CalibrationError> {
        if let Some(t) = tau_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(CalibrationError::BadPlan(format!(
                    "navigation time {t} s is not positive and finite"
                )));
            }
        }
        let dt = 1.0 / self.plan.sample_rate_hz;
        let out_dt = 1.0 / self.plan.output_rate_hz;
        let extend = self
            .plan
            .operations
            .iter()
            .zip(&self.short_outputs)
            .zip(&self.mid_rests)
            .map(|((op, &short), mids)| {
                let nav = tau_s.unwrap_or(op.nav_s());
                let last = op.steps.len() - 1;
                let mut total = op.pre_s;
                for st in &op.steps[..last] {
                    total += st.profile.duration() + st.rest_s;
                }
                let full =
                    output_count(total + op.steps[last].profile.duration() + nav, dt, out_dt);
                let mid: usize = mids.iter().map(|m| m.1).sum();
                full.saturating_sub(short + mid)
            })
            .collect();
        let full = match tau_s {
            Some(t) => self.plan.with_nav_time(t).map_err(plan_error)?,
            None => self.plan.clone(),
        };
        let mut riccati = Riccati::new(self.setup.clone(), extend, self.mid_rests.clone());
        riccati.rests = full.operations.iter().map(rest_spans).collect();
        riccati.noise = Some(self.noise);
        self.model.replay(&mut riccati)?;
        Ok(riccati.posterior())
    }

    pub fn setup(&self) -> &FilterSetup {
        &self.setup
    }
}

/// The covariance recursion on (x_k, c), with each operation's last
/// interval repeated a given number of times in closed form.
struct Riccati {
    setup: FilterSetup,
    p: DMatrix<f64>,
    x: DVector<f64>,
    extend: Vec<usize>,
    last: Option<ScaledInterval>,
    mid_rests: Vec<Vec<(f64, usize)>>,
    /// Mid-operation rests of the current operation already put back.
    mid_done: usize,
    /// Per operation, the full plan's rest spans, and the model noise: a
    /// rest's gravity measurement of the short run averages over its
    /// shortened span, the full plan's over the whole one.
    rests: Vec<Vec<RestSpan>>,
    noise: Option<ModelNoise>,
}

impl Riccati {
    fn new(setup: FilterSetup, extend: Vec<usize>, mid_rests: Vec<Vec<(f64, usize)>>) -> Self {
        let n = NX + setup.layout.n_const();
        let mut p = DMatrix::zeros(n, n);
        for i in NX..n {
            p[(i, i)] = 1.0;
        }
        Riccati {
            setup,
            p,
            x: DVector::zeros(n),
            extend,
            last: None,
            mid_rests,
            mid_done: 0,
            rests: Vec::new(),
            noise: None,
        }
    }

    fn posterior(&self) -> Posterior {
        let nc = self.setup.layout.n_const();
        let pc = self.p.view((NX, NX), (nc, nc)).into_owned();
        self.setup.unscale(&DVector::zeros(nc), &pc)
    }
}

impl<const C: usize> ModelSink<C> for Riccati {
    type Error = FilterError;
    fn begin_operation(&mut self, op: usize, start: &OperationStart<C>) -> Result<(), FilterError> {
        let s = self.setup.scale_start(start);
        seed_reduced(&mut self.p, &mut self.x, &s);
        if self.setup.layout.gravity {
            reduced_gravity(&mut self.p, &mut self.x, &s.gravity, op)?;
        }
        self.last = None;
        self.mid_done = 0;
        Ok(())
    }
    fn interval(&mut self, op: usize, m: &Interval<C>) -> Result<(), FilterError> {
        let t_nav = m.t_nav;
        let m = self.setup.scale_interval(m);
        reduced_step(&mut self.p, &mut self.x, &m, op)?;
        let mid = self
            .mid_rests
            .get(op)
            .and_then(|v| v.get(self.mid_done))
            .copied();
        if let Some((after, n)) = mid {
            // Half an output interval: output times carry rounding.
            if t_nav >= after - 1e-6 {
                StepElement::new(&m, op)?
                    .power(n, op)?
                    .apply(&mut self.p, op)?;
                self.mid_done += 1;
            }
        }
        self.last = Some(m);
        Ok(())
    }
    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement<C>) -> Result<(), FilterError> {
        let (Some(short), Some(noise)) = (m.rest, self.noise) else {
            return Ok(());
        };
        if !self.setup.layout.gravity {
            return Ok(());
        }
        let Some(full) = self
            .rests
            .get(op)
            .and_then(|v| v.iter().find(|s| s.rest == short.rest))
        else {
            return Ok(()); // the full plan has no such rest (τ below the margin)
        };
        // The samples the short run dropped are whole output intervals of
        // the span, so its sample time plus the difference is the full one.
        let mut g = self.setup.scale_gravity(m);
        g.r = mean_variance(&noise, m.t_s + full.duration() - short.duration());
        reduced_gravity(&mut self.p, &mut self.x, &g, op)
    }
    fn end_operation(&mut self, op: usize) -> Result<(), FilterError> {
        let n = self.extend.get(op).copied().unwrap_or(0);
        if n > 0 {
            let m = self
                .last
                .as_ref()
                .ok_or(FilterError::OutOfOrder { op: op + 1 })?;
            let e = StepElement::new(m, op)?.power(n, op)?;
            e.apply(&mut self.p, op)?;
        }
        symmetrize(&mut self.p);
        check_pd(&self.p, op, "end of operation")
    }
}

/// The covariance part of one element of the associative Kalman filter on
/// (x_k, c): it maps the filtered covariance before a stretch of steps to
/// the one after, P′ = A(I + PJ)⁻¹PAᵀ + C.
#[derive(Debug, Clone)]
struct StepElement {
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    j: DMatrix<f64>,
}

impl StepElement {
    /// One predict (F = [Φ G; 0 I], Q on the block) + velocity update.
    fn new(m: &ScaledInterval, op: usize) -> Result<StepElement, FilterError> {
        let nc = m.g.ncols();
        let n = NX + nc;
        let mut f = DMatrix::<f64>::identity(n, n);
        f.view_mut((0, 0), (NX, NX)).copy_from(&m.phi);
        f.view_mut((0, NX), (NX, nc)).copy_from(&m.g);
        let mut q = DMatrix::zeros(n, n);
        q.view_mut((0, 0), (NX, NX)).copy_from(&m.q);
        let mut h = DMatrix::zeros(2, n);
        h.view_mut((0, 0), (2, NX)).copy_from(&m.h);
        let s = &h * &q * h.transpose() + &m.r;
        let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
            op: op + 1,
            context: "innovation covariance (rest)",
        })?;
        let k = chol.solve(&(&h * &q)).transpose();
        let ikh = DMatrix::<f64>::identity(n, n) - &k * &h;
        let hf = &h * &f;
        let j = hf.transpose() * chol.solve(&hf);
        let mut c = &ikh * &q;
        symmetrize(&mut c);
        Ok(StepElement { a: &ikh * &f, c, j })
    }

    /// `self` followed by `next`.
    fn then(&self, next: &StepElement, op: usize) -> Result<StepElement, FilterError> {
        let n = self.a.nrows();
        let id = DMatrix::<f64>::identity(n, n);
        let lu = (&id + &self.c * &next.j).lu();
        let fail = FilterError::NotPositiveDefinite {
            op: op + 1,
            context: "rest propagation",
        };
        // X = (I + C_i J_j)⁻¹ A_i and Y = (I + C_i J_j)⁻¹ C_i, by solves.
        let xa = lu.solve(&self.a).ok_or(fail.clone())?;
        let xc = lu.solve(&self.c).ok_or(fail)?;
        let a = &next.a * &xa;
        let mut c = &next.a * xc * next.a.transpose() + &next.c;
        // A_iᵀ (I + J_j C_i)⁻¹ J_j A_i = A_iᵀ J_j (I + C_i J_j)⁻¹ A_i.
        let mut j = self.a.transpose() * &next.j * xa + &self.j;
        symmetrize(&mut c);
        symmetrize(&mut j);
        Ok(StepElement { a, c, j })
    }

    /// The element of `n` ≥ 1 identical steps, by squaring.
    fn power(&self, mut n: usize, op: usize) -> Result<StepElement, FilterError> {
        let mut base = self.clone();
        let mut acc: Option<StepElement> = None;
        while n > 0 {
            if n & 1 == 1 {
                acc = Some(match acc {
                    None => base.clone(),
                    Some(a) => a.then(&base, op)?,
                });
            }
            n >>= 1;
            if n > 0 {
                base = base.then(&base, op)?;
            }
        }
        acc.ok_or(FilterError::OutOfOrder { op: op + 1 })
    }

    /// P ← A(I + PJ)⁻¹PAᵀ + C.
    fn apply(&self, p: &mut DMatrix<f64>, op: usize) -> Result<(), FilterError> {
        let n = p.nrows();
        let id = DMatrix::<f64>::identity(n, n);
        let y = (&id + &*p * &self.j)
            .lu()
            .solve(&*p)
            .ok_or(FilterError::NotPositiveDefinite {
                op: op + 1,
                context: "rest propagation",
            })?;
        *p = &self.a * y * self.a.transpose() + &self.c;
        symmetrize(p);
        Ok(())
    }
}

fn report(setup: &FilterSetup, tau_s: Option<f64>, posterior: Posterior) -> Analysis {
    let layout: Layout = setup.layout;
    let nc = layout.n_const();
    let prior = &setup.scaling.const_sigma[..nc];
    let rows = (0..nc)
        .map(|i| {
            let s = layout.constants().start + i;
            AccuracyRow {
                name: layout.name(s),
                unit: layout.unit(s),
                prior_sigma: prior[i],
                posterior_sigma: posterior.sigma(i),
            }
        })
        .collect();
    let weakest = weakest_directions(&posterior.covariance, prior, &layout, 3);
    Analysis {
        tau_s,
        rows,
        weakest,
        posterior,
    }
}

/// Runs the analysis; `tau_s` replaces every operation's post-turn time.
pub fn analyze(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    tau_s: Option<f64>,
) -> Result<Analysis, CalibrationError> {
    Ok(analyze_sweep(plan, unit, opts, &[tau_s])?.remove(0))
}

/// The analysis at several post-turn times τ over one nominal run.
pub fn analyze_sweep(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    taus: &[Option<f64>],
) -> Result<Vec<Analysis>, CalibrationError> {
    let nominal = NominalModel::build(plan, unit, opts)?;
    taus.iter()
        .map(|&t| Ok(report(nominal.setup(), t, nominal.posterior(t)?)))
        .collect()
}

/// The reference: the structured filter's Riccati recursion step by step
/// over the whole nominal run of the plan (simulated at the sample rate).
pub fn analyze_step_by_step(
    plan: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    tau_s: Option<f64>,
) -> Result<Analysis, CalibrationError> {
    crate::calibration::check_prior(unit)?;
    let plan = match tau_s {
        Some(t) => plan.with_nav_time(t).map_err(plan_error)?,
        None => plan.clone(),
    };
    let timed = sim::timed_plan(&plan);
    let mut nominal = UnitSpec::preset("ideal").expect("built-in preset");
    nominal.truth = Some(ParamVector::zeros());
    let truth = sim::draw_truth(&timed, &nominal, 0);
    let setup = filter_setup(&timed, unit, opts.gravity_measurement);
    let posterior = match unit.terms {
        TermSet::Base => step_by_step::<NC>(&timed, unit, opts, &nominal, &truth, &setup)?,
        TermSet::Toolbox31 => step_by_step::<NC_31>(&timed, unit, opts, &nominal, &truth, &setup)?,
        TermSet::Full46 => step_by_step::<NC_46>(&timed, unit, opts, &nominal, &truth, &setup)?,
    };
    Ok(report(&setup, tau_s, posterior))
}

fn step_by_step<const C: usize>(
    timed: &Plan,
    unit: &UnitSpec,
    opts: &CalibrationOptions,
    nominal: &UnitSpec,
    truth: &sim::Truth,
    setup: &FilterSetup,
) -> Result<Posterior, CalibrationError> {
    let mut filter = StructuredFilter::<C>::new(setup.clone());
    sim::with_stream(timed, nominal, truth, 0, |samples| {
        build_model::<C, _, _>(timed, unit, opts, samples, &mut filter, None)
    })?;
    Ok(filter.posterior())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small (x_k, c) system with 3 constants: a damped oscillator in the
    /// velocity states driven by the constants, noise on every block state.
    fn interval() -> ScaledInterval {
        let nc = 3;
        let phi = DMatrix::from_fn(NX, NX, |i, j| {
            if i == j {
                0.999
            } else if j == i + 1 || i == j + 2 {
                0.01 * (1.0 + i as f64) / 7.0
            } else {
                0.0
            }
        });
        let g = DMatrix::from_fn(NX, nc, |i, j| 0.02 * ((i + 2 * j) % 5) as f64 - 0.03);
        let q = DMatrix::from_fn(NX, NX, |i, j| if i == j { 1e-4 } else { 0.0 });
        let mut h = DMatrix::zeros(2, NX);
        h[(0, 2)] = 1.0;
        h[(1, 3)] = 1.0;
        ScaledInterval {
            phi,
            g,
            q,
            h,
            z: DVector::zeros(2),
            r: DMatrix::identity(2, 2) * 1e-2,
        }
    }

    #[test]
    fn element_power_equals_repeated_steps() {
        let m = interval();
        let n = NX + 3;
        let p0 = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0 + 0.1 * i as f64
            } else {
                0.05 / (1.0 + (i as f64 - j as f64).abs())
            }
        });
        for steps in [1, 2, 3, 7, 64, 1000] {
            let mut p = p0.clone();
            let mut x = DVector::zeros(n);
            for _ in 0..steps {
                reduced_step(&mut p, &mut x, &m, 0).unwrap();
            }
            let mut q = p0.clone();
            StepElement::new(&m, 0)
                .unwrap()
                .power(steps, 0)
                .unwrap()
                .apply(&mut q, 0)
                .unwrap();
            let scale = p.diagonal().map(f64::sqrt);
            let worst = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| (p[(i, j)] - q[(i, j)]).abs() / (scale[i] * scale[j]))
                .fold(0.0, f64::max);
            // Rounding of two different orders of the same products.
            assert!(worst < 1e-11, "{steps} steps: {worst:e}");
        }
    }

    #[test]
    fn output_count_follows_the_navigator_grid() {
        // 400 Hz samples, 10 Hz outputs: 120 s gives 1200 outputs, and a
        // time ending 0.1 sample short of an output still reaches it
        // (the navigator's quarter-sample tolerance).
        assert_eq!(output_count(120.0, 0.0025, 0.1), 1200);
        assert_eq!(output_count(120.09, 0.0025, 0.1), 1200);
        assert_eq!(output_count(0.05, 0.0025, 0.1), 0);
    }
}
