//! The smoothed turn profile and the navigator's error over body-axis
//! turns.
//!
//! - The raised-cosine profile against the closed-form integrals of
//!   θ̈ = (ω_c/T_a)(1 − cos 2πt/T_a), written here phase by phase forward
//!   in time (the profile itself evaluates the deceleration by symmetry):
//!   θ, θ̇ and θ̈ everywhere, the turn angle reached exactly, θ̇ and θ̈
//!   continuous at the phase ends, and ∫θ̇² dt.
//! - The navigator's velocity error over a turn about an axis with both a
//!   vertical and a horizontal part falls as h², not h³: it is the
//!   second-order rotation term the two-sample update leaves out,
//!   (h²/6)·g·|a_U|·|a_H|·∫θ̇² dt (`Plan::sample_rate_limit`, 1b), the
//!   same for the trapezoid and the raised cosine (so not a θ̈ kink inside
//!   a sample), and the plan check's bound covers it at 100 Hz.

use crate::common;

use std::f64::consts::PI;

use sinscal::imu::UnitSpec;
use sinscal::motion::{Shape, TurnProfile};
use sinscal::plan::Plan;

/// θ, θ̇, θ̈ of a raised-cosine turn from its closed form: ramp up over
/// [0, T_a], coast at ω_c over T_c, ramp down over the last T_a, each
/// phase integrated forward from the state at its start.
fn closed_form(angle: f64, w_c: f64, t_a: f64, t_c: f64, t: f64) -> (f64, f64, f64) {
    let s = angle.signum();
    let c = w_c / t_a;
    let k = 2.0 * PI / t_a;
    // ∫₀^u c(1 − cos kr) dr and its integral.
    let up = |u: f64| {
        (
            c * (0.5 * u * u - (1.0 - (k * u).cos()) / (k * k)),
            c * (u - (k * u).sin() / k),
            c * (1.0 - (k * u).cos()),
        )
    };
    let (th, om, al) = if t <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if t <= t_a {
        up(t)
    } else if t <= t_a + t_c {
        (0.5 * w_c * t_a + w_c * (t - t_a), w_c, 0.0)
    } else if t <= 2.0 * t_a + t_c {
        let u = t - t_a - t_c;
        let (th_u, om_u, al_u) = up(u);
        (
            0.5 * w_c * t_a + w_c * t_c + w_c * u - th_u,
            w_c - om_u,
            -al_u,
        )
    } else {
        (w_c * (t_a + t_c), 0.0, 0.0)
    };
    (s * th, s * om, s * al)
}

#[test]
fn the_raised_cosine_profile_is_the_closed_form_integral() {
    let d = f64::to_radians;
    // (angle, max rate, peak accel, duration): prescribed time, fastest
    // with coast, triangular (no coast), negative.
    for (angle, rate, accel, duration) in [
        (d(90.0), d(20.0), d(50.0), Some(9.0)),
        (d(180.0), d(30.0), d(100.0), None),
        (d(10.0), d(30.0), d(40.0), None),
        (d(-120.0), d(30.0), d(40.0), None),
    ] {
        let p = TurnProfile::with_shape(angle, rate, accel, duration, Shape::RaisedCosine).unwrap();
        let (w_c, t_a, t_c) = (p.coast_rate, p.t_accel, p.t_coast);
        // The ramp's peak acceleration 2ω_c/T_a is the plan's α; the angle is
        // ω_c·(T_a + T_c) (each ramp covers ω_c·T_a/2).
        assert!((2.0 * w_c / t_a - accel).abs() < 1e-12 * accel, "{p:?}");
        assert!((w_c * (t_a + t_c) - angle.abs()).abs() < 1e-12, "{p:?}");
        if let Some(t) = duration {
            assert!((p.duration() - t).abs() < 1e-12);
        }
        // Everywhere on a grid of 2000 steps, and beyond both ends. The
        // tolerance is rounding: a few ulps of θ and of ω_c.
        let total = p.duration();
        for i in -10..=2010 {
            let t = total * i as f64 / 2000.0;
            let (th, om, al) = p.eval(t);
            let (rth, rom, ral) = closed_form(angle, w_c, t_a, t_c, t);
            assert!((th - rth).abs() < 1e-13, "θ at {t}: {th} vs {rth}");
            assert!((om - rom).abs() < 1e-13, "θ̇ at {t}: {om} vs {rom}");
            assert!((al - ral).abs() < 1e-12, "θ̈ at {t}: {al} vs {ral}");
        }
        // The angle exactly at the end, then at rest.
        assert!((p.eval(total).0 - angle).abs() <= 4.0 * f64::EPSILON * angle.abs());
        assert_eq!(p.eval(total + 1.0), (angle, 0.0, 0.0));
        // θ̇ and θ̈ continuous at the phase ends: a step ε either side
        // changes θ̈ by at most the jerk bound 2πω_c/T_a² times 2ε.
        let eps = 1e-9;
        let jerk = 2.0 * PI * w_c / (t_a * t_a);
        for b in p.breakpoints() {
            let (x, y) = (p.eval(b - eps), p.eval(b + eps));
            assert!((x.1 - y.1).abs() <= 2.0 * eps * accel + 1e-15, "θ̇ at {b}");
            assert!((x.2 - y.2).abs() <= 2.0 * eps * jerk + 1e-12, "θ̈ at {b}");
        }
        // Peak θ̈ = α at mid-ramp.
        assert!((p.eval(0.5 * t_a).2.abs() - accel).abs() < 1e-12);
        // ∫θ̇² dt against Simpson on the closed form (error ~ h⁴·max|d⁴/dt⁴|).
        let n = 20000;
        let h = total / n as f64;
        let f = |t: f64| closed_form(angle, w_c, t_a, t_c, t).1.powi(2);
        let simpson: f64 = (0..n)
            .map(|i| {
                let a = i as f64 * h;
                h / 6.0 * (f(a) + 4.0 * f(a + 0.5 * h) + f(a + h))
            })
            .sum();
        let exact = p.rate_squared_integral();
        assert!(
            (exact - simpson).abs() < 1e-9 * exact,
            "{exact} vs {simpson}"
        );
    }
}

/// A short plan of body-axis turns (the one of tests/multiposition.rs),
/// at `rate` Hz; the second operation's first turn, about body −z from
/// pitch 30°, roll −20°, with the profile `profile`.
fn body_plan(rate: f64, profile: &str) -> Plan {
    Plan::from_toml_str(&common::plans::body_axis_turns(rate, profile), "body-turns").unwrap()
}

/// Per turn (op, step): the navigator's velocity change over it (from
/// 0.05 s before to 0.15 s after, m/s) and the second-order term
/// (h²/6)·g·|a_U|·|a_H|·∫θ̇² dt of `Plan::sample_rate_limit`.
fn turn_errors(plan: &Plan) -> Vec<(usize, usize, f64, f64)> {
    let unit = UnitSpec::preset("ideal").unwrap();
    let (run, _, samples) = common::simulate_to_vec(plan, &unit, 1);
    let out = common::navigate(&run.plan, &samples);
    let h = 1.0 / plan.sample_rate_hz;
    let mut rows = Vec::new();
    for (k, op) in run.plan.operations.iter().enumerate() {
        let v = |t: f64| {
            let r = out
                .records
                .iter()
                .find(|r| r.op == k && r.t >= t)
                .expect("a record after the turn");
            (r.v_e, r.v_n)
        };
        for (j, (step, (a, b))) in op.steps.iter().zip(op.turns()).enumerate() {
            let (x, y) = (v(a - 0.05), v(b + 0.15));
            let measured = (y.0 - x.0).hypot(y.1 - x.1);
            let ax = step.enu_axis;
            let second = h * h / 6.0
                * plan.gravity
                * ax.z.abs()
                * ax.x.hypot(ax.y)
                * step.profile.rate_squared_integral();
            eprintln!(
                "{} Hz op {} step {}: |ΔV| over the turn {measured:.3e} m/s, (h²/6)·g·|a_U||a_H|·∫θ̇² {second:.3e}",
                plan.sample_rate_hz,
                k + 1,
                j + 1
            );
            rows.push((k, j, measured, second));
        }
    }
    rows
}

#[test]
fn the_h2_error_of_a_tilted_axis_turn_is_the_second_order_rotation_term() {
    for profile in ["trapezoid", "smooth"] {
        let at = |rate: f64| turn_errors(&body_plan(rate, profile));
        let (e100, e200) = (at(100.0), at(200.0));
        // The −z turn from a tilted attitude (operation 2, step 1): its
        // axis is 36° off the vertical.
        let (_, _, m100, s100) = e100[3];
        let (_, _, m200, s200) = e200[3];
        assert!(s100 > 1e-5, "{s100}");
        // The formula is the leading term: within 3% of the navigator
        // (the rest is the h³ residual and the Earth rate's share).
        assert!((m100 / s100 - 1.0).abs() < 0.03, "{m100} vs {s100}");
        assert!((m200 / s200 - 1.0).abs() < 0.03, "{m200} vs {s200}");
        // h²: halving h divides it by 4 (h³ would give 8).
        assert!((m100 / m200 - 4.0).abs() < 0.2, "{}", m100 / m200);
        // The turns about the bench's horizontal and vertical axes have
        // no such term (operation 1's first two, operation 2's U) and
        // stay far below it.
        for &(k, j, m, s) in &e100 {
            if (k, j) != (1, 0) && (k, j) != (0, 2) {
                assert!(s < 1e-9 && m < 0.05 * s100, "op {k} step {j}: {m} {s}");
            }
        }
    }
}

#[test]
fn the_sample_rate_check_covers_the_h2_term_at_100_hz() {
    for profile in ["trapezoid", "smooth"] {
        let plan = body_plan(100.0, profile);
        let errors = turn_errors(&plan);
        let worst = errors.iter().map(|e| e.2).fold(0.0, f64::max);
        // 2.2e-5 m/s is more than a tenth of the bench's velocity noise of
        // 1e-4 m/s: the check warns at 100 Hz (it did not when its bound
        // was the h³ term alone: 3e-7 m/s for this turn) and refuses
        // nothing.
        assert!(worst > 0.1 * plan.vibration_sigma, "{worst}");
        let limit = plan.sample_rate_limit();
        eprintln!("{profile}: worst {worst:.3e} m/s; {limit:?}");
        assert!(
            limit.refuse_below_hz < 100.0 && limit.warn_below_hz > 100.0,
            "{limit:?}"
        );
        let warning = plan.check_sample_rate().unwrap();
        assert!(warning.is_some_and(|w| w.contains("100 Hz is below")));
        // At the warning's rate the measured error, scaled by h², is at
        // most a tenth of the noise (within the formula's 3%).
        let scaled = worst * (100.0 / limit.warn_below_hz).powi(2);
        assert!(scaled <= 1.03 * 0.1 * plan.vibration_sigma, "{scaled}");
    }
}
