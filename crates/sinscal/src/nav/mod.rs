//! What the SINS itself does (docs/model.md §1): alignment at rest and strapdown
//! navigation, operation by operation, from a stream of IMU samples.
//!
//! Conventions: navigation frame ENU at the bench site; attitude is
//! C_b^n (body → ENU), stored as a Hamilton unit quaternion q_b^n (scalar
//! first when written to files). The attitude error φ is defined by
//! C̃ = (I − [φ×])·C.

// From the bottom: the error, the rotation helpers, the alignment, the
// strapdown navigator; the observer interface; the run over a plan on top.
mod align;
mod error;
mod observer;
mod rotation;
mod run;
mod strapdown;

pub use align::{levelled, AlignAccumulator, Alignment};
pub use error::NavError;
pub use observer::{
    FanOut, NavObserver, NavRecord, NoObserver, RecordCollector, StepView, Unused, UnusedStretch,
    UnusedWatch,
};
pub use rotation::{attitude_error, quaternion_from_dcm, skew};
pub use run::{run_plan, NavOptions};
pub use strapdown::{Navigator, LAT_REFRESH_RAD};

#[cfg(test)]
mod tests;
