//! The error of a stream of samples: what is wrong with a log file.

use super::record::significant;

/// What is wrong with a log file; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{path}: cannot read: {err}")]
    Io { path: String, err: std::io::Error },
    #[error(
        "{path}: line 1: header is '{found}', expected '{expected}' (optionally followed by ',dt'); a CSV in another layout needs a log description with its column map ({path}.toml)"
    )]
    Header {
        path: String,
        found: String,
        expected: String,
    },
    #[error("{path}: line {line}: {found} columns, expected {expected} (as in the header)")]
    ColumnCount {
        path: String,
        line: u64,
        found: usize,
        expected: usize,
    },
    #[error("{path}: line {line}, column '{column}': '{value}' {message}")]
    Cell {
        path: String,
        line: u64,
        column: String,
        value: String,
        message: String,
    },
    #[error("{path}: line {line}, column 't': time {t} does not increase: expected a time after the previous sample's {prev}")]
    NonIncreasing {
        path: String,
        line: u64,
        t: f64,
        prev: f64,
    },
    #[error("{path}: the log has no samples (expected at least one line after the header)")]
    Empty { path: String },
    #[error("{path}: line {line}, the last, does not end with a newline: the file looks cut off, so its last value '{value}' may be incomplete (expected every line, the last one included, to end with a newline)")]
    CutOff {
        path: String,
        line: u64,
        value: String,
    },
    #[error("{path}: line {line}: {what}: not a CSV log (expected the header 't,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z') nor a binary log (expected the magic SINSLOG1)")]
    NotText {
        path: String,
        line: u64,
        what: String,
    },
    #[error(transparent)]
    OutOfRange(Box<OutOfRange>),
    #[error(transparent)]
    RateTooLow(Box<RateTooLow>),
    #[error(transparent)]
    RateMismatch(Box<RateMismatch>),
    /// A log description, or a log read through one (column map, units).
    #[error(transparent)]
    Spec(Box<super::spec::LogSpecError>),
    #[error("{path}: standard input can be read only once, and a second pass over the log was asked for: save the log to a file")]
    Reread { path: String },
}

/// A sample beyond the sensor range (boxed in [`LogError`] to keep it small).
#[derive(Debug, thiserror::Error)]
#[error("{path}: {place}: {quantity} = {value:.4e} {unit} is beyond the sensor range of {limit:.4e} {unit} implied by {basis}: a spike or a corrupt sample{hint}")]
pub struct OutOfRange {
    pub path: String,
    /// `line N` (CSV) or `record N` (binary).
    pub place: String,
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
    pub unit: &'static str,
    pub basis: String,
    /// What else may be wrong (a log description's units), or empty.
    pub hint: String,
}

/// A log sampled too slowly for the plan (boxed in [`LogError`]).
#[derive(Debug, thiserror::Error)]
#[error("{path}: sample rate {rate_hz:.4} Hz (interval {interval_s:.6} s, {source_of}) is below {min_hz:.1} Hz, the lowest at which the plan's turns are resolved: {why}")]
pub struct RateTooLow {
    pub path: String,
    pub rate_hz: f64,
    pub interval_s: f64,
    pub source_of: String,
    pub min_hz: f64,
    pub why: String,
}

/// A stated sample rate that the log's time stamps contradict (boxed in
/// [`LogError`]; see `io::timing`).
#[derive(Debug, thiserror::Error)]
#[error("{path}: the sample rate {} Hz (interval {stated_dt} s) stated by {stated_by} does not match the log's time stamps, which step by {} s ({} Hz: the mean of the first {count} time differences, gaps left out): expected the stated interval to within {tolerance_s:.1e} s; {hint}", significant(*stated_hz, 6), significant(*measured_dt, 6), significant(*measured_hz, 6))]
pub struct RateMismatch {
    pub path: String,
    pub stated_hz: f64,
    pub stated_dt: f64,
    /// Who stated it: `--sample-rate-hz`, a log description, the plan.
    pub stated_by: String,
    pub measured_dt: f64,
    pub measured_hz: f64,
    /// The number of time differences averaged.
    pub count: usize,
    pub tolerance_s: f64,
    pub hint: &'static str,
}
