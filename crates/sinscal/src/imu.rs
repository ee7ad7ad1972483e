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
//!
//! Extended terms (docs/model.md §2b, optional per unit, chosen by a
//! [`TermSet`]): accelerometer quadratic k2_i·f_i², scale asymmetry
//! as_i·|f_i| and asg_i·|ω_i|, gyro g-sensitivity ω̃ += G f (3×3), and the
//! accelerometer–gyro time offset τ: the accelerometer increment labelled t
//! integrates f over (t − dt − τ, t − τ].

pub mod unit_file;

use nalgebra::{Matrix3, SVector, Vector3};

use crate::file_error::FileError;
use crate::units::Dimension;

/// Number of instrument parameters of the base model (the 27).
pub const N_PARAMS: usize = 27;
/// Number of parameters of the full extended model (all terms).
pub const N_MAX: usize = 46;

/// Every parameter as a fixed-size vector in SI, ordered as
/// [`Param::EXTENDED`]; the first 27 are the base model ([`Param::ALL`]),
/// entries of terms a unit does not have are zero.
pub type ParamVector = SVector<f64, N_MAX>;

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
    /// k2: f̃_i += k2_i f_i² (extended).
    AccelQuadratic,
    /// τ: the accelerometer lags the gyros by τ (extended).
    TimeOffset,
    /// as: f̃_i += as_i |f_i| (extended).
    AccelAsymmetry,
    /// asg: ω̃_i += asg_i |ω_i| (extended).
    GyroAsymmetry,
    /// G: ω̃ += G f (extended).
    GyroGSensitivity,
}

impl Group {
    /// Every group, base then extended, in parameter order.
    pub const EXTENDED: [Group; 12] = [
        Group::AccelBias,
        Group::AccelScale,
        Group::AccelMisalignment,
        Group::ProofMassOffset,
        Group::GyroBias,
        Group::GyroScale,
        Group::GyroMisalignment,
        Group::AccelQuadratic,
        Group::TimeOffset,
        Group::AccelAsymmetry,
        Group::GyroAsymmetry,
        Group::GyroGSensitivity,
    ];
    /// The groups of the base model (the 27).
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
            Group::AccelQuadratic => "k2",
            Group::TimeOffset => "tau_ga",
            Group::AccelAsymmetry => "as",
            Group::GyroAsymmetry => "asg",
            Group::GyroGSensitivity => "gs",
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
            Group::AccelQuadratic => "accelerometer quadratic terms",
            Group::TimeOffset => "accelerometer–gyro time offset",
            Group::AccelAsymmetry => "accelerometer scale asymmetry",
            Group::GyroAsymmetry => "gyro scale asymmetry",
            Group::GyroGSensitivity => "gyro g-sensitivity",
        }
    }

    pub fn dimension(self) -> Dimension {
        match self {
            Group::AccelBias => Dimension::Acceleration,
            Group::AccelScale | Group::GyroScale => Dimension::Ratio,
            Group::AccelMisalignment | Group::GyroMisalignment => Dimension::Angle,
            Group::ProofMassOffset => Dimension::Length,
            Group::GyroBias => Dimension::AngularRate,
            Group::AccelQuadratic => Dimension::InverseAcceleration,
            Group::TimeOffset => Dimension::Time,
            Group::AccelAsymmetry | Group::GyroAsymmetry => Dimension::Ratio,
            Group::GyroGSensitivity => Dimension::RatePerAcceleration,
        }
    }

    /// Whether the group belongs to the extended model.
    pub fn is_extended(self) -> bool {
        !Group::ALL.contains(&self)
    }
}

macro_rules! params {
    ($($variant:ident = $name:literal, $group:ident;)*) => {
        /// One instrument parameter: the 27 of the base model
        /// (docs/model.md §2 order), then the extended terms (§2b).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Param { $($variant),* }
        impl Param {
            /// Every parameter, base then extended, in state order.
            pub const EXTENDED: [Param; N_MAX] = [$(Param::$variant),*];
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
    K2x = "k2_x", AccelQuadratic;
    K2y = "k2_y", AccelQuadratic;
    K2z = "k2_z", AccelQuadratic;
    TauGa = "tau_ga", TimeOffset;
    AsX = "as_x", AccelAsymmetry;
    AsY = "as_y", AccelAsymmetry;
    AsZ = "as_z", AccelAsymmetry;
    AsgX = "asg_x", GyroAsymmetry;
    AsgY = "asg_y", GyroAsymmetry;
    AsgZ = "asg_z", GyroAsymmetry;
    GsXx = "gs_xx", GyroGSensitivity;
    GsXy = "gs_xy", GyroGSensitivity;
    GsXz = "gs_xz", GyroGSensitivity;
    GsYx = "gs_yx", GyroGSensitivity;
    GsYy = "gs_yy", GyroGSensitivity;
    GsYz = "gs_yz", GyroGSensitivity;
    GsZx = "gs_zx", GyroGSensitivity;
    GsZy = "gs_zy", GyroGSensitivity;
    GsZz = "gs_zz", GyroGSensitivity;
}

/// Which terms a unit's model has. The sets nest (their parameters are
/// prefixes of [`Param::EXTENDED`]), so a parameter's index is the same in
/// every set and the filters' constants are the first n parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum TermSet {
    /// The 27 of the base model.
    #[default]
    Base,
    /// 27 + accelerometer quadratic (3) + time offset (1): the 31 of the
    /// toolbox's turntable calibration.
    Toolbox31,
    /// Every term: 46.
    Full46,
}

impl TermSet {
    pub const ALL: [TermSet; 3] = [TermSet::Base, TermSet::Toolbox31, TermSet::Full46];

    /// Number of parameters.
    pub fn n_params(self) -> usize {
        match self {
            TermSet::Base => N_PARAMS,
            TermSet::Toolbox31 => 31,
            TermSet::Full46 => N_MAX,
        }
    }
    /// The parameters, in state order.
    pub fn params(self) -> &'static [Param] {
        &Param::EXTENDED[..self.n_params()]
    }
    /// The extended groups the set adds to the base model.
    pub fn extended_groups(self) -> &'static [Group] {
        match self {
            TermSet::Base => &[],
            TermSet::Toolbox31 => &[Group::AccelQuadratic, Group::TimeOffset],
            TermSet::Full46 => &Group::EXTENDED[7..],
        }
    }
    pub fn contains(self, p: Param) -> bool {
        p.index() < self.n_params()
    }
    pub fn has_group(self, g: Group) -> bool {
        !g.is_extended() || self.extended_groups().contains(&g)
    }
    /// The set whose extended groups are exactly `groups` (any order).
    pub fn from_groups(groups: &[Group]) -> Option<TermSet> {
        TermSet::ALL.into_iter().find(|t| {
            let e = t.extended_groups();
            e.len() == groups.len() && groups.iter().all(|g| e.contains(g))
        })
    }
    /// Suffix of the preset names (`nav-31`) and label in reports.
    pub fn label(self) -> &'static str {
        match self {
            TermSet::Base => "27",
            TermSet::Toolbox31 => "31",
            TermSet::Full46 => "46",
        }
    }
}

impl Param {
    /// The 27 parameters of the base model, in state order.
    pub const ALL: [Param; N_PARAMS] = {
        let mut a = [Param::BAx; N_PARAMS];
        let mut i = 0;
        while i < N_PARAMS {
            a[i] = Param::EXTENDED[i];
            i += 1;
        }
        a
    };

    /// Position in [`ParamVector`].
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn unit(self) -> &'static str {
        self.group().dimension().si_unit()
    }
    /// Any parameter (base or extended) by its file name.
    pub fn from_name(name: &str) -> Option<Param> {
        Param::EXTENDED.iter().copied().find(|p| p.name() == name)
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
    /// The sensors' stated measurement range (unit file `[range]`); the
    /// log checks use it instead of the range the plan implies.
    pub range: SensorRange,
    /// Which terms the model has (the 27 unless a preset or the unit file
    /// selects more).
    pub terms: TermSet,
}

/// Measurement range of the sensors, per axis, SI; `None`: not stated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorRange {
    /// Largest |ω| a gyro axis measures (rad/s).
    pub gyro_rate_rad_s: Option<f64>,
    /// Largest |f| an accelerometer axis measures (m/s²).
    pub accel_m_s2: Option<f64>,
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
pub const PRESETS: [&str; 7] = [
    "nav", "mems", "ideal", "nav-31", "nav-46", "mems-31", "mems-46",
];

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

const G0: f64 = crate::earth::STANDARD_GRAVITY;
const PPM: f64 = 1e-6;
/// µg/g² in s²/m.
const UG_PER_G2: f64 = 1e-6 / G0;
const DEG_H_PER_G: f64 = DEG_H / G0;

/// Prior σ of the extended groups, SI, in [`Group::EXTENDED`] order after
/// the base groups: k2, τ, as, asg, G. The reasons are in docs/model.md §2b.
const PRESET_EXTENDED_PRIORS: &[(&str, [f64; 5])] = &[
    // k2, tau_ga, as, asg, gs
    (
        "nav",
        [
            10.0 * UG_PER_G2,
            1e-3,
            10.0 * PPM,
            10.0 * PPM,
            0.01 * DEG_H_PER_G,
        ],
    ),
    (
        "mems",
        [
            100.0 * UG_PER_G2,
            1e-3,
            300.0 * PPM,
            300.0 * PPM,
            10.0 * DEG_H_PER_G,
        ],
    ),
    (
        "ideal",
        [
            10.0 * UG_PER_G2,
            1e-3,
            10.0 * PPM,
            10.0 * PPM,
            0.01 * DEG_H_PER_G,
        ],
    ),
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

/// Prior σ vector from one σ per base group (the extended entries zero).
pub fn sigma_from_groups(group_sigma: &[f64; 7]) -> ParamVector {
    ParamVector::from_fn(|i, _| {
        let g = Param::EXTENDED[i].group();
        Group::ALL
            .iter()
            .position(|x| *x == g)
            .map_or(0.0, |k| group_sigma[k])
    })
}

impl UnitSpec {
    /// A built-in preset by name (`nav`, `mems`, `ideal`, and `nav-31`,
    /// `nav-46`, `mems-31`, `mems-46` with the extended terms). The prior σ
    /// of a term the set does not have is 0 (the parameter does not exist).
    pub fn preset(name: &str) -> Option<UnitSpec> {
        let (base, terms) = match name.rsplit_once('-') {
            Some((b, "31")) if b != "ideal" => (b, TermSet::Toolbox31),
            Some((b, "46")) if b != "ideal" => (b, TermSet::Full46),
            _ => (name, TermSet::Base),
        };
        let priors = PRESET_PRIORS.iter().find(|p| p.0 == base)?;
        let noise = PRESET_NOISE.iter().find(|p| p.0 == base)?;
        let mut unit = UnitSpec {
            name: name.to_string(),
            prior_sigma: sigma_from_groups(&priors.1),
            vrw: noise.1,
            arw: noise.2,
            alignment: noise.3,
            bench_heading_sigma: 30.0 * ARCSEC,
            noise: noise.4,
            noise_terms: NoiseTerms::default(),
            range: SensorRange::default(),
            truth: if name == "ideal" {
                Some(ParamVector::zeros())
            } else {
                None
            },
            terms: TermSet::Base,
        };
        unit.select_terms(terms);
        Some(unit)
    }

    /// Gives the unit the term set `terms`: the prior σ of newly selected
    /// extended groups from its base preset's table (`nav` for a unit not
    /// named after a preset), 0 for the groups it no longer has.
    pub fn select_terms(&mut self, terms: TermSet) {
        let base = self.name.split('-').next().unwrap_or("nav");
        let table = PRESET_EXTENDED_PRIORS
            .iter()
            .find(|p| p.0 == base)
            .unwrap_or(&PRESET_EXTENDED_PRIORS[0]);
        for p in &Param::EXTENDED[N_PARAMS..] {
            let i = p.index();
            if !terms.contains(*p) {
                self.prior_sigma[i] = 0.0;
            } else if !self.terms.contains(*p) {
                let k = Group::EXTENDED[7..]
                    .iter()
                    .position(|g| *g == p.group())
                    .unwrap_or(0);
                self.prior_sigma[i] = table.1[k];
            }
        }
        self.terms = terms;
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

    fn vector(&self, first: Param) -> Vector3<f64> {
        let i = first.index();
        Vector3::new(self.p[i], self.p[i + 1], self.p[i + 2])
    }

    /// Accelerometer quadratic terms k2 (s²/m): f̃_i += k2_i f_i².
    pub fn accel_quadratic(&self) -> Vector3<f64> {
        self.vector(Param::K2x)
    }

    /// Accelerometer scale asymmetry: f̃_i += as_i |f_i|.
    pub fn accel_asymmetry(&self) -> Vector3<f64> {
        self.vector(Param::AsX)
    }

    /// Gyro scale asymmetry: ω̃_i += asg_i |ω_i|.
    pub fn gyro_asymmetry(&self) -> Vector3<f64> {
        self.vector(Param::AsgX)
    }

    /// Gyro g-sensitivity G (rad/s per m/s², row i = gyro i): ω̃ += G f.
    pub fn gyro_g_sensitivity(&self) -> Matrix3<f64> {
        let i = Param::GsXx.index();
        Matrix3::from_row_slice(&self.p.as_slice()[i..i + 9])
    }

    /// Accelerometer–gyro time offset τ (s): the accelerometer increment
    /// labelled t integrates f over (t − dt − τ, t − τ].
    pub fn time_offset(&self) -> f64 {
        self.get(Param::TauGa)
    }

    /// Whether any extended term is nonzero.
    pub fn has_extended(&self) -> bool {
        self.p.as_slice()[N_PARAMS..].iter().any(|v| *v != 0.0)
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
    #[error("unknown unit '{0}': not a file, and not a preset (presets: nav, mems, ideal, nav-31, nav-46, mems-31, mems-46)")]
    Unknown(String),
}

impl UnitSpec {
    /// A preset name (see [`PRESETS`]) or the path of a unit file.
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

    /// Unit file: `preset` (base, default `nav`), `name`, `terms` (the
    /// extended groups the model has: `[]`, `["k2", "tau_ga"]` or all of
    /// `k2, tau_ga, as, asg, gs`), `alignment`
    /// (`self-align` | `bench-heading`), `bench_heading_sigma`, `noise`
    /// (bool), `[noise] vrw, arw` (and the [`NoiseTerms`] keys), `[prior]` by group key (`b_a`, …) or
    /// parameter name, `[truth]` by parameter name. Numbers are SI; strings
    /// carry a unit, e.g. `"100 ug"`, `"0.02 deg/h"`.
    pub fn from_toml_str(text: &str, path: &str) -> Result<UnitSpec, UnitFileError> {
        unit_file::UnitFile::from_toml_str(text, path)?.into_unit(path)
    }
}
