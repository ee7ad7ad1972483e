//! The description of a log: its format, and for a CSV that is not the
//! native one, which column holds what in which unit. It lives in a small
//! TOML file beside the log (`imu.csv.toml` for `imu.csv`) or is named
//! explicitly, so the same options are not retyped for every command.
//!
//! ```toml
//! format = "csv"            # csv | bin | psins; default: detected
//! samples = "rates"         # rates (mean over the interval) | increments
//! sample_rate_hz = 100.0    # the nominal rate (required for psins)
//! delimiter = ","           # one character, or "tab"
//! header = true             # the first line (after skip_lines) names the columns
//! skip_lines = 0            # lines before the header
//! g_m_s2 = 9.80665          # the value of 1 g for the units g, mg, ug
//! time = { column = "time_ms", unit = "ms" }
//! gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
//! accel = { columns = ["ax", "ay", "az"], unit = "g" }
//! # dt = { column = "dt", unit = "s" }   # optional interval column
//! ```
//!
//! A column is a header name (a string) or a 1-based position (an
//! integer); without a header only positions are possible. Rate samples
//! are turned into increments with the assumption that each sample is the
//! mean rate over its interval (t − dt, t]: Δθ = ω̄·dt, Δv = f̄·dt. For a
//! rate sampled at an instant instead, that assumption is off by at most
//! ½·h²·max|ẋ| per sample (h the interval, ẋ the derivative of the rate or
//! of the specific force).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::LogFormat;
use crate::earth::STANDARD_GRAVITY;
use crate::file_error::FileError;
use crate::units::{parse_quantity, Dimension};

/// What a sample's values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// Δθ, Δv over the interval (the native logs).
    Increments,
    /// ω̄, f̄: the mean angular rate and specific force over the interval.
    Rates,
}

impl SampleKind {
    pub fn name(self) -> &'static str {
        match self {
            SampleKind::Increments => "increments",
            SampleKind::Rates => "rates",
        }
    }
}

/// A column of a CSV: a header name or a 1-based position.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum ColumnRef {
    Name(String),
    Position(usize),
}

impl std::fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ColumnRef::Name(n) => write!(f, "'{n}'"),
            ColumnRef::Position(p) => write!(f, "column {p}"),
        }
    }
}

/// One quantity's column(s) and unit, as read from a spec, with the factor
/// to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapped<const N: usize> {
    pub columns: [ColumnRef; N],
    /// The unit as written in the spec.
    pub unit: String,
    /// SI value = file value · factor.
    pub factor: f64,
}

/// The column map of a CSV log that is not in the native layout.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnMap {
    pub delimiter: u8,
    pub header: bool,
    pub skip_lines: usize,
    pub kind: SampleKind,
    pub time: Mapped<1>,
    pub dt: Option<Mapped<1>>,
    pub gyro: Mapped<3>,
    pub accel: Mapped<3>,
}

/// A validated log description.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSpec {
    /// Where it came from, for messages (a path, or "the command line").
    pub source: String,
    /// The format; `None`: detected from the log.
    pub format: Option<LogFormat>,
    /// The nominal sample rate (Hz).
    pub sample_rate_hz: Option<f64>,
    /// The value of 1 g (m/s²) for the units g, mg, ug.
    pub g_m_s2: f64,
    /// The CSV column map; `None`: the native CSV header.
    pub columns: Option<ColumnMap>,
}

/// What is wrong with a log description, or with a log read through one.
/// Every variant names the file(s) and the field.
#[derive(Debug, thiserror::Error)]
pub enum LogSpecError {
    /// The description itself: unreadable, not TOML, or a wrong field.
    #[error(transparent)]
    File(#[from] FileError),
    #[error(
        "{log}: {column} (named by {spec}, field '{field}') is not a column of the log: {found}"
    )]
    MissingColumn {
        log: String,
        spec: String,
        field: String,
        column: String,
        found: String,
    },
    #[error(transparent)]
    Units(Box<UnitsMismatch>),
    #[error("{log}: a {format} log's time stamps cannot give the sample interval to the precision navigation needs (float32 time stamps): state the sample rate (sample_rate_hz in a log description, or the command's sample rate)")]
    NeedsRate { log: String, format: &'static str },
    #[error("{log}: {message}")]
    Format { log: String, message: String },
}

/// Units that do not fit a unit at rest (boxed in [`LogSpecError`]).
#[derive(Debug, thiserror::Error)]
#[error("{log}: {place}: {quantity} at rest reads {value:.6e} {unit}, expected {expected}: the units of {spec} look wrong (field '{field}'){hint}")]
pub struct UnitsMismatch {
    pub log: String,
    pub spec: String,
    pub field: String,
    pub place: String,
    pub quantity: &'static str,
    pub value: f64,
    pub unit: &'static str,
    pub expected: String,
    pub hint: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    format: Option<String>,
    samples: Option<String>,
    sample_rate_hz: Option<f64>,
    delimiter: Option<String>,
    header: Option<bool>,
    skip_lines: Option<usize>,
    g_m_s2: Option<f64>,
    time: Option<OneFile>,
    dt: Option<OneFile>,
    gyro: Option<TriadFile>,
    accel: Option<TriadFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OneFile {
    column: ColumnRef,
    unit: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TriadFile {
    columns: Vec<ColumnRef>,
    unit: Option<String>,
}

impl LogFormat {
    /// A format by its name in a spec or on the command line: `csv`,
    /// `bin` (or `binary`, the native binary log), `psins`.
    pub fn from_name(name: &str) -> Option<LogFormat> {
        match name.trim().to_ascii_lowercase().as_str() {
            "csv" => Some(LogFormat::Csv),
            "bin" | "binary" => Some(LogFormat::Binary),
            "psins" => Some(LogFormat::Psins),
            _ => None,
        }
    }
}

/// The factor to seconds of a time unit.
pub(super) fn time_factor(unit: &str) -> Option<f64> {
    match unit {
        "s" => Some(1.0),
        "ms" => Some(1e-3),
        "us" | "µs" => Some(1e-6),
        "ns" => Some(1e-9),
        _ => None,
    }
}

/// Unit spellings accepted for each quantity, for messages.
fn known_units(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Angle => "rad, mrad, urad, deg, arcmin, arcsec",
        Dimension::AngularRate => "rad/s, deg/s, deg/h",
        Dimension::Velocity => "m/s, cm/s, mm/s",
        Dimension::Acceleration => "m/s^2 (m/s2, m/s²), g, mg, ug",
        _ => "",
    }
}

/// The factor to SI of `unit` for a quantity of dimension `dim`; the
/// g-based units use `g` m/s² for 1 g.
pub(crate) fn unit_factor(unit: &str, dim: Dimension, g: f64) -> Result<f64, String> {
    let u = unit.trim().replace('²', "^2");
    // A blank unit would read as SI: the unit is required.
    if u.is_empty() {
        return Err(format!(
            "an empty unit: expected one of {}",
            known_units(dim)
        ));
    }
    let f = parse_quantity(&format!("1 {u}"), dim).map_err(|e| {
        let what = match dim {
            Dimension::Angle => "an angle",
            Dimension::AngularRate => "an angular rate",
            Dimension::Velocity => "a velocity",
            Dimension::Acceleration => "a specific force",
            _ => "a quantity",
        };
        match e {
            crate::units::UnitError::WrongDimension { found, .. } => format!(
                "'{unit}' is a unit of {found}, expected a unit of {what}: {}",
                known_units(dim)
            ),
            _ => format!(
                "unknown unit '{unit}' for {what}: expected one of {}",
                known_units(dim)
            ),
        }
    })?;
    Ok(match u.as_str() {
        "g" | "mg" | "ug" | "µg" => f * g / STANDARD_GRAVITY,
        _ => f,
    })
}

impl LogSpec {
    /// A spec that only names the format (e.g. from the command line).
    pub fn format_only(format: LogFormat, source: &str) -> LogSpec {
        LogSpec {
            source: source.to_string(),
            format: Some(format),
            sample_rate_hz: None,
            g_m_s2: STANDARD_GRAVITY,
            columns: None,
        }
    }

    /// Reads and validates a log description.
    pub fn from_path(path: &Path) -> Result<LogSpec, LogSpecError> {
        let name = path.display().to_string();
        let text = crate::file_error::read_text(path)?;
        LogSpec::from_toml_str(&text, &name)
    }

    /// The description beside a log: `<log>.toml` (e.g. `imu.csv.toml`),
    /// when it exists; never for standard input.
    pub fn beside(log: &Path) -> Option<PathBuf> {
        if super::is_stdin(log) {
            return None;
        }
        let mut p = log.as_os_str().to_owned();
        p.push(".toml");
        let p = PathBuf::from(p);
        p.is_file().then_some(p)
    }

    /// The spec of a log: the explicit file if given, else the one beside
    /// the log, else none; `format` (e.g. from the command line) overrides
    /// the detection and must agree with a spec's own `format`.
    pub fn resolve(
        log: &Path,
        explicit: Option<&Path>,
        format: Option<LogFormat>,
    ) -> Result<Option<LogSpec>, LogSpecError> {
        let file = explicit
            .map(Path::to_path_buf)
            .or_else(|| LogSpec::beside(log));
        let mut spec = match file {
            Some(p) => Some(LogSpec::from_path(&p)?),
            None => None,
        };
        if let Some(f) = format {
            match &mut spec {
                Some(s) => match s.format {
                    Some(g) if g != f => {
                        return Err(FileError::field(
                            &s.source,
                            "format",
                            format!("says {}, but the {} format was asked for", g.key(), f.key()),
                        )
                        .into())
                    }
                    _ => s.format = Some(f),
                },
                None => spec = Some(LogSpec::format_only(f, "the command line")),
            }
        }
        Ok(spec)
    }

    /// Parses a log description; `path` is used in messages.
    pub fn from_toml_str(text: &str, path: &str) -> Result<LogSpec, LogSpecError> {
        let f: SpecFile = toml::from_str(text)
            .map_err(|e| FileError::syntax(path, e.to_string().trim_end().replace('\n', " ")))?;
        let field = |field: &str, message: String| {
            LogSpecError::from(FileError::field(path, field, message))
        };
        let format = match &f.format {
            None => None,
            Some(n) => Some(LogFormat::from_name(n).ok_or_else(|| {
                field(
                    "format",
                    format!("unknown format '{n}': expected csv, bin or psins"),
                )
            })?),
        };
        if let Some(r) = f.sample_rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(field(
                    "sample_rate_hz",
                    format!("{r} is not a rate: expected a positive number of Hz"),
                ));
            }
        }
        let g = f.g_m_s2.unwrap_or(STANDARD_GRAVITY);
        if !(9.7..=9.9).contains(&g) {
            return Err(field(
                "g_m_s2",
                format!("{g} is not the value of 1 g: expected a number in [9.7, 9.9] m/s²"),
            ));
        }
        let any_column = f.time.is_some() || f.gyro.is_some() || f.accel.is_some();
        let csv_only = [
            ("samples", f.samples.is_some()),
            ("delimiter", f.delimiter.is_some()),
            ("header", f.header.is_some()),
            ("skip_lines", f.skip_lines.is_some()),
            ("dt", f.dt.is_some()),
        ];
        if !any_column {
            if let Some((name, _)) = csv_only.iter().find(|(_, set)| *set) {
                return Err(field(
                    name,
                    "describes CSV columns, but the description has no column map: expected time, gyro and accel as well".into(),
                ));
            }
            return Ok(LogSpec {
                source: path.to_string(),
                format,
                sample_rate_hz: f.sample_rate_hz,
                g_m_s2: g,
                columns: None,
            });
        }
        if let Some(fm) = format.filter(|f| *f != LogFormat::Csv) {
            return Err(field(
                "format",
                format!(
                    "is {}, but a column map (time, gyro, accel) applies to CSV logs only",
                    fm.key()
                ),
            ));
        }
        let kind = match f.samples.as_deref().map(str::trim) {
            None | Some("increments") => SampleKind::Increments,
            Some("rates") => SampleKind::Rates,
            Some(other) => {
                return Err(field(
                    "samples",
                    format!("unknown kind '{other}': expected \"increments\" or \"rates\""),
                ))
            }
        };
        let delimiter = match f.delimiter.as_deref() {
            None => b',',
            Some("tab") | Some("\t") => b'\t',
            Some(d) if d.len() == 1 && d.is_ascii() && d != "\n" && d != "\r" => d.as_bytes()[0],
            Some(d) => {
                return Err(field(
                    "delimiter",
                    format!(
                    "'{}' is not one ASCII character: expected e.g. \",\", \";\", \" \" or \"tab\"",
                    d.escape_default()
                ),
                ))
            }
        };
        let header = f.header.unwrap_or(true);
        let (time, gyro, accel) = match (f.time, f.gyro, f.accel) {
            (Some(t), Some(g), Some(a)) => (t, g, a),
            (t, g, a) => {
                let missing: Vec<&str> = [
                    ("time", t.is_none()),
                    ("gyro", g.is_none()),
                    ("accel", a.is_none()),
                ]
                .iter()
                .filter(|x| x.1)
                .map(|x| x.0)
                .collect();
                return Err(field(
                    missing[0],
                    format!(
                        "missing: a column map needs time, gyro and accel (missing: {})",
                        missing.join(", ")
                    ),
                ));
            }
        };
        let check_col = |name: &str, c: &ColumnRef| -> Result<(), LogSpecError> {
            match c {
                ColumnRef::Position(0) => Err(field(
                    name,
                    "column 0: positions count from 1".into(),
                )),
                ColumnRef::Name(n) if !header => Err(field(
                    name,
                    format!("'{n}' is a column name, but the log has no header (header = false): expected a 1-based position"),
                )),
                ColumnRef::Name(n) if n.trim().is_empty() => {
                    Err(field(name, "an empty column name".into()))
                }
                _ => Ok(()),
            }
        };
        let time_unit = |name: &str, u: &Option<String>| -> Result<(String, f64), LogSpecError> {
            let u = u.clone().unwrap_or_else(|| "s".into());
            let f = time_factor(u.trim()).ok_or_else(|| {
                field(
                    name,
                    format!("unknown time unit '{u}': expected s, ms, us (µs) or ns"),
                )
            })?;
            Ok((u, f))
        };
        check_col("time.column", &time.column)?;
        let (tu, tf) = time_unit("time.unit", &time.unit)?;
        let time = Mapped {
            columns: [time.column],
            unit: tu,
            factor: tf,
        };
        let dt = match f.dt {
            None => None,
            Some(d) => {
                check_col("dt.column", &d.column)?;
                let (u, f) = time_unit("dt.unit", &d.unit)?;
                Some(Mapped {
                    columns: [d.column],
                    unit: u,
                    factor: f,
                })
            }
        };
        let (gyro_dim, accel_dim) = match kind {
            SampleKind::Increments => (Dimension::Angle, Dimension::Velocity),
            SampleKind::Rates => (Dimension::AngularRate, Dimension::Acceleration),
        };
        let triad = |name: &str, t: TriadFile, dim: Dimension| -> Result<Mapped<3>, LogSpecError> {
            let cols: [ColumnRef; 3] = t.columns.try_into().map_err(|v: Vec<ColumnRef>| {
                field(
                    &format!("{name}.columns"),
                    format!("{} column(s), expected 3 (x, y, z)", v.len()),
                )
            })?;
            for (i, c) in cols.iter().enumerate() {
                check_col(&format!("{name}.columns[{i}]"), c)?;
            }
            let unit = t.unit.ok_or_else(|| {
                field(
                    &format!("{name}.unit"),
                    format!(
                        "missing: expected the unit of the {} {name} values, one of {}",
                        kind.name(),
                        known_units(dim)
                    ),
                )
            })?;
            let factor = unit_factor(&unit, dim, g).map_err(|m| {
                field(
                    &format!("{name}.unit"),
                    format!("{m} (samples = \"{}\")", kind.name()),
                )
            })?;
            Ok(Mapped {
                columns: cols,
                unit,
                factor,
            })
        };
        let gyro = triad("gyro", gyro, gyro_dim)?;
        let accel = triad("accel", accel, accel_dim)?;
        // The same column twice is a typo.
        let mut all: Vec<(String, &ColumnRef)> = vec![("time.column".into(), &time.columns[0])];
        if let Some(d) = &dt {
            all.push(("dt.column".into(), &d.columns[0]));
        }
        for (name, m) in [("gyro", &gyro), ("accel", &accel)] {
            for (i, c) in m.columns.iter().enumerate() {
                all.push((format!("{name}.columns[{i}]"), c));
            }
        }
        for (i, (fa, ca)) in all.iter().enumerate() {
            if let Some((fb, _)) = all[..i].iter().find(|(_, cb)| cb == ca) {
                return Err(field(
                    fa,
                    format!("{ca} is also {fb}: expected distinct columns"),
                ));
            }
        }
        Ok(LogSpec {
            source: path.to_string(),
            format: Some(LogFormat::Csv),
            sample_rate_hz: f.sample_rate_hz,
            g_m_s2: g,
            columns: Some(ColumnMap {
                delimiter,
                header,
                skip_lines: f.skip_lines.unwrap_or(0),
                kind,
                time,
                dt,
                gyro,
                accel,
            }),
        })
    }
}
