//! Logs as benches write them: rate samples in engineering units through a
//! column map, the PSINS float32 layout, and what a wrong description does.
//!
//! - Rate samples (deg/s, g, ms) read back as increments equal the
//!   simulator's increments within the error of the mean-over-interval
//!   assumption, derived below for the default plan's turn profile.
//! - A calibration from the float32 layout equals the calibration from the
//!   CSV of the same samples within float32 precision.
//! - A column map naming a missing column, an unknown unit spelling and
//!   units inconsistent with a unit at rest are each an error naming the
//!   files, the field and the lines (table-driven, as tests/bad_input.rs).

use std::io::Write;
use std::path::Path;

use nalgebra::Vector3;
use sinscal::calibration::{calibrate, CalibrationOptions};
use sinscal::imu::UnitSpec;
use sinscal::io::{
    open_log_with, ImuCsvWriter, ImuSample, LogFormat, LogOptions, LogSpec, MappedCsvWriter,
    PsinsWriter, SampleBounds,
};
use sinscal::plan::Plan;
use sinscal::sim;

use crate::common;
use crate::common::plans::{turn, Bench};
use crate::common::tables::check_table;

const DEG: f64 = std::f64::consts::PI / 180.0;
const G0: f64 = 9.806_65;

/// Three operations with the default plan's turn profile (30 °/s,
/// 100 °/s²) about U, E and N, short rests, no base vibration.
fn three_turns() -> Plan {
    let bench = Bench::at(400.0).still().gap_align_nav_s(1.0, 2.0, 2.0);
    let ops = [
        turn("E=+x N=+y U=+z", "U", 180.0),
        turn("E=+y N=+z U=+x", "E", 90.0),
        turn("E=+z N=+x U=+y", "N", 135.0),
    ];
    bench.plan("three-turns", &ops)
}

fn read_all(path: &Path, opts: &LogOptions) -> Result<Vec<ImuSample>, String> {
    let (s, _) = open_log_with(path, opts).map_err(|e| e.to_string())?;
    s.collect::<Result<Vec<_>, _>>().map_err(|e| e.to_string())
}

/// A logger that samples the true rate and specific force at the end of
/// each interval (the log's time stamp), written in deg/s and g with the
/// time in ms, read back through a column map with
/// `samples = "rates"`: the reader takes each sample as the mean over its
/// interval, Δθ = ω(t)·h. Against the exact increment ∫ω over (t − h, t]
/// the error of one sample is bounded by the Lipschitz constant L of the
/// signal: |h·x(t) − ∫x| ≤ ∫₀ʰ L·s ds = ½·L·h². For body rates
/// ω̇ = a·θ̈ − (a·θ̇) × Ω_e, so L_ω = α + ω_max·Ω = 1.745 rad/s² at
/// 100 °/s²; the specific force turns with the body, ḟ = −ω × f, so
/// L_f = ω_max·g = 5.14 m/s³. At 400 Hz: 5.5e-6 rad and 1.6e-5 m/s per
/// sample (0.4 % and 0.07 % of a sample's increment in the coast).
#[test]
fn rate_samples_in_deg_s_g_ms_give_the_simulators_increments() {
    let unit = UnitSpec::preset("ideal").unwrap();
    let (plan, exact) = common::simulated_log(&three_turns(), &unit, 1);
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("rates.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&log).unwrap());
    writeln!(f, "# logger v1").unwrap();
    writeln!(f, "time_ms;status;wx;wy;wz;ax;ay;az").unwrap();
    let up = Vector3::new(0.0, 0.0, plan.gravity);
    for s in &exact {
        let op = plan
            .operations
            .iter()
            .find(|op| s.t > op.start && s.t <= op.end() + 1e-9)
            .expect("every sample lies in an operation");
        let kin = op.motion(&plan.site).kinematics(s.t - op.start);
        let (w, a) = (kin.rate / DEG, kin.attitude.transpose() * up / G0);
        writeln!(
            f,
            "{:e};OK;{:e};{:e};{:e};{:e};{:e};{:e}",
            s.t * 1000.0,
            w.x,
            w.y,
            w.z,
            a.x,
            a.y,
            a.z
        )
        .unwrap();
    }
    drop(f);
    std::fs::write(
        dir.path().join("rates.csv.toml"),
        r#"samples = "rates"
delimiter = ";"
skip_lines = 1
time = { column = "time_ms", unit = "ms" }
gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
accel = { columns = ["ax", "ay", "az"], unit = "g" }
"#,
    )
    .unwrap();
    // The description beside the log is found without being named.
    let got = read_all(&log, &LogOptions::default()).unwrap();
    assert_eq!(got.len(), exact.len());

    let h = 1.0 / plan.sample_rate_hz;
    let (w_max, alpha) = (30.0 * DEG, 100.0 * DEG);
    let l_w = alpha + w_max * sinscal::earth::WGS84_OMEGA;
    let l_f = w_max * plan.gravity;
    let (bound_w, bound_f) = (0.5 * l_w * h * h, 0.5 * l_f * h * h);
    let (mut worst_w, mut worst_f) = (0.0f64, 0.0f64);
    for (g, e) in got.iter().zip(&exact) {
        assert!(
            (g.t - e.t).abs() < 1e-12 && (g.dt - e.dt).abs() < 1e-12,
            "{g:?} {e:?}"
        );
        // Decimal and unit-conversion rounding: a few parts in 1e15.
        let round = |x: &Vector3<f64>| 1e-13 * x.amax() + 1e-18;
        let dw = (g.dtheta - e.dtheta).amax();
        let df = (g.dv - e.dv).amax();
        assert!(
            dw <= bound_w + round(&e.dtheta),
            "t = {}: Δθ off by {dw:e} > {bound_w:e}",
            e.t
        );
        assert!(
            df <= bound_f + round(&e.dv),
            "t = {}: Δv off by {df:e} > {bound_f:e}",
            e.t
        );
        worst_w = worst_w.max(dw);
        worst_f = worst_f.max(df);
    }
    println!(
        "largest error per sample: Δθ {worst_w:.3e} rad (bound {bound_w:.3e}), Δv {worst_f:.3e} m/s (bound {bound_f:.3e})"
    );
    // In the acceleration phases ω is linear in t and the error is
    // ½·α·h² exactly: the bound is reached, not just respected.
    assert!(worst_w > 0.9 * bound_w, "{worst_w:e} vs {bound_w:e}");
    assert!(worst_f > 0.2 * bound_f, "{worst_f:e} vs {bound_f:e}");

    // Written back by the same map, read again: the same samples.
    let spec = LogSpec::from_path(&dir.path().join("rates.csv.toml")).unwrap();
    let again = dir.path().join("again.csv");
    let mut w = MappedCsvWriter::create(&again, &spec).unwrap();
    for s in &got {
        w.write(s).unwrap();
    }
    w.finish().unwrap().persist().unwrap();
    let mut spec2 = spec.clone();
    if let Some(m) = spec2.columns.as_mut() {
        m.delimiter = b';';
        m.skip_lines = 0;
    }
    let back = read_all(
        &again,
        &LogOptions {
            spec: Some(spec2),
            ..LogOptions::default()
        },
    )
    .unwrap();
    // Each read takes dt from differences of the ms stamps, rounded to an
    // ulp of t (7e-15 s at 40 s): 3e-12 of h, hence the tolerance.
    for (a, b) in back.iter().zip(&got) {
        assert!((a.dtheta - b.dtheta).amax() <= 1e-11 * b.dtheta.amax() + 1e-19);
        assert!((a.dv - b.dv).amax() <= 1e-11 * b.dv.amax() + 1e-19);
    }

    // The same log described as rad/s: at rest the Earth rate reads 0.004
    // rad/s (a plausible bias), but a 30 °/s turn reads 30 rad/s, beyond
    // any gyro's range: the error names the description's unit field.
    let text = std::fs::read_to_string(dir.path().join("rates.csv.toml")).unwrap();
    std::fs::write(
        dir.path().join("rates.csv.toml"),
        text.replace("unit = \"deg/s\"", "unit = \"rad/s\""),
    )
    .unwrap();
    let bounds = SampleBounds::for_unit(&plan, &UnitSpec::preset("nav").unwrap(), h);
    let e = read_all(
        &log,
        &LogOptions {
            bounds: Some(bounds),
            ..LogOptions::default()
        },
    )
    .unwrap_err();
    for part in [
        "beyond the sensor range",
        "rates.csv.toml",
        "field 'gyro.unit'",
    ] {
        assert!(e.contains(part), "lacks {part:?}: {e}");
    }
}

/// The default plan at 100 Hz with the nav unit (noise on), calibrated
/// from the CSV and from the PSINS float32 layout of the same samples.
///
/// Expected difference: float32 keeps 24 significant bits. At 100 Hz every
/// |Δv| ≤ 1.1·g·h = 0.108 m/s, so its ulp is at most 2^-27 = 7.5e-9 m/s and
/// the rounding a white error of σ ≤ ulp/√12 = 2.2e-9 m/s per sample,
/// against the unit's own velocity noise vrw·√h = 5e-6 m/s: a ratio of
/// 4e-4. The estimates, linear in the data, move by about that fraction of
/// their σ (each by an independent-looking amount, so the largest of the 27
/// is a few times 4e-4). Gyro increments round to 6e-8 of themselves,
/// against an angle noise of 4e-8 rad per sample: at rest (Δθ ~ 7e-7 rad)
/// a ratio of 1e-6, in the turns (Δθ ≤ 5e-3 rad, ulp 4.7e-10) up to 3e-3
/// but only for the ~2 % of samples in turns. Time stamps are put back on
/// the sample grid and dt is the nominal interval in both reads. The test
/// allows 0.02 σ: 10 times the expected size, and far below what a wrong
/// dt or a lost sample does (whole σ).
#[test]
fn float32_layout_calibrates_like_the_csv_within_float32_precision() {
    let text = include_str!("../../../plans/default.toml")
        .replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0");
    let plan = Plan::from_toml_str(&text, "default-100hz").unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 11);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("imu.csv");
    let ps = dir.path().join("imu.psins");
    let mut wc = ImuCsvWriter::create(&csv).unwrap();
    let mut wp = PsinsWriter::create(&ps).unwrap();
    let run = sim::simulate(&plan, &unit, &truth, 11, |s| {
        wc.write(s)?;
        wp.write(s)
    })
    .unwrap();
    wc.commit().unwrap();
    wp.finish().unwrap().persist().unwrap();
    let plan = run.plan;
    let opts = CalibrationOptions::for_unit(&unit);
    let cal = |path: &Path, log: LogOptions| {
        calibrate(&plan, &unit, &opts, || {
            open_log_with(path, &log).map(|(s, _)| s)
        })
        .unwrap()
    };
    let a = cal(&csv, LogOptions::default());
    let b = cal(
        &ps,
        LogOptions {
            nominal_dt: Some(0.01),
            spec: Some(LogSpec::format_only(LogFormat::Psins, "test")),
            ..LogOptions::default()
        },
    );
    let (ea, eb) = (a.estimate(), b.estimate());
    let mut worst = (0.0f64, "");
    for p in sinscal::imu::Param::BASE {
        let d = (eb[p.index()] - ea[p.index()]).abs() / a.sigma(p);
        if d > worst.0 {
            worst = (d, p.name());
        }
    }
    println!(
        "float32 vs CSV: largest difference {:.2e} σ ({})",
        worst.0, worst.1
    );
    assert!(worst.0 < 0.02, "{} differs by {} σ", worst.1, worst.0);
}

// ---- bad input -------------------------------------------------------

struct Case {
    what: &'static str,
    spec: String,
    log: String,
    expect: Vec<&'static str>,
}

/// 1.5 s at rest at 400 Hz: `w` (per axis) and `f` values as written, in
/// the given time unit per second, increments when `inc`.
fn rest_log(header: &str, t_scale: f64, w: [f64; 3], f: [f64; 3]) -> String {
    let mut s = format!("{header}\n");
    for i in 1..=600 {
        let t = i as f64 * 0.0025 * t_scale;
        s.push_str(&format!(
            "{t},{},{},{},{},{},{}\n",
            w[0], w[1], w[2], f[0], f[1], f[2]
        ));
    }
    s
}

const RATES: &str = r#"samples = "rates"
time = { column = "t", unit = "s" }
gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
accel = { columns = ["ax", "ay", "az"], unit = "g" }
"#;

fn cases() -> Vec<Case> {
    let header = "t,wx,wy,wz,ax,ay,az";
    // Earth rate at 55.75° N, body = ENU: (0, Ω cos L, Ω sin L).
    let (wn, wu) = (
        4.1e-3 * (55.75f64).to_radians().cos(),
        4.1e-3 * (55.75f64).to_radians().sin(),
    );
    let good_g = rest_log(header, 1.0, [0.0, wn, wu], [1e-4, -2e-4, 1.0002]);
    let in_m_s2 = rest_log(header, 1.0, [0.0, wn, wu], [1e-3, -2e-3, 9.8155]);
    let case = |what, spec: &str, log: &str, expect: Vec<&'static str>| Case {
        what,
        spec: spec.to_string(),
        log: log.to_string(),
        expect,
    };
    vec![
        case(
            "a column map names a column the header lacks",
            &RATES.replace("\"wz\"", "\"w_z\""),
            &good_g,
            vec!["imu.csv:", "'w_z'", "imu.csv.toml", "field 'gyro.columns[2]'", "not a column of the log", "line 1", "'wz'"],
        ),
        case(
            "a column position beyond the header",
            &RATES.replace("\"az\"", "9"),
            &good_g,
            vec!["imu.csv:", "column 9", "field 'accel.columns[2]'", "7 columns"],
        ),
        case(
            "an unknown unit spelling",
            &RATES.replace("\"deg/s\"", "\"dps\""),
            &good_g,
            vec!["imu.csv.toml", "field 'gyro.unit'", "unknown unit 'dps'", "deg/s"],
        ),
        case(
            "a unit of the wrong quantity",
            &RATES.replace("unit = \"g\"", "unit = \"m/s\""),
            &good_g,
            vec!["imu.csv.toml", "field 'accel.unit'", "'m/s' is a unit of velocity", "m/s^2", "samples = \"rates\""],
        ),
        case(
            "an unknown time unit",
            &RATES.replace("unit = \"s\"", "unit = \"sec\""),
            &good_g,
            vec!["imu.csv.toml", "field 'time.unit'", "unknown time unit 'sec'", "ms"],
        ),
        case(
            "specific force in m/s² labelled g",
            RATES,
            &in_m_s2,
            vec!["imu.csv:", "line 2 to 401", "|specific force| at rest reads 9.6", "field 'accel.unit'", "imu.csv.toml", "with unit = \"m/s^2\" it would read 9.81"],
        ),
        case(
            "specific force in g labelled m/s²",
            &RATES.replace("unit = \"g\"", "unit = \"m/s^2\""),
            &good_g,
            vec!["imu.csv:", "line 2 to 401", "|specific force| at rest reads 1.000", "field 'accel.unit'", "with unit = \"g\" it would read 9.80"],
        ),
        case(
            "rates in deg/h labelled deg/s",
            RATES,
            &rest_log(header, 1.0, [0.0, 3600.0 * wn, 3600.0 * wu], [1e-4, -2e-4, 1.0002]),
            vec!["imu.csv:", "line 2 to 401", "|angular rate| at rest", "field 'gyro.unit'", "with unit = \"deg/h\" it would read 7.1"],
        ),
        case(
            "increments described as rates",
            &RATES.replace("unit = \"g\"", "unit = \"m/s^2\""),
            &rest_log(header, 1.0, [0.0, wn * 0.0025, wu * 0.0025], [0.0, 0.0, 9.8155 * 0.0025]),
            vec!["|specific force| at rest reads 2.45", "the values look like increments: samples = \"increments\""],
        ),
        case(
            "time in ms labelled s (increments)",
            r#"time = { column = "t", unit = "s" }
gyro = { columns = ["wx", "wy", "wz"], unit = "rad" }
accel = { columns = ["ax", "ay", "az"], unit = "m/s" }
"#,
            &rest_log(header, 1000.0, [0.0, 1e-7, 1.5e-7], [0.0, 0.0, 9.8155 * 0.0025]),
            vec!["|specific force| at rest reads 9.8", "field 'accel.unit'", "with time.unit = \"ms\" it would read 9.81"],
        ),
        case(
            "a misspelt field",
            &format!("{RATES}delimitr = \";\"\n"),
            &good_g,
            vec!["imu.csv.toml", "unknown field", "delimitr"],
        ),
        case(
            "two quantities in one column",
            &RATES.replace("[\"ax\", \"ay\", \"az\"]", "[\"ax\", \"ay\", \"wz\"]"),
            &good_g,
            vec!["imu.csv.toml", "field 'accel.columns[2]'", "'wz' is also gyro.columns[2]"],
        ),
        case(
            "a number that is not one",
            RATES,
            &good_g.replacen("1.0002\n", "1.0O02\n", 5),
            vec!["imu.csv:", "line 2, column 'az'", "'1.0O02' is not a number"],
        ),
        case(
            "a PSINS log without a sample rate",
            "format = \"psins\"\n",
            "\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}\u{0}",
            vec!["imu.csv:", "PSINS", "state the sample rate", "sample_rate_hz"],
        ),
        case(
            "a column map for a binary format",
            &format!("format = \"psins\"\n{RATES}"),
            &good_g,
            vec!["imu.csv.toml", "field 'format'", "applies to CSV logs only"],
        ),
    ]
}

#[test]
fn the_valid_rest_log_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("imu.csv");
    let header = "t,wx,wy,wz,ax,ay,az";
    std::fs::write(
        &log,
        rest_log(header, 1.0, [0.0, 2.3e-3, 3.4e-3], [1e-4, -2e-4, 1.0002]),
    )
    .unwrap();
    std::fs::write(dir.path().join("imu.csv.toml"), RATES).unwrap();
    let s = read_all(&log, &LogOptions::default()).unwrap();
    assert_eq!(s.len(), 600);
    // 1.0002 g over 2.5 ms.
    assert!((s[5].dv.z - 1.0002 * G0 * 0.0025).abs() < 1e-15);
    assert!((s[5].dtheta.z - 3.4e-3 * DEG * 0.0025).abs() < 1e-20);
}

#[test]
fn bad_descriptions_and_inconsistent_units_are_named() {
    let cases = cases();
    check_table(
        &cases,
        |c| c.what.to_string(),
        |c| {
            let dir = tempfile::tempdir().unwrap();
            let log = dir.path().join("imu.csv");
            std::fs::write(&log, &c.log).unwrap();
            std::fs::write(dir.path().join("imu.csv.toml"), &c.spec).unwrap();
            match read_all(&log, &LogOptions::default()) {
                Ok(_) => vec!["accepted, expected an error".into()],
                Err(msg) => {
                    println!("{}: {msg}", c.what);
                    c.expect
                        .iter()
                        .filter(|e| !msg.contains(*e))
                        .map(|e| format!("message lacks {e:?}:\n    {msg}"))
                        .collect()
                }
            }
        },
    );
}
