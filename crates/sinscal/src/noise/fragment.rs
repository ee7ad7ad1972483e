//! The unit-file fragment of a fit, and the bench vibration's share of an
//! accelerometer's white phase noise taken out of its quantization.

use super::fit::{Coefficient, Term};
use super::report::NoiseReport;
use super::sensor::SensorKind;

/// Share of the analysed samples in which accelerometer `axis` (0 = x)
/// was horizontal: Σ n_r (1 − u_r²) / Σ n_r, with u_r the axis's
/// component of "up" (the mean specific force) in segment r.
pub fn horizontal_fraction(report: &NoiseReport, axis: usize) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for s in &report.segments {
        let u = s.up_body[axis];
        if u.is_finite() {
            num += s.samples as f64 * (1.0 - u * u);
            den += s.samples as f64;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Quantization-equivalent of a horizontal base vibration: Q_vib² per
/// σ_v² (m/s)². The bench's vibration (the simulator's, and the
/// calibration filter's velocity noise) is a white velocity drawn at the
/// output-rate knots and linear between them; the phase of an
/// accelerometer (Σ Δv) holds that velocity, so at τ a multiple of the
/// knot interval Var(x_{i+2m} − 2x_{i+m} + x_i) = 6σ_v²⟨(1−u)² + u²⟩ =
/// 4σ_v² and σ²(τ) = 2σ_v²/τ², the 3Q²/τ² of quantization with
/// Q² = (2/3)σ_v². On an axis horizontal a share h of the time it is
/// (2/3)·h·σ_v². Between the multiples, from 1.5 knot intervals on, the
/// octave τ agree with it within the fit's interval (tests/allan.rs).
pub const VIBRATION_Q2_PER_SIGMA2: f64 = 2.0 / 3.0;

/// An accelerometer's own quantization: the fitted white phase noise
/// minus the known share of the bench's base vibration (σ_v in m/s; see
/// [`VIBRATION_Q2_PER_SIGMA2`]). `sensor` indexes [`SENSORS`](super::SENSORS) (3–5).
/// The interval is that of the fitted Q² (σ_v is the bench's stated
/// value, taken as exact).
pub fn quantization_without_vibration(
    report: &NoiseReport,
    sensor: usize,
    vibration_sigma_m_s: f64,
) -> Option<Coefficient> {
    let s = report.sensors.get(sensor)?;
    if s.kind != SensorKind::Accel {
        return None;
    }
    let f = s.fit.as_ref()?;
    let i = Term::Quantization.index();
    let h = horizontal_fraction(report, sensor - 3);
    let c = f.c[i] - VIBRATION_Q2_PER_SIGMA2 * h * vibration_sigma_m_s.powi(2);
    Some(Coefficient::from_square(c, f.c_sigma[i], f.terms[i].fitted))
}

/// The unit-file fragment (TOML, `[noise]` table of docs/formats.md) with
/// the fitted noise: per group the largest value over the three axes (a
/// conservative prior) among those significant at 95 % (value > 2σ);
/// a term significant on no axis is written as 0 (off).
///
/// Base vibration is a velocity noise of the bench, not of the sensor, and
/// belongs to the plan's `[bench] vibration_sigma_m_s`, not to the unit
/// file. On the Allan curve it has the τ⁻² law of quantization, so the
/// curve alone cannot separate the two. With the bench's σ_v given
/// (`vibration_sigma_m_s`), its share is removed from
/// `accel_quantization` ([`quantization_without_vibration`]); without it
/// the fragment says that the term may hold the bench's vibration.
pub fn unit_fragment(
    report: &NoiseReport,
    source_name: &str,
    vibration_sigma_m_s: Option<f64>,
) -> String {
    let significant = |c: Coefficient| (c.value > 2.0 * c.sigma).then_some(c.value);
    let group_max = |kind: SensorKind, t: Term| -> f64 {
        report
            .sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.kind == kind)
            .filter_map(|(k, s)| {
                let c = match (t, vibration_sigma_m_s) {
                    (Term::Quantization, Some(sv)) if kind == SensorKind::Accel => {
                        quantization_without_vibration(report, k, sv)?
                    }
                    _ => s.fit.as_ref()?.get(t),
                };
                significant(c)
            })
            .fold(0.0, f64::max)
    };
    let mut out = String::new();
    out.push_str(&format!(
        "# Noise fitted by sinscal noise from {source_name}: per sensor group the\n# largest of the three axes significant at 95 % (0 = off), SI.\n# Everything else comes from the preset.\n"
    ));
    match vibration_sigma_m_s {
        Some(sv) => out.push_str(&format!(
            "# Bench vibration: sigma_v = {sv:e} m/s (the plan's [bench] vibration_sigma_m_s)\n# is a velocity noise of the bench, not of the sensors. On the Allan\n# curve it is white phase noise, 2*sigma_v^2*h/tau^2 (h: the share of the\n# time an axis is horizontal), the tau^-2 law of quantization; that share\n# was removed from accel_quantization. Horizontal shares x, y, z: {:.3}, {:.3}, {:.3}.\n",
            horizontal_fraction(report, 0),
            horizontal_fraction(report, 1),
            horizontal_fraction(report, 2)
        )),
        None => out.push_str(
            "# accel_quantization is the accelerometers' white phase noise: their\n# quantization and, on a vibrating bench, the bench's base vibration\n# (the same tau^-2 law on the Allan curve, not separable from it). With\n# the bench's vibration sigma given, its share is removed.\n",
        ),
    }
    out.push_str("preset = \"nav\"\n\n[noise]\n");
    out.push_str(&format!(
        "vrw = \"{:e} m/s/sqrt(s)\"\narw = \"{:e} rad/sqrt(s)\"\n",
        group_max(SensorKind::Accel, Term::White),
        group_max(SensorKind::Gyro, Term::White)
    ));
    let rows = [
        (
            "gyro_bias_instability",
            SensorKind::Gyro,
            Term::BiasInstability,
        ),
        (
            "accel_bias_instability",
            SensorKind::Accel,
            Term::BiasInstability,
        ),
        ("gyro_bias_random_walk", SensorKind::Gyro, Term::RandomWalk),
        (
            "accel_bias_random_walk",
            SensorKind::Accel,
            Term::RandomWalk,
        ),
        ("gyro_quantization", SensorKind::Gyro, Term::Quantization),
        ("accel_quantization", SensorKind::Accel, Term::Quantization),
    ];
    for (key, kind, t) in rows {
        out.push_str(&format!(
            "{key} = \"{:e} {}\"\n",
            group_max(kind, t),
            kind.term_unit(t)
        ));
    }
    out
}
