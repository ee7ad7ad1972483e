//! The checked plan, SI inside: operations of steps (a turn, then a rest),
//! each operation's timeline and nominal bench motion.

use nalgebra::{Rotation3, Unit, Vector3};

use super::file::PlanFile;
use crate::earth::Site;
use crate::motion::{BenchMotion, MotionStep, TurnAxis, TurnProfile};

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
    pub(super) file: PlanFile,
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
    /// The nominal attitude C_b^n at the start of each step's turn.
    pub fn step_attitudes(&self) -> Vec<Rotation3<f64>> {
        let mut c = self.initial;
        self.steps
            .iter()
            .map(|s| {
                let start = c;
                c = Rotation3::from_axis_angle(&s.enu_axis, s.profile.angle) * c;
                start
            })
            .collect()
    }
    /// Each step's turn axis in body axes on the nominal attitude (a
    /// rotation about it leaves it fixed, so it holds through the turn).
    pub fn step_body_axes(&self) -> Vec<Vector3<f64>> {
        self.step_attitudes()
            .iter()
            .zip(&self.steps)
            .map(|(c, s)| c.transpose() * s.enu_axis.into_inner())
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
