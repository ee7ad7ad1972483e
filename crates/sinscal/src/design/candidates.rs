//! The candidate operations of a bench, each scored by a one-operation
//! covariance analysis, and what they can determine together.

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::bench::{timed_on_bench, Bench};
use super::error::DesignError;
use super::options::Stage;
use super::score::{scaled, spd_inverse};
use crate::analysis::{analyze, Analysis, NominalModel};
use crate::calibration::{CalibrationError, CalibrationOptions};
use crate::file_error::FileError;
use crate::filter::kalman::symmetric_eigen;
use crate::imu::{Group, Param, UnitSpec, N_PARAMS};
use crate::motion::TurnProfile;
use crate::plan::{parse_axis, OperationFile, Plan, TurnFile};

/// A parameter whose variance keeps more than this fraction of its prior
/// in the null space of all candidates' information is undeterminable.
const NULL_FRACTION: f64 = 1e-3;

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

pub(super) fn op_file(bench: &Bench, c: &Candidate, name: String) -> OperationFile {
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

pub(super) fn op_name(bench: &Bench, c: &Candidate) -> String {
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
        Param::BASE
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
        let (values, vectors) = symmetric_eigen(&sum);
        let max = values.iter().fold(0.0_f64, |a, &b| a.max(b));
        let null: Vec<usize> = (0..n).filter(|&k| values[k] <= 1e-9 * max).collect();
        included
            .iter()
            .filter_map(|&i| {
                let q: f64 = null.iter().map(|&k| vectors[(i, k)].powi(2)).sum();
                (q > NULL_FRACTION).then_some((i, q))
            })
            .collect()
    }
}
