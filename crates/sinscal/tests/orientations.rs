//! Alignment and navigation in every orientation: the TRIAD
//! attitude is orthonormal by construction, so its conversion to the
//! navigator's quaternion must be exact to round-off whatever the
//! attitude, including the 180° ones (e.g. "E=-x N=+y U=-z") where an
//! iterative nearest-rotation fit started from the identity stalls.
//!
//! An error-free, noise-free unit at rest: the averaged increments are the
//! exact f and ω_ie in body axes, so the computed attitude equals the truth
//! to round-off and the velocity stays at the navigator's own error.
//! Tolerances: 1e-12 rad for the attitude (the round-off of a 200-sample
//! average and of the quaternion is ~1e-15; a stalled conversion leaves
//! ~1e-4 rad), 1e-6 m/s for the velocity after 10 s (the stalled case grows
//! 2.65e-3 m/s per second).

use nalgebra::Matrix3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sinscal::imu::{AlignmentMode, UnitSpec};
use sinscal::nav::NavOptions;
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common;
use crate::common::plans::{rest, Bench, Op};

/// The 24 axis-aligned attitudes as orientation strings "E=±a N=±b U=±c".
fn axis_aligned() -> Vec<String> {
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut out = Vec::new();
    for p in perms {
        for signs in 0..8u32 {
            let mut c = Matrix3::<f64>::zeros();
            let mut parts = Vec::new();
            for (row, &col) in p.iter().enumerate() {
                let neg = signs & (1 << row) != 0;
                c[(row, col)] = if neg { -1.0 } else { 1.0 };
                parts.push(format!(
                    "{}={}{}",
                    ["E", "N", "U"][row],
                    if neg { '-' } else { '+' },
                    ["x", "y", "z"][col]
                ));
            }
            if c.determinant() > 0.0 {
                out.push(parts.join(" "));
            }
        }
    }
    out
}

/// A plan of one operation per (orientation, tilt), no turns.
fn plan_of(cases: &[(String, Option<String>)], nav_s: f64) -> Plan {
    let ops: Vec<Op> = cases
        .iter()
        .map(|(orientation, tilt)| match tilt {
            Some(t) => rest(orientation).tilt(t),
            None => rest(orientation),
        })
        .collect();
    let bench = Bench::at(100.0).still().gap_align_nav_s(1.0, 2.0, nav_s);
    bench.plan("orientations", &ops)
}

/// Angle of the rotation between two attitudes, valid at every size
/// (the small-angle `attitude_error` is blind to a 180° error): for a
/// rotation by θ, ‖C − C_true‖_F = 2√2·sin(θ/2).
fn rotation_angle(c: &Matrix3<f64>, c_true: &Matrix3<f64>) -> f64 {
    let d = (c - c_true).norm() / (2.0 * std::f64::consts::SQRT_2);
    2.0 * d.min(1.0).asin()
}

/// Worst attitude error at navigation start and worst |V| per operation.
fn run(plan: &Plan, mode: AlignmentMode) -> (Vec<f64>, Vec<f64>) {
    let mut unit = UnitSpec::preset("ideal").unwrap();
    unit.noise = false;
    unit.alignment = mode;
    let (r, truth, samples) = common::simulate_to_vec(plan, &unit, 1);
    let opts = NavOptions {
        mode,
        ..NavOptions::default()
    };
    let out = common::navigate_with(&r.plan, &samples, opts);
    let n = r.plan.operations.len();
    let mut phi = vec![f64::NAN; n];
    let mut v = vec![0.0f64; n];
    for rec in &out.records {
        if rec.t_nav == 0.0 {
            let c_true = sim::true_attitude(&r.plan, &truth, rec.op, rec.t);
            let c = rec.attitude.to_rotation_matrix().into_inner();
            phi[rec.op] = rotation_angle(&c, &c_true);
        }
        v[rec.op] = v[rec.op].max(rec.v_e.hypot(rec.v_n));
    }
    (phi, v)
}

fn assert_all(label: &str, cases: &[(String, Option<String>)], phi: &[f64], v: &[f64]) {
    for (k, c) in cases.iter().enumerate() {
        assert!(
            phi[k] < 1e-12,
            "{label} {c:?}: attitude error {:.3e} rad",
            phi[k]
        );
        assert!(v[k] < 1e-6, "{label} {c:?}: |V| {:.3e} m/s", v[k]);
    }
    let worst_phi = phi.iter().cloned().fold(0.0, f64::max);
    let worst_v = v.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "{label}: {} operations, worst φ {worst_phi:.2e} rad, worst |V| {worst_v:.2e} m/s",
        cases.len()
    );
}

#[test]
fn every_axis_aligned_orientation_aligns_and_navigates() {
    let cases: Vec<(String, Option<String>)> =
        axis_aligned().into_iter().map(|o| (o, None)).collect();
    assert_eq!(cases.len(), 24);
    assert!(cases.iter().any(|c| c.0 == "E=-x N=+y U=-z"));
    let plan = plan_of(&cases, 10.0);
    for mode in [AlignmentMode::SelfAlign, AlignmentMode::BenchHeading] {
        let (phi, v) = run(&plan, mode);
        assert_all(&format!("{mode:?}"), &cases, &phi, &v);
    }
}

/// Random attitudes: an axis-aligned base and three successive tilts about
/// U, N, E (any rotation is reachable), half of them within 1° of the base
/// so that the neighbourhoods of the 180° attitudes are well sampled.
fn random_cases(n: usize, seed: u64) -> Vec<(String, Option<String>)> {
    let base = axis_aligned();
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let o = base[r.gen_range(0..base.len())].clone();
            let span = if i % 2 == 0 { 1.0 } else { 180.0 };
            let mut a = || r.gen_range(-span..span);
            let tilt = format!("U{:+.9} N{:+.9} E{:+.9}", a(), a(), a());
            (o, Some(tilt))
        })
        .collect()
}

#[test]
fn random_orientations_align_and_a_few_navigate() {
    // 1000 alignments (1 s of navigation each) and 10 navigated for 10 s.
    let cases = random_cases(1000, 9);
    let (phi, v) = run(&plan_of(&cases, 1.0), AlignmentMode::SelfAlign);
    assert_all("random, self-alignment", &cases, &phi, &v);
    let few = random_cases(10, 10);
    let (phi, v) = run(&plan_of(&few, 10.0), AlignmentMode::BenchHeading);
    assert_all("random, bench heading", &few, &phi, &v);
}
