//! The JSON documents of the results, one schema each (docs/formats.md):
//! what `sinscal analyze --json`, `noise --json` / `noise.json`,
//! `design.json` / `sweep.json` and `compare.json` hold, and what the
//! Python package returns for the same calls. SI throughout; a unit is
//! named beside each quantity or in the key (`_s`, `_m_s`).

use serde::{Deserialize, Serialize};

use crate::analysis::Analysis;
use crate::calibration::file::{PriorSigma, WeakDirectionEntry};
use crate::calibration::{Linearization, ONE_PASS_ENVELOPE};
use crate::compare::{StudyResult, NOMINAL_MAX_RMS_SIGMA};
use crate::design::{Candidates, Design};
use crate::imu::{Param, UnitSpec};
use crate::noise::{self, Coefficient, NoiseReport, SensorKind, Term};
use crate::plan::Plan;

// ------------------------------------------------------------- analysis

/// The covariance analysis of a plan over a sweep of τ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisDocument {
    /// One per τ, in the order asked.
    pub runs: Vec<AnalysisRun>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisRun {
    /// The post-turn navigation time (s): the one asked, else the first
    /// operation's.
    pub tau: f64,
    pub parameters: Vec<AnalysisParameter>,
    /// The weakest directions of the posterior, weakest first.
    pub weakest: Vec<WeakDirectionEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisParameter {
    pub name: String,
    pub unit: String,
    pub prior_sigma: f64,
    pub posterior_sigma: f64,
}

impl AnalysisDocument {
    /// From the analyses of `plan` (one per τ, as
    /// [`crate::analysis::analyze_sweep`] returns them).
    pub fn new(plan: &Plan, runs: &[Analysis]) -> AnalysisDocument {
        let plan_tau = plan.operations.first().map_or(0.0, |o| o.nav_s());
        AnalysisDocument {
            runs: runs
                .iter()
                .map(|a| AnalysisRun {
                    tau: a.tau_s.unwrap_or(plan_tau),
                    parameters: a
                        .rows
                        .iter()
                        .map(|r| AnalysisParameter {
                            name: r.name.clone(),
                            unit: r.unit.to_string(),
                            prior_sigma: r.prior_sigma,
                            posterior_sigma: r.posterior_sigma,
                        })
                        .collect(),
                    weakest: WeakDirectionEntry::list(&a.weakest),
                })
                .collect(),
        }
    }
}

// ---------------------------------------------------------------- noise

/// The noise identification of a log (docs/noise.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseDocument {
    pub tool: String,
    /// The log analysed, as named to the tool.
    pub log: String,
    /// Of the intervals `adev_lo`–`adev_hi`.
    pub confidence: f64,
    /// The sample interval (s).
    pub tau0_s: f64,
    pub samples: usize,
    /// The segments analysed (one for a static log).
    pub segments: Vec<NoiseSegment>,
    /// The bench's base-vibration velocity σ whose share is kept out of
    /// the accelerometers' quantization, when known.
    pub vibration_sigma_m_s: Option<f64>,
    pub sensors: Vec<NoiseSensor>,
    pub warnings: Vec<String>,
    /// The `[noise]` table of a unit file (noise-unit.toml).
    pub unit_fragment: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseSegment {
    pub name: String,
    pub start_s: f64,
    pub end_s: f64,
    pub samples: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseSensor {
    /// gyro_x … accel_z.
    pub name: String,
    /// gyro or accel.
    pub kind: String,
    /// Of the Allan deviation: rad/s or m/s^2.
    pub unit: String,
    /// Cluster times (s).
    pub tau: Vec<f64>,
    pub adev: Vec<f64>,
    pub adev_lo: Vec<f64>,
    pub adev_hi: Vec<f64>,
    /// Equivalent degrees of freedom of each σ(τ).
    pub edf: Vec<f64>,
    /// The fit of the noise terms; None when too few τ allow one.
    pub fit: Option<NoiseFitEntry>,
    /// An accelerometer's own quantization, the bench's vibration removed
    /// (what noise-unit.toml writes), when the vibration is known.
    pub sensor_quantization: Option<SensorQuantization>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseFitEntry {
    pub terms: NoiseTerms,
    /// GLS χ² of the fit and its degrees of freedom.
    pub chi2: f64,
    pub dof: usize,
    /// The range of τ the fit used (s).
    pub tau_min_s: f64,
    pub tau_max_s: f64,
}

/// The five terms of IEEE 952, each value ± sigma in `unit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseTerms {
    pub quantization: NoiseTerm,
    pub white: NoiseTerm,
    pub bias_instability: NoiseTerm,
    pub random_walk: NoiseTerm,
    pub ramp: NoiseTerm,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseTerm {
    pub value: f64,
    pub sigma: f64,
    /// Whether the term is in the fit (else value 0 and the σ it would
    /// have with it).
    pub fitted: bool,
    pub unit: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorQuantization {
    pub value: f64,
    pub sigma: f64,
    pub unit: String,
    /// The share of the time the axis is horizontal.
    pub horizontal_share: f64,
}

fn kind_name(k: SensorKind) -> &'static str {
    match k {
        SensorKind::Gyro => "gyro",
        SensorKind::Accel => "accel",
    }
}

impl NoiseDocument {
    /// From the analysis of the log named `log`; `vibration_sigma_m_s`: the
    /// bench's vibration σ (the plan's, or given), whose share of the
    /// accelerometers' white phase noise is kept out of their quantization.
    pub fn new(r: &NoiseReport, log: &str, vibration_sigma_m_s: Option<f64>) -> NoiseDocument {
        let sensors = r
            .sensors
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let term = |c: Coefficient, t: Term| NoiseTerm {
                    value: c.value,
                    sigma: c.sigma,
                    fitted: c.fitted,
                    unit: s.kind.term_unit(t).to_string(),
                };
                let fit = s.fit.as_ref().map(|f| NoiseFitEntry {
                    terms: NoiseTerms {
                        quantization: term(f.get(Term::Quantization), Term::Quantization),
                        white: term(f.get(Term::White), Term::White),
                        bias_instability: term(f.get(Term::BiasInstability), Term::BiasInstability),
                        random_walk: term(f.get(Term::RandomWalk), Term::RandomWalk),
                        ramp: term(f.get(Term::Ramp), Term::Ramp),
                    },
                    chi2: f.chi2,
                    dof: f.dof,
                    tau_min_s: f.tau_min,
                    tau_max_s: f.tau_max,
                });
                let sensor_quantization = vibration_sigma_m_s
                    .and_then(|sv| noise::quantization_without_vibration(r, k, sv))
                    .map(|c| SensorQuantization {
                        value: c.value,
                        sigma: c.sigma,
                        unit: s.kind.term_unit(Term::Quantization).to_string(),
                        horizontal_share: noise::horizontal_fraction(r, k - 3),
                    });
                NoiseSensor {
                    name: s.name.to_string(),
                    kind: kind_name(s.kind).to_string(),
                    unit: s.kind.rate_unit().to_string(),
                    tau: s.tau.clone(),
                    adev: s.adev.clone(),
                    adev_lo: s.adev_lo.clone(),
                    adev_hi: s.adev_hi.clone(),
                    edf: s.edf.clone(),
                    fit,
                    sensor_quantization,
                }
            })
            .collect();
        NoiseDocument {
            tool: crate::TOOL.to_string(),
            log: log.to_string(),
            confidence: 0.95,
            tau0_s: r.tau0,
            samples: r.samples,
            segments: r
                .segments
                .iter()
                .map(|s| NoiseSegment {
                    name: s.name.clone(),
                    start_s: s.start,
                    end_s: s.end,
                    samples: s.samples,
                })
                .collect(),
            vibration_sigma_m_s,
            sensors,
            warnings: r.warnings.clone(),
            unit_fragment: noise::unit_fragment(r, log, vibration_sigma_m_s),
        }
    }
}

// --------------------------------------------------------------- design

/// A designed plan against the default plan (design.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignDocument {
    pub objective: String,
    pub budget_s: f64,
    pub plan_duration_s: f64,
    pub default_plan_duration_s: f64,
    /// The objective over the included parameters' σ/prior.
    pub objective_value: f64,
    pub default_objective_value: f64,
    pub operations: usize,
    /// The largest relative error of the additive (per-operation)
    /// information against the exact analysis of the plan.
    pub additivity_error: f64,
    pub parameters: Vec<DesignParameter>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignParameter {
    pub name: String,
    pub unit: String,
    pub prior_sigma: f64,
    pub posterior_sigma: f64,
    pub default_plan_sigma: f64,
    /// Whether the objective includes it.
    pub included: bool,
}

impl DesignDocument {
    pub fn new(c: &Candidates, d: &Design) -> DesignDocument {
        DesignDocument {
            objective: d.objective.name().to_string(),
            budget_s: d.budget_s,
            plan_duration_s: d.duration_s,
            default_plan_duration_s: c.default_duration_s,
            objective_value: d.objective_value,
            default_objective_value: d.default_objective_value,
            operations: d.plan.operations.len(),
            additivity_error: d.additivity_error,
            parameters: Param::BASE
                .iter()
                .map(|p| {
                    let i = p.index();
                    DesignParameter {
                        name: p.name().to_string(),
                        unit: p.unit().to_string(),
                        prior_sigma: d.analysis.rows[i].prior_sigma,
                        posterior_sigma: d.analysis.rows[i].posterior_sigma,
                        default_plan_sigma: c.default_analysis.rows[i].posterior_sigma,
                        included: d.included.contains(&i),
                    }
                })
                .collect(),
        }
    }
}

/// Accuracy against bench time over a sweep of budgets (sweep.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignSweepDocument {
    pub objective: String,
    pub default_plan_duration_s: f64,
    pub default_objective_value: Option<f64>,
    pub budgets: Vec<SweepBudget>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepBudget {
    pub budget_s: f64,
    pub plan_duration_s: f64,
    pub operations: usize,
    pub objective_value: f64,
    /// The designed plan's file, relative to the sweep's folder.
    pub plan: String,
}

impl DesignSweepDocument {
    pub fn new(c: &Candidates, designs: &[Design]) -> DesignSweepDocument {
        DesignSweepDocument {
            objective: designs
                .first()
                .map_or("worst", |d| d.objective.name())
                .to_string(),
            default_plan_duration_s: c.default_duration_s,
            default_objective_value: designs.first().map(|d| d.default_objective_value),
            budgets: designs
                .iter()
                .map(|d| SweepBudget {
                    budget_s: d.budget_s,
                    plan_duration_s: d.duration_s,
                    operations: d.plan.operations.len(),
                    objective_value: d.objective_value,
                    plan: sweep_plan_file(d.budget_s),
                })
                .collect(),
        }
    }
}

/// The folder of a budget's design in a sweep.
pub fn sweep_folder(budget_s: f64) -> String {
    format!("budget-{budget_s:.0}")
}

fn sweep_plan_file(budget_s: f64) -> String {
    format!("{}/plan.toml", sweep_folder(budget_s))
}

// -------------------------------------------------------------- compare

/// The Monte Carlo comparison of the filter with the original algorithm
/// (compare.json); relative values are fractions of the prior σ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareDocument {
    pub tool: String,
    pub plan: String,
    pub unit: String,
    /// per-run or nominal: the model the filter took.
    pub model: String,
    pub runs: usize,
    pub seed: u64,
    pub taus: Vec<f64>,
    /// τ-major, parameters in state order.
    pub rows: Vec<CompareRow>,
    pub combinations: Vec<CompareCombination>,
    pub original: OriginalSubset,
    pub nominal_check: Option<NominalCheckEntry>,
    pub prior_sigma: Vec<PriorSigma>,
    pub linearization: CompareLinearization,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub tau: f64,
    pub name: String,
    pub kf_rms_rel: f64,
    pub kf_sigma_rel: f64,
    /// None where the original does not estimate the parameter.
    pub original_rms_rel: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareCombination {
    pub tau: f64,
    pub name: String,
    pub kf_rms_rel: f64,
    pub original_rms_rel: f64,
}

/// The original algorithm's subset, chosen on the nominal run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OriginalSubset {
    pub estimated: Vec<String>,
    pub fitted: Vec<String>,
    pub aliases: Vec<String>,
    pub condition: f64,
    pub max_condition: f64,
    pub pivots: Vec<Pivot>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pivot {
    pub name: String,
    pub relative_pivot: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NominalCheckEntry {
    pub rms_sigma: f64,
    pub worst_sigma: f64,
    pub worst: String,
    pub limit_rms_sigma: f64,
}

/// Each run's filter is one pass: whether the prior lies inside the
/// envelope where one is enough.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareLinearization {
    pub passes: usize,
    pub envelope: f64,
    pub prior_ratio: f64,
    pub prior_worst: String,
    pub prior_inside: bool,
}

impl CompareDocument {
    /// From the study's result and its unit.
    pub fn new(r: &StudyResult, unit: &UnitSpec) -> CompareDocument {
        let names = |ps: &[Param]| ps.iter().map(|p| p.name().to_string()).collect();
        let s = &r.selection;
        let (prior_ratio, prior_worst) = Linearization::prior_ratio(unit);
        CompareDocument {
            tool: crate::TOOL.to_string(),
            plan: r.plan_name.clone(),
            unit: r.unit_name.clone(),
            model: r.model.name().to_string(),
            runs: r.runs,
            seed: r.seed,
            taus: r.taus.clone(),
            rows: r
                .rows
                .iter()
                .map(|w| CompareRow {
                    tau: w.tau,
                    name: w.param.name().to_string(),
                    kf_rms_rel: w.kf_rms_rel,
                    kf_sigma_rel: w.kf_sigma_rel,
                    original_rms_rel: w.original_rms_rel,
                })
                .collect(),
            combinations: r
                .combinations
                .iter()
                .map(|c| CompareCombination {
                    tau: c.tau,
                    name: c.name.clone(),
                    kf_rms_rel: c.kf_rms_rel,
                    original_rms_rel: c.original_rms_rel,
                })
                .collect(),
            original: OriginalSubset {
                estimated: names(&s.params),
                fitted: names(&s.fitted),
                aliases: s.aliases.iter().map(|a| a.describe()).collect(),
                condition: s.condition,
                max_condition: s.max_condition,
                pivots: s
                    .pivots
                    .iter()
                    .map(|(p, v)| Pivot {
                        name: p.name().to_string(),
                        relative_pivot: *v,
                    })
                    .collect(),
            },
            nominal_check: r.nominal_check.as_ref().map(|c| NominalCheckEntry {
                rms_sigma: c.rms_sigma,
                worst_sigma: c.worst_sigma,
                worst: c.worst.name().to_string(),
                limit_rms_sigma: NOMINAL_MAX_RMS_SIGMA,
            }),
            prior_sigma: Param::BASE
                .iter()
                .map(|p| PriorSigma {
                    name: p.name().to_string(),
                    unit: p.unit().to_string(),
                    sigma: r.prior_sigma[p.index()],
                })
                .collect(),
            linearization: CompareLinearization {
                passes: 1,
                envelope: ONE_PASS_ENVELOPE,
                prior_ratio,
                prior_worst: prior_worst.name().to_string(),
                prior_inside: Linearization::prior_inside(unit),
            },
        }
    }
}
