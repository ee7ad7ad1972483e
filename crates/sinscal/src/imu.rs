//! Instrument model: the 27 error parameters of docs/model.md §2, their names, units,
//! groups and preset priors, and how they turn true motion into the
//! increments a unit outputs.
//!
//! Sensor model (body frame b = accelerometer frame):
//!
//! ```text
//! f̃ = f + b_a + diag(s_a) f + Γ_a f + Δf_size(ω, ω̇; ρ) + n_a
//! ω̃ = ω + b_g + diag(s_g) ω + Γ_g ω + n_g
//! ```
//!
//! Γ_a is strictly lower triangular (the body frame is defined by the
//! accelerometer axes), Γ_g is full off-diagonal. Δf_size is the proof-mass
//! offset ("size effect") term, e_i·(ω̇×ρ_i + ω×(ω×ρ_i)).

pub mod unit_file;

use nalgebra::{Matrix3, SVector, Vector3};

use crate::file_error::FileError;
use crate::units::Dimension;

/// Number of instrument parameters.
pub const N_PARAMS: usize = 27;

/// The 27 parameters as a fixed-size vector in SI, ordered as [`Param::ALL`].
pub type ParamVector = SVector<f64, N_PARAMS>;

/// Parameter groups (one prior σ per group in a preset).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    AccelBias,
    AccelScale,
    AccelMisalignment,
    ProofMassOffset,
    GyroBias,
    GyroScale,
    GyroMisalignment,
}

impl Group {
    pub const ALL: [Group; 7] = [
        Group::AccelBias,
        Group::AccelScale,
        Group::AccelMisalignment,
        Group::ProofMassOffset,
        Group::GyroBias,
        Group::GyroScale,
        Group::GyroMisalignment,
    ];

    /// Key used in unit files (`[prior]` section) and reports.
    pub fn key(self) -> &'static str {
        match self {
            Group::AccelBias => "b_a",
            Group::AccelScale => "s_a",
            Group::AccelMisalignment => "gamma_a",
            Group::ProofMassOffset => "rho",
            Group::GyroBias => "b_g",
            Group::GyroScale => "s_g",
            Group::GyroMisalignment => "gamma_g",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            Group::AccelBias => "accelerometer biases",
            Group::AccelScale => "accelerometer scale factors",
            Group::AccelMisalignment => "accelerometer misalignments",
            Group::ProofMassOffset => "proof-mass offsets",
            Group::GyroBias => "gyro biases",
            Group::GyroScale => "gyro scale factors",
            Group::GyroMisalignment => "gyro misalignments",
        }
    }

    pub fn dimension(self) -> Dimension {
        match self {
            Group::AccelBias => Dimension::Acceleration,
            Group::AccelScale | Group::GyroScale => Dimension::Ratio,
            Group::AccelMisalignment | Group::GyroMisalignment => Dimension::Angle,
            Group::ProofMassOffset => Dimension::Length,
            Group::GyroBias => Dimension::AngularRate,
        }
    }
}

macro_rules! params {
    ($($variant:ident = $name:literal, $group:ident;)*) => {
        /// One of the 27 instrument parameters (docs/model.md §2 order).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Param { $($variant),* }
        impl Param {
            /// All parameters in state order.
            pub const ALL: [Param; N_PARAMS] = [$(Param::$variant),*];
            /// ASCII name used in files (`b_ax`, `gamma_a_yx`, `rho_xy`, …).
            pub fn name(self) -> &'static str {
                match self { $(Param::$variant => $name),* }
            }
            pub fn group(self) -> Group {
                match self { $(Param::$variant => Group::$group),* }
            }
        }
    };
}

params! {
    BAx = "b_ax", AccelBias;
    BAy = "b_ay", AccelBias;
    BAz = "b_az", AccelBias;
    SAx = "s_ax", AccelScale;
    SAy = "s_ay", AccelScale;
    SAz = "s_az", AccelScale;
    GammaAYx = "gamma_a_yx", AccelMisalignment;
    GammaAZx = "gamma_a_zx", AccelMisalignment;
    GammaAZy = "gamma_a_zy", AccelMisalignment;
    RhoXy = "rho_xy", ProofMassOffset;
    RhoXz = "rho_xz", ProofMassOffset;
    RhoYx = "rho_yx", ProofMassOffset;
    RhoYz = "rho_yz", ProofMassOffset;
    RhoZx = "rho_zx", ProofMassOffset;
    RhoZy = "rho_zy", ProofMassOffset;
    BGx = "b_gx", GyroBias;
    BGy = "b_gy", GyroBias;
    BGz = "b_gz", GyroBias;
    SGx = "s_gx", GyroScale;
    SGy = "s_gy", GyroScale;
    SGz = "s_gz", GyroScale;
    GammaGXy = "gamma_g_xy", GyroMisalignment;
    GammaGXz = "gamma_g_xz", GyroMisalignment;
    GammaGYx = "gamma_g_yx", GyroMisalignment;
    GammaGYz = "gamma_g_yz", GyroMisalignment;
    GammaGZx = "gamma_g_zx", GyroMisalignment;
    GammaGZy = "gamma_g_zy", GyroMisalignment;
}

impl Param {
    /// Position in [`ParamVector`].
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn unit(self) -> &'static str {
        self.group().dimension().si_unit()
    }
    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.iter().copied().find(|p| p.name() == name)
    }
}

/// How the unit finds its initial attitude in each operation (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlignmentMode {
    /// Analytic TRIAD from averaged increments (gyrocompassing).
    SelfAlign,
    /// Levelling from the accelerometers, heading from the bench's known
    /// orientation (for gyros that cannot gyrocompass).
    BenchHeading,
}

named_choices!(
    AlignmentMode,
    "\"self-align\" or \"bench-heading\"",
    [SelfAlign => "self-align", BenchHeading => "bench-heading"]
);

/// A unit's statistical description: prior σ of each parameter, sensor noise,
/// alignment mode. All SI.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitSpec {
    pub name: String,
    pub prior_sigma: ParamVector,
    /// Velocity random walk (m/s/√s).
    pub vrw: f64,
    /// Angle random walk (rad/√s).
    pub arw: f64,
    pub alignment: AlignmentMode,
    /// σ of the bench's known heading, used in bench-heading alignment (rad).
    pub bench_heading_sigma: f64,
    /// Whether the simulator adds noise (sensor noise and base vibration).
    pub noise: bool,
    /// Noise beyond white (bias instability, bias random walk,
    /// quantization); all zero (off) unless a unit file sets them.
    pub noise_terms: NoiseTerms,
    /// Fixed true parameter values; drawn from the prior when absent.
    pub truth: Option<ParamVector>,
}

/// Sensor noise beyond the white VRW/ARW, per sensor group, SI, the same on
/// the three axes; 0 switches a term off. The coefficients are those of the
/// IEEE Std 952-1997 (Annex C) Allan-variance model, so a value fitted by
/// [`crate::noise`] reproduces its Allan curve in the simulator:
/// σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)B² + K²τ/3 (Q quantization, N white,
/// B bias instability, K bias random walk). How [`crate::sim`] realises each
/// term is documented there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseTerms {
    /// Gyro bias instability B (rad/s).
    pub gyro_bias_instability: f64,
    /// Accelerometer bias instability B (m/s²).
    pub accel_bias_instability: f64,
    /// Gyro bias random walk ("rate random walk") K (rad/s/√s).
    pub gyro_bias_random_walk: f64,
    /// Accelerometer bias random walk K (m/s²/√s).
    pub accel_bias_random_walk: f64,
    /// Gyro quantization Q (rad); the output step is √12·Q.
    pub gyro_quantization: f64,
    /// Accelerometer quantization Q (m/s); the output step is √12·Q.
    pub accel_quantization: f64,
}

impl NoiseTerms {
    /// Unit-file keys of the `[noise]` table, in field order.
    pub const FIELDS: [&'static str; 6] = [
        "gyro_bias_instability",
        "accel_bias_instability",
        "gyro_bias_random_walk",
        "accel_bias_random_walk",
        "gyro_quantization",
        "accel_quantization",
    ];

    /// The field of a unit-file key and its dimension.
    pub fn field(&mut self, key: &str) -> Option<(&mut f64, Dimension)> {
        Some(match key {
            "gyro_bias_instability" => (&mut self.gyro_bias_instability, Dimension::AngularRate),
            "accel_bias_instability" => (&mut self.accel_bias_instability, Dimension::Acceleration),
            "gyro_bias_random_walk" => (&mut self.gyro_bias_random_walk, Dimension::RateRandomWalk),
            "accel_bias_random_walk" => {
                (&mut self.accel_bias_random_walk, Dimension::AccelRandomWalk)
            }
            "gyro_quantization" => (&mut self.gyro_quantization, Dimension::Angle),
            "accel_quantization" => (&mut self.accel_quantization, Dimension::Velocity),
            _ => return None,
        })
    }

    /// Whether any term is on.
    pub fn any(&self) -> bool {
        *self != NoiseTerms::default()
    }
}

/// Names of the built-in presets.
pub const PRESETS: [&str; 3] = ["nav", "mems", "ideal"];

const DEG_H: f64 = std::f64::consts::PI / 180.0 / 3600.0;
const DEG_SQRT_H: f64 = std::f64::consts::PI / 180.0 / 60.0;
const ARCSEC: f64 = std::f64::consts::PI / 180.0 / 3600.0;

/// The preset table: (preset, group, prior σ in SI). One place for all of it.
const PRESET_PRIORS: &[(&str, [f64; 7])] = &[
    // b_a, s_a, gamma_a, rho, b_g, s_g, gamma_g
    ("nav", [1e-3, 1e-4, 1e-4, 1e-2, 0.02 * DEG_H, 1e-4, 1e-4]),
    ("mems", [2e-2, 3e-3, 3e-3, 1e-2, 10.0 * DEG_H, 3e-3, 3e-3]),
    ("ideal", [1e-3, 1e-4, 1e-4, 1e-2, 0.02 * DEG_H, 1e-4, 1e-4]),
];

/// (preset, VRW m/s/√s, ARW rad/√s, alignment, noise)
const PRESET_NOISE: &[(&str, f64, f64, AlignmentMode, bool)] = &[
    (
        "nav",
        5e-5,
        0.003 * DEG_SQRT_H,
        AlignmentMode::SelfAlign,
        true,
    ),
    (
        "mems",
        5e-4,
        0.3 * DEG_SQRT_H,
        AlignmentMode::BenchHeading,
        true,
    ),
    ("ideal", 0.0, 0.0, AlignmentMode::SelfAlign, false),
];

/// Prior σ vector from one σ per group.
pub fn sigma_from_groups(group_sigma: &[f64; 7]) -> ParamVector {
    ParamVector::from_fn(|i, _| {
        let g = Param::ALL[i].group();
        group_sigma[Group::ALL.iter().position(|x| *x == g).unwrap_or(0)]
    })
}

impl UnitSpec {
    /// A built-in preset by name (`nav`, `mems`, `ideal`).
    pub fn preset(name: &str) -> Option<UnitSpec> {
        let priors = PRESET_PRIORS.iter().find(|p| p.0 == name)?;
        let noise = PRESET_NOISE.iter().find(|p| p.0 == name)?;
        Some(UnitSpec {
            name: name.to_string(),
            prior_sigma: sigma_from_groups(&priors.1),
            vrw: noise.1,
            arw: noise.2,
            alignment: noise.3,
            bench_heading_sigma: 30.0 * ARCSEC,
            noise: noise.4,
            noise_terms: NoiseTerms::default(),
            truth: if name == "ideal" {
                Some(ParamVector::zeros())
            } else {
                None
            },
        })
    }
}

/// Concrete instrument errors of one unit (a draw or a calibration estimate)
/// in matrix form, ready to be applied to true motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstrumentErrors {
    pub p: ParamVector,
}

impl InstrumentErrors {
    pub fn new(p: ParamVector) -> Self {
        InstrumentErrors { p }
    }

    pub fn get(&self, param: Param) -> f64 {
        self.p[param.index()]
    }

    pub fn accel_bias(&self) -> Vector3<f64> {
        Vector3::new(
            self.get(Param::BAx),
            self.get(Param::BAy),
            self.get(Param::BAz),
        )
    }

    pub fn gyro_bias(&self) -> Vector3<f64> {
        Vector3::new(
            self.get(Param::BGx),
            self.get(Param::BGy),
            self.get(Param::BGz),
        )
    }

    /// diag(s_a) + Γ_a (the accelerometer error matrix, without identity).
    pub fn accel_matrix(&self) -> Matrix3<f64> {
        use Param::*;
        Matrix3::new(
            self.get(SAx),
            0.0,
            0.0,
            self.get(GammaAYx),
            self.get(SAy),
            0.0,
            self.get(GammaAZx),
            self.get(GammaAZy),
            self.get(SAz),
        )
    }

    /// diag(s_g) + Γ_g (the gyro error matrix, without identity).
    pub fn gyro_matrix(&self) -> Matrix3<f64> {
        use Param::*;
        Matrix3::new(
            self.get(SGx),
            self.get(GammaGXy),
            self.get(GammaGXz),
            self.get(GammaGYx),
            self.get(SGy),
            self.get(GammaGYz),
            self.get(GammaGZx),
            self.get(GammaGZy),
            self.get(SGz),
        )
    }

    /// Proof-mass offsets ρ in docs/model.md order (xy, xz, yx, yz, zx, zy).
    pub fn rho(&self) -> [f64; 6] {
        let i = Param::RhoXy.index();
        [
            self.p[i],
            self.p[i + 1],
            self.p[i + 2],
            self.p[i + 3],
            self.p[i + 4],
            self.p[i + 5],
        ]
    }

    /// Size effect split into its two integrable parts: `quad` holds the
    /// (integrated) centripetal products ∫ω_iω_j dt, `ddot` the integrated
    /// angular acceleration ∫ω̇ dt = Δω (integration by parts).
    pub fn size_effect(&self, quad: &RateProducts, d_rate: &Vector3<f64>) -> Vector3<f64> {
        size_effect_jacobian(quad, d_rate)
            * nalgebra::SVector::<f64, 6>::from_row_slice(&self.rho())
    }
}

/// Integrated products of body rates over an interval: ∫ω_xω_y, ∫ω_xω_z, ∫ω_yω_z.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RateProducts {
    pub xy: f64,
    pub xz: f64,
    pub yz: f64,
}

impl RateProducts {
    /// Products of a constant rate over duration dt.
    pub fn constant(w: &Vector3<f64>, dt: f64) -> Self {
        RateProducts {
            xy: w.x * w.y * dt,
            xz: w.x * w.z * dt,
            yz: w.y * w.z * dt,
        }
    }
}

/// ∂Δf_size/∂ρ as a 3×6 matrix for integrated products and rate change.
pub fn size_effect_jacobian(
    quad: &RateProducts,
    d_rate: &Vector3<f64>,
) -> nalgebra::SMatrix<f64, 3, 6> {
    let mut m = nalgebra::SMatrix::<f64, 3, 6>::zeros();
    // Δf_x = ρ_xy(ω_xω_y − ω̇_z) + ρ_xz(ω_xω_z + ω̇_y)
    m[(0, 0)] = quad.xy - d_rate.z;
    m[(0, 1)] = quad.xz + d_rate.y;
    // Δf_y = ρ_yx(ω_yω_x + ω̇_z) + ρ_yz(ω_yω_z − ω̇_x)
    m[(1, 2)] = quad.xy + d_rate.z;
    m[(1, 3)] = quad.yz - d_rate.x;
    // Δf_z = ρ_zx(ω_zω_x − ω̇_y) + ρ_zy(ω_zω_y + ω̇_x)
    m[(2, 4)] = quad.xz - d_rate.y;
    m[(2, 5)] = quad.yz + d_rate.x;
    m
}

/// What is wrong with a unit file.
#[derive(Debug, thiserror::Error)]
pub enum UnitFileError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("unknown unit '{0}': not a file, and not a preset (presets: nav, mems, ideal)")]
    Unknown(String),
}

impl UnitSpec {
    /// A preset name (`nav`, `mems`, `ideal`) or the path of a unit file.
    pub fn load(arg: &str) -> Result<UnitSpec, UnitFileError> {
        if let Some(p) = UnitSpec::preset(arg) {
            return Ok(p);
        }
        let path = std::path::Path::new(arg);
        if !path.exists() {
            return Err(UnitFileError::Unknown(arg.to_string()));
        }
        let text = crate::file_error::read_text(path)?;
        UnitSpec::from_toml_str(&text, arg)
    }

    /// Unit file: `preset` (base, default `nav`), `name`, `alignment`
    /// (`self-align` | `bench-heading`), `bench_heading_sigma`, `noise`
    /// (bool), `[noise] vrw, arw` (and the [`NoiseTerms`] keys), `[prior]` by group key (`b_a`, …) or
    /// parameter name, `[truth]` by parameter name. Numbers are SI; strings
    /// carry a unit, e.g. `"100 ug"`, `"0.02 deg/h"`.
    pub fn from_toml_str(text: &str, path: &str) -> Result<UnitSpec, UnitFileError> {
        unit_file::UnitFile::from_toml_str(text, path)?.into_unit(path)
    }
}

/// Inverts the error model sample by sample: the increments an error-free
/// unit would have output, given estimated errors (size effect included,
/// with ∫ω̇ taken as the change of the mean rate between samples).
#[derive(Debug, Clone)]
pub struct Compensator {
    errors: InstrumentErrors,
    inv_accel: Matrix3<f64>,
    inv_gyro: Matrix3<f64>,
    prev_rate: Option<Vector3<f64>>,
}

/// A compensation that cannot be inverted: I + diag(s) + Γ of the
/// accelerometers or gyros is singular (e.g. a scale-factor error of −1).
#[derive(Debug, thiserror::Error)]
#[error("the {triad} compensation matrix I + diag(s) + Γ is singular (smallest singular value {smallest:.3e}, largest {largest:.3e}): the estimates cannot be inverted")]
pub struct SingularCompensation {
    pub triad: &'static str,
    pub smallest: f64,
    pub largest: f64,
}

impl Compensator {
    /// As [`Compensator::new`], refusing a singular (or numerically
    /// singular: reciprocal condition below 1e-9) compensation matrix.
    pub fn try_new(errors: InstrumentErrors) -> Result<Self, SingularCompensation> {
        for (triad, m) in [
            ("accelerometer", errors.accel_matrix()),
            ("gyro", errors.gyro_matrix()),
        ] {
            let sv = (Matrix3::identity() + m).singular_values();
            let (smallest, largest) = (sv.min(), sv.max());
            if smallest.is_nan() || smallest <= 1e-9 * largest {
                return Err(SingularCompensation {
                    triad,
                    smallest,
                    largest,
                });
            }
        }
        Ok(Compensator::new(errors))
    }

    pub fn new(errors: InstrumentErrors) -> Self {
        let inv = |m: Matrix3<f64>| {
            (Matrix3::identity() + m)
                .try_inverse()
                .unwrap_or_else(Matrix3::identity)
        };
        Compensator {
            inv_accel: inv(errors.accel_matrix()),
            inv_gyro: inv(errors.gyro_matrix()),
            errors,
            prev_rate: None,
        }
    }

    pub fn apply(&mut self, s: &crate::io::ImuSample) -> crate::io::ImuSample {
        let dtheta = self.inv_gyro * (s.dtheta - self.errors.gyro_bias() * s.dt);
        let rate = dtheta / s.dt;
        let d_rate = rate - self.prev_rate.unwrap_or(rate);
        self.prev_rate = Some(rate);
        let quad = RateProducts {
            xy: dtheta.x * dtheta.y / s.dt,
            xz: dtheta.x * dtheta.z / s.dt,
            yz: dtheta.y * dtheta.z / s.dt,
        };
        let dv = self.inv_accel
            * (s.dv - self.errors.accel_bias() * s.dt - self.errors.size_effect(&quad, &d_rate));
        crate::io::ImuSample {
            t: s.t,
            dt: s.dt,
            dtheta,
            dv,
        }
    }
}
