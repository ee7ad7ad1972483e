//! The Markdown report, with its plots as SVG files beside it.

use std::fmt::Write as _;

use super::plots::{all_plots, Plot, Section};
use super::tables::*;
use super::ReportData;

fn md_row(o: &mut String, cells: &[String]) {
    o.push('|');
    for c in cells {
        o.push(' ');
        o.push_str(c);
        o.push_str(" |");
    }
    o.push('\n');
}

fn md_header(o: &mut String, cells: &[&str], right_from: usize) {
    md_row(
        o,
        &cells.iter().map(|c| escape_markdown(c)).collect::<Vec<_>>(),
    );
    let sep: Vec<String> = (0..cells.len())
        .map(|i| {
            if i >= right_from {
                "---:".into()
            } else {
                "---".into()
            }
        })
        .collect();
    md_row(o, &sep);
}

/// The report as Markdown; the plots come back as (file name, SVG) pairs,
/// referenced from the text as `svg_dir_rel/<file name>` (relative to the
/// Markdown file; empty or `.` for the same directory).
pub fn render_markdown(data: &ReportData, svg_dir_rel: &str) -> (String, Vec<(String, String)>) {
    let plots = all_plots(data);
    let m = escape_markdown;
    let dir = svg_dir_rel.trim_end_matches('/');
    let link = |name: &str| {
        if dir.is_empty() || dir == "." {
            name.to_string()
        } else {
            format!("{dir}/{name}")
        }
    };
    // A plot as an image link in the text and its SVG file.
    let figure = |o: &mut String, files: &mut Vec<(String, String)>, p: &Plot| {
        let file = format!("{}.svg", p.id);
        let _ = writeln!(o, "![{}]({})\n", m(&p.caption), link(&file));
        let mut svg = String::with_capacity(p.svg.len() + 40);
        svg.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        svg.push_str(&p.svg);
        files.push((file, svg));
    };
    let mut o = String::new();
    let _ = writeln!(o, "# {}\n", m(&data.title));
    let _ = writeln!(o, "{}\n", m(&determination_summary(&data.rows)));
    let _ = writeln!(o, "- unit: {}", m(&data.unit_name));
    let _ = writeln!(o, "- plan: {}", m(&data.plan_name));
    let _ = writeln!(o, "- tool: {}", m(&data.tool_version));
    let _ = writeln!(o, "- operations: {}\n", data.plan_operations.len());

    o.push_str("## Calibration plan\n\n");
    md_header(
        &mut o,
        &["#", "operation (orientation, tilt, turn, times)"],
        99,
    );
    for (i, line) in data.plan_operations.iter().enumerate() {
        md_row(&mut o, &[(i + 1).to_string(), m(line)]);
    }

    o.push_str("\n## Parameters\n\n");
    o.push_str("Values in the engineering unit of each row (column \"unit\"). error/σ = (estimate − truth)/σ where the truth is known; \"original\" is the original algorithm's estimate, — where it has none.\n\n");
    md_header(&mut o, &PARAM_HEADERS, 2);
    for r in &data.rows {
        let c = row_cells(r);
        md_row(
            &mut o,
            &[
                format!("`{}`", c.name.replace('`', "'")),
                m(c.unit),
                m(&c.prior),
                m(&c.truth),
                m(&c.estimate),
                m(&c.sigma),
                m(&c.ratio),
                m(&c.z),
                m(&c.original),
            ],
        );
    }

    o.push_str("\n## Weakest directions\n\n");
    if data.weakest.is_empty() {
        o.push_str("None reported.\n");
    } else {
        md_header(&mut o, &["#", "σ/prior [1]", "direction"], 99);
        for (i, (ratio, d)) in data.weakest.iter().enumerate() {
            md_row(&mut o, &[(i + 1).to_string(), fmt_sig(*ratio, 3), m(d)]);
        }
    }

    let mut files = Vec::new();
    for (section, heading, text) in [
        (
            Section::Sigma,
            "σ convergence over the calibration",
            "Posterior σ / prior σ (log axis) against the time since calibration start.",
        ),
        (
            Section::Residual,
            "Velocity residuals per operation",
            "V_E residual (blue) and V_N residual (red) after the fit [mm/s], shared y scale.",
        ),
        (
            Section::Accuracy,
            "Achievable accuracy against τ",
            "Posterior σ / prior σ against the navigation time τ after each turn (log–log).",
        ),
    ] {
        let ps: Vec<&Plot> = plots.iter().filter(|p| p.section == section).collect();
        if ps.is_empty() {
            continue;
        }
        let _ = writeln!(o, "\n## {heading}\n\n{}\n", m(text));
        for p in ps {
            figure(&mut o, &mut files, p);
            if section == Section::Residual {
                let _ = writeln!(o, "{}\n", m(&p.caption));
            }
        }
    }

    if let Some(a) = &data.allan {
        use super::allan::{allan_plots, cells, group_title, headers, lead, rule_text, GROUPS};
        let _ = writeln!(
            o,
            "\n## Allan deviation of the rests\n\n{}\n\n{}\n",
            m(&lead(a)),
            m(&rule_text())
        );
        if let super::AllanOutcome::Shown { report, .. } = &a.outcome {
            for p in &allan_plots(a) {
                figure(&mut o, &mut files, p);
            }
            for kind in GROUPS {
                let _ = writeln!(o, "**{}**\n", m(group_title(kind)));
                let hd = headers(kind);
                let refs: Vec<&str> = hd.iter().map(String::as_str).collect();
                md_header(&mut o, &refs, 1);
                for s in report.sensors.iter().filter(|s| s.kind == kind) {
                    let (c, _) = cells(a, s);
                    let mut c: Vec<String> = c.iter().map(|v| m(v)).collect();
                    c[0] = format!("`{}`", s.name);
                    md_row(&mut o, &c);
                }
                o.push('\n');
            }
            for w in &report.warnings {
                let _ = writeln!(o, "- warning: {}", m(w));
            }
        }
    }

    o.push_str("\n## Notes\n\n");
    if data.notes.is_empty() {
        o.push_str("None.\n");
    } else {
        for n in &data.notes {
            let _ = writeln!(o, "- {}", m(n));
        }
    }
    (o, files)
}
