//! The IMU log as CSV, streamed.
//!
//! Header `t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z` with an optional
//! trailing `dt` column; `t` is the end of the sample interval (s),
//! increments in rad and m/s along the body axes. Operations follow each
//! other in time order; gaps between them are allowed.
//!
//! The parser is our own: lines are found with `memchr` in a 1 MiB buffer
//! and the cells parsed with `fast-float2` (correctly rounded, like
//! `str::parse`), with no allocation per row. Every line must end with a
//! newline, the last one included: a file cut inside its last number
//! would otherwise read as a value 10ⁿ times too small or too large.

use std::io::{Read, Write};
use std::path::Path;

use super::atomic::{AtomicFile, Staged};
use super::record::{text_res, Written};
use super::stream::{DtMismatch, LogOptions, LogReader, LogSummary, Place, RawRecord, RawSource};
use super::LogError;
use super::LogFormat;
use crate::sample::ImuSample;

pub const LOG_COLUMNS: [&str; 7] = [
    "t", "dtheta_x", "dtheta_y", "dtheta_z", "dv_x", "dv_y", "dv_z",
];

/// The longest header line and data line accepted (bytes).
const MAX_HEADER: usize = 4096;
const MAX_LINE: usize = 1 << 16;
/// Longest cell text shown in a message (characters).
const SHOW: usize = 40;

/// A cell's bytes for a message: escaped, at most [`SHOW`] characters.
pub(crate) fn show(raw: &[u8]) -> String {
    show_up_to(raw, SHOW)
}

fn show_up_to(raw: &[u8], max: usize) -> String {
    let s = raw.escape_ascii().to_string();
    if s.chars().count() > max {
        format!("{}…", s.chars().take(max).collect::<String>())
    } else {
        s
    }
}

/// Why a line is not text, if it is not: NUL or control bytes, or not UTF-8.
fn not_text(line: &[u8]) -> Option<String> {
    let bad = line
        .iter()
        .filter(|&&b| b == 0 || (b < 0x20 && b != b'\t' && b != b'\r') || b == 0x7f)
        .count();
    if bad > 0 {
        return Some(format!(
            "{} of its {} bytes are control bytes (binary data?)",
            bad,
            line.len()
        ));
    }
    if std::str::from_utf8(line).is_err() {
        return Some(format!(
            "its {} bytes are not UTF-8 text (binary data?)",
            line.len()
        ));
    }
    None
}

/// The lines of a text log, found with `memchr` in a growing buffer (used
/// by the native CSV rows and the column-mapped CSV of [`super::columns`]).
pub(crate) struct Lines<R: Read> {
    pub(crate) path: String,
    input: R,
    pub(crate) buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    /// Number of the last line taken from the buffer.
    pub(crate) line: u64,
}

/// The rows of a CSV log as parsed records.
pub struct CsvRows<R: Read> {
    lines: Lines<R>,
    columns: usize,
}

pub(crate) enum Line {
    /// A complete line (without its newline), as a range of `buf`.
    Full(usize, usize),
    /// The input ended after this many bytes without a newline.
    Unterminated(usize, usize),
    End,
}

impl<R: Read> Lines<R> {
    pub(crate) fn new(input: R, path: &str) -> Self {
        Lines {
            path: path.to_string(),
            input,
            buf: vec![0; 1 << 20],
            start: 0,
            end: 0,
            eof: false,
            line: 0,
        }
    }

    /// The next line of at most `max` bytes; a longer one is an error.
    pub(crate) fn take_line(&mut self, max: usize) -> Result<Line, LogError> {
        let mut searched = self.start;
        loop {
            if let Some(i) = memchr::memchr(b'\n', &self.buf[searched..self.end]) {
                let (a, b) = (self.start, searched + i);
                self.start = b + 1;
                self.line += 1;
                return Ok(Line::Full(a, b));
            }
            searched = self.end;
            if self.end - self.start > max {
                return Err(self.too_long(max));
            }
            if self.eof {
                if self.start == self.end {
                    return Ok(Line::End);
                }
                let (a, b) = (self.start, self.end);
                self.start = self.end;
                self.line += 1;
                return Ok(Line::Unterminated(a, b));
            }
            // Move the partial line to the front and read more.
            if self.start > 0 {
                self.buf.copy_within(self.start..self.end, 0);
                self.end -= self.start;
                searched -= self.start;
                self.start = 0;
            }
            if self.end == self.buf.len() {
                let n = self.buf.len();
                self.buf.resize(2 * n, 0);
            }
            let n = loop {
                match self.input.read(&mut self.buf[self.end..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(err) => {
                        return Err(LogError::Io {
                            path: self.path.clone(),
                            err,
                        })
                    }
                }
            };
            if n == 0 {
                self.eof = true;
            }
            self.end += n;
        }
    }

    fn too_long(&self, max: usize) -> LogError {
        let head = &self.buf[self.start..(self.start + 64).min(self.end)];
        let what = match not_text(head) {
            Some(w) => w,
            None => format!("longer than {max} bytes without a newline"),
        };
        LogError::NotText {
            path: self.path.clone(),
            line: self.line + 1,
            what,
        }
    }
}

impl<R: Read> CsvRows<R> {
    /// Reads and checks the header.
    pub(crate) fn new(input: R, path: &str) -> Result<(Self, bool), LogError> {
        let mut rows = CsvRows {
            lines: Lines::new(input, path),
            columns: 7,
        };
        let header = rows.lines.take_line(MAX_HEADER)?;
        let expected = LOG_COLUMNS.join(",");
        let (a, b) = match header {
            Line::End => {
                return Err(LogError::Header {
                    path: rows.lines.path,
                    found: String::new(),
                    expected,
                })
            }
            Line::Full(a, b) | Line::Unterminated(a, b) => (a, b),
        };
        let text = &rows.lines.buf[a..b];
        if let Some(what) = not_text(text) {
            return Err(LogError::NotText {
                path: rows.lines.path,
                line: 1,
                what,
            });
        }
        let text = std::str::from_utf8(text).unwrap_or_default();
        let names: Vec<&str> = text
            .trim_end_matches('\r')
            .split(',')
            .map(str::trim)
            .collect();
        let ok7 = names.len() >= 7 && names[..7].iter().zip(LOG_COLUMNS).all(|(a, b)| *a == b);
        let has_dt = names.len() == 8 && names[7] == "dt";
        if !ok7 || !(names.len() == 7 || has_dt) {
            return Err(LogError::Header {
                path: rows.lines.path,
                found: show_up_to(names.join(",").as_bytes(), 400),
                expected,
            });
        }
        rows.columns = names.len();
        Ok((rows, has_dt))
    }

    fn cell_error(&self, i: usize, raw: &[u8], message: &str) -> LogError {
        LogError::Cell {
            path: self.lines.path.clone(),
            line: self.lines.line,
            column: if i < 7 { LOG_COLUMNS[i] } else { "dt" }.to_string(),
            value: show(trim(raw)),
            message: message.to_string(),
        }
    }

    /// Parses one line: each number is read in place (`parse_partial`),
    /// then a comma or the end of the line must follow.
    fn parse(&self, a: usize, b: usize) -> Result<RawRecord, LogError> {
        let mut line = &self.lines.buf[a..b];
        if let [rest @ .., b'\r'] = line {
            line = rest;
        }
        let is_space = |c: u8| c == b' ' || c == b'\t';
        let mut cells = [0.0f64; 8];
        // Half a unit in the last digit of t and of dt, as written.
        let mut res = [0.0f64; 2];
        let mut pos = 0;
        for (i, cell) in cells.iter_mut().enumerate().take(self.columns) {
            let start = pos;
            while pos < line.len() && is_space(line[pos]) {
                pos += 1;
            }
            let parsed = fast_float2::parse_partial::<f64, _>(&line[pos..]);
            let ok = match parsed {
                Ok((v, n)) if n > 0 => {
                    if i == 0 || i == 7 {
                        res[i / 7] = text_res(&line[pos..pos + n]);
                    }
                    pos += n;
                    while pos < line.len() && is_space(line[pos]) {
                        pos += 1;
                    }
                    let last = i + 1 == self.columns;
                    let end_ok = pos == line.len() || line[pos] == b',';
                    if end_ok && (last || pos != line.len()) {
                        Some(v)
                    } else {
                        None
                    }
                }
                _ => None,
            };
            let cell_end =
                |from: usize| memchr::memchr(b',', &line[from..]).map_or(line.len(), |k| from + k);
            match ok {
                Some(v) if v.is_finite() => *cell = v,
                Some(_) => {
                    return Err(self.cell_error(
                        i,
                        &line[start..cell_end(start)],
                        "is not finite: expected a finite number, not NaN or infinity",
                    ))
                }
                None => {
                    // Too few cells, or a cell that is not a number.
                    let end = cell_end(start);
                    if end == line.len() && i + 1 < self.columns && ok_number(&line[start..end]) {
                        return Err(self.columns_error(line));
                    }
                    return Err(self.cell_error(
                        i,
                        &line[start..end],
                        "is not a number: expected a decimal number in SI units",
                    ));
                }
            }
            if pos < line.len() {
                pos += 1; // the comma
            }
        }
        if pos < line.len() || line.last() == Some(&b',') {
            return Err(self.columns_error(line));
        }
        let mut v = [0.0; 6];
        v.copy_from_slice(&cells[1..7]);
        Ok(RawRecord {
            line: self.lines.line,
            t: cells[0],
            v,
            dt: (self.columns == 8).then_some(cells[7]),
            written: Written::Text {
                t: res[0],
                dt: res[1],
            },
        })
    }

    /// A line with the wrong number of cells (or binary data).
    fn columns_error(&self, line: &[u8]) -> LogError {
        if let Some(what) = not_text(line) {
            return LogError::NotText {
                path: self.lines.path.clone(),
                line: self.lines.line,
                what,
            };
        }
        LogError::ColumnCount {
            path: self.lines.path.clone(),
            line: self.lines.line,
            found: memchr::memchr_iter(b',', line).count() + 1,
            expected: self.columns,
        }
    }
}

/// Whether a cell is a whole number (for telling a short row from a bad cell).
fn ok_number(raw: &[u8]) -> bool {
    let t = trim(raw);
    matches!(fast_float2::parse_partial::<f64, _>(t), Ok((_, n)) if n == t.len() && n > 0)
}

fn trim(raw: &[u8]) -> &[u8] {
    let is_space = |c: &u8| *c == b' ' || *c == b'\t';
    let a = raw.iter().position(|c| !is_space(c)).unwrap_or(raw.len());
    let b = raw.iter().rposition(|c| !is_space(c)).map_or(a, |i| i + 1);
    &raw[a..b]
}

/// A time that does not increase, at a CSV line.
pub(crate) fn non_increasing_at(path: &str, line: u64, t: f64, prev: f64) -> LogError {
    LogError::NonIncreasing {
        path: path.to_string(),
        line,
        t,
        prev,
    }
}

/// A sample interval column that contradicts the time stamps, at a CSV
/// line.
pub(crate) fn dt_mismatch_at(path: &str, line: u64, column: &str, m: &DtMismatch) -> LogError {
    LogError::Cell {
        path: path.to_string(),
        line,
        column: column.to_string(),
        value: m.dt.to_string(),
        message: m.message(Place::Line),
    }
}

/// A sample interval column that is not positive, at a CSV line;
/// `expected` says what the column holds.
pub(crate) fn bad_dt_at(path: &str, line: u64, column: &str, d: f64, expected: &str) -> LogError {
    LogError::Cell {
        path: path.to_string(),
        line,
        column: column.to_string(),
        value: d.to_string(),
        message: format!("is not positive: expected {expected}"),
    }
}

impl<R: Read> RawSource for CsvRows<R> {
    fn non_increasing(&self, line: u64, t: f64, prev: f64) -> LogError {
        non_increasing_at(&self.lines.path, line, t, prev)
    }

    fn bad_dt(&self, line: u64, d: f64) -> LogError {
        bad_dt_at(
            &self.lines.path,
            line,
            "dt",
            d,
            "the sample interval in seconds",
        )
    }

    fn dt_mismatch(&self, line: u64, m: &DtMismatch) -> LogError {
        dt_mismatch_at(&self.lines.path, line, "dt", m)
    }

    fn next_raw(&mut self) -> Result<Option<RawRecord>, LogError> {
        loop {
            match self.lines.take_line(MAX_LINE)? {
                Line::End => return Ok(None),
                Line::Full(a, b) => {
                    if a == b {
                        continue; // empty lines are skipped
                    }
                    return self.parse(a, b).map(Some);
                }
                Line::Unterminated(a, b) => {
                    let last = self.lines.buf[a..b]
                        .rsplit(|&c| c == b',')
                        .next()
                        .unwrap_or(&[]);
                    return Err(LogError::CutOff {
                        path: self.lines.path.clone(),
                        line: self.lines.line,
                        value: show(trim(last)),
                    });
                }
            }
        }
    }
}

/// Streaming reader of an IMU CSV log over any byte source. Each sample's
/// `dt` is the `dt` column when present, else the time since the previous
/// sample, or the nominal interval after a gap (more than 1.5 nominal
/// intervals). See [`super::stream`] for the checks.
pub type ImuCsvReader<R = Box<dyn Read + Send>> = LogReader<CsvRows<R>>;

impl ImuCsvReader {
    /// Opens a log; `nominal_dt` None means: the median of the first time
    /// differences.
    pub fn open(path: &Path, nominal_dt: Option<f64>) -> Result<Self, LogError> {
        let (file, name) = super::open_file(path)?;
        ImuCsvReader::from_reader(file, &name, &LogOptions::with_nominal_dt(nominal_dt))
    }
}

impl<R: Read> ImuCsvReader<R> {
    /// Reads the header from `input`; `name` is used in messages.
    pub fn from_reader(input: R, name: &str, opts: &LogOptions) -> Result<Self, LogError> {
        let (rows, has_dt) = CsvRows::new(input, name)?;
        let summary = LogSummary::start(name, LogFormat::Csv, Place::Line, has_dt);
        LogReader::new(rows, summary, opts)
    }

    pub fn has_dt(&self) -> bool {
        self.source().columns == 8
    }
}

/// Streaming writer of the IMU CSV log (atomic: commit at the end).
pub struct ImuCsvWriter {
    file: AtomicFile,
    line: String,
}

impl ImuCsvWriter {
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let mut file = AtomicFile::create(target)?;
        writeln!(file, "{}", LOG_COLUMNS.join(","))?;
        Ok(ImuCsvWriter {
            file,
            line: String::with_capacity(160),
        })
    }

    pub fn write(&mut self, s: &ImuSample) -> std::io::Result<()> {
        use std::fmt::Write as _;
        self.line.clear();
        // `{:e}` prints the shortest decimal that round-trips exactly.
        let _ = write!(
            self.line,
            "{},{:e},{:e},{:e},{:e},{:e},{:e}",
            s.t, s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, s.dv.z
        );
        self.line.push('\n');
        self.file.write_all(self.line.as_bytes())
    }

    /// Writes everything and syncs, without renaming (see [`Staged`]).
    pub fn finish(self) -> std::io::Result<Staged> {
        self.file.finish()
    }

    pub fn commit(self) -> std::io::Result<()> {
        self.file.commit()
    }
}
