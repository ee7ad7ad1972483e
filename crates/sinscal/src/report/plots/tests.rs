use super::axis::{linear_ticks, tick_label};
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
