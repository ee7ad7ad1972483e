//! The report's plots: one palette, one panel builder (line, dashed and
//! marker series on linear or log axes), and the panels of each section.

mod axis;

use plotters::prelude::*;

use super::tables::fmt_sig;
use super::{
    escape_html, AccuracySweep, OperationResidual, ParamRow, ReportData, SigmaHistory, MAX_POINTS,
};
use crate::imu::{Group, Param};

/// One rendered plot: its id (also the SVG file name stem), caption, SVG.
#[derive(Debug, Clone)]
pub(super) struct Plot {
    pub(super) id: String,
    pub(super) section: Section,
    pub(super) caption: String,
    pub(super) svg: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Section {
    Sigma,
    Residual,
    Accuracy,
    Allan,
}

/// Line colours (colour-blind-friendly Tableau order).
pub(super) const PALETTE: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

pub(super) struct Series {
    /// Legend text; an empty label stays out of the legend.
    pub(super) label: String,
    pub(super) points: Vec<(f64, f64)>,
    /// Palette index; None: the series' position.
    pub(super) color: Option<usize>,
    pub(super) style: SeriesStyle,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SeriesStyle {
    Line,
    /// A line with a dot at each point.
    LineDots,
    Dashed,
    /// A thin line with a triangle at each point.
    Triangles,
    /// Vertical bars between consecutive pairs of points (intervals).
    Bars,
}

impl Series {
    pub(super) fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            color: None,
            style: SeriesStyle::Line,
        }
    }
}

pub(super) struct PanelSpec {
    pub(super) title: String,
    pub(super) x_desc: String,
    pub(super) y_desc: String,
    pub(super) x_log: bool,
    pub(super) y_log: bool,
    /// Labelled x ticks at these values (e.g. the τ of a sweep); empty:
    /// round values.
    pub(super) x_marks: Vec<f64>,
    /// A y range shared by several panels: each fits it with its own data,
    /// so the panels compare at a glance.
    pub(super) y_shared: Option<(f64, f64)>,
    /// Width of the legend column on the right (0: no legend).
    pub(super) legend_px: u32,
    /// Line width in pixels.
    pub(super) line_px: u32,
    pub(super) size: (u32, u32),
    pub(super) series: Vec<Series>,
}

/// Keeps at most `max` points: in order, the first and last point and each
/// bucket's minimum and maximum (so spikes stay visible).
pub(super) fn decimate(x: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= max || max < 4 {
        return (0..n).map(|i| (x[i], y[i])).collect();
    }
    let buckets = (max - 2) / 2;
    let mut out = Vec::with_capacity(max);
    out.push((x[0], y[0]));
    for b in 0..buckets {
        let lo = 1 + b * (n - 2) / buckets;
        let hi = 1 + (b + 1) * (n - 2) / buckets;
        if lo >= hi {
            continue;
        }
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, b2) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((x[a], y[a]));
        if b2 != a {
            out.push((x[b2], y[b2]));
        }
    }
    out.push((x[n - 1], y[n - 1]));
    out
}

/// Range of finite values (positive only when `log`).
pub(super) fn finite_range<'a>(
    values: impl Iterator<Item = &'a f64>,
    log: bool,
) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for &v in values {
        if !v.is_finite() || (log && v <= 0.0) {
            continue;
        }
        r = Some(match r {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    r
}

pub(super) fn render_panel(spec: &PanelSpec) -> String {
    let mut buf = String::new();
    let points = || spec.series.iter().flat_map(|s| s.points.iter());
    let x = Axis::fit(
        finite_range(points().map(|p| &p.0), spec.x_log),
        spec.x_log,
        &spec.x_marks,
    );
    let y_data = finite_range(
        points()
            .map(|p| &p.1)
            .chain(spec.y_shared.iter().flat_map(|r| [&r.0, &r.1])),
        spec.y_log,
    );
    let y = Axis::fit(y_data, spec.y_log, &[]);
    let (xr, yr) = (x.lo..x.hi, y.lo..y.hi);
    let result = match (spec.x_log, spec.y_log) {
        (false, false) => draw_panel(&mut buf, spec, &x, &y, x.coord(xr), y.coord(yr)),
        (false, true) => draw_panel(&mut buf, spec, &x, &y, x.coord(xr), y.coord(yr.log_scale())),
        (true, false) => draw_panel(&mut buf, spec, &x, &y, x.coord(xr.log_scale()), y.coord(yr)),
        (true, true) => draw_panel(
            &mut buf,
            spec,
            &x,
            &y,
            x.coord(xr.log_scale()),
            y.coord(yr.log_scale()),
        ),
    };
    match result {
        Ok(()) => buf,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\"><text x=\"10\" y=\"20\">plot failed: {}</text></svg>",
            spec.size.0,
            spec.size.1,
            escape_html(&e)
        ),
    }
}

fn draw_panel<XR, YR>(
    buf: &mut String,
    spec: &PanelSpec,
    x: &Axis,
    y: &Axis,
    xs: Grid<XR>,
    ys: Grid<YR>,
) -> Result<(), String>
where
    XR: Ranged<ValueType = f64>,
    YR: Ranged<ValueType = f64>,
{
    let e = |e: &dyn std::fmt::Display| e.to_string();
    {
        let root = SVGBackend::with_string(buf, spec.size).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (plot_area, legend_area) = if spec.legend_px > 0 {
            root.split_horizontally(spec.size.0 - spec.legend_px)
        } else {
            (root.clone(), root.clone())
        };
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(&spec.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(62)
            .build_cartesian_2d(xs, ys)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc(spec.x_desc.as_str())
            .y_desc(spec.y_desc.as_str())
            .x_label_formatter(&|v| x.label(*v))
            .y_label_formatter(&|v| y.label(*v))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .bold_line_style(RGBColor(0xcc, 0xcc, 0xcc))
            .draw()
            .map_err(|x| e(&x))?;
        for (k, s) in spec.series.iter().enumerate() {
            let color = PALETTE[s.color.unwrap_or(k) % PALETTE.len()];
            let valid = |&(x, y): &(f64, f64)| {
                x.is_finite()
                    && y.is_finite()
                    && (!spec.x_log || x > 0.0)
                    && (!spec.y_log || y > 0.0)
            };
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(valid).collect();
            let stroke = color.mix(0.85).stroke_width(spec.line_px);
            match s.style {
                SeriesStyle::Bars => {
                    chart
                        .draw_series(
                            s.points
                                .chunks_exact(2)
                                .filter(|p| valid(&p[0]) && valid(&p[1]))
                                .map(|p| {
                                    PathElement::new(
                                        vec![p[0], p[1]],
                                        color.mix(0.45).stroke_width(3),
                                    )
                                }),
                        )
                        .map_err(|x| e(&x))?;
                }
                SeriesStyle::Line => {
                    chart
                        .draw_series(LineSeries::new(pts, stroke))
                        .map_err(|x| e(&x))?;
                }
                SeriesStyle::LineDots => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), stroke))
                        .map_err(|x| e(&x))?;
                    chart
                        .draw_series(pts.iter().map(|&q| Circle::new(q, 3, color.filled())))
                        .map_err(|x| e(&x))?;
                }
                SeriesStyle::Dashed => {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(1)))
                        .map_err(|x| e(&x))?;
                }
                SeriesStyle::Triangles => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), color.stroke_width(1)))
                        .map_err(|x| e(&x))?;
                    chart
                        .draw_series(
                            pts.iter()
                                .map(|&q| TriangleMarker::new(q, 5, color.filled())),
                        )
                        .map_err(|x| e(&x))?;
                }
            }
        }
        if spec.legend_px > 0 {
            let labelled = spec
                .series
                .iter()
                .enumerate()
                .filter(|(_, s)| !s.label.is_empty());
            for (row, (k, s)) in labelled.enumerate() {
                let color = PALETTE[s.color.unwrap_or(k) % PALETTE.len()];
                let y = 46 + 22 * row as i32;
                let mark: Result<(), String> = match s.style {
                    SeriesStyle::Triangles => legend_area
                        .draw(&TriangleMarker::new((14, y), 5, color.filled()))
                        .map_err(|x| e(&x)),
                    SeriesStyle::Dashed => legend_area
                        .draw(&PathElement::new(
                            vec![(4, y), (24, y)],
                            color.stroke_width(1),
                        ))
                        .map_err(|x| e(&x)),
                    _ => legend_area
                        .draw(&PathElement::new(
                            vec![(4, y), (24, y)],
                            color.stroke_width(3),
                        ))
                        .map_err(|x| e(&x)),
                };
                mark?;
                legend_area
                    .draw(&Text::new(
                        s.label.clone(),
                        (30, y - 8),
                        ("sans-serif", 16).into_font().color(&BLACK),
                    ))
                    .map_err(|x| e(&x))?;
            }
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(())
}

/// Time axis unit for a span of `t_max` seconds: (name, seconds per unit).
pub(super) fn time_unit(t_max: f64) -> (&'static str, f64) {
    if t_max > 3.0 * 3600.0 {
        ("h", 3600.0)
    } else if t_max > 600.0 {
        ("min", 60.0)
    } else {
        ("s", 1.0)
    }
}

/// σ/prior per group; the prior from `rows`, else the first σ.
pub(super) fn sigma_plots(rows: &[ParamRow], h: &SigmaHistory) -> Vec<Plot> {
    let t_max = h.t.iter().copied().fold(0.0, f64::max);
    let (tu, ts) = time_unit(t_max);
    let t: Vec<f64> = h.t.iter().map(|t| t / ts).collect();
    // Extended groups only when the calibration has them.
    Group::ALL
        .iter()
        .filter(|g| {
            !g.is_extended()
                || Param::ALL
                    .iter()
                    .any(|p| p.group() == **g && p.index() < h.sigma.len())
        })
        .map(|&g| {
            let series = Param::ALL
                .iter()
                .filter(|p| p.group() == g && p.index() < h.sigma.len())
                .map(|p| {
                    let sig = &h.sigma[p.index()];
                    let prior = rows
                        .iter()
                        .find(|r| r.name == p.name())
                        .map(|r| r.prior_sigma)
                        .or_else(|| sig.first().copied())
                        .unwrap_or(1.0);
                    let ratio: Vec<f64> = sig.iter().map(|s| s / prior).collect();
                    Series::line(p.name(), decimate(&t, &ratio, MAX_POINTS))
                })
                .collect();
            let spec = group_panel(
                format!("σ convergence: {}", g.title()),
                format!("time since calibration start [{tu}]"),
                "σ / prior σ [1]",
                (false, Vec::new()),
                series,
            );
            Plot {
                id: format!("plot-sigma-{}", g.key()),
                section: Section::Sigma,
                caption: format!("σ/prior of the {} over the calibration", g.title()),
                svg: render_panel(&spec),
            }
        })
        .collect()
}

/// A panel of one parameter group: σ ratios on a log axis, a legend; the
/// x axis as (log, marks).
fn group_panel(
    title: String,
    x_desc: String,
    y_desc: &str,
    (x_log, x_marks): (bool, Vec<f64>),
    series: Vec<Series>,
) -> PanelSpec {
    PanelSpec {
        title,
        x_desc,
        y_desc: y_desc.into(),
        x_log,
        y_log: true,
        x_marks,
        y_shared: None,
        legend_px: 120,
        line_px: 2,
        size: (560, 330),
        series,
    }
}

/// Velocity shown in residual plots: mm/s (the residuals are sub-mm/s).
pub(super) const MM_S: f64 = 1e-3;

pub(super) fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter()
        .filter(|x| x.is_finite())
        .fold(0.0, |m, x| m.max(x.abs()))
}

pub(super) fn residual_plots(residuals: &[OperationResidual]) -> Vec<Plot> {
    // One y range, symmetric about zero, for all operations.
    let m = residuals
        .iter()
        .map(|r| max_abs(&r.res_e).max(max_abs(&r.res_n)))
        .fold(0.0, f64::max)
        / MM_S;
    residuals
        .iter()
        .map(|r| {
            let series = vec![
                Series::line("E", decimate(&r.t_nav, &scaled(&r.res_e, MM_S), MAX_POINTS)),
                Series::line("N", decimate(&r.t_nav, &scaled(&r.res_n, MM_S), MAX_POINTS)),
            ];
            let spec = PanelSpec {
                title: format!("op {}: {}", r.op, r.name),
                x_desc: "t_nav [s]".into(),
                y_desc: "residual [mm/s]".into(),
                x_log: false,
                y_log: false,
                x_marks: Vec::new(),
                y_shared: Some((-m, m)),
                legend_px: 0,
                line_px: 1,
                size: (330, 230),
                series,
            };
            Plot {
                id: format!("plot-residual-op{:02}", r.op),
                section: Section::Residual,
                caption: format!(
                    "op {}: RMS residual E {} / N {} mm/s; max |V| E {} / N {} mm/s",
                    r.op,
                    fmt_sig(rms(&r.res_e) / MM_S, 3),
                    fmt_sig(rms(&r.res_n) / MM_S, 3),
                    fmt_sig(max_abs(&r.v_e) / MM_S, 3),
                    fmt_sig(max_abs(&r.v_n) / MM_S, 3),
                ),
                svg: render_panel(&spec),
            }
        })
        .collect()
}

pub(super) fn scaled(v: &[f64], unit: f64) -> Vec<f64> {
    v.iter().map(|x| x / unit).collect()
}

pub(super) fn accuracy_plots(a: &AccuracySweep) -> Vec<Plot> {
    Group::ALL
        .iter()
        .filter(|g| {
            !g.is_extended()
                || Param::ALL
                    .iter()
                    .any(|p| p.group() == **g && p.index() < a.ratio.len())
        })
        .map(|&g| {
            let series = Param::ALL
                .iter()
                .filter(|p| p.group() == g && p.index() < a.ratio.len())
                .map(|p| Series::line(p.name(), decimate(&a.tau, &a.ratio[p.index()], MAX_POINTS)))
                .collect();
            let spec = group_panel(
                format!("accuracy vs τ: {}", g.title()),
                "navigation time after each turn τ [s]".into(),
                "posterior σ / prior σ [1]",
                (true, a.tau.clone()),
                series,
            );
            Plot {
                id: format!("plot-accuracy-{}", g.key()),
                section: Section::Accuracy,
                caption: format!("achievable σ/prior of the {} against τ", g.title()),
                svg: render_panel(&spec),
            }
        })
        .collect()
}

/// The σ, residual and accuracy panels of a report.
pub(super) fn all_plots(data: &ReportData) -> Vec<Plot> {
    let mut plots = Vec::new();
    if let Some(h) = &data.history {
        plots.extend(sigma_plots(&data.rows, h));
    }
    plots.extend(residual_plots(&data.residuals));
    if let Some(a) = &data.accuracy {
        plots.extend(accuracy_plots(a));
    }
    plots
}

#[cfg(test)]
pub(super) mod svg_read;
#[cfg(test)]
mod tests;

pub(super) use axis::tick;
use axis::{Axis, Grid};
