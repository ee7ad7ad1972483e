//! # sinscal — bench calibration of strapdown inertial navigation systems
//!
//! A SINS (strapdown inertial navigation system) has 27 instrument errors
//! (accelerometer biases, scale factors, misalignments and proof-mass
//! offsets; gyro biases, scale factors and misalignments). On a rotary bench
//! fixed to the Earth a calibration runs 14 *operations*: the unit aligns
//! itself at rest, navigates, is turned, and keeps navigating at rest. The
//! velocity it outputs is its error, and that error carries the parameters.
//! The *telescopic* Kalman filter holds one 7-state navigation-error block
//! per operation plus the 27 parameters (125 states; 126 with the site
//! gravity error), with the links each alignment creates between attitude
//! errors and instrument errors, so that one filter uses all the data and
//! a covariance analysis tells the best achievable accuracy of a plan.
//! The telescopic system and the original algorithm it is compared with
//! ([`original`]) are those of A. V. Derevyankin, A. I. Matasov,
//! "«Телескопическая» система в задаче калибровки бесплатформенных
//! инерциальных навигационных систем" ("A 'telescopic' system in the problem
//! of calibrating strapdown inertial navigation systems"), manuscript
//! received by the editors on 18 April 2011.
//!
//! The data flow, one module per stage:
//!
//! ```text
//! plan + unit ─▶ sim ─▶ IMU log ─▶ nav ─▶ errmodel ─▶ filter ─▶ calibration ─▶ report
//! (plan, imu,          (io)      (alignment, (Φ, G, Q,  (telescopic (estimate, σ,
//!  bench, earth)                  strapdown)  links L_k)  KF, smoother) calibration.json)
//! ```
//!
//! Frames: navigation frame ENU at the bench site; body frame = accelerometer
//! frame; attitude C_b^n (body → nav), Hamilton quaternion q_b^n, scalar
//! first in files; attitude error φ with C̃ = (I − [φ×])C. Units are SI
//! inside; [`units`] converts at the file boundary. `docs/model.md` in the
//! repository states the model and its sign conventions.
//!
//! ## Example: simulate a calibration and estimate the 27 parameters
//!
//! ```
//! use sinscal::{calibrate, sim, CalibrationOptions, Param, Plan, UnitSpec};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // The default 14-operation plan, sampled at 100 Hz with 120 s alignments
//! // to keep the example quick.
//! let text = sinscal::plan::DEFAULT_PLAN_TOML
//!     .replace("sample_rate_hz = 400.0", "sample_rate_hz = 100.0")
//!     .replace("align_s = 300.0", "align_s = 120.0");
//! let plan = sim::timed_plan(&Plan::from_toml_str(&text, "example plan")?);
//! let unit = UnitSpec::preset("nav").expect("a built-in preset");
//!
//! // A unit with errors drawn from its prior, and its IMU log.
//! let truth = sim::draw_truth(&plan, &unit, 42);
//! let mut log = Vec::new();
//! sim::simulate(&plan, &unit, &truth, 42, |s| {
//!     log.push(*s);
//!     Ok::<(), std::convert::Infallible>(())
//! })?;
//!
//! // The telescopic filter over all 14 operations.
//! let opts = CalibrationOptions::for_unit(&unit);
//! let result = calibrate(&plan, &unit, &opts, || Ok(log.iter().copied().map(Ok)))?;
//! print!("{}", sinscal::report::tables::estimate_table(&result));
//!
//! // The gyro x scale factor is determined to about 1% of its prior σ:
//! // the estimate lies within 4 of its own σ of the truth.
//! let p = Param::SGx.index();
//! let z = (result.posterior.estimate[p] - truth.params[p]) / result.posterior.sigma(p);
//! assert!(z.abs() < 4.0, "z = {z}");
//! assert!(result.posterior.sigma(p) < 0.05 * unit.prior_sigma[p]);
//! # Ok(())
//! # }
//! ```

/// `ALL`, `name()`, `Display` and `FromStr` for an enum of named choices
/// (the names used in files and on the command line).
macro_rules! named_choices {
    ($ty:ident, $expected:literal, [$($v:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            pub const ALL: &'static [$ty] = &[$($ty::$v),+];
            /// The name in files and on the command line.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$v => $name),+
                }
            }
        }
        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $ty::ALL
                    .iter()
                    .copied()
                    .find(|c| c.name() == s)
                    .ok_or_else(|| format!("'{s}': expected {}", $expected))
            }
        }
    };
}

/// The tool and its version, as written into every output file.
pub const TOOL: &str = concat!("sinscal ", env!("CARGO_PKG_VERSION"));

pub mod analysis;
pub mod calibration;
pub mod compare;
pub mod design;
pub mod earth;
pub mod errmodel;
pub mod file_error;
pub mod filter;
pub mod imu;
pub mod io;
pub mod journal;
pub mod motion;
pub mod nav;
pub mod noise;
pub mod orientation;
pub mod original;
pub mod plan;
pub mod report;
pub mod sample;
pub mod segment;
pub mod session;
pub mod sim;
pub mod telescope;
pub mod units;

pub use analysis::{analyze, Analysis};
pub use calibration::file::CalibrationFile;
pub use calibration::{calibrate, CalibrationError, CalibrationOptions, CalibrationResult};
pub use imu::{AlignmentMode, Param, UnitSpec};
pub use io::{open_log, ImuSample};
pub use plan::Plan;
