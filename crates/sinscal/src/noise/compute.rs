//! From the increments read to the report: octave cluster times, the
//! pooled Allan sums of the six sensors, their intervals and fits.

use rayon::prelude::*;

use super::allan::{self, AllanSums};
use super::error::NoiseError;
use super::fit::{self, Term};
use super::read::{collect, Collected};
use super::report::{NoiseOptions, NoiseReport, Segment, SegmentInfo, SensorResult};
use super::segment_data::SegmentData;
use super::sensor::{SensorKind, SENSORS};
use crate::io::{ImuSample, LogError};

/// Analyses a log: all of it as one static segment (`segments` = `None`)
/// or the given segments, each on its own (samples outside them are
/// skipped; a sample belongs to a segment when its interval lies inside).
pub fn analyse<I>(
    samples: I,
    source_name: &str,
    segments: Option<&[Segment]>,
    opts: &NoiseOptions,
) -> Result<NoiseReport, NoiseError>
where
    I: IntoIterator<Item = Result<ImuSample, LogError>>,
{
    collect(samples, source_name, segments, opts)?.analyse(opts)
}

impl Collected {
    /// Allan deviations, intervals and fits (the second half of
    /// [`analyse`]); frees the increments as it goes.
    pub fn analyse(self, opts: &NoiseOptions) -> Result<NoiseReport, NoiseError> {
        let Collected {
            source_name,
            segmented,
            mut data,
            tau0,
            total,
            warnings,
        } = self;
        compute(
            &source_name,
            segmented,
            &mut data,
            tau0,
            total,
            warnings,
            opts,
        )
    }
}

fn compute(
    source_name: &str,
    segmented: bool,
    data: &mut [SegmentData],
    tau0: f64,
    total: usize,
    warnings: Vec<String>,
    opts: &NoiseOptions,
) -> Result<NoiseReport, NoiseError> {
    let longest = data.iter().map(|d| d.n + 1).max().unwrap_or(0);
    let m = allan::octave_factors(longest, opts.per_octave, opts.min_clusters);
    let octaves = allan::octave_factors(longest, 1, opts.min_clusters).len();
    if octaves < opts.min_taus {
        let needed = opts.min_clusters * (1 << (opts.min_taus - 1));
        let d = data.iter().max_by_key(|d| d.n).expect("non-empty");
        return Err(NoiseError::TooShort {
            source_name: source_name.to_string(),
            what: if segmented {
                format!("the longest segment ({})", d.name)
            } else {
                "the log".to_string()
            },
            samples: d.n,
            duration_s: d.n as f64 * tau0,
            needed,
            clusters: opts.min_taus,
            min_clusters: opts.min_clusters,
        });
    }
    // Second-difference sums per channel, segment by segment; each
    // channel's increments are freed as its phase is built.
    let mut sums: Vec<AllanSums> = (0..6).map(|_| AllanSums::new(tau0, m.clone())).collect();
    let mut x = Vec::new();
    for d in data.iter_mut() {
        for (j, s) in sums.iter_mut().enumerate() {
            d.take_phase(j, &mut x);
            let blocks = allan::all_block_sums(&x, &m);
            s.add_blocks(x.len(), &blocks);
        }
    }
    let infos = data
        .iter()
        .map(|d| SegmentInfo {
            name: d.name.clone(),
            start: d.first_t - tau0,
            end: d.last_t.unwrap_or(d.first_t),
            samples: d.n,
            up_body: {
                let f = (d.sum[3].powi(2) + d.sum[4].powi(2) + d.sum[5].powi(2)).sqrt();
                [d.sum[3] / f, d.sum[4] / f, d.sum[5] / f]
            },
        })
        .collect();
    let kernels = fit::Kernels::new(&sums[0]);
    let sensors = sums
        .par_iter()
        .zip(SENSORS.par_iter())
        .map(|(s, &(name, kind))| sensor_result(s, &kernels, name, kind))
        .collect();
    Ok(NoiseReport {
        tau0,
        samples: total,
        segments: infos,
        sensors,
        warnings,
    })
}

/// Allan deviation, intervals and fit of one sensor from its pooled sums.
pub fn sensor_result(
    sums: &AllanSums,
    kernels: &fit::Kernels,
    name: &'static str,
    kind: SensorKind,
) -> SensorResult {
    let fit = fit::fit(sums, kernels);
    let avar = sums.avar();
    let tau = sums.tau();
    let mut out = SensorResult {
        name,
        kind,
        tau: Vec::new(),
        adev: Vec::new(),
        adev_lo: Vec::new(),
        adev_hi: Vec::new(),
        edf: Vec::new(),
        edf_term: Vec::new(),
        fit,
    };
    for j in 0..tau.len() {
        if sums.terms[j] == 0 {
            continue;
        }
        let term = out.fit.as_ref().map_or(Term::White, |f| f.dominant(tau[j]));
        let edf = sums.edf(j, term.alpha());
        let (lo, hi) = allan::variance_interval(avar[j], edf, 0.95);
        out.tau.push(tau[j]);
        out.adev.push(avar[j].sqrt());
        out.adev_lo.push(lo.sqrt());
        out.adev_hi.push(hi.sqrt());
        out.edf.push(edf);
        out.edf_term.push(term);
    }
    out
}
