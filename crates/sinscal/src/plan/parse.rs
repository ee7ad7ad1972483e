//! The text fields of a plan: axes, orientations, tilts, and a turn's axis
//! and profile, each with the message for a bad value.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::file::{AxisFile, DefaultsFile, TurnFile};
use crate::motion::{ProfileError, Shape, TurnAxis, TurnProfile};

/// A turn's axis and profile; on error the field (below the operation)
/// and the message.
pub(super) fn parse_turn(
    t: &TurnFile,
    d: &DefaultsFile,
    prefix: &str,
) -> Result<(TurnAxis, TurnProfile), (String, String)> {
    let field = |name: &str| format!("{prefix}.{name}");
    let frame = match t.frame.as_deref() {
        None => None,
        Some("enu") | Some("ENU") | Some("bench") => Some(false),
        Some("body") => Some(true),
        Some(other) => {
            return Err((
                field("frame"),
                format!("unknown frame '{other}': expected enu (a bench axis) or body"),
            ))
        }
    };
    let axis = match &t.axis {
        AxisFile::Name(name) => {
            let axis = parse_turn_axis(name).map_err(|m| (field("axis"), m))?;
            let body = matches!(axis, TurnAxis::Body(_));
            if frame.is_some_and(|f| f != body) {
                return Err((
                    field("frame"),
                    format!(
                        "axis '{name}' is a {} axis, but frame says {}",
                        if body { "body" } else { "bench (ENU)" },
                        t.frame.as_deref().unwrap_or_default()
                    ),
                ));
            }
            axis
        }
        AxisFile::Vector(v) => {
            let body = frame.ok_or_else(|| {
                (
                    field("frame"),
                    format!(
                        "axis [{}, {}, {}] is a vector: say which frame it is fixed in, \
                         frame = \"enu\" or \"body\"",
                        v[0], v[1], v[2]
                    ),
                )
            })?;
            let u = Vector3::new(v[0], v[1], v[2]);
            let norm = u.norm();
            if !(norm.is_finite() && (norm - 1.0).abs() <= AXIS_NORM_TOLERANCE) {
                return Err((
                    field("axis"),
                    format!(
                        "[{}, {}, {}] has norm {norm:.6}: expected a unit vector (norm 1 within \
                         {AXIS_NORM_TOLERANCE:e})",
                        v[0], v[1], v[2]
                    ),
                ));
            }
            let u = Unit::new_normalize(u);
            if body {
                TurnAxis::Body(u)
            } else {
                TurnAxis::Enu(u)
            }
        }
    };
    if !t.angle_deg.is_finite() || t.angle_deg.abs() > 3600.0 {
        return Err((
            field("angle_deg"),
            format!("expected a finite angle within ±3600°, got {}", t.angle_deg),
        ));
    }
    let shape = match t.profile.as_deref() {
        None | Some("trapezoid") => Shape::Trapezoid,
        Some("smooth") | Some("raised-cosine") => Shape::RaisedCosine,
        Some(other) => {
            return Err((
                field("profile"),
                format!("unknown profile '{other}': expected trapezoid or smooth"),
            ))
        }
    };
    let rate = t.rate_deg_s.unwrap_or(d.rate_deg_s);
    let accel = t.accel_deg_s2.unwrap_or(d.accel_deg_s2);
    let profile = TurnProfile::with_shape(
        t.angle_deg.to_radians(),
        rate.to_radians(),
        accel.to_radians(),
        t.duration_s,
        shape,
    )
    .map_err(|e| {
        // Messages in the file's own units and values (the profile
        // works in rad). Too short / too fast: only a prescribed
        // duration can be unreachable, so that is the field named.
        let duration = t.duration_s.unwrap_or(f64::NAN);
        let angle = t.angle_deg;
        // Where the rate and acceleration come from: the turn or [defaults].
        let from = |v: Option<f64>, name: &str| match v {
            Some(_) => name.to_string(),
            None => format!("defaults.{name}"),
        };
        let rate_from = from(t.rate_deg_s, "rate_deg_s");
        let accel_from = from(t.accel_deg_s2, "accel_deg_s2");
        match e {
            ProfileError::NotPositive { field: name, .. } => {
                let value = match name {
                    "rate_deg_s" => rate,
                    "accel_deg_s2" => accel,
                    _ => duration,
                };
                (
                    field(name),
                    format!("expected a positive finite number, got {value}"),
                )
            }
            ProfileError::TooShort { min_s, .. } => (
                field("duration_s"),
                format!(
                    "{angle}° cannot be turned in {duration} s at an acceleration of \
                     {accel}°/s² ({accel_from}): expected at least {min_s:.3} s"
                ),
            ),
            ProfileError::TooFast { needed_deg_s, .. } => (
                field("duration_s"),
                format!(
                    "{angle}° in {duration} s needs a coast rate of {needed_deg_s:.3}°/s, \
                     above the maximum rate {rate}°/s ({rate_from}) at an acceleration of \
                     {accel}°/s² ({accel_from}): expected a longer duration_s \
                     (or a higher rate_deg_s)"
                ),
            ),
        }
    })?;
    Ok((axis, profile))
}

/// How far from 1 the norm of a vector turn axis may be (it is then
/// normalized): four written decimals, e.g. [0, 0.7071, 0.7071].
pub const AXIS_NORM_TOLERANCE: f64 = 1e-4;

/// A named turn axis: `E`, `N`, `U` (bench, fixed in ENU) or `x`, `y`, `z`
/// (body), with an optional sign.
pub fn parse_turn_axis(text: &str) -> Result<TurnAxis, String> {
    let t = text.trim();
    let (sign, name) = match t.as_bytes().first() {
        Some(b'-') => (-1.0, &t[1..]),
        Some(b'+') => (1.0, &t[1..]),
        _ => (1.0, t),
    };
    let body = |v: Vector3<f64>| Ok(TurnAxis::Body(Unit::new_unchecked(v * sign)));
    match name {
        "x" => body(Vector3::x()),
        "y" => body(Vector3::y()),
        "z" => body(Vector3::z()),
        _ => parse_axis(text).map(TurnAxis::Enu).map_err(|_| {
            format!(
                "unknown axis '{text}': expected E, N or U (bench axes fixed in ENU, \
                     optionally signed, e.g. -N), x, y or z (the unit's body axes, e.g. +y), \
                     or a unit vector [x, y, z] with frame"
            )
        }),
    }
}

/// Unit vector of a nav axis: `E`, `N`, `U` with an optional sign.
pub fn parse_axis(text: &str) -> Result<Unit<Vector3<f64>>, String> {
    let t = text.trim();
    let (sign, name) = match t.as_bytes().first() {
        Some(b'-') => (-1.0, &t[1..]),
        Some(b'+') => (1.0, &t[1..]),
        _ => (1.0, t),
    };
    let v = match name {
        "E" => Vector3::x(),
        "N" => Vector3::y(),
        "U" => Vector3::z(),
        _ => {
            return Err(format!(
                "unknown axis '{text}': expected E, N or U (optionally signed, e.g. -N)"
            ))
        }
    };
    Ok(Unit::new_unchecked(v * sign))
}

/// `"E=+y N=+z U=+x"`: body axis pointing East, North, Up. Returns C_b^n.
pub fn parse_orientation(text: &str) -> Result<Rotation3<f64>, String> {
    let mut c: Matrix3<f64> = Matrix3::zeros();
    let mut seen = [false; 3];
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(format!(
            "'{text}': expected three assignments like \"E=+x N=+y U=+z\""
        ));
    }
    for part in parts {
        let (nav, body) = part
            .split_once('=')
            .ok_or_else(|| format!("'{part}': expected NAV=±body, e.g. E=+x"))?;
        let row = match nav {
            "E" => 0,
            "N" => 1,
            "U" => 2,
            _ => {
                return Err(format!(
                    "'{part}': unknown nav axis '{nav}', expected E, N or U"
                ))
            }
        };
        if seen[row] {
            return Err(format!("'{text}': nav axis {nav} given twice"));
        }
        seen[row] = true;
        let (sign, axis) = match body.as_bytes().first() {
            Some(b'-') => (-1.0, &body[1..]),
            Some(b'+') => (1.0, &body[1..]),
            _ => (1.0, body),
        };
        let col = match axis {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return Err(format!(
                    "'{part}': unknown body axis '{axis}', expected x, y or z"
                ))
            }
        };
        // Body axis `col` points along nav axis `row`: C e_col = ± e_row.
        c[(row, col)] = sign;
    }
    let det = c.determinant();
    if (det - 1.0).abs() > 1e-12 {
        return Err(format!(
            "'{text}' is not a right-handed orientation (each body axis once, determinant +1)"
        ));
    }
    Ok(Rotation3::from_matrix_unchecked(c))
}

/// `"N-45 E+30"`: successive rotations about nav axes, degrees, each a
/// plain signed decimal (no exponent, so a missing space as in `N+45E+30`
/// is refused rather than read as 45e30°) within ±360° like the Euler
/// angles.
pub fn parse_tilts(text: &str) -> Result<Rotation3<f64>, String> {
    let mut r = Rotation3::identity();
    for part in text.split_whitespace() {
        let split = part
            .find(['+', '-'])
            .filter(|&i| i > 0)
            .ok_or_else(|| format!("'{part}': expected AXIS±deg, e.g. N-45"))?;
        let axis = parse_axis(&part[..split])?;
        let number = &part[split..];
        let deg = plain_degrees(number).ok_or_else(|| {
            format!(
                "'{part}': '{number}' is not a signed number of degrees: expected AXIS±deg \
                 such as N-45 or E+30.5, the tilts separated by spaces"
            )
        })?;
        if deg.abs() > 360.0 {
            return Err(format!(
                "'{part}': {deg}° is out of range: expected a tilt within ±360°"
            ));
        }
        r = Rotation3::from_axis_angle(&axis, deg.to_radians()) * r;
    }
    Ok(r)
}

/// `+45`, `-30.5`: a sign, digits and at most one decimal point with
/// digits on one side of it at least.
fn plain_degrees(text: &str) -> Option<f64> {
    let body = text.strip_prefix(['+', '-'])?;
    let (whole, frac) = body.split_once('.').unwrap_or((body, ""));
    let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    let plain = digits(whole) && digits(frac) && !(whole.is_empty() && frac.is_empty());
    plain.then(|| text.parse().ok()).flatten()
}
