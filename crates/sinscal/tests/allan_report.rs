//! The report's Allan section: the rule for "long enough" rests, the
//! section of a simulated calibration (plots, tables, the prior check) and
//! the text that replaces it when the rests are too short.

use crate::common;
use sinscal::imu::UnitSpec;
use sinscal::noise::{self, allan, NoiseReport, SegmentInfo, REPORT_MIN_EDF};
use sinscal::plan::Plan;
use sinscal::report::{render_html, render_markdown, AllanOutcome, AllanSection, ReportData};
use sinscal::sim;

const DT: f64 = 1.0 / 400.0;

fn report_of(segment_samples: &[usize]) -> NoiseReport {
    NoiseReport {
        tau0: DT,
        samples: segment_samples.iter().sum(),
        segments: segment_samples
            .iter()
            .map(|&n| SegmentInfo {
                name: "rest".into(),
                start: 0.0,
                end: n as f64 * DT,
                samples: n,
                up_body: [0.0, 0.0, 1.0],
            })
            .collect(),
        sensors: vec![],
        warnings: vec![],
    }
}

/// The rule's threshold, from SP 1065's white-FM EDF by hand: at 400 Hz the
/// first octave τ ≥ 1 s is m = 512 (1.28 s), and
/// ν = [3(N−1)/(2m) − 2(N−2)/N]·4m²/(4m²+5) ≥ 30 needs N ≥ 10 923 phase
/// points (27.3 s) in one segment. So 27.0 s fails and 27.5 s passes.
#[test]
fn rule_threshold_matches_the_sp1065_edf_by_hand() {
    let nu = |n: f64, m: f64| {
        (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0)
    };
    assert!(nu(10_800.0, 512.0) < REPORT_MIN_EDF);
    assert!(nu(11_001.0, 512.0) > REPORT_MIN_EDF);
    assert!((allan::edf_oavar(11_001.0, 512.0, 0) - nu(11_001.0, 512.0)).abs() < 1e-9);
    let short = noise::adequacy(&report_of(&[10_799]));
    assert!(!short.enough, "{short:?}");
    // τ up to 0.64 s still passes EDF 30; 1.28 s does not.
    assert!(
        (short.longest_usable_tau_s - 0.64).abs() < 1e-12,
        "{short:?}"
    );
    let long = noise::adequacy(&report_of(&[11_000]));
    assert!(long.enough, "{long:?}");
    assert_eq!(long.usable_taus, 10); // m = 1 … 512
                                      // Two 15-s rests pool to EDF above 30 at m = 512 (Satterthwaite).
    let pooled = noise::adequacy(&report_of(&[6000, 6000]));
    assert!(pooled.enough, "{pooled:?}");
    // Segments shorter than 2m + 1 add nothing at m.
    let many_short = noise::adequacy(&report_of(&[1000; 40]));
    assert!(!many_short.enough, "{many_short:?}");
}

const SHORT_RESTS: &str = r#"name = "short rests"
[defaults]
align_s = 6.0
nav_s = 6.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0
[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }
[[operation]]
orientation = "E=+y N=+z U=+x"
turn = { axis = "E", angle_deg = 90.0 }
"#;

/// The section as the demo builds it: a collector fed by the simulation's
/// own sink (no second pass over the log).
fn section(plan_text: &str, prior_arw_factor: f64) -> AllanSection {
    let plan = sim::timed_plan(&Plan::from_toml_str(plan_text, "test").unwrap());
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 5);
    let (segs, opts) = noise::plan_rests(&plan, 1);
    let mut c = noise::Collector::new("sim", Some(&segs), &opts);
    sim::simulate(&plan, &unit, &truth, 5, |s| {
        c.push(s);
        Ok::<(), ()>(())
    })
    .unwrap();
    AllanSection::new(
        c.finish().and_then(|c| c.analyse(&opts)),
        unit.arw * prior_arw_factor,
        unit.vrw,
        "the rests of the test log",
    )
}

fn data_with(allan: AllanSection) -> ReportData {
    ReportData {
        title: "t".into(),
        tool_version: "sinscal test".into(),
        plan_name: "p".into(),
        plan_operations: vec![],
        unit_name: "nav".into(),
        rows: vec![],
        history: None,
        residuals: vec![],
        weakest: vec![],
        accuracy: None,
        allan: Some(allan),
        notes: vec![],
    }
}

/// A calibration whose prior ARW is 10 × the simulated one: the section
/// shows both plots and both tables, and flags the three gyros (10 × is
/// far outside an interval of a few per cent) but none of the
/// accelerometers more than chance allows.
#[test]
fn calibration_rests_give_plots_tables_and_flag_a_wrong_prior() {
    let s = section(common::plans::FOUR_OPS, 10.0);
    let AllanOutcome::Shown { report, adequacy } = &s.outcome else {
        panic!("{:?}", s.outcome);
    };
    assert!(adequacy.enough);
    assert_eq!(report.segments.len(), 8);
    let html = render_html(&data_with(s.clone()));
    for id in [
        "plot-allan-gyro",
        "plot-allan-accel",
        "table-allan-gyro",
        "table-allan-accel",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "{id} missing");
    }
    for name in [
        "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z",
    ] {
        assert!(html.contains(&format!(">{name}<")), "{name} row missing");
    }
    // Each gyro row carries the verdict with the ratio prior/fitted ≈ 10.
    let flagged = html.matches("no: prior/fitted = ").count();
    assert!(flagged >= 3, "{flagged} flagged");
    for g in report
        .sensors
        .iter()
        .filter(|s| s.kind == noise::SensorKind::Gyro)
    {
        let w = g.fit.as_ref().unwrap().get(noise::Term::White);
        let ratio = s.prior_arw / w.value;
        assert!((ratio - 10.0).abs() < 1.0, "{}: {ratio}", g.name);
    }
    let (md, svgs) = render_markdown(&data_with(s), "figs");
    assert!(md.contains("## Allan deviation of the rests"));
    assert!(md.contains("](figs/plot-allan-gyro.svg)"));
    assert_eq!(svgs.len(), 2);
}

#[test]
fn short_rests_say_so_instead_of_showing_nothing() {
    let s = section(SHORT_RESTS, 1.0);
    assert!(
        matches!(s.outcome, AllanOutcome::TooShort { .. }),
        "{:?}",
        s.outcome
    );
    let html = render_html(&data_with(s.clone()));
    assert!(html.contains("id=\"allan\""));
    assert!(
        html.contains(
            "Not shown: the rests are too short for an Allan analysis (the rests of the test log)"
        ),
        "{html}"
    );
    assert!(!html.contains("plot-allan-"), "no plot for too-short rests");
    let (md, svgs) = render_markdown(&data_with(s), "figs");
    assert!(md.contains("too short"), "{md}");
    assert!(svgs.is_empty());
}
