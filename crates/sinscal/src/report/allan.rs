//! The report's Allan section: the overlapping Allan deviation of the
//! calibration log's rests (the analysis of `sinscal noise --plan`), the
//! fitted noise terms and the prior's ARW/VRW against the fitted white
//! noise. Shown when the rests pass the rule of
//! [`crate::noise::REPORT_MIN_TAUS`]; otherwise the section says why.

use super::plots::{render_panel, PanelSpec, Plot, Section, Series, SeriesStyle};
use super::tables::fmt_sig;
use crate::noise::{
    self, Adequacy, NoiseError, NoiseReport, SensorKind, SensorResult, Term, REPORT_MIN_EDF,
    REPORT_MIN_TAUS, REPORT_MIN_TAU_S,
};

/// What the Allan section shows (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct AllanSection {
    /// What was analysed, e.g. "the 28 rests of the calibration log".
    pub source: String,
    /// The prior's angle random walk (rad/√s) and velocity random walk
    /// (m/s/√s): the noise model the calibration used.
    pub prior_arw: f64,
    pub prior_vrw: f64,
    pub outcome: AllanOutcome,
}

/// The analysis, or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub enum AllanOutcome {
    /// The rests pass the rule.
    Shown {
        report: NoiseReport,
        adequacy: Adequacy,
    },
    /// The rests are too short for the rule (the reason says by how much).
    TooShort { reason: String },
    /// The analysis could not run (motion in a rest, a non-uniform time
    /// base, wrong units): the error's message.
    Failed { reason: String },
}

/// The rule in words, for the section's text.
pub fn rule_text() -> String {
    format!(
        "The section is shown when at least {REPORT_MIN_TAUS} octave-spaced cluster times, the longest at least {REPORT_MIN_TAU_S} s, have a pooled white-noise EDF of at least {REPORT_MIN_EDF} (NIST SP 1065 Table 5, pooled over the rests); at 400 Hz that is about 27 s of rest in all, in segments of at least 5 s."
    )
}

impl AllanSection {
    /// From the result of [`noise::analyse`] (or a
    /// [`noise::Collector`]) over the rests, and the prior's ARW/VRW.
    pub fn new(
        result: Result<NoiseReport, NoiseError>,
        prior_arw: f64,
        prior_vrw: f64,
        source: impl Into<String>,
    ) -> AllanSection {
        let outcome = match result {
            Ok(report) => {
                let a = noise::adequacy(&report);
                if a.enough {
                    AllanOutcome::Shown {
                        report,
                        adequacy: a,
                    }
                } else {
                    AllanOutcome::TooShort {
                        reason: format!(
                            "{} rest segment(s), {} samples: {} cluster time(s) with EDF ≥ {REPORT_MIN_EDF}, the longest {} s (needed: {REPORT_MIN_TAUS}, up to ≥ {REPORT_MIN_TAU_S} s).",
                            report.segments.len(),
                            report.samples,
                            a.usable_taus,
                            fmt_sig(a.longest_usable_tau_s, 3)
                        ),
                    }
                }
            }
            Err(e @ NoiseError::TooShort { .. }) => AllanOutcome::TooShort {
                reason: e.to_string(),
            },
            Err(e) => AllanOutcome::Failed {
                reason: e.to_string(),
            },
        };
        AllanSection {
            source: source.into(),
            prior_arw,
            prior_vrw,
            outcome,
        }
    }

    fn prior(&self, kind: SensorKind) -> f64 {
        match kind {
            SensorKind::Gyro => self.prior_arw,
            SensorKind::Accel => self.prior_vrw,
        }
    }
}

/// Group title and the engineering unit (and factor, SI = eng · factor) of
/// the Allan deviation in plots.
fn group_info(kind: SensorKind) -> (&'static str, &'static str, &'static str, f64) {
    match kind {
        SensorKind::Gyro => (
            "gyro",
            "gyroscopes",
            "deg/h",
            std::f64::consts::PI / 180.0 / 3600.0,
        ),
        SensorKind::Accel => (
            "accel",
            "accelerometers",
            "ug",
            crate::earth::STANDARD_GRAVITY * 1e-6,
        ),
    }
}

/// Terms in the table, after white noise.
pub(super) const TABLE_TERMS: [Term; 4] = [
    Term::BiasInstability,
    Term::RandomWalk,
    Term::Quantization,
    Term::Ramp,
];

/// Header cells of a group's table (engineering units).
pub(super) fn headers(kind: SensorKind) -> Vec<String> {
    let (wu, _) = kind.term_eng_unit(Term::White);
    let name = match kind {
        SensorKind::Gyro => "ARW",
        SensorKind::Accel => "VRW",
    };
    let mut h = vec![
        "sensor".to_string(),
        format!("white noise ± 2σ [{wu}]"),
        format!("prior {name} [{wu}]"),
        "prior in 95 % interval".to_string(),
    ];
    for t in TABLE_TERMS {
        let (u, _) = kind.term_eng_unit(t);
        h.push(format!("{} ± 2σ [{u}]", t.key().replace('_', " ")));
    }
    h.push("fitted τ [s]".to_string());
    h
}

/// One sensor's cells, and whether its prior lies outside the interval.
pub(super) fn cells(section: &AllanSection, s: &SensorResult) -> (Vec<String>, bool) {
    let kind = s.kind;
    let coef = |t: Term| -> String {
        let Some(f) = &s.fit else {
            return "—".into();
        };
        let c = f.get(t);
        let (_, u) = kind.term_eng_unit(t);
        let text = format!(
            "{} ± {}",
            fmt_sig(c.value / u, 3),
            fmt_sig(2.0 * c.sigma / u, 2)
        );
        if c.fitted {
            text
        } else {
            format!("{text} (not in fit)")
        }
    };
    let prior = section.prior(kind);
    let (_, wu) = kind.term_eng_unit(Term::White);
    let (verdict, outside) = match &s.fit {
        Some(f) => {
            let c = f.get(Term::White);
            if (prior - c.value).abs() <= 2.0 * c.sigma {
                ("yes".to_string(), false)
            } else {
                (
                    format!("no: prior/fitted = {}", fmt_sig(prior / c.value, 3)),
                    true,
                )
            }
        }
        None => ("no fit".to_string(), false),
    };
    let mut out = vec![
        s.name.to_string(),
        coef(Term::White),
        fmt_sig(prior / wu, 3),
        verdict,
    ];
    for t in TABLE_TERMS {
        out.push(coef(t));
    }
    out.push(match &s.fit {
        Some(f) => format!("{}–{}", fmt_sig(f.tau_min, 3), fmt_sig(f.tau_max, 4)),
        None => "—".into(),
    });
    (out, outside)
}

/// The two sensor groups in order.
pub(super) const GROUPS: [SensorKind; 2] = [SensorKind::Gyro, SensorKind::Accel];

/// Group heading text.
pub(super) fn group_title(kind: SensorKind) -> &'static str {
    group_info(kind).1
}

/// One log–log panel per group: each axis's Allan deviation with its 95 %
/// interval (bars), the fitted model (dashed) and the prior's white noise
/// N/√τ (orange).
pub(super) fn allan_plots(section: &AllanSection) -> Vec<Plot> {
    let AllanOutcome::Shown { report, .. } = &section.outcome else {
        return Vec::new();
    };
    GROUPS
        .iter()
        .map(|&kind| {
            let (key, title, unit, f) = group_info(kind);
            let sensors: Vec<&SensorResult> =
                report.sensors.iter().filter(|s| s.kind == kind).collect();
            let mut series = Vec::new();
            for (i, s) in sensors.iter().enumerate() {
                series.push(Series {
                    label: s.name.to_string(),
                    points: s.tau.iter().zip(&s.adev).map(|(&t, &a)| (t, a / f)).collect(),
                    color: Some(i),
                    style: SeriesStyle::LineDots,
                });
                series.push(Series {
                    label: String::new(),
                    points: s
                        .tau
                        .iter()
                        .zip(s.adev_lo.iter().zip(&s.adev_hi))
                        .flat_map(|(&t, (&lo, &hi))| [(t, lo / f), (t, hi / f)])
                        .collect(),
                    color: Some(i),
                    style: SeriesStyle::Bars,
                });
                if let Some(fit) = &s.fit {
                    series.push(Series {
                        label: String::new(),
                        points: s.tau.iter().map(|&t| (t, fit.avar(t).sqrt() / f)).collect(),
                        color: Some(i),
                        style: SeriesStyle::Dashed,
                    });
                }
            }
            let prior = section.prior(kind);
            if prior > 0.0 {
                let tau = sensors.first().map(|s| s.tau.clone()).unwrap_or_default();
                series.push(Series {
                    label: "prior white".into(),
                    points: tau.iter().map(|&t| (t, prior / t.sqrt() / f)).collect(),
                    color: Some(3),
                    style: SeriesStyle::Line,
                });
            }
            let spec = PanelSpec {
                title: format!("Allan deviation: {title}"),
                x_desc: "cluster time τ [s]".into(),
                y_desc: format!("σ(τ) [{unit}]"),
                x_log: true,
                y_log: true,
                x_marks: Vec::new(),
                y_shared: None,
                legend_px: 120,
                line_px: 2,
                size: (560, 360),
                series,
            };
            Plot {
                id: format!("plot-allan-{key}"),
                section: Section::Allan,
                caption: format!(
                    "overlapping Allan deviation of the {title} over the rests [{unit}], 95 % interval (bars), fitted model (dashed), the prior's white noise (orange)"
                ),
                svg: render_panel(&spec),
            }
        })
        .collect()
}

/// The lead text of the section (both formats).
pub(super) fn lead(section: &AllanSection) -> String {
    match &section.outcome {
        AllanOutcome::Shown { report, adequacy } => format!(
            "Overlapping Allan deviation of {} ({} segment(s), {} samples at {} Hz; the analysis of `sinscal noise --plan`), 95 % χ² intervals, and the weighted least-squares fit of the noise terms (value ± 2σ is the 95 % interval). {} cluster times have EDF ≥ {REPORT_MIN_EDF}, up to {} s. The prior's white noise is compared with the fitted one: a prior outside the interval means the filter's σ assume the wrong noise.",
            section.source,
            report.segments.len(),
            report.samples,
            fmt_sig(1.0 / report.tau0, 4),
            adequacy.usable_taus,
            fmt_sig(adequacy.longest_usable_tau_s, 4),
        ),
        AllanOutcome::TooShort { reason } => format!(
            "Not shown: the rests are too short for an Allan analysis ({}). {reason}",
            section.source
        ),
        AllanOutcome::Failed { reason } => format!(
            "Not shown: the Allan analysis failed ({}): {reason}",
            section.source
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::SensorResult;
    use crate::report::plots::svg_read;

    /// Six sensors' white noise over octave cluster times 2.5 ms..41 s, with
    /// intervals widening to a factor of two at the longest τ.
    fn section() -> AllanSection {
        let tau: Vec<f64> = (0..15).map(|k| 0.0025 * 2f64.powi(k)).collect();
        let names = [
            "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z",
        ];
        let sensors = names
            .iter()
            .enumerate()
            .map(|(i, &name)| {
                let (kind, n) = if i < 3 {
                    (SensorKind::Gyro, 1e-6)
                } else {
                    (SensorKind::Accel, 5e-5)
                };
                let adev: Vec<f64> = tau
                    .iter()
                    .map(|t| n * (1.0 + 0.1 * (i % 3) as f64) / t.sqrt())
                    .collect();
                let widen = |k: usize| 1.0 + k as f64 / 14.0;
                SensorResult {
                    name,
                    kind,
                    tau: tau.clone(),
                    adev_lo: adev.iter().enumerate().map(|(k, a)| a / widen(k)).collect(),
                    adev_hi: adev.iter().enumerate().map(|(k, a)| a * widen(k)).collect(),
                    adev,
                    edf: Vec::new(),
                    edf_term: Vec::new(),
                    fit: None,
                }
            })
            .collect();
        AllanSection {
            source: "synthetic rests".into(),
            prior_arw: 1.1e-6,
            prior_vrw: 4e-5,
            outcome: AllanOutcome::Shown {
                report: NoiseReport {
                    tau0: 0.0025,
                    samples: 100_000,
                    segments: Vec::new(),
                    sensors,
                    warnings: Vec::new(),
                },
                adequacy: Adequacy {
                    usable_taus: 12,
                    longest_usable_tau_s: 40.96,
                    enough: true,
                },
            },
        }
    }

    #[test]
    fn allan_panels_label_decades_and_fit_their_curves() {
        let plots = allan_plots(&section());
        assert_eq!(plots.len(), 2);
        for p in &plots {
            let r = svg_read::assert_reads_well(&p.svg, true, true, 120);
            for decade in ["0.01", "0.1", "1", "10"] {
                assert!(
                    r.x_labels.iter().any(|l| l.text == decade),
                    "{}: no label {decade}",
                    p.id
                );
            }
        }
    }
}
