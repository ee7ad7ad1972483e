//! The binary IMU log: the same samples as the CSV log of [`super::csv`],
//! as plain little-endian records: 2.5 times smaller than the CSV the
//! simulator writes, parsed without any text conversion, and exact by
//! construction (the f64 bits are stored, not decimals).
//!
//! Layout (all little-endian):
//!
//! ```text
//! offset  size  field
//!      0     8  magic "SINSLOG1" (ASCII)
//!      8     4  version, u32 = 1
//!     12     4  flags, u32: bit 0 = each record carries dt; other bits 0
//!     16     8  record count, u64; 0 = not known (a streaming writer)
//!     24        records: 7 f64 (t, dθx, dθy, dθz, dvx, dvy, dvz),
//!               or 8 f64 with dt last when flag bit 0 is set
//! ```
//!
//! The fields mean what the CSV columns mean: `t` is the end of the sample
//! interval (s), increments in rad and m/s along the body axes, `dt` the
//! interval (s). Without `dt`, each sample's interval is derived as in the
//! CSV reader: the time since the previous sample, or the nominal interval
//! for the first sample and after a gap of more than 1.5 nominal intervals.
//!
//! Readers stream and validate every record: a truncated record, a record
//! count that does not match the file, a NaN or infinite field, a
//! non-positive `dt` or a time that does not increase is a [`LogError`]
//! naming the file and the record (numbered from 1).
//!
//! [`super::open_log`] and [`super::LogWriter::create`] choose the format of a path: binary by the
//! magic (or the `.bin` extension), CSV otherwise.

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

use super::atomic::{AtomicFile, Staged};
use super::record::Written;
use super::stream::{DtMismatch, LogOptions, LogReader, LogSummary, Place, RawRecord, RawSource};
use super::LogError;
use super::LogFormat;
use crate::sample::ImuSample;

/// First 8 bytes of every binary log.
pub const MAGIC: [u8; 8] = *b"SINSLOG1";
/// The format version this code reads and writes.
pub const VERSION: u32 = 1;
/// Flag bit 0: every record carries `dt` as its 8th field.
pub const FLAG_DT: u32 = 1;
/// Header length in bytes.
pub const HEADER_LEN: usize = 24;
/// Byte offset of the record count in the header.
const COUNT_OFFSET: u64 = 16;
/// Field names of a record, in order (the CSV column names).
pub const FIELDS: [&str; 8] = [
    "t", "dtheta_x", "dtheta_y", "dtheta_z", "dv_x", "dv_y", "dv_z", "dt",
];

/// What is wrong inside a binary log (the file name is carried by the
/// [`LogError`] around it). Records are numbered from 1.
#[derive(Debug, thiserror::Error)]
pub enum BinLogProblem {
    #[error("the file has {len} bytes, shorter than the {HEADER_LEN}-byte header")]
    ShortHeader { len: usize },
    #[error("magic is \"{found}\", expected \"SINSLOG1\": not a sinscal binary log (a PSINS float32 log, which has no header, needs its format stated)")]
    Magic { found: String },
    #[error("format version {found} is not supported (this reader reads version {VERSION})")]
    Version { found: u32 },
    #[error("header flags 0x{flags:08x} have unknown bits set (known: bit 0 = dt field)")]
    Flags { flags: u32 },
    #[error("record {record} (byte {offset}) is truncated: {bytes} of {expected} bytes")]
    Truncated {
        record: u64,
        offset: u64,
        bytes: usize,
        expected: usize,
    },
    #[error("the header says {count} records, the file ends after {found}")]
    MissingRecords { count: u64, found: u64 },
    #[error("the header says {count} records, but more data follows them")]
    TrailingData { count: u64 },
    #[error("record {record}, field '{field}': {value} is not finite: expected a finite number")]
    NotFinite {
        record: u64,
        field: &'static str,
        value: f64,
    },
    #[error("record {record}, field 'dt': {value} is not positive: expected the sample interval in seconds")]
    BadDt { record: u64, value: f64 },
    #[error("record {record}, field 'dt': {value} {message}")]
    DtMismatch {
        record: u64,
        value: f64,
        message: String,
    },
    #[error("record {record}, field 't': time {t} does not increase: expected a time after the previous record's {prev}")]
    NonIncreasing { record: u64, t: f64, prev: f64 },
    /// A PSINS float32 time that float32 cannot resolve at the interval.
    #[error("{message}")]
    Float32Time { message: String },
}

impl BinLogProblem {
    /// As a [`LogError`] of the file `path`. `LogError` has no variant of
    /// its own for binary logs yet, so the problem travels as the
    /// `InvalidData` payload of [`LogError::Io`] (recover it with
    /// [`BinLogProblem::of`]).
    pub fn at(self, path: &str) -> LogError {
        LogError::Io {
            path: path.to_string(),
            err: std::io::Error::new(std::io::ErrorKind::InvalidData, self),
        }
    }

    /// The binary-log problem inside a [`LogError`], if it is one.
    pub fn of(e: &LogError) -> Option<&BinLogProblem> {
        match e {
            LogError::Io { err, .. } => err.get_ref()?.downcast_ref::<BinLogProblem>(),
            _ => None,
        }
    }
}

/// Header of a binary log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BinHeader {
    pub version: u32,
    pub flags: u32,
    /// Number of records; 0 when the writer did not know it.
    pub count: u64,
}

impl BinHeader {
    pub fn has_dt(&self) -> bool {
        self.flags & FLAG_DT != 0
    }
    pub fn record_len(&self) -> usize {
        if self.has_dt() {
            64
        } else {
            56
        }
    }
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[..8].copy_from_slice(&MAGIC);
        b[8..12].copy_from_slice(&self.version.to_le_bytes());
        b[12..16].copy_from_slice(&self.flags.to_le_bytes());
        b[16..24].copy_from_slice(&self.count.to_le_bytes());
        b
    }
    fn parse(b: &[u8]) -> Result<BinHeader, BinLogProblem> {
        if b.len() < HEADER_LEN {
            if b.len() >= 8 && b[..8] != MAGIC {
                return Err(magic_problem(&b[..8]));
            }
            return Err(BinLogProblem::ShortHeader { len: b.len() });
        }
        if b[..8] != MAGIC {
            return Err(magic_problem(&b[..8]));
        }
        let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        let version = u32_at(8);
        if version != VERSION {
            return Err(BinLogProblem::Version { found: version });
        }
        let flags = u32_at(12);
        if flags & !FLAG_DT != 0 {
            return Err(BinLogProblem::Flags { flags });
        }
        let mut c = [0u8; 8];
        c.copy_from_slice(&b[16..24]);
        Ok(BinHeader {
            version,
            flags,
            count: u64::from_le_bytes(c),
        })
    }
}

/// The magic as written in the message: ASCII as is, other bytes and the
/// quote as escapes (`\x00`, `\"`), escaped once.
fn magic_problem(found: &[u8]) -> BinLogProblem {
    BinLogProblem::Magic {
        found: found.escape_ascii().to_string(),
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
pub(crate) fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// The records of a binary log, read in blocks of whole records.
pub struct BinRecords<R: Read> {
    path: String,
    input: R,
    header: BinHeader,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    /// Records read so far (the next record's number is `read + 1`).
    read: u64,
}

/// Records per block read.
const BLOCK_RECORDS: usize = 16384;

/// Moves the unread bytes `buf[start..end]` to the front, then reads until
/// `buf` is full or the input ends (`eof` set); a block reader's refill.
pub(crate) fn refill<R: Read>(
    input: &mut R,
    buf: &mut [u8],
    (start, end, eof): (&mut usize, &mut usize, &mut bool),
    path: &str,
) -> Result<(), LogError> {
    if *start > 0 {
        buf.copy_within(*start..*end, 0);
        *end -= *start;
        *start = 0;
    }
    while !*eof && *end < buf.len() {
        match input.read(&mut buf[*end..]) {
            Ok(0) => *eof = true,
            Ok(n) => *end += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(err) => {
                return Err(LogError::Io {
                    path: path.to_string(),
                    err,
                })
            }
        }
    }
    Ok(())
}

impl<R: Read> BinRecords<R> {
    fn fill(&mut self) -> Result<(), LogError> {
        let at = (&mut self.start, &mut self.end, &mut self.eof);
        super::binary::refill(&mut self.input, &mut self.buf, at, &self.path)
    }
}

impl<R: Read> RawSource for BinRecords<R> {
    fn non_increasing(&self, record: u64, t: f64, prev: f64) -> LogError {
        BinLogProblem::NonIncreasing { record, t, prev }.at(&self.path)
    }

    fn bad_dt(&self, record: u64, value: f64) -> LogError {
        BinLogProblem::BadDt { record, value }.at(&self.path)
    }

    fn dt_mismatch(&self, record: u64, m: &DtMismatch) -> LogError {
        BinLogProblem::DtMismatch {
            record,
            value: m.dt,
            message: m.message(Place::Record),
        }
        .at(&self.path)
    }

    fn next_raw(&mut self) -> Result<Option<RawRecord>, LogError> {
        let len = self.header.record_len();
        if self.end - self.start < len && !self.eof {
            self.fill()?;
        }
        let record = self.read + 1;
        let offset = HEADER_LEN as u64 + self.read * len as u64;
        let count = self.header.count;
        let got = self.end - self.start;
        let problem = |p: BinLogProblem| Err(p.at(&self.path));
        if got == 0 {
            if count != 0 && self.read < count {
                return problem(BinLogProblem::MissingRecords {
                    count,
                    found: self.read,
                });
            }
            return Ok(None);
        }
        if got < len {
            return problem(BinLogProblem::Truncated {
                record,
                offset,
                bytes: got,
                expected: len,
            });
        }
        if count != 0 && self.read >= count {
            return problem(BinLogProblem::TrailingData { count });
        }
        let b = &self.buf[self.start..self.start + len];
        let mut v = [0.0f64; 8];
        for (i, x) in v.iter_mut().enumerate().take(len / 8) {
            *x = f64::from_le_bytes(b[8 * i..8 * i + 8].try_into().expect("8 bytes"));
            if !x.is_finite() {
                return problem(BinLogProblem::NotFinite {
                    record,
                    field: FIELDS[i],
                    value: *x,
                });
            }
        }
        self.start += len;
        self.read += 1;
        let mut inc = [0.0; 6];
        inc.copy_from_slice(&v[1..7]);
        Ok(Some(RawRecord {
            line: record,
            t: v[0],
            v: inc,
            dt: self.header.has_dt().then_some(v[7]),
            written: Written::Bits,
        }))
    }
}

/// Streaming reader of a binary log, over a file or any byte source.
pub type BinLogReader<R = Box<dyn Read + Send>> = LogReader<BinRecords<R>>;

impl BinLogReader {
    /// Opens a binary log; `nominal_dt` None means: the median of the
    /// first time differences (as [`super::ImuCsvReader::open`]).
    pub fn open(path: &Path, nominal_dt: Option<f64>) -> Result<Self, LogError> {
        let (file, name) = super::open_file(path)?;
        BinLogReader::from_reader(file, &name, &LogOptions::with_nominal_dt(nominal_dt))
    }
}

impl<R: Read> BinLogReader<R> {
    /// Reads the header from `input`; `name` is used in error messages.
    pub fn from_reader(mut input: R, name: &str, opts: &LogOptions) -> Result<Self, LogError> {
        let mut h = [0u8; HEADER_LEN];
        let n = read_full(&mut input, &mut h).map_err(|err| LogError::Io {
            path: name.to_string(),
            err,
        })?;
        let header = BinHeader::parse(&h[..n]).map_err(|p| p.at(name))?;
        let records = BinRecords {
            path: name.to_string(),
            input,
            header,
            buf: vec![0; BLOCK_RECORDS * header.record_len()],
            start: 0,
            end: 0,
            eof: false,
            read: 0,
        };
        let summary = LogSummary::start(name, LogFormat::Binary, Place::Record, header.has_dt());
        match LogReader::new(records, summary, opts) {
            Err(LogError::Empty { .. }) if header.count != 0 => {
                Err(BinLogProblem::MissingRecords {
                    count: header.count,
                    found: 0,
                }
                .at(name))
            }
            r => r,
        }
    }

    pub fn header(&self) -> BinHeader {
        self.source().header
    }
}

/// One record's bytes (7 or 8 little-endian f64).
pub fn encode_record(s: &ImuSample, with_dt: bool, out: &mut [u8; 64]) -> usize {
    let v = [
        s.t, s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, s.dv.z, s.dt,
    ];
    let n = if with_dt { 8 } else { 7 };
    for (i, x) in v.iter().take(n).enumerate() {
        out[8 * i..8 * i + 8].copy_from_slice(&x.to_le_bytes());
    }
    8 * n
}

/// Streaming writer of a binary log, atomic like [`crate::io::AtomicFile`]:
/// written under a temporary name in the target's folder, the record count
/// patched into the header and the file renamed into place by
/// [`BinLogWriter::commit`]. Dropped uncommitted, it vanishes.
pub struct BinLogWriter {
    file: AtomicFile,
    with_dt: bool,
    count: u64,
}

impl BinLogWriter {
    /// `with_dt`: store each sample's dt (flag bit 0). Without it, a reader
    /// derives dt from the time stamps as the CSV reader does.
    pub fn create(target: &Path, with_dt: bool) -> std::io::Result<Self> {
        let mut file = AtomicFile::create(target)?;
        let header = BinHeader {
            version: VERSION,
            flags: if with_dt { FLAG_DT } else { 0 },
            count: 0,
        };
        file.write_all(&header.to_bytes())?;
        Ok(BinLogWriter {
            file,
            with_dt,
            count: 0,
        })
    }

    pub fn write(&mut self, s: &ImuSample) -> std::io::Result<()> {
        let mut buf = [0u8; 64];
        let n = encode_record(s, self.with_dt, &mut buf);
        self.file.write_all(&buf[..n])?;
        self.count += 1;
        Ok(())
    }

    /// Samples written so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Patches the count, writes everything and syncs, without renaming
    /// (see [`Staged`]).
    pub fn finish(mut self) -> std::io::Result<Staged> {
        self.file.seek(SeekFrom::Start(COUNT_OFFSET))?;
        self.file.write_all(&self.count.to_le_bytes())?;
        self.file.finish()
    }

    pub fn commit(self) -> std::io::Result<()> {
        self.finish()?.persist()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use std::io::Cursor;

    fn sample(t: f64) -> ImuSample {
        ImuSample {
            t,
            dt: 0.01,
            dtheta: Vector3::new(1e-7, -2e-7, 3e-7),
            dv: Vector3::new(1e-4, 2e-4, 9.8e-2),
        }
    }

    fn bytes(with_dt: bool, count: u64, samples: &[ImuSample]) -> Vec<u8> {
        let header = BinHeader {
            version: VERSION,
            flags: if with_dt { FLAG_DT } else { 0 },
            count,
        };
        let mut b = header.to_bytes().to_vec();
        for s in samples {
            let mut r = [0u8; 64];
            let n = encode_record(s, with_dt, &mut r);
            b.extend_from_slice(&r[..n]);
        }
        b
    }

    fn read(b: Vec<u8>) -> Result<Vec<ImuSample>, LogError> {
        BinLogReader::from_reader(Cursor::new(b), "mem.bin", &LogOptions::default())?.collect()
    }

    #[test]
    fn reads_what_it_encodes_with_derived_dt() {
        let s: Vec<_> = (1..=5).map(|i| sample(i as f64 * 0.01)).collect();
        let got = read(bytes(false, 5, &s)).unwrap();
        assert_eq!(got.len(), 5);
        assert_eq!(got[3].t, s[3].t);
        assert_eq!(got[3].dtheta, s[3].dtheta);
        assert!((got[0].dt - 0.01).abs() < 1e-15);
        assert_eq!(got[2].dt, s[2].t - s[1].t);
    }

    #[test]
    fn names_the_record_of_each_problem() {
        let mut s: Vec<_> = (1..=4).map(|i| sample(i as f64 * 0.01)).collect();
        s[2].t = s[1].t;
        s[2].dv.x = 2e-4; // a repeated time; an identical record would be dropped
        let e = read(bytes(false, 0, &s)).unwrap_err().to_string();
        assert!(
            e.contains("mem.bin") && e.contains("record 3") && e.contains("does not increase"),
            "{e}"
        );
        let mut s2 = s.clone();
        s2[2].t = 1.0;
        s2[3].dv.y = f64::NAN;
        let e = read(bytes(false, 0, &s2)).unwrap_err().to_string();
        assert!(e.contains("record 4, field 'dv_y'"), "{e}");
        let mut b = bytes(true, 0, &s2[..2]);
        b.truncate(b.len() - 3);
        let e = read(b).unwrap_err().to_string();
        assert!(
            e.contains("record 2") && e.contains("61 of 64 bytes"),
            "{e}"
        );
        let e = read(bytes(false, 3, &s2[..2])).unwrap_err().to_string();
        assert!(e.contains("says 3 records, the file ends after 2"), "{e}");
        let e = read(bytes(false, 1, &s2[..2])).unwrap_err().to_string();
        assert!(e.contains("more data follows"), "{e}");
        let mut b = bytes(false, 0, &s2[..2]);
        b[8] = 2;
        assert!(read(b).unwrap_err().to_string().contains("version 2"));
        let e = read(
            b"t,dtheta_x
"
            .to_vec(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("not a sinscal binary log"), "{e}");
        let p = read(bytes(false, 0, &[])).unwrap_err();
        assert!(matches!(p, LogError::Empty { .. }));
    }
}
