//! Speed goal: calibrating a 100 Hz, ~1000 s log of the
//! 19-position plan (plans/multiposition-19.toml, one operation of 18
//! body-axis turns) with 31 parameters (nav-31 preset, one pass) end to
//! end: reading the log (the project's CSV, and its binary format) and the
//! telescopic filter; goal ≤ 0.5 s. Beside it, in the same run: the 27
//! parameters from CSV, the filter alone from memory, and, for the untimed
//! plan, the segmentation pass.
//!
//! `cargo bench -p sinscal --bench multiposition -- --warm-up-time 1 --measurement-time 5`
//!
//! Measured at load average 13 on the 2-core machine shared with other
//! builds (so wall times are inflated): 31 parameters from CSV
//! 261 ms, from binary 210 ms, from memory 169 ms; 27 from CSV 241 ms;
//! segmentation + calibration of the 27 from CSV 312 ms (criterion medians).

use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion};
use sinscal::calibration::{calibrate, CalibrationOptions};
use sinscal::imu::UnitSpec;
use sinscal::io::{open_log, BinLogWriter, ImuCsvWriter, ImuSample, LogError};
use sinscal::plan::Plan;
use sinscal::sim;

/// A simulated log of `plan` with the `preset` unit (seed 7), written as
/// CSV and binary into `dir`, and held in memory.
struct Log {
    unit: UnitSpec,
    csv: PathBuf,
    bin: PathBuf,
    samples: Vec<ImuSample>,
}

fn simulate(plan: &Plan, preset: &str, dir: &Path) -> Log {
    let unit = UnitSpec::preset(preset).expect("preset");
    let truth = sim::draw_truth(plan, &unit, 7);
    let csv = dir.join(format!("{preset}.csv"));
    let bin = dir.join(format!("{preset}.bin"));
    let mut w = ImuCsvWriter::create(&csv).expect("csv");
    let mut b = BinLogWriter::create(&bin, false).expect("bin");
    let mut samples: Vec<ImuSample> = Vec::new();
    sim::simulate(plan, &unit, &truth, 7, |s| {
        samples.push(*s);
        w.write(s)?;
        b.write(s)
    })
    .expect("simulate");
    w.commit().expect("commit csv");
    b.commit().expect("commit bin");
    Log {
        unit,
        csv,
        bin,
        samples,
    }
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    let untimed = Plan::from_path(&path).expect("plan");
    let plan = sim::timed_plan(&untimed);
    let dir = tempfile::tempdir().expect("temp dir");
    let nav27 = simulate(&plan, "nav", dir.path());
    let nav31 = simulate(&plan, "nav-31", dir.path());
    let mut g = c.benchmark_group("multiposition_19");
    g.sample_size(10);
    let from_file = |log: &Log, file: &Path| {
        let opts = CalibrationOptions::for_unit(&log.unit);
        calibrate(&plan, &log.unit, &opts, || open_log(file, None))
            .expect("calibrate")
            .posterior
            .estimate[0]
    };
    g.bench_function("calibrate_31_csv_end_to_end", |b| {
        b.iter(|| from_file(&nav31, &nav31.csv))
    });
    g.bench_function("calibrate_31_binary_end_to_end", |b| {
        b.iter(|| from_file(&nav31, &nav31.bin))
    });
    g.bench_function("calibrate_31_from_memory", |b| {
        let opts = CalibrationOptions::for_unit(&nav31.unit);
        b.iter(|| {
            calibrate(&plan, &nav31.unit, &opts, || {
                Ok::<_, LogError>(nav31.samples.iter().copied().map(Ok))
            })
            .expect("calibrate")
            .posterior
            .estimate[0]
        })
    });
    g.bench_function("calibrate_27_csv_end_to_end", |b| {
        b.iter(|| from_file(&nav27, &nav27.csv))
    });
    g.bench_function("segment_and_calibrate_27_csv", |b| {
        let opts = CalibrationOptions::for_unit(&nav27.unit);
        b.iter(|| {
            let seg =
                sinscal::segment::segment(&untimed, open_log(&nav27.csv, None).expect("open"))
                    .expect("segment");
            calibrate(&seg.plan, &nav27.unit, &opts, || open_log(&nav27.csv, None))
                .expect("calibrate")
                .posterior
                .estimate[0]
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
