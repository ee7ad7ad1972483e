//! The streaming detector: rest and motion of one operation's samples, its
//! turns and their start times (the module documentation's rules).

use nalgebra::Vector3;

use super::{FoundSegment, FoundTurn, SegmentOptions};
use crate::earth::WGS84_OMEGA;
use crate::io::ImuSample;

/// The turn in progress.
#[derive(Debug, Clone, Copy)]
struct OpenTurn {
    start: f64,
    last_moving: f64,
    angle: f64,
    /// Angle of the rest samples since the last moving one (added back if
    /// motion resumes before `settle_s`).
    pending: f64,
    peak: f64,
    /// ∫(Δθ − ω̄_rest·dt) of the moving samples, and of the pending ones.
    rotation: Vector3<f64>,
    pending_rotation: Vector3<f64>,
}

/// The plan's turn profile where the rate grows linearly: |θ̈| (rad/s²)
/// and the duration of the acceleration phase (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ramp {
    pub(super) accel: f64,
    pub(super) t_accel: f64,
}

/// Least-squares start of a linear ramp. `samples`: (end time, dt, excess
/// rate vector) of the first moving samples; `guess`: first estimate of the
/// start. Two passes: each keeps the samples wholly inside the acceleration
/// phase of the current estimate (the one straddling the start has a
/// quadratic mean rate and is left out), and fits r = a·(t_mid − t₀).
fn fit_ramp_start(samples: &[(f64, f64, Vector3<f64>)], ramp: Ramp, guess: f64) -> Option<f64> {
    let axis = samples
        .iter()
        .fold(Vector3::zeros(), |a, (_, dt, e)| a + e * *dt)
        .try_normalize(0.0)?;
    let mut t0 = guess;
    for _ in 0..2 {
        let (mut n, mut st, mut sr, mut stt, mut str_) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (t, dt, e) in samples {
            if *t - *dt < t0 || *t > t0 + 0.9 * ramp.t_accel {
                continue;
            }
            let (tm, r) = (*t - 0.5 * *dt, e.dot(&axis));
            n += 1.0;
            st += tm;
            sr += r;
            stt += tm * tm;
            str_ += tm * r;
        }
        if n < 3.0 {
            return None;
        }
        let (mt, mr) = (st / n, sr / n);
        let var_t = stt / n - mt * mt;
        let slope = (str_ / n - mt * mr) / var_t;
        let a = if var_t > 0.0 && slope > 0.5 * ramp.accel && slope < 2.0 * ramp.accel {
            slope
        } else {
            ramp.accel
        };
        t0 = mt - mr / a;
    }
    t0.is_finite().then_some(t0)
}

/// Streaming detector over one run of samples between gaps.
#[derive(Debug, Clone)]
pub(super) struct Detector {
    opts: SegmentOptions,
    /// The plan's ramp of each of this operation's turns, in order (None:
    /// not a linear ramp).
    ramps: Vec<Option<Ramp>>,
    /// The first moving samples of the current run or turn, for the fit of
    /// its start: (end time, dt, excess rate), at most one ramp long.
    ramp_samples: Vec<(f64, f64, Vector3<f64>)>,
    first: f64,
    pub(super) last: f64,
    dt: f64,
    samples: usize,
    // Rest statistics (before the first turn).
    n_rest: usize,
    rest_time: f64,
    sum_rate: Vector3<f64>,
    sum_d2: f64,
    n_d: usize,
    prev_rate: Option<Vector3<f64>>,
    // Motion.
    run: usize,
    run_start: f64,
    run_angle: f64,
    run_rotation: Vector3<f64>,
    run_peak: f64,
    open: Option<OpenTurn>,
    turns: Vec<FoundTurn>,
}

impl Detector {
    pub(super) fn new(opts: SegmentOptions, ramps: Vec<Option<Ramp>>, s: &ImuSample) -> Self {
        Detector {
            opts,
            ramps,
            ramp_samples: Vec::new(),
            first: s.t - s.dt,
            last: s.t,
            dt: s.dt,
            samples: 0,
            n_rest: 0,
            rest_time: 0.0,
            sum_rate: Vector3::zeros(),
            sum_d2: 0.0,
            n_d: 0,
            prev_rate: None,
            run: 0,
            run_start: 0.0,
            run_angle: 0.0,
            run_rotation: Vector3::zeros(),
            run_peak: 0.0,
            open: None,
            turns: Vec::new(),
        }
    }

    /// The ramp of the turn being looked for (the next one).
    fn ramp(&self) -> Option<Ramp> {
        self.ramps.get(self.turns.len()).copied().flatten()
    }

    fn rest_rate(&self) -> Vector3<f64> {
        if self.n_rest == 0 {
            Vector3::zeros()
        } else {
            self.sum_rate / self.n_rest as f64
        }
    }

    fn noise(&self) -> f64 {
        if self.n_d == 0 {
            0.0
        } else {
            (self.sum_d2 / (6.0 * self.n_d as f64)).sqrt()
        }
    }

    fn threshold(&self) -> f64 {
        self.opts.earth_rate_multiple * WGS84_OMEGA + self.opts.noise_multiple * self.noise()
    }

    fn learn_rest(&mut self, s: &ImuSample, rate: Vector3<f64>) {
        if !self.turns.is_empty() || self.open.is_some() {
            return; // ω̄_rest is the rest before the turn (body frame)
        }
        self.sum_rate += rate;
        self.n_rest += 1;
        self.rest_time += s.dt;
        if let Some(p) = self.prev_rate {
            self.sum_d2 += (rate - p).norm_squared();
            self.n_d += 1;
        }
        self.prev_rate = Some(rate);
    }

    pub(super) fn add(&mut self, s: &ImuSample) {
        self.samples += 1;
        self.last = s.t;
        self.dt = s.dt;
        let rate = s.dtheta / s.dt;
        let warming = self.n_rest < 20 || self.rest_time < self.opts.warmup_s;
        if warming && self.turns.is_empty() && self.open.is_none() {
            self.learn_rest(s, rate);
            return;
        }
        let rest = self.rest_rate();
        let excess = (rate - rest).norm();
        let increment = s.dtheta - rest * s.dt;
        let angle = increment.norm();
        let moving = excess > self.threshold();
        if let Some(ramp) = self.ramp() {
            let from = match self.open {
                Some(t) => t.start,
                None if self.run == 0 => s.t - s.dt, // this sample starts a run
                None => self.run_start,
            };
            if (moving || self.open.is_some()) && s.t <= from + ramp.t_accel + s.dt {
                if self.open.is_none() && self.run == 0 {
                    self.ramp_samples.clear(); // a new run starts below
                }
                self.ramp_samples.push((s.t, s.dt, rate - rest));
            }
        }
        if let Some(t) = self.open.as_mut() {
            if moving {
                t.angle += t.pending + angle;
                t.pending = 0.0;
                t.rotation += t.pending_rotation + increment;
                t.pending_rotation = Vector3::zeros();
                t.last_moving = s.t;
                t.peak = t.peak.max(excess);
            } else {
                t.pending += angle;
                t.pending_rotation += increment;
                if s.t - t.last_moving >= self.opts.settle_s {
                    self.close_turn();
                }
            }
            return;
        }
        if moving {
            if self.run == 0 {
                self.run_start = s.t - s.dt;
                self.run_angle = 0.0;
                self.run_rotation = Vector3::zeros();
                self.run_peak = 0.0;
            }
            self.run += 1;
            self.run_angle += angle;
            self.run_rotation += increment;
            self.run_peak = self.run_peak.max(excess);
            if self.run >= self.opts.confirm_samples.max(1) {
                self.open = Some(OpenTurn {
                    start: self.run_start,
                    last_moving: s.t,
                    angle: self.run_angle,
                    pending: 0.0,
                    rotation: self.run_rotation,
                    pending_rotation: Vector3::zeros(),
                    peak: self.run_peak,
                });
                self.run = 0;
            }
        } else {
            self.run = 0;
            self.learn_rest(s, rate);
        }
    }

    fn close_turn(&mut self) {
        if let Some(t) = self.open.take() {
            let samples = std::mem::take(&mut self.ramp_samples);
            // Back-extrapolation bounds: the rate cannot have been above the
            // threshold for more than one sample before the detection, and
            // the bench started at most threshold/θ̈ plus a sample earlier
            // (twice that for the fitted slope's error).
            let start = self
                .ramp()
                .and_then(|ramp| {
                    let lag = self.threshold() / ramp.accel;
                    let t0 = fit_ramp_start(&samples, ramp, t.start - lag)?;
                    (t0 <= t.start + self.dt && t0 >= t.start - 2.0 * (lag + self.dt)).then_some(t0)
                })
                .unwrap_or(t.start);
            self.turns.push(FoundTurn {
                start,
                end: t.last_moving,
                angle: t.angle,
                rotation: t.rotation,
                peak_rate: t.peak,
            });
        }
    }

    pub(super) fn finish(mut self) -> FoundSegment {
        self.close_turn();
        FoundSegment {
            first: self.first,
            last: self.last,
            samples: self.samples,
            dt: self.dt,
            rest_rate: self.rest_rate(),
            noise_rate: self.noise(),
            threshold: self.threshold(),
            turns: self.turns,
        }
    }
}
