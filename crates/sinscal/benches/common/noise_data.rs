//! The 10-million-sample static log of the noise benches (about 7 h at
//! 400 Hz): a MEMS-like unit with white noise, bias random walk and
//! quantization on every axis, Earth rate and gravity as the mean.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use sinscal::io::{BinLogWriter, ImuSample};
use sinscal::sim::AxisNoise;

pub const N: usize = 10_000_000;
pub const DT: f64 = 1.0 / 400.0;

pub fn samples() -> impl Iterator<Item = ImuSample> {
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let (n_g, n_a) = (0.3f64.to_radians() / 60.0, 5e-4);
    let mut gyro: Vec<AxisNoise> = (0..3)
        .map(|_| AxisNoise::new(0.0, 1e-6, 1e-7, DT, &mut r))
        .collect();
    let mut accel: Vec<AxisNoise> = (0..3)
        .map(|_| AxisNoise::new(0.0, 1e-5, 1e-6, DT, &mut r))
        .collect();
    (1..=N).map(move |i| {
        let mut z = || -> f64 { StandardNormal.sample(&mut r) };
        let mut w = [0.0; 3];
        let mut v = [0.0; 3];
        for j in 0..3 {
            w[j] = n_g * DT.sqrt() * z() + 4e-5 * DT;
            v[j] = n_a * DT.sqrt() * z() + if j == 2 { 9.81 * DT } else { 0.0 };
        }
        let mut dtheta = Vector3::zeros();
        let mut dv = Vector3::zeros();
        for j in 0..3 {
            dtheta[j] = gyro[j].apply(w[j], &mut r);
            dv[j] = accel[j].apply(v[j], &mut r);
        }
        ImuSample {
            t: i as f64 * DT,
            dt: DT,
            dtheta,
            dv,
        }
    })
}

/// `target/noise-bench-10M.bin`, written on first use.
pub fn binary_log() -> std::path::PathBuf {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/noise-bench-10M.bin");
    if !path.exists() {
        let mut w = BinLogWriter::create(&path, false).unwrap();
        for s in samples() {
            w.write(&s).unwrap();
        }
        w.commit().unwrap();
    }
    path
}
