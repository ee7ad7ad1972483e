//! A unit by preset name or unit file.

use super::unit::UnitSpec;
use super::unit_file::{self, UnitFileError};

impl UnitSpec {
    /// A preset name (see [`PRESETS`](super::PRESETS)) or the path of a unit file.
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
    /// (bool), `[noise] vrw, arw` (and the [`NoiseTerms`](super::NoiseTerms) keys), `[prior]` by group key (`b_a`, …) or
    /// parameter name, `[truth]` by parameter name. Numbers are SI; strings
    /// carry a unit, e.g. `"100 ug"`, `"0.02 deg/h"`.
    pub fn from_toml_str(text: &str, path: &str) -> Result<UnitSpec, UnitFileError> {
        unit_file::UnitFile::from_toml_str(text, path)?.into_unit(path)
    }
}
