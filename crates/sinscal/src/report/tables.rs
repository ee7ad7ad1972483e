//! Table cells and text tables: the numbers shared by the HTML and
//! Markdown reports, and the plain-text tables the command line prints.

use std::fmt::Write as _;

use super::ParamRow;
use crate::analysis::Analysis;
use crate::calibration::{CalibrationResult, WeakDirection};
use crate::imu::{Group, Param, N_PARAMS};
use crate::original::OriginalResult;
use crate::units::Dimension;

/// `sig` significant digits; fixed notation for 1e-3 ≤ |x| < 1e6.
pub(super) fn fmt_sig(x: f64, sig: usize) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (sig as i32 - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.*e}", sig.saturating_sub(1))
    }
}

/// Escapes text for HTML element content and attribute values.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Escapes text for Markdown (inline and table cells): backslash before the
/// punctuation Markdown reads, newlines folded to spaces.
pub fn escape_markdown(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' | '`' | '*' | '_' | '[' | ']' | '<' | '>' | '|' | '#' | '!' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '&' => out.push_str("&amp;"),
            '\n' | '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// One parameter row converted to engineering units, as cell strings.
pub(super) struct RowCells {
    pub(super) group: Option<Group>,
    pub(super) name: String,
    pub(super) unit: &'static str,
    pub(super) prior: String,
    pub(super) truth: String,
    pub(super) estimate: String,
    pub(super) sigma: String,
    pub(super) ratio: String,
    pub(super) ratio_v: f64,
    pub(super) z: String,
    pub(super) z_v: Option<f64>,
    pub(super) original: String,
}

pub(super) const DASH: &str = "—";

pub(super) fn row_cells(r: &ParamRow) -> RowCells {
    let (unit, factor) = r.unit_dimension.engineering_unit();
    let eng = |v: f64| fmt_sig(v / factor, 4);
    let ratio_v = r.sigma / r.prior_sigma;
    let z_v = r.truth.map(|t| (r.estimate - t) / r.sigma);
    RowCells {
        group: Param::from_name(&r.name).map(Param::group),
        name: r.name.clone(),
        unit,
        prior: fmt_sig(r.prior_sigma / factor, 3),
        truth: r.truth.map_or(DASH.into(), eng),
        estimate: eng(r.estimate),
        sigma: fmt_sig(r.sigma / factor, 3),
        ratio: fmt_sig(ratio_v, 3),
        ratio_v,
        z: z_v.map_or(DASH.into(), |z| format!("{z:+.2}")),
        z_v,
        original: r.original.map_or(DASH.into(), eng),
    }
}

/// Well (σ/prior < 0.1) and poorly (> 0.5) determined counts.
pub(super) fn determination_summary(rows: &[ParamRow]) -> String {
    let ratios: Vec<f64> = rows.iter().map(|r| r.sigma / r.prior_sigma).collect();
    let well = ratios.iter().filter(|r| **r < 0.1).count();
    let poor = ratios.iter().filter(|r| **r > 0.5).count();
    format!(
        "{} parameters: {} well determined (σ/prior < 0.1), {} poorly determined (σ/prior > 0.5).",
        rows.len(),
        well,
        poor
    )
}

pub(super) const PARAM_HEADERS: [&str; 9] = [
    "parameter",
    "unit",
    "prior σ [unit]",
    "truth [unit]",
    "estimate [unit]",
    "σ [unit]",
    "σ/prior [1]",
    "error/σ [1]",
    "original [unit]",
];

// ---------------------------------------------------------------------------
// Plain-text tables (what the command line prints)
// ---------------------------------------------------------------------------

/// Engineering unit and SI-per-unit factor of a constant by index (δg last)
/// of the 27-parameter model.
pub fn constant_unit(i: usize) -> (&'static str, f64) {
    constant_unit_of(N_PARAMS, i)
}

/// [`constant_unit`] when the model has `n_params` parameters.
pub fn constant_unit_of(n_params: usize, i: usize) -> (&'static str, f64) {
    if i < n_params {
        Param::ALL[i].group().dimension().engineering_unit()
    } else {
        Dimension::Acceleration.engineering_unit()
    }
}

/// Engineering unit of a constant by name (δg, or anything else, as an
/// acceleration).
fn unit_by_name(name: &str) -> (&'static str, f64) {
    Param::from_name(name).map_or(Dimension::Acceleration.engineering_unit(), |p| {
        p.group().dimension().engineering_unit()
    })
}

/// Name of a constant by index (δg last).
fn constant_name(n_params: usize, i: usize) -> &'static str {
    if i < n_params {
        Param::ALL[i].name()
    } else {
        "dg"
    }
}

/// The weakest directions, one per line, indented.
pub fn weak_directions_text(weak: &[WeakDirection]) -> String {
    let mut o = String::from("weakest directions (prior-normalized):\n");
    for w in weak {
        let _ = writeln!(o, "  {}", w.describe());
    }
    o
}

/// Estimate, σ and prior σ of every constant, in engineering units.
pub fn estimate_table(r: &CalibrationResult) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<12} {:>12} {:>14} {:>12} {:>12}",
        "parameter", "unit", "estimate", "sigma", "prior sigma"
    );
    let np = r.layout.n_params();
    for i in 0..r.layout.n_const() {
        let (u, f) = constant_unit_of(np, i);
        let _ = writeln!(
            o,
            "{:<12} {:>12} {:>14.4} {:>12.4} {:>12.4}",
            constant_name(np, i),
            u,
            r.posterior.estimate[i] / f,
            r.posterior.sigma(i) / f,
            r.prior_sigma[i] / f
        );
    }
    o.push_str(&weak_directions_text(&r.weakest));
    o
}

/// The original algorithm's estimates (only the parameters it estimates).
pub fn original_table(r: &OriginalResult) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<12} {:>12} {:>14} {:>12}",
        "parameter", "unit", "estimate", "sigma"
    );
    for p in &r.selection.params {
        let (u, f) = constant_unit(p.index());
        if let Some((e, s)) = r.parameter(*p) {
            let _ = writeln!(
                o,
                "{:<12} {:>12} {:>14.4} {:>12.4}",
                p.name(),
                u,
                e / f,
                s / f
            );
        }
    }
    o
}

/// Prior σ, posterior σ and their ratio for one covariance analysis.
pub fn analysis_table(a: &Analysis) -> String {
    let mut o = String::new();
    match a.tau_s {
        Some(t) => {
            let _ = writeln!(o, "== tau = {t} s ==");
        }
        None => o.push_str("== plan as written ==\n"),
    }
    let _ = writeln!(
        o,
        "{:<12} {:>12} {:>12} {:>12} {:>9}",
        "parameter", "unit", "prior sigma", "post sigma", "ratio %"
    );
    for r in &a.rows {
        let (u, f) = unit_by_name(&r.name);
        let _ = writeln!(
            o,
            "{:<12} {:>12} {:>12.4} {:>12.4} {:>9.2}",
            r.name,
            u,
            r.prior_sigma / f,
            r.posterior_sigma / f,
            100.0 * r.ratio()
        );
    }
    o.push_str(&weak_directions_text(&a.weakest));
    o
}

/// Truth, estimate, σ, error/σ and the original's estimate per parameter
/// (a simulated calibration, where the truth is known).
pub fn truth_table(rows: &[ParamRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<12} {:>8} {:>12} {:>12} {:>10} {:>8} {:>12}",
        "parameter", "unit", "truth", "estimate", "sigma", "err/sig", "original"
    );
    for r in rows {
        let (u, f) = r.unit_dimension.engineering_unit();
        let truth = r.truth.unwrap_or(f64::NAN);
        let orig = r
            .original
            .map_or(DASH.to_string(), |v| format!("{:.4}", v / f));
        let _ = writeln!(
            o,
            "{:<12} {:>8} {:>12.4} {:>12.4} {:>10.4} {:>+8.2} {:>12}",
            r.name,
            u,
            truth / f,
            r.estimate / f,
            r.sigma / f,
            (r.estimate - truth) / r.sigma,
            orig
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_html_and_markdown() {
        assert_eq!(
            escape_html("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(escape_markdown("a|b_c\n*d*"), "a\\|b\\_c \\*d\\*");
    }

    #[test]
    fn numbers_are_short_and_signed() {
        assert_eq!(fmt_sig(0.0, 3), "0");
        assert_eq!(fmt_sig(123.456, 4), "123.5");
        assert_eq!(fmt_sig(-0.012345, 3), "-0.0123");
        assert_eq!(fmt_sig(1.5e-7, 3), "1.50e-7");
    }
}
