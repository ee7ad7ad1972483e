//! Truth simulator: the exact bench motion (Earth rate included) integrated
//! into the increments a unit with given instrument errors would output.
//!
//! Each sample interval is split at the breakpoints of every turn's profile
//! (where θ̈, or for a raised cosine its derivative, jumps) and at the
//! base-vibration knots; smooth pieces inside a turn are integrated with
//! 4-point Gauss–Legendre quadrature (the integrand is sin/cos of a smooth
//! function of t: error ~ (θ̇·dt)⁸), pieces at rest exactly.
//! The ω̇ part of the size effect is integrated exactly as the difference of
//! the rates at the interval ends. A sample interval wholly at rest (the
//! alignment, the rests before and after the turn) takes the closed form of
//! `sim::rest` instead, which is the same integral without the pieces.
//!
//! Extended terms (when the unit has them): the quadratic and asymmetry
//! terms are integrated at the same quadrature nodes (∫k2·f², ∫as·|f|,
//! ∫asg·|ω|), the g-sensitivity as G·∫f; the time offset τ by resampling:
//! the accelerometer increment labelled t is integrated over
//! (t − dt − τ, t − τ] of the motion (with its own cuts), while the gyro's
//! stays on (t − dt, t].
//!
//! Sensor noise: white (VRW, ARW) on every increment, and, when the unit
//! switches them on ([`crate::imu::NoiseTerms`]), the terms of [`AxisNoise`]:
//! bias instability, bias random walk and quantization, from their own
//! random stream so that switching them on changes nothing else.

mod noise;
mod rest;
mod stream;
pub mod truth_file;

pub use noise::{AxisNoise, BIAS_INSTABILITY_TAUS_S};
pub use stream::{with_stream, SampleStream};

use nalgebra::{Rotation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::imu::{InstrumentErrors, ParamVector, RateProducts, UnitSpec};
use crate::io::ImuSample;
use crate::plan::Plan;

/// The true state of the experiment that the estimator must recover.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub params: ParamVector,
    /// True gravity minus the plan's site gravity value (m/s²).
    pub gravity_error: f64,
    /// Bench heading error of each operation (rad), true minus nominal.
    pub heading_errors: Vec<f64>,
}

/// Independent random streams derived from one seed, so that the truth does
/// not change when e.g. noise is switched off.
#[derive(Clone, Copy)]
enum Stream {
    Truth = 0,
    Sensor = 1,
    Vibration = 2,
    Bench = 3,
    ExtraNoise = 4,
}

fn rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream as u64);
    r
}

#[inline]
fn normal(r: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(r)
}

/// Draws the truth from the unit's prior (or takes the unit's fixed values).
pub fn draw_truth(plan: &Plan, unit: &UnitSpec, seed: u64) -> Truth {
    let mut r = rng(seed, Stream::Truth);
    let mut params = ParamVector::zeros();
    // The extended parameters follow the 27 in the same stream, so the 27
    // of a seed are the same whatever the unit's term set.
    for i in 0..unit.terms.n_params() {
        params[i] = unit.prior_sigma[i] * normal(&mut r);
    }
    if let Some(fixed) = unit.truth {
        params = fixed;
    }
    let gravity_error = if unit.noise {
        plan.gravity_sigma * normal(&mut r)
    } else {
        0.0
    };
    let mut rb = rng(seed, Stream::Bench);
    let heading_errors = plan
        .operations
        .iter()
        .map(|_| {
            if unit.noise {
                unit.bench_heading_sigma * normal(&mut rb)
            } else {
                0.0
            }
        })
        .collect();
    Truth {
        params,
        gravity_error,
        heading_errors,
    }
}

/// What the simulator did: the plan with the absolute start times it used
/// (on the sample grid) and the number of samples written.
#[derive(Debug, Clone)]
pub struct SimRun {
    pub plan: Plan,
    pub samples: usize,
}

// 4-point Gauss–Legendre on [-1, 1].
const GL_X: [f64; 4] = [
    -0.861_136_311_594_052_6,
    -0.339_981_043_584_856_3,
    0.339_981_043_584_856_3,
    0.861_136_311_594_052_6,
];
const GL_W: [f64; 4] = [
    0.347_854_845_137_453_9,
    0.652_145_154_862_546_1,
    0.652_145_154_862_546_1,
    0.347_854_845_137_453_9,
];

/// Simulates the whole plan and hands every sample, in time order, to `sink`.
///
/// # Panics
///
/// When `truth` was not drawn for a plan with this plan's operations (one
/// bench heading error per operation): [`draw_truth`] of the same plan
/// always gives one.
pub fn simulate<E>(
    plan: &Plan,
    unit: &UnitSpec,
    truth: &Truth,
    seed: u64,
    sink: impl FnMut(&ImuSample) -> Result<(), E>,
) -> Result<SimRun, E> {
    simulate_with(plan, unit, truth, seed, Integration::AnalyticRest, sink)
}

/// How the true increments of a sample interval at rest are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Integration {
    /// Closed form at rest ([`rest`]), quadrature pieces while moving.
    AnalyticRest,
    /// The quadrature pieces everywhere (the reference for the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    Pieces,
}

/// The interval of the operation's timeline (s from its start) at rest that
/// contains [a, b], if any: before the first turn, between two turns or
/// after the last.
fn rest_span(motion: &crate::motion::BenchMotion, a: f64, b: f64) -> Option<(f64, f64)> {
    let mut lo = f64::NEG_INFINITY;
    for st in motion.steps().iter().filter(|st| st.profile.angle != 0.0) {
        let (t0, t1) = (st.turn_start, st.turn_start + st.profile.duration());
        if b <= t0 {
            return (a >= lo).then_some((lo, t0));
        }
        if a < t1 {
            return None;
        }
        lo = t1;
    }
    (a >= lo).then_some((lo, f64::INFINITY))
}

fn simulate_with<E>(
    plan: &Plan,
    unit: &UnitSpec,
    truth: &Truth,
    seed: u64,
    integration: Integration,
    mut sink: impl FnMut(&ImuSample) -> Result<(), E>,
) -> Result<SimRun, E> {
    assert!(
        truth.heading_errors.len() >= plan.operations.len(),
        "a truth with {} bench heading errors for a plan of {} operations: draw it for this plan (sim::draw_truth)",
        truth.heading_errors.len(),
        plan.operations.len()
    );
    let dt = 1.0 / plan.sample_rate_hz;
    let knot_dt = 1.0 / plan.output_rate_hz;
    let errors = InstrumentErrors::new(truth.params);
    let ma = nalgebra::Matrix3::identity() + errors.accel_matrix();
    let mg = nalgebra::Matrix3::identity() + errors.gyro_matrix();
    let (ba, bg) = (errors.accel_bias(), errors.gyro_bias());
    let extended = errors.has_extended();
    let tau = errors.time_offset();
    let (k2, asa, asg, gs) = (
        errors.accel_quadratic(),
        errors.accel_asymmetry(),
        errors.gyro_asymmetry(),
        errors.gyro_g_sensitivity(),
    );
    let g_true = plan.gravity + truth.gravity_error;
    let w_ie = plan.site.earth_rate_enu();
    let mut r_sensor = rng(seed, Stream::Sensor);
    let mut r_vib = rng(seed, Stream::Vibration);
    let mut r_extra = rng(seed, Stream::ExtraNoise);
    let mut extra = (unit.noise && unit.noise_terms.any()).then(|| {
        let t = &unit.noise_terms;
        let g = |r: &mut ChaCha8Rng| {
            AxisNoise::new(
                t.gyro_bias_instability,
                t.gyro_bias_random_walk,
                t.gyro_quantization,
                dt,
                r,
            )
        };
        let a = |r: &mut ChaCha8Rng| {
            AxisNoise::new(
                t.accel_bias_instability,
                t.accel_bias_random_walk,
                t.accel_quantization,
                dt,
                r,
            )
        };
        let gyro = [g(&mut r_extra), g(&mut r_extra), g(&mut r_extra)];
        let accel = [a(&mut r_extra), a(&mut r_extra), a(&mut r_extra)];
        (gyro, accel)
    });
    let (sig_v, sig_w) = if unit.noise {
        (unit.vrw * dt.sqrt(), unit.arw * dt.sqrt())
    } else {
        (0.0, 0.0)
    };
    let sig_vib = if unit.noise {
        plan.vibration_sigma
    } else {
        0.0
    };

    let timed = timed_plan(plan);
    let mut total = 0usize;
    for (k, op) in timed.operations.iter().enumerate() {
        let start = op.start;
        let motion = op.motion(&plan.site).rotated(&Rotation3::from_axis_angle(
            &Vector3::z_axis(),
            truth.heading_errors[k],
        ));
        let n = samples_in(op, dt);
        let n_knots = (n as f64 * dt / knot_dt).ceil() as usize + 2;
        let knots: Vec<Vector3<f64>> = (0..n_knots)
            .map(|_| {
                Vector3::new(
                    sig_vib * normal(&mut r_vib),
                    sig_vib * normal(&mut r_vib),
                    0.0,
                )
            })
            .collect();
        // The base vibration is linear between white knots of σ_vib. The
        // knots lie on the accelerometer's clock, the instants j·knot_dt − τ
        // it samples the output velocity at, so that the navigator's output
        // velocity carries exactly the white noise of σ_vib that the filter
        // models (docs/model.md §3); with knots at j·knot_dt an offset τ
        // would make it the mixture (1 − u)·e_j + u·e_{j+1}, u = τ/knot_dt,
        // whose variance is low by 2u (3% at τ = 1.5 ms).
        // The acceleration between knots, once per knot (the same quotient
        // the interpolation took per call).
        let slopes: Vec<Vector3<f64>> = knots.windows(2).map(|w| (w[1] - w[0]) / knot_dt).collect();
        let vib = rest::Vibration {
            knots: &knots,
            slopes: &slopes,
            knot_dt,
            tau,
            earth_rate: w_ie,
            gravity: g_true,
        };
        // Breakpoints of all turns, in time order.
        let breaks = motion.breakpoints();
        let mut cuts: Vec<f64> = Vec::with_capacity(8);
        let mut w_prev = motion.kinematics(0.0).rate;
        // ∫ω, ∫f, ∫ω_iω_j and (extended) ∫f², ∫|f|, ∫|ω| over (a, b].
        let mut integrate = |a: f64, b: f64| -> Integrals {
            // Cut points inside (a, b).
            cuts.clear();
            cuts.push(a);
            // A search, not a cursor: the time offset integrates an interval
            // shifted back by τ after the unshifted one.
            let first = breaks.partition_point(|&bp| bp <= a);
            for &bp in breaks[first..].iter().take_while(|&&bp| bp < b) {
                cuts.push(bp);
            }
            let knot = vib.next_knot(a);
            if rest::cuts(knot, a, b) {
                cuts.push(knot);
            }
            cuts.push(b);
            cuts.sort_by(f64::total_cmp);
            let mut int_w = Vector3::zeros();
            let mut int_f = Vector3::zeros();
            let mut quad = RateProducts::default();
            let (mut f2, mut f_abs, mut w_abs) =
                (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
            for s in cuts.windows(2) {
                let (lo, hi) = (s[0], s[1]);
                let h = hi - lo;
                if h <= 0.0 {
                    continue;
                }
                // Pieces are split at every turn's start and end.
                let moving = motion.turning(0.5 * (lo + hi));
                let mut add = |tau: f64, weight: f64| {
                    let kin = motion.kinematics(tau);
                    let f = kin.attitude.transpose() * vib.force_n(tau);
                    int_w += kin.rate * weight;
                    int_f += f * weight;
                    quad.xy += kin.rate.x * kin.rate.y * weight;
                    quad.xz += kin.rate.x * kin.rate.z * weight;
                    quad.yz += kin.rate.y * kin.rate.z * weight;
                    if extended {
                        f2 += f.component_mul(&f) * weight;
                        f_abs += f.abs() * weight;
                        w_abs += kin.rate.abs() * weight;
                    }
                };
                if moving {
                    for j in 0..4 {
                        add(0.5 * (lo + hi) + 0.5 * h * GL_X[j], 0.5 * h * GL_W[j]);
                    }
                } else {
                    // At rest the rate is constant and f linear in τ.
                    add(0.5 * (lo + hi), h);
                }
            }
            Integrals {
                int_w,
                int_f,
                quad,
                f2,
                f_abs,
                w_abs,
            }
        };
        // The closed form at rest has no extended-term integrals (∫f², ∫|f|,
        // ∫|ω|) and no shifted interval: a unit with extended terms takes
        // the quadrature everywhere.
        let analytic = integration == Integration::AnalyticRest && !extended;
        // The rest phase the last sample fell in, with what the sensors make
        // of its constant motion (once per phase, [`rest::RestPhase::sensors`]).
        let mut phase: Option<(rest::RestPhase, rest::RestSensors)> = None;
        let (bg_dt, ba_dt) = (bg * dt, ba * dt);
        // The rest samples first..=last of `phase` (last = 0: none yet):
        // which samples a phase covers is found once per phase, and per
        // sample only the noise, ∫f^n by the knot cursor and the phase's
        // constant terms remain. Δω (`rest_d_rate`) is zero inside a rest,
        // nonzero only on the first sample after a turn (the rate at its
        // end is rounded).
        let (mut first, mut last) = (0, 0);
        let mut rest_d_rate = Vector3::zeros();
        let mut knot = rest::KnotCursor::new();
        for i in 1..=n {
            let (a, b) = (grid(i - 1, dt), grid(i, dt));
            if i > last {
                if analytic && !phase.as_ref().is_some_and(|p| p.0.covers(a, b)) {
                    phase = rest_span(&motion, a, b).map(|span| {
                        let p = rest::RestPhase::new(span, &motion.kinematics(0.5 * (a + b)));
                        let sensors = p.sensors(&mg, &ma, &errors);
                        (p, sensors)
                    });
                }
                if let Some((rest, _)) = phase.as_ref().filter(|p| p.0.covers(a, b)) {
                    (first, last) = (i, rest.last_sample(i, n, dt));
                    rest_d_rate = rest.rate - w_prev;
                    w_prev = rest.rate;
                    knot = rest::KnotCursor::new();
                }
            }
            // The white noise of the increment (its own stream, nothing
            // else draws from it, so drawing it first changes no value).
            let noise_w = Vector3::from_fn(|_, _| sig_w * normal(&mut r_sensor));
            let noise_v = Vector3::from_fn(|_, _| sig_v * normal(&mut r_sensor));
            let (mut dtheta, mut dv) = match &phase {
                Some((rest, sensors)) if i <= last => {
                    let h = b - a;
                    let size = if i == first && rest_d_rate != Vector3::zeros() {
                        errors.size_effect(&RateProducts::constant(&rest.rate, h), &rest_d_rate)
                    } else {
                        sensors.size_per_s * h
                    };
                    let accel = knot.accel_integral(&vib, &sensors.accel_from_nav, a, b);
                    (
                        sensors.gyro_rate * h + bg_dt + noise_w,
                        accel + ba_dt + size + noise_v,
                    )
                }
                _ => {
                    let gi = integrate(a, b);
                    let w_end = motion.kinematics(b).rate;
                    let (int_w, int_f, quad) = (gi.int_w, gi.int_f, gi.quad);
                    let d_rate = w_end - w_prev;
                    w_prev = w_end;
                    let mut dtheta = mg * int_w + bg_dt + noise_w;
                    let dv = if !extended {
                        ma * int_f + ba_dt + errors.size_effect(&quad, &d_rate) + noise_v
                    } else {
                        dtheta += asg.component_mul(&gi.w_abs) + gs * int_f;
                        let (ai, d_rate_a) = if tau == 0.0 {
                            (gi, d_rate)
                        } else {
                            let (a2, b2) = (a - tau, b - tau);
                            let dr = motion.kinematics(b2).rate - motion.kinematics(a2).rate;
                            (integrate(a2, b2), dr)
                        };
                        ma * ai.int_f
                            + ba_dt
                            + errors.size_effect(&ai.quad, &d_rate_a)
                            + k2.component_mul(&ai.f2)
                            + asa.component_mul(&ai.f_abs)
                            + noise_v
                    };
                    (dtheta, dv)
                }
            };
            if let Some((gyro, accel)) = extra.as_mut() {
                for j in 0..3 {
                    dtheta[j] = gyro[j].apply(dtheta[j], &mut r_extra);
                    dv[j] = accel[j].apply(dv[j], &mut r_extra);
                }
            }
            sink(&ImuSample {
                t: start + b,
                dt,
                dtheta,
                dv,
            })?;
        }
        total += n;
    }
    Ok(SimRun {
        plan: timed,
        samples: total,
    })
}

/// Integrals of the true motion over one (possibly shifted) sample interval.
#[derive(Clone, Copy)]
struct Integrals {
    int_w: Vector3<f64>,
    int_f: Vector3<f64>,
    quad: RateProducts,
    f2: Vector3<f64>,
    f_abs: Vector3<f64>,
    w_abs: Vector3<f64>,
}

/// The instant j·dt of the sample grid, the same value as `j as f64 * dt`
/// (j < 2⁵³ converts exactly either way); through i64 it is one conversion
/// instruction instead of SSE2's sequence for an unsigned integer.
#[inline]
fn grid(j: usize, dt: f64) -> f64 {
    j as i64 as f64 * dt
}

fn samples_in(op: &crate::plan::Operation, dt: f64) -> usize {
    ((op.end() - op.start) / dt - 1e-9).ceil() as usize
}

/// The plan with the absolute start times the simulator uses: each
/// operation on the sample grid, no earlier than planned and no earlier
/// than the previous operation's last sample plus the gap.
pub fn timed_plan(plan: &Plan) -> Plan {
    let dt = 1.0 / plan.sample_rate_hz;
    let mut starts = Vec::with_capacity(plan.operations.len());
    let mut earliest = f64::NEG_INFINITY;
    for op in &plan.operations {
        let start = (op.start.max(earliest) / dt - 1e-9).ceil() * dt + 0.0;
        starts.push(start);
        earliest = start + samples_in(op, dt) as f64 * dt + plan.gap_s;
    }
    plan.with_start_times(&starts)
        .expect("grid-aligned start times keep the plan valid")
}

/// True attitude C_b^n at absolute time t of operation k (for tests and
/// accuracy checks of the navigator).
pub fn true_attitude(plan: &Plan, truth: &Truth, k: usize, t: f64) -> nalgebra::Matrix3<f64> {
    let op = &plan.operations[k];
    op.motion(&plan.site)
        .rotated(&Rotation3::from_axis_angle(
            &Vector3::z_axis(),
            truth.heading_errors[k],
        ))
        .kinematics(t - op.start)
        .attitude
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A truth drawn for a shorter plan is refused with a message that says
    /// what to do, not an index out of bounds deep in the simulator (API
    /// misuse: the command line and Python draw the truth for the plan).
    #[test]
    #[should_panic(expected = "a truth with 2 bench heading errors for a plan of 14 operations")]
    fn a_truth_for_another_plan_is_refused_by_name() {
        let full = timed_plan(&Plan::default_plan());
        let mut file = full.to_file();
        file.operations.truncate(2);
        for o in &mut file.operations {
            o.start_s = None;
        }
        let short = Plan::from_file(file, "short").unwrap();
        let unit = UnitSpec::preset("nav").unwrap();
        let truth = draw_truth(&short, &unit, 1);
        let _ = simulate(&full, &unit, &truth, 1, |_| Ok::<(), ()>(()));
    }
}
