//! Overlapping Allan variance of phase data, its equivalent degrees of
//! freedom and χ² confidence intervals.
//!
//! Conventions (NIST SP 1065, W. J. Riley, *Handbook of Frequency Stability
//! Analysis*, 2008, §5.2.4): phase x_0 … x_{N−1} (here the accumulated
//! increments, rad or m/s) at spacing τ0, averaging factor m, τ = m·τ0:
//!
//! ```text
//! σ²(τ) = 1 / (2 τ² (N − 2m)) · Σ_{i=0}^{N−2m−1} (x_{i+2m} − 2 x_{i+m} + x_i)²
//! ```
//!
//! For an IMU the "frequency" is the rate (rad/s, m/s²) and σ(τ) is in the
//! rate's unit. The sum is O(N) for each τ; octave-spaced τ make the whole
//! curve O(N log N).

/// Sums of squared second differences of several independent phase runs
/// (segments), pooled per averaging factor: σ² = sum / (2 τ² terms).
#[derive(Debug, Clone, PartialEq)]
pub struct AllanSums {
    /// Sample interval τ0 (s).
    pub tau0: f64,
    /// Averaging factors m (τ = m·τ0), increasing.
    pub m: Vec<usize>,
    /// Σ (x_{i+2m} − 2x_{i+m} + x_i)² over all runs.
    pub sum: Vec<f64>,
    /// Number of terms in `sum` over all runs.
    pub terms: Vec<usize>,
    /// Phase points of each run (for EDF and covariance).
    pub runs: Vec<usize>,
    /// Per factor: (terms, sum) of each batch — contiguous blocks of a
    /// run's terms (see [`batch_count`]) — for the batch-means variance.
    pub batches: Vec<Vec<(usize, f64)>>,
}

/// Blocks a run's N − 2m terms are cut into for batch means: as many as
/// fit 32·m terms each (the squared second differences are correlated over
/// 2m lags), at most 16.
pub fn batch_count(n_phase: usize, m: usize) -> usize {
    if n_phase <= 2 * m {
        return 0;
    }
    ((n_phase - 2 * m) / (32 * m)).clamp(1, 16)
}

impl AllanSums {
    pub fn new(tau0: f64, m: Vec<usize>) -> Self {
        let k = m.len();
        AllanSums {
            tau0,
            m,
            sum: vec![0.0; k],
            terms: vec![0; k],
            runs: Vec::new(),
            batches: vec![Vec::new(); k],
        }
    }

    /// Adds one run of phase points (nothing for τ it is too short for).
    pub fn add_run(&mut self, x: &[f64]) {
        let blocks: Vec<Vec<f64>> = self
            .m
            .iter()
            .map(|&m| block_sums(x, m, batch_count(x.len(), m)))
            .collect();
        self.add_blocks(x.len(), &blocks);
    }

    /// Adds a run's precomputed block sums (from [`block_sums`] with
    /// [`batch_count`] blocks) per factor.
    pub fn add_blocks(&mut self, n_phase: usize, blocks: &[Vec<f64>]) {
        for (j, &m) in self.m.iter().enumerate() {
            let nb = blocks[j].len();
            if n_phase > 2 * m && nb > 0 {
                let terms = n_phase - 2 * m;
                self.sum[j] += blocks[j].iter().sum::<f64>();
                self.terms[j] += terms;
                for (b, &v) in blocks[j].iter().enumerate() {
                    let (lo, hi) = (b * terms / nb, (b + 1) * terms / nb);
                    self.batches[j].push((hi - lo, v));
                }
            }
        }
        self.runs.push(n_phase);
    }

    /// τ (s) of each factor.
    pub fn tau(&self) -> Vec<f64> {
        self.m.iter().map(|&m| m as f64 * self.tau0).collect()
    }

    /// Overlapping Allan variance per factor (NaN where no run is long enough).
    pub fn avar(&self) -> Vec<f64> {
        self.m
            .iter()
            .zip(self.sum.iter().zip(&self.terms))
            .map(|(&m, (&s, &n))| {
                let tau = m as f64 * self.tau0;
                if n == 0 {
                    f64::NAN
                } else {
                    s / (2.0 * tau * tau * n as f64)
                }
            })
            .collect()
    }

    /// Equivalent degrees of freedom of the pooled estimate at factor index
    /// `j` for power-law noise `alpha`. Runs are independent and pooled with
    /// weights w_r = their term counts, so by Satterthwaite's rule
    /// edf = (Σ w_r)² / Σ (w_r² / edf_r).
    pub fn edf(&self, j: usize, alpha: i32) -> f64 {
        pooled_edf(&self.runs, self.m[j], alpha)
    }
}

/// EDF of the overlapping Allan variance at factor `m` pooled over
/// independent runs of the given phase lengths (see [`AllanSums::edf`]).
pub fn pooled_edf(runs: &[usize], m: usize, alpha: i32) -> f64 {
    let (mut w_sum, mut den) = (0.0, 0.0);
    for &n in runs {
        if n > 2 * m {
            let w = (n - 2 * m) as f64;
            let e = edf_oavar(n as f64, m as f64, alpha);
            if e > 0.0 {
                w_sum += w;
                den += w * w / e;
            }
        }
    }
    if den > 0.0 {
        w_sum * w_sum / den
    } else {
        0.0
    }
}

/// Σ_{i} (x_{i+2m} − 2x_{i+m} + x_i)² over i = 0 … N−2m−1 (0 when N ≤ 2m).
///
/// Eight independent accumulators let the compiler vectorise the loop. On
/// an x86-64 CPU with AVX2 the same code runs compiled for AVX2 (four
/// lanes instead of SSE2's two): every lane does the same IEEE operations
/// in the same order (no fused multiply-add), so the result is the same
/// bit for bit; only the instruction count halves.
pub fn second_difference_sum(x: &[f64], m: usize) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { second_difference_sum_avx2(x, m) };
        }
    }
    second_difference_sum_body(x, m)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn second_difference_sum_avx2(x: &[f64], m: usize) -> f64 {
    second_difference_sum_body(x, m)
}

#[inline(always)]
fn second_difference_sum_body(x: &[f64], m: usize) -> f64 {
    if x.len() <= 2 * m || m == 0 {
        return 0.0;
    }
    let n = x.len() - 2 * m;
    let (a, b, c) = (&x[..n], &x[m..m + n], &x[2 * m..2 * m + n]);
    let mut acc = [0.0f64; 8];
    let chunks = n / 8;
    for k in 0..chunks {
        let i = 8 * k;
        let (a, b, c) = (&a[i..i + 8], &b[i..i + 8], &c[i..i + 8]);
        for l in 0..8 {
            let d = c[l] - 2.0 * b[l] + a[l];
            acc[l] += d * d;
        }
    }
    let mut total: f64 = acc.iter().sum();
    for i in 8 * chunks..n {
        let d = c[i] - 2.0 * b[i] + a[i];
        total += d * d;
    }
    total
}

/// [`second_difference_sum`] over `nb` contiguous blocks of the terms
/// (block b holds terms b·T/nb … (b+1)·T/nb − 1); they add up to the total.
pub fn block_sums(x: &[f64], m: usize, nb: usize) -> Vec<f64> {
    if x.len() <= 2 * m || nb == 0 {
        return Vec::new();
    }
    let terms = x.len() - 2 * m;
    (0..nb)
        .map(|b| {
            let (lo, hi) = (b * terms / nb, (b + 1) * terms / nb);
            second_difference_sum(&x[lo..hi + 2 * m], m)
        })
        .collect()
}

/// [`block_sums`] for every factor of `ms` at once, each with
/// [`batch_count`] blocks: the same numbers, one pass over the data.
///
/// The second differences of all factors are accumulated block by block of
/// k (4096 at a time), so the block x[k…] is read from memory once for all
/// factors and, for the smaller factors, x[k+m…] and x[k+2m…] are still in
/// cache from earlier blocks: the pass is bound by one stream of memory
/// instead of three per factor. The k range is split between threads.
pub fn all_block_sums(x: &[f64], ms: &[usize]) -> Vec<Vec<f64>> {
    use rayon::prelude::*;
    let n = x.len();
    let layout: Vec<(usize, usize)> = ms
        .iter()
        .map(|&m| (n.saturating_sub(2 * m), batch_count(n, m)))
        .collect();
    let max_terms = layout.iter().map(|l| l.0).max().unwrap_or(0);
    const BLOCK: usize = 4096;
    let parts = rayon::current_num_threads().max(1) * 4;
    let part_len = max_terms.div_ceil(parts).div_ceil(BLOCK).max(1) * BLOCK;
    let zero = || -> Vec<Vec<f64>> { layout.iter().map(|l| vec![0.0; l.1]).collect() };
    (0..max_terms.div_ceil(part_len))
        .into_par_iter()
        .map(|p| {
            let mut out = zero();
            let (start, end) = (p * part_len, ((p + 1) * part_len).min(max_terms));
            let mut k0 = start;
            while k0 < end {
                let k1 = (k0 + BLOCK).min(end);
                for (j, &m) in ms.iter().enumerate() {
                    let (terms, nb) = layout[j];
                    let hi = k1.min(terms);
                    let mut lo = k0;
                    while lo < hi {
                        // Batch b holds terms ⌊b·T/nb⌋ … ⌊(b+1)·T/nb⌋ − 1.
                        let mut b = (lo * nb / terms).min(nb - 1);
                        while b > 0 && b * terms / nb > lo {
                            b -= 1;
                        }
                        while (b + 1) * terms / nb <= lo {
                            b += 1;
                        }
                        let seg_hi = hi.min((b + 1) * terms / nb);
                        out[j][b] += second_difference_sum(&x[lo..seg_hi + 2 * m], m);
                        lo = seg_hi;
                    }
                }
                k0 = k1;
            }
            out
        })
        .reduce(zero, |mut a, b| {
            for (ra, rb) in a.iter_mut().zip(b) {
                for (va, vb) in ra.iter_mut().zip(rb) {
                    *va += vb;
                }
            }
            a
        })
}

/// Overlapping Allan deviation of phase data at the given factors
/// (τ = m·τ0); NaN where N ≤ 2m.
pub fn oadev_phase(x: &[f64], tau0: f64, m: &[usize]) -> Vec<f64> {
    let mut s = AllanSums::new(tau0, m.to_vec());
    s.add_run(x);
    s.avar().into_iter().map(f64::sqrt).collect()
}

/// Phase from rate ("frequency") data: x_0 = 0, x_{i+1} = x_i + y_i·τ0.
pub fn phase_from_rate(y: &[f64], tau0: f64) -> Vec<f64> {
    let mut x = Vec::with_capacity(y.len() + 1);
    let mut acc = 0.0;
    x.push(0.0);
    for v in y {
        acc += v * tau0;
        x.push(acc);
    }
    x
}

/// Octave-spaced averaging factors 1, 2, 4, … with at least `min_clusters`
/// non-overlapping clusters (N − 1 ≥ min_clusters·m) in a run of
/// `n_phase` points; `per_octave` > 1 adds log-spaced factors in between.
pub fn octave_factors(n_phase: usize, per_octave: usize, min_clusters: usize) -> Vec<usize> {
    let max_m = n_phase.saturating_sub(1) / min_clusters.max(2);
    let per = per_octave.max(1);
    let mut out: Vec<usize> = Vec::new();
    let mut k = 0u32;
    loop {
        let m = (2f64.powf(k as f64 / per as f64)).round() as usize;
        if m > max_m {
            break;
        }
        if out.last() != Some(&m) {
            out.push(m);
        }
        k += 1;
    }
    out
}

/// Equivalent degrees of freedom of the overlapping Allan variance, the
/// simple approximations of NIST SP 1065 (Riley 2008) Table 5 (from Howe,
/// Allan & Barnes 1981 and Stein 1985), N phase points, factor m, and the
/// frequency power-law exponent α (S_y ∝ f^α):
///
/// ```text
/// α = +2 white PM    (N+1)(N−2m) / (2(N−m))
/// α = +1 flicker PM  exp( √( ln((N−1)/2m) · ln((2m+1)(N−1)/4) ) )
/// α =  0 white FM    [3(N−1)/(2m) − 2(N−2)/N] · 4m²/(4m²+5)
/// α = −1 flicker FM  m = 1: 2(N−2)²/(2.3N − 4.9);  m ≥ 2: 5N²/(4m(N+3m))
/// α = −2 RW FM       (N−2)/m · ((N−1)² − 3m(N−1) + 4m²)/(N−3)²
/// ```
///
/// For an IMU: quantization is white PM, angle/velocity random walk white FM,
/// bias instability flicker FM, bias random walk RW FM. Returns 0 when the
/// formula does not apply (N ≤ 2m, or a negative value).
pub fn edf_oavar(n: f64, m: f64, alpha: i32) -> f64 {
    if n <= 2.0 * m + 0.5 {
        return 0.0;
    }
    let e = match alpha {
        2 => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        1 => {
            let a = ((n - 1.0) / (2.0 * m)).ln();
            let b = ((2.0 * m + 1.0) * (n - 1.0) / 4.0).ln();
            if a > 0.0 && b > 0.0 {
                (a * b).sqrt().exp()
            } else {
                0.0
            }
        }
        0 => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0)
        }
        -1 => {
            if m < 1.5 {
                2.0 * (n - 2.0) * (n - 2.0) / (2.3 * n - 4.9)
            } else {
                5.0 * n * n / (4.0 * m * (n + 3.0 * m))
            }
        }
        _ => {
            if n <= 3.0 {
                0.0
            } else {
                (n - 2.0) / m * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
                    / (n - 3.0).powi(2)
            }
        }
    };
    if e.is_finite() && e > 0.0 {
        e
    } else {
        0.0
    }
}

/// Two-sided confidence interval of a variance estimate s² with `edf`
/// degrees of freedom at `level` (e.g. 0.95): [edf·s²/χ²_{(1+p)/2},
/// edf·s²/χ²_{(1−p)/2}] (SP 1065 §5.3.2). Infinite upper end when edf = 0.
pub fn variance_interval(s2: f64, edf: f64, level: f64) -> (f64, f64) {
    if edf <= 0.0 || !s2.is_finite() {
        return (0.0, f64::INFINITY);
    }
    let hi_q = chi2_quantile((1.0 + level) / 2.0, edf);
    let lo_q = chi2_quantile((1.0 - level) / 2.0, edf);
    (edf * s2 / hi_q, edf * s2 / lo_q)
}

/// Quantile of the χ² distribution with ν degrees of freedom: the x with
/// P(ν/2, x/2) = p, by bisection on the regularized lower incomplete gamma.
pub fn chi2_quantile(p: f64, nu: f64) -> f64 {
    let a = 0.5 * nu;
    let (mut lo, mut hi) = (0.0f64, nu.max(1.0));
    while gamma_p(a, 0.5 * hi) < p {
        hi *= 2.0;
        if hi > 1e12 {
            break;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if gamma_p(a, 0.5 * mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Regularized lower incomplete gamma P(a, x): the power series
/// Σ xⁿ/(a(a+1)…(a+n)) for x < a + 1, else 1 − Q with Q from the Legendre
/// continued fraction evaluated by the modified Lentz method.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_pref = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..100_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * log_pref.exp()).min(1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - log_pref.exp() * h).max(0.0)
    }
}

/// ln Γ(a) for a > 0 (Lanczos approximation, g = 7, 9 terms; relative error
/// below 1e-15 for a > 0.5, reflection below).
pub fn ln_gamma(a: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let x = a - 1.0;
    let mut s = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        s += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_quantiles_match_tables() {
        // Standard χ² tables (e.g. Abramowitz & Stegun Table 26.8).
        let cases = [
            (0.975, 1.0, 5.023_886),
            (0.025, 1.0, 0.000_982_069),
            (0.95, 10.0, 18.307_04),
            (0.05, 10.0, 3.940_299),
            (0.5, 2.0, 1.386_294),
            (0.975, 100.0, 129.561_2),
        ];
        for (p, nu, want) in cases {
            let got = chi2_quantile(p, nu);
            assert!(
                ((got - want) / want).abs() < 2e-6,
                "p {p} nu {nu}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn ln_gamma_of_integers_is_log_factorial() {
        let mut f = 1.0f64;
        for n in 1..20 {
            assert!((ln_gamma(n as f64) - f.ln()).abs() < 1e-12 * f.ln().abs().max(1.0));
            f *= n as f64;
        }
        // Γ(1/2) = √π
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    #[test]
    fn fused_block_sums_equal_the_plain_ones() {
        let x: Vec<f64> = (0..100_003)
            .map(|i| ((i * 7919) % 10007) as f64 * 1e-3)
            .collect();
        let ms = [1, 2, 3, 64, 1000, 20_000];
        let fused = all_block_sums(&x, &ms);
        for (j, &m) in ms.iter().enumerate() {
            let plain = block_sums(&x, m, batch_count(x.len(), m));
            assert_eq!(fused[j].len(), plain.len());
            for (a, b) in fused[j].iter().zip(&plain) {
                assert!((a - b).abs() <= 1e-9 * b.abs(), "m {m}: {a} vs {b}");
            }
        }
    }

    /// The AVX2 build against the plain one; skipped with a notice on a CPU
    /// without AVX2, where both would be the plain build.
    #[test]
    fn vectorised_sum_is_the_plain_sum_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        if !avx2 {
            eprintln!("skipped: no AVX2 on this CPU, second_difference_sum is the plain sum");
            return;
        }
        let x: Vec<f64> = (0..10_007)
            .map(|i| ((i * 7919) % 10007) as f64 * 1e-3 + (i as f64).sqrt())
            .collect();
        for m in [1, 2, 5, 64, 2000] {
            let a = second_difference_sum(&x, m);
            let b = second_difference_sum_body(&x, m);
            assert_eq!(a.to_bits(), b.to_bits(), "m {m}: {a} vs {b}");
        }
    }

    #[test]
    fn octave_factors_respect_length() {
        assert_eq!(octave_factors(33, 1, 4), vec![1, 2, 4, 8]);
        assert_eq!(octave_factors(3, 1, 4), Vec::<usize>::new());
        let dense = octave_factors(1000, 4, 4);
        assert!(dense.windows(2).all(|w| w[0] < w[1]));
        assert!(*dense.last().unwrap() <= 249);
    }
}
