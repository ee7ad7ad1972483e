//! Noise identification on a long static log: all six sensors of a
//! 10-million-sample log (about 7 h at 400 Hz), octave-spaced cluster times.
//!
//! - `after read`: Allan sums, kernels and fits from the increments in
//!   memory (goal: ≤ 1 s);
//! - `binary log`: reading the log from the binary format included (≤ 2 s).
//!
//! cargo bench -p sinscal --bench noise -- --warm-up-time 1 --measurement-time 5
//!
//! The binary log is left at `target/noise-bench-10M.bin` for a memory
//! measurement of the CLI: `/usr/bin/time -v target/release/sinscal noise
//! --imu target/noise-bench-10M.bin`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use sinscal::noise::{self, NoiseOptions};

#[path = "common/noise_data.rs"]
mod noise_data;
use noise_data::{samples, DT};

fn bench(c: &mut Criterion) {
    let opts = NoiseOptions {
        nominal_dt: Some(DT),
        ..NoiseOptions::default()
    };
    let path = noise_data::binary_log();
    let collected = noise::collect(samples().map(Ok), "bench", None, &opts).unwrap();
    let mut g = c.benchmark_group("noise, 6 sensors, 10M samples");
    g.sample_size(10);
    g.bench_function("after read", |b| {
        b.iter_batched(
            || collected.clone(),
            |c| c.analyse(&opts).unwrap(),
            BatchSize::PerIteration,
        )
    });
    drop(collected);
    g.bench_function("binary log", |b| {
        b.iter(|| {
            let s = sinscal::io::open_log(&path, Some(DT)).unwrap();
            noise::analyse(s, "bench", None, &opts).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
