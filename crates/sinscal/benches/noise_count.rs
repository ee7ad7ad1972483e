//! The noise analysis of the 10-million-sample bench log, phase by phase,
//! for timing on a shared machine (CPU seconds of this process beside the
//! wall time) and for `valgrind --tool=callgrind` instruction counts.
//!
//! ```text
//! cargo bench -p sinscal --bench noise_count --no-run
//! B=$(ls -t target/release/deps/noise_count-* | grep -v '\.d$' | head -1)
//! $B after     # read the binary log into memory, then time the analysis
//! $B read      # time reading the binary log and the analysis together
//! /usr/bin/time -v $B read   # peak resident memory
//! ```
//!
//! The log is `target/noise-bench-10M.bin` (written on first use, as by the
//! `noise` bench).

use std::time::Instant;

use sinscal::noise::{self, NoiseOptions};

#[path = "common/noise_data.rs"]
mod noise_data;

/// User + system CPU seconds of this process so far (/proc/self/stat).
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 (utime, stime, in clock ticks of 1/100 s) are the
    // 12th and 13th after ')'.
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok());
    tick(11)
        .zip(tick(12))
        .map_or(f64::NAN, |(u, s)| (u + s) / 100.0)
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

fn main() {
    let mode = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .unwrap_or_else(|| "after".into());
    let path = noise_data::binary_log();
    let opts = NoiseOptions {
        nominal_dt: Some(noise_data::DT),
        ..NoiseOptions::default()
    };
    let (w0, c0) = (Instant::now(), cpu_s());
    let report = match mode.as_str() {
        "read" => {
            let s = sinscal::io::open_log(&path, Some(noise_data::DT)).unwrap();
            noise::analyse(s, "bench", None, &opts).unwrap()
        }
        _ => {
            let s = sinscal::io::open_log(&path, Some(noise_data::DT)).unwrap();
            let collected = noise::collect(s, "bench", None, &opts).unwrap();
            let (w1, c1) = (Instant::now(), cpu_s());
            println!(
                "read into memory: wall {:.3} s, cpu {:.2} s",
                w1.duration_since(w0).as_secs_f64(),
                c1 - c0
            );
            let (w0, c0) = (w1, c1);
            let r = collected.analyse(&opts).unwrap();
            println!(
                "analysis after read: wall {:.3} s, cpu {:.2} s, load {}",
                w0.elapsed().as_secs_f64(),
                cpu_s() - c0,
                load()
            );
            r
        }
    };
    println!(
        "{mode}: total wall {:.3} s, cpu {:.2} s, load {}; {} samples, {} tau, gyro_x white {:.4e}",
        w0.elapsed().as_secs_f64(),
        cpu_s() - c0,
        load(),
        report.samples,
        report.sensors[0].tau.len(),
        report.sensors[0]
            .fit
            .as_ref()
            .map_or(f64::NAN, |f| f.get(noise::Term::White).value)
    );
}
