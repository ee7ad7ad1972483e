//! The navigation's unit tests: the step hook, the AVX2 build against the
//! baseline, the log's faults in either phase, Shepperd's conversion.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::run::run_plan_body;
use super::*;
use crate::io::ImuSample;

/// The 24 proper signed permutation matrices (axis-aligned attitudes).
fn axis_aligned() -> Vec<Matrix3<f64>> {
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
        for signs in 0..8 {
            let mut c = Matrix3::zeros();
            for (row, &col) in p.iter().enumerate() {
                c[(row, col)] = if signs & (1 << row) != 0 { -1.0 } else { 1.0 };
            }
            if c.determinant() > 0.0 {
                out.push(c);
            }
        }
    }
    out
}

/// Records every step and the outputs; wants the steps.
#[derive(Default)]
struct StepCounter {
    inner: RecordCollector,
    steps: Vec<usize>,
}

impl NavObserver for StepCounter {
    type Error = NavError;
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
        // The attitude handed over is the navigator's before the step:
        // a rotation matrix to rounding.
        let c = step.attitude_before();
        assert!((c * c.transpose() - Matrix3::identity()).abs().max() < 1e-14);
        self.steps.push(step.op);
        Ok(())
    }
    fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), NavError> {
        self.inner.on_alignment(op, a)
    }
    fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
        self.inner.on_output(r)
    }
}

#[test]
fn step_hook_sees_every_navigation_sample_and_changes_nothing() {
    let (plan, samples) = simulated_default_plan(2.0, 3, f64::INFINITY);
    let mut plain = RecordCollector::default();
    assert!(!plain.wants_steps() && !NoObserver.wants_steps());
    run_plan(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut plain,
    )
    .unwrap();
    let mut counted = StepCounter::default();
    let mut none = NoObserver;
    let mut fan = FanOut {
        first: &mut counted,
        second: &mut none,
    };
    assert!(fan.wants_steps());
    run_plan(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut fan,
    )
    .unwrap();
    // Whether `on_step` is called or not, the navigation is the same.
    assert_eq!(plain.records, counted.inner.records);
    assert_eq!(plain.alignments, counted.inner.alignments);
    // One step per sample whose midpoint lies in (nav_start, end]: on
    // the sample grid, (end − nav_start)·rate of them per operation.
    for (k, op) in plan.operations.iter().enumerate() {
        let expected = ((op.end() - op.nav_start()) * plan.sample_rate_hz).round() as usize;
        let got = counted.steps.iter().filter(|&&o| o == k).count();
        assert_eq!(got, expected, "operation {k}");
    }
}

/// An observer that wants the steps up to a navigation time only.
#[derive(Default)]
struct StepsUntil {
    until: f64,
    seen: Vec<(usize, f64)>,
}

impl NavObserver for StepsUntil {
    type Error = NavError;
    fn steps_until(&self, _op: usize) -> f64 {
        self.until
    }
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
        self.seen.push((step.op, step.t_nav));
        Ok(())
    }
}

#[test]
fn an_observer_sees_the_steps_up_to_the_time_it_asks_for() {
    let (plan, samples) = simulated_default_plan(2.0, 3, f64::INFINITY);
    let until = 1.5;
    let mut all = StepsUntil {
        until: f64::INFINITY,
        ..Default::default()
    };
    run_plan(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut all,
    )
    .unwrap();
    let mut part = StepsUntil {
        until,
        ..Default::default()
    };
    run_plan(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut part,
    )
    .unwrap();
    // Exactly the steps at or before the time, in every operation.
    let expected: Vec<_> = all.seen.iter().copied().filter(|s| s.1 <= until).collect();
    assert!(!expected.is_empty() && expected.len() < all.seen.len());
    assert_eq!(part.seen, expected);
    // A fan-out asks for what either of the observers that want steps asks.
    let (mut a, mut b) = (
        StepsUntil {
            until: 1.0,
            ..Default::default()
        },
        StepsUntil {
            until: 3.0,
            ..Default::default()
        },
    );
    let fan = FanOut {
        first: &mut a,
        second: &mut b,
    };
    assert_eq!(fan.steps_until(0), 3.0);
    let (mut a, mut none) = (
        StepsUntil {
            until: 1.0,
            ..Default::default()
        },
        NoObserver,
    );
    let fan = FanOut {
        first: &mut a,
        second: &mut none,
    };
    assert_eq!(fan.steps_until(0), 1.0);
    let (mut x, mut y) = (NoObserver, NoObserver);
    assert_eq!(
        FanOut {
            first: &mut x,
            second: &mut y
        }
        .steps_until(0),
        f64::NEG_INFINITY
    );
}

/// The default plan with `nav_time` s of navigation, the nav unit simulated
/// with `seed`: the timed plan and the samples up to time `until`.
fn simulated_default_plan(
    nav_time: f64,
    seed: u64,
    until: f64,
) -> (crate::plan::Plan, Vec<ImuSample>) {
    let plan = crate::plan::Plan::default_plan()
        .with_nav_time(nav_time)
        .unwrap();
    let unit = crate::imu::UnitSpec::preset("nav").unwrap();
    let truth = crate::sim::draw_truth(&plan, &unit, seed);
    let mut samples = Vec::new();
    let run = crate::sim::simulate(&plan, &unit, &truth, seed, |s| {
        if s.t <= until {
            samples.push(*s);
        }
        Ok::<(), ()>(())
    })
    .unwrap();
    (run.plan, samples)
}

/// The default plan with `nav_time` s of navigation, simulated for the
/// nav unit with `seed`, cut to its first two operations: the timed plan
/// and the samples up to 1 s after the second operation's end.
fn first_two_operations(nav_time: f64, seed: u64) -> (crate::plan::Plan, Vec<ImuSample>) {
    let plan = crate::plan::Plan::default_plan()
        .with_nav_time(nav_time)
        .unwrap();
    let end = crate::sim::timed_plan(&plan).operations[1].end() + 1.0;
    let (mut plan, samples) = simulated_default_plan(nav_time, seed, end);
    plan.operations.truncate(2);
    (plan, samples)
}

/// The AVX2 build of `run_plan` (taken on this CPU when it has AVX2)
/// against the baseline x86-64 build of the same code: every record,
/// alignment and the attitude handed to every step are the same bit for
/// bit, over the first two operations of the default plan (their turns
/// and 30 s of rest each). Without AVX2 both calls would take the
/// baseline build: the test is skipped with a notice.
#[test]
fn avx2_and_baseline_builds_agree_to_the_bit() {
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    if !avx2 {
        eprintln!("skipped: no AVX2 on this CPU, run_plan takes the baseline build");
        return;
    }
    #[derive(Default)]
    struct Everything {
        inner: RecordCollector,
        attitudes: Vec<Matrix3<f64>>,
    }
    impl NavObserver for Everything {
        type Error = NavError;
        fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
            self.attitudes.push(step.attitude_before());
            Ok(())
        }
        fn on_alignment(&mut self, op: usize, a: &Alignment) -> Result<(), NavError> {
            self.inner.on_alignment(op, a)
        }
        fn on_output(&mut self, r: &NavRecord) -> Result<(), NavError> {
            self.inner.on_output(r)
        }
    }
    let (plan, samples) = first_two_operations(30.0, 5);
    let mut fast = Everything::default();
    run_plan(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut fast,
    )
    .unwrap();
    let mut base = Everything::default();
    run_plan_body(
        &plan,
        samples.iter().copied().map(Ok),
        NavOptions::default(),
        &mut base,
    )
    .unwrap();
    assert_eq!(fast.inner.alignments.len(), 2);
    assert!(fast.attitudes.len() > 20_000, "{}", fast.attitudes.len());
    assert_eq!(fast.inner.records, base.inner.records);
    assert_eq!(fast.inner.alignments, base.inner.alignments);
    assert_eq!(fast.attitudes, base.attitudes);
}

/// The log's faults are found wherever they fall, with the alignment
/// and the navigation running in loops of their own: a gap inside
/// the alignment and inside the navigation (with the times around it),
/// a log that stops inside an operation, an operation with no samples.
#[test]
fn gaps_and_missing_data_are_found_in_either_phase() {
    let (plan, samples) = first_two_operations(5.0, 2);
    let run_on = |log: &[ImuSample]| {
        run_plan(
            &plan,
            log.iter().copied().map(Ok),
            NavOptions::default(),
            &mut NoObserver,
        )
    };
    run_on(&samples).expect("the whole log navigates");
    let op = &plan.operations[0];
    let index_at = |t: f64| samples.iter().position(|s| s.t >= t).unwrap();
    // Ten samples taken out in the middle of the alignment, then in the
    // middle of the navigation (after the turn).
    for t in [op.start + 0.5 * op.align_s, op.end() - 2.0] {
        let i = index_at(t);
        let mut log = samples.clone();
        log.drain(i..i + 10);
        match run_on(&log) {
            Err(NavError::Gap { op: 1, from, to }) => {
                assert_eq!(from, samples[i - 1].t);
                assert_eq!(to, samples[i + 10].t - samples[i + 10].dt);
            }
            other => panic!("gap at {t} s: {other:?}"),
        }
    }
    // The log stops 1 s before the end of the first operation.
    let log = &samples[..index_at(op.end() - 1.0)];
    assert!(
        matches!(run_on(log), Err(NavError::Incomplete { op: 1, .. })),
        "{:?}",
        run_on(log)
    );
    // The log stops before the second operation starts.
    let log = &samples[..index_at(op.end() + 0.1)];
    assert!(
        matches!(run_on(log), Err(NavError::MissingOperation { op: 2, .. })),
        "{:?}",
        run_on(log)
    );
}

#[test]
fn shepperd_round_trips_every_axis_aligned_attitude() {
    let all = axis_aligned();
    assert_eq!(all.len(), 24);
    for c in all {
        let back = quaternion_from_dcm(&c).to_rotation_matrix().into_inner();
        // Exact entries 0, ±1: only the rounding of √ and the products.
        assert!((back - c).abs().max() < 1e-15, "{c} -> {back}");
    }
}

#[test]
fn shepperd_round_trips_rotations_near_180_degrees() {
    // Angles within 1e-9 rad of 180° about assorted axes, where the
    // trace is -1 and the scalar part vanishes.
    for (i, axis) in [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.3, -0.8, 0.52),
        Vector3::new(-0.1, 0.2, 0.97),
    ]
    .iter()
    .enumerate()
    {
        for angle in [std::f64::consts::PI, std::f64::consts::PI - 1e-9, 3.0] {
            let c = Rotation3::from_scaled_axis(axis.normalize() * angle).into_inner();
            let back = quaternion_from_dcm(&c).to_rotation_matrix().into_inner();
            assert!((back - c).abs().max() < 1e-15, "case {i}, angle {angle}");
        }
    }
}
