//! The telescopic filter's posterior of the constants in information form,
//! read off at several cut-off times in one pass (the Monte Carlo study
//! sweeps the post-turn navigation time τ this way, [`crate::compare`]).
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

use nalgebra::{Cholesky, Const, DMatrix, DVector, SMatrix, SVector};

use super::kalman::BlockGivenConstants;
use super::{FilterError, FilterSetup, Posterior};
use crate::errmodel::{
    GravityMeasurement, Interval, ModelError, ModelSink, OperationStart, RestMeans, RestSpan,
};
use crate::nav::{Alignment, NavObserver, NavRecord, StepView};
use crate::telescope::Scaling;
use crate::telescope::{Mat7, Mat7C, Vec7, DV_E, DV_N, NC, NX};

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
    /// The current operation's information, lower triangle only (the
    /// whitened rows still in `rows` not yet added).
    j_op: MatCC,
    h_op: VecCC,
    /// Whitened rows b not yet in `j_op`, NC values each, column after
    /// column: J += WWᵀ in one matrix product per [`ROWS_PER_PRODUCT`]
    /// rows (matrixmultiply, through nalgebra's gemm) instead of a rank-2
    /// update per output.
    rows: Vec<f64>,
    /// G̃ = D_x⁻¹GD_c entry by entry: G ∘ (dc_j / dx_i).
    g_factor: Mat7C,
    /// The last Φ and Q as they came and scaled ([`Scaling::scale_interval`]):
    /// they depend on the interval length only, so at rest they repeat.
    scaled_transition: Option<(Mat7, Mat7, Mat7, Mat7)>,
    /// What the data do not change, output by output, when recording
    /// ([`WindowedInformation::recording`]).
    recording: Option<Recording>,
}

/// What one velocity output does with its data, e = z − H·Φm: the block's
/// gain K, the Cholesky factor L of S, and the whitened rows b = L⁻¹Ã.
#[derive(Debug, Clone, Copy)]
struct OutputGain {
    t_nav: f64,
    /// Index of the output's scaled Φ in [`Recording::phis`].
    phi: u32,
    gain: SMatrix<f64, NX, 2>,
    l: [f64; 3],
    b: [VecCC; 2],
}

#[derive(Debug, Clone)]
struct NominalOperation {
    /// The gravity measurement's scaled row and variance.
    gravity_row: VecCC,
    gravity_r: f64,
    /// Each rest's gravity measurement: its span, scaled row and variance.
    rests: Vec<(RestSpan, VecCC, f64)>,
    outputs: Vec<OutputGain>,
}

#[derive(Debug, Clone, Default)]
struct Recording {
    phis: Vec<Mat7>,
    ops: Vec<NominalOperation>,
}

/// Whitened rows gathered before they are added to the information (a
/// 28×128 block, 28 KiB: in the first-level cache).
const ROWS_PER_PRODUCT: usize = 128;

/// Bytes a recording keeps per velocity output (for a caller's memory
/// budget, [`NominalGains`]).
pub const NOMINAL_BYTES_PER_OUTPUT: usize = std::mem::size_of::<OutputGain>();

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
            rows: Vec::with_capacity(ROWS_PER_PRODUCT * NC),
            g_factor: Mat7C::from_fn(|i, j| {
                setup.scaling.const_sigma.get(j).copied().unwrap_or(0.0)
                    / setup.scaling.block_scale[i]
            }),
            scaled_transition: None,
            recording: None,
        }
    }

    /// As [`WindowedInformation::new`], also keeping, output by output, the
    /// part of the filter that does not depend on the data, for
    /// [`WindowedInformation::into_nominal`].
    pub fn recording(setup: &FilterSetup, cutoffs: Vec<Vec<f64>>) -> Self {
        let mut w = WindowedInformation::new(setup, cutoffs);
        w.recording = Some(Recording::default());
        w
    }

    /// The recorded filter with its data taken out: the gains and the
    /// posterior covariance of every window, for runs on other data with
    /// the same model ([`NominalGains`]). `None` if it was not recording.
    pub fn into_nominal(self) -> Result<Option<NominalGains>, FilterError> {
        if self.recording.is_none() {
            return Ok(None);
        }
        let windows = (0..self.total_j.len())
            .map(|w| {
                let chol = self.information_cholesky(w)?;
                let cov = self.covariance_si(&chol.inverse());
                Ok((chol, cov))
            })
            .collect::<Result<Vec<_>, FilterError>>()?;
        let recording = self.recording.expect("recording (checked above)");
        Ok(Some(NominalGains {
            gravity: self.gravity,
            n_const: self.n_const,
            const_sigma: self.scaling.const_sigma.clone(),
            velocity_h: self.scaling.velocity_h(),
            prior_mean: self.prior_mean,
            cutoffs: self.cutoffs,
            windows,
            phis: recording.phis,
            ops: recording.ops,
        }))
    }

    fn information_cholesky(&self, w: usize) -> Result<Cholesky<f64, Const<NC>>, FilterError> {
        let mut lambda = self.total_j[w] + MatCC::identity();
        lambda = 0.5 * (lambda + lambda.transpose());
        Cholesky::new(lambda).ok_or(FilterError::NotPositiveDefinite {
            op: self.cutoffs.get(w).map_or(0, |c| c.len()),
            context: "information matrix",
        })
    }

    fn covariance_si(&self, cov: &MatCC) -> DMatrix<f64> {
        let (n, dc) = (self.n_const, &self.scaling.const_sigma);
        DMatrix::from_fn(n, n, |i, j| cov[(i, j)] * dc[i] * dc[j])
    }

    /// Adds the current operation's information to windows up to (not
    /// including) `until`.
    /// J_op += WWᵀ for the gathered rows W.
    fn add_rows(&mut self) {
        let k = self.rows.len() / NC;
        if k == 0 {
            return;
        }
        let w = nalgebra::MatrixView::<f64, Const<NC>, nalgebra::Dyn>::from_slice_generic(
            &self.rows,
            Const::<NC>,
            nalgebra::Dyn(k),
        );
        let wt = nalgebra::MatrixView::<f64, nalgebra::Dyn, Const<NC>, nalgebra::Dyn, nalgebra::Dyn>::from_slice_with_strides_generic(
            &self.rows,
            nalgebra::Dyn(k),
            Const::<NC>,
            nalgebra::Dyn(NC),
            nalgebra::Dyn(1),
        );
        self.j_op.gemm(1.0, &w, &wt, 1.0);
        self.rows.clear();
    }

    fn close_windows(&mut self, until: usize) {
        if self.next_window >= until {
            return;
        }
        self.add_rows();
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
        let chol = self.information_cholesky(w)?;
        let est = chol.solve(&(self.prior_mean + self.total_h[w]));
        let dc = &self.scaling.const_sigma;
        Ok(Posterior {
            estimate: DVector::from_fn(self.n_const, |i, _| est[i] * dc[i]),
            covariance: self.covariance_si(&chol.inverse()),
        })
    }
}

impl WindowedInformation {
    /// A scaled gravity measurement, added to the windows `take` selects.
    fn gravity(&mut self, m: &GravityMeasurement, take: impl Fn(usize) -> bool) {
        if !self.gravity {
            return;
        }
        let row = m.row.transpose();
        let j = row * row.transpose() / m.r;
        let h = row * (m.z / m.r);
        for w in (0..self.total_j.len()).filter(|&w| take(w)) {
            self.total_j[w] += j;
            self.total_h[w] += h;
        }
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
        let s = s.scaled(&self.scaling);
        self.block = Some(BlockGivenConstants::seed(&s));
        self.j_op = MatCC::zeros();
        self.h_op = VecCC::zeros();
        self.rows.clear();
        if let Some(r) = self.recording.as_mut() {
            r.ops.push(NominalOperation {
                gravity_row: s.gravity.row.transpose(),
                gravity_r: s.gravity.r,
                rests: Vec::new(),
                outputs: Vec::new(),
            });
        }
        // A direct measurement of the constants, in every window.
        self.gravity(&s.gravity, |_| true);
        Ok(())
    }

    fn rest_gravity(&mut self, op: usize, m: &GravityMeasurement) -> Result<(), FilterError> {
        if self.op != Some(op) {
            return Err(FilterError::OutOfOrder { op: op + 1 });
        }
        let m = m.scaled(&self.scaling);
        let Some(span) = m.rest else {
            return Ok(());
        };
        if let Some(o) = self.recording.as_mut().and_then(|r| r.ops.last_mut()) {
            o.rests.push((span, m.row.transpose(), m.r));
        }
        // In the windows whose cut-off comes after the rest (the model
        // builder splits the rests at the cut-offs).
        let cutoffs = &self.cutoffs;
        let ends: Vec<bool> = cutoffs.iter().map(|c| span.ends_by(c[op])).collect();
        self.gravity(&m, |w| ends[w]);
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
            if let (Some(r), Some((_, _, phi, _))) = (self.recording.as_mut(), scaled) {
                r.phis.push(*phi);
            }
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
        // ÃᵀS⁻¹e = bᵀy, the rows b gathered for one product (`add_rows`).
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
        // J += b₀b₀ᵀ + b₁b₁ᵀ, gathered.
        self.rows.extend_from_slice(b0.as_slice());
        self.rows.extend_from_slice(b1.as_slice());
        if self.rows.len() >= ROWS_PER_PRODUCT * NC {
            self.add_rows();
        }
        self.h_op.axpy(y0, &b0, 1.0);
        self.h_op.axpy(y1, &b1, 1.0);
        if let Some(r) = self.recording.as_mut() {
            let phi = r.phis.len().saturating_sub(1) as u32;
            if let Some(o) = r.ops.last_mut() {
                o.outputs.push(OutputGain {
                    t_nav: m.t_nav,
                    phi,
                    gain: w.gain,
                    l: [l00, l10, l11],
                    b: [b0, b1],
                });
            }
        }
        Ok(())
    }

    fn end_operation(&mut self, _op: usize) -> Result<(), FilterError> {
        self.close_windows(self.cutoffs.len());
        self.block = None;
        Ok(())
    }
}

/// The study's filter with its model fixed: the information form's gains,
/// whitened rows and window posteriors from one run (the nominal one,
/// [`WindowedInformation::recording`]), applied to the data of others.
///
/// In the information form only m (the part of the block state that does
/// not depend on c), the innovations and h = ΣÃᵀS⁻¹e depend on the data;
/// P, M, K, S and J follow the model alone. When every run shares one
/// model, a run's pass is therefore a 7-state recursion per output,
///
/// ```text
/// m ← Φm,   e = z − Hm,   h += bᵀL⁻¹e,   m ← m + Ke
/// ```
///
/// and its posterior ĉ_w = Λ_w⁻¹(c̄ + h_w), with Λ_w and the covariance
/// those of the recorded run. [`NominalRun`] is that pass, as a navigation
/// observer.
#[derive(Debug, Clone)]
pub struct NominalGains {
    gravity: bool,
    n_const: usize,
    const_sigma: Vec<f64>,
    velocity_h: [f64; 2],
    prior_mean: VecCC,
    cutoffs: Vec<Vec<f64>>,
    /// Per window: the Cholesky factor of Λ and the covariance (SI).
    windows: Vec<(Cholesky<f64, Const<NC>>, DMatrix<f64>)>,
    phis: Vec<Mat7>,
    ops: Vec<NominalOperation>,
}

impl NominalGains {
    /// The velocity outputs the recording holds, all operations.
    pub fn outputs(&self) -> usize {
        self.ops.iter().map(|o| o.outputs.len()).sum()
    }
}

/// A run's pass through [`NominalGains`] (see there): a [`NavObserver`]
/// that takes the alignments (the gravity measurement) and the velocity
/// outputs. The run's outputs must fall on the recorded run's times: an
/// output the recording has and the run lacks is an error.
pub struct NominalRun<'a> {
    nominal: &'a NominalGains,
    /// Site gravity of the plan (m/s²): the gravity measurement is |f̄| − g.
    g: f64,
    total_h: Vec<VecCC>,
    op: Option<usize>,
    next_window: usize,
    next_output: usize,
    m: Vec7,
    h_op: VecCC,
    /// The current operation's rest sums (for the rests' gravity measurements).
    rest_means: RestMeans,
}

/// Time tolerance for matching a run's output to the recorded one (s): both
/// come from the same sample grid, so they agree to rounding.
const OUTPUT_TIME_TOL_S: f64 = 1e-9;

impl<'a> NominalRun<'a> {
    pub fn new(nominal: &'a NominalGains, gravity: f64) -> Self {
        NominalRun {
            nominal,
            g: gravity,
            total_h: vec![VecCC::zeros(); nominal.windows.len()],
            op: None,
            next_window: 0,
            next_output: 0,
            m: Vec7::zeros(),
            h_op: VecCC::zeros(),
            rest_means: RestMeans::default(),
        }
    }

    fn close_windows(&mut self, until: usize) {
        while self.next_window < until {
            self.total_h[self.next_window] += self.h_op;
            self.next_window += 1;
        }
    }

    /// Posterior of the constants (SI) of window `w`.
    pub fn posterior(&self, w: usize) -> Posterior {
        let nominal = self.nominal;
        let (chol, covariance) = &nominal.windows[w];
        let est = chol.solve(&(nominal.prior_mean + self.total_h[w]));
        let dc = &nominal.const_sigma;
        Posterior {
            estimate: DVector::from_fn(nominal.n_const, |i, _| est[i] * dc[i]),
            covariance: covariance.clone(),
        }
    }

    fn operation(&self, op: usize) -> Result<&'a NominalOperation, FilterError> {
        match self.op {
            Some(k) if k == op => self
                .nominal
                .ops
                .get(op)
                .ok_or(FilterError::OutOfOrder { op: op + 1 }),
            _ => Err(FilterError::OutOfOrder { op: op + 1 }),
        }
    }
}

impl NavObserver for NominalRun<'_> {
    type Error = ModelError<FilterError>;

    fn wants_steps(&self) -> bool {
        // Only for the rests' mean specific force.
        self.nominal.gravity && self.nominal.ops.iter().any(|o| !o.rests.is_empty())
    }

    fn on_alignment(&mut self, op: usize, alignment: &Alignment) -> Result<(), Self::Error> {
        if self.op.is_some_and(|k| k >= op) || op >= self.nominal.ops.len() {
            return Err(ModelError::Sink(FilterError::OutOfOrder { op: op + 1 }));
        }
        self.op = Some(op);
        self.next_window = 0;
        self.next_output = 0;
        self.m = Vec7::zeros();
        self.h_op = VecCC::zeros();
        let o = &self.nominal.ops[op];
        self.rest_means = RestMeans::new(o.rests.iter().map(|r| r.0).collect());
        if self.nominal.gravity {
            // As errmodel::operation_start: z_g = |f̄| − g, in every window.
            let z = alignment.f_mean.norm() - self.g;
            let h = o.gravity_row * (z / o.gravity_r);
            for t in &mut self.total_h {
                *t += h;
            }
        }
        Ok(())
    }

    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), Self::Error> {
        let s = step.sample;
        // The recorded rows need no attitude.
        self.rest_means
            .step(step.t_nav, s.dt, &s.dv, nalgebra::Matrix3::identity);
        Ok(())
    }

    fn on_output(&mut self, r: &NavRecord) -> Result<(), Self::Error> {
        let o = self.operation(r.op).map_err(ModelError::Sink)?;
        let Some(rec) = o.outputs.get(self.next_output) else {
            return Ok(()); // beyond the longest window
        };
        if (r.t_nav - rec.t_nav).abs() > OUTPUT_TIME_TOL_S {
            if r.t_nav < rec.t_nav {
                return Ok(()); // an output the model does not take (a turn)
            }
            return Err(ModelError::Sink(FilterError::OffTimeline {
                op: r.op + 1,
                t_nav: r.t_nav,
                expected: rec.t_nav,
            }));
        }
        let cutoffs = &self.nominal.cutoffs;
        let mut until = self.next_window;
        while until < cutoffs.len() && rec.t_nav > cutoffs[until][r.op] {
            until += 1;
        }
        self.close_windows(until);
        let h = self.nominal.velocity_h;
        self.m = self.nominal.phis[rec.phi as usize] * self.m;
        let e = nalgebra::Vector2::new(r.v_e - h[0] * self.m[DV_E], r.v_n - h[1] * self.m[DV_N]);
        let [l00, l10, l11] = rec.l;
        let y0 = e[0] / l00;
        let y1 = (e[1] - l10 * y0) / l11;
        self.h_op.axpy(y0, &rec.b[0], 1.0);
        self.h_op.axpy(y1, &rec.b[1], 1.0);
        self.m += rec.gain * e;
        self.next_output += 1;
        Ok(())
    }

    fn on_operation_end(&mut self, op: usize) -> Result<(), Self::Error> {
        let o = self.operation(op).map_err(ModelError::Sink)?;
        if let Some(rec) = o.outputs.get(self.next_output) {
            return Err(ModelError::Sink(FilterError::MissingOutput {
                op: op + 1,
                expected: rec.t_nav,
            }));
        }
        self.close_windows(self.nominal.cutoffs.len());
        if self.nominal.gravity {
            // As the model builder: z = |f̄| − g over each rest span.
            let sums = std::mem::take(&mut self.rest_means).finish();
            for (span, row, r) in &o.rests {
                let Some(sum) = sums.iter().find(|s| s.span == *span) else {
                    return Err(ModelError::Sink(FilterError::MissingOutput {
                        op: op + 1,
                        expected: span.to_s,
                    }));
                };
                let h = row * (sum.z(self.g) / r);
                for (t, c) in self.total_h.iter_mut().zip(&self.nominal.cutoffs) {
                    if span.ends_by(c[op]) {
                        *t += h;
                    }
                }
            }
        }
        Ok(())
    }
}
