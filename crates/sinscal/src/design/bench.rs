//! The checked bench (SI inside): its mountings and duration grids, the
//! plan file of operations on it, and a plan timed by its gap and remount
//! times.

use std::path::Path;

use super::error::DesignError;
use super::file::{BenchFile, LogFile};
use crate::file_error::FileError;
use crate::plan::{
    parse_orientation, parse_tilts, DefaultsFile, OperationFile, Plan, PlanFile, RecordingFile,
    SiteFile, TurnFile,
};

/// Alignment durations tried per geometry (geometric grid from min to max).
const ALIGN_GRID: usize = 3;
/// Rest durations tried per geometry (geometric grid from min to max).
const REST_GRID: usize = 5;

/// One way of putting the unit on the bench.
#[derive(Debug, Clone, PartialEq)]
pub struct Mounting {
    /// The unit axis pointing up before any tilt (`+z`, …).
    pub up: String,
    /// Plan orientation string (`E=+x N=+y U=+z`).
    pub orientation: String,
    /// Plan tilt string (`N+45`), none when untilted.
    pub tilt: Option<String>,
}

/// A validated bench, SI inside (rad, rad/s, s).
#[derive(Debug, Clone, PartialEq)]
pub struct Bench {
    pub name: String,
    pub site: SiteFile,
    pub log: LogFile,
    pub turn_axes: Vec<String>,
    pub max_rate: f64,
    pub max_accel: f64,
    pub angles: Vec<f64>,
    pub mountings: Vec<Mounting>,
    pub gap_s: f64,
    pub remount_s: f64,
    pub align_s: Vec<f64>,
    pub rest_s: Vec<f64>,
}

fn orientation_for_up(up: &str) -> Option<&'static str> {
    Some(match up {
        "+z" => "E=+x N=+y U=+z",
        "+x" => "E=+y N=+z U=+x",
        "+y" => "E=+z N=+x U=+y",
        "-z" => "E=+y N=+x U=-z",
        "-x" => "E=+z N=+y U=-x",
        "-y" => "E=+x N=+z U=-y",
        _ => return None,
    })
}

/// `n` points from `lo` to `hi`, geometric, deduplicated.
fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo * (1.0 + 1e-12) || n < 2 {
        return vec![lo];
    }
    (0..n)
        .map(|i| {
            let v = lo * (hi / lo).powf(i as f64 / (n - 1) as f64);
            // Whole seconds keep the written plan readable.
            v.round().clamp(lo, hi)
        })
        .fold(Vec::new(), |mut acc, v| {
            if acc.last() != Some(&v) {
                acc.push(v);
            }
            acc
        })
}

impl Bench {
    pub fn default_bench() -> Bench {
        Bench::from_file(BenchFile::default(), "<built-in bench>")
            .expect("the built-in bench is valid (tested)")
    }

    pub fn from_path(path: &Path) -> Result<Bench, DesignError> {
        let text = crate::file_error::read_text(path)?;
        Bench::from_toml_str(&text, &path.display().to_string())
    }

    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Bench, DesignError> {
        let file: BenchFile =
            toml::from_str(text).map_err(|e| FileError::syntax(source_name, e.to_string()))?;
        Bench::from_file(file, source_name)
    }

    pub fn from_file(file: BenchFile, source_name: &str) -> Result<Bench, DesignError> {
        let err = |field: &str, message: String| {
            DesignError::Bench(FileError::field(source_name, field, message))
        };
        let pos = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(err(
                    field,
                    format!("expected a positive finite number, got {v}"),
                ))
            }
        };
        let a = &file.axes;
        if !a.body.is_empty() {
            return Err(err(
                "axes.body",
                format!(
                    "turns about the unit's body axes ({}) cannot be written in a plan file (its turns are about bench axes fixed in ENU); list them as bench axes or leave this empty",
                    a.body.join(", ")
                ),
            ));
        }
        if a.bench.is_empty() {
            return Err(err(
                "axes.bench",
                "at least one turning axis is needed".into(),
            ));
        }
        for ax in &a.bench {
            if !matches!(ax.as_str(), "E" | "N" | "U") {
                return Err(err("axes.bench", format!("'{ax}': expected E, N or U")));
            }
        }
        let max_rate = pos("axes.max_rate_deg_s", a.max_rate_deg_s)?.to_radians();
        let max_accel = pos("axes.max_accel_deg_s2", a.max_accel_deg_s2)?.to_radians();
        if a.angles_deg.is_empty() {
            return Err(err(
                "axes.angles_deg",
                "at least one turn angle is needed".into(),
            ));
        }
        for &ang in &a.angles_deg {
            if !(ang.is_finite() && ang != 0.0 && ang.abs() <= 360.0) {
                return Err(err(
                    "axes.angles_deg",
                    format!("{ang}: expected a non-zero angle within ±360°"),
                ));
            }
        }
        let m = &file.mounting;
        if m.up.is_empty() {
            return Err(err("mounting.up", "at least one mounting is needed".into()));
        }
        let mut tilts: Vec<Option<String>> = vec![None];
        if !m.tilt_axes.is_empty() {
            if !(m.tilt_max_deg.is_finite() && (0.0..90.0).contains(&m.tilt_max_deg)) {
                return Err(err(
                    "mounting.tilt_max_deg",
                    format!("expected 0 ≤ tilt < 90°, got {}", m.tilt_max_deg),
                ));
            }
            if m.tilt_max_deg > 0.0 {
                pos("mounting.tilt_step_deg", m.tilt_step_deg)?;
                if m.tilt_step_deg > m.tilt_max_deg {
                    return Err(err(
                        "mounting.tilt_step_deg",
                        format!(
                            "step {}° exceeds the largest tilt {}°: no tilt is reachable",
                            m.tilt_step_deg, m.tilt_max_deg
                        ),
                    ));
                }
                let steps = (m.tilt_max_deg / m.tilt_step_deg + 1e-9).floor() as usize;
                for ax in &m.tilt_axes {
                    if !matches!(ax.as_str(), "E" | "N") {
                        return Err(err(
                            "mounting.tilt_axes",
                            format!("'{ax}': expected E or N"),
                        ));
                    }
                    for k in 1..=steps {
                        let t = k as f64 * m.tilt_step_deg;
                        tilts.push(Some(format!("{ax}+{t}")));
                        tilts.push(Some(format!("{ax}-{t}")));
                    }
                }
            }
        }
        let mut mountings = Vec::new();
        for up in &m.up {
            let orientation = orientation_for_up(up)
                .ok_or_else(|| err("mounting.up", format!("'{up}': expected ±x, ±y or ±z")))?;
            parse_orientation(orientation).map_err(|e| err("mounting.up", e))?;
            for t in &tilts {
                if let Some(t) = t {
                    parse_tilts(t).map_err(|e| err("mounting.tilt_axes", e))?;
                }
                mountings.push(Mounting {
                    up: up.clone(),
                    orientation: orientation.to_string(),
                    tilt: t.clone(),
                });
            }
        }
        let t = &file.timing;
        let nonneg = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(err(
                    field,
                    format!("expected a non-negative finite number, got {v}"),
                ))
            }
        };
        nonneg("timing.gap_s", t.gap_s)?;
        nonneg("timing.remount_s", t.remount_s)?;
        pos("timing.align_min_s", t.align_min_s)?;
        pos("timing.align_max_s", t.align_max_s)?;
        pos("timing.rest_min_s", t.rest_min_s)?;
        pos("timing.rest_max_s", t.rest_max_s)?;
        if t.align_min_s > t.align_max_s {
            return Err(err(
                "timing.align_min_s",
                format!(
                    "{} s exceeds align_max_s = {} s",
                    t.align_min_s, t.align_max_s
                ),
            ));
        }
        if t.rest_min_s > t.rest_max_s {
            return Err(err(
                "timing.rest_min_s",
                format!("{} s exceeds rest_max_s = {} s", t.rest_min_s, t.rest_max_s),
            ));
        }
        // The error model needs rest after the turn (its 1 s turn margin and
        // the analysis' 2 s simulated rest).
        if t.rest_min_s < crate::analysis::REST_SIMULATED_S {
            return Err(err(
                "timing.rest_min_s",
                format!(
                    "{} s is shorter than the {} s of rest the error model needs after a turn",
                    t.rest_min_s,
                    crate::analysis::REST_SIMULATED_S
                ),
            ));
        }
        let bench = Bench {
            name: file.name.clone().unwrap_or_else(|| "bench".into()),
            site: file.site.clone(),
            log: file.log.clone(),
            turn_axes: a.bench.clone(),
            max_rate,
            max_accel,
            angles: a.angles_deg.iter().map(|d| d.to_radians()).collect(),
            mountings,
            gap_s: t.gap_s,
            remount_s: t.remount_s,
            align_s: grid(t.align_min_s, t.align_max_s, ALIGN_GRID),
            rest_s: grid(t.rest_min_s, t.rest_max_s, REST_GRID),
        };
        // Site and log rates are checked by the plan validation.
        bench.plan_file(Vec::new(), "check").map_or(Ok(()), |f| {
            let mut f = f;
            f.operations.push(OperationFile {
                name: None,
                orientation: "E=+x N=+y U=+z".into(),
                attitude: None,
                tilt: None,
                align_s: None,
                pre_s: None,
                turn: Some(TurnFile {
                    axis: "U".into(),
                    frame: None,
                    angle_deg: 90.0,
                    profile: None,
                    rate_deg_s: None,
                    accel_deg_s2: None,
                    duration_s: None,
                }),
                nav_s: None,
                steps: None,
                start_s: None,
            });
            Plan::from_file(f, source_name).map(|_| ())
        })?;
        Ok(bench)
    }

    /// A plan file on this bench with the given operations.
    pub(super) fn plan_file(&self, operations: Vec<OperationFile>, name: &str) -> Option<PlanFile> {
        Some(PlanFile {
            name: Some(name.to_string()),
            reference_on_axes: None,
            site: self.site.clone(),
            bench: RecordingFile {
                sample_rate_hz: self.log.sample_rate_hz,
                output_rate_hz: self.log.output_rate_hz,
                gap_s: self.gap_s,
                vibration_sigma_m_s: self.log.vibration_sigma_m_s,
            },
            defaults: DefaultsFile {
                align_s: self.align_s[0],
                nav_s: self.rest_s[0],
                rate_deg_s: self.max_rate.to_degrees(),
                accel_deg_s2: self.max_accel.to_degrees(),
            },
            operations,
        })
    }

    /// Total time of operations in the given order: each operation's own
    /// time, a gap between operations on one mounting, the remount time
    /// between operations on different mountings.
    pub fn duration(&self, ops: &[(usize, f64)]) -> f64 {
        let mut total = 0.0;
        for (i, &(m, t)) in ops.iter().enumerate() {
            total += t;
            if i > 0 {
                total += if ops[i - 1].0 == m {
                    self.gap_s
                } else {
                    self.remount_s
                };
            }
        }
        total
    }
}

fn mounting_key(o: &OperationFile) -> (String, Option<String>) {
    (o.orientation.clone(), o.tilt.clone())
}

/// The plan with its alignment start times set by the bench's gap and
/// remount times (written only when they differ).
pub(super) fn timed_on_bench(
    bench: &Bench,
    file: PlanFile,
    name: &str,
) -> Result<Plan, DesignError> {
    let mut file = file;
    for o in &mut file.operations {
        o.start_s = None;
    }
    let plan = Plan::from_file(file.clone(), name)?;
    if bench.remount_s == bench.gap_s {
        return Ok(plan);
    }
    let mut t = 0.0;
    for (i, (o, op)) in file.operations.iter_mut().zip(&plan.operations).enumerate() {
        if i > 0 {
            let prev = mounting_key(&plan_file_op(&plan, i - 1));
            t += if prev == mounting_key(o) {
                bench.gap_s
            } else {
                bench.remount_s
            };
        }
        o.start_s = Some(t);
        t += op.end() - op.start;
    }
    Ok(Plan::from_file(file, name)?)
}

fn plan_file_op(plan: &Plan, i: usize) -> OperationFile {
    plan.to_file().operations[i].clone()
}
