//! The sensor noise beyond white noise: bias instability, bias random walk
//! and quantization of one axis, applied increment by increment.

use rand_distr::{Distribution, StandardNormal};

/// Correlation times (s) of the Gauss–Markov processes whose sum stands for
/// flicker bias instability: 10^(j/2) s for j = 0…8, 1 s to 10⁴ s.
pub const BIAS_INSTABILITY_TAUS_S: [f64; 9] = [
    1.0,
    3.162_277_660_168_379_5,
    10.0,
    31.622_776_601_683_79,
    100.0,
    316.227_766_016_837_9,
    1000.0,
    3_162.277_660_168_379_5,
    10_000.0,
];

/// The noise terms of one sensor axis beyond white noise, applied to each
/// increment (which already holds the white noise) in time order.
///
/// - Bias instability B (flicker bias): a sum of first-order Gauss–Markov
///   biases with correlation times T_j spaced by r = √10
///   ([`BIAS_INSTABILITY_TAUS_S`]) and equal variances σ_j² = B²·ln r/π.
///   A sum of Lorentzians 2σ²T/(1 + (2πfT)²) with log-uniform T has the
///   two-sided density σ²/(2 f ln r); equating it with the flicker rate
///   density B²/(2πf) of IEEE Std 952-1997 Annex C gives σ_j. The Allan
///   deviation is then flat at √(2 ln2/π)·B ≈ 0.664 B for roughly
///   3 s ≲ τ ≲ 3000 s, falls towards white below and rises as a random walk
///   of the slowest term above (a few % ripple).
/// - Bias random walk K: a Brownian bias β(t), integrated exactly over each
///   interval (∫β = β₀·dt + K·dt^{3/2}·(w₁/2 + w₂/√12) for the Brownian
///   increment w₁ and the independent bridge part w₂), so σ²(τ) = K²τ/3 at
///   every τ.
/// - Quantization Q: the unit accumulates its increments and outputs the
///   differences of the accumulator rounded to the step q = √12·Q, so the
///   accumulated output carries a uniform error of variance q²/12 = Q²
///   (white phase noise, σ²(τ) = 3Q²/τ²).
///
/// The states do not evolve across the gaps between operations.
#[derive(Debug, Clone)]
pub struct AxisNoise {
    dt: f64,
    /// (φ = e^(−dt/T), driving σ, state) per Gauss–Markov bias.
    gauss_markov: Vec<(f64, f64, f64)>,
    random_walk: f64,
    walk_state: f64,
    step: f64,
    accumulated: f64,
    output: f64,
}

impl AxisNoise {
    /// SI coefficients (0 = off), the sample interval, and the random
    /// stream that draws the stationary initial biases.
    pub fn new<R: rand::Rng>(
        bias_instability: f64,
        random_walk: f64,
        quantization: f64,
        dt: f64,
        r: &mut R,
    ) -> Self {
        let mut gauss_markov = Vec::new();
        if bias_instability > 0.0 {
            let sigma = bias_instability * (10f64.sqrt().ln() / std::f64::consts::PI).sqrt();
            for &t in &BIAS_INSTABILITY_TAUS_S {
                let phi = (-dt / t).exp();
                let z: f64 = StandardNormal.sample(r);
                gauss_markov.push((phi, sigma * (1.0 - phi * phi).sqrt(), sigma * z));
            }
        }
        AxisNoise {
            dt,
            gauss_markov,
            random_walk,
            walk_state: 0.0,
            step: 12f64.sqrt() * quantization,
            accumulated: 0.0,
            output: 0.0,
        }
    }

    /// The output increment for one increment `inc` of the same axis.
    pub fn apply<R: rand::Rng>(&mut self, inc: f64, r: &mut R) -> f64 {
        let mut inc = inc;
        for (phi, drive, x) in &mut self.gauss_markov {
            inc += *x * self.dt;
            let w: f64 = StandardNormal.sample(r);
            *x = *phi * *x + *drive * w;
        }
        if self.random_walk > 0.0 {
            let (w1, w2): (f64, f64) = (StandardNormal.sample(r), StandardNormal.sample(r));
            let h = self.dt;
            inc += self.walk_state * h
                + self.random_walk * h * h.sqrt() * (0.5 * w1 + w2 / 12f64.sqrt());
            self.walk_state += self.random_walk * h.sqrt() * w1;
        }
        if self.step > 0.0 {
            self.accumulated += inc;
            let q = (self.accumulated / self.step).round() * self.step;
            inc = q - self.output;
            self.output = q;
        }
        inc
    }
}
