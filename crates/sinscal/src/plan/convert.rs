//! From the file form to the checked plan (every field checked, the
//! timeline laid out) and back: the built-in plan, reading and writing TOML,
//! and the edits that check again (`with_*`).

use std::path::Path;

use nalgebra::Rotation3;

use super::error::{missing_either, syntax_message, PlanError};
use super::file::{PlanFile, TurnFile};
use super::model::{Operation, Plan, Step};
use super::parse::{parse_orientation, parse_tilts, parse_turn};
use super::size::check_operation_size;
use crate::earth::Site;

/// The default 14-operation plan, shipped as `plans/default.toml`.
pub const DEFAULT_PLAN_TOML: &str = include_str!("../../../../plans/default.toml");

impl Plan {
    /// The built-in default plan.
    pub fn default_plan() -> Plan {
        Plan::from_toml_str(DEFAULT_PLAN_TOML, "<built-in default plan>")
            .expect("the built-in plan is valid (tested)")
    }

    pub fn from_path(path: &Path) -> Result<Plan, PlanError> {
        let text = crate::file_error::read_text(path)?;
        Plan::from_toml_str(&text, &path.display().to_string())
    }

    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Plan, PlanError> {
        let file: PlanFile = toml::from_str(text)
            .map_err(|e| PlanError::syntax(source_name, syntax_message(&e, text)))?;
        if let Some(message) = missing_either(&file, text) {
            return Err(PlanError::syntax(source_name, message));
        }
        Plan::from_file(file, source_name)
    }

    /// The file form, with every operation's absolute start time written.
    pub fn to_file(&self) -> PlanFile {
        let mut f = self.file.clone();
        for (o, op) in f.operations.iter_mut().zip(&self.operations) {
            o.start_s = Some(op.start);
        }
        f
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(&self.to_file()).unwrap_or_default()
    }

    /// Same plan with every operation's navigation time after its last
    /// turn set to τ and the start times recomputed.
    pub fn with_nav_time(&self, tau_s: f64) -> Result<Plan, PlanError> {
        let mut f = self.file.clone();
        for o in &mut f.operations {
            o.set_nav_s(tau_s);
            o.start_s = None;
        }
        Plan::from_file(f, &self.name)
    }

    /// Same plan with the given absolute alignment start times.
    pub fn with_start_times(&self, starts: &[f64]) -> Result<Plan, PlanError> {
        let mut f = self.file.clone();
        for (o, s) in f.operations.iter_mut().zip(starts) {
            o.start_s = Some(*s);
        }
        Plan::from_file(f, &self.name)
    }

    /// Same plan with start times removed (sequential from t = 0).
    pub fn without_times(&self) -> Result<Plan, PlanError> {
        let mut f = self.file.clone();
        for o in &mut f.operations {
            o.start_s = None;
        }
        Plan::from_file(f, &self.name)
    }

    pub fn from_file(file: PlanFile, source_name: &str) -> Result<Plan, PlanError> {
        let err = |field: String, message: String| PlanError::field(source_name, field, message);
        let s = &file.site;
        finite_in("site.lat_deg", s.lat_deg, -89.0, 89.0)
            .map_err(|m| err("site.lat_deg".into(), m))?;
        finite_in("site.lon_deg", s.lon_deg, -360.0, 360.0)
            .map_err(|m| err("site.lon_deg".into(), m))?;
        finite_in("site.height_m", s.height_m, -1000.0, 20000.0)
            .map_err(|m| err("site.height_m".into(), m))?;
        let site = Site {
            lat_rad: s.lat_deg.to_radians(),
            lon_rad: s.lon_deg.to_radians(),
            height_m: s.height_m,
        };
        let gravity = match s.gravity_m_s2 {
            Some(g) => {
                finite_in("site.gravity_m_s2", g, 9.7, 9.9)
                    .map_err(|m| err("site.gravity_m_s2".into(), m))?;
                g
            }
            None => site.gravity(),
        };
        let gravity_sigma =
            s.gravity_sigma_m_s2
                .unwrap_or(if s.gravity_m_s2.is_some() { 1e-5 } else { 3e-4 });
        positive(gravity_sigma).map_err(|m| err("site.gravity_sigma_m_s2".into(), m))?;
        let b = &file.bench;
        positive(b.sample_rate_hz).map_err(|m| err("bench.sample_rate_hz".into(), m))?;
        positive(b.output_rate_hz).map_err(|m| err("bench.output_rate_hz".into(), m))?;
        if b.output_rate_hz > b.sample_rate_hz {
            return Err(err(
                "bench.output_rate_hz".into(),
                format!(
                    "{} Hz exceeds the sample rate {} Hz",
                    b.output_rate_hz, b.sample_rate_hz
                ),
            ));
        }
        non_negative(b.gap_s).map_err(|m| err("bench.gap_s".into(), m))?;
        non_negative(b.vibration_sigma_m_s)
            .map_err(|m| err("bench.vibration_sigma_m_s".into(), m))?;
        let d = &file.defaults;
        positive(d.align_s).map_err(|m| err("defaults.align_s".into(), m))?;
        positive(d.nav_s).map_err(|m| err("defaults.nav_s".into(), m))?;
        positive(d.rate_deg_s).map_err(|m| err("defaults.rate_deg_s".into(), m))?;
        positive(d.accel_deg_s2).map_err(|m| err("defaults.accel_deg_s2".into(), m))?;
        if file.operations.is_empty() {
            return Err(err(
                "operation".into(),
                "a plan needs at least one [[operation]]".into(),
            ));
        }

        let mut operations = Vec::with_capacity(file.operations.len());
        let mut next_start = 0.0;
        let mut origin: Option<String> = None;
        for (i, o) in file.operations.iter().enumerate() {
            let f = |name: &str| format!("operation[{}].{}", i + 1, name);
            let orient = match (o.orientation.is_empty(), &o.attitude) {
                (false, None) => {
                    parse_orientation(&o.orientation).map_err(|m| err(f("orientation"), m))?
                }
                (true, Some(a)) => {
                    for (name, v) in [
                        ("pitch_deg", a.pitch_deg),
                        ("roll_deg", a.roll_deg),
                        ("yaw_deg", a.yaw_deg),
                    ] {
                        finite_in(name, v, -360.0, 360.0)
                            .map_err(|m| err(f(&format!("attitude.{name}")), m))?;
                    }
                    a.rotation()
                }
                (false, Some(_)) => {
                    return Err(err(
                        f("attitude"),
                        "give the initial attitude once: orientation or attitude, not both".into(),
                    ))
                }
                (true, None) => {
                    return Err(err(
                        f("orientation"),
                        "every operation needs its initial attitude: orientation (e.g. \
                         \"E=+x N=+y U=+z\") or attitude (Euler angles)"
                            .into(),
                    ))
                }
            };
            let tilt = match &o.tilt {
                Some(t) => parse_tilts(t).map_err(|m| err(f("tilt"), m))?,
                None => Rotation3::identity(),
            };
            let initial = tilt * orient;
            let align_s = o.align_s.unwrap_or(d.align_s);
            positive(align_s).map_err(|m| err(f("align_s"), m))?;
            let pre_s = o.pre_s.unwrap_or(0.0);
            non_negative(pre_s).map_err(|m| err(f("pre_s"), m))?;
            // (turn, its field prefix, rest, the rest's field name)
            let listed: Vec<(&TurnFile, String, f64, String)> = match (&o.turn, &o.steps) {
                (Some(t), None) => {
                    vec![(t, "turn".into(), o.nav_s.unwrap_or(d.nav_s), "nav_s".into())]
                }
                (None, Some(steps)) => {
                    if o.nav_s.is_some() {
                        return Err(err(
                            f("nav_s"),
                            "an operation with steps gives each step's rest_s (the last one is \
                             the navigation time), not nav_s"
                                .into(),
                        ));
                    }
                    if steps.is_empty() {
                        return Err(err(f("step"), "expected at least one step".into()));
                    }
                    steps
                        .iter()
                        .enumerate()
                        .map(|(j, st)| {
                            (
                                &st.turn,
                                format!("step[{}].turn", j + 1),
                                st.rest_s.unwrap_or(d.nav_s),
                                format!("step[{}].rest_s", j + 1),
                            )
                        })
                        .collect()
                }
                (Some(_), Some(_)) => {
                    return Err(err(
                        f("step"),
                        "give either one turn (turn, nav_s) or a list of steps, not both".into(),
                    ))
                }
                (None, None) => {
                    return Err(err(
                        f("turn"),
                        "every operation needs a turn (e.g. turn = { axis = \"U\", angle_deg = \
                         180 }) or a list of steps ([[operation.step]] with turn and rest_s)"
                            .into(),
                    ))
                }
            };
            let mut steps = Vec::with_capacity(listed.len());
            let mut attitude = initial;
            let mut parts = vec![
                ("align_s".to_string(), align_s),
                ("pre_s".to_string(), pre_s),
            ];
            let mut duration = align_s + pre_s;
            let last = listed.len() - 1;
            for (j, (t, prefix, rest_s, rest_field)) in listed.into_iter().enumerate() {
                let (axis, profile) =
                    parse_turn(t, d, &prefix).map_err(|(fl, m)| err(f(&fl), m))?;
                if j == last {
                    positive(rest_s).map_err(|m| err(f(&rest_field), m))?;
                } else {
                    non_negative(rest_s).map_err(|m| err(f(&rest_field), m))?;
                }
                let enu_axis = axis.in_enu(&attitude);
                attitude = Rotation3::from_axis_angle(&enu_axis, profile.angle) * attitude;
                duration += profile.duration() + rest_s;
                // A prescribed duration is the turn's length as written.
                let turn_field = match t.duration_s {
                    Some(_) => format!("{prefix}.duration_s"),
                    None => prefix,
                };
                parts.push((turn_field, profile.duration()));
                parts.push((rest_field, rest_s));
                steps.push(Step {
                    axis,
                    enu_axis,
                    profile,
                    rest_s,
                });
            }
            let start = match o.start_s {
                Some(t) => {
                    if !t.is_finite() {
                        return Err(err(
                            f("start_s"),
                            format!("expected a finite time, got {t}"),
                        ));
                    }
                    origin = Some(f("start_s"));
                    if t < next_start - b.gap_s - 1e-9 && i > 0 {
                        return Err(err(
                            f("start_s"),
                            format!("operation starts at {t} s, before the previous one ends"),
                        ));
                    }
                    t
                }
                None => next_start,
            };
            // The parts this operation takes from [defaults].
            let mut inherited = vec![("align_s".to_string(), o.align_s.is_none(), "align_s")];
            for (j, rest) in o.rests().iter().enumerate() {
                let name = match o.steps {
                    Some(_) => format!("step[{}].rest_s", j + 1),
                    None => "nav_s".to_string(),
                };
                inherited.push((name, rest.is_none(), "nav_s"));
            }
            check_operation_size(duration, b.output_rate_hz, &parts).map_err(
                |(field, mut m)| {
                    if let Some((_, _, from)) = inherited.iter().find(|(n, d, _)| *d && *n == field)
                    {
                        m.push_str(&format!(" ({field} is defaults.{from})"));
                    }
                    err(f(&field), m)
                },
            )?;
            // After the size, which says more of a huge duration; named by
            // the start_s that set this operation's time base.
            resolvable(start, start + duration, b.sample_rate_hz).map_err(|mut m| {
                // A start that follows the previous operations also
                // depends on the gap between them.
                if o.start_s.is_none() && i > 0 {
                    m.push_str(&format!(
                        "; the operation follows the previous one after bench.gap_s = {} s",
                        b.gap_s
                    ));
                }
                let field = origin.clone().unwrap_or_else(|| f("start_s"));
                err(field, m)
            })?;
            let op = Operation {
                name: o.name.clone().unwrap_or_else(|| format!("op{}", i + 1)),
                initial,
                steps,
                align_s,
                pre_s,
                start,
            };
            next_start = op.end() + b.gap_s;
            operations.push(op);
        }
        Ok(Plan {
            name: file.name.clone().unwrap_or_else(|| source_name.to_string()),
            reference_on_axes: file.reference_on_axes.unwrap_or(true),
            site,
            gravity,
            gravity_sigma,
            sample_rate_hz: b.sample_rate_hz,
            output_rate_hz: b.output_rate_hz,
            gap_s: b.gap_s,
            vibration_sigma: b.vibration_sigma_m_s,
            operations,
            file,
        })
    }
}

/// How finely float64 must resolve a sample interval at the plan's times:
/// to 0.1 %, the readers' tolerance of a stated rate
/// (`io::stream::RATE_TOLERANCE`), so that the log's stamps give its rate.
pub const TIME_RESOLUTION: f64 = 1e-3;

/// Refuses an operation from `start` to `end` (s) whose times float64
/// steps through by more than [`TIME_RESOLUTION`] of the sample interval:
/// the simulated stamps would be quantized (by ±20 % of 0.01 s at 1e13 s)
/// or not increase at all (1e15 s).
fn resolvable(start: f64, end: f64, rate_hz: f64) -> Result<(), String> {
    let dt = 1.0 / rate_hz;
    let t = start.abs().max(end.abs());
    let step = ulp(t);
    if step <= TIME_RESOLUTION * dt {
        return Ok(());
    }
    Err(format!(
        "the operation starts at {start} s: float64 steps by {step:e} s at the operation's times (up to {end} s), more than 0.1 % of the sample interval {dt} s (bench.sample_rate_hz = {rate_hz} Hz), so the log's time stamps could not give their intervals; expected times below {} s (a time origin nearer 0)",
        time_limit(dt)
    ))
}

/// The distance from |t| to the next float64 away from zero.
fn ulp(t: f64) -> f64 {
    let a = t.abs();
    f64::from_bits(a.to_bits() + 1) - a
}

/// The power of two from which float64 steps by more than
/// [`TIME_RESOLUTION`] of `dt`: the step in [2^e, 2^(e+1)) is 2^(e−52).
pub fn time_limit(dt: f64) -> f64 {
    2f64.powi((52.0 + (TIME_RESOLUTION * dt).log2()).floor() as i32 + 1)
}

fn positive(v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("expected a positive finite number, got {v}"))
    }
}

fn non_negative(v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("expected a non-negative finite number, got {v}"))
    }
}

fn finite_in(_name: &str, v: f64, lo: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!("expected a finite number in [{lo}, {hi}], got {v}"))
    }
}
