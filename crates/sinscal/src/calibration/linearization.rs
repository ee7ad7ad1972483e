//! Whether one linearization pass is enough: the envelope of instrument
//! errors in which the one-pass calibration was validated, and the check
//! of a unit's prior and of an estimate against it.
//!
//! The error model is linear in the instrument errors; what it drops is of
//! second order in them (attitude errors of turns and of long rests,
//! products of scale factors and misalignments). On the `nav` preset one
//! pass is within 0.02 σ RMS of the calibration iterated to convergence
//! (`tests/study_nominal.rs`) and its normalized errors are standard normal
//! (`tests/filter_consistency.rs`). On the `mems` preset (priors 30 to 500 times
//! the nav unit's) one pass gives normalized errors of 5 to 9 on some
//! parameters while its innovation test still passes: the residual it leaves
//! is absorbed by the parameters, so the innovations cannot show it.
//! Hence this check, on the sizes of the errors themselves.

use crate::imu::{Param, ParamVector, UnitSpec};

/// Half-width of the envelope, in the nav preset's prior σ. The dropped
/// terms grow with the square of the errors, so a unit up to twice the nav
/// unit's errors keeps them under 4 × 0.02 σ ≈ 0.1 σ RMS.
pub const ONE_PASS_ENVELOPE: f64 = 2.0;

/// The most passes an automatic iteration takes before it fails
/// ([`super::CalibrationError::NoConvergence`]); the MEMS preset converges
/// in 3 to 5 (`tests/filter_consistency.rs`).
pub const AUTO_MAX_ITERATIONS: usize = 10;

/// Where a unit and an estimate stand against the one-pass envelope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearization {
    /// Largest ratio of the unit's prior σ to the nav preset's, and its
    /// parameter.
    pub prior_ratio: f64,
    pub prior_worst: Param,
    /// Largest |estimate| over three of the nav preset's prior σ (an
    /// estimate at the edge of a 3σ draw from the nav prior gives 1), and
    /// its parameter.
    pub estimate_ratio: f64,
    pub estimate_worst: Param,
    /// The estimate comes from passes iterated to convergence (every
    /// parameter's last change below the tolerance), which stands whatever
    /// the ratios.
    pub converged: bool,
    /// The automatic iteration was not taken because the first estimate
    /// lies beyond [`super::file::MAX_PLAUSIBLE_PRIOR_SIGMAS`] prior σ:
    /// data that no working unit gives, not an estimate to compensate with.
    pub implausible_first: bool,
}

/// The nav preset's prior σ of every parameter (46 terms), the reference
/// of the envelope.
fn reference_sigma() -> ParamVector {
    UnitSpec::preset("nav-46")
        .expect("built-in preset")
        .prior_sigma
}

/// The largest of `value(p) / reference σ(p)` over the unit's parameters.
fn largest_ratio(unit: &UnitSpec, value: impl Fn(usize) -> f64) -> (f64, Param) {
    let reference = reference_sigma();
    let mut worst = (0.0, unit.terms.params()[0]);
    for &p in unit.terms.params() {
        let i = p.index();
        let r = value(i) / reference[i];
        // A NaN compares false: such a unit fails its prior check first.
        if r > worst.0 {
            worst = (r, p);
        }
    }
    worst
}

impl Linearization {
    /// The prior's ratio alone (no estimate yet).
    pub fn prior_ratio(unit: &UnitSpec) -> (f64, Param) {
        largest_ratio(unit, |i| unit.prior_sigma[i])
    }

    /// Whether a unit's prior lies inside the envelope: if so one pass is
    /// expected to be enough, and the estimate decides.
    pub fn prior_inside(unit: &UnitSpec) -> bool {
        Self::prior_ratio(unit).0 <= ONE_PASS_ENVELOPE
    }

    /// The unit's prior and an estimate against the envelope.
    pub fn check(unit: &UnitSpec, estimate: &ParamVector) -> Linearization {
        let (prior_ratio, prior_worst) = Self::prior_ratio(unit);
        let (estimate_ratio, estimate_worst) = largest_ratio(unit, |i| estimate[i].abs() / 3.0);
        Linearization {
            prior_ratio,
            prior_worst,
            estimate_ratio,
            estimate_worst,
            converged: false,
            implausible_first: false,
        }
    }

    /// Whether one pass is enough: the prior and the estimate inside the
    /// envelope.
    pub fn one_pass_enough(&self) -> bool {
        self.prior_ratio <= ONE_PASS_ENVELOPE && self.estimate_ratio <= ONE_PASS_ENVELOPE
    }

    /// Whether the passes taken were enough: iterated to convergence, or
    /// one pass inside the envelope.
    pub fn passes_enough(&self) -> bool {
        self.converged || self.one_pass_enough()
    }

    /// Why the estimate is not to be trusted (one pass outside the
    /// envelope), for a warning; `None` when the passes were enough.
    pub fn outside(&self) -> Option<String> {
        if self.passes_enough() {
            return None;
        }
        let (what, ratio, p) = if self.prior_ratio > ONE_PASS_ENVELOPE {
            ("the prior σ", self.prior_ratio, self.prior_worst)
        } else {
            (
                "the estimate over 3",
                self.estimate_ratio,
                self.estimate_worst,
            )
        };
        Some(format!(
            "{what} of {} is {ratio:.1} times the nav preset's prior σ (one pass is validated up to {ONE_PASS_ENVELOPE}): the linear model's second-order terms are not negligible, and a one-pass estimate and its σ are not to be trusted{}",
            p.name(),
            if self.implausible_first {
                format!(
                    "; it was not iterated on: a first estimate exceeds {} prior σ, which no working unit gives (a spike, a wrong plan or unit?)",
                    super::file::MAX_PLAUSIBLE_PRIOR_SIGMAS
                )
            } else {
                String::new()
            }
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_fall_on_their_side_of_the_envelope() {
        for name in ["nav", "nav-31", "nav-46", "ideal"] {
            let u = UnitSpec::preset(name).unwrap();
            assert!(Linearization::prior_inside(&u), "{name}");
        }
        for name in ["mems", "mems-31", "mems-46"] {
            let u = UnitSpec::preset(name).unwrap();
            let (r, p) = Linearization::prior_ratio(&u);
            // b_g: 10 °/h against 0.02 °/h.
            assert!(r > 100.0, "{name}: {r} ({})", p.name());
        }
    }

    #[test]
    fn a_large_estimate_on_a_nav_prior_leaves_the_envelope() {
        let u = UnitSpec::preset("nav").unwrap();
        let mut e = ParamVector::zeros();
        let i = Param::BASE[0].index();
        // 3σ of the nav prior: ratio 1, inside; 7σ: ratio 7/3 > 2, outside.
        e[i] = 3.0 * u.prior_sigma[i];
        assert!(Linearization::check(&u, &e).one_pass_enough());
        e[i] = 7.0 * u.prior_sigma[i];
        let c = Linearization::check(&u, &e);
        assert!(!c.one_pass_enough());
        assert_eq!(c.estimate_worst, Param::BASE[0]);
        assert!(c.outside().unwrap().contains(Param::BASE[0].name()));
        // Iterated to convergence it stands.
        let iterated = Linearization {
            converged: true,
            ..c
        };
        assert!(iterated.passes_enough() && iterated.outside().is_none());
    }
}
