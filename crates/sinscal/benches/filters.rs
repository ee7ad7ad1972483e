//! Structured vs dense telescopic filter on the default plan (same stored
//! model, one benchmark group), the structured filter with 27, 31 and 46
//! parameters (its own model each, one group), and `calibrate` end to end
//! from a CSV log.
//!
//! cargo bench --bench filters

use criterion::{criterion_group, criterion_main, Criterion};
use sinscal::calibration::{build_model, calibrate, filter_setup, CalibrationOptions};
use sinscal::filter::dense::DenseFilter;
use sinscal::filter::sequential::SequentialFilter;
use sinscal::filter::structured::StructuredFilter;
use sinscal::filter::{StoredModel, TelescopicFilter};
use sinscal::imu::UnitSpec;
use sinscal::io::{ImuCsvReader, ImuCsvWriter};
use sinscal::plan::Plan;
use sinscal::sim;

fn filters(c: &mut Criterion) {
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 1);
    let opts = CalibrationOptions::for_unit(&unit);
    let mut model: StoredModel = StoredModel::default();
    sim::with_stream(&plan, &unit, &truth, 1, |s| {
        build_model(&plan, &unit, &opts, s, &mut model, None)
    })
    .unwrap();
    let setup = filter_setup(&plan, &unit, true);
    let mut g = c.benchmark_group("telescopic filter, default plan");
    g.sample_size(10);
    g.bench_function("structured", |b| {
        b.iter(|| {
            let mut f = StructuredFilter::new(setup.clone());
            model.replay(&mut f).unwrap();
            f.posterior()
        })
    });
    g.bench_function("sequential", |b| {
        b.iter(|| {
            let mut f = SequentialFilter::new(setup.clone());
            model.replay(&mut f).unwrap();
            f.posterior()
        })
    });
    g.bench_function("dense", |b| {
        b.iter(|| {
            let mut f = DenseFilter::new(setup.clone(), &model.starts);
            model.replay(&mut f).unwrap();
            f.posterior()
        })
    });
    g.finish();
}

/// The structured filter on the model of one term set.
fn structured_with<const C: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    preset: &str,
) {
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset(preset).unwrap();
    let truth = sim::draw_truth(&plan, &unit, 1);
    let opts = CalibrationOptions::for_unit(&unit);
    let mut model = StoredModel::<C>::default();
    sim::with_stream(&plan, &unit, &truth, 1, |s| {
        build_model::<C, _, _>(&plan, &unit, &opts, s, &mut model, None)
    })
    .unwrap();
    let setup = filter_setup(&plan, &unit, true);
    g.bench_function(format!("structured, {} parameters", C - 1), |b| {
        b.iter(|| {
            let mut f = StructuredFilter::<C>::new(setup.clone());
            model.replay(&mut f).unwrap();
            f.posterior()
        })
    });
}

fn term_sets(c: &mut Criterion) {
    let mut g = c.benchmark_group("structured filter by term set, default plan");
    g.sample_size(10);
    structured_with::<{ sinscal::telescope::NC }>(&mut g, "nav");
    structured_with::<{ sinscal::telescope::NC_31 }>(&mut g, "nav-31");
    structured_with::<{ sinscal::telescope::NC_46 }>(&mut g, "nav-46");
    g.finish();
}

fn calibrate_from_csv(c: &mut Criterion) {
    let plan = sim::timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, 2);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.csv");
    let mut w = ImuCsvWriter::create(&path).unwrap();
    sim::simulate(&plan, &unit, &truth, 2, |s| w.write(s)).unwrap();
    w.commit().unwrap();
    let opts = CalibrationOptions::for_unit(&unit);
    let mut g = c.benchmark_group("calibrate end to end (CSV, default plan, 400 Hz)");
    g.sample_size(10);
    g.bench_function("calibrate", |b| {
        b.iter(|| {
            calibrate(&plan, &unit, &opts, || {
                ImuCsvReader::open(&path, Some(1.0 / plan.sample_rate_hz))
            })
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, filters, term_sets, calibrate_from_csv);
criterion_main!(benches);
