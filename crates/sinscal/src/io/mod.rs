//! Files at the boundary: the IMU log in its formats (the native CSV and
//! binary logs, a CSV in a bench's own layout read through a column map,
//! the PSINS float32 layout), read from a file, a pipe or standard input
//! (`-`), the choice of format (stated in a log description or by the
//! caller, else by the first bytes and the name), and the outputs (atomic
//! files, output checks, sets of files committed together).
//!
//! Every format is a row source ([`stream::RawSource`]) under the one
//! [`stream::LogReader`], which does the checks every log gets.

use std::fs::File;
use std::io::{Cursor, Read};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

pub mod atomic;
pub mod binary;
mod bounds;
pub mod columns;
pub mod csv;
mod error;
pub mod output;
pub mod psins;
mod record;
pub mod spec;
pub mod stream;
mod timing;
mod unit_check;

pub use self::atomic::{write_atomic, AtomicFile, Staged};
use self::binary::{read_full, MAGIC};
pub use self::binary::{BinLogReader, BinLogWriter};
pub use self::bounds::{SampleBounds, BOUND_NOISE_SIGMAS};
pub use self::columns::MappedCsvWriter;
pub use self::csv::{ImuCsvReader, ImuCsvWriter, LOG_COLUMNS};
pub use self::error::{LogError, OutOfRange, RateMismatch, RateTooLow};
pub use self::output::{OutputError, Outputs};
pub use self::psins::PsinsWriter;
pub use self::spec::{LogSpec, LogSpecError, SampleKind};
pub use self::stream::{LogOptions, LogReader, LogReport, LogSummary, RawSource};
pub use crate::sample::ImuSample;

/// The log formats: CSV (the native header, or any layout through a
/// column map), the native binary log, and the PSINS float32 layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    Csv,
    Binary,
    Psins,
}

impl LogFormat {
    /// The format written to a path: `.bin` is binary, `.csv` is CSV,
    /// `.psins` is the PSINS layout (case-insensitive); anything else is
    /// `None`. (PSINS logs are often named `.bin` too: without the native
    /// magic such a file needs its format stated.)
    pub fn from_extension(path: &Path) -> Option<LogFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "bin" => Some(LogFormat::Binary),
            "csv" => Some(LogFormat::Csv),
            "psins" => Some(LogFormat::Psins),
            _ => None,
        }
    }

    /// The name in a log description or on a command line.
    pub fn key(self) -> &'static str {
        match self {
            LogFormat::Csv => "csv",
            LogFormat::Binary => "bin",
            LogFormat::Psins => "psins",
        }
    }

    /// The format of a log that starts with `head`: binary with the magic,
    /// or when named `.bin`; CSV otherwise.
    fn sniff(head: &[u8], path: &Path) -> LogFormat {
        if head.len() >= 8 && head[..8] == MAGIC {
            return LogFormat::Binary;
        }
        match LogFormat::from_extension(path) {
            Some(f @ (LogFormat::Binary | LogFormat::Psins)) => f,
            _ => LogFormat::Csv,
        }
    }

    /// The format of an existing file: binary when it starts with the magic
    /// or is named `.bin`, CSV otherwise. Reads the file's first bytes: for
    /// a pipe, use [`open_log_with`], which reads them once.
    pub fn detect(path: &Path) -> Result<LogFormat, LogError> {
        let mut f = File::open(path).map_err(|err| LogError::Io {
            path: path.display().to_string(),
            err,
        })?;
        let mut m = [0u8; 8];
        let n = read_full(&mut f, &mut m).map_err(|err| LogError::Io {
            path: path.display().to_string(),
            err,
        })?;
        Ok(LogFormat::sniff(&m[..n], path))
    }

    pub fn name(self) -> &'static str {
        match self {
            LogFormat::Csv => "CSV",
            LogFormat::Binary => "binary",
            LogFormat::Psins => "PSINS float32",
        }
    }
}

/// A stream of samples from a log of either format.
pub type LogSamples = Box<dyn Iterator<Item = Result<ImuSample, LogError>> + Send>;

/// Whether `path` is standard input (`-`).
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Whether a log can be read only once: standard input, a pipe, a FIFO,
/// a character device.
pub fn is_stream(path: &Path) -> bool {
    is_stdin(path) || std::fs::metadata(path).is_ok_and(|m| !m.is_file())
}

static STDIN_TAKEN: AtomicBool = AtomicBool::new(false);

/// The bytes of `path`, or of standard input for `-` (once per process).
fn open_input(path: &Path) -> Result<Box<dyn Read + Send>, LogError> {
    if is_stdin(path) {
        if STDIN_TAKEN.swap(true, Ordering::SeqCst) {
            return Err(LogError::Reread {
                path: "<standard input>".into(),
            });
        }
        return Ok(Box::new(std::io::stdin()));
    }
    let f = File::open(path).map_err(|err| LogError::Io {
        path: path.display().to_string(),
        err,
    })?;
    Ok(Box::new(f))
}

/// A log file opened for reading, with its name for messages.
fn open_file(path: &Path) -> Result<(Box<dyn Read + Send>, String), LogError> {
    let name = path.display().to_string();
    match File::open(path) {
        Ok(f) => Ok((Box::new(f), name)),
        Err(err) => Err(LogError::Io { path: name, err }),
    }
}

/// The name of a log in messages.
fn display_name(path: &Path) -> String {
    if is_stdin(path) {
        "<standard input>".into()
    } else {
        path.display().to_string()
    }
}

/// Samples handed from the reading thread per message.
const CHUNK: usize = 4096;

/// Opens a log as a checked sample stream (see [`stream`]) and its report.
/// The format is `opts.spec`'s (or that of the description beside the log,
/// `<log>.toml`), else sniffed from the first bytes, which are kept, so a
/// pipe or standard input (`-`) reads whole. The header, the nominal
/// interval, the sample rate and (for a log read through a description)
/// the units are checked here; the samples are then parsed on a second
/// thread, ahead of the consumer.
pub fn open_log_with(path: &Path, opts: &LogOptions) -> Result<(LogSamples, LogReport), LogError> {
    let name = display_name(path);
    // A set whose commit was killed is finished first (output module).
    output::settle_input(path).map_err(|e| LogError::Io {
        path: name.clone(),
        err: e.into(),
    })?;
    let found;
    let spec = match &opts.spec {
        Some(s) => Some(s),
        None => {
            found = LogSpec::resolve(path, None, None).map_err(|e| LogError::Spec(Box::new(e)))?;
            found.as_ref()
        }
    };
    let mut input = open_input(path)?;
    let mut head = [0u8; 8];
    let n = read_full(&mut input, &mut head).map_err(|err| LogError::Io {
        path: name.clone(),
        err,
    })?;
    let input: Box<dyn Read + Send> = Box::new(Cursor::new(head[..n].to_vec()).chain(input));
    let sniffed = LogFormat::sniff(&head[..n], path);
    let format = spec.and_then(|s| s.format).unwrap_or(sniffed);
    let spec_err = |message: String| {
        LogError::Spec(Box::new(LogSpecError::Format {
            log: name.clone(),
            message,
        }))
    };
    if sniffed == LogFormat::Binary && head[..n] == MAGIC && format != LogFormat::Binary {
        return Err(spec_err(format!(
            "starts with the magic of a sinscal binary log, but {} says it is {}",
            spec.map_or("the caller", |s| s.source.as_str()),
            format.key()
        )));
    }
    let mut opts = opts.clone();
    if opts.nominal_dt.is_none() {
        if let Some((r, s)) = spec.and_then(|s| s.sample_rate_hz.map(|r| (r, s))) {
            opts.nominal_dt = Some(1.0 / r);
            opts.nominal_source = Some(format!("sample_rate_hz in {}", s.source));
        }
    }
    let samples: (LogSamples, LogReport) = match format {
        LogFormat::Binary => {
            let r = BinLogReader::from_reader(input, &name, &opts)?;
            let report = r.report();
            (prefetch(r), report)
        }
        LogFormat::Csv => match spec.and_then(|s| s.columns.as_ref().map(|m| (s, m))) {
            None => {
                let r = ImuCsvReader::from_reader(input, &name, &opts)?;
                let report = r.report();
                (prefetch(r), report)
            }
            Some((spec, map)) => {
                let rows = columns::MappedRows::new(input, &name, spec, map)?;
                let summary =
                    LogSummary::start(&name, LogFormat::Csv, stream::Place::Line, map.dt.is_some());
                let check = unit_check::UnitCheck::for_map(&name, spec, map);
                let r = LogReader::with_check(rows, summary, &opts, Some(check))?;
                let report = r.report();
                (prefetch(r), report)
            }
        },
        LogFormat::Psins => {
            if opts.nominal_dt.is_none() {
                // Every record gets this interval: the stamps check it.
                opts.nominal_dt = opts.fallback_dt;
                opts.nominal_source = Some(
                    opts.fallback_source
                        .clone()
                        .unwrap_or_else(|| stream::PLAN_RATE.into()),
                );
            }
            let dt = opts.nominal_dt.ok_or_else(|| {
                LogError::Spec(Box::new(LogSpecError::NeedsRate {
                    log: name.clone(),
                    format: "PSINS float32",
                }))
            })?;
            let rows = psins::PsinsRecords::new(input, &name, dt);
            let summary = LogSummary::start(&name, LogFormat::Psins, stream::Place::Record, false);
            let check = unit_check::UnitCheck::new(
                &name,
                spec.map_or("the PSINS layout", |s| s.source.as_str()),
                "format (PSINS: dv in m/s)",
                "format (PSINS: dtheta in rad)",
            );
            let r = LogReader::with_check(rows, summary, &opts, Some(check))?;
            let report = r.report();
            (prefetch(r), report)
        }
    };
    Ok(samples)
}

/// Opens a log of either format (see [`open_log_with`]); `nominal_dt` as
/// in [`ImuCsvReader::open`], no bounds.
pub fn open_log(path: &Path, nominal_dt: Option<f64>) -> Result<LogSamples, LogError> {
    let opts = LogOptions {
        nominal_dt,
        ..LogOptions::default()
    };
    Ok(open_log_with(path, &opts)?.0)
}

/// Runs `samples` on a thread of its own, handing them over in chunks
/// through a bounded channel (order kept; stops at the first error; the
/// thread ends when the consumer drops the stream).
fn prefetch<I>(samples: I) -> LogSamples
where
    I: Iterator<Item = Result<ImuSample, LogError>> + Send + 'static,
{
    let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Vec<ImuSample>, LogError>>(8);
    std::thread::spawn(move || {
        let mut buf = Vec::with_capacity(CHUNK);
        for s in samples {
            match s {
                Ok(s) => {
                    buf.push(s);
                    if buf.len() == CHUNK {
                        let full = std::mem::replace(&mut buf, Vec::with_capacity(CHUNK));
                        if tx.send(Ok(full)).is_err() {
                            return;
                        }
                    }
                }
                Err(e) => {
                    let _ = tx.send(Ok(std::mem::take(&mut buf)));
                    let _ = tx.send(Err(e));
                    return;
                }
            }
        }
        if !buf.is_empty() {
            let _ = tx.send(Ok(buf));
        }
    });
    Box::new(Prefetched {
        rx,
        current: Vec::new().into_iter(),
    })
}

/// The consumer's side of [`prefetch`].
struct Prefetched {
    rx: std::sync::mpsc::Receiver<Result<Vec<ImuSample>, LogError>>,
    current: std::vec::IntoIter<ImuSample>,
}

impl Iterator for Prefetched {
    type Item = Result<ImuSample, LogError>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.current.next() {
                return Some(Ok(s));
            }
            match self.rx.recv().ok()? {
                Ok(chunk) => self.current = chunk.into_iter(),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// A log writer of any format, atomic (nothing appears before `commit`).
pub enum LogWriter {
    Csv(ImuCsvWriter),
    Binary(BinLogWriter),
    Psins(PsinsWriter),
    Mapped(MappedCsvWriter),
}

impl LogWriter {
    /// `with_dt` applies to the binary format; the CSV writer writes the
    /// seven columns without `dt`.
    pub fn create(target: &Path, format: LogFormat, with_dt: bool) -> std::io::Result<Self> {
        Ok(match format {
            LogFormat::Csv => LogWriter::Csv(ImuCsvWriter::create(target)?),
            LogFormat::Binary => LogWriter::Binary(BinLogWriter::create(target, with_dt)?),
            LogFormat::Psins => LogWriter::Psins(PsinsWriter::create(target)?),
        })
    }

    /// A CSV in the layout and units of a description's column map.
    pub fn create_mapped(target: &Path, spec: &LogSpec) -> Result<Self, LogError> {
        Ok(LogWriter::Mapped(MappedCsvWriter::create(target, spec)?))
    }

    pub fn write(&mut self, s: &ImuSample) -> std::io::Result<()> {
        match self {
            LogWriter::Csv(w) => w.write(s),
            LogWriter::Binary(w) => w.write(s),
            LogWriter::Psins(w) => w.write(s),
            LogWriter::Mapped(w) => w.write(s),
        }
    }

    /// Writes everything and syncs, without renaming (see [`Staged`]).
    pub fn finish(self) -> std::io::Result<Staged> {
        match self {
            LogWriter::Csv(w) => w.finish(),
            LogWriter::Binary(w) => w.finish(),
            LogWriter::Psins(w) => w.finish(),
            LogWriter::Mapped(w) => w.finish(),
        }
    }

    pub fn commit(self) -> std::io::Result<()> {
        self.finish()?.persist()
    }
}
