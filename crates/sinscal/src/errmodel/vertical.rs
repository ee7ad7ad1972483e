//! Vertical information at every rest (docs/model.md §3, "Gravity
//! measurement"). V_U is held, so the accelerometer errors along the
//! vertical (b + s·g + k2·g² of the axis that points up, and δg) reach no
//! state; at rest the unit senses gravity alone, and the magnitude of its
//! mean specific force over a rest, |f̄| − g_site, measures them.
//!
//! To first order |f̄| − g = (Δf averaged over the rest)_U + δg + n̄: the
//! up-projection of the accelerometer error model at the rest's attitude,
//! independent of the attitude error (a tilt changes the direction of f̄, not
//! its length), so it is a measurement of the constants alone,
//! n̄ ~ N(0, VRW²/T) for a mean over T. It drops |Δf_h|²/(2g) as the
//! alignment's does.

use nalgebra::{Matrix3, Vector3};

use super::{sensitivities, turn_windows};
use crate::imu::RateProducts;
use crate::plan::Operation;
use crate::telescope::{Layout, RowC, Scaling, NC};

/// z = |f̄| − g_site = h·c + n, n ~ N(0, r): a measurement of the constants
/// alone (the alignment's, or a rest's).
#[derive(Debug, Clone, PartialEq)]
pub struct GravityMeasurement<const C: usize = NC> {
    pub row: RowC<C>,
    /// |f̄| − g_site (m/s²).
    pub z: f64,
    /// Variance of z, VRW²/T for a mean over T (m²/s⁴).
    pub r: f64,
    /// The averaging time T (s).
    pub t_s: f64,
    /// The rest it averages; None for the alignment's.
    pub rest: Option<RestSpan>,
}

impl<const C: usize> GravityMeasurement<C> {
    /// In scaled coordinates: h̃ = h D_c (z and r stay in m/s²).
    pub fn scaled(&self, scaling: &Scaling) -> GravityMeasurement<C> {
        let dc = &scaling.const_sigma[..C];
        GravityMeasurement {
            row: RowC::<C>::from_fn(|_, j| self.row[j] * dc[j]),
            ..self.clone()
        }
    }
}

/// The part of a rest phase whose mean specific force is taken, in
/// navigation time (s since the navigation start): from the navigation
/// start or [`super::TURN_MARGIN_S`] after a turn's end, to the same margin
/// before the next turn's start or the operation's end. The margin is the
/// error model's own turn window (where it uses measured rates), so the
/// turn's end and a timeline a little off stay out of the mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestSpan {
    /// 0: the rest before the first turn; j + 1: the rest after turn j.
    pub rest: usize,
    pub from_s: f64,
    pub to_s: f64,
}

impl RestSpan {
    pub fn duration(&self) -> f64 {
        self.to_s - self.from_s
    }
    /// Whether the span ends by navigation time `t` (a cut-off).
    pub fn ends_by(&self, t: f64) -> bool {
        self.to_s <= t + SPAN_TOL_S
    }
}

/// The rest spans of an operation (those of positive length: a rest
/// shorter than its margins gives none). No shorter limit: the weight
/// VRW²/T is the variance of the mean whatever T, and the base vibration is
/// horizontal, so it enters |f̄| at second order only.
pub fn rest_spans(op: &Operation) -> Vec<RestSpan> {
    let windows = turn_windows(op);
    let end = op.pre_s
        + op.steps
            .iter()
            .map(|s| s.profile.duration() + s.rest_s)
            .sum::<f64>();
    let starts = std::iter::once(0.0).chain(windows.iter().map(|w| w.1));
    let ends = windows.iter().map(|w| w.0).chain(std::iter::once(end));
    starts
        .zip(ends)
        .enumerate()
        .map(|(rest, (from_s, to_s))| RestSpan { rest, from_s, to_s })
        .filter(|s| s.duration() > SPAN_TOL_S)
        .collect()
}

/// Splits spans at the given navigation times (the study's τ cut-offs):
/// each piece is a measurement of its own, and their information sums to the
/// whole span's (to first order, white noise).
pub fn split_spans(spans: &[RestSpan], at: &[f64]) -> Vec<RestSpan> {
    let mut out = Vec::with_capacity(spans.len() + at.len());
    for s in spans {
        let mut cuts: Vec<f64> = at
            .iter()
            .copied()
            .filter(|&t| t > s.from_s + SPAN_TOL_S && t < s.to_s - SPAN_TOL_S)
            .collect();
        cuts.sort_by(f64::total_cmp);
        let mut from_s = s.from_s;
        for t in cuts.into_iter().chain(std::iter::once(s.to_s)) {
            out.push(RestSpan {
                rest: s.rest,
                from_s,
                to_s: t,
            });
            from_s = t;
        }
    }
    out
}

/// Time tolerance of a span's ends against the sample grid (s): far below a
/// sample, far above the rounding of accumulated times.
const SPAN_TOL_S: f64 = 1e-6;

/// ∂(|f̄| − g)/∂c at rest in the attitude C (C_b^n): the U row of the
/// specific-force sensitivities, with f = Cᵀ(0, 0, g) and the Earth rate in
/// body axes (the size effect's ω² terms), and 1 for δg.
pub fn vertical_row<const C: usize>(
    attitude: &Matrix3<f64>,
    g: f64,
    earth_rate: &Vector3<f64>,
) -> RowC<C> {
    let f = attitude.transpose() * Vector3::new(0.0, 0.0, g);
    let w = attitude.transpose() * earth_rate;
    let quad = RateProducts::constant(&w, 1.0);
    let zero = Vector3::zeros();
    let (jf, _) = sensitivities::<C>(attitude, &f, &w, &zero, &quad, &zero, 1.0);
    let mut row = jf.row(2).into_owned();
    row[Layout::dg_column(C)] = 1.0;
    row
}

/// The sums of one span: Σ Δv (body axes), Σ dt, and the computed attitude
/// at the first step of its rest.
#[derive(Debug, Clone, Copy)]
pub struct SpanSum {
    pub span: RestSpan,
    pub dv: Vector3<f64>,
    pub dt: f64,
    pub attitude: Matrix3<f64>,
}

impl SpanSum {
    /// |f̄| − g over the span.
    pub fn z(&self, g: f64) -> f64 {
        (self.dv / self.dt).norm() - g
    }
}

/// Gathers Δv over the rest spans of one operation, step by step (the error
/// model's data pass and the study's pass on nominal gains share it).
#[derive(Debug, Clone, Default)]
pub struct RestMeans {
    spans: Vec<RestSpan>,
    next: usize,
    current: Option<SpanSum>,
    /// The attitude at the first step of the rest being summed: the pieces
    /// of a split rest share it, so that they add up to the whole.
    rest_attitude: Option<(usize, Matrix3<f64>)>,
    done: Vec<SpanSum>,
}

impl RestMeans {
    /// For an operation with these spans (in time order).
    pub fn new(spans: Vec<RestSpan>) -> Self {
        RestMeans {
            spans,
            ..RestMeans::default()
        }
    }

    /// One step (t_nav − dt, t_nav] with increment Δv; `attitude` gives the
    /// computed C_b^n before the step, asked once per rest.
    #[inline]
    pub fn step(
        &mut self,
        t_nav: f64,
        dt: f64,
        dv: &Vector3<f64>,
        attitude: impl FnOnce() -> Matrix3<f64>,
    ) {
        let begin = t_nav - dt;
        while let Some(s) = self.spans.get(self.next) {
            if begin < s.to_s - SPAN_TOL_S {
                break;
            }
            self.close();
            self.next += 1;
        }
        let Some(&span) = self.spans.get(self.next) else {
            return;
        };
        if begin < span.from_s - SPAN_TOL_S || t_nav > span.to_s + SPAN_TOL_S {
            return;
        }
        let sum = self.current.get_or_insert_with(|| {
            let attitude = match self.rest_attitude {
                Some((rest, c)) if rest == span.rest => c,
                _ => attitude(),
            };
            self.rest_attitude = Some((span.rest, attitude));
            SpanSum {
                span,
                dv: Vector3::zeros(),
                dt: 0.0,
                attitude,
            }
        });
        sum.dv += dv;
        sum.dt += dt;
    }

    fn close(&mut self) {
        if let Some(s) = self.current.take() {
            if s.dt > 0.0 {
                self.done.push(s);
            }
        }
    }

    /// The sums of every span that received steps (at the operation's end).
    pub fn finish(mut self) -> Vec<SpanSum> {
        self.close();
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn span(rest: usize, from_s: f64, to_s: f64) -> RestSpan {
        RestSpan { rest, from_s, to_s }
    }

    #[test]
    fn split_pieces_cover_the_span() {
        let s = split_spans(&[span(1, 10.0, 50.0)], &[5.0, 30.0, 20.0, 50.0, 70.0]);
        assert_eq!(
            s,
            vec![
                span(1, 10.0, 20.0),
                span(1, 20.0, 30.0),
                span(1, 30.0, 50.0)
            ]
        );
    }

    #[test]
    fn steps_are_summed_inside_their_span_only() {
        let mut m = RestMeans::new(vec![span(0, 1.0, 2.0), span(1, 2.0, 3.0)]);
        let dv = Vector3::new(0.0, 0.0, 1.0);
        let dt = 0.25;
        for i in 1..=16 {
            m.step(i as f64 * dt, dt, &dv, Matrix3::identity);
        }
        let sums = m.finish();
        assert_eq!(sums.len(), 2);
        for s in &sums {
            assert_eq!(s.dt, 1.0);
            assert_eq!(s.dv.z, 4.0);
        }
    }
}
