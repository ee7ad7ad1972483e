//! Experiment design (`sinscal::design`): information additivity against
//! the exact telescopic analysis, the search against brute force, the
//! accuracy targets of a design confirmed by `analyze` on the written plan
//! file and by Monte Carlo calibration, and the refusals.

use crate::common;
use nalgebra::DMatrix;
use rayon::prelude::*;

use sinscal::analysis::analyze;
use sinscal::calibration::CalibrationOptions;
use sinscal::design::{
    design, parse_group, Bench, BenchFile, Candidates, Design, DesignError, DesignOptions,
    Objective,
};
use sinscal::file_error::FileError;
use sinscal::imu::{Param, UnitSpec, N_PARAMS};
use sinscal::plan::Plan;
use sinscal::sim;

fn no_progress(_: sinscal::design::Stage, _: usize, _: usize) {}

fn options(unit: &UnitSpec, objective: Objective, exclude: &[&str]) -> DesignOptions {
    DesignOptions {
        objective,
        exclude: exclude.iter().map(|g| parse_group(g).unwrap()).collect(),
        seed: 1,
        calibration: CalibrationOptions::for_unit(unit),
        cap_vs_default: Some(1.08),
        restarts: 1,
    }
}

/// A bench with fixed alignment and rest times and one turn angle: few
/// candidates, so that a design takes about a second.
fn small_bench(up: &[&str], axes: &[&str], tilts: bool, align_s: f64, rest: (f64, f64)) -> Bench {
    let mut f = BenchFile::default();
    f.mounting.up = up.iter().map(|s| s.to_string()).collect();
    if !tilts {
        f.mounting.tilt_axes.clear();
    }
    f.axes.bench = axes.iter().map(|s| s.to_string()).collect();
    f.axes.angles_deg = vec![180.0];
    f.timing.align_min_s = align_s;
    f.timing.align_max_s = align_s;
    f.timing.rest_min_s = rest.0;
    f.timing.rest_max_s = rest.1;
    Bench::from_file(f, "test bench").unwrap()
}

/// Scaled (σ/prior) information of an analysis posterior: D P⁻¹ D.
fn scaled_info(a: &sinscal::analysis::Analysis) -> DMatrix<f64> {
    let p = &a.posterior.covariance;
    let s: Vec<f64> = a.rows.iter().map(|r| r.prior_sigma).collect();
    let ps = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)] / (s[i] * s[j]));
    ps.cholesky().unwrap().inverse()
}

/// The property the designer rests on: the information of a plan is the
/// prior's plus the sum of its operations' (each from a one-operation
/// analysis). Checked on the first four operations of the default plan
/// (three mountings, tilted and untilted, vertical and horizontal turns)
/// against the telescopic analysis of the four-operation plan; the
/// tolerance 1e-6 is round-off of the closed-form rest propagation
/// (analysis vs step-by-step Riccati agree to 3e-11) amplified by the
/// inversions, far below any design decision.
#[test]
fn information_adds_across_operations() {
    let unit = UnitSpec::preset("nav").unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let mut file = Plan::default_plan().to_file();
    file.operations = vec![
        file.operations[0].clone(),
        file.operations[4].clone(),
        file.operations[9].clone(),
        file.operations[13].clone(),
    ];
    for o in &mut file.operations {
        o.start_s = None;
    }
    let whole = analyze(
        &Plan::from_file(file.clone(), "four").unwrap(),
        &unit,
        &opts,
        None,
    )
    .unwrap();
    let n = whole.rows.len();
    let mut sum = DMatrix::<f64>::identity(n, n);
    for o in &file.operations {
        let mut f = file.clone();
        f.operations = vec![o.clone()];
        let one = analyze(&Plan::from_file(f, "one").unwrap(), &unit, &opts, None).unwrap();
        sum += scaled_info(&one) - DMatrix::<f64>::identity(n, n);
    }
    let p = sum.cholesky().unwrap().inverse();
    let mut worst: f64 = 0.0;
    for (i, r) in whole.rows.iter().enumerate() {
        let additive = p[(i, i)].sqrt() * r.prior_sigma;
        worst = worst.max((additive - r.posterior_sigma).abs() / r.posterior_sigma);
    }
    eprintln!("largest relative σ difference, additive vs whole plan: {worst:.2e}");
    assert!(worst < 1e-6, "{worst}");
}

fn worst_ratio(m: &DMatrix<f64>, included: &[usize]) -> f64 {
    let p = m.clone().cholesky().unwrap().inverse();
    included
        .iter()
        .map(|&i| p[(i, i)].sqrt())
        .fold(0.0, f64::max)
}

/// On a bench with 9 candidates and a budget for 4 operations, the
/// designer's plan is the best of all 495 multisets of 4 (brute force on
/// the information sum, computed here independently), and the designer's
/// own figure equals the exact analysis of its plan.
#[test]
fn search_finds_the_brute_force_optimum_on_a_small_bench() {
    let unit = UnitSpec::preset("nav").unwrap();
    let bench = small_bench(
        &["+z", "+x", "+y"],
        &["U", "E", "N"],
        false,
        120.0,
        (120.0, 120.0),
    );
    let mut opts = options(&unit, Objective::Worst, &["s_a"]);
    opts.cap_vs_default = None;
    let c = Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
    assert_eq!(c.candidates.len(), 9);
    let op_s = c.candidates[0].duration_s;
    let budget = 4.0 * op_s + 3.0 * bench.gap_s + 1.0;
    let d = design(&c, budget, &opts, &no_progress).unwrap();
    assert!(d.duration_s <= budget);
    assert!(d.additivity_error < 1e-6, "{}", d.additivity_error);
    // Designed operations have one turn each: the original algorithm (and
    // `compare`) takes a designed plan (docs/comparison.md, plans it refuses).
    assert!(d.plan.operations.iter().all(|o| o.steps.len() == 1));
    sinscal::original::check_plan(&d.plan).unwrap();
    let included = c.included(&opts.exclude);
    let n = c.prior_sigma.len();
    let mut best = f64::INFINITY;
    let k = c.candidates.len();
    for a in 0..k {
        for b in a..k {
            for e in b..k {
                for f in e..k {
                    let mut m = DMatrix::<f64>::identity(n, n);
                    for &i in &[a, b, e, f] {
                        m += &c.candidates[i].info;
                    }
                    best = best.min(worst_ratio(&m, &included));
                }
            }
        }
    }
    eprintln!(
        "designer {:.5}, brute force {:.5}, {} operations",
        d.objective_value,
        best,
        d.plan.operations.len()
    );
    assert!(d.objective_value <= best * (1.0 + 1e-6));
}

/// Checks a design's accuracy targets, by `analyze` on the plan file
/// as written and read back: worst σ/prior over the included parameters
/// ≤ 0.8 × the default plan's, none more than 10% worse than in the
/// default plan, within the budget. Returns the plan read back.
fn check_targets(d: &Design, c: &Candidates, unit: &UnitSpec, opts: &DesignOptions) -> Plan {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plan.toml");
    std::fs::write(&path, d.plan.to_toml()).unwrap();
    let plan = Plan::from_path(&path).unwrap();
    let a = analyze(&plan, unit, &opts.calibration, None).unwrap();
    let def = &c.default_analysis;
    let included = c.included(&opts.exclude);
    let worst = |rows: &[sinscal::analysis::AccuracyRow]| {
        included
            .iter()
            .map(|&i| rows[i].ratio())
            .fold(0.0, f64::max)
    };
    let (w, wd) = (worst(&a.rows), worst(&def.rows));
    eprintln!(
        "{}: {} ops, {:.0} s (budget {:.0} s): worst σ/prior {:.4} vs default {:.4} (ratio {:.3})",
        unit.name,
        plan.operations.len(),
        plan.end(),
        d.budget_s,
        w,
        wd,
        w / wd
    );
    assert!(plan.end() <= d.budget_s * (1.0 + 1e-12));
    assert!(w <= 0.8 * wd, "worst {w} vs default {wd}");
    for &i in &included {
        let r = a.rows[i].posterior_sigma / def.rows[i].posterior_sigma;
        assert!(
            r <= 1.10,
            "{}: {r:.3} × the default plan's σ",
            a.rows[i].name
        );
    }
    plan
}

/// CI version of the nav target, on the default bench with the alignment
/// fixed at 60 s and rests of 30…600 s (225 candidates instead of 2025).
#[test]
fn nav_design_beats_the_default_plan_small() {
    let unit = UnitSpec::preset("nav").unwrap();
    let mut f = BenchFile::default();
    f.axes.angles_deg = vec![180.0];
    f.timing.align_min_s = 60.0;
    f.timing.align_max_s = 60.0;
    let bench = Bench::from_file(f, "ci bench").unwrap();
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    let c = Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
    let d = design(&c, c.default_duration_s, &opts, &no_progress).unwrap();
    check_targets(&d, &c, &unit, &opts);
}

/// The design for `preset` over the default bench at its default duration
/// with the targets of [`check_targets`] checked: the unit and the plan.
fn default_bench_design(preset: &str) -> (UnitSpec, Plan) {
    let unit = UnitSpec::preset(preset).unwrap();
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    let c = Candidates::prepare(
        &Bench::default_bench(),
        &unit,
        &opts.calibration,
        &no_progress,
    )
    .unwrap();
    let d = design(&c, c.default_duration_s, &opts, &no_progress).unwrap();
    let plan = check_targets(&d, &c, &unit, &opts);
    (unit, plan)
}

/// The full nav target on the default bench (2025 candidates).
/// cargo test --release -p sinscal --test tests -- --ignored design::nav_design_beats_the_default_plan_full
#[test]
#[ignore = "design over the default bench's 2025 candidates, ~40 s on a loaded 2-core machine: cargo test --release -p sinscal --test tests -- --ignored design::nav_design_beats_the_default_plan_full"]
fn nav_design_beats_the_default_plan_full() {
    default_bench_design("nav");
}

/// The full MEMS target (bench-heading alignment, the preset's mode).
/// cargo test --release -p sinscal --test tests -- --ignored design::mems_design_beats_the_default_plan_full
#[test]
#[ignore = "design over the default bench's 2025 candidates, ~40 s on a loaded 2-core machine: cargo test --release -p sinscal --test tests -- --ignored design::mems_design_beats_the_default_plan_full"]
fn mems_design_beats_the_default_plan_full() {
    let (unit, _) = default_bench_design("mems");
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    assert_eq!(
        opts.calibration.alignment,
        sinscal::imu::AlignmentMode::BenchHeading
    );
}

/// Monte Carlo: `runs` calibrations of simulated logs of `plan` (truth
/// from the prior, noise on; iteration for MEMS as `calibrate` does it).
/// Returns per parameter the RMS of (estimate − truth) divided by the σ
/// that `analyze` predicts for the plan.
fn monte_carlo(plan: &Plan, unit: &UnitSpec, runs: u64, iterations: usize) -> Vec<f64> {
    let timed = sim::timed_plan(plan);
    let mut opts = CalibrationOptions::for_unit(unit);
    opts.max_iterations = iterations;
    let predicted = analyze(&timed, unit, &opts, None).unwrap();
    let errors: Vec<Vec<f64>> = (0..runs)
        .into_par_iter()
        .map(|k| {
            let seed = 7000 + k;
            let (_, truth, samples) = common::simulate_to_vec(&timed, unit, seed);
            let r = common::calibrate_samples(&timed, unit, &opts, &samples).unwrap();
            (0..N_PARAMS)
                .map(|i| r.posterior.estimate[i] - truth.params[i])
                .collect()
        })
        .collect();
    (0..N_PARAMS)
        .map(|i| {
            let ms = errors.iter().map(|e| e[i] * e[i]).sum::<f64>() / runs as f64;
            ms.sqrt() / predicted.rows[i].posterior_sigma
        })
        .collect()
}

/// With N runs, (RMS/σ)² ~ χ²(N)/N per parameter when σ is right; the
/// band is its 99.9% quantiles so that 27 parameters pass together by
/// chance with ≳97%. The pooled ratio is printed only: the 27 errors of one
/// run are correlated, so a χ²(27N) band for it would be too narrow.
fn check_mc(ratio: &[f64], runs: u64) {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let n = runs as f64;
    let chi = ChiSquared::new(n).unwrap();
    let (lo, hi) = (
        (chi.inverse_cdf(0.0005) / n).sqrt(),
        (chi.inverse_cdf(0.9995) / n).sqrt(),
    );
    for (i, &r) in ratio.iter().enumerate() {
        eprintln!(
            "{:12} RMS error / predicted σ {r:.3}",
            Param::BASE[i].name()
        );
        assert!(
            (lo..=hi).contains(&r),
            "{}: {r:.3} outside [{lo:.3}, {hi:.3}]",
            Param::BASE[i].name()
        );
    }
    let pooled = (ratio.iter().map(|r| r * r).sum::<f64>() / ratio.len() as f64).sqrt();
    eprintln!("pooled RMS error / predicted σ {pooled:.3} (per-parameter band [{lo:.3}, {hi:.3}])");
}

/// CI Monte Carlo: 6 calibrations of a small designed nav plan (budget
/// 2000 s on the CI bench).
#[test]
fn designed_plan_monte_carlo_matches_predicted_sigma_small() {
    let unit = UnitSpec::preset("nav").unwrap();
    let bench = small_bench(
        &["+z", "+x", "+y"],
        &["U", "E", "N"],
        true,
        60.0,
        (30.0, 300.0),
    );
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    let c = Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
    let mut o = opts.clone();
    o.cap_vs_default = None;
    let d = design(&c, 2000.0, &o, &no_progress).unwrap();
    let runs = 6;
    check_mc(&monte_carlo(&d.plan, &unit, runs, 1), runs);
}

/// Monte Carlo of the full nav design: 50 runs.
/// cargo test --release -p sinscal --test tests -- --ignored design::nav_designed_plan_monte_carlo_50
#[test]
#[ignore = "design and Monte Carlo of 50 calibrations, ~2 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored design::nav_designed_plan_monte_carlo_50"]
fn nav_designed_plan_monte_carlo_50() {
    let (unit, plan) = default_bench_design("nav");
    let runs = 50;
    check_mc(&monte_carlo(&plan, &unit, runs, 1), runs);
}

/// Monte Carlo of the full MEMS design: 50 runs, iterated calibration.
/// cargo test --release -p sinscal --test tests -- --ignored design::mems_designed_plan_monte_carlo_50
#[test]
#[ignore = "design and Monte Carlo of 50 iterated MEMS calibrations, ~5 min on 2 cores: cargo test --release -p sinscal --test tests -- --ignored design::mems_designed_plan_monte_carlo_50"]
fn mems_designed_plan_monte_carlo_50() {
    let (unit, plan) = default_bench_design("mems");
    let runs = 50;
    check_mc(&monte_carlo(&plan, &unit, runs, 5), runs);
}

#[test]
fn default_bench_file_is_todays_bench() {
    let empty = Bench::from_toml_str("", "empty").unwrap();
    assert_eq!(empty, Bench::default_bench());
    let plan = Plan::default_plan();
    assert_eq!(empty.gap_s, plan.gap_s);
    assert_eq!(empty.log.sample_rate_hz, plan.sample_rate_hz);
    // 3 up axes × (untilted + ±45° about E and N).
    assert_eq!(empty.mountings.len(), 15);
}

#[test]
fn budget_too_small_is_refused() {
    let unit = UnitSpec::preset("nav").unwrap();
    let bench = small_bench(
        &["+z", "+x", "+y"],
        &["U", "E", "N"],
        false,
        60.0,
        (30.0, 30.0),
    );
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    let c = Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
    // 60 s alignment + 6.3 s turn + 30 s rest.
    match design(&c, 90.0, &opts, &no_progress) {
        Err(DesignError::BudgetTooSmall { cheapest_s, .. }) => {
            assert!((cheapest_s - 96.3).abs() < 0.1, "{cheapest_s}")
        }
        other => panic!("expected BudgetTooSmall, got {other:?}"),
    }
}

/// One vertical axis and one mounting (z up): the z accelerometer always
/// reads +g, so its bias b_az and s_az·g enter identically; the designer
/// must say that no plan on this bench determines them.
#[test]
fn single_vertical_axis_bench_names_what_it_cannot_determine() {
    let unit = UnitSpec::preset("nav").unwrap();
    let bench = small_bench(&["+z"], &["U"], false, 60.0, (30.0, 120.0));
    let opts = options(&unit, Objective::Worst, &[]);
    let c = Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
    match design(&c, 6000.0, &opts, &no_progress) {
        Err(e @ DesignError::Undeterminable { .. }) => {
            let msg = e.to_string();
            eprintln!("{msg}");
            if let DesignError::Undeterminable { names, .. } = &e {
                assert!(names.iter().any(|n| n == "b_az"), "{msg}");
                assert!(names.iter().any(|n| n == "s_az"), "{msg}");
            }
        }
        other => panic!("expected Undeterminable, got {other:?}"),
    }
}

#[test]
fn contradictory_or_unsupported_limits_are_refused() {
    let field = |text: &str| match Bench::from_toml_str(text, "b.toml") {
        Err(DesignError::Bench(FileError::Field { field, message, .. })) => (field, message),
        other => panic!("expected a field error, got {other:?}"),
    };
    let (f, m) = field("[timing]\ngap_s = 60.0\nremount_s = 60.0\nalign_min_s = 600.0\nalign_max_s = 300.0\nrest_min_s = 30.0\nrest_max_s = 600.0\n");
    assert_eq!(f, "timing.align_min_s");
    assert!(m.contains("align_max_s"), "{m}");
    let (f, _) = field("[timing]\ngap_s = 60.0\nremount_s = 60.0\nalign_min_s = 60.0\nalign_max_s = 300.0\nrest_min_s = 700.0\nrest_max_s = 600.0\n");
    assert_eq!(f, "timing.rest_min_s");
    let (f, m) = field("[axes]\nbench = [\"U\"]\nbody = [\"z\"]\nmax_rate_deg_s = 30.0\nmax_accel_deg_s2 = 100.0\nangles_deg = [90.0]\n");
    assert_eq!(f, "axes.body");
    assert!(m.contains("plan file"), "{m}");
    let (f, _) = field("[mounting]\nup = [\"+z\"]\ntilt_axes = [\"N\"]\ntilt_max_deg = 30.0\ntilt_step_deg = 45.0\n");
    assert_eq!(f, "mounting.tilt_step_deg");
    let (f, _) = field("[axes]\nbench = []\nmax_rate_deg_s = 30.0\nmax_accel_deg_s2 = 100.0\nangles_deg = [90.0]\n");
    assert_eq!(f, "axes.bench");
    assert!(matches!(
        parse_group("s_x"),
        Err(DesignError::UnknownGroup { .. })
    ));
}

/// Same seed, same plan whatever the thread count (scores collected in
/// candidate order, reductions on a total order).
#[test]
fn same_plan_with_one_or_three_threads() {
    let unit = UnitSpec::preset("nav").unwrap();
    let bench = small_bench(
        &["+z", "+x", "+y"],
        &["U", "E", "N"],
        true,
        60.0,
        (30.0, 300.0),
    );
    let opts = options(&unit, Objective::Worst, &["s_a"]);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let c =
                    Candidates::prepare(&bench, &unit, &opts.calibration, &no_progress).unwrap();
                design(&c, 3000.0, &opts, &no_progress)
                    .unwrap()
                    .plan
                    .to_toml()
            })
    };
    assert_eq!(run(1), run(3));
}
