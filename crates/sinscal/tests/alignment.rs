//! Alignment errors against the first-order formulas of docs/model.md §3.
//!
//! The TRIAD self-alignment (up = f̄/|f̄|, east ∝ ω̄×f̄, north = up×east) of a
//! unit with instrument errors leaves, to first order, with
//! Δf = C·(f̃ − f) and Δω = C·(ω̃ − ω) the nav-frame projections of the
//! instrument errors at rest:
//!
//! ```text
//! φ_E(0) = −Δf_N/g,   φ_N(0) = Δf_E/g,   φ_U(0) = tanL·Δf_E/g − Δω_E/(Ω cosL)
//! ```
//!
//! Derivation (checked here against the simulator + navigator): with
//! C̃ = (I − [φ×])C, the rows of C̃Cᵀ are the computed E, N, U axes written in
//! the true ENU frame. Row U of I − [φ×] is (φ_N, −φ_E, 1); the computed up is
//! C f̃/|f̃| = (Δf_E/g, Δf_N/g, 1) + O(Δ²), hence φ_N = Δf_E/g, φ_E = −Δf_N/g.
//! Row E is (1, φ_U, −φ_N); the computed east is ∝ ω̃×f̃ in nav components,
//! ω̃ = (Δω_E, Ω cosL + Δω_N, Ω sinL + Δω_U), f̃ = (Δf_E, Δf_N, g + Δf_U):
//! its N component over its E component is (Ω sinL Δf_E − g Δω_E)/(g Ω cosL),
//! which is φ_U.
//!
//! Δf and Δω are computed here analytically from the docs/model.md §2 error model
//! (written out again in this file, independently of `imu.rs`), at rest:
//! f_b = Cᵀ(0, 0, g), ω_b = Cᵀ(0, Ω cosL, Ω sinL), ω̇ = 0.

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use sinscal::imu::{AlignmentMode, Param, ParamVector, UnitSpec, N_PARAMS};
use sinscal::nav::{attitude_error, NavOptions};
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common;
use crate::common::plans::{rest, Bench};

/// Short plan: alignment 60 s, no turn, 1 s of navigation, in four
/// orientations (z up, x up, a generic tilt, y up with a heading offset),
/// so that every parameter reaches the horizontal or the east gyro somewhere.
fn plan() -> Plan {
    let bench = Bench::at(400.0).still().gap_align_nav_s(1.0, 60.0, 1.0);
    bench.plan(
        "alignment-check",
        &[
            rest("E=+x N=+y U=+z"),
            rest("E=+y N=+z U=+x"),
            rest("E=+x N=+y U=+z").tilt("N+45 E+30"),
            rest("E=+z N=+x U=+y").tilt("U+30 E-20"),
        ],
    )
}

fn p(v: &ParamVector, q: Param) -> f64 {
    v[q.index()]
}

/// Instrument errors (f̃ − f, ω̃ − ω) in body axes, from the docs/model.md §2 model
/// written out term by term, for a body at rest (ω̇ = 0).
fn body_errors_at_rest(
    v: &ParamVector,
    f: &Vector3<f64>,
    w: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    use Param::*;
    let df = Vector3::new(
        p(v, BAx) + p(v, SAx) * f.x + p(v, RhoXy) * w.x * w.y + p(v, RhoXz) * w.x * w.z,
        p(v, BAy)
            + p(v, SAy) * f.y
            + p(v, GammaAYx) * f.x
            + p(v, RhoYx) * w.y * w.x
            + p(v, RhoYz) * w.y * w.z,
        p(v, BAz)
            + p(v, SAz) * f.z
            + p(v, GammaAZx) * f.x
            + p(v, GammaAZy) * f.y
            + p(v, RhoZx) * w.z * w.x
            + p(v, RhoZy) * w.z * w.y,
    );
    let dw = Vector3::new(
        p(v, BGx) + p(v, SGx) * w.x + p(v, GammaGXy) * w.y + p(v, GammaGXz) * w.z,
        p(v, BGy) + p(v, SGy) * w.y + p(v, GammaGYx) * w.x + p(v, GammaGYz) * w.z,
        p(v, BGz) + p(v, SGz) * w.z + p(v, GammaGZx) * w.x + p(v, GammaGZy) * w.y,
    );
    (df, dw)
}

struct Case {
    /// Measured φ right after alignment (first navigation output).
    measured: Vector3<f64>,
    /// First-order prediction of docs/model.md §3.
    predicted: Vector3<f64>,
    /// The exact TRIAD of the analytic means, to all orders.
    exact: Vector3<f64>,
    /// Bound of the one second-order term that can approach 2 % by itself:
    /// the heading ψ = −Δω_E/(Ω cosL + Δω_N) differs from the first-order
    /// −Δω_E/(Ω cosL) by the relative amount Δω_N/(Ω cosL), up to
    /// 0.2/8.5 = 2.4 % for a gyro bias of 10σ = 0.2 °/h.
    heading_second_order: f64,
    /// Simulator check: |f̄ − (f + δf)| and |ω̄ − (ω + δω)|.
    sim_residual: (f64, f64),
}

/// Runs the plan with the given truth and returns one case per operation.
fn run(plan: &Plan, truth_p: ParamVector, mode: AlignmentMode) -> Vec<Case> {
    let mut unit = UnitSpec::preset("ideal").unwrap();
    unit.truth = Some(truth_p);
    unit.noise = false;
    unit.alignment = mode;
    let (run, truth, samples) = common::simulate_to_vec(plan, &unit, 7);
    assert_eq!(truth.params, truth_p);
    let opts = NavOptions {
        mode,
        ..NavOptions::default()
    };
    let out = common::navigate_with(&run.plan, &samples, opts);
    let site = run.plan.site;
    let g = run.plan.gravity;
    let (sin_l, cos_l) = site.lat_rad.sin_cos();
    let omega = sinscal::earth::WGS84_OMEGA;
    let w_ie = Vector3::new(0.0, omega * cos_l, omega * sin_l);
    assert_eq!(out.alignments.len(), run.plan.operations.len());
    (0..run.plan.operations.len())
        .map(|k| {
            let op = &run.plan.operations[k];
            let first = out
                .records
                .iter()
                .find(|r| r.op == k)
                .expect("each operation emits outputs");
            assert!((first.t - op.nav_start()).abs() < 1e-9);
            let c_true: Matrix3<f64> = sim::true_attitude(&run.plan, &truth, k, first.t);
            let c_nav = first.attitude.to_rotation_matrix().into_inner();
            let measured = attitude_error(&c_nav, &c_true);
            let f_b = c_true.transpose() * Vector3::new(0.0, 0.0, g);
            let w_b = c_true.transpose() * w_ie;
            let (df_b, dw_b) = body_errors_at_rest(&truth_p, &f_b, &w_b);
            let (df, dw) = (c_true * df_b, c_true * dw_b);
            let predicted = match mode {
                AlignmentMode::SelfAlign => Vector3::new(
                    -df.y / g,
                    df.x / g,
                    sin_l / cos_l * df.x / g - dw.x / (omega * cos_l),
                ),
                // Levelling plus the bench's known heading: the computed east
                // is N_nominal × up, whose N component is zero, so φ_U = 0 to
                // first order (the bench heading is exact here: noise off).
                AlignmentMode::BenchHeading => Vector3::new(-df.y / g, df.x / g, 0.0),
            };
            // Exact TRIAD in nav components: rows of C̃Cᵀ are the computed
            // E, N, U axes in the true ENU frame.
            let f_n = Vector3::new(0.0, 0.0, g) + df;
            let w_n = w_ie + dw;
            let up = f_n.normalize();
            let east = match mode {
                AlignmentMode::SelfAlign => w_n.cross(&f_n).normalize(),
                AlignmentMode::BenchHeading => Vector3::y().cross(&up).normalize(),
            };
            let north = up.cross(&east);
            let m = Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()]);
            let exact = attitude_error(&(m * c_true), &c_true);
            let heading_second_order = match mode {
                AlignmentMode::SelfAlign => predicted.z.abs() * dw.y.abs() / (omega * cos_l),
                AlignmentMode::BenchHeading => 0.0,
            };
            let a = &out.alignments[k];
            let sim_residual = (
                (a.f_mean - (f_b + df_b)).norm(),
                (a.w_mean - (w_b + dw_b)).norm(),
            );
            Case {
                measured,
                predicted,
                exact,
                heading_second_order,
                sim_residual,
            }
        })
        .collect()
}

/// Tolerance of the first-order formula: 2 % of |φ_pred| or 1e-7 rad,
/// whichever is larger, plus the bound of the heading's second-order term
/// (see [`Case::heading_second_order`]). The 2 % covers the other
/// second-order terms: ~|Δf|/g ≤ 1e-3 relative for the tilts; −atan(ψ)
/// against ψ, ψ²/3 ≈ 2e-4 for ψ ≤ 0.024 rad; the cross term ½ψ×φ_tilt of the
/// skew-part extraction, ≤ 0.6 % of φ_tilt in the all-together case (it is
/// the 7.6e-7 rad φ_E seen with b_ax alone = ½·1.0e-3·1.5e-3). 1e-7 rad is far
/// above the round-off of a 60 s average (~1e-15) and below every effect
/// tested except the proof-mass terms at rest (ρΩ² ~ 5e-10 m/s², φ ~ 5e-11).
fn tolerance(c: &Case) -> f64 {
    (0.02 * c.predicted.norm()).max(1e-7) + c.heading_second_order
}

fn check(label: &str, cases: &[Case], worst_rel: &mut f64, worst_exact: &mut f64) {
    for (k, c) in cases.iter().enumerate() {
        let err = (c.measured - c.predicted).norm();
        let tol = tolerance(c);
        if c.predicted.norm() > 1e-7 {
            *worst_rel = worst_rel.max(err / c.predicted.norm());
        }
        assert!(
            err <= tol,
            "{label}, op {k}: measured φ = {:?}, predicted {:?}, |diff| = {err:.3e} > {tol:.3e}",
            c.measured,
            c.predicted
        );
        // All orders: the exact TRIAD of the analytic means. What is left is
        // round-off of the 24 000-sample sums and of the quaternion round
        // trip, ~1e-13 rad; 1e-10 rad leaves a margin and is still 1e-7 of
        // the smallest second-order term checked above.
        let exact_err = (c.measured - c.exact).norm();
        *worst_exact = worst_exact.max(exact_err);
        assert!(
            exact_err < 1e-10,
            "{label}, op {k}: measured φ = {:?}, exact TRIAD {:?}, |diff| = {exact_err:.3e}",
            c.measured,
            c.exact
        );
        // The simulator's averages at rest are exact to round-off; a larger
        // residual would mean the simulator's error model is not docs/model.md §2.
        assert!(
            c.sim_residual.0 < 1e-9 && c.sim_residual.1 < 1e-13,
            "{label}, op {k}: simulated means differ from f + δf, ω + δω by {:?}",
            c.sim_residual
        );
    }
}

#[test]
fn each_parameter_alone_at_ten_sigma() {
    let plan = plan();
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let mut worst_rel: f64 = 0.0;
    let mut worst_exact: f64 = 0.0;
    let mut nonzero = 0;
    for q in Param::BASE {
        let mut truth = ParamVector::zeros();
        truth[q.index()] = 10.0 * sigma[q.index()];
        let cases = run(&plan, truth, AlignmentMode::SelfAlign);
        for c in &cases {
            if c.predicted.norm() > 1e-7 {
                nonzero += 1;
            }
            eprintln!(
                "{:>11}: φ meas {:+.4e} {:+.4e} {:+.4e}  pred {:+.4e} {:+.4e} {:+.4e}",
                q.name(),
                c.measured.x,
                c.measured.y,
                c.measured.z,
                c.predicted.x,
                c.predicted.y,
                c.predicted.z
            );
        }
        check(q.name(), &cases, &mut worst_rel, &mut worst_exact);
    }
    eprintln!("worst relative error over single parameters: {worst_rel:.3e}; worst |φ − exact TRIAD| {worst_exact:.3e} rad");
    // Guard against a vacuous pass: the 21 parameters other than the six
    // proof-mass offsets each produce a φ above 1e-7 rad in at least one of the
    // four orientations (most in all four).
    assert!(nonzero >= 21 * 2, "only {nonzero} nonzero cases");
}

fn draw(seed: u64, factor: f64) -> ParamVector {
    let sigma = UnitSpec::preset("nav").unwrap().prior_sigma;
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    ParamVector::from_fn(|i, _| {
        // The 27 only (the extended terms follow and stay zero), one draw
        // each in parameter order, whatever the term set.
        if i >= 27 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut r);
        factor * sigma[i] * z
    })
}

#[test]
fn all_parameters_together() {
    let plan = plan();
    let mut worst_rel: f64 = 0.0;
    let mut worst_exact: f64 = 0.0;
    for seed in [1u64, 2, 3] {
        let truth = draw(seed, 3.0);
        // The 27: the extended terms have no prior σ in the nav preset.
        assert!(truth.iter().skip(N_PARAMS).all(|v| *v == 0.0));
        let cases = run(&plan, truth, AlignmentMode::SelfAlign);
        check(
            &format!("all 27, seed {seed}"),
            &cases,
            &mut worst_rel,
            &mut worst_exact,
        );
        for c in &cases {
            assert!(c.predicted.norm() > 1e-4, "drawn errors too small to test");
        }
    }
    eprintln!("worst relative error, all 27 together: {worst_rel:.3e}; worst |φ − exact TRIAD| {worst_exact:.3e} rad");
}

#[test]
fn bench_heading_mode_levels_and_keeps_heading() {
    let plan = plan();
    let mut worst_rel: f64 = 0.0;
    let mut worst_exact: f64 = 0.0;
    let truth = draw(11, 3.0);
    let cases = run(&plan, truth, AlignmentMode::BenchHeading);
    check("bench heading", &cases, &mut worst_rel, &mut worst_exact);
    for c in &cases {
        // Heading from the bench: the gyro errors do not reach φ_U. The
        // residual is second order, (Δf/g)² ~ 1e-6 rad at most.
        assert!(c.measured.z.abs() < 1e-6, "φ_U = {}", c.measured.z);
    }
    eprintln!("worst relative error, bench heading: {worst_rel:.3e}; worst |φ − exact TRIAD| {worst_exact:.3e} rad");
}
