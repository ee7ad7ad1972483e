//! What the commands share to write and print: the folders settled before
//! a run, the input files no output may replace, progress on a terminal,
//! and the warnings of a result.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};

use sinscal::imu::Param;
use sinscal::io::output::{complete_interrupted_commit, settle_input};

/// Before a command reads or writes anything: finishes the commit a killed
/// run left in the folder of each of `files` (the inputs and output files)
/// and in each of `folders` (output folders), and prints the warning of a
/// commit journal taken as stale by its age. A refused journal is an error
/// naming it. (The library's readers and writers settle their folders too,
/// but have no one to show a warning to.)
pub fn settle(files: &[Option<&Path>], folders: &[Option<&Path>]) -> Result<()> {
    let mut warnings = Vec::new();
    for f in files.iter().flatten() {
        warnings.extend(settle_input(f)?);
    }
    for d in folders.iter().flatten() {
        warnings.extend(complete_interrupted_commit(d)?);
    }
    for w in warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// Input files of a run as `(path, what)`: no output may replace them.
pub type Inputs = Vec<(PathBuf, &'static str)>;

/// The plan file of a command, when given.
pub fn plan_input(plan: Option<&Path>) -> Inputs {
    plan.iter().map(|p| (p.to_path_buf(), "plan")).collect()
}

/// A unit argument that names a file (not a preset).
pub fn unit_input(unit: &str) -> Option<(PathBuf, &'static str)> {
    unit_file(unit).map(|p| (p.to_path_buf(), "unit file"))
}

/// The file a unit argument names, when it is not a preset.
pub fn unit_file(unit: &str) -> Option<&Path> {
    Some(Path::new(unit)).filter(|p| p.is_file())
}

/// `(path, what)` pairs as the library takes them.
pub fn refs<'a>(inputs: &'a [(PathBuf, &'static str)]) -> Vec<(&'a Path, &'static str)> {
    inputs.iter().map(|(p, w)| (p.as_path(), *w)).collect()
}

/// A spinner on a terminal only (hidden when stderr is not a TTY).
pub fn spinner(msg: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}

/// A progress bar with `template` on a terminal only.
pub fn progress_bar(template: &str, len: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// Warns about poorly observed parameters (δg, a nuisance, is left out).
pub fn warn_unobserved(n_params: usize, prior: &[f64], post: impl Fn(usize) -> f64) {
    for (i, &p) in prior.iter().enumerate().take(n_params) {
        if post(i) > 0.9 * p {
            let name = Param::ALL[i].name();
            eprintln!("warning: {name} is not observable in this plan (posterior σ = {:.0}% of the prior)", 100.0 * post(i) / p);
        }
    }
}

/// Warns, after a run that passed the checks, about the operations whose
/// heading the gyros cannot check against the plan (the orientation
/// check's bound is above its limit), so that the pass is not taken for a
/// checked heading.
pub fn warn_unchecked_headings(plan: &sinscal::plan::Plan, unit: &sinscal::imu::UnitSpec) {
    let bounds = sinscal::orientation::heading_bounds(plan, unit);
    let unchecked: Vec<_> = bounds.iter().filter(|b| !b.checked).collect();
    let Some(best) = unchecked
        .iter()
        .min_by(|a, b| a.sigma_deg.total_cmp(&b.sigma_deg))
    else {
        return;
    };
    let which = if unchecked.len() == bounds.len() {
        "any operation".to_string()
    } else {
        let ops: Vec<String> = unchecked.iter().map(|b| b.op.to_string()).collect();
        format!("operation(s) {}", ops.join(", "))
    };
    eprintln!(
        "warning: the gyros cannot check the plan's heading of {which}: with the prior '{}' the Earth rate gives it to σ ≥ {:.1}° (the check needs 5σ + {}° below {}°); a heading mislabelled in the plan went unnoticed (the up axes and the turns were checked)",
        unit.name,
        best.sigma_deg,
        sinscal::orientation::MOUNTING_TOLERANCE_DEG,
        sinscal::orientation::HEADING_CHECK_LIMIT_DEG
    );
}

/// `x` with `digits` significant digits: fixed point from 1e-3 to 1e4
/// (`0.00304`), else scientific (`3.4e-5`), so a small value never prints
/// as `0.0000`.
pub fn significant(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..4).contains(&e) {
        let decimals = (digits as i32 - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{:.*e}", digits - 1, x)
    }
}

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn significant_digits_never_round_to_zero() {
        assert_eq!(significant(3.4e-5, 2), "3.4e-5");
        assert_eq!(significant(0.0030, 2), "0.0030");
        assert_eq!(significant(0.003041, 3), "0.00304");
        assert_eq!(significant(12.345, 3), "12.3");
        assert_eq!(significant(0.0, 2), "0");
        assert_eq!(significant(-2.5e6, 2), "-2.5e6");
    }
}
