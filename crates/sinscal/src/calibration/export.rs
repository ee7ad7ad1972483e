//! The calibration in the form firmware and other tools load: for each
//! sensor triad a 3×3 matrix M and a bias vector b such that
//!
//! ```text
//! Δθ' = M_g·(Δθ − b_g·dt)
//! Δv' = M_a·(Δv − b_a·dt − Δv_size)
//! Δv_size,i = e_i·(Δω' × r_i + (ω' × (ω' × r_i))·dt)
//! ```
//!
//! with ω' = Δθ'/dt the compensated mean rate, Δω' the change of the body
//! rate over the sample (the plan's nominal motion, or the 5 Hz rate tracker
//! of [`Compensator`]; docs/formats.md) and r_i the position of accelerometer
//! i's proof mass in body axes (its lever arm, m). That is exactly what
//! [`Compensator`] does: M = (I + diag(s) + Γ)⁻¹ inverts the
//! error model f̃ = (I + diag(s) + Γ)·f + b + Δf_size, and the proof-mass
//! offsets ρ of docs/model.md are the lever arms with a zero along-axis
//! component, r_x = (0, ρ_xy, ρ_xz), r_y = (ρ_yx, 0, ρ_yz),
//! r_z = (ρ_zx, ρ_zy, 0): a size effect is not a 3×3 on one sensor but one
//! lever arm per accelerometer, acting through the rates.
//!
//! Written as JSON or YAML (the same fields), or as a text file laid out
//! like the PSINS toolbox's calibration file (its `clbtfile.m`: `Kg`, `eb`,
//! `Ka`, `db`, `Ka2`, `Kap`, `rx`, `ry`, `rz`, `tGA`, `gSens`).
//!
//! The extended error terms (docs/model.md §2b) are optional fields of
//! [`ExtendedTerms`]: a file without them is the 27-parameter model, a
//! reader that does not know a field ignores it, so adding terms breaks no
//! reader of the format.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::compensate::{Compensator, SingularCompensation};
use crate::imu::{InstrumentErrors, Param, ParamVector};

/// The `schema` field of every export.
pub const EXPORT_SCHEMA: &str = "sinscal-compensation";
/// The version this library writes and reads.
pub const EXPORT_SCHEMA_VERSION: u32 = 1;

/// PSINS's value of 1 g (its `glv.g0`, m/s²), for the µg and °/h/g units
/// of its calibration file.
pub const PSINS_G0: f64 = 9.780_326_771_4;

/// The gyro triad's compensation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GyroCompensation {
    /// M_g, rows of the 3×3 matrix.
    pub matrix: [[f64; 3]; 3],
    /// b_g (rad/s), subtracted as b_g·dt from each increment.
    pub bias_rad_s: [f64; 3],
}

/// The accelerometer triad's compensation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccelCompensation {
    /// M_a, rows of the 3×3 matrix.
    pub matrix: [[f64; 3]; 3],
    /// b_a (m/s²), subtracted as b_a·dt from each increment.
    pub bias_m_s2: [f64; 3],
    /// Row i: r_i, the lever arm of accelerometer i (x, y, z) in body axes
    /// (m); the along-axis component (the diagonal) is 0 in this model.
    pub lever_arms_m: [[f64; 3]; 3],
}

/// The extended error terms of docs/model.md §2b, each in the forward model
/// "measured = true + error" and SI, present when the calibration carries
/// it. (Filled by the extended error model; a 27-parameter calibration
/// leaves them all out.)
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExtendedTerms {
    /// k2: f̃_i += k2_i·f_i² (s²/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_quadratic_s2_m: Option<[f64; 3]>,
    /// as: f̃_i += as_i·|f_i| (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_scale_asymmetry: Option<[f64; 3]>,
    /// asg: ω̃_i += asg_i·|ω_i| (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_scale_asymmetry: Option<[f64; 3]>,
    /// G: ω̃ += G·f, rows (rad/s per m/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_g_sensitivity_rad_s_per_m_s2: Option<[[f64; 3]; 3]>,
    /// τ: the accelerometer increment labelled t integrates f over
    /// (t − dt − τ, t − τ] (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_offset_s: Option<f64>,
}

impl ExtendedTerms {
    pub fn is_empty(&self) -> bool {
        *self == ExtendedTerms::default()
    }

    /// The terms of `e` that are not zero (a term set without them, or an
    /// estimate of exactly 0, writes nothing).
    fn of(e: &InstrumentErrors) -> ExtendedTerms {
        let v3 = |v: Vector3<f64>| (v != Vector3::zeros()).then(|| v.into());
        let g = e.gyro_g_sensitivity();
        let tau = e.time_offset();
        ExtendedTerms {
            accel_quadratic_s2_m: v3(e.accel_quadratic()),
            accel_scale_asymmetry: v3(e.accel_asymmetry()),
            gyro_scale_asymmetry: v3(e.gyro_asymmetry()),
            gyro_g_sensitivity_rad_s_per_m_s2: (g != Matrix3::zeros()).then(|| rows(&g)),
            time_offset_s: (tau != 0.0).then_some(tau),
        }
    }

    /// Writes the present terms into `p` (SI, [`Param::ALL`] order).
    fn write_into(&self, p: &mut ParamVector) {
        let mut put3 = |first: Param, v: &Option<[f64; 3]>| {
            if let Some(v) = v {
                for (k, x) in v.iter().enumerate() {
                    p[first.index() + k] = *x;
                }
            }
        };
        put3(Param::K2x, &self.accel_quadratic_s2_m);
        put3(Param::AsX, &self.accel_scale_asymmetry);
        put3(Param::AsgX, &self.gyro_scale_asymmetry);
        if let Some(g) = &self.gyro_g_sensitivity_rad_s_per_m_s2 {
            let i = Param::GsXx.index();
            for (k, x) in g.iter().flatten().enumerate() {
                p[i + k] = *x;
            }
        }
        if let Some(t) = self.time_offset_s {
            p[Param::TauGa.index()] = t;
        }
    }
}

/// The whole export (JSON and YAML share these fields).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensationExport {
    pub schema: String,
    pub schema_version: u32,
    #[serde(default)]
    pub tool: String,
    /// The calibration file it was made from.
    #[serde(default)]
    pub source: String,
    pub gyro: GyroCompensation,
    pub accel: AccelCompensation,
    #[serde(default, skip_serializing_if = "ExtendedTerms::is_empty")]
    pub extended: ExtendedTerms,
}

/// What is wrong with an export file: which file, and which field.
pub type ExportError = crate::file_error::FileError;

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m[(i, j)];
        }
    }
    r
}

fn matrix(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

impl CompensationExport {
    /// The export of the 27 estimates `p` (SI); `source` names the
    /// calibration file. The matrices are computed as
    /// [`Compensator`] computes them, so compensating with
    /// them gives `apply`'s numbers.
    pub fn from_estimates(p: &ParamVector, source: &str) -> Result<Self, SingularCompensation> {
        let e = InstrumentErrors::new(*p);
        // The same check and the same inverse as the Compensator.
        Compensator::try_new(e)?;
        let inv = |m: Matrix3<f64>| {
            (Matrix3::identity() + m)
                .try_inverse()
                .unwrap_or_else(Matrix3::identity)
        };
        let rho = e.rho();
        let lever = [
            [0.0, rho[0], rho[1]],
            [rho[2], 0.0, rho[3]],
            [rho[4], rho[5], 0.0],
        ];
        Ok(CompensationExport {
            schema: EXPORT_SCHEMA.into(),
            schema_version: EXPORT_SCHEMA_VERSION,
            tool: format!("sinscal {}", env!("CARGO_PKG_VERSION")),
            source: source.into(),
            gyro: GyroCompensation {
                matrix: rows(&inv(e.gyro_matrix())),
                bias_rad_s: e.gyro_bias().into(),
            },
            accel: AccelCompensation {
                matrix: rows(&inv(e.accel_matrix())),
                bias_m_s2: e.accel_bias().into(),
                lever_arms_m: lever,
            },
            extended: ExtendedTerms::of(&e),
        })
    }

    /// The 27 parameters back (SI): diag(s) + Γ = M⁻¹ − I, the biases and
    /// the lever arms' off-axis components. The entries the model fixes at
    /// zero (above the diagonal of Γ_a, the lever arms' diagonal) must be
    /// zero to rounding; `path` names the file in errors.
    pub fn to_estimates(&self, path: &str) -> Result<ParamVector, ExportError> {
        let field = |f: &str, message: String| ExportError::field(path, f, message);
        let mut p = ParamVector::zeros();
        let mut set = |q: Param, v: f64| p[q.index()] = v;
        let invert = |name: &str, m: &[[f64; 3]; 3]| -> Result<Matrix3<f64>, ExportError> {
            for (i, row) in m.iter().enumerate() {
                for (j, x) in row.iter().enumerate() {
                    if !x.is_finite() {
                        return Err(field(
                            &format!("{name}.matrix[{i}][{j}]"),
                            format!("{x} is not finite"),
                        ));
                    }
                }
            }
            matrix(m).try_inverse().ok_or_else(|| {
                field(
                    &format!("{name}.matrix"),
                    "is singular: expected an invertible compensation matrix".into(),
                )
            })
        };
        let g = invert("gyro", &self.gyro.matrix)? - Matrix3::identity();
        let a = invert("accel", &self.accel.matrix)? - Matrix3::identity();
        use Param::*;
        for (q, v) in [
            (SGx, g[(0, 0)]),
            (SGy, g[(1, 1)]),
            (SGz, g[(2, 2)]),
            (GammaGXy, g[(0, 1)]),
            (GammaGXz, g[(0, 2)]),
            (GammaGYx, g[(1, 0)]),
            (GammaGYz, g[(1, 2)]),
            (GammaGZx, g[(2, 0)]),
            (GammaGZy, g[(2, 1)]),
            (SAx, a[(0, 0)]),
            (SAy, a[(1, 1)]),
            (SAz, a[(2, 2)]),
            (GammaAYx, a[(1, 0)]),
            (GammaAZx, a[(2, 0)]),
            (GammaAZy, a[(2, 1)]),
        ] {
            set(q, v);
        }
        let scale = a.abs().max().max(1e-300);
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            if a[(i, j)].abs() > 1e-12 * scale.max(1.0) {
                return Err(field(
                    "accel.matrix",
                    format!("M_a⁻¹ − I has {:e} at ({i}, {j}): expected a lower-triangular misalignment (the body frame is the accelerometers')", a[(i, j)]),
                ));
            }
        }
        let b = self.gyro.bias_rad_s;
        let c = self.accel.bias_m_s2;
        for (k, q) in [BGx, BGy, BGz].into_iter().enumerate() {
            set(q, b[k]);
        }
        for (k, q) in [BAx, BAy, BAz].into_iter().enumerate() {
            set(q, c[k]);
        }
        let r = self.accel.lever_arms_m;
        for (i, row) in r.iter().enumerate() {
            if row[i] != 0.0 {
                return Err(field(
                    &format!("accel.lever_arms_m[{i}][{i}]"),
                    format!(
                        "{} m: the model has no along-axis lever arm, expected 0",
                        r[i][i]
                    ),
                ));
            }
        }
        for (q, v) in [
            (RhoXy, r[0][1]),
            (RhoXz, r[0][2]),
            (RhoYx, r[1][0]),
            (RhoYz, r[1][2]),
            (RhoZx, r[2][0]),
            (RhoZy, r[2][1]),
        ] {
            set(q, v);
        }
        self.extended.write_into(&mut p);
        if let Some((i, v)) = p.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(field(Param::ALL[i].name(), format!("{v} is not finite")));
        }
        Ok(p)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("an export serializes")
    }

    pub fn to_yaml(&self) -> String {
        // Plain numbers and strings: serialization cannot fail.
        serde_saphyr::to_string(self).unwrap_or_default()
    }

    /// Reads an export in JSON or YAML (JSON is YAML, but its errors read
    /// better from the JSON parser); `path` names the file in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, ExportError> {
        let e: CompensationExport = if text.trim_start().starts_with('{') {
            serde_json::from_str(text).map_err(|e| ExportError::syntax(path, e.to_string()))?
        } else {
            serde_saphyr::from_str(text).map_err(|e| ExportError::syntax(path, e.to_string()))?
        };
        if e.schema != EXPORT_SCHEMA {
            return Err(ExportError::field(
                path,
                "schema",
                format!("'{}', expected '{EXPORT_SCHEMA}'", e.schema),
            ));
        }
        if e.schema_version != EXPORT_SCHEMA_VERSION {
            return Err(ExportError::field(
                path,
                "schema_version",
                format!(
                    "{}: this reader reads version {EXPORT_SCHEMA_VERSION}",
                    e.schema_version
                ),
            ));
        }
        Ok(e)
    }

    /// The text file laid out like PSINS's calibration file (`clbtfile.m`:
    /// a MATLAB script of `Name = [ … ];` blocks, rows on lines, tabs
    /// between values), in its units: `Kg`, `Ka` (1), `eb` (°/h), `db`
    /// (µg), `Ka2` (µg/g²), `Kap` (ppm), `rx`, `ry`, `rz` (cm), `tGA` (ms),
    /// `gSens` (°/h/g, when present); its g is [`PSINS_G0`].
    ///
    /// PSINS's compensation of raw increments (its `imuclbt`, which passes
    /// the negated file values to `imuadderr`) is: v1 = vm − Ka2∘vm²/ts,
    /// v2 = v1 − Kap∘|v1|, wm' = Kg·wm − eb·ts − gSens·v2,
    /// vm' = Ka·v2 − db·ts, then from the second sample
    /// f' = vm'/ts − fL − tGA·(wb × vm'/ts) with the lever-arm term
    /// fL_i = e_i·(ẇb × r_i + wb × (wb × r_i)) (`imulvS`). So Kg = M_g,
    /// eb = M_g·b_g, Ka = M_a, db = M_a·b_a, Ka2 = k2, Kap = as (the forward
    /// coefficients: PSINS subtracts them), gSens = M_g·G, and tGA = τ (an
    /// accelerometer lagging by τ reads f(t − τ) ≈ f + τ·ω × f on a
    /// bench). PSINS applies the lever arms, Ka2 and Kap on the other side
    /// of Ka, and tGA to first order: `tests/export.rs` checks the
    /// difference from `apply` against the bound of those approximations.
    /// The gyro scale asymmetry has no PSINS field; it is written as a
    /// comment. Values are printed with 17 significant digits (PSINS itself
    /// writes 9), so the file reads back exactly.
    pub fn to_psins_text(&self) -> String {
        use std::fmt::Write as _;
        let deg = std::f64::consts::PI / 180.0;
        let dph = deg / 3600.0;
        let ug = 1e-6 * PSINS_G0;
        let mut s = String::new();
        let _ = write!(
            s,
            "% {} calibration, exported by {} from {}\r\n% layout of the PSINS toolbox's clbtfile.m; Kg = M_g, Ka = M_a, eb = M_g*b_g, db = M_a*b_a, gSens = M_g*G\r\n",
            EXPORT_SCHEMA, self.tool, self.source
        );
        let block = |s: &mut String, name: &str, rows: &[Vec<f64>], unit: &str| {
            let _ = write!(s, "{name} = [\r\n\t");
            for r in rows {
                let cells: Vec<String> = r.iter().map(|x| format!("{x:.16e}")).collect();
                let _ = write!(s, "{}\r\n\t", cells.join(" \t"));
            }
            if unit.is_empty() {
                let _ = write!(s, "];\r\n");
            } else {
                let _ = write!(s, "]; \t% {unit}\r\n");
            }
        };
        let mg = matrix(&self.gyro.matrix);
        let ma = matrix(&self.accel.matrix);
        let eb = mg * Vector3::from(self.gyro.bias_rad_s) / dph;
        let db = ma * Vector3::from(self.accel.bias_m_s2) / ug;
        let m_rows = |m: &[[f64; 3]; 3]| m.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        let x = &self.extended;
        block(&mut s, "Kg", &m_rows(&self.gyro.matrix), "");
        block(&mut s, "eb", &[eb.iter().copied().collect()], "deg/h");
        block(&mut s, "Ka", &m_rows(&self.accel.matrix), "");
        block(&mut s, "db", &[db.iter().copied().collect()], "ug");
        let k2 = x.accel_quadratic_s2_m.unwrap_or([0.0; 3]);
        block(
            &mut s,
            "Ka2",
            &[k2.iter()
                .map(|k| k / (ug / (PSINS_G0 * PSINS_G0)))
                .collect()],
            "ug/g^2",
        );
        let kap = x.accel_scale_asymmetry.unwrap_or([0.0; 3]);
        block(
            &mut s,
            "Kap",
            &[kap.iter().map(|k| k / 1e-6).collect()],
            "ppm",
        );
        for (i, name) in ["rx", "ry", "rz"].iter().enumerate() {
            let r = self.accel.lever_arms_m[i];
            block(&mut s, name, &[r.iter().map(|v| v * 100.0).collect()], "cm");
        }
        block(
            &mut s,
            "tGA",
            &[vec![x.time_offset_s.unwrap_or(0.0) * 1000.0]],
            "ms",
        );
        if let Some(gs) = &x.gyro_g_sensitivity_rad_s_per_m_s2 {
            // PSINS subtracts gSens·vm after Kg: gSens = M_g·G.
            let gsens = mg * matrix(gs) / (dph / PSINS_G0);
            let rows: Vec<Vec<f64>> = (0..3)
                .map(|i| (0..3).map(|j| gsens[(i, j)]).collect())
                .collect();
            block(&mut s, "gSens", &rows, "deg/h/g");
        }
        if let Some(asg) = &x.gyro_scale_asymmetry {
            // PSINS's file has no field for it: kept as a comment, so that
            // a reader sees what the compensation in PSINS leaves out.
            let cells: Vec<String> = asg.iter().map(|v| format!("{:.16e}", v / 1e-6)).collect();
            let _ = write!(
                s,
                "% gyro scale asymmetry (ppm, w~_i += asg_i*|w_i|; PSINS has no field for it, not compensated there): {}\r\n",
                cells.join(" ")
            );
        }
        s
    }
}
