//! The IMU log layout of the MATLAB toolbox PSINS (its `binfile32`
//! output): no header, records of 7 little-endian float32 —
//! Δθ x, y, z (rad), Δv x, y, z (m/s), t (s), 28 bytes each. The toolbox's
//! `imu = [wm, vm, t]` rows, with `t` the end of the sample interval.
//!
//! float32 carries 24 significant bits. The increments lose little (a
//! relative 6e-8, far below any sensor noise), but a time stamp of 1000 s
//! is rounded to 6e-5 s, so time differences cannot give the interval: the
//! interval is the nominal one, which must be stated (the log
//! description's `sample_rate_hz`, or the caller's nominal interval), and
//! every record gets it as its dt. The time stamps still place the samples
//! (operations, gaps) and must increase; a stamp within its float32
//! rounding of a grid point k·dt is put back on that point (see
//! `on_grid`).

use std::io::{Read, Write};
use std::path::Path;

use super::atomic::{AtomicFile, Staged};
use super::binary::BinLogProblem;
use super::record::{ulp_f32, Place, Written};
use super::stream::{DtMismatch, RawRecord, RawSource};
use super::LogError;
use crate::sample::ImuSample;

/// Bytes per record.
pub const RECORD_LEN: usize = 28;
/// Field names of a record, in order.
pub const FIELDS: [&str; 7] = [
    "dtheta_x", "dtheta_y", "dtheta_z", "dv_x", "dv_y", "dv_z", "t",
];

const BLOCK_RECORDS: usize = 16384;

/// The records of a PSINS float32 log.
pub struct PsinsRecords<R: Read> {
    pub(crate) path: String,
    input: R,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    read: u64,
    dt: f64,
}

impl<R: Read> PsinsRecords<R> {
    /// `dt`: the nominal interval (s), given to every record.
    pub(crate) fn new(input: R, path: &str, dt: f64) -> Self {
        PsinsRecords {
            path: path.to_string(),
            input,
            buf: vec![0; BLOCK_RECORDS * RECORD_LEN],
            start: 0,
            end: 0,
            eof: false,
            read: 0,
            dt,
        }
    }

    fn fill(&mut self) -> Result<(), LogError> {
        let at = (&mut self.start, &mut self.end, &mut self.eof);
        super::binary::refill(&mut self.input, &mut self.buf, at, &self.path)
    }
}

impl<R: Read> RawSource for PsinsRecords<R> {
    fn non_increasing(&self, record: u64, t: f64, prev: f64) -> LogError {
        let step = ulp_f32(t);
        if step >= self.dt || step.is_nan() {
            let why = Unresolved {
                record,
                t,
                step,
                dt: self.dt,
            };
            let message =
                format!("{why}: the time does not increase from the previous record's {prev} s");
            return BinLogProblem::Float32Time { message }.at(&self.path);
        }
        BinLogProblem::NonIncreasing { record, t, prev }.at(&self.path)
    }

    fn bad_dt(&self, record: u64, value: f64) -> LogError {
        BinLogProblem::BadDt { record, value }.at(&self.path)
    }

    fn dt_mismatch(&self, record: u64, m: &DtMismatch) -> LogError {
        // Not met: a record's dt is the stated interval, not read.
        BinLogProblem::DtMismatch {
            record,
            value: m.dt,
            message: m.message(Place::Record),
        }
        .at(&self.path)
    }

    fn next_raw(&mut self) -> Result<Option<RawRecord>, LogError> {
        if self.end - self.start < RECORD_LEN && !self.eof {
            self.fill()?;
        }
        let got = self.end - self.start;
        let record = self.read + 1;
        if got == 0 {
            return Ok(None);
        }
        if got < RECORD_LEN {
            return Err(BinLogProblem::Truncated {
                record,
                offset: self.read * RECORD_LEN as u64,
                bytes: got,
                expected: RECORD_LEN,
            }
            .at(&self.path));
        }
        let b = &self.buf[self.start..self.start + RECORD_LEN];
        let mut v = [0.0f64; 7];
        for (i, x) in v.iter_mut().enumerate() {
            let f = f32::from_le_bytes(b[4 * i..4 * i + 4].try_into().expect("4 bytes"));
            if !f.is_finite() {
                return Err(BinLogProblem::NotFinite {
                    record,
                    field: FIELDS[i],
                    value: f as f64,
                }
                .at(&self.path));
            }
            *x = f as f64;
        }
        self.start += RECORD_LEN;
        self.read += 1;
        let mut inc = [0.0; 6];
        inc.copy_from_slice(&v[..6]);
        Ok(Some(RawRecord {
            line: record,
            t: on_grid(v[6], self.dt),
            v: inc,
            dt: Some(self.dt),
            written: Written::Float32,
        }))
    }
}

/// A float32 time stamp `t` put back on the grid k·dt when it is within
/// its own rounding (half a float32 ulp) of a grid point, as the toolbox's
/// logs (t = k·ts) and the simulator's are; otherwise `t` unchanged. The
/// result is never further from the true time than `t` itself.
pub(crate) fn on_grid(t: f64, dt: f64) -> f64 {
    let half_ulp = {
        let f = t as f32;
        let next = f32::from_bits(f.abs().to_bits() + 1);
        (next as f64 - f.abs() as f64) / 2.0
    };
    let k = (t / dt).round();
    let g = k * dt;
    if (g - t).abs() <= half_ulp {
        g
    } else {
        t
    }
}

/// The time from which float32 stamps step by `dt` or more, so that they
/// cannot tell samples `dt` apart (131 072 s at 100 Hz, 32 768 s at
/// 400 Hz): the smallest power of two whose float32 ulp is at least `dt`.
pub fn float32_time_limit(dt: f64) -> f64 {
    2f64.powi((dt.log2().ceil() as i32).saturating_add(23))
}

/// A time stamp that float32 cannot resolve at the sample's interval.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("record {record}, field 't': float32 cannot resolve the time {t} s at the interval {dt} s: float32 steps by {step} s there (it resolves {dt} s only below {} s)", float32_time_limit(*dt))]
pub struct Unresolved {
    pub record: u64,
    pub t: f64,
    /// The float32 step (ulp) at `t`.
    pub step: f64,
    pub dt: f64,
}

/// A log that cannot be written in the PSINS layout: its first record
/// whose time float32 cannot resolve, so that the PSINS reader would find
/// times that do not increase.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {why}, so the PSINS reader would find times that do not increase: nothing is written; keep the log in the binary format (.bin: exact f64 times), or give it a time origin near 0")]
pub struct TimeBeyondFloat32 {
    pub path: String,
    pub why: Unresolved,
}

/// Writes a PSINS float32 log (atomic: commit at the end). Each value is
/// rounded to the nearest float32. A sample whose time float32 cannot
/// resolve at its interval ([`float32_time_limit`]) is refused with
/// [`TimeBeyondFloat32`] (as the `InvalidData` payload of the
/// `std::io::Error`), and the file is then never committed.
pub struct PsinsWriter {
    file: AtomicFile,
    path: String,
    records: u64,
}

impl PsinsWriter {
    pub fn create(target: &Path) -> std::io::Result<Self> {
        Ok(PsinsWriter {
            file: AtomicFile::create(target)?,
            path: target.display().to_string(),
            records: 0,
        })
    }

    pub fn write(&mut self, s: &ImuSample) -> std::io::Result<()> {
        self.records += 1;
        let step = ulp_f32(s.t);
        // Also refuses a NaN step (a time beyond float32's range).
        if step >= s.dt || step.is_nan() {
            let why = Unresolved {
                record: self.records,
                t: s.t,
                step,
                dt: s.dt,
            };
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                TimeBeyondFloat32 {
                    path: self.path.clone(),
                    why,
                },
            ));
        }
        let v = [
            s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, s.dv.z, s.t,
        ];
        let mut b = [0u8; RECORD_LEN];
        for (i, x) in v.iter().enumerate() {
            b[4 * i..4 * i + 4].copy_from_slice(&(*x as f32).to_le_bytes());
        }
        self.file.write_all(&b)
    }

    pub fn finish(self) -> std::io::Result<Staged> {
        self.file.finish()
    }
}
