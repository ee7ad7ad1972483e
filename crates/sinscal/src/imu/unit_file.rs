//! The unit file (TOML, see docs/formats.md): a file struct whose
//! quantities accept an SI number or a string with a unit, validated into
//! a [`UnitSpec`] the way `plan/convert.rs` turns a `PlanFile` into a `Plan`.

use std::collections::BTreeMap;

use serde::de::{self, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;

use super::param::{Group, Param, ParamVector, TermSet};
use super::unit::UnitSpec;
use crate::file_error::FileError;
use crate::units::{parse_quantity, Dimension};

/// What is wrong with a unit file.
#[derive(Debug, thiserror::Error)]
pub enum UnitFileError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("unknown unit '{0}': not a file, and not a preset (presets: nav, mems, ideal, nav-31, nav-46, mems-31, mems-46)")]
    Unknown(String),
}

/// A quantity as written: a bare number (SI), a string with a unit, or
/// something else (kept by its TOML type name for the message).
#[derive(Debug, Clone, PartialEq)]
pub enum Quantity {
    Number(f64),
    Text(String),
    Other(&'static str),
}

impl<'de> Deserialize<'de> for Quantity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Quantity;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number (SI) or a string with a unit")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Quantity, E> {
                Ok(Quantity::Number(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Quantity, E> {
                Ok(Quantity::Number(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Quantity, E> {
                Ok(Quantity::Number(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> Result<Quantity, E> {
                Ok(Quantity::Text(v.to_string()))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Quantity, E> {
                Ok(Quantity::Other("boolean"))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Quantity, A::Error> {
                while a.next_element::<IgnoredAny>()?.is_some() {}
                Ok(Quantity::Other("array"))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Quantity, A::Error> {
                while a.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
                Ok(Quantity::Other("table"))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[noise]`: the sensor noise densities.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseTable {
    /// Velocity random walk.
    pub vrw: Option<Quantity>,
    /// Angle random walk.
    pub arw: Option<Quantity>,
    /// The simulator's further terms ([`super::NoiseTerms`], off by default).
    pub gyro_bias_instability: Option<Quantity>,
    pub accel_bias_instability: Option<Quantity>,
    pub gyro_bias_random_walk: Option<Quantity>,
    pub accel_bias_random_walk: Option<Quantity>,
    pub gyro_quantization: Option<Quantity>,
    pub accel_quantization: Option<Quantity>,
}

/// `[range]`: the sensors' measurement range, per axis.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeTable {
    /// Gyro rate range (e.g. "400 deg/s").
    pub gyro: Option<Quantity>,
    /// Accelerometer range (e.g. "10 g").
    pub accel: Option<Quantity>,
}

/// `noise = true/false` (every random input of the simulator on or off),
/// or a `[noise]` table.
#[derive(Debug, Clone, PartialEq)]
pub enum NoiseEntry {
    Switch(bool),
    Table(NoiseTable),
}

impl<'de> Deserialize<'de> for NoiseEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = NoiseEntry;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true/false or a table with vrw, arw")
            }
            fn visit_bool<E>(self, v: bool) -> Result<NoiseEntry, E> {
                Ok(NoiseEntry::Switch(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, a: A) -> Result<NoiseEntry, A::Error> {
                NoiseTable::deserialize(de::value::MapAccessDeserializer::new(a))
                    .map(NoiseEntry::Table)
            }
        }
        d.deserialize_any(V)
    }
}

/// The unit file as written. Every key is optional; `preset` (default
/// `nav`) gives the values the others override.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitFile {
    pub preset: Option<String>,
    pub name: Option<String>,
    /// `self-align` or `bench-heading`.
    pub alignment: Option<String>,
    pub bench_heading_sigma: Option<Quantity>,
    pub noise: Option<NoiseEntry>,
    /// Prior σ by group key or parameter name (sorted: a group key sorts
    /// before its parameters, so a parameter overrides its group).
    pub prior: Option<BTreeMap<String, Quantity>>,
    /// Fixed true values by parameter name (simulation only).
    pub truth: Option<BTreeMap<String, Quantity>>,
    /// The sensors' measurement range.
    pub range: Option<RangeTable>,
    /// The extended groups the model has, by key (`k2`, `tau_ga`, `as`,
    /// `asg`, `gs`); absent: the preset's.
    pub terms: Option<Vec<String>>,
}

/// serde's message in the file's terms: backticks dropped, the expected
/// keys listed.
fn plain_message(message: &str) -> String {
    let m = message.trim().replace('`', "");
    if let Some(rest) = m.strip_prefix("unknown field ") {
        let expected = rest
            .split_once(", expected one of ")
            .or_else(|| rest.split_once(", expected "))
            .map(|(_, e)| e)
            .unwrap_or("")
            .trim();
        return format!("unknown field (expected {expected})");
    }
    m
}

impl UnitFile {
    /// Parses a unit file; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &str) -> Result<UnitFile, UnitFileError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| FileError::syntax(path, e.to_string().trim_end()))?;
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let at = e.path().to_string();
            let message = e.into_inner().to_string();
            // The path of an unknown key already ends with the key.
            let field = if at == "." {
                "(top level)".to_string()
            } else {
                at
            };
            FileError::field(path, field, plain_message(&message)).into()
        })
    }

    /// The validated unit.
    pub fn into_unit(self, path: &str) -> Result<UnitSpec, UnitFileError> {
        let ferr = |field: &str, message: String| -> UnitFileError {
            FileError::field(path, field, message).into()
        };
        let quantity = |field: &str, q: &Quantity, dim: Dimension| -> Result<f64, UnitFileError> {
            let x = match q {
                Quantity::Number(x) => *x,
                Quantity::Text(s) => {
                    parse_quantity(s, dim).map_err(|e| ferr(field, e.to_string()))?
                }
                Quantity::Other(kind) => {
                    return Err(ferr(
                        field,
                        format!(
                            "expected a number (SI) or a string like \"1 {}\", got {kind}",
                            dim.engineering_unit().0
                        ),
                    ))
                }
            };
            if !x.is_finite() {
                return Err(ferr(field, format!("expected a finite value, got {x}")));
            }
            Ok(x)
        };
        let base = self.preset.as_deref().unwrap_or("nav");
        let mut unit = UnitSpec::preset(base).ok_or_else(|| {
            ferr(
                "preset",
                format!(
                    "unknown preset '{base}', expected nav, mems or ideal (or, with the extended terms, nav-31, nav-46, mems-31, mems-46)"
                ),
            )
        })?;
        if let Some(keys) = &self.terms {
            let mut groups = Vec::new();
            for (i, k) in keys.iter().enumerate() {
                let g = Group::ALL[7..]
                    .iter()
                    .copied()
                    .find(|g| g.key() == k)
                    .ok_or_else(|| {
                        ferr(
                            &format!("terms[{i}]"),
                            format!("unknown term '{k}' (extended terms: k2, tau_ga, as, asg, gs)"),
                        )
                    })?;
                if !groups.contains(&g) {
                    groups.push(g);
                }
            }
            let terms = TermSet::from_groups(&groups).ok_or_else(|| {
                ferr(
                    "terms",
                    "unsupported combination: the supported sets are [] (27 parameters), \
                     [\"k2\", \"tau_ga\"] (31) and [\"k2\", \"tau_ga\", \"as\", \"asg\", \"gs\"] (46)"
                        .into(),
                )
            })?;
            unit.select_terms(terms);
        }
        let terms = unit.terms;
        // Without `terms` the preset chose the model.
        let from = match self.terms {
            Some(_) => String::new(),
            None => format!("; preset '{base}' has the {} parameters", terms.n_params()),
        };
        let not_selected = |field: &str, what: &str| {
            ferr(
                field,
                format!(
                    "'{what}' is an extended term this unit's model does not have (add its group to terms{from})"
                ),
            )
        };
        unit.truth = None;
        unit.name = self.name.unwrap_or_else(|| path.to_string());
        if let Some(a) = &self.alignment {
            unit.alignment = a.parse().map_err(|_| {
                ferr(
                    "alignment",
                    "expected \"self-align\" or \"bench-heading\"".into(),
                )
            })?;
        }
        if let Some(q) = &self.bench_heading_sigma {
            unit.bench_heading_sigma = quantity("bench_heading_sigma", q, Dimension::Angle)?;
            if unit.bench_heading_sigma < 0.0 {
                return Err(ferr(
                    "bench_heading_sigma",
                    "expected a non-negative angle".into(),
                ));
            }
        }
        match &self.noise {
            None => {}
            Some(NoiseEntry::Switch(on)) => unit.noise = *on,
            Some(NoiseEntry::Table(t)) => {
                for (key, q, dim) in [
                    ("vrw", &t.vrw, Dimension::VelocityRandomWalk),
                    ("arw", &t.arw, Dimension::AngleRandomWalk),
                ] {
                    let Some(q) = q else { continue };
                    let field = format!("noise.{key}");
                    let v = quantity(&field, q, dim)?;
                    if v < 0.0 {
                        return Err(ferr(&field, "expected a non-negative value".into()));
                    }
                    match key {
                        "vrw" => unit.vrw = v,
                        _ => unit.arw = v,
                    }
                }
                let terms = [
                    &t.gyro_bias_instability,
                    &t.accel_bias_instability,
                    &t.gyro_bias_random_walk,
                    &t.accel_bias_random_walk,
                    &t.gyro_quantization,
                    &t.accel_quantization,
                ];
                for (key, q) in super::NoiseTerms::FIELDS.iter().zip(terms) {
                    let Some(q) = q else { continue };
                    let field = format!("noise.{key}");
                    let Some((slot, dim)) = unit.noise_terms.field(key) else {
                        continue;
                    };
                    let v = quantity(&field, q, dim)?;
                    if v < 0.0 {
                        return Err(ferr(&field, "expected a non-negative value".into()));
                    }
                    *slot = v;
                }
            }
        }
        for (k, q) in self.prior.iter().flatten() {
            let field = format!("prior.{k}");
            let (dim, params): (Dimension, Vec<Param>) = if let Some(g) =
                Group::ALL.iter().find(|g| g.key() == k)
            {
                if !terms.has_group(*g) {
                    return Err(not_selected(&field, k));
                }
                (
                    g.dimension(),
                    Param::ALL
                        .iter()
                        .copied()
                        .filter(|p| p.group() == *g)
                        .collect(),
                )
            } else if let Some(p) = Param::from_name(k) {
                if !terms.contains(p) {
                    return Err(not_selected(&field, k));
                }
                (p.group().dimension(), vec![p])
            } else {
                return Err(ferr(
                    &field,
                    "unknown group or parameter name (e.g. b_a, s_g, gamma_a_yx, rho_xy)".into(),
                ));
            };
            let s = quantity(&field, q, dim)?;
            if s <= 0.0 {
                return Err(ferr(&field, format!("prior σ must be positive, got {s}")));
            }
            for p in params {
                unit.prior_sigma[p.index()] = s;
            }
        }
        if let Some(r) = &self.range {
            for (key, q, dim) in [
                ("gyro", &r.gyro, Dimension::AngularRate),
                ("accel", &r.accel, Dimension::Acceleration),
            ] {
                let Some(q) = q else { continue };
                let field = format!("range.{key}");
                let v = quantity(&field, q, dim)?;
                if v <= 0.0 {
                    return Err(ferr(
                        &field,
                        format!("a measurement range must be positive, got {v}"),
                    ));
                }
                match key {
                    "gyro" => unit.range.gyro_rate_rad_s = Some(v),
                    _ => unit.range.accel_m_s2 = Some(v),
                }
            }
        }
        if let Some(t) = &self.truth {
            let mut p = ParamVector::zeros();
            for (k, q) in t {
                let field = format!("truth.{k}");
                let param = Param::from_name(k).ok_or_else(|| {
                    ferr(
                        &field,
                        "unknown parameter name (e.g. b_ax, s_gz, gamma_g_zy)".into(),
                    )
                })?;
                if !terms.contains(param) {
                    return Err(not_selected(&field, k));
                }
                p[param.index()] = quantity(&field, q, param.group().dimension())?;
            }
            unit.truth = Some(p);
        }
        Ok(unit)
    }
}
