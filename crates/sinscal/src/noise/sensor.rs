//! The six sensors, their groups and the units of each fitted term.

use super::fit::Term;

/// Sensor group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    Gyro,
    Accel,
}

impl SensorKind {
    /// SI unit of each fitted term (JSON `unit`).
    pub fn term_unit(self, t: Term) -> &'static str {
        match (self, t) {
            (SensorKind::Gyro, Term::Quantization) => "rad",
            (SensorKind::Gyro, Term::White) => "rad/sqrt(s)",
            (SensorKind::Gyro, Term::BiasInstability) => "rad/s",
            (SensorKind::Gyro, Term::RandomWalk) => "rad/s/sqrt(s)",
            (SensorKind::Gyro, Term::Ramp) => "rad/s^2",
            (SensorKind::Accel, Term::Quantization) => "m/s",
            (SensorKind::Accel, Term::White) => "m/s/sqrt(s)",
            (SensorKind::Accel, Term::BiasInstability) => "m/s^2",
            (SensorKind::Accel, Term::RandomWalk) => "m/s^2/sqrt(s)",
            (SensorKind::Accel, Term::Ramp) => "m/s^3",
        }
    }

    /// Unit of the Allan deviation (the rate).
    pub fn rate_unit(self) -> &'static str {
        match self {
            SensorKind::Gyro => "rad/s",
            SensorKind::Accel => "m/s^2",
        }
    }

    /// An engineering unit per term and its factor (SI = eng · factor).
    pub fn term_eng_unit(self, t: Term) -> (&'static str, f64) {
        const DEG: f64 = std::f64::consts::PI / 180.0;
        const UG: f64 = crate::earth::STANDARD_GRAVITY * 1e-6;
        match (self, t) {
            (SensorKind::Gyro, Term::Quantization) => ("arcsec", DEG / 3600.0),
            (SensorKind::Gyro, Term::White) => ("deg/sqrt(h)", DEG / 60.0),
            (SensorKind::Gyro, Term::BiasInstability) => ("deg/h", DEG / 3600.0),
            (SensorKind::Gyro, Term::RandomWalk) => ("deg/h/sqrt(h)", DEG / 3600.0 / 60.0),
            (SensorKind::Gyro, Term::Ramp) => ("deg/h^2", DEG / 3600.0 / 3600.0),
            (SensorKind::Accel, Term::Quantization) => ("mm/s", 1e-3),
            (SensorKind::Accel, Term::White) => ("m/s/sqrt(h)", 1.0 / 60.0),
            (SensorKind::Accel, Term::BiasInstability) => ("ug", UG),
            (SensorKind::Accel, Term::RandomWalk) => ("ug/sqrt(h)", UG / 60.0),
            (SensorKind::Accel, Term::Ramp) => ("ug/h", UG / 3600.0),
        }
    }
}

/// The six sensors in output order: names and groups.
pub const SENSORS: [(&str, SensorKind); 6] = [
    ("gyro_x", SensorKind::Gyro),
    ("gyro_y", SensorKind::Gyro),
    ("gyro_z", SensorKind::Gyro),
    ("accel_x", SensorKind::Accel),
    ("accel_y", SensorKind::Accel),
    ("accel_z", SensorKind::Accel),
];
