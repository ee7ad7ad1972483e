//! Engineering units at the configuration boundary.
//!
//! Inside sinscal everything is SI (m, s, rad). Files written by people may
//! say `"100 ug"`, `"0.02 deg/h"`, `"20 arcsec"`, `"5e-5 m/s/sqrt(s)"`; this
//! module turns such a string into SI and checks that its dimension is the
//! one the field expects.

use std::fmt;

/// Physical dimension of a quantity, used to reject e.g. a gyro bias in µg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    /// m/s²
    Acceleration,
    /// dimensionless (scale factors)
    Ratio,
    /// rad
    Angle,
    /// m
    Length,
    /// rad/s
    AngularRate,
    /// m/s
    Velocity,
    /// m/s/√s (velocity random walk)
    VelocityRandomWalk,
    /// rad/√s (angle random walk)
    AngleRandomWalk,
    /// rad/s/√s (gyro bias random walk, "rate random walk")
    RateRandomWalk,
    /// m/s²/√s (accelerometer bias random walk)
    AccelRandomWalk,
    /// s²/m (accelerometer quadratic term k2: f̃ += k2·f²)
    InverseAcceleration,
    /// rad/s per m/s² (gyro g-sensitivity)
    RatePerAcceleration,
    /// s (time offset)
    Time,
}

impl Dimension {
    /// The SI unit written in reports and files.
    pub fn si_unit(self) -> &'static str {
        match self {
            Dimension::Acceleration => "m/s^2",
            Dimension::Ratio => "1",
            Dimension::Angle => "rad",
            Dimension::Length => "m",
            Dimension::AngularRate => "rad/s",
            Dimension::Velocity => "m/s",
            Dimension::VelocityRandomWalk => "m/s/sqrt(s)",
            Dimension::AngleRandomWalk => "rad/sqrt(s)",
            Dimension::RateRandomWalk => "rad/s/sqrt(s)",
            Dimension::AccelRandomWalk => "m/s^2/sqrt(s)",
            Dimension::InverseAcceleration => "s^2/m",
            Dimension::RatePerAcceleration => "rad/s/(m/s^2)",
            Dimension::Time => "s",
        }
    }

    /// The engineering unit a calibration engineer reads best, with its
    /// factor to SI (value_si = value_eng · factor).
    pub fn engineering_unit(self) -> (&'static str, f64) {
        let name = match self {
            Dimension::Acceleration => "ug",
            Dimension::Ratio => "ppm",
            Dimension::Angle => "arcsec",
            Dimension::Length => "cm",
            Dimension::AngularRate => "deg/h",
            Dimension::Velocity => "m/s",
            Dimension::VelocityRandomWalk => "m/s/sqrt(h)",
            Dimension::AngleRandomWalk => "deg/sqrt(h)",
            Dimension::RateRandomWalk => "deg/h/sqrt(h)",
            Dimension::AccelRandomWalk => "ug/sqrt(h)",
            Dimension::InverseAcceleration => "ug/g^2",
            Dimension::RatePerAcceleration => "deg/h/g",
            Dimension::Time => "ms",
        };
        let factor = UNITS.iter().find(|u| u.0 == name).map_or(1.0, |u| u.2);
        (name, factor)
    }
}

impl Dimension {
    /// The name with its indefinite article ("an angular rate").
    pub fn with_article(self) -> String {
        let name = self.to_string();
        let article = if name.starts_with(['a', 'e', 'i', 'o', 'u']) {
            "an"
        } else {
            "a"
        };
        format!("{article} {name}")
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Dimension::Acceleration => "acceleration",
            Dimension::Ratio => "dimensionless ratio",
            Dimension::Angle => "angle",
            Dimension::Length => "length",
            Dimension::AngularRate => "angular rate",
            Dimension::Velocity => "velocity",
            Dimension::VelocityRandomWalk => "velocity random walk",
            Dimension::AngleRandomWalk => "angle random walk",
            Dimension::RateRandomWalk => "rate random walk",
            Dimension::AccelRandomWalk => "acceleration random walk",
            Dimension::InverseAcceleration => "inverse acceleration",
            Dimension::RatePerAcceleration => "angular rate per acceleration",
            Dimension::Time => "time",
        };
        f.write_str(s)
    }
}

const G0: f64 = crate::earth::STANDARD_GRAVITY;
const DEG: f64 = std::f64::consts::PI / 180.0;

/// (spelling, dimension, factor to SI). The first spelling of each
/// dimension's SI unit is the one written in reports.
const UNITS: &[(&str, Dimension, f64)] = &[
    ("m/s^2", Dimension::Acceleration, 1.0),
    ("m/s2", Dimension::Acceleration, 1.0),
    ("ug", Dimension::Acceleration, 1e-6 * G0),
    ("µg", Dimension::Acceleration, 1e-6 * G0),
    ("mg", Dimension::Acceleration, 1e-3 * G0),
    ("g", Dimension::Acceleration, G0),
    ("1", Dimension::Ratio, 1.0),
    ("ppm", Dimension::Ratio, 1e-6),
    ("%", Dimension::Ratio, 1e-2),
    ("rad", Dimension::Angle, 1.0),
    ("mrad", Dimension::Angle, 1e-3),
    ("urad", Dimension::Angle, 1e-6),
    ("µrad", Dimension::Angle, 1e-6),
    ("deg", Dimension::Angle, DEG),
    ("arcmin", Dimension::Angle, DEG / 60.0),
    ("arcsec", Dimension::Angle, DEG / 3600.0),
    ("m", Dimension::Length, 1.0),
    ("cm", Dimension::Length, 1e-2),
    ("mm", Dimension::Length, 1e-3),
    ("rad/s", Dimension::AngularRate, 1.0),
    ("deg/s", Dimension::AngularRate, DEG),
    ("deg/h", Dimension::AngularRate, DEG / 3600.0),
    ("m/s", Dimension::Velocity, 1.0),
    ("cm/s", Dimension::Velocity, 1e-2),
    ("mm/s", Dimension::Velocity, 1e-3),
    ("m/s/sqrt(s)", Dimension::VelocityRandomWalk, 1.0),
    ("m/s/sqrt(h)", Dimension::VelocityRandomWalk, 1.0 / 60.0),
    ("rad/sqrt(s)", Dimension::AngleRandomWalk, 1.0),
    ("deg/sqrt(h)", Dimension::AngleRandomWalk, DEG / 60.0),
    ("deg/sqrt(s)", Dimension::AngleRandomWalk, DEG),
    ("rad/s/sqrt(s)", Dimension::RateRandomWalk, 1.0),
    (
        "deg/h/sqrt(h)",
        Dimension::RateRandomWalk,
        DEG / 3600.0 / 60.0,
    ),
    ("m/s^2/sqrt(s)", Dimension::AccelRandomWalk, 1.0),
    ("ug/sqrt(h)", Dimension::AccelRandomWalk, 1e-6 * G0 / 60.0),
    ("s^2/m", Dimension::InverseAcceleration, 1.0),
    // µg per g²: k2·f² in µg when f is in g, i.e. 1e-6·g0/g0² s²/m.
    ("ug/g^2", Dimension::InverseAcceleration, 1e-6 / G0),
    ("µg/g^2", Dimension::InverseAcceleration, 1e-6 / G0),
    ("rad/s/(m/s^2)", Dimension::RatePerAcceleration, 1.0),
    ("deg/h/g", Dimension::RatePerAcceleration, DEG / 3600.0 / G0),
    ("deg/s/g", Dimension::RatePerAcceleration, DEG / G0),
    ("s", Dimension::Time, 1.0),
    ("ms", Dimension::Time, 1e-3),
    ("us", Dimension::Time, 1e-6),
    ("µs", Dimension::Time, 1e-6),
];

/// Why a quantity string was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    #[error("'{0}' is not '<number> <unit>'")]
    Malformed(String),
    #[error("unknown unit '{unit}' (known: {known})")]
    UnknownUnit { unit: String, known: String },
    #[error("unit '{unit}' is {}, expected {} such as '{example}'", found.with_article(), expected.with_article())]
    WrongDimension {
        unit: String,
        found: Dimension,
        expected: Dimension,
        example: &'static str,
    },
    #[error("value {0} is not finite")]
    NotFinite(String),
}

/// Parses `"<number> <unit>"` (the unit may be glued: `"100ug"`) into SI.
pub fn parse_quantity(text: &str, expected: Dimension) -> Result<f64, UnitError> {
    let t = text.trim();
    let split = t
        .char_indices()
        .find(|(i, c)| {
            !(c.is_ascii_digit()
                || *c == '.'
                || *c == '+'
                || *c == '-'
                || ((*c == 'e' || *c == 'E')
                    && t[i + 1..]
                        .starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+')))
        })
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .trim()
        .parse()
        .map_err(|_| UnitError::Malformed(text.to_string()))?;
    if !value.is_finite() {
        return Err(UnitError::NotFinite(text.to_string()));
    }
    let unit = unit.trim();
    let unit = if unit.is_empty() {
        expected.si_unit()
    } else {
        unit
    };
    let found = UNITS
        .iter()
        .find(|u| u.0 == unit)
        .ok_or_else(|| UnitError::UnknownUnit {
            unit: unit.to_string(),
            known: UNITS.iter().map(|u| u.0).collect::<Vec<_>>().join(", "),
        })?;
    if found.1 != expected {
        return Err(UnitError::WrongDimension {
            unit: unit.to_string(),
            found: found.1,
            expected,
            example: expected.engineering_unit().0,
        });
    }
    Ok(value * found.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_engineering_units() {
        let deg_h = parse_quantity("0.02 deg/h", Dimension::AngularRate).unwrap();
        assert!((deg_h - 0.02 * DEG / 3600.0).abs() < 1e-20);
        let ug = parse_quantity("100ug", Dimension::Acceleration).unwrap();
        assert!((ug - 100e-6 * 9.80665).abs() < 1e-15);
        let arw = parse_quantity("0.003 deg/sqrt(h)", Dimension::AngleRandomWalk).unwrap();
        assert!((arw - 0.003 * DEG / 60.0).abs() < 1e-18);
        assert_eq!(parse_quantity("1e-4", Dimension::Ratio).unwrap(), 1e-4);
        assert_eq!(
            parse_quantity("-2.5e-3 m", Dimension::Length).unwrap(),
            -2.5e-3
        );
    }

    #[test]
    fn a_wrong_dimension_is_named_with_its_article() {
        let e = parse_quantity("3 deg/s", Dimension::Acceleration).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unit 'deg/s' is an angular rate, expected an acceleration such as 'ug'"
        );
        let e = parse_quantity("3 m", Dimension::Ratio).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("unit 'm' is a length, expected a dimensionless ratio"),
            "{e}"
        );
    }

    #[test]
    fn rejects_wrong_dimension_and_unknown_units() {
        assert!(matches!(
            parse_quantity("3 ug", Dimension::AngularRate),
            Err(UnitError::WrongDimension { .. })
        ));
        assert!(matches!(
            parse_quantity("3 furlong", Dimension::Length),
            Err(UnitError::UnknownUnit { .. })
        ));
        assert!(matches!(
            parse_quantity("abc deg", Dimension::Angle),
            Err(UnitError::Malformed(_))
        ));
    }
}
