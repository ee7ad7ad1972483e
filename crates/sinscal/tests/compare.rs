//! The article's comparison (docs/comparison.md, §9), as a Monte Carlo: the telescopic
//! Kalman filter against the original algorithm over a sweep of τ.
//!
//! First the machinery: the information-form filter of the study gives the
//! structured filter's posterior on the same data, and a τ window of a long
//! run is exactly the experiment with that τ. Then the findings, on a
//! reduced plan (the default plan's 14 operations at 100 Hz with 100 s
//! alignments, 12 runs) with thresholds derived from the number of runs,
//! and bit-for-bit reproducibility whatever the number of threads. The
//! full-size comparison (default plan, 8 τ × 100 runs) is the ignored test
//! at the end and the source of docs/comparison.md.

use sinscal::calibration::{calibrate_once, model_noise, CalibrationOptions};
use sinscal::compare::{compare, Study, StudyConfig, StudyResult};
use sinscal::imu::{Param, UnitSpec, N_PARAMS};
use sinscal::nav::{run_plan, NavOptions};
use sinscal::original::{self, SlopeObserver};
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common::posterior_differences as differences;
use crate::common::reduced_default_plan as reduced_plan;

#[test]
fn information_form_gives_the_structured_filter_posterior() {
    let plan = reduced_plan(14).with_nav_time(60.0).unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let study = Study::prepare(StudyConfig::new(plan, unit.clone(), vec![60.0], 2, 1)).unwrap();
    let truth = sim::draw_truth(&study.timed, &unit, 11);
    let windows = study.run_windows(&truth, 11).unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let structured = sim::with_stream(&study.timed, &unit, &truth, 11, |s| {
        calibrate_once(&study.timed, &unit, &opts, s, None)
    })
    .unwrap();
    assert_eq!(structured.estimate.len(), windows.kf[0].estimate.len());
    let (de, ds) = differences(&structured, &windows.kf[0]);
    eprintln!("information form vs structured: estimates {de:.2e} σ, σ {ds:.2e}");
    // Two exact algorithms in double precision on a problem whose scaled
    // information spans ~1e7: agreement to ~1e-10 measured, 1e-8 asked.
    assert!(de < 1e-8 && ds < 1e-8, "{de} {ds}");
}

#[test]
fn a_window_of_a_long_run_is_the_short_experiment() {
    // One operation: its samples do not depend on what follows, so the
    // τ = 20 s window of a τ = 90 s run must be the τ = 20 s run.
    let plan = reduced_plan(1);
    let unit = UnitSpec::preset("nav").unwrap();
    let study = Study::prepare(StudyConfig::new(
        plan.clone(),
        unit.clone(),
        vec![90.0, 20.0],
        2,
        1,
    ))
    .unwrap();
    assert_eq!(study.windows.taus, vec![20.0, 90.0]);
    let truth = sim::draw_truth(&study.timed, &unit, 4);
    let long = study.run_windows(&truth, 4).unwrap();

    let short = sim::timed_plan(&plan.with_nav_time(20.0).unwrap());
    let opts = CalibrationOptions::for_unit(&unit);
    let kf = sim::with_stream(&short, &unit, &truth, 4, |s| {
        calibrate_once(&short, &unit, &opts, s, None)
    })
    .unwrap();
    let (de, ds) = differences(&kf, &long.kf[0]);
    eprintln!("window vs short run (filter): {de:.2e} σ, σ {ds:.2e}");
    assert!(de < 1e-8 && ds < 1e-8, "{de} {ds}");
    // And the longer window knows more.
    for i in 0..N_PARAMS {
        assert!(long.kf[1].sigma(i) <= long.kf[0].sigma(i) * (1.0 + 1e-9));
    }

    let mut obs = SlopeObserver::whole(&short, &unit, opts.alignment);
    sim::with_stream(&short, &unit, &truth, 4, |s| {
        run_plan(&short, s, NavOptions::default(), &mut obs)
    })
    .unwrap();
    let ops = obs.finish().unwrap();
    let fitted = &study.selection.fitted;
    assert!(!fitted.is_empty());
    let original = original::solve(
        &ops,
        0,
        fitted,
        &unit.prior_sigma,
        &model_noise(&short, &unit),
        short.gravity,
    )
    .unwrap();
    for p in fitted {
        let (a, b) = (
            original.estimate[p.index()],
            long.original[0].estimate[p.index()],
        );
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1e-30),
            "{}: {a} vs {b}",
            p.name()
        );
    }
}

/// χ²_N quantile by Wilson–Hilferty (relative error < 1% for N ≥ 10 in
/// the tails used here).
fn chi2_quantile(n: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * n);
    n * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The comparison's findings (docs/comparison.md), with Monte Carlo
/// tolerances from the number of runs N.
fn check_findings(r: &StudyResult) {
    let n = r.runs as f64;
    let last = r.taus.len() - 1;
    let s = &r.selection;
    // 1. The filter beats the original for every parameter both estimate,
    //    at every τ (the filter is the MMSE estimator of the same data; the
    //    errors of both come from the same realizations).
    for (w, tau) in r.taus.iter().enumerate() {
        for &p in &s.params {
            let row = r.row(w, p);
            let o = row.original_rms_rel.expect("estimated by the original");
            assert!(
                row.kf_rms_rel < o,
                "τ = {tau}: {}: filter {} ≥ original {o}",
                p.name(),
                row.kf_rms_rel
            );
        }
    }
    // 2. The filter does not get worse with τ. Its σ cannot grow (the data
    //    of a shorter window are part of a longer one's). Its squared errors
    //    at τ_b > τ_a, paired run by run (common random numbers): the mean
    //    difference d̄ of e_b² − e_a² must not exceed 4.5·s_d/√N, the
    //    one-sided 0.05% point of Student's t with N−1 ≥ 11 degrees of
    //    freedom (4.44 at 11, 3.4 at 99).
    for p in Param::BASE {
        let i = p.index();
        for b in 1..r.taus.len() {
            let (sa, sb) = (r.row(b - 1, p).kf_sigma_rel, r.row(b, p).kf_sigma_rel);
            assert!(sb <= sa * (1.0 + 1e-9), "{}: σ grows {sa} → {sb}", p.name());
            for a in 0..b {
                let d: Vec<f64> = r
                    .per_run
                    .iter()
                    .map(|run| {
                        let scale = r.prior_sigma[i];
                        (run.kf_error[b][i] / scale).powi(2) - (run.kf_error[a][i] / scale).powi(2)
                    })
                    .collect();
                let mean = d.iter().sum::<f64>() / n;
                let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                assert!(
                    mean <= 4.5 * sd / n.sqrt() + 1e-15,
                    "{}: filter error grows from τ = {} to {}: mean Δe² {mean:e}, sd {sd:e}",
                    p.name(),
                    r.taus[a],
                    r.taus[b]
                );
            }
        }
    }
    // 3. The original collapses: at the longest τ at least 5× its best.
    for &p in &s.params {
        let best = (0..r.taus.len())
            .map(|w| r.row(w, p).original_rms_rel.unwrap())
            .fold(f64::INFINITY, f64::min);
        let at_last = r.row(last, p).original_rms_rel.unwrap();
        assert!(
            at_last >= 5.0 * best,
            "{}: original {at_last} at τ = {}, best {best}",
            p.name(),
            r.taus[last]
        );
    }
    // 4. The filter's RMS error agrees with its σ: N·rms²/σ² ~ χ²_N if the
    //    filter is consistent; bounds at z = ±3.9 (two-sided 1e-4 each, so
    //    the 27 parameters pass together with ≥ 99.7% when consistent; the
    //    τ windows are strongly correlated and add little).
    let (lo, hi) = (
        (chi2_quantile(n, -3.9) / n).sqrt(),
        (chi2_quantile(n, 3.9) / n).sqrt(),
    );
    for (w, tau) in r.taus.iter().enumerate() {
        for p in Param::BASE {
            let row = r.row(w, p);
            let ratio = row.kf_rms_rel / row.kf_sigma_rel;
            assert!(
                ratio > lo && ratio < hi,
                "τ = {tau}: {}: filter RMS/σ = {ratio} outside [{lo}, {hi}] ({} runs)",
                p.name(),
                r.runs
            );
        }
    }
}

fn print_summary(r: &StudyResult) {
    for (w, tau) in r.taus.iter().enumerate() {
        let kf: Vec<String> = Param::BASE
            .iter()
            .map(|&p| format!("{:.2}", 100.0 * r.row(w, p).kf_rms_rel))
            .collect();
        let orig: Vec<String> = r
            .selection
            .params
            .iter()
            .map(|&p| format!("{:.2}", 100.0 * r.row(w, p).original_rms_rel.unwrap()))
            .collect();
        eprintln!("τ = {tau}: KF % {kf:?}\n           original % {orig:?}");
    }
}

#[test]
fn the_filter_beats_the_original_which_collapses_at_long_tau() {
    let plan = reduced_plan(14);
    let unit = UnitSpec::preset("nav").unwrap();
    let config = StudyConfig::new(plan, unit, vec![30.0, 120.0, 600.0, 3600.0], 12, 7);
    let r = compare(config, &|_| {}).unwrap();
    print_summary(&r);
    assert_eq!(r.selection.params.len(), 15);
    check_findings(&r);
}

#[test]
fn bit_for_bit_whatever_the_number_of_threads() {
    let plan = reduced_plan(14);
    let unit = UnitSpec::preset("nav").unwrap();
    let run = |threads: usize| {
        let config = StudyConfig::new(plan.clone(), unit.clone(), vec![30.0, 60.0], 3, 99);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| compare(config, &|_| {}))
            .unwrap()
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(one, three);
}

/// The full comparison: default plan, navigation-grade unit,
/// 8 τ × 100 runs (about 8 CPU-minutes at 400 Hz; 2 cores: see
/// docs/comparison.md for the timing).
#[test]
#[ignore = "full comparison of 8 τ × 100 runs, ~5–10 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored compare::full_comparison_on_the_default_plan"]
fn full_comparison_on_the_default_plan() {
    let unit = UnitSpec::preset("nav").unwrap();
    let config = StudyConfig::new(
        Plan::default_plan(),
        unit,
        vec![30.0, 60.0, 120.0, 300.0, 600.0, 1200.0, 2400.0, 3600.0],
        100,
        1,
    );
    let t0 = std::time::Instant::now();
    let r = compare(config, &|_| {}).unwrap();
    eprintln!("full comparison: {:.1} s", t0.elapsed().as_secs_f64());
    print_summary(&r);
    check_findings(&r);
}
