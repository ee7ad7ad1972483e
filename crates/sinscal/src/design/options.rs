//! What a design request asks for: the objective, the excluded groups, the
//! seed and cap, and the stages reported to a progress bar.

use super::error::DesignError;
use crate::calibration::CalibrationOptions;
use crate::imu::Group;

/// What the objective measures, over the included parameters, in σ/prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The largest σ/prior.
    Worst,
    /// The geometric mean of the marginal posterior's principal σ/prior
    /// (det of the included parameters' covariance, prior-scaled).
    DOptimal,
    /// The RMS of σ/prior (A-optimal with weights 1/prior²).
    Weighted,
}

impl Objective {
    pub fn parse(name: &str) -> Result<Objective, DesignError> {
        match name {
            "worst" => Ok(Objective::Worst),
            "d-optimal" => Ok(Objective::DOptimal),
            "weighted" => Ok(Objective::Weighted),
            _ => Err(DesignError::UnknownObjective { name: name.into() }),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Objective::Worst => "worst",
            Objective::DOptimal => "d-optimal",
            Objective::Weighted => "weighted",
        }
    }
}

/// A parameter group by its key (`s_a`, `b_g`, …).
pub fn parse_group(name: &str) -> Result<Group, DesignError> {
    Group::BASE
        .iter()
        .copied()
        .find(|g| g.key() == name)
        .ok_or_else(|| DesignError::UnknownGroup { name: name.into() })
}

/// Progress of the slow stages, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Candidates,
    Search,
}

#[derive(Debug, Clone)]
pub struct DesignOptions {
    pub objective: Objective,
    pub exclude: Vec<Group>,
    pub seed: u64,
    pub calibration: CalibrationOptions,
    /// When set, no included parameter may end above this factor times
    /// its σ in the default plan (a constraint the search meets first).
    pub cap_vs_default: Option<f64>,
    /// Seeded random starts of the exchange besides the greedy one.
    pub restarts: usize,
}
