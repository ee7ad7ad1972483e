//! Instruction counts for `valgrind --tool=callgrind` (repeatable on a
//! shared machine, unlike a timing). Three programs in one binary:
//!
//! - `R` (a number): the strapdown step alone, the navigator over the
//!   navigation phase of the default plan's first operation (turn + 10 s,
//!   6 520 steps) `100 × R` times, compiled for the baseline x86-64 (SSE2).
//! - `avx2 R`: the same loop compiled for AVX2, as `run_plan` runs the step
//!   on a CPU that has it (the numbers are the same bit for bit).
//! - `plan R`: `run_plan` over the whole first operation (alignment, turn,
//!   10 s of rest) `100 × R` times, with an observer that only looks at the
//!   10 Hz outputs.
//! - `plan-steps R`: the same with an observer that also asks for every
//!   step (and so for the attitude matrix before it), as the filter's model
//!   does in `calibrate` and in the Monte Carlo study.
//! - `write PATH` once, then `read PATH R` and `navigate PATH R`: the
//!   default plan (τ = 120 s, 2.4 M samples) as a sinscal binary log; read
//!   alone (`open_log`, every sample taken) or read and navigated
//!   (`open_log` into `run_plan`, as `sinscal navigate` does without its
//!   CSV output) `R` times. Callgrind counts the reader's thread too, so
//!   the ratio navigate/read is one of CPU work (two threads' together),
//!   not of wall time.
//!
//! The difference of the counts at two repeat numbers, divided by the
//! difference of the steps (samples), is the cost of one step (sample):
//!
//! ```text
//! cargo bench --bench strapdown_count --no-run
//! B=$(ls -t target/release/deps/strapdown_count-* | grep -v '\.d$' | head -1)
//! cg() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | grep -E 'refs|steps|samples'; }
//! cg $B 1; cg $B 3                      # the step
//! cg $B avx2 1; cg $B avx2 3            # the step, AVX2
//! cg $B plan 1; cg $B plan 3            # run_plan
//! cg $B plan-steps 1; cg $B plan-steps 3
//! $B write /tmp/dp.bin
//! cg $B read /tmp/dp.bin 1; cg $B read /tmp/dp.bin 2
//! cg $B navigate /tmp/dp.bin 1; cg $B navigate /tmp/dp.bin 2
//! ```

use std::hint::black_box;
use std::path::Path;

use sinscal::imu::UnitSpec;
use sinscal::io::{open_log, BinLogWriter, ImuSample};
use sinscal::nav::{run_plan, NavError, NavObserver, NavOptions, NavRecord, Navigator, StepView};
use sinscal::plan::Plan;
use sinscal::sim;

/// Hands each 10 Hz record to `black_box` and wants nothing else.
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

fn first_operation() -> (Plan, Vec<ImuSample>) {
    // The first operation: its turn and 10 s of navigation after it.
    let plan = sim::timed_plan(&Plan::default_plan().with_nav_time(10.0).unwrap());
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 1);
    let end = plan.operations[0].end() + 0.25 / plan.sample_rate_hz;
    let mut samples: Vec<ImuSample> = Vec::new();
    sim::simulate(&plan, &unit, &truth, 1, |s| {
        if s.t <= end {
            samples.push(*s);
        }
        Ok::<(), ()>(())
    })
    .unwrap();
    (plan, samples)
}

/// Hands each step and 10 Hz record to `black_box`.
struct SeeSteps;

impl NavObserver for SeeSteps {
    type Error = NavError;
    fn on_step(&mut self, step: &StepView<'_>) -> Result<(), NavError> {
        black_box(step.quaternion_before);
        Ok(())
    }
    fn on_output(&mut self, record: &NavRecord) -> Result<(), NavError> {
        black_box(record);
        Ok(())
    }
}

#[inline(always)]
fn step_loop(nav: &mut Navigator, steps: &[ImuSample]) {
    for s in black_box(steps) {
        nav.step(s);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_loop_avx2(nav: &mut Navigator, steps: &[ImuSample]) {
    step_loop(nav, steps)
}

fn steps(repeats: usize, avx2: bool) {
    #[cfg(target_arch = "x86_64")]
    assert!(
        !avx2 || std::arch::is_x86_feature_detected!("avx2"),
        "no AVX2 here"
    );
    #[cfg(not(target_arch = "x86_64"))]
    assert!(!avx2, "AVX2 is x86-64's");
    let (plan, samples) = first_operation();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 1);
    let op = &plan.operations[0];
    let tol = 0.25 / plan.sample_rate_hz;
    let steps: Vec<ImuSample> = samples
        .into_iter()
        .filter(|s| s.t > op.nav_start() + tol && s.t <= op.end() + tol)
        .collect();
    let attitude = sim::true_attitude(&plan, &truth, 0, op.nav_start());
    let mut v = 0.0;
    for _ in 0..100 * repeats {
        let mut nav = Navigator::new(plan.site, plan.gravity, &attitude);
        if avx2 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2 (asserted above).
            unsafe {
                step_loop_avx2(&mut nav, &steps)
            };
        } else {
            step_loop(&mut nav, &steps);
        }
        v += nav.v.x;
    }
    println!("{} steps x {}: {v:e}", steps.len(), 100 * repeats);
}

fn plan_runs<O: NavObserver<Error = NavError>>(repeats: usize, observer: &mut O) {
    let (plan, samples) = first_operation();
    let mut first = plan.clone();
    first.operations.truncate(1);
    for _ in 0..100 * repeats {
        run_plan(
            &first,
            black_box(&samples).iter().copied().map(Ok),
            NavOptions::default(),
            observer,
        )
        .unwrap();
    }
    let op = &first.operations[0];
    println!(
        "{} samples ({} navigation steps) x {}",
        samples.len(),
        ((op.end() - op.nav_start()) * first.sample_rate_hz).round(),
        100 * repeats
    );
}

fn default_plan() -> Plan {
    sim::timed_plan(&Plan::default_plan())
}

fn write(path: &Path) {
    let plan = default_plan();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 7);
    let mut w = BinLogWriter::create(path, false).unwrap();
    let run = sim::simulate(&plan, &unit, &truth, 7, |s| w.write(s)).unwrap();
    w.commit().unwrap();
    assert_eq!(run.plan.operations.len(), plan.operations.len());
    println!("{} samples -> {}", run.samples, path.display());
}

fn read(path: &Path, repeats: usize) {
    let mut n = 0usize;
    let mut acc = 0.0;
    for _ in 0..repeats {
        for s in open_log(path, None).unwrap() {
            acc += s.unwrap().t;
            n += 1;
        }
    }
    println!("{n} samples read: {acc:e}");
}

fn navigate(path: &Path, repeats: usize) {
    let plan = default_plan();
    for _ in 0..repeats {
        run_plan(
            &plan,
            open_log(path, None).unwrap(),
            NavOptions::default(),
            &mut Discard,
        )
        .unwrap();
    }
    println!("navigated {repeats} times");
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let num = |i: usize| -> usize { args.get(i).and_then(|a| a.parse().ok()).unwrap_or(1) };
    match args.first().map(String::as_str) {
        Some("plan") => plan_runs(num(1), &mut Discard),
        Some("plan-steps") => plan_runs(num(1), &mut SeeSteps),
        Some("avx2") => steps(num(1), true),
        Some("write") => write(Path::new(&args[1])),
        Some("read") => read(Path::new(&args[1]), num(2)),
        Some("navigate") => navigate(Path::new(&args[1]), num(2)),
        _ => steps(num(0), false),
    }
}
