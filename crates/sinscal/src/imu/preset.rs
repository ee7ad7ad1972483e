//! The built-in presets: prior σ per group, noise and alignment, and the
//! extended terms' priors a term set adds.

use super::param::{Group, Param, ParamVector, TermSet, N_PARAMS};
use super::unit::{AlignmentMode, NoiseTerms, SensorRange, UnitSpec};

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

/// Prior σ of the extended groups, SI, in [`Group::ALL`] order after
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
        let g = Param::ALL[i].group();
        Group::BASE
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
        for p in &Param::ALL[N_PARAMS..] {
            let i = p.index();
            if !terms.contains(*p) {
                self.prior_sigma[i] = 0.0;
            } else if !self.terms.contains(*p) {
                let k = Group::ALL[7..]
                    .iter()
                    .position(|g| *g == p.group())
                    .unwrap_or(0);
                self.prior_sigma[i] = table.1[k];
            }
        }
        self.terms = terms;
    }
}
