//! The design's report (`sinscal design`): per budget the Markdown page
//! and the chart of σ/prior per parameter, designed against the default
//! plan; for a sweep of budgets the page and the curve of the objective
//! against bench time. SI in, engineering units in the tables.

use std::fmt::Write as _;

use plotters::prelude::*;

use super::escape_html;
use super::plots::{render_panel, PanelSpec, Series, SeriesStyle, PALETTE};
use crate::design::{Candidates, Design};
use crate::imu::Param;

/// The page of one designed plan (it shows `design.svg` beside it).
pub fn design_markdown(c: &Candidates, d: &Design) -> String {
    let mut md = format!(
        "# Designed plan: objective {}, budget {:.0} s\n\n{} operations, {:.0} s of bench time (default plan: {} operations, {:.0} s). Objective σ/prior over the included parameters: designed {:.2}%, default {:.2}% (exact covariance analysis of each plan).\n\n![designed vs default](design.svg)\n\n| parameter | unit | prior σ | designed σ | default σ | designed/default | in objective |\n|---|---|---:|---:|---:|---:|:---:|\n",
        d.objective.name(),
        d.budget_s,
        d.plan.operations.len(),
        d.duration_s,
        c.default_plan.operations.len(),
        c.default_duration_s,
        100.0 * d.objective_value,
        100.0 * d.default_objective_value
    );
    for p in Param::BASE {
        let i = p.index();
        let (u, f) = p.group().dimension().engineering_unit();
        let prior = d.analysis.rows[i].prior_sigma;
        let post = d.analysis.rows[i].posterior_sigma;
        let def = c.default_analysis.rows[i].posterior_sigma;
        let _ = writeln!(
            md,
            "| {} | {u} | {:.4} | {:.4} | {:.4} | {:.2} | {} |",
            p.name(),
            prior / f,
            post / f,
            def / f,
            post / def,
            if d.included.contains(&i) { "yes" } else { "no" }
        );
    }
    md += "\n## Operations\n\n";
    for (k, op) in d.plan.operations.iter().enumerate() {
        let _ = writeln!(md, "{}. {}", k + 1, op.name);
    }
    md
}

/// σ/prior per parameter, designed against the default plan, log scale,
/// the parameters named on the x axis (the shared panel builder has
/// numeric axes only).
pub fn design_svg(c: &Candidates, d: &Design) -> String {
    let size = (900, 480);
    let mut svg = String::new();
    match draw_design(&mut svg, size, c, d) {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\"><text x=\"10\" y=\"20\">plot failed: {}</text></svg>",
            size.0,
            size.1,
            escape_html(&e)
        ),
    }
}

fn draw_design(
    buf: &mut String,
    size: (u32, u32),
    c: &Candidates,
    d: &Design,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let n = Param::BASE.len();
    let ratio = |s: f64, i: usize| s / d.analysis.rows[i].prior_sigma;
    let designed: Vec<(f64, f64)> = (0..n)
        .map(|i| (i as f64, ratio(d.analysis.rows[i].posterior_sigma, i)))
        .collect();
    let default: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            (
                i as f64,
                ratio(c.default_analysis.rows[i].posterior_sigma, i),
            )
        })
        .collect();
    let lo = designed
        .iter()
        .chain(&default)
        .map(|p| p.1)
        .fold(1.0, f64::min)
        / 2.0;
    let root = SVGBackend::with_string(buf, size).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "σ/prior per parameter: designed ({:.0} s) vs default ({:.0} s)",
                d.duration_s, c.default_duration_s
            ),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(70)
        .y_label_area_size(62)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), (lo..1.5).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|v| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                Param::BASE[i as usize].name().to_string()
            } else {
                String::new()
            }
        })
        .y_desc("σ / prior σ")
        .x_label_style(
            ("sans-serif", 13)
                .into_font()
                .transform(FontTransform::Rotate90),
        )
        .y_label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(|x| e(&x))?;
    for (pts, color, label) in [
        (&designed, PALETTE[0], "designed"),
        (&default, PALETTE[1], "default"),
    ] {
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(1)))
            .map_err(|x| e(&x))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

/// The page of a sweep of budgets (it shows `sweep.svg` beside it).
pub fn sweep_markdown(c: &Candidates, designs: &[Design]) -> String {
    let objective = designs.first().map_or("worst", |d| d.objective.name());
    let mut md = format!(
        "# Accuracy vs bench time ({objective})\n\n![curve](sweep.svg)\n\n| budget (s) | plan (s) | operations | σ/prior (%) |\n|---:|---:|---:|---:|\n"
    );
    for d in designs {
        let _ = writeln!(
            md,
            "| {:.0} | {:.0} | {} | {:.2} |",
            d.budget_s,
            d.duration_s,
            d.plan.operations.len(),
            100.0 * d.objective_value
        );
    }
    if let Some(d) = designs.first() {
        let _ = writeln!(
            md,
            "| default plan | {:.0} | {} | {:.2} |",
            c.default_duration_s,
            c.default_plan.operations.len(),
            100.0 * d.default_objective_value
        );
    }
    md
}

/// The objective (σ/prior) of each designed plan against its bench time,
/// and the default plan's point.
pub fn sweep_svg(c: &Candidates, designs: &[Design]) -> String {
    let objective = designs.first().map_or("worst", |d| d.objective.name());
    let x_hi = designs
        .iter()
        .map(|d| d.duration_s)
        .fold(c.default_duration_s, f64::max);
    let y_hi = designs
        .iter()
        .flat_map(|d| [d.objective_value, d.default_objective_value])
        .fold(0.0, f64::max);
    // Single points with no label draw nothing: they set the axes from 0
    // with a margin above the data.
    let anchor = |p: (f64, f64)| Series {
        label: String::new(),
        points: vec![p],
        color: None,
        style: SeriesStyle::Line,
    };
    let mut series = vec![anchor((0.0, 0.0)), anchor((1.1 * x_hi, 1.2 * y_hi))];
    series.push(Series {
        label: "designed".into(),
        points: designs
            .iter()
            .map(|d| (d.duration_s, d.objective_value))
            .collect(),
        color: Some(0),
        style: SeriesStyle::LineDots,
    });
    if let Some(d) = designs.first() {
        series.push(Series {
            label: "default plan".into(),
            points: vec![(c.default_duration_s, d.default_objective_value)],
            color: Some(1),
            style: SeriesStyle::Triangles,
        });
    }
    render_panel(&PanelSpec {
        title: format!("{objective} σ/prior against bench time"),
        x_desc: "bench time [s]".into(),
        y_desc: "σ / prior".into(),
        x_log: false,
        y_log: false,
        x_marks: Vec::new(),
        y_shared: None,
        legend_px: 140,
        line_px: 2,
        size: (700, 460),
        series,
    })
}
