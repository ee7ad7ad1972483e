//! Experiment design: the plan that determines the parameters best within a
//! bench-time budget, on a bench described by a [`BenchFile`] (TOML).
//!
//! Method (docs/design.md): in the linear error model each operation k has
//! its own navigation errors x_k, seeded from the constants c through the
//! alignment links (x_k(0) = L_k c + independent alignment noise), and its
//! own measurement and process noise. Given c the operations' data are
//! independent, so the Fisher information about c (the 27 parameters and
//! δg, in prior-scaled coordinates) adds across operations:
//! P⁻¹ = I + Σ_k J_k, with J_k = P_k⁻¹ − I from the covariance analysis of a
//! one-operation plan. This is exact for the linear Gaussian model the
//! analysis uses (the order of the operations does not matter); the real
//! chain departs from it only by nonlinearity. The designer scores
//! candidate operations (mounting, tilt, turn axis and angle, alignment and
//! rest durations) by their J_k, selects a set by cost-weighted greedy
//! steps and best-improvement exchanges (from the greedy start and from
//! seeded random starts), orders it by mounting, and confirms the result by
//! the exact telescopic analysis of the whole plan.
//!
//! Turns are about bench axes fixed in ENU; the plan format has no turns
//! about the unit's body axes, so a bench that lists body axes is refused.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::analysis::{analyze, Analysis, NominalModel};
use crate::bench::TurnProfile;
use crate::calibration::{CalibrationError, CalibrationOptions};
use crate::file_error::FileError;
use crate::imu::{Group, Param, UnitSpec, N_PARAMS};
use crate::plan::{
    parse_axis, parse_orientation, parse_tilts, BenchFile as PlanBenchFile, DefaultsFile,
    OperationFile, Plan, PlanError, PlanFile, SiteFile, TurnFile,
};

/// Alignment durations tried per geometry (geometric grid from min to max).
const ALIGN_GRID: usize = 3;
/// Rest durations tried per geometry (geometric grid from min to max).
const REST_GRID: usize = 5;
/// Exponent of the smooth maximum used to rank greedy steps for `worst`.
const SOFTMAX_POWER: i32 = 8;
/// A parameter whose variance keeps more than this fraction of its prior
/// in the null space of all candidates' information is undeterminable.
const NULL_FRACTION: f64 = 1e-3;

/// What is wrong with a bench file or a design request.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The bench file: unreadable, not TOML, or a wrong field.
    #[error(transparent)]
    Bench(#[from] FileError),
    #[error("budget {budget_s} s is not positive and finite")]
    BadBudget { budget_s: f64 },
    #[error("budget {budget_s:.0} s is too small for any operation: the shortest candidate takes {cheapest_s:.0} s")]
    BudgetTooSmall { budget_s: f64, cheapest_s: f64 },
    #[error("no plan on this bench can determine {}: {} of their prior variance lies in directions no operation excites", .names.join(", "), .fractions.iter().map(|f| format!("{:.1}%", 100.0 * f)).collect::<Vec<_>>().join(", "))]
    Undeterminable {
        names: Vec<String>,
        fractions: Vec<f64>,
    },
    #[error("every parameter is excluded: nothing to design for")]
    NothingToDesign,
    #[error("unknown parameter group '{name}': expected one of b_a, s_a, gamma_a, rho, b_g, s_g, gamma_g")]
    UnknownGroup { name: String },
    #[error("unknown objective '{name}': expected worst, d-optimal or weighted")]
    UnknownObjective { name: String },
    #[error("unit '{unit}' has {n} parameters: plan design scores the 27-parameter model only")]
    ExtendedTerms { unit: String, n: usize },
    #[error("analysis: {0}")]
    Analysis(#[from] CalibrationError),
    #[error("building a plan: {0}")]
    Plan(PlanError),
}

// ---------------------------------------------------------------- file form

/// The bench description as written in TOML; every section defaults to
/// today's bench (the one the default plan assumes).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub site: SiteFile,
    #[serde(default)]
    pub log: LogFile,
    #[serde(default)]
    pub axes: AxesFile,
    #[serde(default)]
    pub mounting: MountingFile,
    #[serde(default)]
    pub timing: TimingFile,
}

/// Recording: as the plan's `[bench]` section without the gap.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LogFile {
    pub sample_rate_hz: f64,
    pub output_rate_hz: f64,
    pub vibration_sigma_m_s: f64,
}

impl Default for LogFile {
    fn default() -> Self {
        LogFile {
            sample_rate_hz: 400.0,
            output_rate_hz: 10.0,
            vibration_sigma_m_s: 1e-4,
        }
    }
}

/// Which axes turn and how fast.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AxesFile {
    /// Bench axes fixed in ENU that can turn: any of `E`, `N`, `U`.
    pub bench: Vec<String>,
    /// Unit body axes that can turn (`x`, `y`, `z`); not expressible in the
    /// plan format, so it must stay empty.
    #[serde(default)]
    pub body: Vec<String>,
    pub max_rate_deg_s: f64,
    pub max_accel_deg_s2: f64,
    /// Turn angles the designer may use (deg, non-zero, |angle| ≤ 360).
    pub angles_deg: Vec<f64>,
}

impl Default for AxesFile {
    fn default() -> Self {
        AxesFile {
            bench: vec!["U".into(), "E".into(), "N".into()],
            body: Vec::new(),
            max_rate_deg_s: 30.0,
            max_accel_deg_s2: 100.0,
            angles_deg: vec![90.0, 135.0, 180.0],
        }
    }
}

/// Which mountings exist.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MountingFile {
    /// Unit axes that can point up: `+x`, `-x`, `+y`, `-y`, `+z`, `-z`.
    pub up: Vec<String>,
    /// Nav axes a tilt may be about (`E`, `N`); empty: no tilts.
    pub tilt_axes: Vec<String>,
    /// Largest tilt (deg, < 90) and the step of the allowed tilts (deg).
    pub tilt_max_deg: f64,
    pub tilt_step_deg: f64,
}

impl Default for MountingFile {
    fn default() -> Self {
        MountingFile {
            up: vec!["+z".into(), "+x".into(), "+y".into()],
            tilt_axes: vec!["E".into(), "N".into()],
            tilt_max_deg: 45.0,
            tilt_step_deg: 45.0,
        }
    }
}

/// Durations (s).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimingFile {
    /// Between operations on the same mounting (the bench turns back).
    pub gap_s: f64,
    /// Between operations when the unit is remounted (by hand).
    pub remount_s: f64,
    pub align_min_s: f64,
    pub align_max_s: f64,
    pub rest_min_s: f64,
    pub rest_max_s: f64,
}

impl Default for TimingFile {
    fn default() -> Self {
        TimingFile {
            gap_s: 60.0,
            remount_s: 60.0,
            align_min_s: 60.0,
            align_max_s: 600.0,
            rest_min_s: 30.0,
            rest_max_s: 600.0,
        }
    }
}

// ---------------------------------------------------------- validated form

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
    fn plan_file(&self, operations: Vec<OperationFile>, name: &str) -> Option<PlanFile> {
        Some(PlanFile {
            name: Some(name.to_string()),
            reference_on_axes: None,
            site: self.site.clone(),
            bench: PlanBenchFile {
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

// ---------------------------------------------------------------- candidates

/// One candidate operation with its information about the constants.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub mounting: usize,
    pub axis: String,
    /// Turn angle (rad).
    pub angle: f64,
    pub align_s: f64,
    pub rest_s: f64,
    /// Alignment + turn + rest (s).
    pub duration_s: f64,
    /// Fisher information about the constants in prior-scaled coordinates.
    pub info: DMatrix<f64>,
}

/// What the objective measures, over the included parameters, in σ/prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The largest σ/prior.
    Worst,
    /// The geometric mean of the marginal posterior's principal σ/prior
    /// (det of the included parameters' covariance, prior-scaled).
    DOptimal,
    /// The RMS of σ/prior (A-optimal with weights 1/prior²).
    Weighted,
}

impl Objective {
    pub fn parse(name: &str) -> Result<Objective, DesignError> {
        match name {
            "worst" => Ok(Objective::Worst),
            "d-optimal" => Ok(Objective::DOptimal),
            "weighted" => Ok(Objective::Weighted),
            _ => Err(DesignError::UnknownObjective { name: name.into() }),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Objective::Worst => "worst",
            Objective::DOptimal => "d-optimal",
            Objective::Weighted => "weighted",
        }
    }
}

/// A parameter group by its key (`s_a`, `b_g`, …).
pub fn parse_group(name: &str) -> Result<Group, DesignError> {
    Group::ALL
        .iter()
        .copied()
        .find(|g| g.key() == name)
        .ok_or_else(|| DesignError::UnknownGroup { name: name.into() })
}

/// Progress of the slow stages, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Candidates,
    Search,
}

#[derive(Debug, Clone)]
pub struct DesignOptions {
    pub objective: Objective,
    pub exclude: Vec<Group>,
    pub seed: u64,
    pub calibration: CalibrationOptions,
    /// When set, no included parameter may end above this factor times
    /// its σ in the default plan (a constraint the search meets first).
    pub cap_vs_default: Option<f64>,
    /// Seeded random starts of the exchange besides the greedy one.
    pub restarts: usize,
}

/// Everything that does not depend on the budget: the candidates and the
/// default plan's analysis on this bench.
#[derive(Debug, Clone)]
pub struct Candidates {
    pub bench: Bench,
    pub unit: UnitSpec,
    pub calibration: CalibrationOptions,
    pub candidates: Vec<Candidate>,
    /// The default plan re-timed on this bench, and its analysis.
    pub default_plan: Plan,
    pub default_duration_s: f64,
    pub default_analysis: Analysis,
    /// Prior σ of the constants (SI, δg last).
    pub prior_sigma: Vec<f64>,
}

fn mounting_key(o: &OperationFile) -> (String, Option<String>) {
    (o.orientation.clone(), o.tilt.clone())
}

/// The plan with its alignment start times set by the bench's gap and
/// remount times (written only when they differ).
fn timed_on_bench(bench: &Bench, file: PlanFile, name: &str) -> Result<Plan, DesignError> {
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

/// Symmetric inverse by Cholesky; None when not positive definite.
fn spd_inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut inv = m.clone().cholesky()?.inverse();
    symmetrize(&mut inv);
    Some(inv)
}

fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// Scaled covariance D⁻¹PD⁻¹ of an analysis posterior.
fn scaled(p: &DMatrix<f64>, sigma: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| {
        p[(i, j)] / (sigma[i] * sigma[j])
    })
}

fn op_file(bench: &Bench, c: &Candidate, name: String) -> OperationFile {
    let m = &bench.mountings[c.mounting];
    OperationFile {
        name: Some(name),
        orientation: m.orientation.clone(),
        attitude: None,
        tilt: m.tilt.clone(),
        align_s: Some(c.align_s),
        pre_s: None,
        turn: Some(TurnFile {
            axis: c.axis.clone().into(),
            frame: None,
            angle_deg: round_deg(c.angle.to_degrees()),
            profile: None,
            rate_deg_s: None,
            accel_deg_s2: None,
            duration_s: None,
        }),
        nav_s: Some(c.rest_s),
        steps: None,
        start_s: None,
    }
}

fn round_deg(d: f64) -> f64 {
    (d * 1e9).round() / 1e9
}

fn op_name(bench: &Bench, c: &Candidate) -> String {
    let m = &bench.mountings[c.mounting];
    let tilt = m
        .tilt
        .as_ref()
        .map(|t| format!(" tilted {t}"))
        .unwrap_or_default();
    format!(
        "{}-up{tilt}, {} about {}, align {} s, rest {} s",
        m.up.trim_start_matches('+'),
        round_deg(c.angle.to_degrees()),
        c.axis,
        c.align_s,
        c.rest_s
    )
}

impl Candidates {
    /// Scores every candidate operation of `bench` by a one-operation
    /// covariance analysis (in parallel; the order of the result is the
    /// candidates' order whatever the thread count).
    pub fn prepare(
        bench: &Bench,
        unit: &UnitSpec,
        calibration: &CalibrationOptions,
        progress: &(dyn Fn(Stage, usize, usize) + Sync),
    ) -> Result<Candidates, DesignError> {
        if unit.terms != crate::imu::TermSet::Base {
            return Err(DesignError::ExtendedTerms {
                unit: unit.name.clone(),
                n: unit.terms.n_params(),
            });
        }
        let mut geometries = Vec::new();
        for m in 0..bench.mountings.len() {
            for axis in &bench.turn_axes {
                parse_axis(axis).map_err(|e| FileError::field(&bench.name, "axes.bench", e))?;
                for &angle in &bench.angles {
                    for &align_s in &bench.align_s {
                        geometries.push((m, axis.clone(), angle, align_s));
                    }
                }
            }
        }
        let total = geometries.len();
        let done = AtomicUsize::new(0);
        let default_file = {
            let mut f = Plan::default_plan().to_file();
            let b = bench.plan_file(Vec::new(), "").expect("plan file");
            f.site = b.site;
            f.bench = b.bench;
            f
        };
        let default_plan = timed_on_bench(bench, default_file, "default-14 on this bench")?;
        let default_analysis = analyze(&default_plan, unit, calibration, None)?;
        let default_duration_s = default_plan.end();
        let sets: Vec<Vec<Candidate>> = geometries
            .par_iter()
            .map(|(m, axis, angle, align_s)| {
                let profile = TurnProfile::new(*angle, bench.max_rate, bench.max_accel, None)
                    .map_err(|e| FileError::field(&bench.name, "axes", e.to_string()))?;
                let mut c = Candidate {
                    mounting: *m,
                    axis: axis.clone(),
                    angle: *angle,
                    align_s: *align_s,
                    rest_s: *bench.rest_s.last().unwrap_or(&60.0),
                    duration_s: 0.0,
                    info: DMatrix::zeros(0, 0),
                };
                let name = op_name(bench, &c);
                let file = bench
                    .plan_file(vec![op_file(bench, &c, name.clone())], &name)
                    .expect("plan file");
                let plan = Plan::from_file(file, &name)?;
                let nominal = NominalModel::build(&plan, unit, calibration)?;
                let nc = nominal.setup().layout.n_const();
                let sigma = nominal.setup().scaling.const_sigma[..nc].to_vec();
                let mut out = Vec::with_capacity(bench.rest_s.len());
                for &rest in &bench.rest_s {
                    let post = nominal.posterior(Some(rest))?;
                    let ps = scaled(&post.covariance, &sigma);
                    let mut info = spd_inverse(&ps).ok_or(DesignError::Analysis(
                        CalibrationError::BadPlan(format!(
                            "{name}: posterior covariance not positive definite"
                        )),
                    ))?;
                    for i in 0..nc {
                        info[(i, i)] -= 1.0;
                    }
                    c.rest_s = rest;
                    c.duration_s = align_s + profile.duration() + rest;
                    c.info = info;
                    out.push(c.clone());
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Stage::Candidates, d, total);
                Ok(out)
            })
            .collect::<Result<_, DesignError>>()?;
        let nc = default_analysis.posterior.covariance.nrows();
        Ok(Candidates {
            bench: bench.clone(),
            unit: unit.clone(),
            calibration: *calibration,
            candidates: sets.into_iter().flatten().collect(),
            default_plan,
            default_duration_s,
            prior_sigma: (0..nc)
                .map(|i| {
                    if i < N_PARAMS {
                        unit.prior_sigma[i]
                    } else {
                        default_analysis.rows[i].prior_sigma
                    }
                })
                .collect(),
            default_analysis,
        })
    }

    /// Included parameters (indices into the constants): the 27 minus the
    /// excluded groups; δg never counts.
    pub fn included(&self, exclude: &[Group]) -> Vec<usize> {
        Param::ALL
            .iter()
            .filter(|p| !exclude.contains(&p.group()))
            .map(|p| p.index())
            .collect()
    }

    /// Parameters (of `included`) that no plan on this bench can determine:
    /// a share above `NULL_FRACTION` (1e-3) of their prior variance lies in the
    /// null space of the summed information of all candidates, which no
    /// repetition reduces.
    pub fn undeterminable(&self, included: &[usize]) -> Vec<(usize, f64)> {
        let n = self.prior_sigma.len();
        let mut sum = DMatrix::zeros(n, n);
        for c in &self.candidates {
            sum += &c.info;
        }
        let eig = sum.symmetric_eigen();
        let max = eig.eigenvalues.iter().fold(0.0_f64, |a, &b| a.max(b));
        let null: Vec<usize> = (0..n)
            .filter(|&k| eig.eigenvalues[k] <= 1e-9 * max)
            .collect();
        included
            .iter()
            .filter_map(|&i| {
                let q: f64 = null.iter().map(|&k| eig.eigenvectors[(i, k)].powi(2)).sum();
                (q > NULL_FRACTION).then_some((i, q))
            })
            .collect()
    }
}

/// Objective value (violation, primary, smooth surrogate) of an
/// information matrix; `cap` holds the largest allowed σ/prior per
/// included parameter (infinite: none). The violation Σ max(0, σ/cap − 1)
/// is zero when every cap holds.
fn evaluate(
    m: &DMatrix<f64>,
    included: &[usize],
    cap: &[f64],
    objective: Objective,
) -> Option<(f64, f64, f64)> {
    let p = spd_inverse(m)?;
    let r: Vec<f64> = included.iter().map(|&i| p[(i, i)].max(0.0)).collect();
    let violation: f64 = r
        .iter()
        .zip(cap)
        .map(|(&v, &c)| (v.sqrt() / c - 1.0).max(0.0))
        .sum();
    let (primary, surrogate) = match objective {
        Objective::Worst => {
            let worst = r.iter().fold(0.0_f64, |a, &b| a.max(b));
            let soft = r
                .iter()
                .map(|&v| (v / worst).powi(SOFTMAX_POWER))
                .sum::<f64>()
                .powf(1.0 / SOFTMAX_POWER as f64)
                * worst;
            (worst.sqrt(), soft.sqrt())
        }
        Objective::Weighted => {
            let rms = (r.iter().sum::<f64>() / r.len() as f64).sqrt();
            (rms, rms)
        }
        Objective::DOptimal => {
            let k = included.len();
            let sub = DMatrix::from_fn(k, k, |a, b| p[(included[a], included[b])]);
            let chol = sub.cholesky()?;
            let logdet: f64 = (0..k).map(|i| chol.l()[(i, i)].ln()).sum::<f64>() * 2.0;
            let g = (logdet / (2.0 * k as f64)).exp();
            (g, g)
        }
    };
    Some((violation, primary, surrogate))
}

/// Lexicographic: smaller violation, then smaller primary, then smaller
/// surrogate, each with a relative tolerance against round-off.
fn better(a: (f64, f64, f64), b: (f64, f64, f64)) -> bool {
    if a.0 < b.0 - 1e-9 {
        return true;
    }
    if a.0 > b.0 + 1e-9 {
        return false;
    }
    a.1 < b.1 * (1.0 - 1e-9) || (a.1 <= b.1 * (1.0 + 1e-12) && a.2 < b.2 * (1.0 - 1e-9))
}

/// What a greedy step decreases: the surrogate inflated by the violation.
fn greedy_value(v: (f64, f64, f64)) -> f64 {
    v.2 * (1.0 + v.0)
}

/// A designed plan and how it compares with the default one.
#[derive(Debug, Clone)]
pub struct Design {
    pub objective: Objective,
    pub budget_s: f64,
    pub plan: Plan,
    pub duration_s: f64,
    /// The exact telescopic analysis of the designed plan.
    pub analysis: Analysis,
    /// σ of the constants (SI) predicted by the information sum.
    pub additive_sigma: Vec<f64>,
    /// Indices of the parameters the objective covers.
    pub included: Vec<usize>,
    /// The chosen candidates (indices into [`Candidates::candidates`]).
    pub selection: Vec<usize>,
    /// Included parameters above the cap relative to the default plan
    /// (exact analysis); empty when the cap holds or there is none.
    pub above_cap: Vec<String>,
    /// Largest |σ_additive − σ_exact| / σ_exact over the constants: how far
    /// the information sum is from the exact telescopic analysis.
    pub additivity_error: f64,
    /// Objective (σ/prior) of the design and of the default plan, from the
    /// exact analyses.
    pub objective_value: f64,
    pub default_objective_value: f64,
}

struct Search<'a> {
    c: &'a Candidates,
    included: &'a [usize],
    cap: Vec<f64>,
    objective: Objective,
    budget_s: f64,
}

impl Search<'_> {
    /// Duration of a selection once ordered by mounting.
    fn duration(&self, sel: &[usize]) -> f64 {
        let mut ops: Vec<(usize, f64)> = sel
            .iter()
            .map(|&i| {
                let c = &self.c.candidates[i];
                (c.mounting, c.duration_s)
            })
            .collect();
        ops.sort_by_key(|o| o.0);
        self.c.bench.duration(&ops)
    }
    fn info(&self, sel: &[usize]) -> DMatrix<f64> {
        let n = self.c.prior_sigma.len();
        let mut m = DMatrix::identity(n, n);
        for &i in sel {
            m += &self.c.candidates[i].info;
        }
        m
    }
    fn score(&self, sel: &[usize]) -> (f64, f64, f64) {
        evaluate(&self.info(sel), self.included, &self.cap, self.objective).unwrap_or((
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ))
    }
    fn fits(&self, sel: &[usize]) -> bool {
        self.duration(sel) <= self.budget_s * (1.0 + 1e-12)
    }

    /// Cost-weighted greedy: add the candidate with the largest decrease of
    /// the surrogate per second of bench time it adds, while one fits.
    fn greedy(&self, mut sel: Vec<usize>) -> Vec<usize> {
        loop {
            let base = greedy_value(self.score(&sel));
            let t0 = if sel.is_empty() {
                0.0
            } else {
                self.duration(&sel)
            };
            let best = (0..self.c.candidates.len())
                .into_par_iter()
                .filter_map(|i| {
                    let mut s = sel.clone();
                    s.push(i);
                    if !self.fits(&s) {
                        return None;
                    }
                    let gain =
                        (base - greedy_value(self.score(&s))) / (self.duration(&s) - t0).max(1e-9);
                    (gain > 0.0).then_some((i, gain))
                })
                .reduce_with(|a, b| {
                    if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
                        b
                    } else {
                        a
                    }
                });
            match best {
                Some((i, _)) => sel.push(i),
                None => return sel,
            }
        }
    }

    /// Best-improvement exchange: add, or replace one operation by one
    /// candidate, while that improves the objective. Ends in a selection
    /// no single addition or swap improves.
    fn exchange(&self, mut sel: Vec<usize>) -> Vec<usize> {
        let nc = self.c.candidates.len();
        for _ in 0..200 {
            let base = self.score(&sel);
            // Moves: (slot to replace or usize::MAX to add, candidate).
            let moves: Vec<(usize, usize)> = (0..=sel.len())
                .flat_map(|slot| (0..nc).map(move |c| (slot, c)))
                .collect();
            let best = moves
                .par_iter()
                .filter_map(|&(slot, c)| {
                    let mut s = sel.clone();
                    if slot == s.len() {
                        s.push(c);
                    } else if s[slot] == c {
                        return None;
                    } else {
                        s[slot] = c;
                    }
                    if !self.fits(&s) {
                        return None;
                    }
                    let v = self.score(&s);
                    better(v, base).then_some((slot, c, v))
                })
                // A total order (value, then move), so the result does not
                // depend on how rayon splits the reduction.
                .reduce_with(|a, b| {
                    let ka = (a.2 .0, a.2 .1, a.2 .2, a.0, a.1);
                    let kb = (b.2 .0, b.2 .1, b.2 .2, b.0, b.1);
                    if kb.partial_cmp(&ka) == Some(std::cmp::Ordering::Less) {
                        b
                    } else {
                        a
                    }
                });
            match best {
                Some((slot, c, _)) if slot == sel.len() => sel.push(c),
                Some((slot, c, _)) => sel[slot] = c,
                None => break,
            }
        }
        sel
    }

    /// A random feasible selection: candidates in seeded random order,
    /// each kept while it fits.
    fn random_start(&self, rng: &mut ChaCha8Rng) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.c.candidates.len()).collect();
        order.shuffle(rng);
        let mut sel = Vec::new();
        for i in order {
            sel.push(i);
            if !self.fits(&sel) {
                sel.pop();
            }
            if rng.gen_bool(0.05) {
                break;
            }
        }
        sel
    }
}

/// Designs the plan for one budget (s).
pub fn design(
    c: &Candidates,
    budget_s: f64,
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<Design, DesignError> {
    design_from(c, budget_s, opts, progress, None)
}

/// Designs for several budgets, in increasing order of budget; each
/// search also starts from the previous budget's selection, which still
/// fits, so the objective cannot get worse with more time.
pub fn design_sweep(
    c: &Candidates,
    budgets_s: &[f64],
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<Vec<Design>, DesignError> {
    let mut budgets = budgets_s.to_vec();
    budgets.sort_by(f64::total_cmp);
    let mut out: Vec<Design> = Vec::new();
    for b in budgets {
        let prev = out.last().map(|d| d.selection.clone());
        out.push(design_from(c, b, opts, progress, prev.as_deref())?);
    }
    Ok(out)
}

fn design_from(
    c: &Candidates,
    budget_s: f64,
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
    warm: Option<&[usize]>,
) -> Result<Design, DesignError> {
    if !(budget_s.is_finite() && budget_s > 0.0) {
        return Err(DesignError::BadBudget { budget_s });
    }
    let included = c.included(&opts.exclude);
    if included.is_empty() {
        return Err(DesignError::NothingToDesign);
    }
    let bad = c.undeterminable(&included);
    if !bad.is_empty() {
        return Err(DesignError::Undeterminable {
            names: bad
                .iter()
                .map(|&(i, _)| Param::ALL[i].name().into())
                .collect(),
            fractions: bad.iter().map(|&(_, q)| q).collect(),
        });
    }
    let cheapest_s = c
        .candidates
        .iter()
        .map(|k| k.duration_s)
        .fold(f64::INFINITY, f64::min);
    if cheapest_s > budget_s {
        return Err(DesignError::BudgetTooSmall {
            budget_s,
            cheapest_s,
        });
    }
    let cap = included
        .iter()
        .map(|&i| match opts.cap_vs_default {
            Some(f) => f * c.default_analysis.rows[i].ratio(),
            None => f64::INFINITY,
        })
        .collect();
    let search = Search {
        c,
        included: &included,
        cap,
        objective: opts.objective,
        budget_s,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let starts = opts.restarts + 1;
    progress(Stage::Search, 0, starts);
    let mut best = search.exchange(search.greedy(Vec::new()));
    progress(Stage::Search, 1, starts);
    for k in 0..opts.restarts {
        let start = search.random_start(&mut rng);
        let sel = search.exchange(search.greedy(start));
        if better(search.score(&sel), search.score(&best)) {
            best = sel;
        }
        progress(Stage::Search, k + 2, starts);
    }
    if let Some(w) = warm.filter(|w| search.fits(w)) {
        let sel = search.exchange(search.greedy(w.to_vec()));
        if better(search.score(&sel), search.score(&best)) {
            best = sel;
        }
    }
    // Order: by mounting (one remount per mounting), then candidate order.
    best.sort_by_key(|&i| (c.candidates[i].mounting, i));
    let ops: Vec<OperationFile> = best
        .iter()
        .map(|&i| {
            let k = &c.candidates[i];
            op_file(&c.bench, k, op_name(&c.bench, k))
        })
        .collect();
    let name = format!("designed-{}-{:.0}s", opts.objective.name(), budget_s);
    let file = c.bench.plan_file(ops, &name).expect("plan file");
    let plan = timed_on_bench(&c.bench, file, &name)?;
    let analysis = analyze(&plan, &c.unit, &c.calibration, None)?;
    let p_add = spd_inverse(&search.info(&best)).ok_or(DesignError::Analysis(
        CalibrationError::BadPlan("information matrix not positive definite".into()),
    ))?;
    let additive_sigma: Vec<f64> = (0..p_add.nrows())
        .map(|i| p_add[(i, i)].max(0.0).sqrt() * c.prior_sigma[i])
        .collect();
    let additivity_error = additive_sigma
        .iter()
        .zip(&analysis.rows)
        .map(|(a, r)| (a - r.posterior_sigma).abs() / r.posterior_sigma)
        .fold(0.0, f64::max);
    let exact = |a: &Analysis| {
        let s = scaled(&a.posterior.covariance, &c.prior_sigma);
        let none = vec![f64::INFINITY; included.len()];
        spd_inverse(&s)
            .and_then(|m| evaluate(&m, &included, &none, opts.objective))
            .map_or(f64::INFINITY, |v| v.1)
    };
    let above_cap = match opts.cap_vs_default {
        Some(f) => included
            .iter()
            .filter(|&&i| {
                analysis.rows[i].posterior_sigma
                    > f * c.default_analysis.rows[i].posterior_sigma * (1.0 + 1e-9)
            })
            .map(|&i| analysis.rows[i].name.clone())
            .collect(),
        None => Vec::new(),
    };
    Ok(Design {
        above_cap,
        objective: opts.objective,
        budget_s,
        duration_s: plan.end(),
        objective_value: exact(&analysis),
        default_objective_value: exact(&c.default_analysis),
        plan,
        analysis,
        additive_sigma,
        included,
        additivity_error,
        selection: best,
    })
}

impl Design {
    /// design.json: objective, budget, duration and per-parameter σ (SI).
    pub fn to_json(&self, c: &Candidates) -> serde_json::Value {
        let params: Vec<_> = Param::ALL
            .iter()
            .map(|p| {
                let i = p.index();
                serde_json::json!({
                    "name": p.name(),
                    "unit": p.unit(),
                    "prior_sigma": self.analysis.rows[i].prior_sigma,
                    "posterior_sigma": self.analysis.rows[i].posterior_sigma,
                    "default_plan_sigma": c.default_analysis.rows[i].posterior_sigma,
                    "included": self.included.contains(&i),
                })
            })
            .collect();
        serde_json::json!({
            "objective": self.objective.name(),
            "budget_s": self.budget_s,
            "plan_duration_s": self.duration_s,
            "default_plan_duration_s": c.default_duration_s,
            "objective_value": self.objective_value,
            "default_objective_value": self.default_objective_value,
            "operations": self.plan.operations.len(),
            "additivity_error": self.additivity_error,
            "parameters": params,
        })
    }
}
