//! The self-contained HTML report: inline CSS, plots as inline SVG.

use std::fmt::Write as _;

use super::plots::{all_plots, tick, Plot, Section, PALETTE};
use super::tables::*;
use super::ReportData;
use crate::imu::{Group, Param};

const CSS: &str = r#"
:root { color-scheme: light; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
  margin: 0; padding: 24px; color: #1b1b1b; background: #fff; line-height: 1.4; font-size: 15px; }
main { max-width: 1240px; margin: 0 auto; }
h1 { font-size: 26px; margin: 0 0 8px; }
h2 { font-size: 20px; margin: 32px 0 10px; border-bottom: 2px solid #dde3ea; padding-bottom: 4px; }
p.lead { color: #555; margin: 4px 0 12px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 14px; }
th, td { border: 1px solid #d5dbe1; padding: 3px 8px; vertical-align: top; }
th { background: #eef2f6; text-align: left; font-weight: 600; }
tbody tr:nth-child(even) td { background: #f8fafc; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.name, td.unit { font-family: ui-monospace, "DejaVu Sans Mono", monospace; white-space: nowrap; }
tr.group td { background: #e4ebf3 !important; font-weight: 600; }
td.weak { color: #9a5b00; font-weight: 600; }
td.warn { color: #b00020; font-weight: 600; }
table.meta th { width: 11em; }
.plots { display: grid; gap: 12px; grid-template-columns: repeat(auto-fill, minmax(460px, 1fr)); }
.plots.small { grid-template-columns: repeat(auto-fill, minmax(290px, 1fr)); }
figure.plot { margin: 0; border: 1px solid #e1e6eb; border-radius: 4px; padding: 4px; background: #fff; }
figure.plot svg { display: block; width: 100%; height: auto; }
figure.plot figcaption { font-size: 12px; color: #555; padding: 2px 4px 0; }
.key { display: inline-block; width: 18px; height: 3px; vertical-align: middle; margin: 0 4px 0 10px; }
ul.notes li { margin: 2px 0; }
footer { margin-top: 32px; color: #777; font-size: 12px; }
@media print { body { padding: 0; } .plots { grid-template-columns: 1fr 1fr; } }
"#;

fn html_figure(out: &mut String, p: &Plot) {
    // Drop the XML prolog-free SVG straight in; plotters escapes its text.
    let _ = writeln!(
        out,
        "<figure class=\"plot\" id=\"{id}\" data-plot=\"{id}\">\n{svg}<figcaption>{cap}</figcaption></figure>",
        id = escape_html(&p.id),
        svg = p.svg.trim_end(),
        cap = escape_html(&p.caption)
    );
}

fn html_plot_section(out: &mut String, plots: &[Plot], section: Section, class: &str) {
    let _ = writeln!(out, "<div class=\"{class}\">");
    for p in plots.iter().filter(|p| p.section == section) {
        html_figure(out, p);
    }
    out.push_str("</div>\n");
}

/// The Allan section: lead, the rule, per sensor group a plot and a table.
fn html_allan(o: &mut String, a: &super::AllanSection) {
    use super::allan::{allan_plots, cells, group_title, headers, lead, rule_text, GROUPS};
    let h = escape_html;
    o.push_str("<h2 id=\"allan\">Allan deviation of the rests</h2>\n");
    let _ = writeln!(o, "<p class=\"lead\">{}</p>", h(&lead(a)));
    let _ = writeln!(o, "<p class=\"lead\">{}</p>", h(&rule_text()));
    let super::AllanOutcome::Shown { report, .. } = &a.outcome else {
        return;
    };
    html_plot_section(o, &allan_plots(a), Section::Allan, "plots");
    for kind in GROUPS {
        let title = group_title(kind);
        let _ = writeln!(
            o,
            "<table id=\"table-allan-{}\"><thead><tr>",
            if kind == crate::noise::SensorKind::Gyro {
                "gyro"
            } else {
                "accel"
            }
        );
        for hd in headers(kind) {
            let _ = write!(o, "<th>{}</th>", h(&hd));
        }
        let _ = writeln!(o, "</tr></thead><tbody>");
        let _ = writeln!(
            o,
            "<tr class=\"group\"><td colspan=\"{}\">{}</td></tr>",
            headers(kind).len(),
            h(title)
        );
        for s in report.sensors.iter().filter(|s| s.kind == kind) {
            let (c, outside) = cells(a, s);
            o.push_str("<tr>");
            for (i, v) in c.iter().enumerate() {
                let class = match i {
                    0 => "name",
                    3 if outside => "warn",
                    3 => "",
                    _ => "num",
                };
                let _ = write!(o, "<td class=\"{class}\">{}</td>", h(v));
            }
            o.push_str("</tr>\n");
        }
        o.push_str("</tbody></table>\n");
    }
    for w in &report.warnings {
        let _ = writeln!(o, "<p class=\"lead\">warning: {}</p>", h(w));
    }
}

/// The report as one self-contained HTML page (inline CSS and SVG, no
/// scripts, no external references).
pub fn render_html(data: &ReportData) -> String {
    let plots = all_plots(data);
    let mut o = String::with_capacity(512 * 1024);
    let h = escape_html;
    o.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    o.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(o, "<title>{}</title>", h(&data.title));
    let _ = writeln!(o, "<style>{CSS}</style>\n</head>\n<body>\n<main>");
    let _ = writeln!(o, "<h1>{}</h1>", h(&data.title));
    let _ = writeln!(
        o,
        "<p class=\"lead\">{}</p>",
        h(&determination_summary(&data.rows))
    );

    o.push_str("<table class=\"meta\" id=\"table-meta\"><tbody>\n");
    for (k, v) in [
        ("unit", data.unit_name.as_str()),
        ("plan", data.plan_name.as_str()),
        ("tool", data.tool_version.as_str()),
    ] {
        let _ = writeln!(o, "<tr><th>{}</th><td>{}</td></tr>", k, h(v));
    }
    let _ = writeln!(
        o,
        "<tr><th>operations</th><td>{}</td></tr>",
        data.plan_operations.len()
    );
    o.push_str("</tbody></table>\n");

    // Plan.
    o.push_str("<h2 id=\"plan\">Calibration plan</h2>\n");
    o.push_str("<table id=\"table-plan\"><thead><tr><th>#</th><th>operation (orientation, tilt, turn, times)</th></tr></thead><tbody>\n");
    for (i, line) in data.plan_operations.iter().enumerate() {
        let _ = writeln!(
            o,
            "<tr><td class=\"num\">{}</td><td>{}</td></tr>",
            i + 1,
            h(line)
        );
    }
    o.push_str("</tbody></table>\n");

    // Parameters.
    o.push_str("<h2 id=\"parameters\">Parameters</h2>\n");
    o.push_str(
        "<p class=\"lead\">Values in the engineering unit of each row (column “unit”). \
        error/σ = (estimate − truth)/σ, shown when the truth is known (simulation); \
        “original” is the per-operation original algorithm’s estimate, “—” where it has none. \
        <span style=\"color:#9a5b00\">σ/prior &gt; 0.5</span> marks a poorly determined parameter, \
        <span style=\"color:#b00020\">|error/σ| &gt; 3</span> an inconsistent one.</p>\n",
    );
    o.push_str("<table id=\"table-params\"><thead><tr>");
    for hd in PARAM_HEADERS {
        let _ = write!(o, "<th>{}</th>", h(hd));
    }
    o.push_str("</tr></thead><tbody>\n");
    let mut last_group: Option<Option<Group>> = None;
    for r in &data.rows {
        let c = row_cells(r);
        if last_group != Some(c.group) {
            let title = c.group.map_or("other constants", |g| g.title());
            let _ = writeln!(
                o,
                "<tr class=\"group\"><td colspan=\"9\">{} [{}]</td></tr>",
                h(title),
                h(c.unit)
            );
            last_group = Some(c.group);
        }
        let ratio_class = if c.ratio_v > 0.5 { "num weak" } else { "num" };
        let z_class = if c.z_v.is_some_and(|z| z.abs() > 3.0) {
            "num warn"
        } else {
            "num"
        };
        let _ = writeln!(
            o,
            "<tr><td class=\"name\">{}</td><td class=\"unit\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"{}\">{}</td><td class=\"{}\">{}</td><td class=\"num\">{}</td></tr>",
            h(&c.name),
            h(c.unit),
            h(&c.prior),
            h(&c.truth),
            h(&c.estimate),
            h(&c.sigma),
            ratio_class,
            h(&c.ratio),
            z_class,
            h(&c.z),
            h(&c.original)
        );
    }
    o.push_str("</tbody></table>\n");

    // Weakest directions.
    o.push_str("<h2 id=\"weakest\">Weakest directions</h2>\n");
    if data.weakest.is_empty() {
        o.push_str("<p>None reported.</p>\n");
    } else {
        o.push_str("<p class=\"lead\">Combinations of parameters (scaled by their prior σ) that the data determine least, weakest first.</p>\n");
        o.push_str("<table id=\"table-weakest\"><thead><tr><th>#</th><th>σ/prior [1]</th><th>direction</th></tr></thead><tbody>\n");
        for (i, (ratio, d)) in data.weakest.iter().enumerate() {
            let class = if *ratio > 0.5 { "num weak" } else { "num" };
            let _ = writeln!(
                o,
                "<tr><td class=\"num\">{}</td><td class=\"{}\">{}</td><td>{}</td></tr>",
                i + 1,
                class,
                h(&fmt_sig(*ratio, 3)),
                h(d)
            );
        }
        o.push_str("</tbody></table>\n");
    }

    // Plots.
    let key = |o: &mut String, names: &[&str]| {
        o.push_str("<p class=\"lead\">");
        for (k, n) in names.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let _ = write!(
                o,
                "<span class=\"key\" style=\"background:#{:02x}{:02x}{:02x}\"></span>{}",
                c.0,
                c.1,
                c.2,
                h(n)
            );
        }
        o.push_str("</p>\n");
    };
    if data.history.is_some() {
        o.push_str("<h2 id=\"convergence\">σ convergence over the calibration</h2>\n");
        o.push_str("<p class=\"lead\">Posterior σ divided by the prior σ of each parameter, on a log axis, against the time since the start of the calibration.</p>\n");
        html_plot_section(&mut o, &plots, Section::Sigma, "plots");
    }
    if !data.residuals.is_empty() {
        o.push_str("<h2 id=\"residuals\">Velocity residuals per operation</h2>\n");
        o.push_str("<p class=\"lead\">Measured horizontal velocity minus the fitted model, after the fit, against the time since navigation started in each operation; all panels share the y scale [mm/s].</p>\n");
        key(&mut o, &["V_E residual", "V_N residual"]);
        html_plot_section(&mut o, &plots, Section::Residual, "plots small");
    }
    if let Some(a) = &data.accuracy {
        o.push_str("<h2 id=\"accuracy\">Achievable accuracy against τ</h2>\n");
        o.push_str("<p class=\"lead\">Covariance analysis: posterior σ / prior σ of each parameter against the navigation time τ after each turn (log–log).</p>\n");
        html_plot_section(&mut o, &plots, Section::Accuracy, "plots");
        o.push_str("<details><summary>table of σ/prior [1] against τ [s]</summary>\n");
        o.push_str("<table id=\"table-accuracy\"><thead><tr><th>parameter</th>");
        for t in &a.tau {
            let _ = write!(o, "<th>τ = {} s</th>", h(&tick(*t)));
        }
        o.push_str("</tr></thead><tbody>\n");
        for (i, row) in a.ratio.iter().enumerate() {
            let name = Param::ALL
                .get(i)
                .map_or_else(|| format!("#{i}"), |p| p.name().to_string());
            let _ = write!(o, "<tr><td class=\"name\">{}</td>", h(&name));
            for v in row {
                let _ = write!(o, "<td class=\"num\">{}</td>", h(&fmt_sig(*v, 3)));
            }
            o.push_str("</tr>\n");
        }
        o.push_str("</tbody></table></details>\n");
    }

    if let Some(a) = &data.allan {
        html_allan(&mut o, a);
    }

    o.push_str("<h2 id=\"notes\">Notes</h2>\n");
    if data.notes.is_empty() {
        o.push_str("<p>None.</p>\n");
    } else {
        o.push_str("<ul class=\"notes\">\n");
        for n in &data.notes {
            let _ = writeln!(o, "<li>{}</li>", h(n));
        }
        o.push_str("</ul>\n");
    }
    let _ = writeln!(
        o,
        "<footer>{} — values converted from SI at the report boundary.</footer>\n</main>\n</body>\n</html>",
        h(&data.tool_version)
    );
    o
}
