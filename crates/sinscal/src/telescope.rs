//! The "telescopic" state (docs/model.md §5): one 7-state navigation-error
//! block per operation, then the constants. From A. V. Derevyankin, A. I.
//! Matasov, "«Телескопическая» система в задаче калибровки бесплатформенных
//! инерциальных навигационных систем" ("A 'telescopic' system in the problem
//! of calibrating strapdown inertial navigation systems"), manuscript
//! received by the editors on 18 April 2011.
//!
//! ```text
//! X = (x_1, …, x_K, p[, δg])      n = 7K + n_p (+1 with the gravity measurement)
//! ```
//!
//! n_p is the number of instrument parameters of the unit's
//! [`crate::imu::TermSet`] (27, 31 or 46), the first n_p of
//! [`Param::ALL`].
//!
//! On operation k only x_k moves; every other block is constant; p is
//! constant. Because x_k is constant before its operation, x_k(T_0) =
//! x_k(T_{k−1}) = L_k c + w_k, so P0 = [L P_c Lᵀ + W, L P_c; P_c Lᵀ, P_c].
//!
//! Filters work in scaled coordinates X = D·X̃ (D = diag of the scales
//! below): the prior variances span ~10 orders of magnitude in SI.

use std::ops::Range;

use crate::earth::WGS84_OMEGA;
use nalgebra::{SMatrix, SVector};

use crate::imu::{Param, ParamVector, TermSet, N_MAX, N_PARAMS};

/// Size of one operation's navigation-error block.
pub const NX: usize = 7;
/// Number of constants (27 parameters + δg; where δg sits is
/// [`Layout::dg_column`]).
pub const NC: usize = N_PARAMS + 1;
/// Number of constants of the 31-parameter model (+ δg).
pub const NC_31: usize = 31 + 1;
/// Number of constants of the 46-parameter model (+ δg).
pub const NC_46: usize = N_MAX + 1;

/// The navigation-error states of one block, in block order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavState {
    /// Position error East (m).
    DxE,
    /// Position error North (m).
    DxN,
    /// Velocity error East (m/s).
    DvE,
    /// Velocity error North (m/s).
    DvN,
    /// Attitude error about East (rad), C̃ = (I − [φ×])C.
    PhiE,
    /// Attitude error about North (rad).
    PhiN,
    /// Attitude error about Up (rad).
    PhiU,
}

impl NavState {
    pub const ALL: [NavState; NX] = [
        NavState::DxE,
        NavState::DxN,
        NavState::DvE,
        NavState::DvN,
        NavState::PhiE,
        NavState::PhiN,
        NavState::PhiU,
    ];
    pub const fn index(self) -> usize {
        self as usize
    }
    pub const fn name(self) -> &'static str {
        BLOCK_NAMES[self as usize]
    }
    pub const fn unit(self) -> &'static str {
        BLOCK_UNITS[self as usize]
    }
}

/// Block indices of the states, for matrix indexing.
pub const DX_E: usize = NavState::DxE.index();
pub const DX_N: usize = NavState::DxN.index();
pub const DV_E: usize = NavState::DvE.index();
pub const DV_N: usize = NavState::DvN.index();
pub const PHI_E: usize = NavState::PhiE.index();
pub const PHI_N: usize = NavState::PhiN.index();
pub const PHI_U: usize = NavState::PhiU.index();

pub type Mat7 = SMatrix<f64, NX, NX>;
pub type Mat7C<const C: usize = NC> = SMatrix<f64, NX, C>;
pub type RowC<const C: usize = NC> = SMatrix<f64, 1, C>;
pub type VecC<const C: usize = NC> = SVector<f64, C>;
pub type Vec7 = SVector<f64, NX>;

/// Names of the block components, in order.
pub const BLOCK_NAMES: [&str; NX] = ["dx_E", "dx_N", "dV_E", "dV_N", "phi_E", "phi_N", "phi_U"];
pub const BLOCK_UNITS: [&str; NX] = ["m", "m", "m/s", "m/s", "rad", "rad", "rad"];

/// Names and positions of the telescopic state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub operations: usize,
    /// δg (site-gravity error) is a state: the gravity measurement is on.
    pub gravity: bool,
    /// Which instrument parameters are states.
    pub terms: TermSet,
}

impl Layout {
    /// Column of δg in the model's constants when there are `c` of them
    /// (always the last: after the parameters).
    pub const fn dg_column(c: usize) -> usize {
        c - 1
    }

    /// The 27-parameter layout.
    pub fn new(operations: usize, gravity: bool) -> Self {
        Layout::with_terms(operations, gravity, TermSet::Base)
    }
    pub fn with_terms(operations: usize, gravity: bool, terms: TermSet) -> Self {
        Layout {
            operations,
            gravity,
            terms,
        }
    }
    /// Number of instrument parameters (27, 31 or 46).
    pub fn n_params(&self) -> usize {
        self.terms.n_params()
    }
    /// Number of constants (the parameters, + δg with the gravity measurement).
    pub fn n_const(&self) -> usize {
        self.n_params() + usize::from(self.gravity)
    }
    /// Position of δg among the constants (after the parameters).
    pub fn dg_const(&self) -> usize {
        self.n_params()
    }
    /// Total state dimension.
    pub fn n(&self) -> usize {
        NX * self.operations + self.n_const()
    }
    pub fn block(&self, k: usize) -> Range<usize> {
        NX * k..NX * (k + 1)
    }
    pub fn constants(&self) -> Range<usize> {
        NX * self.operations..self.n()
    }
    pub fn param(&self, p: Param) -> usize {
        NX * self.operations + p.index()
    }
    /// State index of δg, when it is a state.
    pub fn dg(&self) -> Option<usize> {
        self.gravity.then(|| NX * self.operations + self.dg_const())
    }
    /// `x3.dV_E`, `b_ax`, `dg`.
    pub fn name(&self, i: usize) -> String {
        let c0 = NX * self.operations;
        if i < c0 {
            format!("x{}.{}", i / NX + 1, BLOCK_NAMES[i % NX])
        } else if i - c0 < self.n_params() {
            Param::ALL[i - c0].name().to_string()
        } else {
            "dg".to_string()
        }
    }
    pub fn unit(&self, i: usize) -> &'static str {
        let c0 = NX * self.operations;
        if i < c0 {
            BLOCK_UNITS[i % NX]
        } else if i - c0 < self.n_params() {
            Param::ALL[i - c0].unit()
        } else {
            "m/s^2"
        }
    }
}

/// Prior of the constants and the scales of everything (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Scaling {
    /// Prior σ of the constants: the parameters, then δg (always present
    /// here, whether or not it is a state).
    pub const_sigma: Vec<f64>,
    /// Scale of each block component.
    pub block_scale: [f64; NX],
}

impl Scaling {
    /// Scales from the prior: δx 1 m, δV 1 cm/s, tilts from the accelerometer
    /// bias prior, heading from the gyro bias prior or the bench σ.
    pub fn new(
        prior_sigma: &ParamVector,
        gravity_sigma: f64,
        g: f64,
        lat_rad: f64,
        bench_sigma: f64,
    ) -> Self {
        Scaling::with_terms(
            prior_sigma,
            TermSet::Base,
            gravity_sigma,
            g,
            lat_rad,
            bench_sigma,
        )
    }

    /// [`Scaling::new`] for the parameters of `terms`.
    pub fn with_terms(
        prior_sigma: &ParamVector,
        terms: TermSet,
        gravity_sigma: f64,
        g: f64,
        lat_rad: f64,
        bench_sigma: f64,
    ) -> Self {
        let n = terms.n_params();
        let mut const_sigma = vec![0.0; n + 1];
        const_sigma[..n].copy_from_slice(&prior_sigma.as_slice()[..n]);
        const_sigma[n] = gravity_sigma;
        let tilt = (prior_sigma[Param::BAx.index()] / g).max(1e-6);
        let heading = (prior_sigma[Param::BGx.index()] / (WGS84_OMEGA * lat_rad.cos()))
            .max(bench_sigma)
            .max(1e-6);
        Scaling {
            const_sigma,
            block_scale: [1.0, 1.0, 1e-2, 1e-2, tilt, tilt, heading],
        }
    }
}

impl Scaling {
    /// The scaled velocity measurement `z = (h_E·x̃[δV_E], h_N·x̃[δV_N]) + r`.
    pub fn velocity_h(&self) -> [f64; 2] {
        [self.block_scale[DV_E], self.block_scale[DV_N]]
    }
}
