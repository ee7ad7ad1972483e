//! `calibration::Compensator` and the gyro noise in the size effect: the ω̇ terms
//! ρ·Δω of the proof-mass offsets, taken from differences of measured
//! rates, would put ρ̂·(n_k − n_{k−1}) of the gyro sample noise into every
//! compensated accelerometer increment. With the plan's nominal ω̇
//! (`with_plan`) none of it is there, with the tracked rate (no plan) it is
//! reduced to 0.106 at 400 Hz, and a noise-free log is compensated exactly
//! either way.
//!
//! The truth is the simulator's: the same plan, seed and noise sequence
//! with an error-free unit gives the increments compensation must restore;
//! the same unit without proof-mass offsets gives the accelerometer noise
//! alone (the noise streams depend on the seed only, checked below).

use crate::common;
use crate::common::plans::{turn, Bench};

use nalgebra::{Matrix3, Vector3};
use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, Param, ParamVector, UnitSpec};
use sinscal::io::ImuSample;
use sinscal::plan::Plan;
use sinscal::sim;

/// 400 Hz, two operations turning about Up and about East (tilted), no base
/// vibration (the accelerometer noise is then the VRW alone).
fn plan() -> Plan {
    let bench = Bench::at(400.0).still().gap_align_nav_s(2.0, 10.0, 20.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0),
        turn("E=+y N=+z U=+x", "E", 90.0).tilt("N+30"),
    ];
    sim::timed_plan(&bench.plan("size-effect-noise", &ops))
}

/// MEMS-grade errors drawn from the prior, the six proof-mass offsets at
/// ±1 cm (the MEMS prior σ).
fn errors(plan: &Plan) -> ParamVector {
    let unit = UnitSpec::preset("mems").unwrap();
    let mut p = sim::draw_truth(plan, &unit, 8).params;
    for (k, i) in (Param::RhoXy.index()..=Param::RhoZy.index()).enumerate() {
        p[i] = if k % 2 == 0 { 0.01 } else { -0.01 };
    }
    p
}

fn without_rho(p: &ParamVector) -> ParamVector {
    let mut q = *p;
    for i in Param::RhoXy.index()..=Param::RhoZy.index() {
        q[i] = 0.0;
    }
    q
}

/// The log of a MEMS unit with errors `p` (`noise` on or off), the plan's
/// turns exactly as planned (no bench heading error, so that the nominal
/// motion is the true one).
fn log(plan: &Plan, p: &ParamVector, noise: bool, seed: u64) -> Vec<ImuSample> {
    let mut unit = UnitSpec::preset("mems").unwrap();
    unit.truth = Some(*p);
    unit.noise = noise;
    let mut truth = sim::draw_truth(plan, &unit, seed);
    truth.heading_errors.iter_mut().for_each(|h| *h = 0.0);
    common::simulate_truth_to_vec(plan, &unit, &truth, seed).1
}

fn compensate(c: Compensator, log: &[ImuSample]) -> Vec<ImuSample> {
    let mut c = c;
    log.iter().map(|s| c.apply(s)).collect()
}

/// The naive compensation, for comparison: Δω from the difference of the
/// compensated mean rates of consecutive samples, written out here for the
/// 27 parameters.
fn compensate_with_rate_differences(p: &ParamVector, log: &[ImuSample]) -> Vec<ImuSample> {
    let e = InstrumentErrors::new(*p);
    let inv = |m: Matrix3<f64>| (Matrix3::identity() + m).try_inverse().unwrap();
    let (mg, ma) = (inv(e.gyro_matrix()), inv(e.accel_matrix()));
    let r = e.rho();
    let arms = [
        Vector3::new(0.0, r[0], r[1]),
        Vector3::new(r[2], 0.0, r[3]),
        Vector3::new(r[4], r[5], 0.0),
    ];
    let mut prev: Option<Vector3<f64>> = None;
    log.iter()
        .map(|s| {
            let dtheta = mg * (s.dtheta - e.gyro_bias() * s.dt);
            let w = dtheta / s.dt;
            let dw = w - prev.unwrap_or(w);
            prev = Some(w);
            let size = Vector3::from_fn(|i, _| {
                (dw.cross(&arms[i]) + w.cross(&w.cross(&arms[i])) * s.dt)[i]
            });
            ImuSample {
                t: s.t,
                dt: s.dt,
                dtheta,
                dv: ma * (s.dv - e.accel_bias() * s.dt - size),
            }
        })
        .collect()
}

/// Which samples lie inside an operation, and which of those at rest (more
/// than 1 s from any turn).
fn masks(plan: &Plan, log: &[ImuSample]) -> (Vec<bool>, Vec<bool>) {
    let inside = |t: f64| plan.operations.iter().any(|o| t > o.start && t <= o.end());
    let turning = |t: f64| {
        plan.operations
            .iter()
            .flat_map(|o| o.turns())
            .any(|(a, b)| t > a - 1.0 && t < b + 1.0)
    };
    (
        log.iter().map(|s| inside(s.t)).collect(),
        log.iter().map(|s| inside(s.t) && !turning(s.t)).collect(),
    )
}

/// Per axis, the RMS (m/s per sample) of the difference of two compensated
/// logs' accelerometer increments over the samples of `mask`.
fn rms_dv(a: &[ImuSample], b: &[ImuSample], mask: &[bool]) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut n = 0.0;
    for ((x, y), m) in a.iter().zip(b).zip(mask) {
        if *m {
            let d = x.dv - y.dv;
            sum += d.component_mul(&d);
            n += 1.0;
        }
    }
    (sum / n).map(f64::sqrt)
}

#[test]
fn the_size_effect_adds_no_gyro_noise_to_the_accelerometers() {
    let plan = plan();
    let p = errors(&plan);
    let p0 = without_rho(&p);
    let seed = 31;
    let ideal = log(&plan, &ParamVector::zeros(), false, seed);
    let raw = log(&plan, &p, true, seed);
    let raw0 = log(&plan, &p0, true, seed);
    assert_eq!(raw.len(), ideal.len());
    // The same noise sequence: ρ does not act on the gyros.
    assert!(raw.iter().zip(&raw0).all(|(a, b)| a.dtheta == b.dtheta));
    let (inside, rest) = masks(&plan, &raw);

    // The accelerometer noise alone: the unit without proof-mass offsets,
    // compensated, against the truth.
    let noise_only = compensate(
        Compensator::new(InstrumentErrors::new(p0)).with_plan(&plan),
        &raw0,
    );
    let vrw = rms_dv(&noise_only, &ideal, &inside);
    let unit = UnitSpec::preset("mems").unwrap();
    let dt = 1.0 / plan.sample_rate_hz;
    println!(
        "accelerometer noise alone: {:.3e} {:.3e} {:.3e} m/s per sample (VRW·√dt = {:.3e})",
        vrw.x,
        vrw.y,
        vrw.z,
        unit.vrw * dt.sqrt()
    );

    // What each compensation of the offsets adds to it, per axis: the RMS
    // of its output minus the noise-only output.
    let with_plan = compensate(
        Compensator::new(InstrumentErrors::new(p)).with_plan(&plan),
        &raw,
    );
    let tracked = compensate(Compensator::new(InstrumentErrors::new(p)), &raw);
    let diffs = compensate_with_rate_differences(&p, &raw);
    let added_plan = rms_dv(&with_plan, &noise_only, &inside);
    let added_diffs = rms_dv(&diffs, &noise_only, &inside);
    let added_tracked_rest = rms_dv(&tracked, &noise_only, &rest);
    let added_diffs_rest = rms_dv(&diffs, &noise_only, &rest);
    // The rate differences add ρ·(n_k − n_{k−1}) through the two offsets of
    // each accelerometer: √2·σ_n·|ρ_i| with σ_n = ARW/√dt.
    let sigma_n = unit.arw / dt.sqrt();
    let predicted = std::f64::consts::SQRT_2 * sigma_n * (2.0f64 * 0.01 * 0.01).sqrt();
    for i in 0..3 {
        println!(
            "axis {i}: added by the ρ compensation (m/s per sample): rate differences {:.3e} (predicted {predicted:.3e}), tracked rate at rest {:.3e} (differences there {:.3e}), plan's ω̇ {:.3e}; noise {:.3e}",
            added_diffs[i], added_tracked_rest[i], added_diffs_rest[i], added_plan[i], vrw[i]
        );
        // The rate differences' excess is what the formula predicts
        // (within 5%: 28 000 samples give the RMS to 0.4%) and comparable
        // to the noise itself: the test sees the effect.
        assert!((added_diffs[i] / predicted - 1.0).abs() < 0.05, "axis {i}");
        assert!(added_diffs[i] > 0.5 * vrw[i], "axis {i}");
        // With the plan's ω̇ nothing of it is left: what remains is the
        // gyro noise in the centripetal products ω_iω_j·dt·ρ, ~1e-3 of
        // the noise during the turns.
        assert!(
            added_plan[i] < 0.01 * vrw[i],
            "axis {i}: {:e}",
            added_plan[i]
        );
        // The tracked rate: the noise reaching the accelerometers is that of
        // the tracker's Δx̂ instead of Δn (within 5%, 1/√N ≈ 0.5% here).
        let ratio = added_tracked_rest[i] / added_diffs_rest[i];
        assert!(
            (ratio / tracker_noise_ratio(dt) - 1.0).abs() < 0.05,
            "axis {i}: {ratio} vs {}",
            tracker_noise_ratio(dt)
        );
    }
    println!(
        "tracker: std(Δx̂)/std(Δn) = {:.4} at 400 Hz, {:.4} at 100 Hz",
        tracker_noise_ratio(dt),
        tracker_noise_ratio(0.01)
    );
    assert!(tracker_noise_ratio(dt) < 0.11);
}

/// std(Δx̂)/std(n_k − n_{k−1}) for white rate noise n through the α–β
/// tracker of docs/formats.md (5 Hz, both poles at θ = e^(−ω_n·dt),
/// α = 1 − θ², β = (1 − θ)²): the root sum of squares of the impulse
/// response of Δx̂, over √2.
fn tracker_noise_ratio(dt: f64) -> f64 {
    let theta = (-2.0 * std::f64::consts::PI * 5.0 * dt).exp();
    let (alpha, beta) = (1.0 - theta * theta, (1.0 - theta).powi(2));
    let (mut x, mut v, mut sum) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..100_000 {
        let input = if k == 0 { 1.0 } else { 0.0 };
        let e = input - (x + v * dt);
        let x1 = x + v * dt + alpha * e;
        v += beta / dt * e;
        sum += (x1 - x).powi(2);
        x = x1;
    }
    (sum / 2.0).sqrt()
}

/// Max |ΔV_h| (m/s) between the navigation of a log and of the truth.
fn worst_velocity(plan: &Plan, log: &[ImuSample], truth: &[(f64, f64)]) -> f64 {
    common::navigate(plan, log)
        .records
        .iter()
        .zip(truth)
        .map(|(r, t)| (r.v_e - t.0).hypot(r.v_n - t.1))
        .fold(0.0, f64::max)
}

#[test]
fn noise_free_compensation_is_exact() {
    let plan = plan();
    let p = errors(&plan);
    let ideal = log(&plan, &ParamVector::zeros(), false, 1);
    let raw = log(&plan, &p, false, 1);
    let truth: Vec<(f64, f64)> = common::navigate(&plan, &ideal)
        .records
        .iter()
        .map(|r| (r.v_e, r.v_n))
        .collect();
    let raw_err = worst_velocity(&plan, &raw, &truth);
    let diffs = worst_velocity(&plan, &compensate_with_rate_differences(&p, &raw), &truth);
    let e = InstrumentErrors::new(p);
    let with_plan = worst_velocity(
        &plan,
        &compensate(Compensator::new(e).with_plan(&plan), &raw),
        &truth,
    );
    let tracked = worst_velocity(&plan, &compensate(Compensator::new(e), &raw), &truth);
    // Without ρ: what the offsets themselves leave when not compensated.
    let rho_only = worst_velocity(
        &plan,
        &compensate(
            Compensator::new(InstrumentErrors::new(without_rho(&p))).with_plan(&plan),
            &raw,
        ),
        &truth,
    );
    println!(
        "max |ΔV| vs the error-free unit (m/s): raw {raw_err:.3e}, ρ not compensated {rho_only:.3e}, rate differences {diffs:.3e}, plan's ω̇ {with_plan:.3e}, tracked rate {tracked:.3e}"
    );
    // The bound of crates/sinscal-cli/tests/apply.rs: compensating
    // with the true parameters leaves < 1e-3 of the error. The plan's ω̇ is
    // the true one here: at least as exact as the rate differences.
    assert!(with_plan < 1e-3 * raw_err, "{with_plan:e} of {raw_err:e}");
    assert!(
        with_plan <= diffs * 1.01 + 1e-9,
        "{with_plan:e} vs {diffs:e}"
    );
    // The tracked rate lags at the corners of the trapezoid by at most
    // Δα/(e·ω_n) (Δα = 100 °/s², ω_n = 2π·5 Hz): |ρ_i|₁ times that, on top
    // of the plan-exact floor.
    let lag = 100f64.to_radians() / (std::f64::consts::E * 2.0 * std::f64::consts::PI * 5.0);
    let bound = with_plan + 1.5 * 0.02 * lag;
    assert!(tracked < bound, "{tracked:e} vs {bound:e}");
    assert!(tracked < 1e-3 * raw_err, "{tracked:e} of {raw_err:e}");
    // The offsets matter here: not compensating them is far outside.
    assert!(rho_only > 10.0 * tracked.max(with_plan));
}
