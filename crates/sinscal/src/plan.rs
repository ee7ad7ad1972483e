//! Calibration plans: a site, a bench, and a list of operations (docs/plan.md),
//! read from TOML and validated at the boundary.
//!
//! Each operation is: alignment at rest (`align_s`), navigation at rest
//! before the first turn (`pre_s`, default 0), then a sequence of steps,
//! each a turn followed by a rest of its own (`rest_s`). The one-turn form
//! (`turn` and `nav_s`, the τ of the article) is the one-step case. A turn
//! is about a bench axis fixed in ENU or about one of the unit's body axes.
//! Operations may carry absolute start times (`start_s`, the alignment
//! start in the log's time base); otherwise they follow each other
//! separated by `bench.gap_s`.

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::bench::{BenchMotion, MotionStep, ProfileError, Shape, TurnAxis, TurnProfile};
use crate::earth::Site;

/// The default 14-operation plan, shipped as `plans/default.toml`.
pub const DEFAULT_PLAN_TOML: &str = include_str!("../../../plans/default.toml");

/// What is wrong with a plan: the file's error type, naming the file (or
/// `<built-in>`) and the field.
pub type PlanError = crate::file_error::FileError;

// ---------------------------------------------------------------- file form

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    #[serde(default)]
    pub name: Option<String>,
    /// The unit's reference point lies on every turn axis (the bench's
    /// axes meet there): velocity is then measured during the turns too.
    /// Default true (a plan that does not say otherwise assumes it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_on_axes: Option<bool>,
    #[serde(default)]
    pub site: SiteFile,
    #[serde(default)]
    pub bench: BenchFile,
    #[serde(default)]
    pub defaults: DefaultsFile,
    #[serde(rename = "operation")]
    pub operations: Vec<OperationFile>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SiteFile {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub height_m: f64,
    /// Measured site gravity (m/s²); normal gravity when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<f64>,
    /// σ of the site gravity value (m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_sigma_m_s2: Option<f64>,
}

impl Default for SiteFile {
    fn default() -> Self {
        SiteFile {
            lat_deg: 55.75,
            lon_deg: 37.6,
            height_m: 200.0,
            gravity_m_s2: None,
            gravity_sigma_m_s2: None,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    /// IMU sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Navigation output rate (Hz).
    pub output_rate_hz: f64,
    /// Time between operations (re-orientation), s.
    pub gap_s: f64,
    /// White base-vibration velocity σ seen at the output rate (m/s).
    pub vibration_sigma_m_s: f64,
}

impl Default for BenchFile {
    fn default() -> Self {
        BenchFile {
            sample_rate_hz: 400.0,
            output_rate_hz: 10.0,
            gap_s: 60.0,
            vibration_sigma_m_s: 1e-4,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DefaultsFile {
    pub align_s: f64,
    pub nav_s: f64,
    pub rate_deg_s: f64,
    pub accel_deg_s2: f64,
}

impl Default for DefaultsFile {
    fn default() -> Self {
        DefaultsFile {
            align_s: 300.0,
            nav_s: 120.0,
            rate_deg_s: 30.0,
            accel_deg_s2: 100.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperationFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Which body axis points East, North, Up, e.g. `"E=+x N=+y U=+z"`
    /// (empty when `attitude` gives the initial attitude instead).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub orientation: String,
    /// Initial attitude as Euler angles (docs/formats.md), instead of
    /// `orientation`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude: Option<AttitudeFile>,
    /// Tilts applied after the orientation, about nav axes: `"N-45"` or
    /// `"N-45 E+30"` (left to right).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub align_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pre_s: Option<f64>,
    /// The one turn of the one-step form (with `nav_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<TurnFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nav_s: Option<f64>,
    /// The steps of the general form: each a turn and the rest after it.
    #[serde(default, rename = "step", skip_serializing_if = "Option::is_none")]
    pub steps: Option<Vec<StepFile>>,
    /// Absolute alignment start in the log's time base (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
}

/// Euler angles of the initial attitude (deg): yaw ψ about Up, then pitch θ
/// about the turned x, then roll γ about the twice-turned y, i.e.
/// C_b^n = R_U(ψ)·R_E(θ)·R_N(γ) (active right-handed rotations about the
/// ENU axes; all zero: body x East, y North, z Up; ψ = 90° turns body y
/// from North to West).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct AttitudeFile {
    #[serde(default)]
    pub pitch_deg: f64,
    #[serde(default)]
    pub roll_deg: f64,
    #[serde(default)]
    pub yaw_deg: f64,
}

impl AttitudeFile {
    /// C_b^n of these angles.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.roll_deg.to_radians())
    }
}

/// One step of an operation: a turn, then a rest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StepFile {
    pub turn: TurnFile,
    /// Rest after the turn (s); `defaults.nav_s` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_s: Option<f64>,
}

/// A turn axis: a name (`E`, `N`, `U` bench axes; `x`, `y`, `z` body axes;
/// optionally signed) or a unit vector with its `frame`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum AxisFile {
    Name(String),
    Vector([f64; 3]),
}

impl From<&str> for AxisFile {
    fn from(s: &str) -> Self {
        AxisFile::Name(s.to_string())
    }
}

impl From<String> for AxisFile {
    fn from(s: String) -> Self {
        AxisFile::Name(s)
    }
}

impl std::fmt::Display for AxisFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisFile::Name(s) => f.write_str(s),
            AxisFile::Vector(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TurnFile {
    /// `E`, `N`, `U` (bench axes fixed in ENU) or `x`, `y`, `z` (the unit's
    /// body axes), optionally signed (`-N`, `+y`); or a unit vector.
    pub axis: AxisFile,
    /// `enu` or `body`: the frame of a vector axis (a named axis implies it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    pub angle_deg: f64,
    /// `trapezoid` (default) or `smooth` (raised-cosine acceleration).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_deg_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_deg_s2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

// ---------------------------------------------------------- validated form

/// A validated plan, SI inside.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub name: String,
    /// The unit's reference point lies on every turn axis: the velocity is
    /// zero during turns as well, so it is measured there too.
    pub reference_on_axes: bool,
    pub site: Site,
    /// Known site gravity (m/s²) and its σ.
    pub gravity: f64,
    pub gravity_sigma: f64,
    pub sample_rate_hz: f64,
    pub output_rate_hz: f64,
    pub gap_s: f64,
    pub vibration_sigma: f64,
    pub operations: Vec<Operation>,
    file: PlanFile,
}

/// One step of an operation: a turn, then a rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub axis: TurnAxis,
    /// The turn axis in ENU on the nominal attitude (for a bench axis, the
    /// axis itself).
    pub enu_axis: Unit<Vector3<f64>>,
    pub profile: TurnProfile,
    /// Rest after the turn (s).
    pub rest_s: f64,
}

/// One operation, with its absolute timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Operation {
    pub name: String,
    /// Nominal attitude at the start, C_b^n.
    pub initial: Rotation3<f64>,
    /// At least one.
    pub steps: Vec<Step>,
    pub align_s: f64,
    pub pre_s: f64,
    /// Alignment start (absolute, s).
    pub start: f64,
}

impl Operation {
    pub fn nav_start(&self) -> f64 {
        self.start + self.align_s
    }
    /// Start of the first turn.
    pub fn turn_start(&self) -> f64 {
        self.nav_start() + self.pre_s
    }
    /// End of the last turn.
    pub fn turn_end(&self) -> f64 {
        // The last span of `turns`, summed in the same order, without its
        // Vec: the navigator asks for it (through `end`) on every sample.
        let mut t = self.turn_start();
        let mut end = t;
        for s in &self.steps {
            end = t + s.profile.duration();
            t = end + s.rest_s;
        }
        end
    }
    pub fn end(&self) -> f64 {
        self.turn_end() + self.nav_s()
    }
    /// The rest after the last turn (the article's τ).
    pub fn nav_s(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.rest_s)
    }
    /// Absolute (start, end) of every step's turn, in order.
    pub fn turns(&self) -> Vec<(f64, f64)> {
        let mut t = self.turn_start();
        self.steps
            .iter()
            .map(|s| {
                let span = (t, t + s.profile.duration());
                t = span.1 + s.rest_s;
                span
            })
            .collect()
    }
    /// Nominal bench motion, time measured from the operation start.
    pub fn motion(&self, site: &Site) -> BenchMotion {
        // Offsets summed from the operation start (not differences of
        // absolute times, which would round).
        let mut offset = self.align_s + self.pre_s;
        let steps = self
            .steps
            .iter()
            .map(|s| {
                let step = MotionStep {
                    axis: s.axis,
                    profile: s.profile,
                    turn_start: offset,
                };
                offset += s.profile.duration() + s.rest_s;
                step
            })
            .collect();
        BenchMotion::new(self.initial, steps, site.earth_rate_enu())
    }
}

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
            check_operation_size(duration, b.output_rate_hz, &parts)
                .map_err(|(field, m)| err(f(&field), m))?;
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

    /// One line per operation for reports: its initial attitude, turns,
    /// alignment and navigation times, as the plan file gives them.
    pub fn describe_operations(&self) -> Vec<String> {
        self.file
            .operations
            .iter()
            .zip(&self.operations)
            .map(|(f, o)| {
                let attitude = match &f.attitude {
                    Some(a) => format!(
                        "attitude pitch {}° roll {}° yaw {}°",
                        a.pitch_deg, a.roll_deg, a.yaw_deg
                    ),
                    None => format!("orientation {}", f.orientation),
                };
                let tilt = f
                    .tilt
                    .as_ref()
                    .map(|t| format!(", tilt {t}"))
                    .unwrap_or_default();
                match (&f.turn, &f.steps) {
                    (Some(t), _) => format!(
                        "{}: {attitude}{tilt}, turn {:+}° about {}, align {} s, nav {} s",
                        o.name,
                        t.angle_deg,
                        t.axis,
                        o.align_s,
                        o.nav_s()
                    ),
                    (None, steps) => {
                        let steps = steps.as_deref().unwrap_or_default();
                        let turns: Vec<String> = steps
                            .iter()
                            .zip(&o.steps)
                            .map(|(sf, st)| {
                                format!(
                                    "{:+}° about {} then {} s",
                                    sf.turn.angle_deg, sf.turn.axis, st.rest_s
                                )
                            })
                            .collect();
                        format!(
                            "{}: {attitude}{tilt}, align {} s, {} turns: {}",
                            o.name,
                            o.align_s,
                            o.steps.len(),
                            turns.join(", ")
                        )
                    }
                }
            })
            .collect()
    }

    /// Whether every operation carries an absolute start time (`start_s`);
    /// without them the log must be segmented first.
    pub fn has_times(&self) -> bool {
        self.file.operations.iter().all(|o| o.start_s.is_some())
    }

    /// End of the last operation (s).
    pub fn end(&self) -> f64 {
        self.operations.last().map_or(0.0, |o| o.end())
    }
}

impl OperationFile {
    /// Sets the rest after the last turn (`nav_s`, or the last step's
    /// `rest_s`).
    pub fn set_nav_s(&mut self, rest_s: f64) {
        match self.steps.as_mut().and_then(|s| s.last_mut()) {
            Some(last) => last.rest_s = Some(rest_s),
            None => self.nav_s = Some(rest_s),
        }
    }

    /// The rests after the turns as written (None: the default).
    pub fn rests(&self) -> Vec<Option<f64>> {
        match &self.steps {
            Some(steps) => steps.iter().map(|s| s.rest_s).collect(),
            None => vec![self.nav_s],
        }
    }

    /// Sets the rest after turn `j` (from 0).
    pub fn set_rest(&mut self, j: usize, rest_s: f64) {
        match self.steps.as_mut() {
            Some(steps) => {
                if let Some(st) = steps.get_mut(j) {
                    st.rest_s = Some(rest_s);
                }
            }
            None if j == 0 => self.nav_s = Some(rest_s),
            None => {}
        }
    }
}

/// A turn's axis and profile; on error the field (below the operation)
/// and the message.
fn parse_turn(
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
                     {accel}°/s²: expected at least {min_s:.3} s"
                ),
            ),
            ProfileError::TooFast { needed_deg_s, .. } => (
                field("duration_s"),
                format!(
                    "{angle}° in {duration} s needs a coast rate of {needed_deg_s:.3}°/s, \
                     above the maximum rate {rate}°/s: expected a longer duration_s \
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

/// The most memory one operation may need (bytes): the simulator holds
/// the base motion of a whole operation, 24 bytes per output interval
/// (three f64 vibration knots), so the length of an operation is bounded
/// by this over the output rate (1 GiB: 12.4 years at 10 Hz, far above any
/// bench plan, yet an `align_s = 1e12` is refused up front instead of
/// aborting on an allocation).
pub const MAX_OPERATION_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;
/// Bytes held per output interval of an operation (see [`MAX_OPERATION_BYTES`]).
pub const BYTES_PER_OUTPUT_INTERVAL: f64 = 24.0;

/// Refuses an operation of `duration_s` whose size at `output_rate_hz`
/// would exceed [`MAX_OPERATION_BYTES`]; names the longest of its parts.
fn check_operation_size(
    duration_s: f64,
    output_rate_hz: f64,
    parts: &[(String, f64)],
) -> Result<(), (String, String)> {
    let need = BYTES_PER_OUTPUT_INTERVAL * (duration_s * output_rate_hz + 2.0);
    if need.is_finite() && need <= MAX_OPERATION_BYTES {
        return Ok(());
    }
    let (field, value) = parts
        .iter()
        .fold(("nav_s".to_string(), f64::NEG_INFINITY), |a, b| {
            if b.1 > a.1 {
                b.clone()
            } else {
                a
            }
        });
    let max_s = MAX_OPERATION_BYTES / BYTES_PER_OUTPUT_INTERVAL / output_rate_hz;
    Err((
        field,
        format!(
            "{value} s makes the operation {duration_s:.6e} s long, which would need {} of memory \
             ({BYTES_PER_OUTPUT_INTERVAL} bytes per output interval at {output_rate_hz} Hz), \
             above the limit of {}: expected an operation of at most {max_s:.3e} s",
            human_bytes(need),
            human_bytes(MAX_OPERATION_BYTES)
        ),
    ))
}

/// A byte count for messages (`1.5 GiB`).
pub fn human_bytes(n: f64) -> String {
    let units = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = n;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < units.len() {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 {
        format!("{v:.0} {}", units[0])
    } else if v.is_finite() && i + 1 < units.len() {
        format!("{v:.1} {}", units[i])
    } else {
        format!("{n:.3e} bytes")
    }
}

/// The sample rates below which the plan's turns break the navigation
/// model ([`Plan::sample_rate_limit`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRateLimit {
    /// Below this rate (Hz) a calibration is refused.
    pub refuse_below_hz: f64,
    /// Below this rate (Hz) it is allowed with a warning.
    pub warn_below_hz: f64,
    /// The operation that sets the limit (from 1) and what breaks there.
    pub why: String,
}

/// The velocity error the navigator may make over a turn, relative to the
/// velocity noise of the bench, above which a log is refused.
pub const RATE_REFUSE_FRACTION: f64 = 1.0;
/// … and above which it is accepted with a warning.
pub const RATE_WARN_FRACTION: f64 = 0.1;
/// Samples the acceleration phase of a turn must span (refuse, warn).
pub const ACCEL_PHASE_SAMPLES: (f64, f64) = (2.0, 4.0);
/// The velocity noise below which the reference is not lowered (m/s).
pub const RATE_NOISE_FLOOR_M_S: f64 = 1e-5;

/// The sample rate r = 1/h at which k2·h² + k3·h³ equals `target` (both
/// terms ≥ 0, decreasing in r: bisection between 0 and a rate at which
/// each term alone is at most half of it).
fn residual_rate(k2: f64, k3: f64, target: f64) -> f64 {
    let f = |r: f64| k2 / (r * r) + k3 / (r * r * r);
    let mut hi = (2.0 * k2 / target).sqrt() + (2.0 * k3 / target).cbrt();
    if hi == 0.0 {
        return 0.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

impl Plan {
    /// The lowest sample rates at which the plan's turns are resolved.
    ///
    /// Two things break as the sample interval h grows:
    ///
    /// 1. **Coning and sculling.** The navigator's two-sample coning and
    ///    sculling corrections are exact to second order in the rotation
    ///    per sample ωh; the residual, for a turn about an axis with a
    ///    horizontal part, is a velocity error
    ///    δV(h) ≤ g_⊥·ω³·h³·T_turn,
    ///    with ω the turn's coast rate, T_turn its duration and g_⊥ the part
    ///    of gravity across the turn axis (g times the horizontal part of the
    ///    axis, at least 5 % of g, for the tilted axes of a vertical turn).
    ///    The h³ law and the bound were measured with the simulator and the
    ///    navigator on an error-free unit (7 rates from 5 to 400 Hz, rates
    ///    15–60°/s, accelerations 50–1000°/s², angles 90–720°): the bound
    ///    exceeds the measured error by 5–25 times. The filter models none
    ///    of it, so it must stay below the velocity noise the filter does
    ///    model: σ_v = max(`vibration_sigma_m_s`, 1e-5 m/s). A log is
    ///    refused where δV > σ_v and warned about where δV > 0.1·σ_v. For
    ///    the default turns (180° at 30°/s, 100°/s², σ_v = 1e-4 m/s) that
    ///    is 40.7 Hz and 87.8 Hz (set by the 135° turns, the longest); at
    ///    10 Hz δV reaches ~1e-3 m/s and the
    ///    estimates move by several σ.
    ///
    ///    **(1b) The second-order rotation term.** The two-sample update
    ///    keeps ½Δθ×Δv and the sculling term, which together are ∫α×f to
    ///    O(h⁴), but not ½∫α×(α×f), which in a steady turn at rate ω is
    ///    (h³/6)·ω×(ω×f) per sample, the same in the navigation frame at
    ///    every sample: over the turn a velocity error
    ///    δV₂(h) = (h²/6)·g·|a_U|·|a_H|·∫θ̇² dt,
    ///    with a_U and a_H the vertical and horizontal parts of the turn axis
    ///    in ENU (ω×(ω×g) has the horizontal part (ω·g)·ω_H). It vanishes for
    ///    the bench's vertical and horizontal axes (for a horizontal axis
    ///    it is vertical, outside the navigated channels), so the default
    ///    plan's limits are those above; a body-axis turn from a tilted
    ///    attitude has it (a −z turn from pitch 30°, roll −20°: 2.2e-5 m/s at
    ///    100 Hz, tests/smooth_turn.rs, where the formula matches the
    ///    navigator to 0.1% for trapezoid and raised cosine alike). The
    ///    limit takes δV = δV₂ + δV(h) above.
    /// 2. **The turn's resolution.** The acceleration phase ω/α, during
    ///    which the size effect (ρ, driven by ω̇) acts, must span at least
    ///    2 samples (refused below), 4 to pass without a warning.
    pub fn sample_rate_limit(&self) -> SampleRateLimit {
        let sigma = self.vibration_sigma.max(RATE_NOISE_FLOOR_M_S);
        let mut limit = SampleRateLimit {
            refuse_below_hz: 0.0,
            warn_below_hz: 0.0,
            why: String::new(),
        };
        for (k, op) in self.operations.iter().enumerate() {
            for (j, step) in op.steps.iter().enumerate() {
                let p = &step.profile;
                if p.angle == 0.0 {
                    continue;
                }
                let axis = &step.enu_axis;
                let horizontal = (axis.x * axis.x + axis.y * axis.y).sqrt();
                let g_perp = self.gravity * horizontal.max(0.05);
                let w = p.coast_rate;
                let k3 = g_perp * w.powi(3) * p.duration();
                // The second-order rotation term (1b above): horizontal for
                // an axis with both a vertical and a horizontal part.
                let k2 = self.gravity * axis.z.abs() * horizontal * p.rate_squared_integral() / 6.0;
                // δV(h) = k2·h² + k3·h³ = fraction·σ, solved for the rate 1/h.
                let sculling = |fraction: f64| residual_rate(k2, k3, fraction * sigma);
                let resolve = |samples: f64| samples / p.t_accel;
                let refuse = sculling(RATE_REFUSE_FRACTION).max(resolve(ACCEL_PHASE_SAMPLES.0));
                let warn = sculling(RATE_WARN_FRACTION).max(resolve(ACCEL_PHASE_SAMPLES.1));
                if refuse > limit.refuse_below_hz {
                    limit.refuse_below_hz = refuse;
                    let which = if op.steps.len() == 1 {
                        format!("{}", k + 1)
                    } else {
                        format!("{}, step {},", k + 1, j + 1)
                    };
                    limit.why = format!(
                        "operation {} turns {:.1}° at {:.1}°/s and {:.1}°/s²; below {:.1} Hz the \
                     navigator's coning/sculling residual over that turn exceeds the bench's \
                     velocity noise of {:.1e} m/s, or its {:.3} s acceleration phase spans fewer \
                     than {} samples",
                        which,
                        p.angle.to_degrees(),
                        w.to_degrees(),
                        p.accel.to_degrees(),
                        refuse,
                        sigma,
                        p.t_accel,
                        ACCEL_PHASE_SAMPLES.0
                    );
                }
                limit.warn_below_hz = limit.warn_below_hz.max(warn);
            }
        }
        limit
    }

    /// Refuses the plan's own sample rate below [`Plan::sample_rate_limit`];
    /// a warning (text) in the grey zone.
    pub fn check_sample_rate(&self) -> Result<Option<String>, PlanError> {
        let l = self.sample_rate_limit();
        let rate = self.sample_rate_hz;
        if rate < l.refuse_below_hz {
            return Err(PlanError::field(
                &self.name,
                "bench.sample_rate_hz",
                format!(
                    "{rate} Hz is below {:.1} Hz, the lowest at which the plan's turns are \
                     resolved: {}; expected at least {:.1} Hz (or slower turns)",
                    l.refuse_below_hz, l.why, l.refuse_below_hz
                ),
            ));
        }
        Ok((rate < l.warn_below_hz).then(|| {
            format!(
                "{}: sample rate {rate} Hz is below {:.1} Hz: the navigator's residual over the \
                 turns reaches a tenth of the velocity noise; the estimates may be biased \
                 (at least {:.1} Hz recommended)",
                self.name, l.warn_below_hz, l.warn_below_hz
            )
        }))
    }
}

/// The toml crate's message (line, column, the offending line, what serde
/// expected), indented under the file name, plus a note for a missing
/// required field saying where it belongs and, inside an `[[operation]]`,
/// which operation it is.
fn syntax_message(e: &toml::de::Error, text: &str) -> String {
    let mut message = e.to_string().trim_end().replace('\n', "\n  ");
    if let Some(note) = missing_field_note(e, text) {
        message.push_str("\n  note: ");
        message.push_str(&note);
    }
    message
}

/// An operation with neither `orientation` nor `attitude`, or neither
/// `turn` nor `step`: the message of a missing required field, at the
/// operation's `[[operation]]` header, as the toml crate words it (these
/// fields were required before the alternatives existed).
fn missing_either(file: &PlanFile, text: &str) -> Option<String> {
    let (k, field) = file.operations.iter().enumerate().find_map(|(k, o)| {
        if o.orientation.is_empty() && o.attitude.is_none() {
            Some((k, "orientation"))
        } else if o.turn.is_none() && o.steps.is_none() {
            Some((k, "turn"))
        } else {
            None
        }
    })?;
    let header = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.replace([' ', '\t'], "").starts_with("[[operation]]"))
        .nth(k);
    let place = match header {
        Some((i, line)) => format!(
            "TOML parse error at line {}, column 1\n  |\n{} | {line}\n  | ^\n",
            i + 1,
            i + 1
        ),
        None => String::new(),
    };
    let alternative = if field == "turn" {
        "a list of steps ([[operation.step]], each with turn and rest_s)"
    } else {
        "`attitude` (Euler angles)"
    };
    Some(format!(
        "{}\n  note: every [[operation]] needs `orientation` (e.g. \"E=+x N=+y U=+z\") and \
         `turn` (e.g. {{ axis = \"U\", angle_deg = 180 }}) (operation {}); instead of \
         `{field}` it may give {alternative}",
        format!("{place}missing field `{field}`").replace('\n', "\n  "),
        k + 1
    ))
}

fn missing_field_note(e: &toml::de::Error, text: &str) -> Option<String> {
    let field = e
        .message()
        .trim()
        .strip_prefix("missing field `")?
        .strip_suffix('`')?;
    // 1-based number of the `[[operation]]` header at or before the error's
    // line (TOML allows blanks inside the brackets).
    let op = e.span().and_then(|span| {
        let start = span.start.min(text.len());
        let line_end = text
            .get(start..)?
            .find('\n')
            .map_or(text.len(), |i| start + i);
        let n = text[..line_end]
            .lines()
            .filter(|l| l.replace([' ', '\t'], "").starts_with("[[operation]]"))
            .count();
        (n > 0).then_some(n)
    });
    let in_op = op.map_or(String::new(), |k| format!(" (operation {k})"));
    let note = match field {
        "operation" => "a plan needs at least one [[operation]] table, each with \
                        `orientation` and `turn`"
            .to_string(),
        "orientation" | "turn" => format!(
            "every [[operation]] needs `orientation` (e.g. \"E=+x N=+y U=+z\") and \
             `turn` (e.g. {{ axis = \"U\", angle_deg = 180 }}){in_op}"
        ),
        "axis" | "angle_deg" => {
            format!("every turn needs `axis` (E, N or U, optionally signed) and `angle_deg`{in_op}")
        }
        "lat_deg" | "lon_deg" | "height_m" => "a [site] table, when given, needs lat_deg, \
             lon_deg and height_m (the defaults apply only when [site] is absent)"
            .to_string(),
        "sample_rate_hz" | "output_rate_hz" | "gap_s" | "vibration_sigma_m_s" => {
            "a [bench] table, when given, needs sample_rate_hz, output_rate_hz, gap_s and \
             vibration_sigma_m_s (the defaults apply only when [bench] is absent)"
                .to_string()
        }
        "align_s" | "nav_s" | "rate_deg_s" | "accel_deg_s2" => {
            "a [defaults] table, when given, needs align_s, nav_s, rate_deg_s and \
             accel_deg_s2 (the defaults apply only when [defaults] is absent)"
                .to_string()
        }
        _ => return None,
    };
    Some(note)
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

/// `"N-45 E+30"`: successive rotations about nav axes, degrees.
pub fn parse_tilts(text: &str) -> Result<Rotation3<f64>, String> {
    let mut r = Rotation3::identity();
    for part in text.split_whitespace() {
        let split = part
            .find(['+', '-'])
            .filter(|&i| i > 0)
            .ok_or_else(|| format!("'{part}': expected AXIS±deg, e.g. N-45"))?;
        let axis = parse_axis(&part[..split])?;
        let deg: f64 = part[split..]
            .parse()
            .map_err(|_| format!("'{part}': '{}' is not a number of degrees", &part[split..]))?;
        if !deg.is_finite() {
            return Err(format!("'{part}': angle is not finite"));
        }
        r = Rotation3::from_axis_angle(&axis, deg.to_radians()) * r;
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_plan_is_valid_and_has_14_operations() {
        let p = Plan::default_plan();
        assert_eq!(p.operations.len(), 14);
        for w in p.operations.windows(2) {
            assert!(w[1].start >= w[0].end());
        }
    }

    #[test]
    fn orientation_maps_body_axes() {
        let c = parse_orientation("E=+y N=+z U=+x").unwrap();
        assert_eq!(c * Vector3::y(), Vector3::x());
        assert_eq!(c * Vector3::z(), Vector3::y());
        assert_eq!(c * Vector3::x(), Vector3::z());
        assert!(parse_orientation("E=+x N=+y U=-z").is_err());
        assert!(parse_orientation("E=+x N=+x U=+z").is_err());
    }

    #[test]
    fn tilt_about_north_moves_up_towards_east() {
        // +90° about N (right-handed) takes U to E.
        let r = parse_tilts("N+90").unwrap();
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn round_trip_with_times() {
        let p = Plan::default_plan();
        let again = Plan::from_toml_str(&p.to_toml(), "round-trip").unwrap();
        for (a, b) in p.operations.iter().zip(&again.operations) {
            assert_eq!(a.start, b.start);
            assert_eq!(a.initial, b.initial);
        }
    }
}
