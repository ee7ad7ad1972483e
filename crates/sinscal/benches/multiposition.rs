//! Issue 10's speed goal: calibrating a 100 Hz, ~1000 s log of the
//! 19-position plan (plans/multiposition-19.toml, one operation of 18
//! body-axis turns) end to end: reading the CSV log and the telescopic
//! filter (27 parameters, nav preset, one pass). Also from memory (the
//! filter alone) and, for the untimed plan, with the segmentation pass.
//!
//! `cargo bench -p sinscal --bench multiposition -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, Criterion};
use sinscal::calibration::{calibrate, CalibrationOptions};
use sinscal::imu::UnitSpec;
use sinscal::io::{open_log, ImuCsvWriter, ImuSample, LogError};
use sinscal::plan::Plan;
use sinscal::sim;

fn bench(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    let untimed = Plan::from_path(&path).expect("plan");
    let plan = sim::timed_plan(&untimed);
    let unit = UnitSpec::preset("nav").expect("preset");
    let truth = sim::draw_truth(&plan, &unit, 7);
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("imu.csv");
    let mut w = ImuCsvWriter::create(&csv).expect("csv");
    let mut samples: Vec<ImuSample> = Vec::new();
    sim::simulate(&plan, &unit, &truth, 7, |s| {
        samples.push(*s);
        w.write(s)
    })
    .expect("simulate");
    w.commit().expect("commit");
    let opts = CalibrationOptions::for_unit(&unit);
    let mut g = c.benchmark_group("multiposition_19");
    g.sample_size(10);
    g.bench_function("calibrate_csv_end_to_end", |b| {
        b.iter(|| {
            calibrate(&plan, &unit, &opts, || open_log(&csv, None))
                .expect("calibrate")
                .posterior
                .estimate[0]
        })
    });
    g.bench_function("calibrate_from_memory", |b| {
        b.iter(|| {
            calibrate(&plan, &unit, &opts, || {
                Ok::<_, LogError>(samples.iter().copied().map(Ok))
            })
            .expect("calibrate")
            .posterior
            .estimate[0]
        })
    });
    g.bench_function("segment_and_calibrate_csv", |b| {
        b.iter(|| {
            let seg = sinscal::segment::segment(&untimed, open_log(&csv, None).expect("open"))
                .expect("segment");
            calibrate(&seg.plan, &unit, &opts, || open_log(&csv, None))
                .expect("calibrate")
                .posterior
                .estimate[0]
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
