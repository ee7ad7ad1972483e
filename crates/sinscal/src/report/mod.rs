//! Calibration report: what a calibration (or a covariance analysis) found,
//! written for the engineer at the bench as one self-contained HTML page and
//! as Markdown with SVG plots beside it.
//!
//! This is the last stage of the data flow and a unit boundary: every value
//! in [`ReportData`] is SI, and the report converts each to the engineering
//! unit of its dimension ([`Dimension::engineering_unit`]: µg, ppm, arcsec,
//! cm, deg/h). Every table column and every plot axis names its unit.
//!
//! The page holds, in order: the header (tool, unit, plan), the plan table,
//! the parameter table, the weakest directions of the final information,
//! σ convergence over the calibration (one panel per parameter group,
//! σ/prior on a log axis), the velocity residuals of each operation (small
//! multiples), the achievable accuracy against the navigation time τ (when
//! a sweep is given), the Allan deviation of the log's rests with the
//! fitted noise terms against the prior (when a log was analysed; see
//! [`allan`]), and notes.
//!
//! The HTML needs nothing outside itself: inline CSS, the plots as inline
//! `<svg>`, no scripts. Every plot sits in a `<figure class="plot"
//! id="plot-…">` so that tools (and tests) can find it. Long series are
//! decimated to at most [`MAX_POINTS`] points per curve, keeping each
//! bucket's extremes so that peaks survive.
//!
//! The library never prints; [`write_report`] only writes files, each
//! through a temporary file in the target directory and a rename, so a
//! crash never leaves a partial report.

use std::path::{Path, PathBuf};

use crate::io::write_atomic;
use crate::units::Dimension;

pub mod allan;
pub mod compare;
pub mod design;
mod html;
mod markdown;
pub mod noise;
mod plots;
pub mod tables;

pub use self::allan::{AllanOutcome, AllanSection};
pub use self::html::render_html;
pub use self::markdown::render_markdown;
pub use self::tables::{escape_html, escape_markdown};
pub use crate::calibration::detailed::{OperationResidual, SigmaHistory};

/// Most points drawn per curve (series are decimated above this).
pub const MAX_POINTS: usize = 600;

/// Sub-directory of the report directory that [`write_report`] puts the
/// Markdown's SVG files in.
pub const SVG_DIR: &str = "plots";

/// One parameter's line in the parameter table (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRow {
    pub name: String,
    pub unit_dimension: Dimension,
    /// Simulated truth, when known.
    pub truth: Option<f64>,
    pub estimate: f64,
    /// Posterior σ.
    pub sigma: f64,
    pub prior_sigma: f64,
    /// Estimate of the original (per-operation) algorithm, where it has one.
    pub original: Option<f64>,
}

/// Achievable accuracy against the navigation time τ after each turn.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AccuracySweep {
    /// Navigation times τ (s).
    pub tau: Vec<f64>,
    /// Per parameter index (as [`crate::imu::Param::BASE`]): posterior/prior σ at each τ.
    pub ratio: Vec<Vec<f64>>,
}

/// Everything a report shows (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct ReportData {
    pub title: String,
    pub tool_version: String,
    pub plan_name: String,
    /// One line per operation: orientation, tilt, turn, times.
    pub plan_operations: Vec<String>,
    pub unit_name: String,
    /// The parameter table, normally the 27 of [`crate::imu::Param::BASE`] in order.
    pub rows: Vec<ParamRow>,
    pub history: Option<SigmaHistory>,
    pub residuals: Vec<OperationResidual>,
    /// Weakest directions: (σ/prior, description), weakest first.
    pub weakest: Vec<(f64, String)>,
    pub accuracy: Option<AccuracySweep>,
    /// The Allan section (from the log's rests), when a log was analysed.
    pub allan: Option<AllanSection>,
    pub notes: Vec<String>,
}

/// Writes `report.html`, `report.md` and the Markdown's SVG files (in
/// [`SVG_DIR`]) into `dir`, creating it if needed; returns the paths of the
/// HTML and the Markdown file. Each file is written atomically.
pub fn write_report(data: &ReportData, dir: &Path) -> std::io::Result<(PathBuf, PathBuf)> {
    std::fs::create_dir_all(dir)?;
    let (md, svgs) = render_markdown(data, SVG_DIR);
    let svg_dir = dir.join(SVG_DIR);
    if !svgs.is_empty() {
        std::fs::create_dir_all(&svg_dir)?;
    }
    for (name, svg) in &svgs {
        write_atomic(&svg_dir.join(name), svg.as_bytes())?;
    }
    let md_path = dir.join("report.md");
    write_atomic(&md_path, md.as_bytes())?;
    let html_path = dir.join("report.html");
    write_atomic(&html_path, render_html(data).as_bytes())?;
    Ok((html_path, md_path))
}
