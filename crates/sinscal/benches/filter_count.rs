//! Instruction count of the structured filter per output interval, for
//! `valgrind --tool=callgrind` (repeatable on a shared machine, unlike a
//! timing): builds the error model of a short three-operation plan once,
//! then replays it into a fresh structured filter `repeats` times. The
//! difference of the counts at two repeat numbers, divided by the
//! difference of the interval numbers, is the cost of one interval.
//!
//! ```text
//! cargo bench -p sinscal --bench filter_count --no-run
//! B=$(ls -t target/release/deps/filter_count-* | grep -v '\.d$' | head -1)
//! cg() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | grep -E 'refs|intervals'; }
//! cg $B nav 1; cg $B nav 6
//! ```
//! (`nav-31`, `nav-46` for the extended term sets.) `cargo bench` runs it
//! once with the defaults (`nav 1`).

use std::hint::black_box;

use sinscal::calibration::{build_model, filter_setup, CalibrationOptions};
use sinscal::filter::structured::StructuredFilter;
use sinscal::filter::{StoredModel, TelescopicFilter};
use sinscal::imu::{TermSet, UnitSpec};
use sinscal::plan::Plan;
use sinscal::sim;
use sinscal::telescope::{NC, NC_31, NC_46};

const PLAN: &str = r#"
name = "short-3"
[bench]
sample_rate_hz = 400.0
output_rate_hz = 10.0
gap_s = 10.0
vibration_sigma_m_s = 1e-4
[defaults]
align_s = 60.0
nav_s = 30.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0
[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }
[[operation]]
orientation = "E=+x N=+y U=+z"
tilt = "N-45"
turn = { axis = "E", angle_deg = 90.0 }
[[operation]]
orientation = "E=+y N=+z U=+x"
turn = { axis = "N", angle_deg = 135.0 }
"#;

fn replay<const C: usize>(preset: &str, repeats: usize) {
    let plan = sim::timed_plan(&Plan::from_toml_str(PLAN, "short-3").unwrap());
    let unit = UnitSpec::preset(preset).unwrap();
    let truth = sim::draw_truth(&plan, &unit, 1);
    let opts = CalibrationOptions::for_unit(&unit);
    let mut model = StoredModel::<C>::default();
    sim::with_stream(&plan, &unit, &truth, 1, |s| {
        build_model::<C, _, _>(&plan, &unit, &opts, s, &mut model, None)
    })
    .unwrap();
    let setup = filter_setup(&plan, &unit, true);
    let n: usize = model.intervals.iter().map(Vec::len).sum();
    for _ in 0..repeats {
        let mut f = StructuredFilter::<C>::new(setup.clone());
        model.replay(&mut f).unwrap();
        black_box(f.posterior());
    }
    println!("{preset}: {n} intervals, {repeats} replays");
}

fn main() {
    // Without the flags `cargo bench` passes (`--bench`).
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let preset = args.first().map_or("nav", String::as_str);
    let repeats: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    match UnitSpec::preset(preset).map(|u| u.terms) {
        Some(TermSet::Toolbox31) => replay::<NC_31>(preset, repeats),
        Some(TermSet::Full46) => replay::<NC_46>(preset, repeats),
        _ => replay::<NC>(preset, repeats),
    }
}
