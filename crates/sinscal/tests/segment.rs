//! Automatic segmentation on simulated logs: the operations of a plan that
//! gives no times are found from the data (gaps between operations, rate
//! against the Earth rate and the noise for the turns), with jittered
//! timing and with samples missing at the edges of operations. The found
//! start times must be the simulator's within two samples, and the
//! navigator must run on the segmented plan. Plans that do not match the
//! data must be refused with a message that says what did not match.

use crate::common;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use sinscal::imu::UnitSpec;
use sinscal::io::{ImuSample, LogError};
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::plan::Plan;
use sinscal::segment::{segment, SegmentError};

/// Five short operations at 100 Hz: turns about U, E, N of 180°, 90°,
/// −135° and 90° from several mountings (one tilted), one with a pre-turn
/// rest, and one without a turn.
const PLAN: &str = r#"name = "segment-test"

[bench]
sample_rate_hz = 100.0
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 60.0
nav_s = 30.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }

[[operation]]
orientation = "E=+y N=+z U=+x"
tilt = "N+45"
pre_s = 5.0037 # the turn starts between two samples
turn = { axis = "E", angle_deg = 90.0 }

[[operation]]
orientation = "E=+z N=+x U=+y"
turn = { axis = "N", angle_deg = -135.0, rate_deg_s = 20.0 }

[[operation]]
orientation = "E=+x N=+y U=+z"
align_s = 40.0
turn = { axis = "U", angle_deg = 0.0 }
nav_s = 20.0

[[operation]]
orientation = "E=+x N=+y U=+z"
tilt = "N-30 E+20"
turn = { axis = "U", angle_deg = 90.0 }
"#;

fn plan() -> Plan {
    Plan::from_toml_str(PLAN, "segment-test").unwrap()
}

/// The plan with random absolute start times: an offset of 1000–1100 s
/// and gaps of 5–40 s between operations.
fn jittered(plan: &Plan, seed: u64) -> Plan {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let mut t = 1000.0 + r.gen_range(0.0..100.0);
    let mut starts = Vec::new();
    for op in &plan.operations {
        starts.push(t);
        t += op.end() - op.start + r.gen_range(5.0..40.0);
    }
    plan.with_start_times(&starts).unwrap()
}

/// As the CSV reader would deliver them: dt is the time since the previous
/// sample, or the nominal interval after a gap.
fn as_read(samples: &[ImuSample], nominal: f64) -> Vec<ImuSample> {
    let mut prev: Option<f64> = None;
    samples
        .iter()
        .map(|s| {
            let dt = match prev {
                Some(p) if s.t - p <= 1.5 * nominal => s.t - p,
                _ => nominal,
            };
            prev = Some(s.t);
            ImuSample { dt, ..*s }
        })
        .collect()
}

fn ok(samples: &[ImuSample]) -> impl Iterator<Item = Result<ImuSample, LogError>> + '_ {
    samples.iter().map(|s| Ok(*s))
}

/// Drops the first `head[k]` and last `tail[k]` samples of operation k.
fn drop_edges(
    samples: &[ImuSample],
    timed: &Plan,
    head: &[usize],
    tail: &[usize],
) -> Vec<ImuSample> {
    let dt = 1.0 / timed.sample_rate_hz;
    samples
        .iter()
        .filter(|s| {
            timed.operations.iter().enumerate().all(|(k, op)| {
                let inside = s.t > op.start && s.t <= op.end() + 0.5 * dt;
                let i = ((s.t - op.start) / dt).round() as usize; // 1-based in the op
                let n = ((op.end() - op.start) / dt).round() as usize;
                !inside || (i > head[k] && i + tail[k] <= n)
            })
        })
        .copied()
        .collect()
}

/// Segments, checks the starts against the truth within `tol_samples`,
/// navigates with the segmented plan and, where the true plan runs on the
/// log, compares the aligned attitudes of both; returns whether it did.
fn check(unit: &UnitSpec, samples: &[ImuSample], timed: &Plan, tol_samples: f64) -> bool {
    let dt = 1.0 / timed.sample_rate_hz;
    let read = as_read(samples, dt);
    let seg = segment(&plan(), ok(&read)).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{seg}");
    let worst = seg
        .plan
        .operations
        .iter()
        .zip(&timed.operations)
        .map(|(f, t)| ((f.start - t.start) / dt).abs())
        .fold(0.0, f64::max);
    eprintln!("largest start error: {worst:.2} samples");
    for (k, (found, truth)) in seg
        .plan
        .operations
        .iter()
        .zip(&timed.operations)
        .enumerate()
    {
        let off = (found.start - truth.start) / dt;
        assert!(
            off.abs() <= tol_samples,
            "operation {}: start {:.4} s, true {:.4} s ({off:.2} samples)",
            k + 1,
            found.start,
            truth.start
        );
        assert!(
            (found.turn_start() - truth.turn_start()).abs() <= tol_samples * dt,
            "operation {}: turn start",
            k + 1
        );
    }
    let opts = NavOptions {
        mode: unit.alignment,
        check_units: true,
    };
    let mut on_seg = RecordCollector::default();
    run_plan(&seg.plan, ok(&read), opts, &mut on_seg)
        .unwrap_or_else(|e| panic!("navigation on the segmented plan: {e}"));
    let mut on_truth = RecordCollector::default();
    let truth_ran = run_plan(timed, ok(&as_read(samples, dt)), opts, &mut on_truth);
    assert_eq!(on_seg.alignments.len(), timed.operations.len());
    // Same data, start within two samples: the aligned attitudes agree to
    // far below the alignment's own noise (a few µrad from 2 of 6000
    // samples), when the true plan aligns every operation of the log.
    if on_truth.alignments.len() != on_seg.alignments.len() {
        eprintln!("the true plan does not align every operation: {truth_ran:?}");
        return false;
    }
    for (a, b) in on_seg.alignments.iter().zip(&on_truth.alignments) {
        let d = sinscal::nav::attitude_error(&a.attitude, &b.attitude).norm();
        assert!(d < 1e-4, "aligned attitudes differ by {d:.2e} rad");
    }
    true
}

#[test]
fn jittered_timing_nav_unit() {
    let unit = UnitSpec::preset("nav").unwrap();
    for seed in [1, 2, 3] {
        let (timed, samples) = common::simulated_log(&jittered(&plan(), seed), &unit, seed);
        assert!(check(&unit, &samples, &timed, 1.0), "seed {seed}");
    }
}

#[test]
fn jittered_timing_mems_unit() {
    // MEMS: 10 °/h gyro biases (0.6 Ω), rate noise 0.3 °/√h, i.e. 8.7e-4
    // rad/s per sample at 100 Hz; the threshold rises to ~5e-3 rad/s,
    // crossed 3 ms after a 100 °/s² start. The ramp fit puts the start
    // back to σ ≈ 8.7e-4/1.75·2/√21 s ≈ 0.02 samples: half a sample is
    // 20σ and still below the one-sample error of the threshold alone.
    let unit = UnitSpec::preset("mems").unwrap();
    for seed in [4, 5] {
        let (timed, samples) = common::simulated_log(&jittered(&plan(), seed), &unit, seed);
        assert!(check(&unit, &samples, &timed, 0.5), "seed {seed}");
    }
}

#[test]
fn missing_samples_at_the_edges() {
    let unit = UnitSpec::preset("nav").unwrap();
    let (timed, samples) = common::simulated_log(&jittered(&plan(), 11), &unit, 11);
    // First samples missing in operations 1, 2, 5; last ones in 1, 3, 4, 5.
    let head = [3, 5, 0, 0, 7];
    let tail = [4, 0, 6, 3, 2];
    let edited = drop_edges(&samples, &timed, &head, &tail);
    assert_eq!(edited.len(), samples.len() - 30);
    check(&unit, &edited, &timed, 1.0);
}

fn segment_error(plan_text: &str, samples: &[ImuSample]) -> String {
    let p = Plan::from_toml_str(plan_text, "edited").unwrap();
    let read = as_read(samples, 0.01);
    match segment(&p, ok(&read)) {
        Ok(s) => panic!("expected a mismatch, got\n{s}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn mismatches_say_what_did_not_match() {
    let unit = UnitSpec::preset("nav").unwrap();
    let (_, samples) = common::simulated_log(&jittered(&plan(), 21), &unit, 21);
    let cases: [(&str, &str, &str); 6] = [
        (
            "angle_deg = 90.0 }\n\n[[operation]]\norientation = \"E=+z",
            "angle_deg = 180.0 }\n\n[[operation]]\norientation = \"E=+z",
            "operation 2: found a turn of 90.0°, the plan says 180°",
        ),
        (
            "angle_deg = 0.0",
            "angle_deg = 45.0",
            "operation 4: no turn found",
        ),
        (
            "turn = { axis = \"U\", angle_deg = 180.0 }",
            "turn = { axis = \"U\", angle_deg = 0.0 }",
            "operation 1: found 1 turn(s) (180.0°), the plan says no turn (angle 0)",
        ),
        (
            "align_s = 40.0",
            "align_s = 100.0",
            "operation 4: only 0.000 s of data after align_s + pre_s = 100 s",
        ),
        (
            "rate_deg_s = 20.0",
            "rate_deg_s = 10.0",
            "operation 3: the turn at",
        ),
        (
            "pre_s = 5.0037",
            "pre_s = 5.0037\nnav_s = 100.0",
            "operation 2: only 30.0",
        ),
    ];
    for (from, to, expect) in cases {
        assert!(PLAN.contains(from), "{from}");
        let e = segment_error(&PLAN.replacen(from, to, 1), &samples);
        assert!(e.contains(expect), "{expect:?} not in:\n{e}");
    }
    // One operation more in the plan than in the log.
    let extra = format!("{PLAN}\n[[operation]]\norientation = \"E=+x N=+y U=+z\"\nturn = {{ axis = \"U\", angle_deg = 90.0 }}\n");
    let e = segment_error(&extra, &samples);
    assert!(
        e.contains("found 5 operations") && e.contains("the plan has 6"),
        "{e}"
    );
    assert!(e.contains("5: ") && e.contains("turn of 90.0°"), "{e}");
    // A gap inside an operation splits it.
    let mut cut = samples.clone();
    cut.remove(100);
    let e = segment_error(PLAN, &cut);
    assert!(e.contains("found 6 operations"), "{e}");
    assert!(matches!(
        segment(&plan(), std::iter::empty()),
        Err(SegmentError::Empty)
    ));
}

/// A MEMS unit on the default plan's geometry with the given turn
/// acceleration, sample rate and durations: calibrated (iterated, as the
/// MEMS preset needs) once with the simulator's timed plan and once with
/// the plan without times, segmented from the log. Returns, per
/// parameter, |estimate_untimed − estimate_timed| / σ_timed, and the
/// largest turn-start error of the segmentation (s).
fn untimed_against_timed(
    accel_deg_s2: f64,
    rate_hz: f64,
    align_s: f64,
    nav_s: f64,
    seed: u64,
) -> (Vec<f64>, f64) {
    use sinscal::calibration::{calibrate, CalibrationOptions};
    let plan = common::default_geometry(rate_hz, accel_deg_s2, align_s, nav_s);
    let unit = UnitSpec::preset("mems").unwrap();
    let (timed, samples) = common::simulated_log(&plan, &unit, seed);
    let seg =
        segment(&timed.without_times().unwrap(), ok(&samples)).unwrap_or_else(|e| panic!("{e}"));
    let start_error = seg
        .plan
        .operations
        .iter()
        .zip(&timed.operations)
        .map(|(f, t)| (f.turn_start() - t.turn_start()).abs())
        .fold(0.0, f64::max);
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.max_iterations = 5;
    let cal = |p: &Plan| {
        calibrate(p, &unit, &opts, || Ok::<_, LogError>(ok(&samples)))
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let (a, b) = (cal(&timed), cal(&seg.plan));
    let z = sinscal::imu::Param::BASE
        .iter()
        .map(|&p| (b.estimate()[p.index()] - a.estimate()[p.index()]).abs() / a.sigma(p))
        .collect();
    (z, start_error)
}

fn check_untimed(accels: &[f64], rate_hz: f64, align_s: f64, nav_s: f64) {
    for (i, &acc) in accels.iter().enumerate() {
        let (z, start_error) = untimed_against_timed(acc, rate_hz, align_s, nav_s, 40 + i as u64);
        let (worst, name) = z
            .iter()
            .zip(sinscal::imu::Param::BASE)
            .map(|(z, p)| (*z, p.name()))
            .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a });
        eprintln!(
            "{acc} °/s², {rate_hz} Hz: turn starts within {:.2} ms; worst |Δ|/σ = {worst:.3} ({name})",
            start_error * 1e3
        );
        // The bound: untimed within 0.2σ of timed for every parameter.
        assert!(worst < 0.2, "{acc} °/s²: {name} moved {worst:.3} σ");
    }
}

/// The untimed plan calibrates a MEMS unit as the timed one does.
/// CI version: the two extreme accelerations on a shortened plan
/// (align 60 s, nav 30 s, 100 Hz).
#[test]
fn untimed_mems_calibration_matches_timed_short() {
    check_untimed(&[10.0, 100.0], 100.0, 60.0, 30.0);
}

/// Full version: the default plan's durations and rate, 10 to 100 °/s².
/// cargo test --release -p sinscal --test tests -- --ignored segment::untimed
#[test]
#[ignore = "ten MEMS calibrations at 400 Hz, ~40 s on 2 cores: cargo test --release -p sinscal --test tests -- --ignored segment::untimed_mems_calibration_matches_timed_full; measured: 10 °/s² 0.061σ (turn starts within 1.64 ms), 20: 0.004σ, 30: 0.003σ, 50: 0.002σ, 100 °/s²: 0.003σ"]
fn untimed_mems_calibration_matches_timed_full() {
    check_untimed(&[10.0, 20.0, 30.0, 50.0, 100.0], 400.0, 300.0, 120.0);
}
