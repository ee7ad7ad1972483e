//! The report's plots: one palette, one panel builder (line, dashed and
//! marker series on linear or log axes), and the panels of each section.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::tables::fmt_sig;
use super::{escape_html, AccuracySweep, ReportData, SigmaHistory, MAX_POINTS};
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
    /// Symmetric linear y range ±this, when given.
    pub(super) y_sym: Option<f64>,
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

/// Log range from just below a decade under the data (so that decade gets
/// its label) to a little above the data, spanning at least two decades.
pub(super) fn log_range(r: Option<(f64, f64)>) -> (f64, f64) {
    let (lo, hi) = r.unwrap_or((1e-3, 1.0));
    let hi = hi * 1.3;
    let decade = 10f64.powf(lo.min(hi / 100.0).log10().floor());
    (decade * 0.8, hi)
}

pub(super) fn lin_range(r: Option<(f64, f64)>) -> (f64, f64) {
    match r {
        Some((a, b)) if b > a => (a, b),
        Some((a, _)) => (a - 1.0, a + 1.0),
        None => (0.0, 1.0),
    }
}

/// Tick label: short, no trailing zeros.
pub(super) fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.0e}");
        // 1e-3 rather than 1e-3 with a mantissa like 1.0
        return s;
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Tick label on a log axis: decades only (others left blank).
pub(super) fn log_tick(v: f64) -> String {
    let l = v.log10();
    if (l - l.round()).abs() < 1e-6 {
        let e = l.round() as i32;
        match e {
            0 => "1".into(),
            1 => "10".into(),
            2 => "100".into(),
            3 => "1000".into(),
            _ => format!("1e{e}"),
        }
    } else {
        String::new()
    }
}

pub(super) fn render_panel(spec: &PanelSpec) -> String {
    let mut buf = String::new();
    let xr = finite_range(
        spec.series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| &p.0)),
        spec.x_log,
    );
    let yr = finite_range(
        spec.series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| &p.1)),
        spec.y_log,
    );
    let result = {
        let (x0, x1) = if spec.x_log {
            log_range(xr)
        } else {
            lin_range(xr)
        };
        let (x0, x1) = if spec.x_log {
            // τ axes: keep the data's own ends, not whole decades.
            xr.filter(|r| r.1 > r.0).map_or((x0, x1), |r| (r.0, r.1))
        } else {
            (x0, x1)
        };
        let (y0, y1) = match (spec.y_log, spec.y_sym) {
            (true, _) => log_range(yr),
            (false, Some(m)) => (-m, m),
            (false, None) => lin_range(yr),
        };
        match (spec.x_log, spec.y_log) {
            (false, false) => draw_panel(&mut buf, spec, x0..x1, y0..y1),
            (false, true) => draw_panel(&mut buf, spec, x0..x1, (y0..y1).log_scale()),
            (true, false) => draw_panel(&mut buf, spec, (x0..x1).log_scale(), y0..y1),
            (true, true) => draw_panel(&mut buf, spec, (x0..x1).log_scale(), (y0..y1).log_scale()),
        }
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

pub(super) fn draw_panel<XS, YS>(
    buf: &mut String,
    spec: &PanelSpec,
    xs: XS,
    ys: YS,
) -> Result<(), String>
where
    XS: AsRangedCoord<Value = f64>,
    YS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: ValueFormatter<f64>,
    YS::CoordDescType: ValueFormatter<f64>,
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
        let x_fmt = |v: &f64| if spec.x_log { log_tick(*v) } else { tick(*v) };
        let y_fmt = |v: &f64| if spec.y_log { log_tick(*v) } else { tick(*v) };
        chart
            .configure_mesh()
            .x_desc(spec.x_desc.as_str())
            .y_desc(spec.y_desc.as_str())
            .x_labels(6)
            .y_labels(if spec.y_log { 10 } else { 6 })
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 15))
            .x_max_light_lines(if spec.x_log { 9 } else { 1 })
            .y_max_light_lines(if spec.y_log { 9 } else { 1 })
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .bold_line_style(RGBColor(0xcc, 0xcc, 0xcc))
            .draw()
            .map_err(|x| e(&x))?;
        for (k, s) in spec.series.iter().enumerate() {
            let color = PALETTE[s.color.unwrap_or(k) % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| {
                    x.is_finite()
                        && y.is_finite()
                        && (!spec.x_log || *x > 0.0)
                        && (!spec.y_log || *y > 0.0)
                })
                .collect();
            let stroke = color.mix(0.85).stroke_width(spec.line_px);
            let valid = |(x, y): (f64, f64)| {
                x.is_finite()
                    && y.is_finite()
                    && (!spec.x_log || x > 0.0)
                    && (!spec.y_log || y > 0.0)
            };
            match s.style {
                SeriesStyle::Bars => {
                    chart
                        .draw_series(
                            s.points
                                .chunks_exact(2)
                                .filter(|p| valid(p[0]) && valid(p[1]))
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

pub(super) fn sigma_plots(data: &ReportData, h: &SigmaHistory) -> Vec<Plot> {
    let t_max = h.t.iter().copied().fold(0.0, f64::max);
    let (tu, ts) = time_unit(t_max);
    let t: Vec<f64> = h.t.iter().map(|t| t / ts).collect();
    Group::ALL
        .iter()
        .map(|&g| {
            let series = Param::ALL
                .iter()
                .filter(|p| p.group() == g && p.index() < h.sigma.len())
                .map(|p| {
                    let sig = &h.sigma[p.index()];
                    let prior = data
                        .rows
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
                false,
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

/// A panel of one parameter group: σ ratios on a log axis, a legend.
fn group_panel(
    title: String,
    x_desc: String,
    y_desc: &str,
    x_log: bool,
    series: Vec<Series>,
) -> PanelSpec {
    PanelSpec {
        title,
        x_desc,
        y_desc: y_desc.into(),
        x_log,
        y_log: true,
        y_sym: None,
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

pub(super) fn residual_plots(data: &ReportData) -> Vec<Plot> {
    // Shared y range across operations, so the panels compare at a glance.
    let m = data
        .residuals
        .iter()
        .map(|r| max_abs(&r.res_e).max(max_abs(&r.res_n)))
        .fold(0.0, f64::max)
        / MM_S;
    let y_sym = if m > 0.0 { m * 1.1 } else { 1.0 };
    data.residuals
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
                y_sym: Some(y_sym),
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
                true,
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

pub(super) fn all_plots(data: &ReportData) -> Vec<Plot> {
    let mut plots = Vec::new();
    if let Some(h) = &data.history {
        plots.extend(sigma_plots(data, h));
    }
    plots.extend(residual_plots(data));
    if let Some(a) = &data.accuracy {
        plots.extend(accuracy_plots(a));
    }
    if let Some(a) = &data.allan {
        plots.extend(super::allan::allan_plots(a));
    }
    plots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_ends_and_extremes() {
        let n = 10_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y = vec![0.0; n];
        y[5_000] = 7.0;
        y[7_777] = -3.0;
        let d = decimate(&x, &y, MAX_POINTS);
        assert!(d.len() <= MAX_POINTS);
        assert_eq!(d.first(), Some(&(0.0, 0.0)));
        assert_eq!(d.last(), Some(&((n - 1) as f64, 0.0)));
        assert!(d.contains(&(5_000.0, 7.0)));
        assert!(d.contains(&(7_777.0, -3.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        let short = decimate(&x[..10], &y[..10], MAX_POINTS);
        assert_eq!(short.len(), 10);
    }

    #[test]
    fn log_axes_label_decades_only() {
        assert_eq!(log_tick(1e-3), "1e-3");
        assert_eq!(log_tick(100.0), "100");
        assert_eq!(log_tick(2e-3), "");
    }
}
