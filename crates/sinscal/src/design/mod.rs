//! Experiment design: the plan that determines the parameters best within a
//! bench-time budget, on a bench described by a [`BenchFile`] (TOML).
//!
//! Method (docs/design.md): in the linear error model each operation k has
//! its own navigation errors x_k, seeded from the constants c through the
//! alignment links (x_k(0) = L_k c + independent alignment noise), and its
//! own measurement and process noise. Given c the operations' data are
//! independent, so the Fisher information about c (the 27 parameters and
//! δg, in prior-scaled coordinates) adds across operations:
//! P⁻¹ = I + Σ_k J_k, with J_k = P_k⁻¹ − I from the covariance analysis of a
//! one-operation plan. This is exact for the linear Gaussian model the
//! analysis uses (the order of the operations does not matter); the real
//! chain departs from it only by nonlinearity. The designer scores
//! candidate operations (mounting, tilt, turn axis and angle, alignment and
//! rest durations) by their J_k, selects a set by cost-weighted greedy
//! steps and best-improvement exchanges (from the greedy start and from
//! seeded random starts), orders it by mounting, and confirms the result by
//! the exact telescopic analysis of the whole plan.
//!
//! Turns are about bench axes fixed in ENU; the plan format has no turns
//! about the unit's body axes, so a bench that lists body axes is refused.

// From the bottom: the error, the bench file (`file`) and the checked bench
// (`bench`); the request (`options`) and the scoring of a selection
// (`score`); the scored candidate operations (`candidates`); the search.
mod bench;
mod candidates;
mod error;
mod file;
mod options;
mod score;
mod search;

pub use bench::{Bench, Mounting};
pub use candidates::{Candidate, Candidates};
pub use error::DesignError;
pub use file::{AxesFile, BenchFile, LogFile, MountingFile, TimingFile};
pub use options::{parse_group, DesignOptions, Objective, Stage};
pub use search::{design, design_sweep, Design};
