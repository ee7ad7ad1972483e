//! One parsed record of a log, before any check that needs its
//! neighbours, and how a format names its records in messages.

/// One parsed record, before any check that needs its neighbours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawRecord {
    /// CSV line or binary record number (from 1).
    pub line: u64,
    pub t: f64,
    pub v: [f64; 6],
    pub dt: Option<f64>,
}

/// How the records of a format are named in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Line,
    Record,
}

impl Place {
    pub fn at(self, n: u64) -> String {
        match self {
            Place::Line => format!("line {n}"),
            Place::Record => format!("record {n}"),
        }
    }
}
