//! The report's plots: one palette, one panel builder (line, dashed and
//! marker series on linear or log axes), and the panels of each section.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged};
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

/// Every axis pads its data by this fraction of the data's span on each
/// side (of the span in decades on a log axis): room for the markers, no
/// more.
const MARGIN: f64 = 0.05;
/// The least padding on a log axis (decades), so a flat curve gets a range.
const MIN_LOG_MARGIN: f64 = 0.05;
/// Labelled ticks a linear axis aims at, and the most decades labelled.
const TICKS: usize = 5;
const MAX_DECADES: usize = 8;
/// Least distance between labels, as a fraction of the axis: ticks closer
/// to the previous label stay as light lines, so labels never overlap.
const MIN_LABEL_GAP: f64 = 0.08;

/// One axis of a panel: its range and its grid, labelled at the ticks.
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
    ticks: Vec<(f64, String)>,
    /// Unlabelled light grid lines.
    minor: Vec<f64>,
}

impl Axis {
    /// The axis for data within `data` (positive on a log axis): the data
    /// padded by [`MARGIN`]; ticks at `marks` when there are any, else at
    /// round values: decades or 1-2-5 on a log axis when that labels it at
    /// least three times, otherwise linear steps.
    fn fit(data: Option<(f64, f64)>, log: bool, marks: &[f64]) -> Axis {
        let (lo, hi) = if log {
            let (a, b) = data.map_or((-3.0, 0.0), |(a, b)| (a.log10(), b.log10()));
            let m = (MARGIN * (b - a)).max(MIN_LOG_MARGIN);
            (10f64.powf(a - m), 10f64.powf(b + m))
        } else {
            let (a, b) = data.unwrap_or((0.0, 1.0));
            let span = if b > a {
                b - a
            } else if a != 0.0 {
                a.abs()
            } else {
                1.0
            };
            (a - MARGIN * span, b + MARGIN * span)
        };
        let mut axis = Axis {
            log,
            lo,
            hi,
            ticks: Vec::new(),
            minor: Vec::new(),
        };
        let log_grid = |mantissas: &[f64]| -> Vec<f64> {
            let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
            (e0..=e1)
                .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
                .filter(|v| (lo..=hi).contains(v))
                .collect()
        };
        let mantissas = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        if !marks.is_empty() {
            let mut in_range: Vec<f64> = marks
                .iter()
                .copied()
                .filter(|v| (lo..=hi).contains(v))
                .collect();
            in_range.sort_by(f64::total_cmp);
            let kept = axis.spaced(&in_range);
            axis.ticks = kept.iter().map(|&v| (v, tick(v))).collect();
            if log {
                axis.minor.extend(log_grid(&mantissas));
            }
            return axis;
        }
        if log {
            let decades = log_grid(&[1.0]);
            let steps = log_grid(&[1.0, 2.0, 5.0]);
            if decades.len() >= 3 {
                let stride = decades.len().div_ceil(MAX_DECADES);
                for (i, &v) in decades.iter().enumerate() {
                    if i % stride == 0 {
                        axis.ticks.push((v, tick(v)));
                    } else {
                        axis.minor.push(v);
                    }
                }
                if stride == 1 {
                    axis.minor.extend(log_grid(&mantissas[1..]));
                }
            } else if steps.len() >= 3 {
                axis.ticks = steps.iter().map(|&v| (v, tick(v))).collect();
                axis.minor = log_grid(&mantissas);
            } else {
                // Less than a decade: linear steps read better.
                axis.ticks = same_digits(&linear_ticks(lo, hi, TICKS - 1).0);
            }
        } else {
            let (values, step) = linear_ticks(lo, hi, TICKS);
            axis.ticks = same_digits(&values);
            let below_first = values.first().map(|v| v - step / 2.0);
            axis.minor = below_first
                .into_iter()
                .chain(values.iter().map(|v| v + step / 2.0))
                .filter(|v| (lo..=hi).contains(v))
                .collect();
        }
        axis
    }

    /// Of `values` (ascending), those at least [`MIN_LABEL_GAP`] from the
    /// previous one kept; the others become light lines.
    fn spaced(&mut self, values: &[f64]) -> Vec<f64> {
        let mut kept: Vec<f64> = Vec::new();
        for &v in values {
            if kept
                .last()
                .is_some_and(|&l| self.frac(v) - self.frac(l) < MIN_LABEL_GAP)
            {
                self.minor.push(v);
            } else {
                kept.push(v);
            }
        }
        kept
    }

    /// Where `v` sits along the axis, 0 at the low end, 1 at the high end.
    fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    fn label(&self, v: f64) -> String {
        self.ticks
            .iter()
            .find(|t| t.0 == v)
            .map_or_else(String::new, |t| t.1.clone())
    }

    /// The axis as plotters' coordinate (`range`, linear or log) with this
    /// axis's grid.
    fn coord<R: AsRangedCoord<Value = f64>>(&self, range: R) -> Grid<R::CoordDescType> {
        Grid {
            inner: range.into(),
            bold: self.ticks.iter().map(|t| t.0).collect(),
            light: self.minor.clone(),
        }
    }
}

/// A plotters coordinate whose grid lines are given: labelled (bold) and
/// light.
struct Grid<R> {
    inner: R,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl<R: Ranged<ValueType = f64>> Ranged for Grid<R> {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

/// Multiples of a round step (1, 2 or 5 × 10^k) in `lo..=hi`, about `n`
/// intervals apart, and the step. Each tick is its multiple times the step
/// (not a running sum), so zero is exactly zero.
fn linear_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let raw = (hi - lo) / n as f64;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let step = p * if m < 1.5 {
        1.0
    } else if m < 3.0 {
        2.0
    } else if m < 7.0 {
        5.0
    } else {
        10.0
    };
    // A tolerance against lo/step landing a rounding error off an integer.
    let k0 = (lo / step - 1e-9).ceil() as i64;
    let k1 = (hi / step + 1e-9).floor() as i64;
    ((k0..=k1).map(|k| k as f64 * step).collect(), step)
}

/// The power of ten of `v`'s last significant digit (of at most four).
fn last_digit(v: f64) -> f64 {
    // The nudge keeps log10 of an exact power of ten on its integer.
    let mag = (v.abs().log10() + 1e-9).floor() as i32;
    let e = (mag - 3..=mag)
        .rev()
        .find(|&e| {
            let q = v / 10f64.powi(e);
            (q - q.round()).abs() < 1e-6
        })
        .unwrap_or(mag - 3);
    10f64.powi(e)
}

/// Labels of linear ticks, all to the digits of the finest of them.
fn same_digits(values: &[f64]) -> Vec<(f64, String)> {
    let res = values
        .iter()
        .filter(|v| **v != 0.0)
        .map(|&v| last_digit(v))
        .fold(f64::INFINITY, f64::min);
    values.iter().map(|&v| (v, tick_label(v, res))).collect()
}

/// Tick label of `v` to the resolution `res` (a power of ten): plain digits
/// for moderate sizes, scientific otherwise, and a value that rounds to
/// zero at that resolution prints as `0`.
fn tick_label(v: f64, res: f64) -> String {
    let e = (res.log10() + 1e-9).floor() as i32;
    if (v / 10f64.powi(e)).round() == 0.0 {
        return "0".into();
    }
    let mag = (v.abs().log10() + 1e-9).floor() as i32;
    if e >= -3 && mag < 5 {
        format!("{v:.*}", (-e).max(0) as usize)
    } else {
        format!("{v:.*e}", (mag - e).max(0) as usize)
    }
}

/// Tick label of `v` with the digits it has (at most four significant).
pub(super) fn tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() {
        tick_label(v, last_digit(v))
    } else {
        format!("{v}")
    }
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

/// Reads a rendered panel back from its SVG text, and checks what every
/// panel must do to read at a glance (the tests of each section's panels).
#[cfg(test)]
pub(super) mod svg_read {
    /// A tick label: its pixel along its axis and its text.
    pub(crate) struct Label {
        pub(crate) px: f64,
        pub(crate) text: String,
    }

    pub(crate) struct Read {
        pub(crate) x_labels: Vec<Label>,
        pub(crate) y_labels: Vec<Label>,
        /// Pixel ends of the x and the y axis line.
        pub(crate) x_axis: (f64, f64),
        pub(crate) y_axis: (f64, f64),
        /// The pixels of the data's lines and dots (the legend left out).
        pub(crate) data: Vec<(f64, f64)>,
    }

    fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
        let key = format!(" {name}=\"");
        let i = tag.find(&key)? + key.len();
        Some(&tag[i..i + tag[i..].find('"')?])
    }

    /// Each `<name …>` element: its opening tag and its text content.
    fn elements<'a>(svg: &'a str, name: &str) -> Vec<(&'a str, &'a str)> {
        let open = format!("<{name} ");
        let close = format!("</{name}>");
        let mut out = Vec::new();
        let mut rest = svg;
        while let Some(i) = rest.find(&open) {
            rest = &rest[i..];
            let end = rest.find('>').expect("a closed tag");
            let tag = &rest[..end];
            let content = if tag.ends_with('/') {
                ""
            } else {
                &rest[end + 1..rest.find(&close).expect("a closing tag")]
            };
            out.push((tag, content.trim()));
            rest = &rest[end..];
        }
        out
    }

    fn num(tag: &str, name: &str) -> f64 {
        attr(tag, name)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("attribute {name} of {tag}"))
    }

    fn points(tag: &str) -> Vec<(f64, f64)> {
        attr(tag, "points")
            .unwrap_or("")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').expect("x,y");
                (x.parse().expect("x"), y.parse().expect("y"))
            })
            .collect()
    }

    pub(crate) fn read(svg: &str, legend_px: u32) -> Read {
        let legend_x = num(svg, "width") - f64::from(legend_px);
        // The panel's tick labels are 15 px fonts, which the backend writes as 15/1.24.
        let label_size = format!("{}", 15.0f64 / 1.24);
        let (mut x_labels, mut y_labels) = (Vec::new(), Vec::new());
        for (tag, text) in elements(svg, "text") {
            if attr(tag, "font-size") != Some(label_size.as_str())
                || attr(tag, "transform").is_some()
            {
                continue;
            }
            let label = |px| Label {
                px,
                text: text.to_string(),
            };
            match (attr(tag, "text-anchor"), attr(tag, "dy")) {
                (Some("end"), Some("0.5ex")) => y_labels.push(label(num(tag, "y"))),
                (Some("middle"), Some("0.76em")) => x_labels.push(label(num(tag, "x"))),
                _ => {}
            }
        }
        let (mut x_axis, mut y_axis) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        let mut data = Vec::new();
        for (tag, _) in elements(svg, "polyline") {
            let p = points(tag);
            if attr(tag, "stroke") == Some("#000000") {
                // Axis lines and tick marks: the longest of each direction is the axis.
                if let [a, b] = p[..] {
                    if a.0 == b.0 && (b.1 - a.1).abs() > (y_axis.1 - y_axis.0).abs() {
                        y_axis = (a.1.min(b.1), a.1.max(b.1));
                    } else if a.1 == b.1 && (b.0 - a.0).abs() > (x_axis.1 - x_axis.0).abs() {
                        x_axis = (a.0.min(b.0), a.0.max(b.0));
                    }
                }
            } else if p.iter().any(|q| q.0 < legend_x) {
                data.extend(p);
            }
        }
        for (tag, _) in elements(svg, "circle") {
            let c = (num(tag, "cx"), num(tag, "cy"));
            if c.0 < legend_x {
                data.push(c);
            }
        }
        Read {
            x_labels,
            y_labels,
            x_axis,
            y_axis,
            data,
        }
    }

    /// Reads a panel and asserts, on both axes: the labels are short (no
    /// `-6e-17`), each sits where its value belongs, a zero prints as `0`
    /// (not `-0`); the axis covers every data pixel and exceeds the data by
    /// no more than the margin rule.
    pub(crate) fn assert_reads_well(svg: &str, x_log: bool, y_log: bool, legend_px: u32) -> Read {
        let r = read(svg, legend_px);
        assert!(!r.data.is_empty(), "no data drawn");
        let xs: Vec<f64> = r.data.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = r.data.iter().map(|p| p.1).collect();
        assert_axis("x", &r.x_labels, r.x_axis, x_log, &xs);
        assert_axis("y", &r.y_labels, r.y_axis, y_log, &ys);
        r
    }

    fn assert_axis(name: &str, labels: &[Label], axis: (f64, f64), log: bool, data: &[f64]) {
        let texts: Vec<&str> = labels.iter().map(|l| l.text.as_str()).collect();
        assert!(labels.len() >= 2, "{name} axis: labels {texts:?}");
        let scale = |v: f64| if log { v.log10() } else { v };
        // The labels' values against their pixels: a straight line (least squares).
        let pts: Vec<(f64, f64)> = labels
            .iter()
            .map(|l| {
                let v: f64 = l
                    .text
                    .parse()
                    .unwrap_or_else(|_| panic!("{name} label {:?}", l.text));
                (l.px, scale(v))
            })
            .collect();
        let n = pts.len() as f64;
        let (mp, mu) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = pts.iter().map(|p| (p.0 - mp) * (p.1 - mu)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mp).powi(2)).sum::<f64>();
        let at = |px: f64| mu + slope * (px - mp);
        let per_px = slope.abs();
        for (l, p) in labels.iter().zip(&pts) {
            assert!(
                (at(p.0) - p.1).abs() <= 1.5 * per_px,
                "{name} label {:?} off its place: {texts:?}",
                l.text
            );
            assert!(
                l.text.chars().count() <= 6,
                "{name} label {:?} too long",
                l.text
            );
        }
        let (a0, a1) = (at(axis.0).min(at(axis.1)), at(axis.0).max(at(axis.1)));
        for l in labels {
            let v: f64 = l.text.parse().expect("checked");
            if !log && v.abs() < 1e-6 * (a1 - a0) {
                assert_eq!(l.text, "0", "{name} axis: zero printed as {:?}", l.text);
            }
        }
        let (p_lo, p_hi) = data
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        assert!(
            p_lo >= axis.0 - 0.5 && p_hi <= axis.1 + 0.5,
            "{name} axis {axis:?} px does not cover the data {p_lo}..{p_hi} px"
        );
        let (d0, d1) = (at(p_lo).min(at(p_hi)), at(p_lo).max(at(p_hi)));
        // The margin rule: 5 % of the data's span each side, on a log axis
        // (spans in decades) at least 0.05 decade; plus two pixels of rounding.
        let span = d1 - d0;
        let margin = if log {
            (0.05 * span).max(0.05)
        } else {
            0.05 * span
        };
        let allowed = margin + 2.0 * per_px;
        assert!(
            d0 - a0 <= allowed && a1 - d1 <= allowed,
            "{name} axis {a0}..{a1} vs data {d0}..{d1} ({}): beyond the margin {margin}",
            if log { "log10" } else { "linear" }
        );
    }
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
    fn tick_labels_have_the_digits_of_their_axis() {
        assert_eq!(tick_label(-6e-17, 0.1), "0");
        assert_eq!(tick_label(0.1 + 0.2, 0.1), "0.3");
        assert_eq!(tick_label(-0.4, 0.1), "-0.4");
        assert_eq!(tick_label(1.5e-4, 1e-5), "1.5e-4");
        assert_eq!(tick_label(2e5, 1e5), "2e5");
        for (v, s) in [
            (1800.0, "1800"),
            (30.0, "30"),
            (1e-3, "0.001"),
            (1e-4, "1e-4"),
            (0.25, "0.25"),
        ] {
            assert_eq!(tick(v), s);
        }
        let (t, step) = linear_ticks(-0.44, 0.44, 5);
        assert_eq!(step, 0.2);
        assert_eq!(t.len(), 5);
        assert_eq!(t[2], 0.0);
    }

    const TAU: [f64; 4] = [30.0, 120.0, 600.0, 1800.0];

    #[test]
    fn accuracy_panels_label_each_tau_and_fit_their_curves() {
        // Per group: σ/prior spanning 1e-3..1e-1, a narrow band, a flat line.
        let ratio = Param::BASE
            .iter()
            .map(|p| match p.group() {
                Group::GyroBias => vec![1e-1, 2e-2, 4e-3, 1e-3],
                Group::AccelScale => vec![0.28; 4],
                _ => vec![0.5, 0.42, 0.3, 0.21 + 0.01 * (p.index() % 3) as f64],
            })
            .collect();
        let plots = accuracy_plots(&AccuracySweep {
            tau: TAU.to_vec(),
            ratio,
        });
        assert_eq!(plots.len(), 7);
        for p in &plots {
            let r = svg_read::assert_reads_well(&p.svg, true, true, 120);
            for t in TAU {
                let label = format!("{t}");
                assert!(
                    r.x_labels.iter().any(|l| l.text == label),
                    "{}: no label {label}",
                    p.id
                );
            }
        }
    }

    #[test]
    fn residual_panels_label_zero_as_0() {
        let t: Vec<f64> = (0..1300).map(|i| 0.1 * i as f64).collect();
        // A triangle wave of ±0.4 mm/s, period 4 s: symmetric about zero.
        let wave = |phase: usize| -> Vec<f64> {
            (0..t.len())
                .map(|i| 4e-4 * ((((i + phase) % 40) as f64 / 10.0 - 2.0).abs() - 1.0))
                .collect()
        };
        let residuals: Vec<OperationResidual> = (1..=2)
            .map(|op| OperationResidual {
                op,
                name: format!("turn {op}"),
                t_nav: t.clone(),
                v_e: wave(0),
                v_n: wave(5),
                res_e: wave(op),
                res_n: wave(op + 20),
            })
            .collect();
        for p in residual_plots(&residuals) {
            let r = svg_read::assert_reads_well(&p.svg, false, false, 0);
            assert!(r.y_labels.iter().any(|l| l.text == "0"), "{}: no 0", p.id);
            assert!(r.x_labels.iter().any(|l| l.text == "0"), "{}: no 0", p.id);
        }
    }

    #[test]
    fn sigma_panels_fit_their_curves() {
        let t: Vec<f64> = (0..2000).map(|i| 3.0 * i as f64).collect();
        // From 1 down to each parameter's final ratio: 0.22..0.26 for the
        // gyro biases, 1e-2..0.25 for the others.
        let sigma = Param::BASE
            .iter()
            .map(|p| {
                let k = (p.index() % 3) as f64;
                let fin = if p.group() == Group::GyroBias {
                    0.22 + 0.02 * k
                } else {
                    10f64.powf(-2.0 + 0.7 * k)
                };
                t.iter()
                    .map(|t| fin + (1.0 - fin) * (-t / 400.0).exp())
                    .collect()
            })
            .collect();
        let h = SigmaHistory { t, sigma };
        for p in sigma_plots(&[], &h) {
            svg_read::assert_reads_well(&p.svg, false, true, 120);
        }
    }
}
