//! The gravity measurement of every rest (docs/model.md §3, "Gravity
//! measurement"): |f̄| − g_site over each rest span of the nonlinear
//! simulator's log against its linear prediction h·c, term by term at 10σ;
//! and what it adds on the 19-position plan (one alignment, 18 rests),
//! against the same analysis with the alignment's measurement only.

use sinscal::analysis::analyze;
use sinscal::calibration::{build_model, CalibrationOptions};
use sinscal::filter::{Posterior, StoredModel};
use sinscal::imu::{Param, ParamVector, UnitSpec};
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::telescope::{VecC, NC_31};

use crate::common;

fn plan19() -> Plan {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../plans/multiposition-19.toml");
    Plan::from_path(&path).expect("the shipped plan is valid")
}

/// Worst |z − h·c| over the rests of a noise-free log with errors `p` and
/// site-gravity error `dg`, as a fraction of `bound`, and the number of rests.
fn worst_rest_mismatch(
    plan: &Plan,
    model_unit: &UnitSpec,
    p: ParamVector,
    dg: f64,
    bound: f64,
) -> (f64, usize) {
    let unit = common::unit_with_errors(p);
    let mut truth = sim::draw_truth(plan, &unit, 0);
    truth.gravity_error = dg;
    let (run, samples) = common::simulate_truth_to_vec(plan, &unit, &truth, 0);
    let opts = CalibrationOptions::for_unit(model_unit);
    let mut model = StoredModel::<NC_31>::default();
    build_model::<NC_31, _, _>(
        &run.plan,
        model_unit,
        &opts,
        samples.iter().copied().map(Ok),
        &mut model,
        None,
    )
    .expect("the model of a simulated log");
    let c = VecC::<NC_31>::from_fn(|i, _| if i < NC_31 - 1 { p[i] } else { dg });
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for rests in &model.rests {
        for m in rests {
            let predicted = (m.row * c)[0];
            worst = worst.max((m.z - predicted).abs() / bound);
            n += 1;
        }
    }
    (worst, n)
}

#[test]
fn rest_means_match_the_nonlinear_chain_term_by_term() {
    let plan = plan19();
    let nav31 = UnitSpec::preset("nav-31").unwrap();
    let g = plan.gravity;
    let mut params = vec![Param::BAx, Param::BAy, Param::BAz];
    params.extend([Param::SAx, Param::SAy, Param::SAz]);
    params.extend([Param::K2x, Param::K2y, Param::K2z]);
    for param in params {
        let i = param.index();
        let mut p = ParamVector::zeros();
        p[i] = 10.0 * nav31.prior_sigma[i];
        // The specific-force error the term makes at 1 g (m/s²): the
        // signal, and through its square the dropped second order
        // |Δf_h|²/(2g) (a horizontal error, and the computed attitude it
        // tilts, change |f| at that order only).
        let signal = match param {
            Param::BAx | Param::BAy | Param::BAz => p[i],
            Param::SAx | Param::SAy | Param::SAz => p[i] * g,
            _ => p[i] * g * g,
        };
        // What first order leaves out, for an error Δf of |Δf| ≤ `signal`:
        // |g·u + Δf| − g − u·Δf = |Δf_⊥|²/(2g) + …, and the row taken at
        // the computed up u + δ, tilted by the alignment's |Δf_⊥|/g (the
        // tilt stays fixed in the navigation frame through the turns), which
        // adds δ·Δf ≤ |Δf|²/g: at most 1.5·|Δf|²/g, reached by a horizontal
        // bias in a rest where its axis lies opposite to where it lay at
        // the alignment.
        let second_order = signal * signal / g;
        let (w, n) = worst_rest_mismatch(&plan, &nav31, p, 0.0, second_order);
        eprintln!(
            "{:6} at 10σ: signal {signal:.2e} m/s², worst |z − h·c| {:.2e} of |Δf|²/g ({n} rests)",
            param.name(),
            w
        );
        // One alignment (the operation start's measurement) and 18 rests.
        assert_eq!(n, 18);
        assert!(w <= 1.5, "{}: {w}", param.name());
    }
    // δg alone: |f̄| − g = δg at every rest, to rounding.
    let dg = 10.0 * plan.gravity_sigma;
    let (w, _) = worst_rest_mismatch(&plan, &nav31, ParamVector::zeros(), dg, dg);
    eprintln!("dg at 10σ: worst |z − h·c| {w:.2e} of δg");
    assert!(w < 1e-6, "{w}");
}

/// The analysis of `plan` (nav-31) with the rests' gravity measurements
/// and with the alignment's only.
fn posteriors(plan: &Plan) -> (Posterior, Posterior) {
    let unit = UnitSpec::preset("nav-31").unwrap();
    let mut opts = CalibrationOptions::for_unit(&unit);
    let every = analyze(plan, &unit, &opts, None).unwrap().posterior;
    opts.rest_gravity = false;
    let alignment = analyze(plan, &unit, &opts, None).unwrap().posterior;
    (every, alignment)
}

#[test]
fn the_rests_determine_the_vertical_terms_of_the_19_position_plan() {
    let unit = UnitSpec::preset("nav-31").unwrap();
    let g = plan19().gravity;
    // With a surveyed site gravity (1e-5 m/s²), so that the mean scale
    // factor is not bound by normal gravity's 3e-4 m/s².
    let mut file = plan19().to_file();
    file.site.gravity_m_s2 = Some(g);
    file.site.gravity_sigma_m_s2 = Some(1e-5);
    let surveyed = Plan::from_file(file, "surveyed").unwrap();
    for (name, plan) in [("normal gravity", plan19()), ("surveyed gravity", surveyed)] {
        let (every, alignment) = posteriors(&plan);
        let ratio = |p: Param| every.sigma(p.index()) / alignment.sigma(p.index());
        eprintln!("{name}:");
        for p in Param::ALL.iter().take(NC_31 - 1) {
            eprintln!(
                "  {:10} σ/prior: alignment only {:.4}, every rest {:.4}",
                p.name(),
                alignment.sigma(p.index()) / unit.prior_sigma[p.index()],
                every.sigma(p.index()) / unit.prior_sigma[p.index()]
            );
            // More data never loses information (rounding aside).
            assert!(ratio(*p) <= 1.0 + 1e-9, "{}", p.name());
        }
        let axes = [
            (Param::BAx, Param::SAx, Param::K2x),
            (Param::BAy, Param::SAy, Param::K2y),
            (Param::BAz, Param::SAz, Param::K2z),
        ];
        for (b, s, k2) in axes {
            // Up and down give b + k2·g² (± s·g) to ~1 µg, the horizontal
            // channel b when the axis lies level: k2·g² is then known as
            // well as the bias (within 5%), and both improve.
            let k2_g2 = every.sigma(k2.index()) * g * g;
            let rel = k2_g2 / every.sigma(b.index()) - 1.0;
            assert!(rel.abs() < 0.05, "{}: {rel}", k2.name());
            assert!(
                ratio(k2) < 0.7 && ratio(b) < 0.7,
                "{} {}",
                ratio(k2),
                ratio(b)
            );
            if name == "surveyed gravity" {
                // Up and down give s·g + δg: with δg known to 1 µg, s to
                // ~1 ppm, against the alignment's one position.
                assert!(ratio(s) < 0.3, "{}: {}", s.name(), ratio(s));
            }
        }
    }
}
