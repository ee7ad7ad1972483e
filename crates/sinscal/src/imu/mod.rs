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

mod errors;
mod load;
mod param;
mod preset;
mod unit;
pub mod unit_file;

pub use errors::{size_effect_jacobian, InstrumentErrors, RateProducts};
pub use param::{Group, Param, ParamVector, TermSet, N_MAX, N_PARAMS};
pub use preset::{sigma_from_groups, PRESETS};
pub use unit::{AlignmentMode, NoiseTerms, SensorRange, UnitSpec};
pub use unit_file::UnitFileError;
