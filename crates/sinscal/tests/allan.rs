//! Allan deviation and noise fit against published reference values and
//! analytic curves (IEEE Std 952-1997 Annex C).

use crate::common;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use sinscal::io::{ImuSample, LogError};
use sinscal::noise::allan::{self, AllanSums};
use sinscal::noise::fit::{self, Kernels, Term};
use sinscal::noise::{analyse, NoiseError, NoiseOptions, Segment};
use sinscal::sim::AxisNoise;

/// The NBS-14 test suite as reprinted in NIST SP 1065 (W. J. Riley,
/// Handbook of Frequency Stability Analysis, 2008, §12.4, pp. 107–108) and
/// in Riley, "The Calculation of Time Domain Frequency Stability"
/// (wriley.com/paper1ht.htm). The values were taken from secondary copies
/// that cite those pages (the allantools test suite and others that agree
/// digit for digit), not from the PDF itself.
mod nbs14 {
    /// The 10-point data set: 9 fractional-frequency values.
    pub const FREQ_10: [f64; 9] = [
        892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0,
    ];
    /// Published overlapping Allan deviation, τ = 1 and 2 (τ0 = 1).
    pub const OADEV_10: [(usize, f64, f64); 2] = [(1, 91.22945, 0.5e-5), (2, 85.95287, 0.5e-5)];

    /// The 1000-point data set: n_{i+1} = 16807·n_i mod (2³¹ − 1),
    /// n_0 = 1 234 567 890, frequency n_i / (2³¹ − 1).
    pub fn freq_1000() -> Vec<f64> {
        let mut n = vec![0u64; 1000];
        n[0] = 1_234_567_890;
        for i in 0..999 {
            n[i + 1] = (16807 * n[i]) % 2_147_483_647;
        }
        // The first three values printed in the reference.
        assert_eq!(
            (n[1], n[2], n[3]),
            (395_529_916, 1_209_410_747, 633_705_974)
        );
        n.iter().map(|&v| v as f64 / 2_147_483_647.0).collect()
    }
    /// Published overlapping Allan deviation at τ = 1, 10, 100 (SP 1065
    /// Table 31), with half a unit of the last printed digit.
    pub const OADEV_1000: [(usize, f64, f64); 3] = [
        (1, 2.922319e-01, 0.5e-7),
        (10, 9.159953e-02, 0.5e-8),
        (100, 3.241343e-02, 0.5e-8),
    ];
}

#[test]
fn nbs14_overlapping_allan_deviation_matches_published_digits() {
    let x = allan::phase_from_rate(&nbs14::FREQ_10, 1.0);
    for (m, want, tol) in nbs14::OADEV_10 {
        let got = allan::oadev_phase(&x, 1.0, &[m])[0];
        assert!((got - want).abs() <= tol, "10-point τ={m}: {got} vs {want}");
    }
    let y = nbs14::freq_1000();
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    // The published mean, 0.4897745.
    assert!((mean - 0.4897745).abs() < 0.5e-7, "mean {mean}");
    let x = allan::phase_from_rate(&y, 1.0);
    for (m, want, tol) in nbs14::OADEV_1000 {
        let got = allan::oadev_phase(&x, 1.0, &[m])[0];
        assert!(
            (got - want).abs() <= tol,
            "1000-point τ={m}: {got} vs {want}"
        );
    }
}

const DT: f64 = 1.0 / 400.0;
const HOUR: usize = 3600 * 400;

fn normal(r: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(r)
}

/// Pooled sums of one phase run at octave factors.
fn sums_of(x: &[f64]) -> AllanSums {
    let m = allan::octave_factors(x.len(), 1, 4);
    let mut s = AllanSums::new(DT, m);
    s.add_run(x);
    s
}

fn phase_of(inc: &[f64]) -> Vec<f64> {
    let mut x = Vec::with_capacity(inc.len() + 1);
    let mut a = 0.0;
    x.push(0.0);
    for v in inc {
        a += v;
        x.push(a);
    }
    x
}

/// Fraction of τ at which the analytic Allan variance lies inside the 95 %
/// χ² interval (EDF of SP 1065 Table 5 for the process's noise type).
fn fraction_inside(s: &AllanSums, alpha: i32, analytic: impl Fn(f64) -> f64) -> (f64, String) {
    let avar = s.avar();
    let mut inside = 0;
    let mut log = String::new();
    for (j, &a_j) in avar.iter().enumerate() {
        let tau = s.m[j] as f64 * DT;
        let (lo, hi) = allan::variance_interval(a_j, s.edf(j, alpha), 0.95);
        let a = analytic(tau);
        let ok = lo <= a && a <= hi;
        inside += ok as usize;
        log += &format!(
            "τ {tau:.4}: {:.4e} [{:.4e}, {:.4e}] analytic {:.4e} {}\n",
            a_j.sqrt(),
            lo.sqrt(),
            hi.sqrt(),
            a.sqrt(),
            if ok { "" } else { "OUT" }
        );
    }
    (inside as f64 / s.m.len() as f64, log)
}

// Each pure process: ≥ 80 % of the 95 % intervals hold the analytic curve.
// With ~19 intervals the expected count outside is ~1; 4 or more outside
// means the estimator, the EDF or the generator is wrong (a factor 2 in τ
// or in the variance puts nearly all outside).
const MIN_INSIDE: f64 = 0.8;

#[test]
fn white_noise_allan_variance_is_n2_over_tau() {
    let n = 1e-3;
    let mut r = ChaCha8Rng::seed_from_u64(11);
    let inc: Vec<f64> = (0..HOUR).map(|_| n * DT.sqrt() * normal(&mut r)).collect();
    let s = sums_of(&phase_of(&inc));
    let (f, log) = fraction_inside(&s, 0, |tau| n * n / tau);
    assert!(f >= MIN_INSIDE, "{log}");
}

#[test]
fn rate_random_walk_allan_variance_is_k2_tau_over_3() {
    let k = 1e-5;
    let mut r = ChaCha8Rng::seed_from_u64(12);
    let mut gen = AxisNoise::new(0.0, k, 0.0, DT, &mut r);
    let inc: Vec<f64> = (0..HOUR).map(|_| gen.apply(0.0, &mut r)).collect();
    let s = sums_of(&phase_of(&inc));
    let (f, log) = fraction_inside(&s, -2, |tau| k * k * tau / 3.0);
    assert!(f >= MIN_INSIDE, "{log}");
}

#[test]
fn quantization_allan_variance_is_3q2_over_tau2() {
    // Pure white phase noise (the quantization model itself): uniform
    // accumulated-angle error of variance Q².
    let q = 1e-6;
    let step = 12f64.sqrt() * q;
    let mut r = ChaCha8Rng::seed_from_u64(13);
    let x: Vec<f64> = (0..=HOUR).map(|_| step * (r.gen::<f64>() - 0.5)).collect();
    let s = sums_of(&x);
    let (f, log) = fraction_inside(&s, 2, |tau| 3.0 * q * q / (tau * tau));
    assert!(f >= MIN_INSIDE, "{log}");
    // The simulator's quantizer on a dithered signal (white noise of σ = one
    // step per sample): white plus 3Q²/τ².
    let n = step / DT.sqrt();
    let mut gen = AxisNoise::new(0.0, 0.0, q, DT, &mut r);
    let inc: Vec<f64> = (0..HOUR)
        .map(|_| gen.apply(3e-5 * DT + step * normal(&mut r), &mut r))
        .collect();
    let s = sums_of(&phase_of(&inc));
    let (f, log) = fraction_inside(&s, 0, |tau| n * n / tau + 3.0 * q * q / (tau * tau));
    assert!(f >= MIN_INSIDE, "{log}");
}

#[test]
fn bias_instability_is_flat_at_0_664_b() {
    // Sum of Gauss–Markov terms (sim::AxisNoise): flat at √(2 ln2/π)·B in
    // its band; the ripple of the log-spaced sum is a few %, so 10 % here
    // on top of the CI (flicker EDF).
    let b = 1e-5;
    let mut r = ChaCha8Rng::seed_from_u64(14);
    let mut gen = AxisNoise::new(b, 0.0, 0.0, DT, &mut r);
    let inc: Vec<f64> = (0..HOUR).map(|_| gen.apply(0.0, &mut r)).collect();
    let s = sums_of(&phase_of(&inc));
    let avar = s.avar();
    let flat = fit::FLICKER_FACTOR * b * b;
    for (j, &a_j) in avar.iter().enumerate() {
        let tau = s.m[j] as f64 * DT;
        if !(4.0..=300.0).contains(&tau) {
            continue;
        }
        let (lo, hi) = allan::variance_interval(a_j, s.edf(j, -1), 0.95);
        assert!(
            lo.sqrt() <= 1.1 * flat.sqrt() && hi.sqrt() >= flat.sqrt() / 1.1,
            "τ {tau}: [{}, {}] vs {}",
            lo.sqrt(),
            hi.sqrt(),
            flat.sqrt()
        );
    }
}

/// The estimator variance from the filter covariance (fit::Kernels) gives
/// EDF = 2σ⁴/Var; the SP 1065 Table 5 expressions are independent
/// approximations of the same quantity (Howe, Allan & Barnes), within a
/// few % for these noise types at N ≫ m.
#[test]
fn kernel_covariance_reproduces_sp1065_edf() {
    let n_phase = 40_001usize;
    let m: Vec<usize> = vec![1, 2, 4, 8, 16, 32, 64, 128, 256, 1024];
    let mut s = AllanSums::new(1.0, m.clone());
    for (j, &mj) in m.iter().enumerate() {
        s.terms[j] = n_phase - 2 * mj;
        s.sum[j] = 1.0; // only the term counts matter for the covariance
    }
    s.runs.push(n_phase);
    let k = Kernels::new(&s);
    // (c vector, α, tolerance): white PM, white FM, RW FM.
    let cases: [([f64; 5], i32, f64); 3] = [
        ([1.0, 0.0, 0.0, 0.0, 0.0], 2, 0.05),
        ([0.0, 1.0, 0.0, 0.0, 0.0], 0, 0.05),
        ([0.0, 0.0, 0.0, 1.0, 0.0], -2, 0.15),
    ];
    for (c, alpha, tol) in cases {
        let v = k.covariance(&c);
        for (j, &mj) in m.iter().enumerate() {
            let tau = mj as f64;
            let avar: f64 = Term::ALL.iter().map(|t| c[t.index()] * t.basis(tau)).sum();
            let edf_kernel = 2.0 * avar * avar / v[(j, j)];
            let edf_table = allan::edf_oavar(n_phase as f64, tau, alpha);
            assert!(
                (edf_kernel / edf_table - 1.0).abs() < tol,
                "α {alpha} m {mj}: kernel {edf_kernel} table {edf_table}"
            );
        }
    }
}

/// One simulated hour of white + random walk + quantization, fitted.
/// Returns, per coefficient (Q, N, K), whether the truth lies in value ± 2σ.
fn coverage_run(seed: u64) -> [bool; 3] {
    // MEMS-like gyro: N = 0.3 °/√h; white and random walk cross at 100 s;
    // quantization step equal to the per-sample white σ (dithered).
    let n = 0.3f64.to_radians() / 60.0;
    let k = 3f64.sqrt() * n / 100.0;
    let sigma_w = n * DT.sqrt();
    let q = sigma_w / 12f64.sqrt();
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let mut gen = AxisNoise::new(0.0, k, q, DT, &mut r);
    let inc: Vec<f64> = (0..HOUR)
        .map(|_| gen.apply(7e-5 * DT + sigma_w * normal(&mut r), &mut r))
        .collect();
    let s = sums_of(&phase_of(&inc));
    let kern = Kernels::new(&s);
    let f = fit::fit(&s, &kern).expect("fit");
    let inside = |t: Term, truth: f64| {
        let c = f.get(t);
        (c.value - truth).abs() <= 2.0 * c.sigma
    };
    [
        inside(Term::Quantization, q),
        inside(Term::White, n),
        inside(Term::RandomWalk, k),
    ]
}

fn coverage(runs: u64) -> [usize; 3] {
    let mut count = [0usize; 3];
    for seed in 0..runs {
        let ok = coverage_run(1000 + seed);
        for i in 0..3 {
            count[i] += ok[i] as usize;
        }
    }
    count
}

/// CI version: 10 runs, each coefficient inside its interval in ≥ 8. If
/// the true coverage is 95 %, P(≤ 7 of 10) = 1.2 %; a 75 % interval passes
/// with probability 0.53, a 60 % one with 0.17.
#[test]
fn fitted_coefficients_cover_the_truth_10_runs() {
    let c = coverage(10);
    eprintln!("inside (Q, N, K) of 10: {c:?}");
    assert!(c.iter().all(|&k| k >= 8), "inside (Q, N, K) of 10: {c:?}");
}

/// The full check: ≥ 90 % of 50 seeded runs.
/// `cargo test --release -p sinscal --test tests -- --ignored allan::fitted_coefficients_cover_the_truth_coverage_50`
#[test]
#[ignore = "coverage over 50 simulated hours at 400 Hz, ~15 s: cargo test --release -p sinscal --test tests -- --ignored allan::fitted_coefficients_cover_the_truth_coverage_50"]
fn fitted_coefficients_cover_the_truth_coverage_50() {
    let c = coverage(50);
    eprintln!("inside (Q, N, K) of 50: {c:?}");
    assert!(c.iter().all(|&k| k >= 45), "inside (Q, N, K) of 50: {c:?}");
}

// ------------------------------------------------------------- bad input

fn static_samples(n: usize, dt: f64, f: f64) -> Vec<Result<ImuSample, LogError>> {
    let mut r = ChaCha8Rng::seed_from_u64(3);
    (1..=n)
        .map(|i| {
            Ok(ImuSample {
                t: i as f64 * dt,
                dt,
                dtheta: Vector3::new(1e-7 * normal(&mut r), 0.0, 7e-5 * dt),
                dv: Vector3::new(1e-5 * normal(&mut r), 0.0, f * dt),
            })
        })
        .collect()
}

#[test]
fn too_short_log_is_an_error() {
    let e = analyse(
        static_samples(100, DT, 9.81),
        "short.csv",
        None,
        &NoiseOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, NoiseError::TooShort { samples: 100, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("short.csv"), "{e}");
}

#[test]
fn wrong_units_are_an_error() {
    // Velocity increments in mm/s: |f| = 9810 "m/s²".
    let e = analyse(
        static_samples(5000, DT, 9810.0),
        "mm.csv",
        None,
        &NoiseOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, NoiseError::Units { .. }), "{e}");
}

#[test]
fn non_uniform_time_base_is_an_error() {
    let mut s = static_samples(5000, DT, 9.81);
    // A gap of 10 samples in a static log.
    s.drain(2000..2010);
    let e = analyse(s, "gap.csv", None, &NoiseOptions::default()).unwrap_err();
    match e {
        NoiseError::NonUniform { t, .. } => assert!((t - 2011.0 * DT).abs() < 1e-9),
        other => panic!("{other}"),
    }
}

#[test]
fn motion_in_a_segment_names_the_segment() {
    let mut s = static_samples(20_000, DT, 9.81);
    // A 1-s turn at 10 °/s in the middle.
    for x in s.iter_mut().skip(10_000).take(400).flatten() {
        x.dtheta.z += 10f64.to_radians() * DT;
    }
    let segs = [
        Segment {
            name: "first rest".into(),
            start: 0.0,
            end: 20.0,
        },
        Segment {
            name: "second rest".into(),
            start: 20.0,
            end: 50.0,
        },
    ];
    let e = analyse(s, "turn.csv", Some(&segs), &NoiseOptions::default()).unwrap_err();
    match &e {
        NoiseError::Motion { segment, axis, .. } => {
            assert_eq!(segment, "second rest");
            assert_eq!(*axis, 'z');
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("second rest"));
}

// ------------------------------------------- rests of a calibration log

const STATIC: &str = r#"name = "static"
[[operation]]
orientation = "E=+x N=+y U=+z"
align_s = 1200.0
nav_s = 1.0
turn = { axis = "U", angle_deg = 0.0 }
"#;

fn simulated_report(plan_text: &str, seed: u64, rests: bool) -> sinscal::noise::NoiseReport {
    use sinscal::{imu::UnitSpec, plan::Plan, sim};
    let plan = Plan::from_toml_str(plan_text, "test").unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, seed);
    let timed = sim::timed_plan(&plan);
    let segs = sinscal::noise::rest_segments(&timed, false);
    let opts = NoiseOptions {
        nominal_dt: Some(DT),
        margin_s: 0.5,
        ..NoiseOptions::default()
    };
    sim::with_stream(&plan, &unit, &truth, seed, |it| {
        analyse(it, "sim", rests.then_some(segs.as_slice()), &opts).unwrap()
    })
}

/// The rests of a calibration log (4 operations, 8 rest segments, 1710 s)
/// and a 1200-s static log of the same unit give the same white-noise
/// coefficient per sensor: |a − b| ≤ 3·√(σa² + σb²), the 99.7 % bound for
/// the difference of two independent estimates, so that all six sensors
/// pass together with 98 % (Šidák) when the intervals are right; bridging a
/// gap or a turn, or a wrong τ scale, misses by far more.
#[test]
fn plan_rests_and_static_log_agree_on_white_noise() {
    let cal = simulated_report(common::plans::FOUR_OPS, 21, true);
    let stat = simulated_report(STATIC, 22, false);
    assert_eq!(cal.segments.len(), 8);
    for (a, b) in cal.sensors.iter().zip(&stat.sensors) {
        let (wa, wb) = (
            a.fit.as_ref().unwrap().get(Term::White),
            b.fit.as_ref().unwrap().get(Term::White),
        );
        let tol = 3.0 * (wa.sigma.powi(2) + wb.sigma.powi(2)).sqrt();
        assert!(
            (wa.value - wb.value).abs() <= tol,
            "{}: rests {} ± {}, static {} ± {}",
            a.name,
            wa.value,
            wa.sigma,
            wb.value,
            wb.sigma
        );
    }
}

// ------------------------------ bench vibration against quantization

/// A 1200-s static log on a vibrating bench (σ_v = 1e-4 m/s, the default
/// bench, white velocity at 10 Hz knots, horizontal) of a unit with
/// accelerometer quantization Q = 3e-5 m/s. On the horizontal x and y
/// accelerometers the fitted white phase noise holds both: Q² + (2/3)σ_v²
/// (√ = 8.7e-5 m/s), far outside Q's interval; with the bench's σ_v removed
/// ([`quantization_without_vibration`]) Q comes back within 3σ on every
/// axis (99.7 % each), and the vertical z sees no vibration at all. The
/// unit fragment written with σ_v holds that Q, not the vibration.
#[test]
fn bench_vibration_is_kept_out_of_the_accelerometer_quantization() {
    use sinscal::noise::{horizontal_fraction, quantization_without_vibration, unit_fragment};
    use sinscal::{imu::UnitSpec, plan::Plan, sim};
    let q_true = 3e-5;
    let sigma_v = 1e-4;
    let plan = Plan::from_toml_str(STATIC, "test").unwrap();
    assert_eq!(plan.vibration_sigma, sigma_v);
    let mut unit = UnitSpec::preset("nav").unwrap();
    unit.noise_terms.accel_quantization = q_true;
    let truth = sim::draw_truth(&plan, &unit, 31);
    let opts = NoiseOptions {
        nominal_dt: Some(DT),
        ..NoiseOptions::default()
    };
    let report = sim::with_stream(&plan, &unit, &truth, 31, |it| {
        analyse(it, "sim", None, &opts).unwrap()
    });
    for axis in 0..3 {
        let h = horizontal_fraction(&report, axis);
        let want_h = if axis == 2 { 0.0 } else { 1.0 };
        assert!((h - want_h).abs() < 1e-6, "axis {axis}: h {h}");
        let raw = report.sensors[3 + axis]
            .fit
            .as_ref()
            .unwrap()
            .get(Term::Quantization);
        let q = quantization_without_vibration(&report, 3 + axis, sigma_v).unwrap();
        // The vertical axis has no vibration to dither its quantizer: on a
        // near-constant increment (g·dt) the rounding error is not quite
        // white, and its Allan variance departs from 3Q²/τ² by a few per
        // cent (seen: +2.3 % in Q), hence 5 % of slack there.
        let slack = if axis == 2 { 0.05 * q_true } else { 0.0 };
        assert!(
            (q.value - q_true).abs() <= 3.0 * q.sigma + slack,
            "accel axis {axis}: Q {} ± {} (raw {} ± {}), truth {q_true}",
            q.value,
            q.sigma,
            raw.value,
            raw.sigma
        );
        if axis < 2 {
            assert!(
                raw.value - q_true > 10.0 * raw.sigma,
                "axis {axis}: raw {} ± {}",
                raw.value,
                raw.sigma
            );
            // In Q²: the fitted range starts at τ = 0.16 s = 1.6 knot
            // intervals, where the vibration's exact Allan variance is
            // 0.979 of 2σ_v²/τ² (1.000 from 2 intervals on, by summing the
            // knot weights over the sample phases), hence 3 % of slack.
            let f = report.sensors[3 + axis].fit.as_ref().unwrap();
            let i = Term::Quantization.index();
            let vib = 2.0 / 3.0 * sigma_v * sigma_v;
            let expected = q_true * q_true + vib;
            assert!(
                (f.c[i] - expected).abs() <= 3.0 * f.c_sigma[i] + 0.03 * vib,
                "axis {axis}: raw Q² {} ± {}, expected {expected}",
                f.c[i],
                f.c_sigma[i]
            );
        }
    }
    let text = unit_fragment(&report, "sim", Some(sigma_v));
    let frag = UnitSpec::from_toml_str(&text, "fragment.toml").unwrap();
    let q = frag.noise_terms.accel_quantization;
    let worst = (3..6)
        .filter_map(|k| quantization_without_vibration(&report, k, sigma_v))
        .map(|c| c.sigma)
        .fold(0.0, f64::max);
    assert!(
        (q - q_true).abs() <= 3.0 * worst,
        "fragment Q {q}, truth {q_true}"
    );
    assert!(text.contains("vibration_sigma_m_s"), "{text}");
}

// --------------------------------------------- more bad input

/// Angle increments in degrees instead of rad: the Earth rate at rest
/// becomes 57 × too large, which is a warning (a gyro may sit on a slowly
/// turning table), not an error.
#[test]
fn gyro_increments_in_degrees_are_warned_about() {
    let s: Vec<_> = static_samples(5000, DT, 9.81)
        .into_iter()
        .map(|r| {
            r.map(|mut x| {
                x.dtheta *= 180.0 / std::f64::consts::PI;
                x
            })
        })
        .collect();
    let r = analyse(s, "deg.csv", None, &NoiseOptions::default()).unwrap();
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].contains("deg.csv") && r.warnings[0].contains("in rad"),
        "{}",
        r.warnings[0]
    );
}

/// Jitter: one time stamp 2 % late (no sample lost) breaks the uniform
/// time base the overlapping estimator assumes.
#[test]
fn time_stamp_jitter_is_an_error() {
    let mut s = static_samples(5000, DT, 9.81);
    if let Ok(x) = &mut s[3000] {
        x.t += 0.02 * DT;
    }
    let e = analyse(s, "jitter.csv", None, &NoiseOptions::default()).unwrap_err();
    match &e {
        NoiseError::NonUniform {
            interval_s,
            expected_s,
            ..
        } => {
            assert!((interval_s - 1.02 * DT).abs() < 1e-12, "{e}");
            assert!((expected_s - DT).abs() < 1e-15, "{e}");
        }
        other => panic!("{other}"),
    }
}

/// Rests that are all shorter than a few cluster times: the error names
/// the longest segment; segments that miss the log: a clear error too.
#[test]
fn short_or_missing_segments_are_errors_naming_them() {
    let segs = [
        Segment {
            name: "rest A".into(),
            start: 0.0,
            end: 0.2,
        },
        Segment {
            name: "rest B".into(),
            start: 1.0,
            end: 1.25,
        },
    ];
    let e = analyse(
        static_samples(5000, DT, 9.81),
        "short-rests.csv",
        Some(&segs),
        &NoiseOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, NoiseError::TooShort { .. }), "{e}");
    assert!(e.to_string().contains("rest B"), "{e}");
    let late = [Segment {
        name: "rest C".into(),
        start: 100.0,
        end: 200.0,
    }];
    let e = analyse(
        static_samples(5000, DT, 9.81),
        "late.csv",
        Some(&late),
        &NoiseOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, NoiseError::NoSegmentData { .. }), "{e}");
    assert!(e.to_string().contains("rest C"), "{e}");
}
