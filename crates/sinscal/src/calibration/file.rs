//! `calibration.json`: the result of a calibration as a file (see
//! docs/formats.md). One type for both algorithms: the telescopic filter
//! fills every field; the original algorithm marks the parameters it does
//! not estimate with `estimated: false` (estimate 0, σ = prior σ).
//!
//! Numbers are SI; each parameter carries its SI unit so that a file in
//! other units is refused rather than misread.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use super::check_entries::{
    ChiSquareEntry, CombinationTerm, InnovationEntry, LinearizationEntry, OperationTestEntry,
    OutlierEntry, WeakDirectionEntry, INNOVATION_SIGNIFICANCE,
};
use super::{CalibrationOptions, CalibrationResult};
use crate::file_error::FileError;
use crate::imu::{AlignmentMode, Param, ParamVector, TermSet, UnitSpec, N_MAX, N_PARAMS};
use crate::plan::Plan;

/// The `schema` field of every calibration file.
pub const CALIBRATION_SCHEMA: &str = "sinscal-calibration";
/// The version this library writes and reads.
pub const CALIBRATION_SCHEMA_VERSION: u32 = 1;

/// Which estimator produced a calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// The telescopic Kalman filter on all operations (all 27 parameters).
    #[serde(rename = "telescopic-kf")]
    Telescopic,
    /// The original per-operation short-time algorithm (a subset).
    #[serde(rename = "original")]
    Original,
}

// The names on the command line (`telescopic`, `original`); the file
// spells them as serde renames above.
named_choices!(
    Algorithm,
    "telescopic or original",
    [Telescopic => "telescopic", Original => "original"]
);

/// One parameter's line of the file (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterEstimate {
    pub name: String,
    /// SI unit, as [`Param::unit`].
    pub unit: String,
    #[serde(deserialize_with = "finite")]
    pub estimate: f64,
    #[serde(
        default,
        deserialize_with = "finite_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub sigma: Option<f64>,
    #[serde(
        default,
        deserialize_with = "finite_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub prior_sigma: Option<f64>,
    /// False for a parameter the algorithm leaves out (original algorithm).
    #[serde(default = "yes")]
    pub estimated: bool,
}

fn yes() -> bool {
    true
}

/// A finite JSON number; anything else says what it got.
fn finite<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = serde_json::Value::deserialize(d)?;
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(serde::de::Error::custom(format!(
            "expected a finite number, got {}",
            describe(&v)
        ))),
    }
}

fn finite_opt<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    finite(d).map(Some)
}

/// A JSON value as a message shows it.
fn describe(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("\"{s}\""),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

/// serde's wording in JSON terms: "missing field `x`" becomes the field
/// `x` with "missing", "invalid type: integer `3`, expected a sequence"
/// becomes "expected an array, got 3". Returns (field, message).
fn json_terms(path: &str, message: &str) -> (String, String) {
    let join = |f: &str| {
        if path == "." {
            f.to_string()
        } else {
            format!("{path}.{f}")
        }
    };
    if let Some(rest) = message.strip_prefix("missing field `") {
        let f = rest.trim_end_matches('`');
        return (join(f), "missing".into());
    }
    let field = if path == "." {
        "(top level)".to_string()
    } else {
        path.to_string()
    };
    if let Some(rest) = message.strip_prefix("invalid type: ") {
        if let Some((got, expected)) = rest.split_once(", expected ") {
            let noun = |t: &str| -> String {
                let t = t.trim();
                if t.starts_with("struct ") || t == "a map" || t == "map" {
                    "an object".into()
                } else if t == "a sequence" || t == "sequence" {
                    "an array".into()
                } else if t == "unit value" || t == "null" {
                    "null".into()
                } else if let Some(x) = t.split_once(" `") {
                    x.1.trim_end_matches('`').to_string()
                } else if let Some(x) = t.strip_prefix("string ") {
                    x.to_string()
                } else {
                    t.to_string()
                }
            };
            return (
                field,
                format!("expected {}, got {}", noun(expected), noun(got)),
            );
        }
    }
    (field, message.to_string())
}

/// The site-gravity error δg (a nuisance constant of the filter).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GravityEstimate {
    pub unit: String,
    pub estimate: f64,
    pub sigma: f64,
    pub prior_sigma: f64,
}

/// Options the calibration ran with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptionsEntry {
    pub gravity_measurement: bool,
    pub alignment: AlignmentMode,
}

/// The prior the calibration ran with (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorEntry {
    pub name: String,
    pub vrw_m_s_sqrt_s: f64,
    pub arw_rad_sqrt_s: f64,
    pub sigma: Vec<PriorSigma>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorSigma {
    pub name: String,
    pub unit: String,
    pub sigma: f64,
}

/// `calibration.json`. Only `schema`, `schema_version` and `parameters` are
/// required to read a file; the writers fill the rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFile {
    pub schema: String,
    pub schema_version: u32,
    #[serde(default)]
    pub tool: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<Algorithm>,
    pub parameters: Vec<ParameterEstimate>,
    /// Correlation of the 27 estimates (telescopic filter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site_gravity_error: Option<GravityEstimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weakest: Option<Vec<WeakDirectionEntry>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Whether the passes taken were enough for the linear model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linearization: Option<LinearizationEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub options: Option<OptionsEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<PriorEntry>,
    /// The filter's self-check: χ² tests of the normalized innovations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub innovations: Option<InnovationEntry>,
    /// Names of the estimated parameters (original algorithm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimated: Option<Vec<String>>,
    /// Path of the log the calibration was computed from.
    #[serde(default)]
    pub log: String,
    /// The timed plan, as TOML.
    #[serde(default)]
    pub plan: String,
}

/// What is wrong with a calibration file.
pub type CalibrationFileError = FileError;

fn prior_entry(unit: &UnitSpec) -> PriorEntry {
    PriorEntry {
        name: unit.name.clone(),
        vrw_m_s_sqrt_s: unit.vrw,
        arw_rad_sqrt_s: unit.arw,
        sigma: unit
            .terms
            .params()
            .iter()
            .map(|p| PriorSigma {
                name: p.name().into(),
                unit: p.unit().into(),
                sigma: unit.prior_sigma[p.index()],
            })
            .collect(),
    }
}

impl CalibrationFile {
    pub(crate) fn new(
        algorithm: Algorithm,
        parameters: Vec<ParameterEstimate>,
        plan: &Plan,
        log: &str,
    ) -> Self {
        CalibrationFile {
            schema: CALIBRATION_SCHEMA.into(),
            schema_version: CALIBRATION_SCHEMA_VERSION,
            tool: crate::TOOL.into(),
            algorithm: Some(algorithm),
            parameters,
            correlation: None,
            site_gravity_error: None,
            weakest: None,
            iterations: None,
            linearization: None,
            options: None,
            prior: None,
            innovations: None,
            estimated: None,
            log: log.into(),
            plan: plan.to_toml(),
        }
    }

    /// The file of a telescopic-filter calibration.
    pub fn from_telescopic(
        plan: &Plan,
        unit: &UnitSpec,
        opts: &CalibrationOptions,
        r: &CalibrationResult,
        log: &str,
    ) -> Self {
        let np = r.layout.n_params();
        let parameters = r
            .layout
            .terms
            .params()
            .iter()
            .map(|p| {
                let i = p.index();
                ParameterEstimate {
                    name: p.name().into(),
                    unit: p.unit().into(),
                    estimate: r.posterior.estimate[i],
                    sigma: Some(r.posterior.sigma(i)),
                    prior_sigma: Some(r.prior_sigma[i]),
                    estimated: true,
                }
            })
            .collect();
        let corr = r.posterior.correlation();
        let mut f = CalibrationFile::new(Algorithm::Telescopic, parameters, plan, log);
        f.correlation = Some(
            (0..np)
                .map(|i| (0..np).map(|j| corr[(i, j)]).collect())
                .collect(),
        );
        f.site_gravity_error = r.layout.gravity.then(|| GravityEstimate {
            unit: "m/s^2".into(),
            estimate: r.posterior.estimate[np],
            sigma: r.posterior.sigma(np),
            prior_sigma: r.prior_sigma[np],
        });
        f.weakest = Some(WeakDirectionEntry::list(&r.weakest));
        f.iterations = Some(r.iterations);
        f.linearization = Some(LinearizationEntry::new(&r.linearization));
        f.options = Some(OptionsEntry {
            gravity_measurement: opts.gravity_measurement,
            alignment: opts.alignment,
        });
        f.prior = Some(prior_entry(unit));
        f.innovations = Some(InnovationEntry::new(
            &r.innovations,
            INNOVATION_SIGNIFICANCE,
        ));
        f
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a calibration file serializes")
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        crate::io::write_atomic(path, self.to_json().as_bytes())
    }

    /// Reads and validates a calibration file; `path` names it in errors.
    pub fn read(path: &Path) -> Result<CalibrationFile, CalibrationFileError> {
        let text = crate::file_error::read_text(path)?;
        CalibrationFile::from_json_str(&text, &path.display().to_string())
    }

    /// Parses and validates calibration JSON; `name` labels errors.
    pub fn from_json_str(text: &str, name: &str) -> Result<CalibrationFile, CalibrationFileError> {
        let doc: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| FileError::syntax(name, format!("not valid JSON: {e}")))?;
        let field = |f: &str, message: String| FileError::field(name, f, message);
        if !doc.is_object() {
            // serde would read a struct from an array, by position.
            return Err(field(
                "(top level)",
                format!("expected an object, got {}", describe(&doc)),
            ));
        }
        let file: CalibrationFile = serde_path_to_error::deserialize(&doc).map_err(|e| {
            let at = e.path().to_string();
            let (f, message) = json_terms(&at, &e.into_inner().to_string());
            // Name the parameter as well as its index.
            let about = parameter_name_at(&doc, &at)
                .map(|n| format!("{n}: "))
                .unwrap_or_default();
            field(&f, format!("{about}{message}"))
        })?;
        file.validate().map_err(|(f, m)| field(&f, m))?;
        Ok(file)
    }

    /// Schema, version, and every parameter exactly once with its SI unit
    /// and finite numbers.
    fn validate(&self) -> Result<(), (String, String)> {
        if self.schema != CALIBRATION_SCHEMA {
            return Err((
                "schema".into(),
                format!("expected \"{CALIBRATION_SCHEMA}\", got \"{}\"", self.schema),
            ));
        }
        if self.schema_version != CALIBRATION_SCHEMA_VERSION {
            return Err((
                "schema_version".into(),
                format!(
                    "expected {CALIBRATION_SCHEMA_VERSION} (the version this sinscal reads), got {}",
                    self.schema_version
                ),
            ));
        }
        let mut seen: [Option<usize>; N_MAX] = [None; N_MAX];
        for (i, e) in self.parameters.iter().enumerate() {
            let at = |f: &str| format!("parameters[{i}].{f}");
            let p = Param::from_name(&e.name).ok_or_else(|| {
                (
                    at("name"),
                    format!(
                        "unknown parameter \"{}\" (expected b_ax … gamma_g_zy, or an extended term k2_x … gs_zz, as in docs/formats.md)",
                        e.name
                    ),
                )
            })?;
            if let Some(j) = seen[p.index()] {
                return Err((
                    at("name"),
                    format!(
                        "\"{}\" appears twice (also parameters[{j}]): expected each parameter once",
                        e.name
                    ),
                ));
            }
            seen[p.index()] = Some(i);
            if e.unit != p.unit() {
                return Err((
                    at("unit"),
                    format!(
                        "{}: expected \"{}\" (estimates are SI), got \"{}\"",
                        e.name,
                        p.unit(),
                        e.unit
                    ),
                ));
            }
            if !e.estimate.is_finite() {
                return Err((
                    at("estimate"),
                    format!("{}: expected a finite number", e.name),
                ));
            }
            for (f, v) in [("sigma", e.sigma), ("prior_sigma", e.prior_sigma)] {
                if let Some(x) = v {
                    if !(x.is_finite() && x >= 0.0) {
                        return Err((
                            at(f),
                            format!("{}: expected a non-negative σ, got {x}", e.name),
                        ));
                    }
                }
            }
        }
        // The term set is the smallest one holding every named parameter;
        // all of its parameters must be there.
        let present = seen.iter().rposition(Option::is_some).map_or(0, |i| i + 1);
        let terms = TermSet::ALL
            .into_iter()
            .find(|t| t.n_params() >= present)
            .unwrap_or(TermSet::Full46);
        let missing: Vec<&str> = terms
            .params()
            .iter()
            .filter(|p| seen[p.index()].is_none())
            .map(|p| p.name())
            .collect();
        if !missing.is_empty() {
            let what = if terms == TermSet::Base {
                format!("all {N_PARAMS} parameters")
            } else {
                format!(
                    "all {} parameters of the {}-parameter model, since extended terms are present",
                    terms.n_params(),
                    terms.label()
                )
            };
            return Err((
                "parameters".into(),
                format!("missing {}: expected {what}", missing.join(", ")),
            ));
        }
        Ok(())
    }

    /// The term set of the file's parameters (27, 31 or 46).
    pub fn terms(&self) -> TermSet {
        let present = self
            .parameters
            .iter()
            .filter_map(|e| Param::from_name(&e.name))
            .map(|p| p.index() + 1)
            .max()
            .unwrap_or(0);
        TermSet::ALL
            .into_iter()
            .find(|t| t.n_params() >= present)
            .unwrap_or(TermSet::Full46)
    }

    /// Every estimate (SI), in [`Param::ALL`] order; terms the file
    /// does not have are zero.
    pub fn estimates(&self) -> ParamVector {
        let mut p = ParamVector::zeros();
        for e in &self.parameters {
            if let Some(q) = Param::from_name(&e.name) {
                p[q.index()] = e.estimate;
            }
        }
        p
    }

    /// An entry by parameter.
    pub fn parameter(&self, p: Param) -> Option<&ParameterEstimate> {
        self.parameters.iter().find(|e| e.name == p.name())
    }

    /// The estimates ([`CalibrationFile::estimates`]) if none is beyond
    /// [`MAX_PLAUSIBLE_PRIOR_SIGMAS`] prior σ (the file's `prior_sigma`, else
    /// the widest preset's, `mems-46`): a gyro bias written in °/h but
    /// labelled rad/s is 200 000 σ, a scale factor of −1 is 10 000 σ. What
    /// `apply` and `export` check before they use a file; `name` is the file
    /// in the message.
    pub fn plausible_estimates(&self, name: &str) -> Result<ParamVector, ImplausibleEstimates> {
        let p = self.estimates();
        // With every extended term, so that none of them has a zero σ.
        let wide = UnitSpec::preset("mems-46").expect("built-in preset");
        let bad: Vec<String> = Param::ALL
            .iter()
            .filter_map(|q| {
                let i = q.index();
                let own = self
                    .parameter(*q)
                    .and_then(|e| e.prior_sigma)
                    .filter(|s| *s > 0.0);
                let (sigma, whose) = match own {
                    Some(s) => (s, "prior σ"),
                    None => (wide.prior_sigma[i], "mems prior σ"),
                };
                let ratio = p[i].abs() / sigma;
                (ratio > MAX_PLAUSIBLE_PRIOR_SIGMAS).then(|| {
                    format!(
                        "{} = {:e} {} is {ratio:.0} times its {whose} of {:e}",
                        q.name(),
                        p[i],
                        q.unit(),
                        sigma
                    )
                })
            })
            .collect();
        if bad.is_empty() {
            Ok(p)
        } else {
            Err(ImplausibleEstimates {
                file: name.to_string(),
                estimates: Box::new(p),
                reasons: bad,
            })
        }
    }
}

/// How many prior σ an estimate may be from zero before `apply` and
/// `export` refuse the file.
pub const MAX_PLAUSIBLE_PRIOR_SIGMAS: f64 = 10.0;

/// A calibration file with estimates no calibration of a working unit gives
/// ([`CalibrationFile::plausible_estimates`]).
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "{file}: {} estimate(s) beyond {MAX_PLAUSIBLE_PRIOR_SIGMAS} prior σ, which no calibration of a working unit gives (a wrong unit, or a failed calibration): {}",
    reasons.len(),
    reasons.join("; ")
)]
pub struct ImplausibleEstimates {
    pub file: String,
    /// The estimates, for a caller that uses them anyway (`--force`).
    pub estimates: Box<ParamVector>,
    /// One line per estimate beyond the bound.
    pub reasons: Vec<String>,
}

/// The parameter name of an error path `parameters[i]…`, if it has one.
fn parameter_name_at(doc: &serde_json::Value, path: &str) -> Option<String> {
    let rest = path.strip_prefix("parameters[")?;
    let i: usize = rest[..rest.find(']')?].parse().ok()?;
    Some(doc["parameters"][i]["name"].as_str()?.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimal() -> serde_json::Value {
        serde_json::json!({
            "schema": CALIBRATION_SCHEMA,
            "schema_version": CALIBRATION_SCHEMA_VERSION,
            "parameters": Param::BASE.iter().enumerate().map(|(i, p)| serde_json::json!({
                "name": p.name(), "unit": p.unit(), "estimate": i as f64 * 1e-6,
            })).collect::<Vec<_>>(),
        })
    }

    #[test]
    fn a_minimal_file_reads_and_a_written_file_reads_back_equal() {
        let f = CalibrationFile::from_json_str(&minimal().to_string(), "m.json").unwrap();
        assert_eq!(f.estimates()[Param::BGx.index()], 15.0 * 1e-6);
        assert!(f.parameters.iter().all(|p| p.estimated));
        let back = CalibrationFile::from_json_str(&f.to_json(), "b.json").unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn a_type_error_names_the_parameter_and_the_field() {
        let mut v = minimal();
        v["parameters"][3]["estimate"] = "1e-4".into();
        let e = CalibrationFile::from_json_str(&v.to_string(), "c.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.json") && e.contains("parameters[3].estimate") && e.contains("s_ax"),
            "{e}"
        );
    }
}
