//! Where one run of the Monte Carlo study (`sinscal compare`, the default
//! sweep: default plan, τ up to 3600 s, `nav` unit) spends its time, stage
//! by stage, on one core: the simulator alone, the navigator alone (with an
//! observer that does nothing), the navigator with the filter's model and
//! the information filter, with the original algorithm's observer, and both
//! (what a run does). The log is simulated into memory first, so the stages
//! after the first do not include the simulator. Prints wall and CPU time
//! of each stage (CPU time is what to trust on a shared machine).
//!
//! ```text
//! cargo bench --bench compare_run            # all stages, 1 repetition
//! cargo bench --bench compare_run -- sim 3   # one stage, 3 repetitions
//! cargo bench --bench compare_run -- nav 1 120   # τ up to 120 s only
//! ```
//!
//! Stages: `sim`, `stream` (the simulator on its own thread with the
//! hand-over to a consumer that only reads the samples), `nav`, `model`,
//! `slopes`, `run`. For instruction counts
//! run the binary under `valgrind --tool=callgrind` with one stage.

use std::hint::black_box;
use std::time::Instant;

use sinscal::calibration::{filter_setup, model_noise};
use sinscal::compare::{Study, StudyConfig, WindowedInformation};
use sinscal::errmodel::ModelBuilder;
use sinscal::imu::UnitSpec;
use sinscal::io::ImuSample;
use sinscal::nav::{run_plan, NavError, NavObserver, NavOptions, NavRecord};
use sinscal::original::SlopeObserver;
use sinscal::plan::Plan;
use sinscal::sim;

struct Discard;

impl NavObserver for Discard {
    type Error = NavError;
    fn on_output(&mut self, record: &NavRecord) -> Result<(), NavError> {
        black_box(record);
        Ok(())
    }
}

/// CPU time of this process (user + system), s.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the file, 12 and 13 here.
    (ticks(11) + ticks(12)) / 100.0
}

fn timed(name: &str, reps: usize, samples: usize, mut f: impl FnMut()) {
    let (w0, c0) = (Instant::now(), cpu_s());
    for _ in 0..reps {
        f();
    }
    let (wall, cpu) = (
        w0.elapsed().as_secs_f64() / reps as f64,
        (cpu_s() - c0) / reps as f64,
    );
    println!(
        "{name:>7}: {wall:7.3} s wall, {cpu:7.3} s CPU per run ({:.1} ns CPU per sample)",
        cpu / samples as f64 * 1e9
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let stage = args.first().map(String::as_str).unwrap_or("all");
    let reps: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    // A third argument shortens the sweep to the τ up to it (for callgrind).
    let longest: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(3600.0);
    let taus: Vec<f64> = [30.0, 60.0, 120.0, 300.0, 600.0, 1200.0, 2400.0, 3600.0]
        .into_iter()
        .filter(|&t| t <= longest)
        .collect();
    let unit = UnitSpec::preset("nav").expect("preset");
    let study = Study::prepare(StudyConfig::new(Plan::default_plan(), unit, taus, 2, 1))
        .expect("the default study prepares");
    let plan = &study.timed;
    let unit = &study.config.unit;
    let seed = study.run_seed(0);
    let truth = sim::draw_truth(plan, unit, seed);
    let mut samples: Vec<ImuSample> = Vec::new();
    sim::simulate(plan, unit, &truth, seed, |s| {
        samples.push(*s);
        Ok::<(), ()>(())
    })
    .expect("in memory");
    let n = samples.len();
    println!(
        "one run: {} operations, {n} samples at {} Hz (τ ≤ {longest} s)",
        plan.operations.len(),
        plan.sample_rate_hz
    );
    let opts = &study.config.options;
    let nav = NavOptions {
        mode: opts.alignment,
        check_units: true,
    };
    let log = || samples.iter().copied().map(Ok);
    let want = |s: &str| stage == "all" || stage == s;
    if want("sim") {
        timed("sim", reps, n, || {
            let mut acc = 0.0;
            sim::simulate(plan, unit, &truth, seed, |s| {
                acc += s.dv.z;
                Ok::<(), ()>(())
            })
            .expect("no error");
            black_box(acc);
        });
    }
    if want("stream") {
        // The simulator on its own thread as `compare` runs it, with the
        // hand-over of the samples (`sim::with_stream`) to a consumer that
        // only reads them.
        timed("stream", reps, n, || {
            let acc = sim::with_stream(plan, unit, &truth, seed, |s| {
                s.map(|r| r.expect("simulated").dv.z).sum::<f64>()
            });
            black_box(acc);
        });
    }
    if want("nav") {
        timed("nav", reps, n, || {
            run_plan(plan, log(), nav, &mut Discard).expect("navigates");
        });
    }
    let setup = filter_setup(plan, unit, opts.gravity_measurement);
    if want("model") {
        timed("model", reps, n, || {
            let mut info = WindowedInformation::new(&setup, study.windows.cutoffs.clone());
            let mut builder =
                ModelBuilder::new(plan, opts.alignment, model_noise(plan, unit), &mut info)
                    .split_rests_at(&study.windows.cutoffs);
            run_plan(plan, log(), nav, &mut builder).expect("navigates");
            black_box(info.posterior(0).expect("posterior"));
        });
    }
    if want("slopes") {
        timed("slopes", reps, n, || {
            let mut slopes =
                SlopeObserver::new(plan, unit, opts.alignment, study.windows.cutoffs.clone());
            run_plan(plan, log(), nav, &mut slopes).expect("navigates");
            black_box(slopes.finish().expect("slopes"));
        });
    }
    if want("run") {
        timed("run", reps, n, || {
            black_box(study.run_windows_on(log()).expect("runs"));
        });
    }
}
