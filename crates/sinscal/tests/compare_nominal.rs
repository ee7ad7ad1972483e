//! The study's nominal model ([`sinscal::compare::StudyModel::Nominal`]): every
//! run takes the gains of the plan's nominal run and does only the data pass
//! of the information filter ([`sinscal::compare::NominalRun`]).
//!
//! First the algebra: that pass is the information filter itself, fed the
//! nominal model with the run's data. Then what the shortcut changes: the
//! model is evaluated at the true attitude instead of the computed one, a
//! second-order difference that is measured against the per-run model here.

use crate::common;
use sinscal::calibration::{filter_setup, model_noise, CalibrationOptions};
use sinscal::compare::{Study, StudyConfig, StudyModel, WindowedInformation};
use sinscal::errmodel::ModelBuilder;
use sinscal::filter::{Posterior, StoredModel};
use sinscal::imu::{ParamVector, UnitSpec};
use sinscal::nav::{run_plan, NavOptions, RecordCollector};
use sinscal::sim;

use crate::common::posterior_differences as differences;
use crate::common::reduced_default_plan as reduced_plan;

#[test]
fn the_data_pass_is_the_information_filter_on_the_nominal_model() {
    let plan = reduced_plan(14);
    let unit = UnitSpec::preset("nav").unwrap();
    let taus = vec![20.0, 45.0, 90.0];
    let mut config = StudyConfig::new(plan, unit.clone(), taus, 2, 1);
    config.model = StudyModel::Nominal;
    let study = Study::prepare(config).unwrap();
    assert_eq!(study.model(), StudyModel::Nominal);
    let timed = &study.timed;
    let opts = CalibrationOptions::for_unit(&unit);
    let nav = NavOptions {
        mode: opts.alignment,
        check_units: true,
    };

    // The nominal model: the ideal unit, no noise, on the study's timeline.
    let mut ideal = UnitSpec::preset("ideal").unwrap();
    ideal.truth = Some(ParamVector::zeros());
    let zero = sim::draw_truth(timed, &ideal, 0);
    let mut model = StoredModel::default();
    {
        let mut builder =
            ModelBuilder::new(timed, opts.alignment, model_noise(timed, &unit), &mut model)
                .split_rests_at(&study.windows.cutoffs);
        sim::with_stream(timed, &ideal, &zero, 0, |s| {
            run_plan(timed, s, nav, &mut builder)
        })
        .unwrap();
    }

    // A run's data: its velocity outputs and alignments.
    let seed = 5;
    let truth = sim::draw_truth(timed, &unit, seed);
    let mut data = RecordCollector::default();
    sim::with_stream(timed, &unit, &truth, seed, |s| {
        run_plan(timed, s, nav, &mut data)
    })
    .unwrap();

    // The run's rest means: the mean specific force of each rest span.
    let mut own: StoredModel = StoredModel::default();
    {
        let mut builder =
            ModelBuilder::new(timed, opts.alignment, model_noise(timed, &unit), &mut own)
                .split_rests_at(&study.windows.cutoffs);
        sim::with_stream(timed, &unit, &truth, seed, |s| {
            run_plan(timed, s, nav, &mut builder)
        })
        .unwrap();
    }

    // The nominal model with the run's measurements in it.
    for (k, start) in model.starts.iter_mut().enumerate() {
        start.gravity.z = data.alignments[k].f_mean.norm() - timed.gravity;
    }
    for (nominal, run) in model.rests.iter_mut().zip(&own.rests) {
        assert_eq!(nominal.len(), run.len());
        for (m, r) in nominal.iter_mut().zip(run) {
            assert_eq!(m.rest, r.rest);
            m.z = r.z;
        }
    }
    for (k, intervals) in model.intervals.iter_mut().enumerate() {
        let records: Vec<_> = data.records.iter().filter(|r| r.op == k).collect();
        for m in intervals.iter_mut() {
            let r = records
                .iter()
                .find(|r| (r.t_nav - m.t_nav).abs() < 1e-9)
                .expect("the run has every output of the nominal run");
            m.z = nalgebra::Vector2::new(r.v_e, r.v_n);
        }
    }
    let setup = filter_setup(timed, &unit, opts.gravity_measurement);
    let mut info = WindowedInformation::new(&setup, study.windows.cutoffs.clone());
    model.replay(&mut info).unwrap();

    let windows = study.run_windows(&truth, seed).unwrap();
    for (w, tau) in study.windows.taus.iter().enumerate() {
        let reference = info.posterior(w).unwrap();
        let (de, ds) = differences(&reference, &windows.kf[w]);
        eprintln!("τ = {tau} s: data pass vs information filter: estimates {de:.2e} σ, σ {ds:.2e}");
        // The same arithmetic in another order: rounding (measured ~1e-12).
        assert!(de < 1e-9 && ds < 1e-9, "τ = {tau}: {de} {ds}");
    }
}

#[test]
fn a_run_off_the_recorded_timeline_is_refused() {
    use sinscal::compare::NominalRun;
    use sinscal::filter::FilterError;
    use sinscal::nav::{NavObserver, NavRecord};

    let plan = reduced_plan(1);
    let unit = UnitSpec::preset("nav").unwrap();
    let mut config = StudyConfig::new(plan, unit.clone(), vec![20.0], 2, 1);
    config.model = StudyModel::Nominal;
    let study = Study::prepare(config).unwrap();
    let nominal = study.nominal.as_ref().expect("nominal model");
    let timed = &study.timed;
    let mut data = RecordCollector::default();
    let nav = NavOptions::default();
    let truth = sim::draw_truth(timed, &unit, 3);
    sim::with_stream(timed, &unit, &truth, 3, |s| {
        run_plan(timed, s, nav, &mut data)
    })
    .unwrap();
    let outputs: Vec<NavRecord> = data
        .records
        .iter()
        .copied()
        .filter(|r| r.t_nav > 0.0)
        .collect();

    // Every output but one, shifted by a millisecond: refused at that output.
    let mut run = NominalRun::new(nominal, timed.gravity);
    run.on_alignment(0, &data.alignments[0]).unwrap();
    let mut shifted = outputs[3];
    shifted.t_nav += 1e-3;
    for r in &outputs[..3] {
        run.on_output(r).unwrap();
    }
    let e = run.on_output(&shifted).unwrap_err();
    assert!(
        matches!(
            e,
            sinscal::errmodel::ModelError::Sink(FilterError::OffTimeline { op: 1, .. })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("not on the same timeline"), "{e}");

    // An operation that ends early: refused at its end.
    let mut run = NominalRun::new(nominal, timed.gravity);
    run.on_alignment(0, &data.alignments[0]).unwrap();
    for r in &outputs[..outputs.len() / 2] {
        run.on_output(r).unwrap();
    }
    let e = run.on_operation_end(0).unwrap_err();
    assert!(
        matches!(
            e,
            sinscal::errmodel::ModelError::Sink(FilterError::MissingOutput { op: 1, .. })
        ),
        "{e}"
    );

    // The whole operation goes through
    // (its steps too: they give the rests' mean specific force).
    let mut run = NominalRun::new(nominal, timed.gravity);
    sim::with_stream(timed, &unit, &truth, 3, |s| {
        run_plan(timed, s, nav, &mut run)
    })
    .unwrap();
}

/// RMS and largest difference (in the per-run σ) of the nominal study's
/// estimates from the per-run study's on the same logs.
fn nominal_minus_per_run(
    nominal: &Study,
    per_run: &Study,
    logs: &[Vec<sinscal::io::ImuSample>],
) -> (f64, f64, Vec<Posterior>) {
    let (mut s, mut n, mut worst) = (0.0, 0.0, 0.0f64);
    let mut posteriors = Vec::new();
    let gains = nominal.nominal.as_ref().expect("nominal model");
    for log in logs {
        let a = per_run
            .run_windows_on(log.iter().copied().map(Ok))
            .unwrap()
            .kf[0]
            .clone();
        let b = nominal
            .run_windows_nominal_on(gains, log.iter().copied().map(Ok))
            .unwrap()
            .kf[0]
            .clone();
        for i in 0..27 {
            let d = (b.estimate[i] - a.estimate[i]) / a.sigma(i);
            s += d * d;
            n += 1.0;
            worst = worst.max(d.abs());
        }
        posteriors.push(a);
    }
    ((s / n).sqrt(), worst, posteriors)
}

#[test]
fn the_nominal_model_differs_from_the_runs_own_in_second_order() {
    use sinscal::calibration::calibrate;
    let plan = reduced_plan(14);
    let unit = UnitSpec::preset("nav").unwrap();
    let mut config = StudyConfig::new(plan, unit.clone(), vec![60.0], 2, 1);
    let per_run = Study::prepare(config.clone()).unwrap();
    assert_eq!(per_run.model(), StudyModel::PerRun);
    config.model = StudyModel::Nominal;
    let nominal = Study::prepare(config).unwrap();
    let timed = &per_run.timed;
    let seeds = [11u64, 12, 13];
    // Logs with the instrument errors scaled by `scale` (1 = drawn from the
    // prior) and the noise on or off.
    let logs = |scale: f64, noise: bool| -> Vec<Vec<sinscal::io::ImuSample>> {
        seeds
            .iter()
            .map(|&seed| {
                let mut u = unit.clone();
                u.noise = noise;
                let mut truth = sim::draw_truth(timed, &unit, seed);
                truth.params *= scale;
                if !noise {
                    truth.heading_errors.iter_mut().for_each(|h| *h = 0.0);
                    truth.gravity_error = 0.0;
                }
                common::simulate_truth_to_vec(timed, &u, &truth, seed).1
            })
            .collect()
    };

    // Without instrument errors the nominal run is the run without noise:
    // the models differ by the noise in the measured turn rates and in the
    // computed attitude only.
    let (rms0, worst0, _) = nominal_minus_per_run(&nominal, &per_run, &logs(0.0, true));
    // With them, by terms of second order in the errors: doubling the
    // errors (noise off, so nothing else changes) quadruples the difference.
    let (rms1, _, _) = nominal_minus_per_run(&nominal, &per_run, &logs(1.0, false));
    let (rms2, _, _) = nominal_minus_per_run(&nominal, &per_run, &logs(2.0, false));
    let drawn = logs(1.0, true);
    let (rms, worst, one_pass) = nominal_minus_per_run(&nominal, &per_run, &drawn);
    // The one-pass calibration against the one iterated to convergence.
    let mut opts = CalibrationOptions::for_unit(&unit);
    opts.max_iterations = 8;
    opts.tolerance_sigma = 1e-4;
    let (mut s, mut n) = (0.0, 0.0);
    for (log, a) in drawn.iter().zip(&one_pass) {
        let it = calibrate(timed, &unit, &opts, || Ok(log.iter().copied().map(Ok))).unwrap();
        for i in 0..27 {
            let d = (a.estimate[i] - it.posterior.estimate[i]) / a.sigma(i);
            s += d * d;
            n += 1.0;
        }
    }
    let iterated = (s / n).sqrt();
    eprintln!(
        "nominal − per-run, RMS (worst) in σ: no instrument errors {rms0:.4} ({worst0:.4}); \
         1σ errors {rms:.3} ({worst:.3}); noise-free 1× {rms1:.4}, 2× {rms2:.4} (ratio {:.2}); \
         per-run − iterated {iterated:.4}",
        rms2 / rms1
    );
    // Measured 0.0019 (0.0055): the noise's share, a hundredth of σ.
    assert!(rms0 < 0.01 && worst0 < 0.02, "{rms0} {worst0}");
    // Second order: 4× for 2× errors; a quarter either way for the
    // third-order terms and the rounding.
    assert!((3.0..5.0).contains(&(rms2 / rms1)), "{rms1} {rms2}");
    // Measured 0.23 (0.61): the approximation's price on the nav unit.
    assert!(rms < 0.4 && worst < 1.0, "{rms} {worst}");
    // The one-pass calibration is the iterated one to 0.02 σ (measured): the
    // per-run model, not the nominal one, is the tool's.
    assert!(iterated < 0.05, "{iterated}");
}
