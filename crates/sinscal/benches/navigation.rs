//! Throughput of the two stages that touch every IMU sample, side by side:
//! the truth simulator and the strapdown navigator (alignment + navigation
//! of all operations, `run_plan`), on the default 14-operation plan with the
//! navigation-grade preset at 400 Hz and τ = 120 s (about 2.4 million
//! samples), the navigator again with an observer that sees every step (as
//! the filter's model does), plus the strapdown step alone over the
//! navigation phases.
//! Criterion reports elements/s = IMU samples per second, on one core (all
//! of them are sequential).
//!
//! Goal: ≥ 25 million strapdown steps per second per core;
//! instruction counts per step: `benches/strapdown_count.rs`.
//!
//! The second group, `binary_log`, is the other navigation goal: the same
//! default-plan samples written as a sinscal binary log (the format
//! `sinscal convert` writes), then (a) `read`: the log read alone
//! (`open_log`, every sample taken) and (b) `navigate`: read and navigated
//! (`open_log` into `run_plan`, what `sinscal navigate` does less its 10 Hz
//! CSV), side by side in one run. The goal is navigate ≤ 1.5 × read; the
//! ratio of the two times is the figure (both read from the page cache, the
//! reader on a thread of its own as in the CLI).
//!
//! Run: `cargo bench --bench navigation` (one group:
//! `cargo bench --bench navigation -- binary_log`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};

use sinscal::imu::UnitSpec;
use sinscal::io::{open_log, BinLogWriter, ImuSample};
use sinscal::nav::{run_plan, NavError, NavObserver, NavOptions, NavRecord, Navigator, StepView};
use sinscal::plan::Plan;
use sinscal::sim;

/// An observer that does nothing with the output, except hand each 10 Hz
/// record to `black_box` so that the optimizer cannot drop the navigation
/// whose result nobody reads.
struct Discard;

impl NavObserver for Discard {
    type Error = NavError;
    fn wants_steps(&self) -> bool {
        false
    }
    fn on_output(&mut self, record: &NavRecord) -> Result<(), NavError> {
        black_box(record);
        Ok(())
    }
}

/// Hands each step's attitude and each 10 Hz record to `black_box`.
struct SeeSteps;

impl NavObserver for SeeSteps {
    type Error = NavError;
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
        black_box(step.attitude_before());
        Ok(())
    }
    fn on_output(&mut self, record: &NavRecord) -> Result<(), NavError> {
        black_box(record);
        Ok(())
    }
}

fn benches(c: &mut Criterion) {
    let plan = Plan::default_plan();
    let unit = UnitSpec::preset("nav").expect("the nav preset exists");
    let seed = 1;
    let truth = sim::draw_truth(&plan, &unit, seed);

    // Simulate once into memory; the navigator then reads from RAM.
    let mut samples: Vec<ImuSample> = Vec::new();
    let run = sim::simulate(&plan, &unit, &truth, seed, |s| {
        samples.push(*s);
        Ok::<(), ()>(())
    })
    .expect("the in-memory sink cannot fail");
    let timed_plan = run.plan;
    let n = samples.len() as u64;
    eprintln!(
        "default plan: {} operations, {n} samples at {} Hz, tau = {} s",
        timed_plan.operations.len(),
        timed_plan.sample_rate_hz,
        timed_plan.operations[0].nav_s()
    );

    let mut group = c.benchmark_group("default_plan");
    group
        .throughput(Throughput::Elements(n))
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(15));

    group.bench_function("simulate", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            sim::simulate(&plan, &unit, &truth, seed, |s| {
                acc += s.dv.z;
                Ok::<(), ()>(())
            })
            .expect("the sink cannot fail");
            black_box(acc)
        })
    });

    group.bench_function("navigate", |b| {
        b.iter(|| {
            run_plan(
                &timed_plan,
                black_box(&samples).iter().copied().map(Ok),
                NavOptions::default(),
                &mut Discard,
            )
            .expect("the simulated log navigates")
        })
    });

    // The same with an observer that sees every step (and so the attitude
    // matrix before it), as the filter's model does in `calibrate` and in
    // the Monte Carlo study.
    group.bench_function("navigate_seeing_steps", |b| {
        b.iter(|| {
            run_plan(
                &timed_plan,
                black_box(&samples).iter().copied().map(Ok),
                NavOptions::default(),
                &mut SeeSteps,
            )
            .expect("the simulated log navigates")
        })
    });

    // The strapdown step alone, over the navigation phases only (about 30 %
    // of the samples; the rest is alignment, which only sums increments):
    // one navigator per operation, started on the true attitude.
    let phases: Vec<_> = timed_plan
        .operations
        .iter()
        .enumerate()
        .map(|(k, op)| {
            let tol = 0.25 / timed_plan.sample_rate_hz;
            let steps: Vec<ImuSample> = samples
                .iter()
                .filter(|s| s.t > op.nav_start() + tol && s.t <= op.end() + tol)
                .copied()
                .collect();
            let attitude = sim::true_attitude(&timed_plan, &truth, k, op.nav_start());
            (attitude, steps)
        })
        .collect();
    let n_steps: usize = phases.iter().map(|p| p.1.len()).sum();
    eprintln!("navigation phases: {n_steps} strapdown steps");
    group.throughput(Throughput::Elements(n_steps as u64));
    group.bench_function("strapdown_steps", |b| {
        b.iter(|| {
            for (attitude, steps) in &phases {
                let mut nav = Navigator::new(timed_plan.site, timed_plan.gravity, attitude);
                for s in black_box(steps) {
                    nav.step(s);
                }
                black_box(nav.v);
            }
        })
    });

    group.finish();

    // Reading a default-plan binary log alone, and reading it into the
    // navigator, side by side.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("imu.bin");
    let mut writer = BinLogWriter::create(&path, false).expect("the binary log");
    for s in &samples {
        writer.write(s).expect("written");
    }
    writer.commit().expect("committed");
    let mut group = c.benchmark_group("binary_log");
    group
        .throughput(Throughput::Elements(n))
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    group.bench_function("read", |b| {
        b.iter(|| {
            open_log(&path, None)
                .expect("the log opens")
                .map(|s| s.expect("the log reads").dv.z)
                .sum::<f64>()
        })
    });
    group.bench_function("navigate", |b| {
        b.iter(|| {
            run_plan(
                &timed_plan,
                open_log(&path, None).expect("the log opens"),
                NavOptions::default(),
                &mut Discard,
            )
            .expect("the log navigates")
        })
    });
    group.finish();
}

criterion_group!(navigation, benches);
criterion_main!(navigation);
