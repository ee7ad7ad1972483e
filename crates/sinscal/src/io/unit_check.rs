//! The check of a log's units on its first samples at rest: the specific
//! force near 1 g, the rate below any unit's at rest; on failure the units
//! to write instead, named by the description's field.

use super::record::{Place, RawRecord};
use super::spec::{
    time_factor, unit_factor, ColumnMap, LogSpec, LogSpecError, Mapped, SampleKind, UnitsMismatch,
};
use crate::earth::STANDARD_GRAVITY;
use crate::units::Dimension;

/// The check of a log's units on its first second, when the log was read
/// through a description (or in a layout whose units are fixed): at rest,
/// |f̄| must be within 10 % of 1 g and |ω̄| below 0.1 rad/s (5.7 °/s, far
/// above any gyro bias at rest). A window in which the specific force of
/// one sample differs from the mean by more than 10 % is not at rest and
/// is not judged (a log need not start at rest).
#[derive(Debug, Clone)]
pub(crate) struct UnitCheck {
    pub log: String,
    pub spec: String,
    /// Spec fields that set the accelerometer and gyro units.
    pub accel_field: String,
    pub gyro_field: String,
    /// Alternatives to suggest: (what to write, factor on the value).
    pub accel_alternatives: Vec<(String, f64)>,
    pub gyro_alternatives: Vec<(String, f64)>,
}

/// Length of the window judged (s).
pub(crate) const CHECK_WINDOW_S: f64 = 1.0;
/// The largest angular rate a unit at rest may show (rad/s).
const MAX_REST_RATE: f64 = 0.1;

impl UnitCheck {
    pub(crate) fn new(log: &str, spec: &str, accel_field: &str, gyro_field: &str) -> Self {
        UnitCheck {
            log: log.to_string(),
            spec: spec.to_string(),
            accel_field: accel_field.to_string(),
            gyro_field: gyro_field.to_string(),
            accel_alternatives: Vec::new(),
            gyro_alternatives: Vec::new(),
        }
    }

    /// The check for a log read through `map` (spec `spec`): the
    /// alternatives are the other accelerometer and gyro units, the other
    /// sample kind and the other time units.
    pub(crate) fn for_map(log: &str, spec: &LogSpec, map: &ColumnMap) -> Self {
        let mut c = UnitCheck::new(log, &spec.source, "accel.unit", "gyro.unit");
        let g = spec.g_m_s2;
        let (gd, ad) = match map.kind {
            SampleKind::Increments => (Dimension::Angle, Dimension::Velocity),
            SampleKind::Rates => (Dimension::AngularRate, Dimension::Acceleration),
        };
        let alt = |m: &Mapped<3>, dim: Dimension, list: &[&str]| -> Vec<(String, f64)> {
            list.iter()
                .filter(|u| **u != m.unit.trim())
                .filter_map(|u| {
                    let f = unit_factor(u, dim, g).ok()?;
                    Some((format!("unit = \"{u}\""), f / m.factor))
                })
                .collect()
        };
        let (accel_units, gyro_units): (&[&str], &[&str]) = match map.kind {
            SampleKind::Rates => (&["m/s^2", "g", "mg"], &["rad/s", "deg/s", "deg/h"]),
            SampleKind::Increments => (&["m/s", "cm/s", "mm/s"], &["rad", "deg", "mrad", "urad"]),
        };
        c.accel_alternatives = alt(&map.accel, ad, accel_units);
        c.gyro_alternatives = alt(&map.gyro, gd, gyro_units);
        // Increments divided by dt depend on the time unit.
        if map.kind == SampleKind::Increments && map.dt.is_none() {
            for u in ["s", "ms", "us"] {
                if u != map.time.unit.trim() {
                    let f = time_factor(u).unwrap_or(1.0);
                    c.accel_alternatives
                        .push((format!("time.unit = \"{u}\""), map.time.factor / f));
                }
            }
        }
        c
    }

    /// Judges the first records of a log (at least [`CHECK_WINDOW_S`] of
    /// them when the log is that long), `dt` their nominal interval.
    pub(crate) fn judge<'a>(
        &self,
        records: impl Iterator<Item = &'a RawRecord>,
        dt: f64,
        kind: SampleKind,
        place: Place,
    ) -> Result<(), LogSpecError> {
        let mut first = None;
        let (mut last, mut t_first, mut t_last) = (0u64, 0.0, 0.0);
        let (mut sw, mut sf) = (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
        let mut per_sample = Vec::new();
        let mut n = 0usize;
        for r in records {
            if first.is_none() {
                first = Some(r.line);
                t_first = r.t;
            }
            last = r.line;
            t_last = r.t;
            n += 1;
            let w = nalgebra::Vector3::new(r.v[0], r.v[1], r.v[2]);
            let f = nalgebra::Vector3::new(r.v[3], r.v[4], r.v[5]);
            // As mean rates.
            let (w, f) = match kind {
                SampleKind::Rates => (w, f),
                SampleKind::Increments => (w / r.dt.unwrap_or(dt), f / r.dt.unwrap_or(dt)),
            };
            sw += w;
            sf += f;
            per_sample.push(f);
        }
        let Some(first) = first else { return Ok(()) };
        let span = t_last - t_first + dt;
        if span < CHECK_WINDOW_S {
            return Ok(()); // too short to judge
        }
        let (w_mean, f_vec) = (sw / n as f64, sf / n as f64);
        let f_mean = f_vec.norm();
        if f_mean.is_nan()
            || f_mean <= 0.0
            || per_sample.iter().any(|f| (f - f_vec).norm() > 0.1 * f_mean)
        {
            return Ok(()); // not at rest: nothing to judge
        }
        let w_mean = w_mean.norm();
        let place = format!(
            "{} to {} (the first {:.3} s, at rest)",
            place.at(first),
            last,
            span
        );
        let g = STANDARD_GRAVITY;
        let in_g = |v: f64| (0.9 * g..=1.1 * g).contains(&v);
        let join = |hints: Vec<String>| {
            if hints.is_empty() {
                String::new()
            } else {
                format!("; {}", hints.join("; "))
            }
        };
        if !in_g(f_mean) {
            let mut hints: Vec<String> = self
                .accel_alternatives
                .iter()
                .filter(|(_, k)| in_g(f_mean * k))
                .map(|(what, k)| format!("with {what} it would read {:.4} m/s²", f_mean * k))
                .collect();
            // The other kind of sample: increments read as rates are
            // f·dt, rates read as increments f/dt.
            let (as_other, other) = match kind {
                SampleKind::Increments => (f_mean * dt, SampleKind::Rates),
                SampleKind::Rates => (f_mean / dt, SampleKind::Increments),
            };
            if in_g(as_other) && self.accel_field == "accel.unit" {
                hints.push(format!(
                    "the values look like {}: samples = \"{}\"",
                    other.name(),
                    other.name()
                ));
            }
            return Err(LogSpecError::Units(Box::new(UnitsMismatch {
                log: self.log.clone(),
                spec: self.spec.clone(),
                field: self.accel_field.clone(),
                place,
                quantity: "|specific force|",
                value: f_mean,
                unit: "m/s²",
                expected: format!("1 g ± 10 % ({:.3} to {:.3} m/s²)", 0.9 * g, 1.1 * g),
                hint: join(hints),
            })));
        }
        if w_mean > MAX_REST_RATE {
            let hints: Vec<String> = self
                .gyro_alternatives
                .iter()
                .filter(|(_, k)| w_mean * k <= MAX_REST_RATE)
                .map(|(what, k)| format!("with {what} it would read {:.4e} rad/s", w_mean * k))
                .collect();
            return Err(LogSpecError::Units(Box::new(UnitsMismatch {
                log: self.log.clone(),
                spec: self.spec.clone(),
                field: self.gyro_field.clone(),
                place,
                quantity: "|angular rate|",
                value: w_mean,
                unit: "rad/s",
                expected: format!(
                    "at most {MAX_REST_RATE} rad/s at rest (the Earth rate is 7.29e-5 rad/s)"
                ),
                hint: join(hints),
            })));
        }
        Ok(())
    }
}
