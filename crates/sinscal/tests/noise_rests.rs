//! `sinscal noise --plan` on a multi-turn plan uses every rest between
//! turns that is long enough for the report rule, not only the rests
//! before the first and after the last turn: on the simulated 19-position
//! log (plans/multiposition-19.toml, 100 Hz, a 70 s alignment, 18 turns
//! with 90 s and 40 s rests between them) that is 19 segments and 840 s
//! of rest instead of 2 and 110 s.

use std::path::PathBuf;

use sinscal::noise::{self, rest_long_enough, Term, PLAN_REST_MARGIN_S};
use sinscal::plan::Plan;
use sinscal::{imu::UnitSpec, sim};

fn plan19() -> Plan {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml");
    sim::timed_plan(&Plan::from_path(&path).expect("the shipped plan is valid"))
}

#[test]
fn the_rule_for_a_rest_between_turns() {
    // 4 clusters of the first octave cluster time at or above 1 s (1.28 s at
    // 100, 200 and 400 Hz) after 0.5 s trimmed at each end: 6.12 s.
    for rate in [100.0, 200.0, 400.0] {
        let tau0 = 1.0 / rate;
        assert!(rest_long_enough(6.12 + 2.0 * tau0, tau0), "{rate}");
        assert!(!rest_long_enough(6.12 - 2.0 * tau0, tau0), "{rate}");
    }
    assert!(!rest_long_enough(0.0, 0.01) && !rest_long_enough(1.0, 0.01));
    assert!(rest_long_enough(40.0, 0.01));
}

#[test]
fn every_rest_of_the_19_position_plan_is_a_segment_and_no_turn_is() {
    let plan = plan19();
    let op = &plan.operations[0];
    let segs = noise::rest_segments(&plan, false);
    let names: Vec<&str> = segs.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(segs.len(), 19, "{names:?}");
    assert!(names[0].ends_with("alignment and pre-turn rest"));
    for j in 1..18 {
        assert!(
            names[j].ends_with(&format!("rest after turn {j}")),
            "{names:?}"
        );
    }
    assert!(names[18].ends_with("rest after the last turn (18)"));
    // The analysed part of each segment (margin trimmed) overlaps no turn
    // and stays PLAN_REST_MARGIN_S away from every turn.
    for s in &segs {
        let (a, b) = (s.start + PLAN_REST_MARGIN_S, s.end - PLAN_REST_MARGIN_S);
        assert!(b > a);
        for (t0, t1) in op.turns() {
            assert!(b <= t0 - PLAN_REST_MARGIN_S + 1e-9 || a >= t1 + PLAN_REST_MARGIN_S - 1e-9);
        }
    }
    let rest: f64 = segs.iter().map(|s| s.end - s.start).sum();
    // 1002 s less 18 turns of 9 s.
    assert!((rest - 840.0).abs() < 1e-6, "{rest}");
    // A plan whose rests between turns are too short adds none of them.
    let mut short = plan.clone();
    short.sample_rate_hz = 100.0;
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../plans/multiposition-19.toml"),
    )
    .unwrap()
    .replace("rest_s = 40.0", "rest_s = 5.0")
    .replace("rest_s = 90.0", "rest_s = 5.0");
    let short = sim::timed_plan(&Plan::from_toml_str(&text, "short-rests").unwrap());
    let n = noise::rest_segments(&short, false).len();
    assert_eq!(n, 2, "{:?}", noise::rest_segments(&short, false));
}

/// The white-noise terms from the 19 rests of a simulated log against the
/// unit's simulated ARW and VRW: within 3σ of the fit on every sensor (six
/// at 99.73 % each: 98 % together). The bench vibration is off, so that
/// the accelerometers' white term is the VRW alone (tests/allan.rs has the
/// vibration's share). The fit's σ is below 1/√2 of that from the first
/// and the last rest alone (108 s of trimmed rest against 821 s; measured
/// ratios 0.21–0.62 on seed 31).
#[test]
fn the_19_rests_give_the_simulated_white_noise() {
    let mut plan = plan19();
    plan.vibration_sigma = 0.0;
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 31);
    let (segs, opts) = noise::plan_rests(&plan, 1);
    let ends = vec![segs[0].clone(), segs[segs.len() - 1].clone()];
    let (all, two) = sim::with_stream(&plan, &unit, &truth, 31, |it| {
        let mut all = noise::Collector::new("sim", Some(&segs), &opts);
        let mut two = noise::Collector::new("sim", Some(&ends), &opts);
        for s in it {
            let s = s.unwrap();
            all.push(&s);
            two.push(&s);
        }
        let done = |c: noise::Collector| c.finish().unwrap().analyse(&opts).unwrap();
        (done(all), done(two))
    });
    assert_eq!(all.segments.len(), 19);
    assert!(noise::adequacy(&all).enough);
    // 820 s against 108 s of trimmed rest at 100 Hz.
    assert!(
        all.samples > 7 * two.samples,
        "{} {}",
        all.samples,
        two.samples
    );
    for (k, (a, b)) in all.sensors.iter().zip(&two.sensors).enumerate() {
        let truth_white = if k < 3 { unit.arw } else { unit.vrw };
        let w = a.fit.as_ref().unwrap().get(Term::White);
        let w2 = b.fit.as_ref().unwrap().get(Term::White);
        eprintln!(
            "{}: white {:.4e} ± {:.2e} (19 rests), {:.4e} ± {:.2e} (first and last), simulated {truth_white:.4e}",
            a.name, w.value, w.sigma, w2.value, w2.sigma
        );
        assert!((w.value - truth_white).abs() <= 3.0 * w.sigma, "{}", a.name);
        // At least what twice the data would give (1/√2); the fit's other
        // terms keep it from the full √(110/820).
        assert!(
            w.sigma < std::f64::consts::FRAC_1_SQRT_2 * w2.sigma,
            "{}",
            a.name
        );
    }
}
