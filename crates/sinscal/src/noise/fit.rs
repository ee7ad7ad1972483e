//! Weighted (generalised) least-squares fit of the IMU noise terms to an
//! Allan variance curve, with the covariance of the Allan variance
//! estimates themselves.
//!
//! The model is that of IEEE Std 952-1997 Annex C (also IEEE Std 1554-2005):
//!
//! ```text
//! σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)·B² + K²τ/3 + R²τ²/2
//! ```
//!
//! Q quantization (rad, m/s), N angle/velocity random walk ("white",
//! rad/√s, m/s/√s), B bias instability (rad/s, m/s²), K rate/acceleration
//! random walk (rad/s/√s, m/s²/√s), R drift ramp (rad/s², m/s³). It is linear
//! in c = (Q², N², B², K², R²), so for a given covariance V of the
//! estimates the fit is the generalised least-squares solution
//! ĉ = (AᵀV⁻¹A)⁻¹AᵀV⁻¹s with Cov(ĉ) = (AᵀV⁻¹A)⁻¹; non-negativity is
//! enforced by taking the feasible subset of terms with the smallest χ²
//! (the NNLS solution), all 31 subsets being few.
//!
//! **V.** Overlapping estimates at neighbouring τ share data and are
//! strongly correlated, so a diagonal weighting overstates the information
//! (for white noise about twice). V is therefore computed from the model
//! itself: each second difference D_m(k) = x_{k+2m} − 2x_{k+m} + x_k is a
//! linear filter of the noise, and for Gaussian noise
//! Cov(D_m(k)², D_n(l)²) = 2·Cov(D_m(k), D_n(l))², so
//!
//! ```text
//! Cov(s_m, s_n) = 2 / (4 τ_m² τ_n² M_m M_n) · Σ_d C_mn(d)² · count(d)
//! ```
//!
//! with M the term counts, count(d) the number of index pairs at lag d and
//! C_mn(d) the cross-covariance of the filters: the taps (1, −2, 1) for
//! quantization (white phase), a ±1 box for white rate, a triangle for the
//! random walk (both exact for discrete data). Flicker has no finite filter;
//! its cross-correlation is approximated by the mean of the white-rate and
//! random-walk correlations (it lies between them in the power-law family),
//! scaled to its exact variance. The ramp is deterministic and adds none.
//! Σ_d is exact for spans below 2048 lags and a midpoint rule over 2048 lags
//! above (the kernels are piecewise polynomials of degree ≤ 3). The sums
//! depend only on (m, n, run lengths), so they are computed once and reused
//! for every sensor and iteration: V is a quadratic form in c. The fit
//! iterates: diagonal weights first, then three rounds with the model V.

use nalgebra::{DMatrix, DVector};

use super::allan::AllanSums;

/// The five noise terms, in the order of the coefficient vector c.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Term {
    Quantization,
    White,
    BiasInstability,
    RandomWalk,
    Ramp,
}

/// 2 ln2 / π: the Allan variance of flicker bias B is this times B².
pub const FLICKER_FACTOR: f64 = 2.0 * std::f64::consts::LN_2 / std::f64::consts::PI;

impl Term {
    pub const ALL: [Term; 5] = [
        Term::Quantization,
        Term::White,
        Term::BiasInstability,
        Term::RandomWalk,
        Term::Ramp,
    ];

    /// Key in JSON output.
    pub fn key(self) -> &'static str {
        match self {
            Term::Quantization => "quantization",
            Term::White => "white",
            Term::BiasInstability => "bias_instability",
            Term::RandomWalk => "random_walk",
            Term::Ramp => "ramp",
        }
    }

    /// Allan variance of this term per unit c (σ² = c·basis(τ)).
    pub fn basis(self, tau: f64) -> f64 {
        match self {
            Term::Quantization => 3.0 / (tau * tau),
            Term::White => 1.0 / tau,
            Term::BiasInstability => FLICKER_FACTOR,
            Term::RandomWalk => tau / 3.0,
            Term::Ramp => 0.5 * tau * tau,
        }
    }

    /// Frequency power-law exponent α used for the EDF where this term
    /// dominates (SP 1065 Table 5). A ramp is given the random-walk value,
    /// its nearest neighbour (no EDF exists for a deterministic drift).
    pub fn alpha(self) -> i32 {
        match self {
            Term::Quantization => 2,
            Term::White => 0,
            Term::BiasInstability => -1,
            Term::RandomWalk | Term::Ramp => -2,
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// One fitted coefficient: `value` ± 2·`sigma` is (at least) the 95 %
/// interval. `sigma` is half the larger half-width of the 95 % interval of
/// c = value² (ĉ ± 2σ_c, cut at 0) mapped through the square root; far from
/// zero it is σ_c/(2√ĉ), the delta method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficient {
    pub value: f64,
    pub sigma: f64,
    /// Whether the term is in the chosen (non-negative) model.
    pub fitted: bool,
}

impl Coefficient {
    /// From c = value² and its standard deviation σ_c: the 95 % interval
    /// of c, ĉ ± 2σ_c cut at 0, mapped through the square root (ĉ < 0, as
    /// after subtracting a known part, gives value 0).
    pub fn from_square(c: f64, sigma_c: f64, fitted: bool) -> Coefficient {
        let lo = (c - 2.0 * sigma_c).max(0.0).sqrt();
        let hi = (c + 2.0 * sigma_c).max(0.0).sqrt();
        let value = c.max(0.0).sqrt();
        Coefficient {
            value,
            sigma: 0.5 * (value - lo).max(hi - value),
            fitted,
        }
    }
}

/// The fit of one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseFit {
    /// Per term, in [`Term::ALL`] order.
    pub terms: [Coefficient; 5],
    /// Fitted c = (Q², N², B², K², R²) (0 for terms left out).
    pub c: [f64; 5],
    /// Standard deviation of each c (for a term left out: with it added).
    pub c_sigma: [f64; 5],
    /// GLS χ² of the final fit and its degrees of freedom.
    pub chi2: f64,
    pub dof: usize,
    /// The range of τ (s) the fit used.
    pub tau_min: f64,
    pub tau_max: f64,
}

impl NoiseFit {
    pub fn get(&self, t: Term) -> Coefficient {
        self.terms[t.index()]
    }

    /// Model Allan variance at τ.
    pub fn avar(&self, tau: f64) -> f64 {
        Term::ALL
            .iter()
            .map(|t| self.c[t.index()] * t.basis(tau))
            .sum()
    }

    /// The term with the largest share of the model at τ.
    pub fn dominant(&self, tau: f64) -> Term {
        Term::ALL
            .iter()
            .copied()
            .max_by(|a, b| {
                (self.c[a.index()] * a.basis(tau)).total_cmp(&(self.c[b.index()] * b.basis(tau)))
            })
            .unwrap_or(Term::White)
    }
}

// Components of the filter covariance: quantization (white phase), white
// rate, random walk, flicker (approximate).
const NC: usize = 4;

/// Precomputed filter moments for every pair of averaging factors:
/// `Cov(s_i, s_j) = Σ_ab w_a w_b · moments[i][j][a][b]`, with w the
/// component weights of `Kernels::weights`.
#[derive(Debug, Clone)]
pub struct Kernels {
    tau: Vec<f64>,
    tau0: f64,
    moments: Vec<Vec<[[f64; NC]; NC]>>,
}

type Piece = (i64, i64, f64, f64); // [lo, hi), value a + b·j

fn box_pieces(m: i64) -> [Piece; 2] {
    [(0, m, -1.0, 0.0), (m, 2 * m, 1.0, 0.0)]
}

fn triangle_pieces(m: i64) -> [Piece; 2] {
    [(0, m, 0.0, 1.0), (m, 2 * m, 2.0 * m as f64, -1.0)]
}

/// ∫ f(u)·g(u − d) du for piecewise-linear f, g with integer breakpoints
/// (in samples). For the box (white rate) this equals the discrete sum; for
/// the triangle it is the exact kernel of a continuous bias random walk
/// integrated over each sample, as real sensors and [`crate::sim::AxisNoise`]
/// do, so that σ²(τ) = K²τ/3 at every τ.
fn correlate(f: &[Piece], g: &[Piece], d: i64) -> f64 {
    let mut total = 0.0;
    for &(l1, h1, a1, b1) in f {
        for &(l2, h2, a2, b2) in g {
            let lo = l1.max(l2 + d);
            let hi = h1.min(h2 + d);
            if hi <= lo {
                continue;
            }
            let n = (hi - lo) as f64;
            // u = lo + v, v ∈ [0, n]
            let fa = a1 + b1 * lo as f64;
            let ga = a2 + b2 * (lo - d) as f64;
            total += fa * ga * n + (fa * b2 + ga * b1) * n * n / 2.0 + b1 * b2 * n * n * n / 3.0;
        }
    }
    total
}

impl Kernels {
    /// For the factors of `sums` with at least one term (same order as
    /// [`Kernels::valid`]).
    pub fn new(sums: &AllanSums) -> Kernels {
        let idx = Kernels::valid(sums);
        let tau0 = sums.tau0;
        let ms: Vec<i64> = idx.iter().map(|&j| sums.m[j] as i64).collect();
        let tau: Vec<f64> = ms.iter().map(|&m| m as f64 * tau0).collect();
        let terms: Vec<f64> = idx.iter().map(|&j| sums.terms[j] as f64).collect();
        let k = ms.len();
        let mut moments = vec![vec![[[0.0; NC]; NC]; k]; k];
        for i in 0..k {
            for j in i..k {
                let mm = pair_moments(ms[i], ms[j], &sums.runs);
                let scale = 2.0 / (4.0 * tau[i].powi(2) * tau[j].powi(2) * terms[i] * terms[j]);
                let mut out = [[0.0; NC]; NC];
                for a in 0..NC {
                    for b in 0..NC {
                        out[a][b] = mm[a][b] * scale;
                    }
                }
                moments[i][j] = out;
                moments[j][i] = out;
            }
        }
        Kernels { tau, tau0, moments }
    }

    /// Indices into `sums.m` that have data.
    pub fn valid(sums: &AllanSums) -> Vec<usize> {
        (0..sums.m.len()).filter(|&j| sums.terms[j] > 0).collect()
    }

    /// Component weights for coefficients c: quantization σ_x² = Q²; white
    /// increment variance N²τ0; random-walk step variance K²τ0 times τ0²
    /// (the increment is τ0·β); flicker Allan variance (2 ln2/π)B² times τ0²
    /// (its kernel is 2·m·n·ρ(d) in samples, Var D_m = 2τ_m²σ²).
    fn weights(&self, c: &[f64; 5]) -> [f64; NC] {
        let t2 = self.tau0 * self.tau0;
        [
            c[0],
            c[1] * self.tau0,
            c[3] * self.tau0 * t2,
            c[2] * FLICKER_FACTOR * t2,
        ]
    }

    /// Covariance matrix of the Allan variance estimates for model c.
    pub fn covariance(&self, c: &[f64; 5]) -> DMatrix<f64> {
        let w = self.weights(c);
        let k = self.tau.len();
        DMatrix::from_fn(k, k, |i, j| {
            let m = &self.moments[i][j];
            let mut s = 0.0;
            for a in 0..NC {
                for b in 0..NC {
                    s += w[a] * w[b] * m[a][b];
                }
            }
            s
        })
    }
}

/// Batch-means variance of the pooled estimate at factor `j`: with the
/// batches' estimates s_b (T_b terms each, [`AllanSums::batches`]),
/// Σ_b T_b² (s_b − s̄)² / (Σ_b T_b)² · B/(B − 1) over B batches. It measures
/// what the model covariance cannot know: noise that is not white at the
/// sample rate (band-limited vibration: phase noise correlated over many
/// samples) and runs of unequal noise (an axis horizontal in one rest and
/// vertical in the next). Between runs it also holds the differences of
/// their true levels, so it errs on the large side.
fn batch_variance(sums: &AllanSums, j: usize) -> Option<f64> {
    let tau = sums.m[j] as f64 * sums.tau0;
    let b = &sums.batches[j];
    if b.len() < MIN_BATCHES {
        return None;
    }
    let pooled = sums.sum[j] / (2.0 * tau * tau * sums.terms[j] as f64);
    let (mut acc, mut wsum) = (0.0, 0.0);
    for &(t, v) in b {
        let t = t as f64;
        acc += t * t * (v / (2.0 * tau * tau * t) - pooled).powi(2);
        wsum += t;
    }
    let n = b.len() as f64;
    Some(acc / (wsum * wsum) * n / (n - 1.0))
}

/// Fewest batches for the batch-means variance to be used (its relative
/// uncertainty is about √(2/(B − 1)), 53 % at 8).
const MIN_BATCHES: usize = 8;

/// Σ_d count(d)·K_a(d)·K_b(d) for the four component kernels of factors
/// (m, n) over runs of the given phase lengths, in sample units (the
/// physical scales are in [`Kernels::weights`]).
fn pair_moments(m: i64, n: i64, runs: &[usize]) -> [[f64; NC]; NC] {
    let (bm, bn) = (box_pieces(m), box_pieces(n));
    let (tm, tn) = (triangle_pieces(m), triangle_pieces(n));
    let box_norm = 2.0 * ((m * n) as f64).sqrt();
    let tri = |q: i64| 2.0 * (q as f64).powi(3) / 3.0;
    let tri_norm = (tri(m) * tri(n)).sqrt();
    let count = |d: i64| -> f64 {
        let mut c = 0i64;
        for &p in runs {
            let (mm, mn) = (p as i64 - 2 * m, p as i64 - 2 * n);
            if mm <= 0 || mn <= 0 {
                continue;
            }
            let lo = 0i64.max(-d);
            let hi = mm.min(mn - d);
            if hi > lo {
                c += hi - lo;
            }
        }
        c as f64
    };
    // Smooth kernels at lag d: white (box), random walk (triangle), flicker
    // (2·m·n·ρ with ρ the mean of the two normalised correlations).
    let smooth = |d: i64| -> [f64; 3] {
        let w = correlate(&bm, &bn, d);
        let r = correlate(&tm, &tn, d);
        let rho = 0.5 * (w / box_norm + r / tri_norm);
        [w, r, 2.0 * (m * n) as f64 * rho]
    };
    let mut out = [[0.0; NC]; NC];
    let (d_lo, d_hi) = (-2 * n + 1, 2 * m - 1);
    let span = d_hi - d_lo + 1;
    const POINTS: i64 = 2048;
    let mut add = |d: i64, weight: f64| {
        let c = count(d) * weight;
        if c == 0.0 {
            return;
        }
        let s = smooth(d);
        for a in 0..3 {
            for b in 0..3 {
                out[a + 1][b + 1] += c * s[a] * s[b];
            }
        }
    };
    if span <= POINTS {
        for d in d_lo..=d_hi {
            add(d, 1.0);
        }
    } else {
        let step = span as f64 / POINTS as f64;
        for i in 0..POINTS {
            let d = d_lo + ((i as f64 + 0.5) * step).floor() as i64;
            add(d, step);
        }
    }
    // Quantization: taps (0: 1, m: −2, 2m: 1) against (0: 1, n: −2, 2n: 1);
    // nonzero only at the lags p − q.
    let taps = |q: i64| [(0i64, 1.0), (q, -2.0), (2 * q, 1.0)];
    let mut lags: Vec<(i64, f64)> = Vec::new();
    for (p, wp) in taps(m) {
        for (q, wq) in taps(n) {
            let d = p - q;
            if let Some(e) = lags.iter_mut().find(|e| e.0 == d) {
                e.1 += wp * wq;
            } else {
                lags.push((d, wp * wq));
            }
        }
    }
    for (d, kq) in lags {
        let c = count(d);
        if c == 0.0 || kq == 0.0 {
            continue;
        }
        let s = smooth(d);
        out[0][0] += c * kq * kq;
        for a in 0..3 {
            out[0][a + 1] += c * kq * s[a];
            out[a + 1][0] += c * kq * s[a];
        }
    }
    out
}

/// Fits the five terms to the Allan variances of `sums` (see the module
/// doc). `None` when fewer than two τ have data.
///
/// Short-τ structure that no term models (the base vibration of a bench,
/// a sensor's own low-pass filter) would distort every coefficient, so the
/// fit is a goodness-of-fit test too: while χ² exceeds its expectation by
/// more than five standard deviations (χ² > ν + 5√(2ν), ν the degrees of
/// freedom) and more than five τ remain, the shortest τ is dropped and the
/// fit repeated. [`NoiseFit::tau_min`] says where the fitted range starts.
pub fn fit(sums: &AllanSums, kernels: &Kernels) -> Option<NoiseFit> {
    let idx = Kernels::valid(sums);
    let mut first = 0;
    loop {
        let f = fit_from(sums, kernels, &idx, first)?;
        let nu = f.dof as f64;
        if f.chi2 <= nu + 5.0 * (2.0 * nu).sqrt() || idx.len() - first <= 5 {
            return Some(f);
        }
        first += 1;
    }
}

fn fit_from(
    sums: &AllanSums,
    kernels: &Kernels,
    idx_all: &[usize],
    first: usize,
) -> Option<NoiseFit> {
    let idx = &idx_all[first..];
    if idx.len() < 2 {
        return None;
    }
    let avar = sums.avar();
    let s: Vec<f64> = idx.iter().map(|&j| avar[j]).collect();
    let tau: Vec<f64> = idx.iter().map(|&j| sums.m[j] as f64 * sums.tau0).collect();
    if s.iter().any(|v| !v.is_finite()) {
        return None;
    }
    // Start: diagonal, white-rate EDF, data-based variances.
    let diag: Vec<f64> = idx
        .iter()
        .zip(&s)
        .map(|(&j, &v)| 2.0 * v * v / sums.edf(j, 0).max(1.0))
        .collect();
    let mut v = DMatrix::from_diagonal(&DVector::from_vec(diag));
    let mut best = nnls(&tau, &s, &v)?;
    let k = idx.len();
    for _ in 0..3 {
        let full = kernels.covariance(&best.0);
        let mut model = full.view((first, first), (k, k)).into_owned();
        // Inflate to the batch-means variance where it is larger (keeping
        // the model's correlations).
        let scale: Vec<f64> = (0..k)
            .map(|i| {
                let var = model[(i, i)];
                batch_variance(sums, idx[i])
                    .filter(|e| var > 0.0 && *e > var)
                    .map_or(1.0, |e| (e / var).sqrt())
            })
            .collect();
        for i in 0..k {
            for j in 0..k {
                model[(i, j)] *= scale[i] * scale[j];
            }
        }
        // A model without noise (ramp only) keeps the previous weights.
        if model.diagonal().iter().all(|x| *x > 0.0) {
            v = model;
        }
        best = nnls(&tau, &s, &v)?;
    }
    let (c, chi2, subset, cov_full) = best;
    let mut terms = [Coefficient {
        value: 0.0,
        sigma: 0.0,
        fitted: false,
    }; 5];
    let mut c_sigma = [0.0; 5];
    for t in Term::ALL {
        let i = t.index();
        c_sigma[i] = cov_full[i].max(0.0).sqrt();
        terms[i] = Coefficient::from_square(c[i], c_sigma[i], subset & (1 << i) != 0);
    }
    Some(NoiseFit {
        terms,
        c,
        c_sigma,
        chi2,
        dof: s.len().saturating_sub(subset.count_ones() as usize),
        tau_min: tau[0],
        tau_max: tau[k - 1],
    })
}

/// (c, χ², subset mask, variance of each c_j: from the chosen subset for
/// its terms, from the subset plus j for the others).
type Solution = ([f64; 5], f64, u32, [f64; 5]);

fn nnls(tau: &[f64], s: &[f64], v: &DMatrix<f64>) -> Option<Solution> {
    let k = s.len();
    // Correlation scaling: V = D R D.
    let d: Vec<f64> = (0..k).map(|i| v[(i, i)].max(1e-300).sqrt()).collect();
    let mut r = DMatrix::from_fn(k, k, |i, j| v[(i, j)] / (d[i] * d[j]));
    for i in 0..k {
        r[(i, i)] += 1e-9;
    }
    let chol = r.cholesky()?;
    // Whitened data and design (columns scaled to unit norm).
    let ys = chol
        .l()
        .solve_lower_triangular(&DVector::from_fn(k, |i, _| s[i] / d[i]))?;
    let a_full = DMatrix::from_fn(k, 5, |i, j| Term::ALL[j].basis(tau[i]) / d[i]);
    let aw = chol.l().solve_lower_triangular(&a_full)?;
    let mut best: Option<([f64; 5], f64, u32)> = None;
    for mask in 1u32..32 {
        let Some((c, chi2, _)) = gls(&aw, &ys, mask) else {
            continue;
        };
        if c.iter().any(|x| *x < 0.0) {
            continue;
        }
        if best.as_ref().is_none_or(|b| chi2 < b.1) {
            best = Some((c, chi2, mask));
        }
    }
    let (c, chi2, mask) = best?;
    let mut var = [0.0; 5];
    let (_, _, cov) = gls(&aw, &ys, mask)?;
    for j in 0..5 {
        if mask & (1 << j) != 0 {
            var[j] = cov[j];
        } else if let Some((_, _, cov2)) = gls(&aw, &ys, mask | (1 << j)) {
            var[j] = cov2[j];
        } else {
            var[j] = f64::INFINITY;
        }
    }
    Some((c, chi2, mask, var))
}

/// GLS on whitened columns `mask`: (c, χ², diag Cov(c)).
fn gls(aw: &DMatrix<f64>, ys: &DVector<f64>, mask: u32) -> Option<([f64; 5], f64, [f64; 5])> {
    let cols: Vec<usize> = (0..5).filter(|j| mask & (1 << j) != 0).collect();
    if cols.len() > aw.nrows() {
        return None;
    }
    let k = aw.nrows();
    let norms: Vec<f64> = cols
        .iter()
        .map(|&j| aw.column(j).norm().max(1e-300))
        .collect();
    let a = DMatrix::from_fn(k, cols.len(), |i, c| aw[(i, cols[c])] / norms[c]);
    let ata = a.transpose() * &a;
    let chol = ata.clone().cholesky()?;
    let x = chol.solve(&(a.transpose() * ys));
    let resid = ys - &a * &x;
    let inv = chol.inverse();
    let mut c = [0.0; 5];
    let mut var = [0.0; 5];
    for (n, &j) in cols.iter().enumerate() {
        c[j] = x[n] / norms[n];
        var[j] = inv[(n, n)] / (norms[n] * norms[n]);
    }
    // A nearly collinear subset is not a fit.
    if var.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some((c, resid.norm_squared(), var))
}
