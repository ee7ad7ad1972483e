//! The comparison study's outputs: text tables, CSV, and one chart per
//! parameter group (relative error against τ, log–log).

use std::fmt::Write as _;

use super::plots::{render_panel, PanelSpec, Series, SeriesStyle};
use crate::compare::StudyResult;
use crate::imu::{Group, Param};

/// A relative error as a percentage with sensible digits.
pub fn percent(x: f64) -> String {
    let p = 100.0 * x;
    if p >= 100.0 {
        format!("{p:.0}")
    } else if p >= 10.0 {
        format!("{p:.1}")
    } else {
        format!("{p:.2}")
    }
}

/// A table cell as a function of (window, parameter).
type CellValue<'a> = dyn Fn(usize, Param) -> Option<f64> + 'a;

/// The tables `sinscal compare` prints: the original algorithm's subset,
/// then per parameter and τ the filter's RMS error, its own σ and the
/// original's RMS error (% of prior σ), then the combinations.
pub fn compare_tables(r: &StudyResult) -> String {
    let mut o = String::new();
    let s = &r.selection;
    let _ = writeln!(
        o,
        "original algorithm estimates {} of 27: {}",
        s.params.len(),
        s.params
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(" ")
    );
    for a in &s.aliases {
        let _ = writeln!(o, "  fitted but only as a combination: {}", a.describe());
    }
    let _ = writeln!(
        o,
        "  (condition number of the fitted prior-scaled slope regressors {:.1}, limit {})",
        s.condition, s.max_condition
    );
    let tables: [(&str, &CellValue); 3] = [
        ("Kalman filter: RMS error, % of prior sigma", &|w, p| {
            Some(r.row(w, p).kf_rms_rel)
        }),
        ("Kalman filter: its own sigma, % of prior sigma", &|w, p| {
            Some(r.row(w, p).kf_sigma_rel)
        }),
        (
            "original algorithm: RMS error, % of prior sigma",
            &|w, p| r.row(w, p).original_rms_rel,
        ),
    ];
    for (title, value) in tables {
        let _ = writeln!(o, "\n{title} ({} runs)", r.runs);
        let _ = write!(o, "{:<12}", "tau (s)");
        for t in &r.taus {
            let _ = write!(o, " {:>8}", t);
        }
        o.push('\n');
        for p in Param::BASE {
            let _ = write!(o, "{:<12}", p.name());
            for w in 0..r.taus.len() {
                let cell = value(w, p).map_or("-".to_string(), percent);
                let _ = write!(o, " {cell:>8}");
            }
            o.push('\n');
        }
    }
    if !r.combinations.is_empty() {
        let _ = writeln!(
            o,
            "\ncombinations the original determines, RMS error % of prior sigma (KF / original)"
        );
        let per_tau = r.selection.aliases.len().max(1);
        for (i, c) in r.combinations.iter().enumerate() {
            if i % per_tau == 0 {
                let _ = write!(o, "tau {:>6} s:", c.tau);
            }
            let _ = write!(
                o,
                "  {}: {} / {}",
                c.name,
                percent(c.kf_rms_rel),
                percent(c.original_rms_rel)
            );
            if (i + 1) % per_tau == 0 {
                o.push('\n');
            }
        }
    }
    o
}

/// The study as CSV: one row per (τ, parameter), relative values.
pub fn compare_csv(r: &StudyResult) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "tau_s",
        "parameter",
        "si_unit",
        "prior_sigma_si",
        "kf_rms_rel",
        "kf_sigma_rel",
        "original_rms_rel",
    ])?;
    for row in &r.rows {
        let p = row.param;
        w.write_record([
            format!("{}", row.tau),
            p.name().to_string(),
            p.unit().to_string(),
            format!("{:e}", r.prior_sigma[p.index()]),
            format!("{:e}", row.kf_rms_rel),
            format!("{:e}", row.kf_sigma_rel),
            row.original_rms_rel
                .map_or(String::new(), |v| format!("{v:e}")),
        ])?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8(bytes).expect("CSV of ASCII and numbers"))
}

/// One chart per parameter group, named `compare-<group key>.svg`: per
/// parameter (one colour each) the filter's RMS error (line with dots), the
/// filter's σ (dashed) and the original's RMS error (triangles), in % of
/// the prior σ against τ on log axes.
pub fn compare_charts(r: &StudyResult) -> Vec<(String, String)> {
    Group::BASE
        .iter()
        .map(|&group| {
            let mut series = Vec::new();
            for (k, p) in Param::BASE
                .iter()
                .filter(|p| p.group() == group)
                .enumerate()
            {
                let points = |f: &dyn Fn(usize) -> Option<f64>| -> Vec<(f64, f64)> {
                    r.taus
                        .iter()
                        .enumerate()
                        .filter_map(|(w, &t)| f(w).map(|v| (t, 100.0 * v)))
                        .collect()
                };
                let styled = |label: String, points, style| Series {
                    label,
                    points,
                    color: Some(k),
                    style,
                };
                series.push(styled(
                    format!("{} KF", p.name()),
                    points(&|w| Some(r.row(w, *p).kf_rms_rel)),
                    SeriesStyle::LineDots,
                ));
                series.push(styled(
                    String::new(),
                    points(&|w| Some(r.row(w, *p).kf_sigma_rel)),
                    SeriesStyle::Dashed,
                ));
                let orig = points(&|w| r.row(w, *p).original_rms_rel);
                if !orig.is_empty() {
                    series.push(styled(
                        format!("{} original", p.name()),
                        orig,
                        SeriesStyle::Triangles,
                    ));
                }
            }
            let spec = PanelSpec {
                title: format!(
                    "{}: {} runs, unit {} (dots: KF RMS, dashed: KF σ, triangles: original RMS)",
                    group.title(),
                    r.runs,
                    r.unit_name
                ),
                x_desc: "navigation time after each turn τ [s]".into(),
                y_desc: "error / prior σ [%]".into(),
                x_log: true,
                y_log: true,
                x_marks: r.taus.clone(),
                y_shared: None,
                legend_px: 170,
                line_px: 2,
                size: (900, 520),
                series,
            };
            (format!("compare-{}.svg", group.key()), render_panel(&spec))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::{Row, StudyModel};
    use crate::imu::ParamVector;
    use crate::original::Selection;
    use crate::report::plots::svg_read;

    const TAU: [f64; 4] = [30.0, 120.0, 600.0, 1800.0];

    /// Relative errors from 10 % at the shortest τ down to 0.1 % at the
    /// longest; the original estimates every other parameter.
    fn study() -> StudyResult {
        let rows = TAU
            .iter()
            .enumerate()
            .flat_map(|(w, &tau)| {
                Param::BASE.iter().map(move |&param| {
                    let v = 0.1
                        * 0.01f64.powf(w as f64 / 3.0)
                        * (1.0 + 0.05 * (param.index() % 3) as f64);
                    Row {
                        tau,
                        param,
                        kf_rms_rel: v,
                        kf_sigma_rel: 0.9 * v,
                        original_rms_rel: (param.index() % 2 == 0).then_some(2.0 * v),
                    }
                })
            })
            .collect();
        StudyResult {
            taus: TAU.to_vec(),
            runs: 8,
            seed: 1,
            plan_name: "default".into(),
            unit_name: "nav".into(),
            model: StudyModel::PerRun,
            nominal_check: None,
            prior_sigma: ParamVector::from_element(1.0),
            selection: Selection {
                fitted: Vec::new(),
                params: Vec::new(),
                aliases: Vec::new(),
                pivots: Vec::new(),
                condition: 1.0,
                max_condition: 1e6,
            },
            rows,
            combinations: Vec::new(),
            per_run: Vec::new(),
        }
    }

    #[test]
    fn compare_charts_label_each_tau_and_fit_their_curves() {
        let charts = compare_charts(&study());
        assert_eq!(charts.len(), Group::BASE.len());
        for (name, svg) in &charts {
            let r = svg_read::assert_reads_well(svg, true, true, 170);
            for t in TAU {
                let label = format!("{t}");
                assert!(
                    r.x_labels.iter().any(|l| l.text == label),
                    "{name}: no label {label}"
                );
            }
        }
    }
}
