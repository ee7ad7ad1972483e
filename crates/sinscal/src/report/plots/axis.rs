//! The axes of every panel: the range fitted to the data, round ticks, one
//! label per distinct value, and the grid plotters draws from them.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged};

/// Every axis pads its data by this fraction of the data's span on each
/// side (of the span in decades on a log axis): room for the markers, no
/// more.
pub(super) const MARGIN: f64 = 0.05;
/// The least padding on a log axis (decades), so a flat curve gets a range.
pub(super) const MIN_LOG_MARGIN: f64 = 0.05;
/// Labelled ticks a linear axis aims at, and the most decades labelled.
pub(super) const TICKS: usize = 5;
pub(super) const MAX_DECADES: usize = 8;
/// Least distance between labels, as a fraction of the axis: ticks closer
/// to the previous label stay as light lines, so labels never overlap.
pub(super) const MIN_LABEL_GAP: f64 = 0.08;

/// One axis of a panel: its range and its grid, labelled at the ticks.
pub(super) struct Axis {
    pub(super) log: bool,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) ticks: Vec<(f64, String)>,
    /// Unlabelled light grid lines.
    pub(super) minor: Vec<f64>,
}

impl Axis {
    /// The axis for data within `data` (positive on a log axis): the data
    /// padded by [`MARGIN`]; ticks at `marks` when there are any, else at
    /// round values: decades or 1-2-5 on a log axis when that labels it at
    /// least three times, otherwise linear steps.
    pub(super) fn fit(data: Option<(f64, f64)>, log: bool, marks: &[f64]) -> Axis {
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
    pub(super) fn spaced(&mut self, values: &[f64]) -> Vec<f64> {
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
    pub(super) fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    pub(super) fn label(&self, v: f64) -> String {
        self.ticks
            .iter()
            .find(|t| t.0 == v)
            .map_or_else(String::new, |t| t.1.clone())
    }

    /// The axis as plotters' coordinate (`range`, linear or log) with this
    /// axis's grid.
    pub(super) fn coord<R: AsRangedCoord<Value = f64>>(&self, range: R) -> Grid<R::CoordDescType> {
        Grid {
            inner: range.into(),
            bold: self.ticks.iter().map(|t| t.0).collect(),
            light: self.minor.clone(),
        }
    }
}

/// A plotters coordinate whose grid lines are given: labelled (bold) and
/// light.
pub(super) struct Grid<R> {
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
pub(super) fn linear_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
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
pub(super) fn last_digit(v: f64) -> f64 {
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
pub(super) fn same_digits(values: &[f64]) -> Vec<(f64, String)> {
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
pub(super) fn tick_label(v: f64, res: f64) -> String {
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
pub(in crate::report) fn tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() {
        tick_label(v, last_digit(v))
    } else {
        format!("{v}")
    }
}
