//! Reading logs safely: the nominal interval from the median of the first
//! differences, every gap and duplicate listed with its line, a file cut
//! inside its last number, binary data given as CSV, samples beyond the
//! sensor range (an error naming the line, or replaced and counted), a
//! sample rate too low for the plan, plan sizes that would exhaust memory,
//! and a singular compensation. Table-driven where it fits: one row per
//! defect with the fragments its message must contain.

use std::io::Cursor;
use std::path::Path;

use sinscal::calibration::Compensator;
use sinscal::imu::{InstrumentErrors, Param, ParamVector, UnitSpec};
use sinscal::io::stream::{IntervalSource, LogOptions};
use sinscal::io::{open_log_with, ImuCsvReader, ImuSample, LogError, SampleBounds};
use sinscal::nav::{run_plan, NavObserver, NavOptions, NavRecord};
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common::plans::{turn, Bench};

const HEADER: &str = "t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z";

/// Rows at 400 Hz at rest (z up): line i + 2 holds sample i + 1.
fn rows(n: usize) -> Vec<String> {
    (1..=n)
        .map(|i| {
            format!(
                "{},1e-8,2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2",
                i as f64 * 0.0025
            )
        })
        .collect()
}

fn text(rows: &[String]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

/// Reads a CSV text with `opts`: the samples, or the first error.
fn read(
    text: &str,
    opts: &LogOptions,
) -> (
    Result<Vec<ImuSample>, String>,
    Option<sinscal::io::LogSummary>,
) {
    match ImuCsvReader::from_reader(Cursor::new(text.as_bytes().to_vec()), "mem.csv", opts) {
        Err(e) => (Err(e.to_string()), None),
        Ok(r) => {
            let report = r.report();
            let got: Result<Vec<_>, LogError> = r.collect();
            (got.map_err(|e| e.to_string()), Some(report.get()))
        }
    }
}

fn default_opts() -> LogOptions {
    LogOptions::default()
}

/// Sensor bounds of the default plan for the nav unit at 400 Hz.
fn nav_bounds() -> SampleBounds {
    let plan = Plan::default_plan();
    let u = UnitSpec::preset("nav").unwrap();
    SampleBounds::for_plan(&plan, u.vrw, u.arw, 0.0025)
}

struct Bad {
    what: &'static str,
    text: String,
    opts: LogOptions,
    expect: Vec<&'static str>,
}

fn bad(what: &'static str, text: String, opts: LogOptions, expect: &[&'static str]) -> Bad {
    Bad {
        what,
        text,
        opts,
        expect: expect.to_vec(),
    }
}

fn edit(n: usize, i: usize, row: &str) -> String {
    let mut r = rows(n);
    r[i] = row.to_string();
    text(&r)
}

fn bounded() -> LogOptions {
    LogOptions {
        bounds: Some(nav_bounds()),
        ..LogOptions::default()
    }
}

fn bad_cases() -> Vec<Bad> {
    let full = text(&rows(10));
    vec![
        bad(
            "cut inside the last number (head -c -5)",
            full[..full.len() - 5].to_string(),
            default_opts(),
            &[
                "mem.csv",
                "line 11, the last, does not end with a newline",
                "'2.451'",
                "cut off",
            ],
        ),
        bad(
            "last line complete but without a newline",
            full[..full.len() - 1].to_string(),
            default_opts(),
            &["line 11, the last", "'2.4516e-2'"],
        ),
        bad(
            "cut inside the first cell of the last line",
            format!("{full}0.02"),
            default_opts(),
            &["line 12, the last", "'0.02'"],
        ),
        bad(
            "binary data as CSV (ELF header)",
            "\u{7f}ELF\u{2}\u{1}\u{1}\0\0\0\0\0\0\0\0\0\u{3}\0>\0\u{1}\0\0\0\n".to_string(),
            default_opts(),
            &["line 1", "control bytes (binary data?)", "not a CSV log"],
        ),
        bad(
            "binary data without a newline",
            "\0".repeat(10_000),
            default_opts(),
            &["line 1", "control bytes", "not a CSV log"],
        ),
        bad(
            "a very long header",
            "t".repeat(10_000),
            default_opts(),
            &["line 1", "longer than 4096 bytes without a newline"],
        ),
        bad(
            "binary bytes in a data line",
            edit(
                5,
                2,
                "0.0075,1e-8,\u{1}\u{2}\u{3},1.8e-7,1e-6,-1e-6,2.4516e-2",
            ),
            default_opts(),
            &["line 4", "column 'dtheta_y'", "'\\x01\\x02\\x03'"],
        ),
        bad(
            "a huge cell is shown cut to 40 characters",
            edit(
                5,
                1,
                &format!(
                    "0.005,{},2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2",
                    "9".repeat(400) + "x"
                ),
            ),
            default_opts(),
            &["line 3", "column 'dtheta_x'", "…'"],
        ),
        bad(
            "a 1000 m/s spike",
            edit(10, 4, "0.0125,1e-8,2e-8,1.8e-7,1000,-1e-6,2.4516e-2"),
            bounded(),
            &[
                "line 6",
                "specific force |dv|/dt",
                "beyond the sensor range",
                "spike",
            ],
        ),
        bad(
            "a 1e308 value",
            edit(10, 6, "0.0175,1e-8,2e-8,1.8e-7,1e308,-1e-6,2.4516e-2"),
            bounded(),
            &["line 8", "specific force |dv|/dt = inf"],
        ),
        bad(
            "a gyro spike of 1 rad in one sample",
            edit(10, 2, "0.0075,1,2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2"),
            bounded(),
            &[
                "line 4",
                "angular rate |dtheta|/dt",
                "beyond the sensor range",
            ],
        ),
        bad(
            "a spike in the first sample cannot be replaced",
            edit(10, 0, "0.0025,1e-8,2e-8,1.8e-7,1000,-1e-6,2.4516e-2"),
            LogOptions {
                reject_outliers: true,
                ..bounded()
            },
            &["line 2", "beyond the sensor range"],
        ),
        bad(
            "a log at 1 Hz for a plan that needs 40 Hz",
            text(
                &(1..=100)
                    .map(|i| format!("{i},1e-8,2e-8,1.8e-7,1e-6,-1e-6,9.8"))
                    .collect::<Vec<_>>(),
            ),
            LogOptions {
                min_rate: Some((40.7, "the plan's turns".into())),
                ..default_opts()
            },
            &[
                "sample rate 1.0000 Hz",
                "median of the first 64 time differences",
                "below 40.7 Hz",
            ],
        ),
        bad(
            "repeated time with other values",
            edit(5, 2, "0.005,1e-8,2e-8,1.8e-7,1e-6,-1e-6,2.4517e-2"),
            default_opts(),
            &["line 4", "time 0.005 does not increase"],
        ),
        bad(
            "a cell with trailing garbage",
            edit(5, 2, "0.0075,1e-8x,2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2"),
            default_opts(),
            &["line 4", "column 'dtheta_x'", "'1e-8x'", "not a number"],
        ),
        bad(
            "a trailing comma",
            edit(5, 2, "0.0075,1e-8,2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2,"),
            default_opts(),
            &["line 4", "8 columns, expected 7"],
        ),
        bad(
            "a quoted number",
            edit(5, 2, "0.0075,\"1e-8\",2e-8,1.8e-7,1e-6,-1e-6,2.4516e-2"),
            default_opts(),
            &["line 4", "column 'dtheta_x'", "not a number"],
        ),
        bad(
            "a semicolon-separated row",
            edit(5, 2, "0.0075;1e-8;2e-8;1.8e-7;1e-6;-1e-6;2.4516e-2"),
            default_opts(),
            &["line 4", "column 't'", "not a number"],
        ),
        bad(
            "negative infinity",
            edit(5, 3, "0.01,1e-8,2e-8,-inf,1e-6,-1e-6,2.4516e-2"),
            default_opts(),
            &["line 5", "column 'dtheta_z'", "not finite"],
        ),
        bad(
            "only a header",
            format!("{HEADER}\n"),
            default_opts(),
            &["the log has no samples"],
        ),
    ]
}

#[test]
fn bad_logs_are_refused_naming_the_line() {
    let mut failures = Vec::new();
    for c in bad_cases() {
        let (got, _) = read(&c.text, &c.opts);
        match got {
            Ok(_) => failures.push(format!("{}: accepted", c.what)),
            Err(m) => {
                for e in &c.expect {
                    if !m.contains(e) {
                        failures.push(format!("{}: lacks {e:?}: {m}", c.what));
                    }
                }
                // A short message: never the bytes of a binary file.
                if m.len() > 600 {
                    failures.push(format!("{}: message of {} bytes", c.what, m.len()));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_interval_is_the_median_so_a_missing_second_sample_is_a_gap() {
    // `sed 3d`: the first difference is doubled; the median is not.
    let mut r = rows(200);
    r.remove(1);
    let (got, summary) = read(&text(&r), &default_opts());
    let s = got.unwrap();
    let sum = summary.unwrap();
    assert_eq!(sum.interval_source, IntervalSource::Median(64));
    assert!(
        (sum.nominal_dt - 0.0025).abs() < 1e-12,
        "{}",
        sum.nominal_dt
    );
    // The sample after the hole gets the nominal interval, and the hole is
    // listed with its line (line 3 now holds t = 0.0075).
    assert!((s[1].dt - 0.0025).abs() < 1e-12);
    assert_eq!(sum.gap_count, 1);
    assert_eq!(sum.gaps[0].line, 3);
    assert_eq!(sum.gaps[0].missing, 1);
    assert!((sum.gaps[0].after_t - 0.0025).abs() < 1e-12);
}

#[test]
fn every_gap_and_duplicate_is_listed_with_its_line() {
    let mut r = rows(400);
    // Holes of 1, 3 and 10 samples; duplicates of two rows.
    r.drain(300..310);
    r.drain(200..203);
    r.remove(100);
    r.insert(50, r[49].clone());
    r.insert(20, r[19].clone());
    let (got, summary) = read(&text(&r), &default_opts());
    let s = got.unwrap();
    let sum = summary.unwrap();
    assert_eq!(s.len(), 400 - 14);
    assert_eq!(sum.samples, 400 - 14);
    assert_eq!(sum.duplicate_count, 2);
    // Lines: header 1, row k at line k + 2; the inserted copies sit at rows
    // 20 and 51 (after the first insertion shifted row 50 to 51).
    assert_eq!(
        sum.duplicates.iter().map(|d| d.line).collect::<Vec<_>>(),
        vec![22, 53]
    );
    assert_eq!(sum.gap_count, 3);
    let missing: Vec<u64> = sum.gaps.iter().map(|g| g.missing).collect();
    assert_eq!(missing, vec![1, 3, 10]);
    // Each gap names the line of the sample after it.
    for g in &sum.gaps {
        let row = &text(&r)
            .lines()
            .nth(g.line as usize - 1)
            .unwrap()
            .to_string();
        let t: f64 = row.split(',').next().unwrap().parse().unwrap();
        assert!((t - 0.0025 - g.before_t).abs() < 1e-9, "{row} vs {g:?}");
    }
}

#[test]
fn a_spike_is_replaced_and_counted_when_asked() {
    let clean = rows(20);
    let mut r = clean.clone();
    r[10] = "0.0275,1e-8,2e-8,1.8e-7,1000,-1e-6,2.4516e-2".into();
    let opts = LogOptions {
        reject_outliers: true,
        ..bounded()
    };
    let (got, summary) = read(&text(&r), &opts);
    let s = got.unwrap();
    let sum = summary.unwrap();
    assert_eq!(s.len(), 20, "the time slot is kept");
    assert_eq!(sum.outlier_count, 1);
    assert_eq!(sum.outliers[0].line, 12);
    // Replaced by the previous sample's rates over its own dt: here the
    // same increments as the neighbours (all rows are alike).
    let (c, _) = read(&text(&clean), &default_opts());
    let c = c.unwrap();
    assert!((s[10].dv - c[10].dv).norm() < 1e-15);
    assert!((s[10].dtheta - c[10].dtheta).norm() < 1e-20);
}

#[test]
fn the_default_plan_bounds_pass_real_logs_of_both_presets() {
    // A MEMS log of the default turns (noise on) lies within the bounds
    // that navigate uses (the mems noise).
    let bench = Bench::at(400.0).gap_align_nav_s(2.0, 5.0, 5.0);
    let plan = bench.plan("t", &[turn("E=+y N=+z U=+x", "E", 180.0).tilt("N+45")]);
    for preset in ["nav", "mems"] {
        let unit = UnitSpec::preset(preset).unwrap();
        let truth = sim::draw_truth(&plan, &unit, 3);
        let b = SampleBounds::for_plan(&plan, unit.vrw, unit.arw, 0.0025);
        let mut worst = (0.0f64, 0.0f64);
        sim::simulate(&plan, &unit, &truth, 3, |s| {
            assert!(b.violation(s).is_none(), "{preset}: {s:?} beyond {b:?}");
            worst.0 = worst.0.max(s.dtheta.norm() / s.dt / b.max_rate_rad_s);
            worst.1 = worst.1.max(s.dv.norm() / s.dt / b.max_specific_force_m_s2);
            Ok::<(), ()>(())
        })
        .unwrap();
        // …and the bounds are tight enough to catch a 1000 m/s spike by far.
        assert!(worst.0 > 0.3 && worst.1 > 0.8, "{preset}: {worst:?}");
        assert!(1000.0 / 0.0025 > 1e4 * b.max_specific_force_m_s2);
    }
}

#[test]
fn standard_input_style_streams_keep_their_first_bytes() {
    // A pipe is read once: the sniffed bytes are replayed to the parser.
    let t = text(&rows(50));
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: no mkfifo here to make a pipe");
        return;
    }
    let writer = {
        let fifo = fifo.clone();
        let t = t.clone();
        std::thread::spawn(move || std::fs::write(fifo, t).unwrap())
    };
    let (samples, report) = open_log_with(&fifo, &LogOptions::default()).unwrap();
    let got: Vec<_> = samples.collect::<Result<_, _>>().unwrap();
    writer.join().unwrap();
    assert_eq!(got.len(), 50);
    assert_eq!(got[0].t, 0.0025);
    assert!(report.get().finished);
}

// ------------------------------------------------------------- the plan

fn plan_with(rate: f64, extra: &str) -> Result<Plan, String> {
    let text = sinscal::plan::DEFAULT_PLAN_TOML
        .replace(
            "sample_rate_hz = 400.0",
            &format!("sample_rate_hz = {rate:?}"),
        )
        .replace(
            "output_rate_hz = 10.0",
            &format!("output_rate_hz = {:?}", rate.min(10.0)),
        );
    let text = match extra {
        "" => text,
        e => text.replacen("align_s = 300.0", e, 1),
    };
    Plan::from_toml_str(&text, "p.toml").map_err(|e| e.to_string())
}

#[test]
fn durations_that_would_exhaust_memory_are_refused_with_the_size() {
    let cases: [(&str, &[&str]); 3] = [
        (
            "align_s = 1e12",
            &["operation[1].align_s", "218.3 TiB", "limit of 1.0 GiB"],
        ),
        ("align_s = 1e9", &["operation[1].align_s", "223.5 GiB"]),
        (
            "align_s = 1e308",
            &["operation[1].align_s", "expected an operation of at most"],
        ),
    ];
    for (edit, expect) in cases {
        let e = plan_with(400.0, edit).unwrap_err();
        for f in expect {
            assert!(e.contains(f), "{edit}: {f:?} not in {e}");
        }
    }
    let e = Plan::default_plan()
        .with_nav_time(1e9)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("operation[1].nav_s") && e.contains("223.5 GiB"),
        "{e}"
    );
    // A day is fine.
    assert!(Plan::default_plan().with_nav_time(86_400.0).is_ok());
}

#[test]
fn sample_rates_too_low_for_the_turns_are_refused_with_the_minimum() {
    let p = plan_with(1.0, "").unwrap();
    let e = p.check_sample_rate().unwrap_err().to_string();
    assert!(
        e.contains("bench.sample_rate_hz")
            && e.contains("1 Hz is below 40.7 Hz")
            && e.contains("expected at least 40.7 Hz"),
        "{e}"
    );
    let e = plan_with(10.0, "")
        .unwrap()
        .check_sample_rate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("10 Hz is below"), "{e}");
    // The grey zone warns; the default rate is clean.
    let w = plan_with(60.0, "").unwrap().check_sample_rate().unwrap();
    assert!(w.is_some_and(|w| w.contains("below") && w.contains("recommended")));
    assert_eq!(Plan::default_plan().check_sample_rate().unwrap(), None);
    let l = Plan::default_plan().sample_rate_limit();
    assert!(
        l.refuse_below_hz < l.warn_below_hz && l.warn_below_hz < 400.0,
        "{l:?}"
    );
}

/// Largest horizontal velocity of an error-free, noise-free unit over a
/// one-turn plan at `rate` Hz: the navigator's own error.
fn nav_error(rate: f64, axis: &str, w: f64, a: f64, angle: f64) -> (f64, Plan) {
    let bench = Bench::at(rate)
        .gap_align_nav_s(1.0, 2.0, 5.0)
        .turn_rate_accel(w, a)
        .output_rate_hz(5.0);
    let plan =
        sim::timed_plan(&bench.plan("t", &[turn("E=+x N=+y U=+z", axis, angle).tilt("N+30")]));
    let unit = UnitSpec::preset("ideal").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 0);
    // An ideal unit aligns exactly, so only the strapdown error is left.
    struct Max(f64);
    impl NavObserver for Max {
        type Error = sinscal::nav::NavError;
        fn on_output(&mut self, r: &NavRecord) -> Result<(), Self::Error> {
            self.0 = self.0.max(r.v_e.hypot(r.v_n));
            Ok(())
        }
    }
    let mut m = Max(0.0);
    sim::with_stream(&plan, &unit, &truth, 0, |s| {
        run_plan(&plan, s, NavOptions::default(), &mut m)
    })
    .unwrap();
    (m.0, plan)
}

#[test]
fn the_sculling_bound_covers_the_navigators_error() {
    // The bound of Plan::sample_rate_limit, g⊥·ω³·h³·T, against the error
    // of the navigator itself (self-alignment of an ideal unit is exact up
    // to the gyrocompassing of Earth rate: its error stays ≪ the bound).
    for (rate, axis, w, a, angle) in [
        (25.0, "E", 30.0, 100.0, 180.0),
        (25.0, "E", 60.0, 100.0, 180.0),
        (50.0, "E", 30.0, 1000.0, 180.0),
        (25.0, "N", 15.0, 50.0, 720.0),
    ] {
        let (err, plan) = nav_error(rate, axis, w, a, angle);
        let p = &plan.operations[0].steps[0].profile;
        let h = 1.0 / rate;
        let bound = plan.gravity * p.coast_rate.powi(3) * h.powi(3) * p.duration();
        assert!(
            err < bound,
            "{rate} Hz {axis} {w}°/s: error {err:e} above the bound {bound:e}"
        );
        assert!(
            err > bound / 100.0,
            "{rate} Hz: bound {bound:e} far above the error {err:e}"
        );
    }
}

// ------------------------------------------------------- the compensator

#[test]
fn a_singular_compensation_is_an_error() {
    let mut p = ParamVector::zeros();
    p[Param::SAx.index()] = -1.0;
    let e = Compensator::try_new(InstrumentErrors::new(p))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("accelerometer") && e.contains("singular"), "{e}");
    let mut p = ParamVector::zeros();
    p[Param::SGz.index()] = -1.0;
    let e = Compensator::try_new(InstrumentErrors::new(p))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("gyro"), "{e}");
    // Rows 1 and 2 of the gyro matrix made equal: I + Γ singular.
    let mut p = ParamVector::zeros();
    p[Param::GammaGXy.index()] = 1.0;
    p[Param::GammaGYx.index()] = 1.0;
    let e = Compensator::try_new(InstrumentErrors::new(p))
        .expect_err("equal rows of I + Γ are refused");
    assert_eq!(e.triad, "gyro");
    assert!(e.smallest < 1e-9 * e.largest, "{e}");
    assert!(e.to_string().contains("gyro compensation matrix"), "{e}");
    assert!(Compensator::try_new(InstrumentErrors::new(ParamVector::zeros())).is_ok());
}

#[test]
fn a_file_is_read_once_even_without_a_nominal_interval() {
    // The whole log is read in one pass (no reopening to find the interval).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.csv");
    std::fs::write(&path, text(&rows(30))).unwrap();
    let (s, report) = open_log_with(Path::new(&path), &LogOptions::default()).unwrap();
    std::fs::remove_file(&path).unwrap(); // already open
    assert_eq!(s.count(), 30);
    assert_eq!(report.get().interval_source, IntervalSource::Median(29));
}
