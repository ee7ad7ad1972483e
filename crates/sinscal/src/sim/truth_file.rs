//! `truth.json`: the hidden truth of a simulated run (see docs/formats.md),
//! what a calibration is checked against. SI throughout.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::Truth;
use crate::imu::{Param, ParamVector, UnitSpec};

/// The `schema` field of every truth file.
pub const TRUTH_SCHEMA: &str = "sinscal-truth";
/// The version this library writes and reads.
pub const TRUTH_SCHEMA_VERSION: u32 = 1;

/// One true parameter value (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrueValue {
    pub name: String,
    pub unit: String,
    pub value: f64,
}

/// The true site-gravity error (true gravity minus the plan's value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityTruth {
    pub unit: String,
    pub value: f64,
}

/// `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthFile {
    pub schema: String,
    pub schema_version: u32,
    pub tool: String,
    /// The unit's name (preset or unit file).
    pub unit: String,
    pub seed: u64,
    pub parameters: Vec<TrueValue>,
    pub site_gravity_error: GravityTruth,
    /// Bench heading error of each operation (rad), true minus nominal.
    pub bench_heading_errors_rad: Vec<f64>,
}

/// What is wrong with a truth file.
pub type TruthFileError = crate::file_error::FileError;

impl TruthFile {
    pub fn new(truth: &Truth, unit: &UnitSpec, seed: u64) -> Self {
        TruthFile {
            schema: TRUTH_SCHEMA.into(),
            schema_version: TRUTH_SCHEMA_VERSION,
            tool: crate::TOOL.into(),
            unit: unit.name.clone(),
            seed,
            parameters: unit
                .terms
                .params()
                .iter()
                .map(|p| TrueValue {
                    name: p.name().into(),
                    unit: p.unit().into(),
                    value: truth.params[p.index()],
                })
                .collect(),
            site_gravity_error: GravityTruth {
                unit: "m/s^2".into(),
                value: truth.gravity_error,
            },
            bench_heading_errors_rad: truth.heading_errors.clone(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a truth file serializes")
    }

    /// Reads and validates a truth file: schema, version, all 27
    /// parameters once with their SI unit.
    pub fn read(path: &Path) -> Result<TruthFile, TruthFileError> {
        let name = path.display().to_string();
        let text = crate::file_error::read_text(path)?;
        let invalid = |message: String| TruthFileError::syntax(&name, message);
        let f: TruthFile = serde_json::from_str(&text).map_err(|e| invalid(e.to_string()))?;
        if f.schema != TRUTH_SCHEMA || f.schema_version != TRUTH_SCHEMA_VERSION {
            return Err(invalid(format!(
                "schema '{}' version {}: expected '{TRUTH_SCHEMA}' version {TRUTH_SCHEMA_VERSION}",
                f.schema, f.schema_version
            )));
        }
        let mut seen = [false; crate::imu::N_MAX];
        for v in &f.parameters {
            let p = Param::from_name(&v.name)
                .ok_or_else(|| invalid(format!("unknown parameter '{}'", v.name)))?;
            if seen[p.index()] || v.unit != p.unit() || !v.value.is_finite() {
                return Err(invalid(format!(
                    "parameter '{}': expected once, unit '{}', a finite value",
                    v.name,
                    p.unit()
                )));
            }
            seen[p.index()] = true;
        }
        // Every parameter of the smallest term set holding those named.
        let present = seen.iter().rposition(|s| *s).map_or(0, |i| i + 1);
        let terms = crate::imu::TermSet::ALL
            .into_iter()
            .find(|t| t.n_params() >= present)
            .unwrap_or(crate::imu::TermSet::Full46);
        if let Some(p) = terms.params().iter().find(|p| !seen[p.index()]) {
            return Err(invalid(format!("parameter '{}' missing", p.name())));
        }
        Ok(f)
    }

    /// The true values (SI), in [`Param::ALL`] order (zero for terms
    /// the unit does not have).
    pub fn params(&self) -> ParamVector {
        let mut p = ParamVector::zeros();
        for v in &self.parameters {
            if let Some(q) = Param::from_name(&v.name) {
                p[q.index()] = v.value;
            }
        }
        p
    }
}
