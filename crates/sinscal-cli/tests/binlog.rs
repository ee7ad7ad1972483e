//! The binary IMU log: CSV → binary → CSV is exact bit for bit (through
//! the `convert` command), both readers agree sample by sample, the format
//! is chosen by magic and extension, bad files are refused naming the file
//! and the record, failed conversions leave nothing behind, and no input
//! bytes make either reader panic.

use crate::common::*;

use std::path::{Path, PathBuf};

use proptest::prelude::*;

use sinscal::imu::UnitSpec;
use sinscal::io::binary::{BinLogProblem, FLAG_DT, HEADER_LEN, MAGIC};
use sinscal::io::{open_log, BinLogReader, BinLogWriter, LogFormat};
use sinscal::io::{ImuCsvReader, ImuCsvWriter, ImuSample, LogError};
use sinscal::plan::Plan;
use sinscal::sim;

/// Two operations at 100 Hz with a gap between them, starting at 1000 s
/// (so the time stamps need all their digits), noise on.
const PLAN: &str = r#"[bench]
sample_rate_hz = 100.0
output_rate_hz = 10.0
gap_s = 7.5
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 20.0
nav_s = 10.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
start_s = 1000.0
turn = { axis = "U", angle_deg = 180.0 }

[[operation]]
orientation = "E=+y N=+z U=+x"
tilt = "N+45"
turn = { axis = "E", angle_deg = 90.0 }
"#;

/// Writes the simulated log as CSV (the way `simulate` does) into `path`.
fn simulated_csv(path: &Path) -> usize {
    let plan = Plan::from_toml_str(PLAN, "binlog-test").unwrap();
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 3);
    let mut w = ImuCsvWriter::create(path).unwrap();
    let run = sim::simulate(&plan, &unit, &truth, 3, |x| w.write(x)).unwrap();
    w.commit().unwrap();
    run.samples
}

fn collect(it: impl Iterator<Item = Result<ImuSample, LogError>>) -> Vec<ImuSample> {
    it.collect::<Result<Vec<_>, _>>().unwrap()
}

fn bits(x: &ImuSample) -> [u64; 8] {
    [
        x.t, x.dt, x.dtheta.x, x.dtheta.y, x.dtheta.z, x.dv.x, x.dv.y, x.dv.z,
    ]
    .map(f64::to_bits)
}

#[test]
fn csv_to_binary_to_csv_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    let n = simulated_csv(&csv);
    let bin = dir.path().join("a.bin");
    let back = dir.path().join("b.csv");
    let r = sinscal(&["convert", "--in", s(&csv), "--out", s(&bin)]);
    assert_ok(&r);
    assert!(String::from_utf8_lossy(&r.stdout).contains(&format!("converted {n} samples")));
    assert_ok(&sinscal(&["convert", "--in", s(&bin), "--out", s(&back)]));
    assert_eq!(std::fs::read(&csv).unwrap(), std::fs::read(&back).unwrap());
    // 56-byte records behind the 24-byte header, the count patched in.
    assert_eq!(
        std::fs::metadata(&bin).unwrap().len() as usize,
        HEADER_LEN + 56 * n
    );
    let r = BinLogReader::open(&bin, None).unwrap();
    assert_eq!(r.header().count, n as u64);
    // Same samples from both readers, dt included, with and without a
    // nominal interval (first difference; derived dt across the gap).
    for nominal in [None, Some(0.01)] {
        let a = collect(ImuCsvReader::open(&csv, nominal).unwrap());
        let b = collect(BinLogReader::open(&bin, nominal).unwrap());
        let c = collect(open_log(&bin, nominal).unwrap());
        assert_eq!(a.len(), n);
        for ((x, y), z) in a.iter().zip(&b).zip(&c) {
            assert_eq!(bits(x), bits(y));
            assert_eq!(bits(x), bits(z));
        }
    }
}

#[test]
fn dt_field_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dt.bin");
    let mut w = BinLogWriter::create(&path, true).unwrap();
    let samples: Vec<ImuSample> = (1..=50)
        .map(|i| ImuSample {
            t: i as f64 * 0.01 + if i > 25 { 3.0 } else { 0.0 },
            dt: 0.0099 + 1e-6 * i as f64,
            dtheta: nalgebra::Vector3::new(1e-7 * i as f64, 0.0, -1e-7),
            dv: nalgebra::Vector3::new(0.0, 1e-5, 0.098),
        })
        .collect();
    for x in &samples {
        w.write(x).unwrap();
    }
    w.commit().unwrap();
    let got = collect(open_log(&path, None).unwrap());
    assert_eq!(got, samples);
    let r = BinLogReader::open(&path, None).unwrap();
    assert_eq!(r.header().flags, FLAG_DT);
    // Binary with dt → binary keeps it; → CSV warns that it is dropped.
    let again = dir.path().join("again.bin");
    assert_ok(&sinscal(&["convert", "--in", s(&path), "--out", s(&again)]));
    assert_eq!(collect(open_log(&again, None).unwrap()), samples);
    let csv = dir.path().join("dt.csv");
    let r = sinscal(&["convert", "--in", s(&path), "--out", s(&csv)]);
    assert_ok(&r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("no dt column"));
}

#[test]
fn format_is_chosen_by_magic_then_extension() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    simulated_csv(&csv);
    // A binary log under any name is read as binary (its magic).
    let odd = dir.path().join("log.dat");
    assert_ok(&sinscal(&[
        "convert",
        "--in",
        s(&csv),
        "--out",
        s(&dir.path().join("a.bin")),
    ]));
    std::fs::copy(dir.path().join("a.bin"), &odd).unwrap();
    assert_eq!(LogFormat::detect(&odd).unwrap(), LogFormat::Binary);
    assert_eq!(
        collect(open_log(&odd, Some(0.01)).unwrap()),
        collect(open_log(&csv, Some(0.01)).unwrap())
    );
    // A CSV named .txt is CSV; CSV text named .bin is refused as binary.
    let txt = dir.path().join("a.txt");
    std::fs::copy(&csv, &txt).unwrap();
    assert_eq!(LogFormat::detect(&txt).unwrap(), LogFormat::Csv);
    let fake = dir.path().join("fake.bin");
    std::fs::copy(&csv, &fake).unwrap();
    let e = open_log(&fake, None).err().expect("not binary").to_string();
    assert!(
        e.contains(s(&fake)) && e.contains("not a sinscal binary log"),
        "{e}"
    );
    // convert needs a known output extension.
    let r = sinscal(&[
        "convert",
        "--in",
        s(&csv),
        "--out",
        s(&dir.path().join("x.dat")),
    ]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("expected a name ending in .csv or .bin"));
}

/// A valid 7-field binary log of `n` samples at 100 Hz, as bytes.
fn valid_bytes(n: usize) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&(n as u64).to_le_bytes());
    for i in 1..=n {
        let x = ImuSample {
            t: i as f64 * 0.01,
            dt: 0.01,
            dtheta: nalgebra::Vector3::new(1e-7, 2e-7, 3e-7),
            dv: nalgebra::Vector3::new(1e-4, -1e-4, 0.098),
        };
        let mut r = [0u8; 64];
        let k = sinscal::io::binary::encode_record(&x, false, &mut r);
        b.extend_from_slice(&r[..k]);
    }
    b
}

fn put_f64(b: &mut [u8], record: usize, field: usize, v: f64) {
    let o = HEADER_LEN + 56 * (record - 1) + 8 * field;
    b[o..o + 8].copy_from_slice(&v.to_le_bytes());
}

fn first_error(path: &Path) -> String {
    match open_log(path, Some(0.01)) {
        Err(e) => e.to_string(),
        Ok(it) => it
            .filter_map(Result::err)
            .next()
            .map(|e| e.to_string())
            .unwrap_or_else(|| "no error".into()),
    }
}

#[test]
fn bad_binary_logs_name_file_and_record() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = fn(&mut Vec<u8>);
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("truncated record", |b| b.truncate(b.len() - 10), "record 10 (byte 528) is truncated: 46 of 56 bytes"),
        ("count too large", |b| b[16] = 11, "the header says 11 records, the file ends after 10"),
        ("count too small", |b| b[16] = 9, "the header says 9 records, but more data follows them"),
        ("NaN", |b| put_f64(b, 4, 5, f64::NAN), "record 4, field 'dv_y': NaN is not finite"),
        ("infinite time", |b| put_f64(b, 2, 0, f64::INFINITY), "record 2, field 't': inf is not finite"),
        // A repeated time with another value (an identical record is dropped and reported).
        ("time repeats", |b| { put_f64(b, 6, 0, 0.05); put_f64(b, 6, 4, 2e-4) }, "record 6, field 't': time 0.05 does not increase: expected a time after the previous record's 0.05"),
        ("time goes back", |b| put_f64(b, 3, 0, 0.001), "record 3, field 't': time 0.001 does not increase"),
        ("bad magic", |b| b[0] = b'X', "magic is \"XINSLOG1\", expected \"SINSLOG1\""),
        // A byte that is not printable shows as one escape, not a doubled one.
        ("binary magic", |b| b[1] = 0, r#"magic is "S\x00NSLOG1", expected"#),
        ("version", |b| b[8] = 9, "format version 9 is not supported"),
        ("flags", |b| b[13] = 1, "header flags 0x00000100 have unknown bits set"),
        ("short header", |b| b.truncate(20), "the file has 20 bytes, shorter than the 24-byte header"),
    ];
    for (what, edit, expect) in cases {
        let mut b = valid_bytes(10);
        edit(&mut b);
        let path = dir.path().join("bad.bin");
        std::fs::write(&path, &b).unwrap();
        let e = first_error(&path);
        assert!(e.starts_with(&format!("{}: ", s(&path))), "{what}: {e}");
        assert!(e.contains(expect), "{what}: {expect:?} not in {e:?}");
    }
    // The problem is also available typed.
    let mut b = valid_bytes(10);
    put_f64(&mut b, 4, 5, f64::NAN);
    let path = dir.path().join("typed.bin");
    std::fs::write(&path, &b).unwrap();
    let e = open_log(&path, None)
        .unwrap()
        .find_map(Result::err)
        .unwrap();
    assert!(matches!(
        BinLogProblem::of(&e),
        Some(BinLogProblem::NotFinite {
            record: 4,
            field: "dv_y",
            ..
        })
    ));
    // dt must be positive in a log that stores it.
    let path = dir.path().join("dt.bin");
    let mut w = BinLogWriter::create(&path, true).unwrap();
    let mut x = ImuSample {
        t: 1.0,
        dt: 0.01,
        dtheta: nalgebra::Vector3::zeros(),
        dv: nalgebra::Vector3::zeros(),
    };
    w.write(&x).unwrap();
    x.t = 1.01;
    x.dt = 0.0;
    w.write(&x).unwrap();
    w.commit().unwrap();
    assert!(first_error(&path).contains("record 2, field 'dt': 0 is not positive"));
    // An empty log with no nominal rate has no first interval.
    let path = dir.path().join("empty.bin");
    std::fs::write(&path, valid_bytes(0)).unwrap();
    assert!(matches!(open_log(&path, None), Err(LogError::Empty { .. })));
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".sinscal-")
        })
        .collect()
}

#[test]
fn failed_conversion_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = valid_bytes(5000);
    put_f64(&mut b, 4000, 2, f64::NAN);
    let input = dir.path().join("bad.bin");
    std::fs::write(&input, &b).unwrap();
    for out in ["out.csv", "out.bin"] {
        let out = dir.path().join(out);
        std::fs::write(&out, "old").unwrap();
        let r = sinscal(&["convert", "--in", s(&input), "--out", s(&out)]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1));
        assert!(stderr.contains("record 4000, field 'dtheta_y'"), "{stderr}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    }
    assert!(temporaries(dir.path()).is_empty());
    let r = sinscal(&["convert", "--in", s(&input), "--out", s(&input)]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("is the input log itself"));
}

fn drain(it: impl Iterator<Item = Result<ImuSample, LogError>>) {
    // Readers may go on after an error (CSV) or stop (binary); either way
    // they end, as the input is finite.
    for (i, _) in it.enumerate() {
        assert!(i < 1 << 20, "reader does not end");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// No bytes make either reader panic: arbitrary bytes, and bytes after a
    /// valid header (which reach the record checks).
    #[test]
    fn readers_never_panic(
        raw in proptest::collection::vec(any::<u8>(), 0..600),
        csv_tail in proptest::collection::vec(any::<u8>(), 0..400),
        bin_tail in proptest::collection::vec(any::<u8>(), 0..400),
        flags in 0u32..2,
        count in 0u64..8,
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut header = b"t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z\n".to_vec();
        header.extend_from_slice(&csv_tail);
        let mut bin = MAGIC.to_vec();
        bin.extend_from_slice(&1u32.to_le_bytes());
        bin.extend_from_slice(&flags.to_le_bytes());
        bin.extend_from_slice(&count.to_le_bytes());
        bin.extend_from_slice(&bin_tail);
        for (name, bytes) in [("raw.csv", &raw), ("tail.csv", &header), ("raw.bin", &raw), ("tail.bin", &bin)] {
            let path = dir.path().join(name);
            std::fs::write(&path, bytes).unwrap();
            for nominal in [None, Some(0.01)] {
                if name.ends_with(".csv") {
                    if let Ok(r) = ImuCsvReader::open(&path, nominal) {
                        drain(r);
                    }
                }
                if let Ok(r) = BinLogReader::from_reader(std::io::Cursor::new(bytes.clone()), name, &sinscal::io::LogOptions::with_nominal_dt(nominal)) {
                    drain(r);
                }
                if let Ok(r) = open_log(&path, nominal) {
                    drain(r);
                }
            }
        }
    }
}
