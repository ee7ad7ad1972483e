//! Malformed inputs at every file boundary (plan TOML, IMU log CSV, unit
//! TOML): each must be rejected with a message that names the file, the
//! line or field, and what was expected, and nothing may panic.
//!
//! The tests are tables: one row per defect, the text (or a one-line edit
//! of a valid file), and the fragments the message must contain. Every row
//! is run even when an earlier one fails, and all failures are reported
//! together.

use std::path::Path;

use sinscal::imu::UnitSpec;
use sinscal::io::ImuCsvReader;
use sinscal::plan::Plan;

use crate::common::tables::check_table;

/// The problems with a result: accepted, or a message without a fragment.
fn problems<T>(result: Result<T, String>, expect: &[String]) -> Vec<String> {
    match result {
        Ok(_) => vec!["accepted, expected an error".into()],
        Err(msg) => expect
            .iter()
            .filter(|e| !msg.contains(e.as_str()))
            .map(|e| format!("message lacks {e:?}:\n    {msg}"))
            .collect(),
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// 1-based line of the first line of `text` that contains `needle` at or
/// after the `nth` (1-based) line containing `after`.
fn line_of(text: &str, after: &str, nth: usize, needle: &str) -> usize {
    let mut seen = 0;
    for (i, l) in text.lines().enumerate() {
        if l.contains(after) {
            seen += 1;
        }
        if seen >= nth && l.contains(needle) {
            return i + 1;
        }
    }
    panic!("test bug: {needle:?} not found after {nth}×{after:?}")
}

// ------------------------------------------------------------------- plans

/// A valid two-operation plan; the cases edit one line of it, mostly in the
/// second operation so that messages must name `operation[2]`.
const PLAN: &str = r#"name = "probe"

[site]
lat_deg = 55.75
lon_deg = 37.6
height_m = 200.0

[bench]
sample_rate_hz = 400.0
output_rate_hz = 10.0
gap_s = 5.0
vibration_sigma_m_s = 1e-4

[defaults]
align_s = 30.0
nav_s = 10.0
rate_deg_s = 30.0
accel_deg_s2 = 100.0

[[operation]]
orientation = "E=+x N=+y U=+z"
turn = { axis = "U", angle_deg = 180.0 }

[[operation]]
orientation = "E=+y N=+z U=+x"
align_s = 30.0
nav_s = 10.0
turn = { axis = "E", angle_deg = 90.0 }
"#;

/// PLAN with the `nth` (1-based) occurrence of `old` replaced by `new`.
fn edit(nth: usize, old: &str, new: &str) -> String {
    let at = PLAN
        .match_indices(old)
        .nth(nth - 1)
        .unwrap_or_else(|| panic!("test bug: {old:?} #{nth} not in PLAN"))
        .0;
    format!("{}{}{}", &PLAN[..at], new, &PLAN[at + old.len()..])
}

struct PlanCase {
    what: &'static str,
    text: String,
    expect: Vec<String>,
}

fn plan_case(what: &'static str, text: String, expect: &[&str]) -> PlanCase {
    PlanCase {
        what,
        text,
        expect: strings(expect),
    }
}

fn plan_cases() -> Vec<PlanCase> {
    let op2 = |line: &str| line_of(PLAN, "[[operation]]", 2, line);
    let turn2_line = format!("line {}", op2("turn ="));
    let op2_line = format!("line {}", op2("[[operation]]"));
    let mut v = vec![
        // Durations.
        plan_case(
            "negative defaults.align_s",
            edit(1, "align_s = 30.0", "align_s = -5.0"),
            &["field 'defaults.align_s'", "expected a positive", "got -5"],
        ),
        plan_case(
            "zero defaults.nav_s",
            edit(1, "nav_s = 10.0", "nav_s = 0.0"),
            &["field 'defaults.nav_s'", "expected a positive", "got 0"],
        ),
        plan_case(
            "negative operation align_s",
            edit(2, "align_s = 30.0", "align_s = -30.0"),
            &[
                "field 'operation[2].align_s'",
                "expected a positive",
                "got -30",
            ],
        ),
        plan_case(
            "zero operation nav_s",
            edit(2, "nav_s = 10.0", "nav_s = 0"),
            &["field 'operation[2].nav_s'", "expected a positive", "got 0"],
        ),
        plan_case(
            "negative pre_s",
            edit(2, "nav_s = 10.0", "nav_s = 10.0\npre_s = -1.0"),
            &["field 'operation[2].pre_s'", "expected a non-negative"],
        ),
        plan_case(
            "negative gap_s",
            edit(1, "gap_s = 5.0", "gap_s = -5.0"),
            &["field 'bench.gap_s'", "expected a non-negative"],
        ),
        // Axes, orientations, tilts.
        plan_case(
            "unknown turn axis",
            edit(1, r#"axis = "E""#, r#"axis = "X""#),
            &[
                "field 'operation[2].turn.axis'",
                "unknown axis 'X'",
                "expected E, N or U",
            ],
        ),
        plan_case(
            "lower-case turn axis",
            edit(1, r#"axis = "E""#, r#"axis = "east""#),
            &[
                "field 'operation[2].turn.axis'",
                "'east'",
                "expected E, N or U",
            ],
        ),
        plan_case(
            "unknown tilt axis",
            edit(2, "align_s = 30.0", "align_s = 30.0\ntilt = \"Q+45\""),
            &[
                "field 'operation[2].tilt'",
                "unknown axis 'Q'",
                "expected E, N or U",
            ],
        ),
        plan_case(
            "tilt without angle",
            edit(2, "align_s = 30.0", "align_s = 30.0\ntilt = \"N\""),
            &["field 'operation[2].tilt'", "expected AXIS±deg"],
        ),
        plan_case(
            "left-handed orientation",
            edit(1, "E=+y N=+z U=+x", "E=+y N=+z U=-x"),
            &[
                "field 'operation[2].orientation'",
                "not a right-handed orientation",
            ],
        ),
        plan_case(
            "orientation with a body axis twice",
            edit(1, "E=+y N=+z U=+x", "E=+y N=+y U=+x"),
            &["field 'operation[2].orientation'", "each body axis once"],
        ),
        plan_case(
            "orientation with two assignments",
            edit(1, "E=+y N=+z U=+x", "E=+y N=+z"),
            &[
                "field 'operation[2].orientation'",
                "expected three assignments",
            ],
        ),
        plan_case(
            "orientation with an unknown body axis",
            edit(1, "E=+y N=+z U=+x", "E=+y N=+z U=+w"),
            &[
                "field 'operation[2].orientation'",
                "unknown body axis 'w'",
                "expected x, y or z",
            ],
        ),
        plan_case(
            "orientation with an unknown nav axis",
            edit(1, "E=+y N=+z U=+x", "E=+y N=+z D=+x"),
            &[
                "field 'operation[2].orientation'",
                "unknown nav axis 'D'",
                "expected E, N or U",
            ],
        ),
        // Non-finite numbers (TOML nan / inf).
        plan_case(
            "nan align_s",
            edit(2, "align_s = 30.0", "align_s = nan"),
            &["field 'operation[2].align_s'", "finite", "got NaN"],
        ),
        plan_case(
            "inf nav_s",
            edit(2, "nav_s = 10.0", "nav_s = inf"),
            &["field 'operation[2].nav_s'", "finite", "got inf"],
        ),
        plan_case(
            "inf turn angle",
            edit(1, "angle_deg = 90.0", "angle_deg = -inf"),
            &[
                "field 'operation[2].turn.angle_deg'",
                "expected a finite angle",
            ],
        ),
        plan_case(
            "nan turn rate",
            edit(1, "angle_deg = 90.0", "angle_deg = 90.0, rate_deg_s = nan"),
            &[
                "field 'operation[2].turn.rate_deg_s'",
                "positive finite",
                "NaN",
            ],
        ),
        plan_case(
            "nan latitude",
            edit(1, "lat_deg = 55.75", "lat_deg = nan"),
            &[
                "field 'site.lat_deg'",
                "expected a finite number in [-89, 89]",
            ],
        ),
        plan_case(
            "latitude at the pole",
            edit(1, "lat_deg = 55.75", "lat_deg = 90.0"),
            &[
                "field 'site.lat_deg'",
                "expected a finite number in [-89, 89]",
                "got 90",
            ],
        ),
        plan_case(
            "nan start_s",
            edit(2, "nav_s = 10.0", "nav_s = 10.0\nstart_s = nan"),
            &["field 'operation[2].start_s'", "expected a finite time"],
        ),
        plan_case(
            "nan vibration",
            edit(1, "vibration_sigma_m_s = 1e-4", "vibration_sigma_m_s = nan"),
            &["field 'bench.vibration_sigma_m_s'", "finite"],
        ),
        // Missing required fields: the toml crate gives the line, the note
        // says where the field belongs.
        plan_case(
            "missing turn",
            edit(1, "turn = { axis = \"E\", angle_deg = 90.0 }\n", ""),
            &[
                &op2_line,
                "missing field `turn`",
                "operation 2",
                "needs `orientation`",
            ],
        ),
        plan_case(
            "missing orientation",
            edit(1, "orientation = \"E=+y N=+z U=+x\"\n", ""),
            &[&op2_line, "missing field `orientation`", "operation 2"],
        ),
        plan_case(
            "missing turn angle",
            edit(1, ", angle_deg = 90.0", ""),
            &[
                &turn2_line,
                "missing field `angle_deg`",
                "operation 2",
                "needs `axis`",
            ],
        ),
        plan_case(
            "missing site longitude",
            edit(1, "lon_deg = 37.6\n", ""),
            &[
                "line 3",
                "missing field `lon_deg`",
                "[site]",
                "needs lat_deg, lon_deg",
            ],
        ),
        plan_case(
            "missing bench gap",
            edit(1, "gap_s = 5.0\n", ""),
            &["line 8", "missing field `gap_s`", "[bench]"],
        ),
        plan_case(
            "missing defaults nav_s",
            edit(1, "nav_s = 10.0\n", ""),
            &["line 14", "missing field `nav_s`", "[defaults]"],
        ),
        plan_case(
            "no operation at all",
            "name = \"empty\"\n".to_string(),
            &["missing field `operation`", "at least one [[operation]]"],
        ),
        plan_case(
            "empty operation list",
            "operation = []\n".to_string(),
            &["field 'operation'", "at least one [[operation]]"],
        ),
        // Unknown fields and wrong types.
        plan_case(
            "unknown top-level field",
            edit(1, "name = \"probe\"", "name = \"probe\"\ncolour = \"red\""),
            &["line 2", "unknown field `colour`", "expected one of"],
        ),
        plan_case(
            "misspelt turn field",
            edit(1, "angle_deg = 90.0", "angle_deg = 90.0, duraton_s = 4.0"),
            &[&turn2_line, "unknown field `duraton_s`", "`duration_s`"],
        ),
        plan_case(
            "unknown site field",
            edit(
                1,
                "height_m = 200.0",
                "height_m = 200.0\naltitude_m = 200.0",
            ),
            &["line 7", "unknown field `altitude_m`", "expected one of"],
        ),
        plan_case(
            "TOML syntax error",
            edit(2, "[[operation]]", "[[operation]"),
            &[&op2_line, "invalid table header"],
        ),
        // Turns whose profile cannot reach the angle.
        plan_case(
            "turn duration too short for the acceleration",
            edit(1, "angle_deg = 90.0", "angle_deg = 90.0, duration_s = 1.0"),
            &[
                "field 'operation[2].turn.duration_s'",
                "90° cannot be turned in 1 s at an acceleration of 100°/s²",
                "expected at least 1.897 s",
            ],
        ),
        plan_case(
            // 90° at ≤ 30°/s and 100°/s² needs ≥ 3.3 s; in 3.1 s it needs 32.4°/s.
            "turn duration needing a rate above rate_deg_s",
            edit(1, "angle_deg = 90.0", "angle_deg = 90.0, duration_s = 3.1"),
            &[
                "field 'operation[2].turn.duration_s'",
                "needs a coast rate of 32.423°/s",
                "above the maximum rate 30°/s",
                "expected a longer duration_s",
            ],
        ),
        plan_case(
            "zero turn duration",
            edit(1, "angle_deg = 90.0", "angle_deg = 90.0, duration_s = 0.0"),
            &[
                "field 'operation[2].turn.duration_s'",
                "positive finite",
                "got 0",
            ],
        ),
        plan_case(
            "negative turn acceleration",
            edit(
                1,
                "angle_deg = 90.0",
                "angle_deg = 90.0, accel_deg_s2 = -0.3",
            ),
            &[
                "field 'operation[2].turn.accel_deg_s2'",
                "positive finite",
                "got -0.3",
            ],
        ),
        // Timeline and rates.
        plan_case(
            "start_s before the previous operation ends",
            edit(2, "nav_s = 10.0", "nav_s = 10.0\nstart_s = 20.0"),
            &[
                "field 'operation[2].start_s'",
                "before the previous one ends",
            ],
        ),
        plan_case(
            "output rate above the sample rate",
            edit(1, "output_rate_hz = 10.0", "output_rate_hz = 1000.0"),
            &[
                "field 'bench.output_rate_hz'",
                "exceeds the sample rate 400 Hz",
            ],
        ),
        plan_case(
            "zero sample rate",
            edit(1, "sample_rate_hz = 400.0", "sample_rate_hz = 0.0"),
            &["field 'bench.sample_rate_hz'", "expected a positive"],
        ),
        plan_case(
            "implausible site gravity",
            edit(
                1,
                "height_m = 200.0",
                "height_m = 200.0\ngravity_m_s2 = 1.0",
            ),
            &[
                "field 'site.gravity_m_s2'",
                "expected a finite number in [9.7, 9.9]",
            ],
        ),
    ];
    // Cases whose line moves with the edit.
    let navs = edit(2, "nav_s = 10.0", "nav_s = 10.0\nnavs = 10.0");
    let navs_line = format!("line {}", line_of(&navs, "navs =", 1, "navs ="));
    v.push(plan_case(
        "unknown operation field",
        navs.clone(),
        &[
            &navs_line,
            "unknown field `navs`",
            "expected one of",
            "`nav_s`",
        ],
    ));
    let string = edit(2, "align_s = 30.0", "align_s = \"30\"");
    let string_line = format!("line {}", line_of(&string, "\"30\"", 1, "\"30\""));
    v.push(plan_case(
        "number written as a string",
        string.clone(),
        &[&string_line, "invalid type: string \"30\"", "expected f64"],
    ));
    v
}

#[test]
fn the_valid_probe_plan_is_accepted() {
    let p = Plan::from_toml_str(PLAN, "probe.toml").expect("PLAN is valid");
    assert_eq!(p.operations.len(), 2);
}

#[test]
fn bad_plans_from_strings() {
    check_table(
        &plan_cases(),
        |c| format!("plan: {}", c.what),
        |c| {
            let mut expect = c.expect.clone();
            expect.push("bad.toml: ".into());
            problems(
                Plan::from_toml_str(&c.text, "bad.toml").map_err(|e| e.to_string()),
                &expect,
            )
        },
    );
}

#[test]
fn bad_plans_from_files() {
    let dir = tempfile::tempdir().unwrap();
    check_table(
        &plan_cases(),
        |c| format!("plan file: {}", c.what),
        |c| {
            let path = dir.path().join("plan.toml");
            std::fs::write(&path, &c.text).unwrap();
            let mut expect = c.expect.clone();
            expect.push(format!("{}: ", path.display()));
            problems(Plan::from_path(&path).map_err(|e| e.to_string()), &expect)
        },
    );
}

#[test]
fn missing_plan_file_is_named() {
    let path = Path::new("/nonexistent/sinscal/plan.toml");
    let msg = Plan::from_path(path).unwrap_err().to_string();
    assert!(
        msg.contains("/nonexistent/sinscal/plan.toml: cannot read"),
        "{msg}"
    );
}

#[test]
fn with_nav_time_rejects_a_bad_tau() {
    let p = Plan::from_toml_str(PLAN, "probe.toml").unwrap();
    for tau in [0.0, -30.0, f64::NAN, f64::INFINITY] {
        let msg = p.with_nav_time(tau).unwrap_err().to_string();
        assert!(msg.contains("field 'operation[1].nav_s'"), "{msg}");
        assert!(msg.contains("expected a positive finite number"), "{msg}");
    }
}

// ---------------------------------------------------------------- IMU logs

const HEADER: &str = "t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dv_z";

/// A header and `n` good rows at 400 Hz (body z up, at rest).
fn good_rows(n: usize) -> Vec<String> {
    (1..=n)
        .map(|i| {
            format!(
                "{:.4},1e-8,2e-8,3e-8,1e-6,-1e-6,2.4516e-2",
                i as f64 * 0.0025
            )
        })
        .collect()
}

fn log_with(header: &str, rows: &[String]) -> String {
    let mut s = String::from(header);
    s.push('\n');
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

/// The rows with row `i` (0-based, i.e. file line i + 2) replaced.
fn rows_with(n: usize, i: usize, row: &str) -> Vec<String> {
    let mut r = good_rows(n);
    r[i] = row.to_string();
    r
}

struct LogCase {
    what: &'static str,
    text: String,
    expect: Vec<String>,
}

fn log_case(what: &'static str, text: String, expect: &[&str]) -> LogCase {
    LogCase {
        what,
        text,
        expect: strings(expect),
    }
}

fn log_cases() -> Vec<LogCase> {
    let expected_header = format!("expected '{HEADER}'");
    vec![
        log_case(
            "misspelt column",
            log_with("t,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dvz", &good_rows(3)),
            &[
                "line 1",
                "header is 't,dtheta_x,dtheta_y,dtheta_z,dv_x,dv_y,dvz'",
                &expected_header,
            ],
        ),
        log_case(
            "columns in another order",
            log_with("t,dv_x,dv_y,dv_z,dtheta_x,dtheta_y,dtheta_z", &good_rows(3)),
            &["line 1", &expected_header],
        ),
        log_case(
            "extra column that is not dt",
            log_with(&format!("{HEADER},temp"), &good_rows(3)),
            &["line 1", &expected_header, "optionally followed by ',dt'"],
        ),
        log_case("empty file", String::new(), &["line 1", &expected_header]),
        log_case(
            "non-numeric cell",
            log_with(
                HEADER,
                &rows_with(5, 2, "0.0075,1e-8,2e-8,3e-8,1e-6,abc,2.4516e-2"),
            ),
            &[
                "line 4",
                "column 'dv_y'",
                "'abc'",
                "expected a decimal number",
            ],
        ),
        log_case(
            "empty cell",
            log_with(
                HEADER,
                &rows_with(5, 3, "0.01,1e-8,,3e-8,1e-6,-1e-6,2.4516e-2"),
            ),
            &["line 5", "column 'dtheta_y'", "expected a decimal number"],
        ),
        log_case(
            "NaN increment",
            log_with(
                HEADER,
                &rows_with(5, 1, "0.005,1e-8,2e-8,NaN,1e-6,-1e-6,2.4516e-2"),
            ),
            &[
                "line 3",
                "column 'dtheta_z'",
                "'NaN'",
                "expected a finite number",
            ],
        ),
        log_case(
            "infinite time",
            log_with(
                HEADER,
                &rows_with(5, 4, "inf,1e-8,2e-8,3e-8,1e-6,-1e-6,2.4516e-2"),
            ),
            &["line 6", "column 't'", "expected a finite number"],
        ),
        // A repeated time with other values (an identical row is dropped
        // and reported instead: tests/log_reading.rs).
        log_case(
            "repeated time",
            log_with(
                HEADER,
                &rows_with(5, 2, "0.005,1e-8,2e-8,3e-8,1e-6,-1e-6,2.4517e-2"),
            ),
            &[
                "line 4",
                "column 't'",
                "time 0.005 does not increase",
                "expected a time after",
            ],
        ),
        log_case(
            "time going backwards",
            log_with(
                HEADER,
                &rows_with(5, 3, "0.001,1e-8,2e-8,3e-8,1e-6,-1e-6,2.4516e-2"),
            ),
            &[
                "line 5",
                "column 't'",
                "does not increase",
                "previous sample's 0.0075",
            ],
        ),
        log_case(
            "short row",
            log_with(HEADER, &rows_with(5, 1, "0.005,1e-8,2e-8,3e-8,1e-6,-1e-6")),
            &["line 3", "6 columns, expected 7"],
        ),
        log_case(
            "long row",
            log_with(
                HEADER,
                &rows_with(5, 3, "0.01,1e-8,2e-8,3e-8,1e-6,-1e-6,2.4516e-2,0"),
            ),
            &["line 5", "8 columns, expected 7"],
        ),
        log_case(
            "row without dt in a log with dt",
            log_with(
                &format!("{HEADER},dt"),
                &[
                    "0.0025,0,0,0,0,0,0.0245,0.0025".to_string(),
                    "0.005,0,0,0,0,0,0.0245".to_string(),
                ],
            ),
            &["line 3", "7 columns, expected 8"],
        ),
        log_case(
            "zero dt",
            log_with(
                &format!("{HEADER},dt"),
                &[
                    "0.0025,0,0,0,0,0,0.0245,0.0025".to_string(),
                    "0.005,0,0,0,0,0,0.0245,0".to_string(),
                ],
            ),
            &["line 3", "column 'dt'", "expected the sample interval"],
        ),
    ]
}

/// Opens and reads the whole log; the first error, as text.
fn read_log(path: &Path, nominal_dt: Option<f64>) -> Result<usize, String> {
    let reader = ImuCsvReader::open(path, nominal_dt).map_err(|e| e.to_string())?;
    let mut n = 0;
    for s in reader {
        s.map_err(|e| e.to_string())?;
        n += 1;
    }
    Ok(n)
}

#[test]
fn the_valid_probe_logs_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.csv");
    std::fs::write(&path, log_with(HEADER, &good_rows(5))).unwrap();
    assert_eq!(read_log(&path, None), Ok(5));
    assert_eq!(read_log(&path, Some(0.0025)), Ok(5));
}

#[test]
fn bad_logs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.csv");
    let path_prefix = format!("{}: ", path.display());
    check_table(
        &log_cases(),
        |c| format!("log: {}", c.what),
        |c| {
            std::fs::write(&path, &c.text).unwrap();
            let mut expect = c.expect.clone();
            expect.push(path_prefix.clone());
            // The nominal interval from the caller, or from the first two
            // samples (read at `open`): the same defect, the same message.
            let mut p = problems(read_log(&path, Some(0.0025)), &expect);
            p.extend(
                problems(read_log(&path, None), &expect)
                    .into_iter()
                    .map(|m| format!("(dt from the log) {m}")),
            );
            p
        },
    );
}

#[test]
fn header_only_log() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.csv");
    std::fs::write(&path, format!("{HEADER}\n")).unwrap();
    // With a nominal interval it is an empty stream (the navigator then
    // reports the missing operations); without one there is nothing to
    // take the interval from.
    assert_eq!(read_log(&path, Some(0.0025)), Ok(0));
    let msg = read_log(&path, None).unwrap_err();
    assert!(msg.contains(&format!("{}: ", path.display())), "{msg}");
    assert!(msg.contains("no samples"), "{msg}");
}

#[test]
fn missing_log_is_named() {
    let msg = read_log(Path::new("/nonexistent/sinscal/imu.csv"), Some(0.0025)).unwrap_err();
    assert!(
        msg.contains("/nonexistent/sinscal/imu.csv: cannot read"),
        "{msg}"
    );
}

// -------------------------------------------------------------- unit files

struct UnitCase {
    what: &'static str,
    text: &'static str,
    expect: Vec<String>,
}

fn unit_case(what: &'static str, text: &'static str, expect: &[&str]) -> UnitCase {
    UnitCase {
        what,
        text,
        expect: strings(expect),
    }
}

fn unit_cases() -> Vec<UnitCase> {
    vec![
        unit_case(
            "unknown top-level field",
            "preset = \"nav\"\ncolour = \"red\"\n",
            &[
                "field 'colour'",
                "unknown field",
                "expected preset, name, alignment",
            ],
        ),
        unit_case(
            "unknown prior key",
            "[prior]\nb_q = \"1 ug\"\n",
            &["field 'prior.b_q'", "unknown group or parameter name"],
        ),
        unit_case(
            "unknown truth parameter",
            "[truth]\nb_a = \"1 ug\"\n",
            &["field 'truth.b_a'", "unknown parameter name"],
        ),
        unit_case(
            "unknown noise field",
            "[noise]\nbias_instability = \"0.01 deg/h\"\n",
            &[
                "field 'noise.bias_instability'",
                "expected vrw, arw, gyro_bias_instability",
            ],
        ),
        unit_case(
            "gyro bias in micro-g",
            "[prior]\nb_g = \"3 ug\"\n",
            &["field 'prior.b_g'", "unit 'ug'", "angular rate", "'deg/h'"],
        ),
        unit_case(
            "truth scale factor in degrees",
            "[truth]\ns_gx = \"5 deg\"\n",
            &[
                "field 'truth.s_gx'",
                "unit 'deg'",
                "dimensionless ratio",
                "'ppm'",
            ],
        ),
        unit_case(
            "velocity random walk as an angle random walk",
            "[noise]\nvrw = \"0.003 deg/sqrt(h)\"\n",
            &["field 'noise.vrw'", "velocity random walk", "'m/s/sqrt(h)'"],
        ),
        unit_case(
            "unknown unit",
            "[prior]\nrho = \"1 furlong\"\n",
            &["field 'prior.rho'", "unknown unit 'furlong'", "known: "],
        ),
        unit_case(
            "negative prior by group",
            "[prior]\nb_a = -1e-3\n",
            &["field 'prior.b_a'", "must be positive", "got -0.001"],
        ),
        unit_case(
            "negative prior by parameter",
            "[prior]\nb_gx = \"-0.01 deg/h\"\n",
            &["field 'prior.b_gx'", "must be positive"],
        ),
        unit_case(
            "zero prior",
            "[prior]\ngamma_g = 0\n",
            &["field 'prior.gamma_g'", "must be positive", "got 0"],
        ),
        unit_case(
            "nan prior",
            "[prior]\ns_a = nan\n",
            &["field 'prior.s_a'", "expected a finite value"],
        ),
        unit_case(
            "negative noise",
            "[noise]\narw = \"-0.003 deg/sqrt(h)\"\n",
            &["field 'noise.arw'", "expected a non-negative value"],
        ),
        unit_case(
            "prior as an array",
            "[prior]\nb_a = [1, 2, 3]\n",
            &[
                "field 'prior.b_a'",
                "expected a number (SI) or a string like \"1 ug\"",
            ],
        ),
        unit_case(
            "unknown preset",
            "preset = \"tactical\"\n",
            &[
                "field 'preset'",
                "unknown preset 'tactical'",
                "expected nav, mems or ideal",
            ],
        ),
        unit_case(
            "unknown alignment mode",
            "alignment = \"gyrocompass\"\n",
            &[
                "field 'alignment'",
                "expected \"self-align\" or \"bench-heading\"",
            ],
        ),
        unit_case(
            "noise of the wrong type",
            "noise = 3\n",
            &["field 'noise'", "expected true/false or a table"],
        ),
        unit_case(
            "TOML syntax error",
            "preset = \"nav\"\n[prior\nb_a = 1e-3\n",
            &["line 2", "invalid table header"],
        ),
        unit_case(
            "gyro range zero",
            "[range]\ngyro = 0\n",
            &[
                "field 'range.gyro'",
                "a measurement range must be positive, got 0",
            ],
        ),
        unit_case(
            "accelerometer range negative",
            "[range]\naccel = \"-10 g\"\n",
            &[
                "field 'range.accel'",
                "a measurement range must be positive",
            ],
        ),
        unit_case(
            "gyro range in an acceleration unit",
            "[range]\ngyro = \"10 g\"\n",
            &["field 'range.gyro'", "expected an angular rate such as"],
        ),
        unit_case(
            "accelerometer range not finite",
            "[range]\naccel = inf\n",
            &["field 'range.accel'", "expected a finite value"],
        ),
        unit_case(
            "range as a string without a unit",
            "[range]\ngyro = \"fast\"\n",
            &["field 'range.gyro'", "is not '<number> <unit>'"],
        ),
        unit_case(
            "unknown range key",
            "[range]\nmagnetometer = 1\n",
            &[
                "field 'range.magnetometer'",
                "unknown field (expected gyro or accel",
            ],
        ),
    ]
}

#[test]
fn bad_unit_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unit.toml");
    let arg = path.to_str().unwrap().to_string();
    check_table(
        &unit_cases(),
        |c| format!("unit: {}", c.what),
        |c| {
            std::fs::write(&path, c.text).unwrap();
            let mut expect = c.expect.clone();
            expect.push(format!("{arg}: "));
            let mut p = problems(UnitSpec::load(&arg).map_err(|e| e.to_string()), &expect);
            // The same text given as a string names the given source.
            let mut expect = c.expect.clone();
            expect.push("bad-unit.toml: ".into());
            p.extend(problems(
                UnitSpec::from_toml_str(c.text, "bad-unit.toml").map_err(|e| e.to_string()),
                &expect,
            ));
            p
        },
    );
}

#[test]
fn unknown_unit_argument_is_named() {
    let msg = UnitSpec::load("/nonexistent/unit.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("'/nonexistent/unit.toml'"), "{msg}");
    assert!(msg.contains("presets: nav, mems, ideal"), "{msg}");
}

#[test]
fn a_stated_sensor_range_replaces_the_implied_bound() {
    use sinscal::io::{ImuSample, SampleBounds};
    let u = UnitSpec::from_toml_str(
        "preset = \"mems\"\n[range]\ngyro = \"400 deg/s\"\naccel = \"4 g\"\n",
        "range.toml",
    )
    .unwrap();
    assert!((u.range.gyro_rate_rad_s.unwrap() - 400f64.to_radians()).abs() < 1e-12);
    assert!((u.range.accel_m_s2.unwrap() - 4.0 * 9.80665).abs() < 1e-12);
    let plan = sinscal::plan::Plan::default_plan();
    let dt = 1.0 / plan.sample_rate_hz;
    let implied = SampleBounds::for_plan(&plan, u.vrw, u.arw, dt);
    let stated = SampleBounds::for_unit(&plan, &u, dt);
    assert!(stated.basis.contains("gyro range 400"), "{}", stated.basis);
    // 200°/s on one axis: beyond the plan's 30°/s turns, within the range.
    let fast = ImuSample {
        t: 1.0,
        dt,
        dtheta: nalgebra::Vector3::new(200f64.to_radians() * dt, 0.0, 0.0),
        dv: nalgebra::Vector3::new(0.0, 0.0, 9.8 * dt),
    };
    assert!(implied.violation(&fast).is_some());
    assert!(stated.violation(&fast).is_none());
    // 300°/s on each axis: |ω| = 520°/s, within the range on every axis.
    let w = 300f64.to_radians() * dt;
    let diagonal = ImuSample {
        dtheta: nalgebra::Vector3::new(w, w, -w),
        ..fast
    };
    assert!(stated.violation(&diagonal).is_none());
    // Beyond the range on one axis: the rate, then the specific force.
    let over = ImuSample {
        dtheta: nalgebra::Vector3::new(0.0, -401f64.to_radians() * dt, 0.0),
        ..fast
    };
    let (what, value, limit, unit) = stated.violation(&over).unwrap();
    assert!(what.contains("on an axis") && unit == "rad/s", "{what}");
    assert!((value - 401f64.to_radians()).abs() < 1e-9 && limit < value);
    let heavy = ImuSample {
        dv: nalgebra::Vector3::new(0.0, 0.0, 4.1 * 9.80665 * dt),
        ..fast
    };
    let (what, ..) = stated.violation(&heavy).unwrap();
    assert!(what.starts_with("specific force"), "{what}");
    // NaN on one axis is never within a range.
    let nan = ImuSample {
        dv: nalgebra::Vector3::new(f64::NAN, 0.0, 9.8 * dt),
        ..fast
    };
    assert!(stated.violation(&nan).is_some());
    // Without [range] the bounds are the implied ones.
    let plain = UnitSpec::preset("mems").unwrap();
    assert_eq!(SampleBounds::for_unit(&plan, &plain, dt), implied);
}

#[test]
fn a_good_unit_file_with_engineering_units_is_accepted() {
    let u = UnitSpec::from_toml_str(
        "preset = \"nav\"\n[prior]\nb_g = \"0.01 deg/h\"\nb_ax = \"50 ug\"\n[noise]\narw = \"0.002 deg/sqrt(h)\"\n",
        "good.toml",
    )
    .unwrap();
    let deg_h = std::f64::consts::PI / 180.0 / 3600.0;
    assert!((u.prior_sigma[15] / (0.01 * deg_h) - 1.0).abs() < 1e-12);
    assert!((u.prior_sigma[0] / (50e-6 * 9.80665) - 1.0).abs() < 1e-12);
}
