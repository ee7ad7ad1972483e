//! The rule for the Allan section of a calibration report: whether the
//! rests give enough cluster times of enough EDF.

use super::allan;
use super::fit::Term;
use super::report::{NoiseOptions, NoiseReport};

/// The rule for the Allan section of a calibration report: the rests are
/// "long enough" when at least [`REPORT_MIN_TAUS`] octave-spaced cluster
/// times have a pooled white-noise EDF (SP 1065 Table 5, white FM, pooled
/// over the segments by Satterthwaite's rule) of at least
/// [`REPORT_MIN_EDF`], and the longest of them is at least
/// [`REPORT_MIN_TAU_S`]. EDF 30 puts the 95 % interval of σ(τ) within
/// −20 % … +34 % of the estimate, so ARW/VRW is known to about ±10 %
/// (the fit pools several τ); τ ≥ 1 s is where ARW/VRW is customarily read
/// and where a bias instability can begin to show. At 400 Hz this needs
/// about 26 s of rest in total, in segments of at least 5 s.
pub const REPORT_MIN_TAUS: usize = 8;
/// See [`REPORT_MIN_TAUS`].
pub const REPORT_MIN_EDF: f64 = 30.0;
/// See [`REPORT_MIN_TAUS`].
pub const REPORT_MIN_TAU_S: f64 = 1.0;

/// How much of an analysis passes the report rule ([`REPORT_MIN_TAUS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adequacy {
    /// Octave cluster times with a pooled white-noise EDF ≥ [`REPORT_MIN_EDF`].
    pub usable_taus: usize,
    /// The longest of them (s); 0 when none.
    pub longest_usable_tau_s: f64,
    pub enough: bool,
}

/// Applies the report rule to the segments of an analysis.
pub fn adequacy(report: &NoiseReport) -> Adequacy {
    let runs: Vec<usize> = report.segments.iter().map(|s| s.samples + 1).collect();
    let longest = runs.iter().copied().max().unwrap_or(0);
    let mut usable = 0;
    let mut tau_max = 0.0f64;
    for m in allan::octave_factors(longest, 1, NoiseOptions::default().min_clusters) {
        if allan::pooled_edf(&runs, m, Term::White.alpha()) >= REPORT_MIN_EDF {
            usable += 1;
            tau_max = tau_max.max(m as f64 * report.tau0);
        }
    }
    Adequacy {
        usable_taus: usable,
        longest_usable_tau_s: tau_max,
        enough: usable >= REPORT_MIN_TAUS && tau_max >= REPORT_MIN_TAU_S,
    }
}
