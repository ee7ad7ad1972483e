//! The unit's output: one IMU sample (increments over one interval). At
//! the bottom of the data flow: the simulator makes samples, the log
//! readers ([`crate::io`]) parse and check them, the navigator consumes
//! them.

use nalgebra::Vector3;

/// One IMU sample: increments over (t − dt, t].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// End of the interval (s).
    pub t: f64,
    /// Interval length (s).
    pub dt: f64,
    /// Δθ = ∫ω̃ dt, body axes (rad).
    pub dtheta: Vector3<f64>,
    /// Δv = ∫f̃ dt, body axes (m/s).
    pub dv: Vector3<f64>,
}
