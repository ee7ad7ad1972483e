//! The increments of one segment as read, in chunks, with the sums and
//! window means the checks use, and the phase run the Allan sums take.

use super::report::Segment;
use crate::io::ImuSample;

const CHUNK: usize = 1 << 20;

/// Increments of one segment, stored in chunks so that no reallocation
/// doubles the memory of a long log.
#[derive(Debug, Clone)]
pub(super) struct SegmentData {
    pub(super) name: String,
    pub(super) start: f64,
    pub(super) end: f64,
    pub(super) n: usize,
    chunks: [Vec<Vec<f64>>; 6],
    pub(super) sum: [f64; 6],
    pub(super) dt_sum: f64,
    pub(super) last_t: Option<f64>,
    pub(super) first_t: f64,
    pub(super) window: Vec<[f64; 3]>,
    window_acc: [f64; 3],
    window_dt: f64,
    window_n: usize,
    pub(super) window_t: Vec<f64>,
}

impl SegmentData {
    pub(super) fn new(s: &Segment) -> Self {
        SegmentData {
            name: s.name.clone(),
            start: s.start,
            end: s.end,
            n: 0,
            chunks: Default::default(),
            sum: [0.0; 6],
            dt_sum: 0.0,
            last_t: None,
            first_t: f64::NAN,
            window: Vec::new(),
            window_acc: [0.0; 3],
            window_dt: 0.0,
            window_n: 0,
            window_t: Vec::new(),
        }
    }

    pub(super) fn push(&mut self, s: &ImuSample, window_len: usize) {
        let v = [s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dv.x, s.dv.y, s.dv.z];
        if self.n.is_multiple_of(CHUNK) {
            for c in &mut self.chunks {
                c.push(Vec::with_capacity(CHUNK));
            }
        }
        for (j, x) in v.iter().enumerate() {
            if let Some(last) = self.chunks[j].last_mut() {
                last.push(*x);
            }
            self.sum[j] += x;
        }
        if self.n == 0 {
            self.first_t = s.t;
        }
        self.n += 1;
        self.dt_sum += s.dt;
        self.last_t = Some(s.t);
        for (acc, x) in self.window_acc.iter_mut().zip(&v) {
            *acc += x;
        }
        self.window_dt += s.dt;
        self.window_n += 1;
        if self.window_n == window_len {
            self.window.push([
                self.window_acc[0] / self.window_dt,
                self.window_acc[1] / self.window_dt,
                self.window_acc[2] / self.window_dt,
            ]);
            self.window_t.push(s.t);
            self.window_acc = [0.0; 3];
            self.window_dt = 0.0;
            self.window_n = 0;
        }
    }

    /// The phase run of channel j into `x` (mean increment removed, which
    /// the second difference ignores but which keeps the sums
    /// well-conditioned), consuming the channel's chunks. `x` is reused
    /// from channel to channel: its pages are touched once per analysis.
    pub(super) fn take_phase(&mut self, j: usize, x: &mut Vec<f64>) {
        let mean = self.sum[j] / self.n.max(1) as f64;
        x.clear();
        x.reserve(self.n + 1);
        x.push(0.0);
        let mut acc = 0.0;
        for chunk in std::mem::take(&mut self.chunks[j]) {
            x.extend(chunk.iter().map(|v| {
                acc += v - mean;
                acc
            }));
        }
    }
}
