//! The timing behind "untimed within 0.2σ of timed": the plan's timeline
//! moved by a fraction of a sample must move the calibration continuously
//! and by little.
//!
//! Two choices keep it continuous (docs/model.md §6 (b), `nav::run_plan`):
//! - the outputs are counted from the data's navigation start, to the
//!   nearest sample, and the operation, alignment and navigation take a
//!   sample by its midpoint. Outputs at `nav_start + m/output_rate` within
//!   a quarter sample would all move one sample for a timeline 0.7 ms later
//!   at 400 Hz;
//! - the size effect's ω̇ regressor is the plan's nominal rate change,
//!   continuous in the timeline. The difference of measured rates
//!   telescopes over an output interval to the gyro noise of the one sample
//!   that ends it, so moving the outputs one sample would draw a new noise
//!   regressor (a MEMS calibration would move 1.48σ: ρ_xy, 400 Hz,
//!   10 °/s²).

use crate::common;

use sinscal::calibration::CalibrationOptions;
use sinscal::imu::{Param, UnitSpec};
use sinscal::plan::Plan;

/// `timed` with every operation start moved by `by_s`.
fn shifted(timed: &Plan, by_s: f64) -> Plan {
    let starts: Vec<f64> = timed.operations.iter().map(|o| o.start + by_s).collect();
    timed.with_start_times(&starts).expect("valid start times")
}

#[test]
fn output_samples_do_not_move_within_half_a_sample() {
    let unit = UnitSpec::preset("mems").unwrap();
    let (run, _, samples) =
        common::simulate_to_vec(&common::default_geometry(100.0, 10.0, 60.0, 30.0), &unit, 3);
    let dt = 0.01;
    let base = common::navigate(&run.plan, &samples);
    assert_eq!(base.alignments.len(), 14);
    for frac in [-0.45, -0.3, -0.1, 0.1, 0.3, 0.45] {
        let moved = common::navigate(&shifted(&run.plan, frac * dt), &samples);
        // Same samples aligned, navigated and output: the same numbers.
        assert_eq!(moved.records, base.records, "shift {frac} samples");
    }
    // Past half a sample the alignment ends one sample later and every
    // output follows it (the last of each operation falls after the log's
    // end): the test sees where the choice changes.
    let moved = common::navigate(&shifted(&run.plan, 0.55 * dt), &samples);
    for k in 0..14 {
        let of = |r: &[sinscal::nav::NavRecord]| -> Vec<(f64, f64)> {
            r.iter()
                .filter(|r| r.op == k)
                .map(|r| (r.t, r.t_nav))
                .collect()
        };
        let (a, b) = (of(&moved.records), of(&base.records));
        assert_eq!(a.len() + 1, b.len(), "operation {k}");
        for (a, b) in a.iter().zip(&b) {
            assert!((a.0 - b.0 - dt).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
        }
    }
}

/// Per parameter, (estimate(shift) − estimate(0)) / σ(0) for each shift
/// (in samples).
fn calibration_moves(
    rate_hz: f64,
    align_s: f64,
    nav_s: f64,
    iterations: usize,
    shifts: &[f64],
) -> Vec<Vec<f64>> {
    let unit = UnitSpec::preset("mems").unwrap();
    let (run, _, samples) = common::simulate_to_vec(
        &common::default_geometry(rate_hz, 10.0, align_s, nav_s),
        &unit,
        40,
    );
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.max_iterations = iterations;
    let cal = |p: &Plan| {
        common::calibrate_samples(p, &unit, &opts, &samples).unwrap_or_else(|e| panic!("{e}"))
    };
    let base = cal(&run.plan);
    shifts
        .iter()
        .map(|&frac| {
            let r = cal(&shifted(&run.plan, frac / rate_hz));
            Param::BASE
                .iter()
                .map(|&p| (r.estimate()[p.index()] - base.estimate()[p.index()]) / base.sigma(p))
                .collect()
        })
        .collect()
}

/// Shifts from −0.4 to +0.4 samples in steps of 0.1: every estimate within
/// `bound` σ of the unshifted one, and each step of 0.1 sample moves it by
/// at most `step` σ (continuity: outputs that move by a whole sample at
/// some shift show as a jump between two steps).
fn check_continuous(
    rate_hz: f64,
    align_s: f64,
    nav_s: f64,
    iterations: usize,
    bound: f64,
    step: f64,
) {
    let shifts = [-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4];
    let z = calibration_moves(rate_hz, align_s, nav_s, iterations, &shifts);
    for (i, &frac) in shifts.iter().enumerate() {
        let (worst, p) =
            z[i].iter()
                .zip(Param::BASE)
                .fold((0.0f64, Param::BASE[0]), |a, (v, p)| {
                    if v.abs() > a.0 {
                        (v.abs(), p)
                    } else {
                        a
                    }
                });
        eprintln!(
            "shift {frac:+.1} samples: worst |Δ|/σ = {worst:.4} ({})",
            p.name()
        );
        assert!(
            worst <= bound,
            "shift {frac} samples: {} moved {worst:.3}σ",
            p.name()
        );
        if i > 0 {
            for (j, p) in Param::BASE.iter().enumerate() {
                let d = (z[i][j] - z[i - 1][j]).abs();
                assert!(
                    d <= step,
                    "{}: {d:.3}σ between shifts {} and {frac}",
                    p.name(),
                    shifts[i - 1]
                );
            }
        }
    }
}

/// CI version: 100 Hz, align 60 s, nav 30 s, one pass (~2 s). Measured:
/// the estimates drift linearly, 0.014σ per 0.1 sample (ρ; the plan's ω̇
/// regressor sits δ away from the data's ramps: ρ·θ̈·δ), so 0.06σ at 0.4
/// sample; the bounds are 0.1σ (half the 0.2σ goal) and 0.03σ per step.
#[test]
fn mems_calibration_is_continuous_in_sub_sample_shifts() {
    check_continuous(100.0, 60.0, 30.0, 1, 0.1, 0.03);
}

/// Full version: 400 Hz, the default plan's durations, iterated as MEMS
/// needs (~25 s here). Measured 0.007σ at ±0.4 sample (±1 ms).
/// cargo test --release -p sinscal --test tests -- --ignored sub_sample_timing::
#[test]
#[ignore = "nine iterated MEMS calibrations at 400 Hz, ~25 s on 2 cores: cargo test --release -p sinscal --test tests -- --ignored sub_sample_timing::mems_calibration_is_continuous_in_sub_sample_shifts_full"]
fn mems_calibration_is_continuous_in_sub_sample_shifts_full() {
    check_continuous(400.0, 300.0, 120.0, 5, 0.02, 0.01);
}
