//! Log reading throughput: the CSV and binary readers over the same
//! samples (a default-plan-like stream at 400 Hz), side by side, and a
//! foreign CSV read through a log description (rates in deg/s and g, time
//! in ms, `;`-separated: the column map, the unit conversions and the units
//! check).
//!
//! `cargo bench -p sinscal --bench log_reading -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::Vector3;
use sinscal::io::{
    open_log, open_log_with, BinLogWriter, ImuCsvReader, ImuCsvWriter, ImuSample, LogOptions,
    LogSpec, LogWriter,
};

/// A logger's CSV: mean rates, its own units and column names.
const MAPPED_SPEC: &str = r#"
format = "csv"
samples = "rates"
delimiter = ";"
time = { column = "time_ms", unit = "ms" }
gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
accel = { columns = ["ax", "ay", "az"], unit = "g" }
"#;

/// 200 000 samples (500 s at 400 Hz) with realistic magnitudes: the
/// simulator writes the same shortest round-trip decimals.
fn samples() -> Vec<ImuSample> {
    let dt = 0.0025;
    (1..=200_000)
        .map(|i| {
            let t = i as f64 * dt;
            let a = (i as f64 * 0.37).sin();
            let b = (i as f64 * 0.11).cos();
            ImuSample {
                t,
                dt,
                dtheta: Vector3::new(5.0e-8 * a, 4.6e-8 * b, 1.87e-7 + 1e-9 * a),
                dv: Vector3::new(2.5e-6 * b, -6.5e-6 * a, 2.4536e-2 + 1e-6 * b),
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let s = samples();
    let csv = dir.path().join("imu.csv");
    let bin = dir.path().join("imu.bin");
    let mut w = ImuCsvWriter::create(&csv).expect("csv");
    let mut b = BinLogWriter::create(&bin, false).expect("bin");
    for x in &s {
        w.write(x).expect("write");
        b.write(x).expect("write");
    }
    w.commit().expect("commit");
    b.commit().expect("commit");
    let spec = LogSpec::from_toml_str(MAPPED_SPEC, "bench.toml").expect("spec");
    let mapped = dir.path().join("logger.csv");
    let mut m = LogWriter::create_mapped(&mapped, &spec).expect("mapped");
    for x in &s {
        m.write(x).expect("write");
    }
    m.commit().expect("commit");
    let mut g = c.benchmark_group("log_reading");
    g.sample_size(10);
    let bytes = std::fs::metadata(&mapped).expect("size").len();
    g.throughput(Throughput::Bytes(bytes));
    let opts = LogOptions {
        spec: Some(spec),
        ..LogOptions::default()
    };
    g.bench_function("mapped_csv", |bch| {
        bch.iter(|| {
            open_log_with(&mapped, &opts)
                .expect("open")
                .0
                .map(|r| r.expect("ok").t)
                .sum::<f64>()
        })
    });
    for (name, path) in [("csv", &csv), ("binary", &bin)] {
        let bytes = std::fs::metadata(path).expect("size").len();
        g.throughput(Throughput::Bytes(bytes));
        g.bench_with_input(BenchmarkId::new("open_log", name), path, |bch, p| {
            bch.iter(|| {
                open_log(p, None)
                    .expect("open")
                    .map(|r| r.expect("ok").t)
                    .sum::<f64>()
            })
        });
    }
    let bytes = std::fs::metadata(&csv).expect("size").len();
    g.throughput(Throughput::Bytes(bytes));
    g.bench_function("csv_same_thread", |bch| {
        bch.iter(|| {
            ImuCsvReader::open(&csv, None)
                .expect("open")
                .map(|r| r.expect("ok").t)
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
