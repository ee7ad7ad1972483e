//! The parameters: `Param` (name, unit, group), the groups, and the term
//! sets of 27, 31 or 46.

use nalgebra::SVector;

use crate::units::Dimension;

/// Number of instrument parameters of the base model (the 27).
pub const N_PARAMS: usize = 27;
/// Number of parameters of the full extended model (all terms).
pub const N_MAX: usize = 46;

/// Every parameter as a fixed-size vector in SI, ordered as
/// [`Param::ALL`]; the first 27 are the base model ([`Param::BASE`]),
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
    pub const ALL: [Group; 12] = [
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
    pub const BASE: [Group; 7] = [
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
        !Group::BASE.contains(&self)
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
            pub const ALL: [Param; N_MAX] = [$(Param::$variant),*];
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
/// prefixes of [`Param::ALL`]), so a parameter's index is the same in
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
        &Param::ALL[..self.n_params()]
    }
    /// The extended groups the set adds to the base model.
    pub fn extended_groups(self) -> &'static [Group] {
        match self {
            TermSet::Base => &[],
            TermSet::Toolbox31 => &[Group::AccelQuadratic, Group::TimeOffset],
            TermSet::Full46 => &Group::ALL[7..],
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
    pub const BASE: [Param; N_PARAMS] = {
        let mut a = [Param::BAx; N_PARAMS];
        let mut i = 0;
        while i < N_PARAMS {
            a[i] = Param::ALL[i];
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
        Param::ALL.iter().copied().find(|p| p.name() == name)
    }
}
