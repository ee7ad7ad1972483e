//! A CSV log in a bench's own layout, read through a column map
//! ([`super::spec::ColumnMap`]): any delimiter, a header or none, extra
//! columns (even text) that are ignored, time in s, ms, µs or ns, and
//! increments or mean rates in the units the map states. The lines are
//! found by the same reader as the native CSV's (`csv::Lines`),
//! the records then go through the same checks ([`super::stream`]) as
//! every log's.

use std::io::{Read, Write};
use std::path::Path;

use super::atomic::{AtomicFile, Staged};
use super::csv::{show, Line, Lines};
use super::record::{text_res, Written};
use super::spec::{ColumnMap, ColumnRef, LogSpec, LogSpecError, SampleKind};
use super::stream::{DtMismatch, RawRecord, RawSource};
use super::LogError;
use crate::sample::ImuSample;

const MAX_HEADER: usize = 1 << 16;
const MAX_LINE: usize = 1 << 16;

/// Index of each quantity's cell in a row (0-based), in record order:
/// t, gyro x y z, accel x y z, then dt when mapped.
pub struct MappedRows<R: Read> {
    lines: Lines<R>,
    delimiter: u8,
    cells: Vec<usize>,
    /// Field names of the cells above, for messages.
    names: Vec<String>,
    scale: Vec<Scale>,
    width: usize,
    has_dt: bool,
    kind: SampleKind,
    /// The first `width` cells of the current row (byte ranges), reused
    /// from row to row.
    spans: Vec<(usize, usize)>,
}

fn split(line: &[u8], delimiter: u8) -> Vec<&[u8]> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    line.split(move |c| *c == delimiter).collect()
}

/// The byte ranges of the first `width` cells of `line` into `spans`
/// (fewer when the line has fewer), without allocating.
fn split_first(line: &[u8], delimiter: u8, width: usize, spans: &mut Vec<(usize, usize)>) {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    spans.clear();
    let mut start = 0;
    for end in memchr::memchr_iter(delimiter, line) {
        if spans.len() == width {
            return;
        }
        spans.push((start, end));
        start = end + 1;
    }
    if spans.len() < width {
        spans.push((start, line.len()));
    }
}

fn clean(cell: &[u8]) -> &[u8] {
    let is_space = |c: &u8| *c == b' ' || *c == b'\t';
    let a = cell.iter().position(|c| !is_space(c)).unwrap_or(cell.len());
    let b = cell.iter().rposition(|c| !is_space(c)).map_or(a, |i| i + 1);
    let c = &cell[a..b];
    match c {
        [b'"', inner @ .., b'"'] => inner,
        _ => c,
    }
}

impl<R: Read> MappedRows<R> {
    /// Skips the preamble, reads the header (when there is one) and finds
    /// every mapped column.
    pub(crate) fn new(
        input: R,
        log: &str,
        spec: &LogSpec,
        map: &ColumnMap,
    ) -> Result<Self, LogError> {
        let mut lines = Lines::new(input, log);
        for _ in 0..map.skip_lines {
            if let Line::End = lines.take_line(MAX_LINE)? {
                return Err(LogError::Empty { path: log.into() });
            }
        }
        let mut wanted: Vec<(String, &ColumnRef, f64)> =
            vec![("time.column".into(), &map.time.columns[0], map.time.factor)];
        for (name, m) in [("gyro", &map.gyro), ("accel", &map.accel)] {
            for (i, c) in m.columns.iter().enumerate() {
                wanted.push((format!("{name}.columns[{i}]"), c, m.factor));
            }
        }
        if let Some(d) = &map.dt {
            wanted.push(("dt.column".into(), &d.columns[0], d.factor));
        }
        let header: Option<Vec<String>> = if map.header {
            let (a, b) = match lines.take_line(MAX_HEADER)? {
                Line::End => return Err(LogError::Empty { path: log.into() }),
                Line::Full(a, b) | Line::Unterminated(a, b) => (a, b),
            };
            let text = String::from_utf8_lossy(&lines.buf[a..b]).into_owned();
            Some(
                split(text.as_bytes(), map.delimiter)
                    .into_iter()
                    .map(|c| String::from_utf8_lossy(clean(c)).into_owned())
                    .collect(),
            )
        } else {
            None
        };
        let mut cells = Vec::new();
        let mut names = Vec::new();
        let mut scale = Vec::new();
        for (k, (field, c, factor)) in wanted.into_iter().enumerate() {
            let index = match (c, &header) {
                (ColumnRef::Position(p), Some(h)) if *p > h.len() => {
                    return Err(missing(log, spec, &field, c, h, lines.line));
                }
                (ColumnRef::Position(p), _) => p - 1,
                (ColumnRef::Name(n), Some(h)) => match h.iter().position(|x| x == n.trim()) {
                    Some(i) => i,
                    None => return Err(missing(log, spec, &field, c, h, lines.line)),
                },
                (ColumnRef::Name(_), None) => unreachable_name(),
            };
            cells.push(index);
            names.push(match (c, &header) {
                (ColumnRef::Name(n), _) => n.clone(),
                (ColumnRef::Position(p), Some(h)) => h[p - 1].clone(),
                (ColumnRef::Position(p), None) => format!("column {p}"),
            });
            // Time and dt (the first and the eighth field) in s, ms, µs
            // or ns: divided by 1, 1e3, 1e6, 1e9, which gives the f64
            // nearest the time in s (times the factor can be an ulp off,
            // and its shortest decimal then 17 digits long).
            let time = k == 0 || k == 7;
            scale.push(match per_unit(factor) {
                Some(n) if time => Scale::Per(n),
                _ => Scale::Times(factor),
            });
        }
        let width = cells.iter().max().map_or(0, |m| m + 1);
        Ok(MappedRows {
            lines,
            delimiter: map.delimiter,
            cells,
            names,
            scale,
            width,
            has_dt: map.dt.is_some(),
            kind: map.kind,
            spans: Vec::with_capacity(width),
        })
    }

    fn parse(&mut self, a: usize, b: usize) -> Result<RawRecord, LogError> {
        let raw = &self.lines.buf[a..b];
        split_first(raw, self.delimiter, self.width, &mut self.spans);
        let path = &self.lines.path;
        let line = self.lines.line;
        if self.spans.len() < self.width {
            if std::str::from_utf8(raw).is_err() || raw.contains(&0) {
                return Err(LogError::NotText {
                    path: path.clone(),
                    line,
                    what: "not UTF-8 text (binary data?)".into(),
                });
            }
            return Err(LogError::ColumnCount {
                path: path.clone(),
                line,
                found: split(raw, self.delimiter).len(),
                expected: self.width,
            });
        }
        let mut v = [0.0f64; 8];
        // Half a unit in the last digit of t and of dt, as written, in s.
        let mut res = [0.0f64; 2];
        for (k, (&i, &f)) in self.cells.iter().zip(&self.scale).enumerate() {
            let (from, to) = self.spans[i];
            let c = clean(&raw[from..to]);
            if k == 0 || k == 7 {
                res[k / 7] = f.apply(text_res(c)).abs();
            }
            let x = match fast_float2::parse_partial::<f64, _>(c) {
                Ok((x, n)) if n == c.len() && n > 0 => x,
                _ => {
                    return Err(LogError::Cell {
                        path: path.clone(),
                        line,
                        column: self.names[k].clone(),
                        value: show(c),
                        message: "is not a number: expected a decimal number".into(),
                    })
                }
            };
            if !x.is_finite() {
                return Err(LogError::Cell {
                    path: path.clone(),
                    line,
                    column: self.names[k].clone(),
                    value: show(c),
                    message: "is not finite: expected a finite number, not NaN or infinity".into(),
                });
            }
            v[k] = f.apply(x);
        }
        let mut inc = [0.0; 6];
        inc.copy_from_slice(&v[1..7]);
        Ok(RawRecord {
            line,
            t: v[0],
            v: inc,
            dt: self.has_dt.then_some(v[7]),
            written: Written::Text {
                t: res[0],
                dt: res[1],
            },
        })
    }
}

/// How a column's values become SI.
#[derive(Debug, Clone, Copy)]
enum Scale {
    Times(f64),
    /// Divided by a whole number (a time unit: 1e3 for ms).
    Per(f64),
}

impl Scale {
    fn apply(self, x: f64) -> f64 {
        match self {
            Scale::Times(f) => x * f,
            Scale::Per(n) => x / n,
        }
    }
}

/// The whole number n with `factor` = 1/n to rounding (1, 1e-3, 1e-6,
/// 1e-9), if there is one.
fn per_unit(factor: f64) -> Option<f64> {
    let n = (1.0 / factor).round();
    (n >= 1.0 && (n * factor - 1.0).abs() <= 4.0 * f64::EPSILON).then_some(n)
}

/// A named column is refused for a log without a header when the spec is
/// read, so this cannot happen; kept total without a panic.
fn unreachable_name() -> usize {
    usize::MAX
}

fn missing(
    log: &str,
    spec: &LogSpec,
    field: &str,
    c: &ColumnRef,
    header: &[String],
    header_line: u64,
) -> LogError {
    let found = match c {
        ColumnRef::Position(_) => format!("the header has {} columns", header.len()),
        ColumnRef::Name(_) => {
            let list: Vec<String> = header.iter().take(20).map(|h| format!("'{h}'")).collect();
            format!(
                "the header (line {}) names {}{}",
                header_line,
                list.join(", "),
                if header.len() > 20 { ", …" } else { "" }
            )
        }
    };
    LogError::Spec(Box::new(LogSpecError::MissingColumn {
        log: log.to_string(),
        spec: spec.source.clone(),
        field: field.to_string(),
        column: c.to_string(),
        found,
    }))
}

impl<R: Read> RawSource for MappedRows<R> {
    fn non_increasing(&self, line: u64, t: f64, prev: f64) -> LogError {
        super::csv::non_increasing_at(&self.lines.path, line, t, prev)
    }

    fn bad_dt(&self, line: u64, d: f64) -> LogError {
        let column = self.names.last().map_or("dt", String::as_str);
        super::csv::bad_dt_at(&self.lines.path, line, column, d, "the sample interval")
    }

    fn dt_mismatch(&self, line: u64, m: &DtMismatch) -> LogError {
        let column = self.names.last().map_or("dt", String::as_str);
        super::csv::dt_mismatch_at(&self.lines.path, line, column, m)
    }

    fn next_raw(&mut self) -> Result<Option<RawRecord>, LogError> {
        loop {
            match self.lines.take_line(MAX_LINE)? {
                Line::End => return Ok(None),
                Line::Full(a, b) => {
                    let l = &self.lines.buf[a..b];
                    if l.is_empty() || l == b"\r" {
                        continue;
                    }
                    return self.parse(a, b).map(Some);
                }
                Line::Unterminated(a, b) => {
                    let last = self.lines.buf[a..b]
                        .rsplit(|&c| c == self.delimiter)
                        .next()
                        .unwrap_or(&[]);
                    return Err(LogError::CutOff {
                        path: self.lines.path.clone(),
                        line: self.lines.line,
                        value: show(clean(last)),
                    });
                }
            }
        }
    }

    fn kind(&self) -> SampleKind {
        self.kind
    }
}

/// Writes a log in the layout of a column map (named columns, in the
/// order time, gyro x y z, accel x y z, dt when mapped; or positions,
/// which must then be 1…N), in the map's units. Rates are written as the
/// mean over each interval, Δθ/dt and Δv/dt.
pub struct MappedCsvWriter {
    file: AtomicFile,
    order: Vec<usize>,
    scale: [f64; 8],
    kind: SampleKind,
    delimiter: u8,
    width: usize,
    line: String,
}

impl MappedCsvWriter {
    pub fn create(target: &Path, spec: &LogSpec) -> Result<Self, LogError> {
        let map = spec.columns.as_ref().ok_or_else(|| {
            LogError::Spec(Box::new(LogSpecError::Format {
                log: target.display().to_string(),
                message: format!("{} has no column map to write the CSV by", spec.source),
            }))
        })?;
        let mut cols: Vec<&ColumnRef> = vec![&map.time.columns[0]];
        cols.extend(map.gyro.columns.iter());
        cols.extend(map.accel.columns.iter());
        if let Some(d) = &map.dt {
            cols.push(&d.columns[0]);
        }
        let n = cols.len();
        let positions: Vec<usize> = cols
            .iter()
            .map(|c| match c {
                ColumnRef::Position(p) => *p,
                ColumnRef::Name(_) => 0,
            })
            .collect();
        let named = positions.iter().all(|p| *p == 0);
        let order: Vec<usize> = if named {
            (0..n).collect()
        } else {
            let mut sorted = positions.clone();
            sorted.sort_unstable();
            if sorted != (1..=n).collect::<Vec<_>>() {
                return Err(LogError::Spec(Box::new(LogSpecError::Format {
                    log: target.display().to_string(),
                    message: format!(
                        "{}: to write a log by this column map, its columns must all be names, or the positions 1 to {n}",
                        spec.source
                    ),
                })));
            }
            // order[k] = the record field written in cell k.
            (1..=n)
                .map(|p| positions.iter().position(|q| *q == p).unwrap_or(0))
                .collect()
        };
        let io = |err: std::io::Error| LogError::Io {
            path: target.display().to_string(),
            err,
        };
        let mut file = AtomicFile::create(target).map_err(io)?;
        let d = map.delimiter as char;
        if map.header {
            let names: Vec<String> = order
                .iter()
                .map(|&k| match cols[k] {
                    ColumnRef::Name(s) => s.clone(),
                    ColumnRef::Position(p) => format!("c{p}"),
                })
                .collect();
            writeln!(file, "{}", names.join(&d.to_string())).map_err(io)?;
        }
        let mut scale = [1.0; 8];
        scale[0] = 1.0 / map.time.factor;
        for i in 0..3 {
            scale[1 + i] = 1.0 / map.gyro.factor;
            scale[4 + i] = 1.0 / map.accel.factor;
        }
        if let Some(dm) = &map.dt {
            scale[7] = 1.0 / dm.factor;
        }
        Ok(MappedCsvWriter {
            file,
            order,
            scale,
            kind: map.kind,
            delimiter: map.delimiter,
            width: n,
            line: String::with_capacity(200),
        })
    }

    pub fn write(&mut self, s: &ImuSample) -> std::io::Result<()> {
        use std::fmt::Write as _;
        let per = match self.kind {
            SampleKind::Increments => 1.0,
            SampleKind::Rates => 1.0 / s.dt,
        };
        let v = [
            s.t,
            s.dtheta.x * per,
            s.dtheta.y * per,
            s.dtheta.z * per,
            s.dv.x * per,
            s.dv.y * per,
            s.dv.z * per,
            s.dt,
        ];
        self.line.clear();
        for (k, &field) in self.order.iter().enumerate().take(self.width) {
            if k > 0 {
                self.line.push(self.delimiter as char);
            }
            let _ = write!(self.line, "{:e}", v[field] * self.scale[field]);
        }
        self.line.push('\n');
        self.file.write_all(self.line.as_bytes())
    }

    pub fn finish(self) -> std::io::Result<Staged> {
        self.file.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(line: &[u8], width: usize) -> Vec<&[u8]> {
        let mut spans = Vec::new();
        split_first(line, b';', width, &mut spans);
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        spans.iter().map(|&(a, b)| &line[a..b]).collect()
    }

    #[test]
    fn the_first_cells_are_those_of_a_full_split() {
        for line in [&b"1;2;3;4"[..], b"1;2;3;4\r", b"1;;3;", b"1;2", b"", b";"] {
            let all = split(line, b';');
            for width in 1..=5 {
                let first = cells(line, width);
                // As many as asked for or as the line has, the same cells.
                assert_eq!(first.len(), width.min(all.len()), "{line:?} {width}");
                assert_eq!(first[..], all[..first.len()], "{line:?} {width}");
            }
        }
    }
}
