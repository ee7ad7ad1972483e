//! Test plans written from their settings: the bench and the defaults by
//! the plan file's keys, each operation by its mounting and its turn.

use sinscal::plan::Plan;

/// The `[bench]` and `[defaults]` sections of a test plan:
/// `Bench::at(400.0).still().gap_align_nav_s(1.0, 60.0, 1.0)`.
#[derive(Clone, Copy, Debug)]
pub struct Bench {
    sample_rate_hz: f64,
    output_rate_hz: f64,
    gap_s: f64,
    vibration_sigma_m_s: f64,
    align_s: f64,
    nav_s: f64,
    rate_deg_s: f64,
    accel_deg_s2: f64,
}

impl Bench {
    /// Sampled at `sample_rate_hz`, otherwise the default plan's bench and
    /// turns (outputs at 10 Hz, base vibration 1e-4 m/s, 30 °/s, 100 °/s²)
    /// with short phases: 5 s gaps, 30 s alignments, 10 s of navigation.
    pub fn at(sample_rate_hz: f64) -> Bench {
        Bench {
            sample_rate_hz,
            output_rate_hz: 10.0,
            gap_s: 5.0,
            vibration_sigma_m_s: 1e-4,
            align_s: 30.0,
            nav_s: 10.0,
            rate_deg_s: 30.0,
            accel_deg_s2: 100.0,
        }
    }

    /// No base vibration.
    pub fn still(self) -> Bench {
        Bench {
            vibration_sigma_m_s: 0.0,
            ..self
        }
    }

    /// The gap between operations, the alignment and the navigation (s).
    pub fn gap_align_nav_s(self, gap_s: f64, align_s: f64, nav_s: f64) -> Bench {
        Bench {
            gap_s,
            align_s,
            nav_s,
            ..self
        }
    }

    /// The turns' rate (°/s) and angular acceleration (°/s²).
    pub fn turn_rate_accel(self, rate_deg_s: f64, accel_deg_s2: f64) -> Bench {
        Bench {
            rate_deg_s,
            accel_deg_s2,
            ..self
        }
    }

    pub fn output_rate_hz(self, output_rate_hz: f64) -> Bench {
        Bench {
            output_rate_hz,
            ..self
        }
    }

    /// The plan file: `name`, these two sections, then the operations.
    pub fn toml(&self, name: &str, operations: &[Op]) -> String {
        let mut text = format!(
            "name = \"{name}\"\n[bench]\nsample_rate_hz = {:?}\noutput_rate_hz = {:?}\n\
             gap_s = {:?}\nvibration_sigma_m_s = {:?}\n[defaults]\nalign_s = {:?}\n\
             nav_s = {:?}\nrate_deg_s = {:?}\naccel_deg_s2 = {:?}\n",
            self.sample_rate_hz,
            self.output_rate_hz,
            self.gap_s,
            self.vibration_sigma_m_s,
            self.align_s,
            self.nav_s,
            self.rate_deg_s,
            self.accel_deg_s2
        );
        for op in operations {
            text.push_str(&op.toml());
        }
        text
    }

    /// The plan of [`Bench::toml`], read as `name`.
    pub fn plan(&self, name: &str, operations: &[Op]) -> Plan {
        Plan::from_toml_str(&self.toml(name, operations), name).expect("a valid test plan")
    }
}

/// One `[[operation]]` with a single turn about a bench axis.
#[derive(Clone, Debug)]
pub struct Op {
    orientation: String,
    tilt: Option<String>,
    pre_s: Option<f64>,
    axis: String,
    angle_deg: f64,
}

/// An operation mounted as `orientation` (e.g. "E=+x N=+y U=+z") that turns
/// by `angle_deg` about the bench axis `axis` (E, N or U; 0° for none).
pub fn turn(orientation: &str, axis: &str, angle_deg: f64) -> Op {
    Op {
        orientation: orientation.into(),
        tilt: None,
        pre_s: None,
        axis: axis.into(),
        angle_deg,
    }
}

/// An operation at rest (a turn of 0°) mounted as `orientation`.
pub fn rest(orientation: &str) -> Op {
    turn(orientation, "U", 0.0)
}

impl Op {
    /// The same operation with the bench tilted by `tilt` (e.g. "N+30 E+20").
    pub fn tilt(mut self, tilt: &str) -> Op {
        self.tilt = Some(tilt.into());
        self
    }

    /// The same operation with a rest of `s` seconds before its turn.
    pub fn pre_s(mut self, s: f64) -> Op {
        self.pre_s = Some(s);
        self
    }

    fn toml(&self) -> String {
        let mut text = format!("[[operation]]\norientation = \"{}\"\n", self.orientation);
        if let Some(t) = &self.tilt {
            text.push_str(&format!("tilt = \"{t}\"\n"));
        }
        if let Some(s) = self.pre_s {
            text.push_str(&format!("pre_s = {s:?}\n"));
        }
        text.push_str(&format!(
            "turn = {{ axis = \"{}\", angle_deg = {:?} }}\n",
            self.axis, self.angle_deg
        ));
        text
    }
}

/// Four operations of the default plan's kinds (turns about U, E, N, and a
/// tilted −90° about U) without bench or defaults: a plan file that takes
/// the default plan's.
pub const FOUR_OPS: &str = r#"name = "four"
[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }
[[operation]]
orientation = "E=+y N=+z U=+x"
turn = { axis = "E", angle_deg = 90.0 }
[[operation]]
orientation = "E=+z N=+x U=+y"
turn = { axis = "N", angle_deg = 180.0 }
[[operation]]
orientation = "E=+x N=+y U=+z"
tilt = "N+45"
turn = { axis = "U", angle_deg = -90.0 }
"#;

/// Body-axis turns at `rate_hz` (the 19-position plan's site): three
/// smoothed turns about +y, +x and a body vector, then from a generic
/// attitude a turn about −z with the profile `z_profile` and a smoothed
/// 180° about U.
pub fn body_axis_turns(rate_hz: f64, z_profile: &str) -> String {
    format!(
        r#"
name = "body-turns"
reference_on_axes = true
[site]
lat_deg = 34.0
lon_deg = 108.9
height_m = 380.0
[bench]
sample_rate_hz = {rate_hz:?}
output_rate_hz = 10.0
gap_s = 10.0
vibration_sigma_m_s = 1e-4
[defaults]
align_s = 30.0
nav_s = 15.0
rate_deg_s = 30.0
accel_deg_s2 = 40.0
[[operation]]
orientation = "E=+x N=+y U=+z"
[[operation.step]]
turn = {{ axis = "+y", angle_deg = 90.0, duration_s = 9.0, profile = "smooth" }}
[[operation.step]]
turn = {{ axis = "+x", angle_deg = 90.0, duration_s = 9.0, profile = "smooth" }}
[[operation.step]]
turn = {{ axis = [0.0, 0.6, 0.8], frame = "body", angle_deg = -120.0, profile = "smooth" }}
rest_s = 20.0
[[operation]]
attitude = {{ pitch_deg = 30.0, roll_deg = -20.0, yaw_deg = 45.0 }}
[[operation.step]]
turn = {{ axis = "-z", angle_deg = 90.0, duration_s = 9.0, profile = "{z_profile}" }}
[[operation.step]]
turn = {{ axis = "U", angle_deg = 180.0, profile = "smooth" }}
"#
    )
}
