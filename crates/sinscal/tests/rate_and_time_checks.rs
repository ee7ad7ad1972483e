//! A log's time stamps against what else says how long its samples are: a
//! stated sample rate (the caller's, a log description's) must match the
//! interval of the first records, a `dt` column must match the time since
//! the previous sample (unless that step is a gap) and add up with the
//! stamps since the last gap, each to the precision the stamps are written
//! with; and a log whose times float32 cannot
//! resolve is not written in the PSINS float32 layout, whose reader would
//! refuse it.

use std::io::Cursor;
use std::path::Path;

use sinscal::io::psins::float32_time_limit;
use sinscal::io::stream::{IntervalSource, LogOptions};
use sinscal::io::{
    open_log_with, BinLogWriter, ImuCsvReader, ImuSample, LogError, LogFormat, LogSpec, LogSummary,
    PsinsWriter,
};

use crate::common;

const HEADER: &str = "t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z";

/// A row at rest (z up) of a sample `h` long ending at the time `t` (as
/// written), with the `dt` cell when given.
fn row(t: &str, h: f64, dt: Option<&str>) -> String {
    let mut r = format!("{t},1e-9,2e-9,{:e},0,0,{:e}", 7.3e-5 * h, 9.80665 * h);
    if let Some(d) = dt {
        r.push(',');
        r.push_str(d);
    }
    r
}

/// The native CSV of `rows`, with a dt column when `with_dt`.
fn csv(rows: &[String], with_dt: bool) -> String {
    let mut s = HEADER.to_string();
    if with_dt {
        s.push_str(",dt");
    }
    s.push('\n');
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

/// `n` rows at `rate_hz` from `t0`, their times written by `time` (the
/// time of sample i is t0 + i / rate_hz), their dt by `dt` when given.
fn rows(
    n: usize,
    t0: f64,
    rate_hz: f64,
    time: impl Fn(f64) -> String,
    dt: Option<&dyn Fn(usize) -> String>,
) -> Vec<String> {
    (1..=n)
        .map(|i| {
            let t = t0 + i as f64 / rate_hz;
            let d = dt.map(|f| f(i));
            row(&time(t), 1.0 / rate_hz, d.as_deref())
        })
        .collect()
}

/// Reads a CSV text as `mem.csv`: every sample and the summary, or the
/// first error as text.
fn read(text: &str, opts: &LogOptions) -> Result<(Vec<ImuSample>, LogSummary), String> {
    let r = ImuCsvReader::from_reader(Cursor::new(text.as_bytes().to_vec()), "mem.csv", opts)
        .map_err(|e| e.to_string())?;
    let report = r.report();
    let got: Result<Vec<_>, LogError> = r.collect();
    Ok((got.map_err(|e| e.to_string())?, report.get()))
}

/// Reads the log at `path` with `opts`: every sample, or the first error.
fn read_path(path: &Path, opts: &LogOptions) -> Result<Vec<ImuSample>, String> {
    let (samples, _) = open_log_with(path, opts).map_err(|e| e.to_string())?;
    samples
        .collect::<Result<Vec<_>, LogError>>()
        .map_err(|e| e.to_string())
}

/// The interval stated by `--sample-rate-hz` at `hz`.
fn stated(hz: f64) -> LogOptions {
    LogOptions {
        nominal_dt: Some(1.0 / hz),
        nominal_source: Some("--sample-rate-hz".into()),
        ..LogOptions::default()
    }
}

/// The error of `r`, which must be one.
fn error<T>(r: Result<T, String>) -> String {
    match r {
        Ok(_) => panic!("expected an error, the log was read"),
        Err(e) => e,
    }
}

fn assert_mentions(what: &str, message: &str, fragments: &[&str]) {
    for f in fragments {
        assert!(message.contains(f), "{what}: '{f}' missing from: {message}");
    }
}

/// The same samples in a binary log with dt, at `path`.
fn write_binary(path: &Path, samples: &[ImuSample]) {
    let mut w = BinLogWriter::create(path, true).unwrap();
    for s in samples {
        w.write(s).unwrap();
    }
    w.commit().unwrap();
}

// ------------------------------------------------------ the stated rate

#[test]
fn a_stated_rate_the_time_stamps_contradict_is_refused_naming_both_rates() {
    let dir = tempfile::tempdir().unwrap();
    let plain = |t: f64| format!("{t}");
    let log = csv(&rows(200, 0.0, 100.0, plain, None), false);
    // A 100 Hz log stated to be 1000 Hz would give every sample 1 ms (each
    // one after a "gap"): refused, whoever stated it and whatever the format.
    let e = error(read(&log, &stated(1000.0)));
    assert_mentions(
        "CSV, --sample-rate-hz",
        &e,
        &[
            "mem.csv",
            "1000 Hz",
            "stated by --sample-rate-hz",
            "100 Hz",
            "0.01 s",
            "leave the rate out",
        ],
    );
    // Four times too slow is refused too (it hides every one-sample gap).
    let e = error(read(&log, &stated(25.0)));
    assert_mentions("CSV, 25 Hz", &e, &["25 Hz", "100 Hz"]);
    // The rate of a log description beside the log.
    let path = dir.path().join("imu.csv");
    std::fs::write(&path, &log).unwrap();
    let spec = dir.path().join("imu.csv.toml");
    std::fs::write(&spec, "sample_rate_hz = 1000.0\n").unwrap();
    let e = error(read_path(&path, &LogOptions::default()));
    assert_mentions(
        "log description",
        &e,
        &[
            "imu.csv",
            "1000 Hz",
            "sample_rate_hz in",
            "imu.csv.toml",
            "100 Hz",
        ],
    );
    std::fs::remove_file(&spec).unwrap();
    // The same samples as a binary log, and as PSINS float32 (whose every
    // record gets the stated interval).
    let samples = read(&log, &LogOptions::default()).unwrap().0;
    let bin = dir.path().join("imu.bin");
    write_binary(&bin, &samples);
    let e = error(read_path(&bin, &stated(1000.0)));
    assert_mentions("binary", &e, &["imu.bin", "1000 Hz", "100 Hz"]);
    let ps = dir.path().join("imu.psins");
    let mut w = PsinsWriter::create(&ps).unwrap();
    for s in &samples {
        w.write(s).unwrap();
    }
    w.finish().unwrap().persist().unwrap();
    let e = error(read_path(&ps, &stated(1000.0)));
    assert_mentions(
        "PSINS",
        &e,
        &["imu.psins", "1000 Hz", "100 Hz", "PSINS log needs one"],
    );
    let got = read_path(&ps, &stated(100.0)).unwrap();
    assert_eq!(got.len(), samples.len());
}

#[test]
fn a_stated_rate_is_accepted_within_clock_drift_and_the_stamps_rounding() {
    // 100 Hz stated for 100 Hz: the stated interval is every first
    // sample's and after-gap sample's.
    let plain = |t: f64| format!("{t}");
    let log = csv(&rows(200, 0.0, 100.0, plain, None), false);
    let (s, sum) = read(&log, &stated(100.0)).unwrap();
    assert_eq!(sum.interval_source, IntervalSource::Given);
    assert_eq!(s[0].dt, 0.01);
    // A sensor clock 50 ppm fast against the clock stamping it.
    let drift = csv(&rows(200, 0.0, 100.005, plain, None), false);
    assert!(read(&drift, &stated(100.0)).is_ok());
    // 0.5 % off is not drift: refused (the tolerance is 0.1 %).
    let off = csv(&rows(200, 0.0, 100.5, plain, None), false);
    let e = error(read(&off, &stated(100.0)));
    assert_mentions("0.5 % off", &e, &["100 Hz", "100.5 Hz", "1.0e-5 s"]);
    // Stamps rounded to 1 ms at 400 Hz step by 2 or 3 ms; their mean over
    // the first 64 differences is 2.5 ms to their rounding (1 ms / 64).
    let ms = |t: f64| format!("{t:.3}");
    let coarse = csv(&rows(400, 10.0, 400.0, ms, None), false);
    assert!(read(&coarse, &stated(400.0)).is_ok());
    error(read(&coarse, &stated(1000.0)));
    // A gap among the first records is left out of the mean.
    let mut gapped = rows(20, 0.0, 100.0, plain, None);
    gapped.extend(rows(100, 5.0, 100.0, plain, None));
    let (_, sum) = read(&csv(&gapped, false), &stated(100.0)).unwrap();
    assert_eq!(sum.gap_count, 1);
}

#[test]
fn a_simulated_log_reads_at_its_plans_rate_and_is_refused_at_another() {
    let plan = common::default_geometry(400.0, 100.0, 30.0, 10.0);
    let unit = sinscal::imu::UnitSpec::preset("nav").unwrap();
    let samples = common::simulated_samples(&plan, &unit, 3);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.csv");
    let mut w = sinscal::io::ImuCsvWriter::create(&path).unwrap();
    for s in &samples[..4000] {
        w.write(s).unwrap();
    }
    w.commit().unwrap();
    // (Each dt is read as the difference of the stamps, so only the
    // times and the count are compared.)
    let got = read_path(&path, &stated(400.0)).unwrap();
    assert_eq!(got.len(), 4000);
    assert!(got.iter().zip(&samples).all(|(a, b)| a.t == b.t));
    let e = error(read_path(&path, &stated(100.0)));
    assert_mentions("simulated", &e, &["sim.csv", "100 Hz", "400 Hz"]);
}

// ------------------------------------------------------- the dt column

#[test]
fn a_dt_column_that_contradicts_the_stamps_is_refused_naming_line_and_values() {
    // Stamps written to 1 µs: their spacing is known to 1e-6 s.
    let micro = |t: f64| format!("{t:.6}");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "one dt of 0.02 where the stamps step by 0.01",
            csv(
                &rows(
                    100,
                    0.0,
                    100.0,
                    micro,
                    Some(&|i| if i == 5 { "0.02".into() } else { "0.01".into() }),
                ),
                true,
            ),
            vec![
                "mem.csv: line 6, column 'dt': '0.02' does not match the time stamps",
                "(t 0.04 s → 0.05 s), 0.01 s",
                "0.01",
                "overlap",
            ],
        ),
        (
            "every dt 0.0101 where the stamps step by 0.01",
            csv(
                &rows(100, 0.0, 100.0, micro, Some(&|_| "0.0101".into())),
                true,
            ),
            vec!["line 3, column 'dt': '0.0101'", "0.01", "overlap"],
        ),
        (
            "dt half the spacing, and the step is no gap",
            csv(
                &rows(100, 0.0, 100.0, micro, Some(&|_| "0.005".into())),
                true,
            ),
            vec!["line 3, column 'dt': '0.005'", "shorter", "no gap"],
        ),
        (
            "a dt of 0.0099 where the stamps step by 0.01",
            csv(
                &rows(
                    100,
                    0.0,
                    100.0,
                    micro,
                    Some(&|i| {
                        if i == 40 {
                            "0.0099".into()
                        } else {
                            "0.01".into()
                        }
                    }),
                ),
                true,
            ),
            vec!["line 41, column 'dt': '0.0099'", "shorter"],
        ),
    ];
    // Stamps written to 0.01 s cannot tell 0.0101 from 0.01 in one step,
    // but the dt since the first sample add up to 1 % more than the stamps
    // advance.
    let hundredths = |t: f64| format!("{t}");
    let sum = csv(
        &rows(1000, 0.0, 100.0, hundredths, Some(&|_| "0.0101".into())),
        true,
    );
    let e = error(read(&sum, &LogOptions::default()));
    assert_mentions(
        "the sum of dt",
        &e,
        &[
            "column 'dt': '0.0101' does not add up with the time stamps",
            "the dt after line 2 (t = 0.01 s)",
            "dt is 1 % too long",
        ],
    );
    for (what, text, fragments) in cases {
        let e = error(read(&text, &LogOptions::default()));
        assert_mentions(what, &e, &fragments);
    }
    // The binary log names the record and the field; a CSV read through a
    // column map names its dt column.
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("dt.bin");
    // (Stamps of many digits: the binary log is judged by the shortest
    // decimals of its values, as the CSV of them would be.)
    let samples: Vec<ImuSample> = (1..=100)
        .map(|i| ImuSample {
            t: std::f64::consts::PI + i as f64 * 0.01,
            dt: if i == 7 { 0.011 } else { 0.01 },
            dtheta: nalgebra::Vector3::new(1e-9, 2e-9, 7.3e-7),
            dv: nalgebra::Vector3::new(0.0, 0.0, 0.0980665),
        })
        .collect();
    write_binary(&bin, &samples);
    let e = error(read_path(&bin, &LogOptions::default()));
    assert_mentions(
        "binary",
        &e,
        &[
            "dt.bin",
            "record 7, field 'dt': 0.011 does not match the time stamps",
        ],
    );
    let mapped = dir.path().join("bench.csv");
    let mut text = "time_ms;wx;wy;wz;ax;ay;az;period_ms\n".to_string();
    for i in 1..=200 {
        // Stamps in whole ms: 11.5 ms is beyond their rounding (1 ms).
        let period = if i == 150 { "11.5" } else { "10" };
        text.push_str(&format!("{};0;0;0.004;0;0;1;{period}\n", 10 * i));
    }
    std::fs::write(&mapped, text).unwrap();
    let spec = LogSpec::from_toml_str(
        "delimiter = \";\"\nsamples = \"rates\"\n\
         time = { column = \"time_ms\", unit = \"ms\" }\n\
         gyro = { columns = [\"wx\", \"wy\", \"wz\"], unit = \"deg/s\" }\n\
         accel = { columns = [\"ax\", \"ay\", \"az\"], unit = \"g\" }\n\
         dt = { column = \"period_ms\", unit = \"ms\" }\n",
        "bench.toml",
    )
    .unwrap();
    let opts = LogOptions {
        spec: Some(spec),
        ..LogOptions::default()
    };
    let e = error(read_path(&mapped, &opts));
    assert_mentions(
        "column map",
        &e,
        &[
            "bench.csv: line 151, column 'period_ms': '0.0115'",
            "0.01 s",
        ],
    );
}

#[test]
fn a_dt_column_within_the_precision_of_the_stamps_is_read_as_written() {
    // Stamps rounded to 1 ms at 400 Hz (steps of 2 and 3 ms) with the
    // interval 2.5 ms: the stamps cannot tell better, so this is no error.
    let ms = |t: f64| format!("{t:.3}");
    let coarse = csv(
        &rows(400, 10.0, 400.0, ms, Some(&|_| "0.0025".into())),
        true,
    );
    let (s, sum) = read(&coarse, &LogOptions::default()).unwrap();
    assert!(s.iter().all(|x| x.dt == 0.0025));
    assert_eq!(sum.gap_count, 0);
    // 300 Hz stamps written to 1 µs, dt as its shortest decimal.
    let micro = |t: f64| format!("{t:.6}");
    let third = csv(
        &rows(
            600,
            0.0,
            300.0,
            micro,
            Some(&|_| format!("{}", 1.0 / 300.0)),
        ),
        true,
    );
    assert!(read(&third, &LogOptions::default()).is_ok());
    // Intervals that vary (a jittering sensor clock) and stamps summed in
    // f64 from them, written exactly.
    let mut t = 100.0;
    let jitter: Vec<String> = (0..500)
        .map(|i| {
            let d = 0.01 + 1e-5 * ((i * 7919) % 13) as f64;
            t += d;
            row(&format!("{t}"), d, Some(&format!("{d}")))
        })
        .collect();
    let jittered = csv(&jitter, true);
    let (s, _) = read(&jittered, &LogOptions::default()).unwrap();
    assert_eq!(s.len(), 500);
    // A sensor clock 50 ppm slow against the clock stamping it, the dt
    // written to 0.1 µs: within the drift allowed.
    let slow = csv(
        &rows(2000, 0.0, 100.0, micro, Some(&|_| "0.0100005".into())),
        true,
    );
    assert!(read(&slow, &LogOptions::default()).is_ok());
    // A step of more than 1.5 intervals with time left uncovered is a gap,
    // listed as one, not a dt error.
    let plain = |t: f64| format!("{t}");
    let mut gapped = rows(50, 0.0, 100.0, plain, Some(&|_| "0.01".into()));
    gapped.extend(rows(50, 3.0, 100.0, plain, Some(&|_| "0.01".into())));
    let (_, sum) = read(&csv(&gapped, true), &LogOptions::default()).unwrap();
    assert_eq!(sum.gap_count, 1);
    assert_eq!(sum.gaps[0].line, 52);
    // Converted to the binary log, each is judged as its CSV was.
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("coarse", &coarse),
        ("third", &third),
        ("jittered", &jittered),
    ] {
        let samples = read(text, &LogOptions::default()).unwrap().0;
        let bin = dir.path().join(format!("{name}.bin"));
        write_binary(&bin, &samples);
        assert_eq!(
            read_path(&bin, &LogOptions::default()).unwrap(),
            samples,
            "{name}"
        );
    }
}

// ----------------------------------------------------- PSINS float32 time

/// Samples at rest at `rate_hz` from `t0` (the time of sample i is
/// t0 + i / rate_hz).
fn rest_samples(n: usize, t0: f64, rate_hz: f64) -> Vec<ImuSample> {
    let h = 1.0 / rate_hz;
    (1..=n)
        .map(|i| ImuSample {
            t: t0 + i as f64 * h,
            dt: h,
            dtheta: nalgebra::Vector3::new(1e-9, 2e-9, 7.3e-5 * h),
            dv: nalgebra::Vector3::new(0.0, 0.0, 9.80665 * h),
        })
        .collect()
}

/// Writes `samples` as a PSINS log at `path`: the number of samples
/// written, or the error of the first that is refused.
fn write_psins(path: &Path, samples: &[ImuSample]) -> Result<usize, std::io::Error> {
    let mut w = PsinsWriter::create(path)?;
    for s in samples {
        w.write(s)?;
    }
    w.finish()?.persist()?;
    Ok(samples.len())
}

#[test]
fn float32_resolves_a_sample_interval_below_a_power_of_two() {
    // float32 has 24 significant bits: its step at t in [2^k, 2^(k+1)) is
    // 2^(k-23), finer than 0.01 s up to 2^17 s, than 2.5 ms up to 2^15 s,
    // and than 2^-7 s up to 2^16 s (from there it is 2^-7 s itself).
    assert_eq!(float32_time_limit(0.01), 131_072.0);
    assert_eq!(float32_time_limit(0.0025), 32_768.0);
    assert_eq!(float32_time_limit(1.0 / 128.0), 65_536.0);
}

#[test]
fn a_psins_log_is_not_written_past_the_time_float32_resolves() {
    let dir = tempfile::tempdir().unwrap();
    // At 100 Hz from 131 071.5 s: sample 50 is at 131 072 s, where float32
    // steps by 1/64 s.
    let samples = rest_samples(100, 131_071.5, 100.0);
    let path = dir.path().join("late.psins");
    let e = write_psins(&path, &samples).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
    let msg = e.to_string();
    assert_mentions(
        "beyond float32",
        &msg,
        &[
            "late.psins: record 50, field 't'",
            "131072 s",
            "0.01 s",
            "0.015625 s",
            "below 131072 s",
            "nothing is written",
            ".bin",
        ],
    );
    assert!(!path.exists(), "no output");
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "no temporary file left"
    );
    // Just below, the log is written and reads back on its grid.
    let fine = rest_samples(49, 131_071.5, 100.0);
    let path = dir.path().join("fine.psins");
    assert_eq!(write_psins(&path, &fine).unwrap(), 49);
    let opts = LogOptions {
        spec: Some(LogSpec::format_only(LogFormat::Psins, "test")),
        ..stated(100.0)
    };
    let got = read_path(&path, &opts).unwrap();
    assert_eq!(got.len(), 49);
    for (a, b) in got.iter().zip(&fine) {
        assert!((a.t - b.t).abs() < 1e-9, "{} vs {}", a.t, b.t);
    }
}

#[test]
fn a_psins_log_whose_times_float32_cannot_resolve_is_refused_saying_why() {
    // Records written by another tool: float32 times from 131 072 s at
    // 100 Hz, where consecutive times round to the same float32.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("other.psins");
    let mut bytes = Vec::new();
    for (i, s) in rest_samples(10, 131_072.0, 100.0).iter().enumerate() {
        // Noise of its own in each record (no two records are identical).
        let dv_z = s.dv.z + 1e-6 * i as f64;
        for x in [
            s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, dv_z, s.t,
        ] {
            bytes.extend_from_slice(&(x as f32).to_le_bytes());
        }
    }
    std::fs::write(&path, bytes).unwrap();
    let opts = LogOptions {
        spec: Some(LogSpec::format_only(LogFormat::Psins, "test")),
        ..stated(100.0)
    };
    let e = error(read_path(&path, &opts));
    assert_mentions(
        "float32 times",
        &e,
        &[
            "other.psins",
            "field 't': float32 cannot resolve the time",
            "0.015625 s",
            "does not increase",
        ],
    );
}

// ------------------------------------------------------ a plan's times

/// The default plan at 100 Hz (30 s alignments, 10 s navigations), its
/// first operation starting at `start_s` and the others after it.
fn plan_from(start_s: f64) -> Result<sinscal::plan::Plan, String> {
    let mut file = sinscal::plan::Plan::default_plan().to_file();
    file.bench.sample_rate_hz = 100.0;
    file.defaults.align_s = 30.0;
    file.defaults.nav_s = 10.0;
    for (i, o) in file.operations.iter_mut().enumerate() {
        o.start_s = (i == 0).then_some(start_s);
    }
    sinscal::plan::Plan::from_file(file, "far").map_err(|e| e.to_string())
}

#[test]
fn a_plan_whose_times_float64_cannot_resolve_at_its_rate_is_refused() {
    // float64 has 53 significant bits: its step at t in [2^k, 2^(k+1)) is
    // 2^(k-52), 2^-9 s (20 % of 0.01 s) at 1e13 s, 0.125 s at 1e15 s,
    // where consecutive stamps at 100 Hz no longer increase. It resolves
    // 0.01 s to 0.1 % below 2^36 s.
    assert_eq!(sinscal::plan::time_limit(0.01), 2f64.powi(36));
    for start in [1e13, 1e15, -1e15] {
        let e = error(plan_from(start));
        assert_mentions(
            &format!("start_s = {start}"),
            &e,
            &[
                "operation[1].start_s",
                "float64 steps by",
                "0.01 s",
                "68719476736 s",
            ],
        );
    }
    // Unix time (1.7e9 s, steps of 2.4e-7 s) is resolved: simulated, every
    // time increases by the interval to 0.1 %.
    let plan = plan_from(1.7e9).unwrap();
    let unit = sinscal::imu::UnitSpec::preset("nav").unwrap();
    let samples = common::simulated_samples(&plan, &unit, 3);
    let op = &plan.operations[0];
    let first: Vec<&ImuSample> = samples.iter().filter(|s| s.t <= op.end()).collect();
    assert!(first.len() > 1000);
    for w in first.windows(2) {
        let d = w[1].t - w[0].t;
        assert!(
            (d - 0.01).abs() <= 1e-3 * 0.01,
            "{} → {}: {d}",
            w[0].t,
            w[1].t
        );
    }
}
