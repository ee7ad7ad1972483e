//! Structure-aware fuzzing of the three input parsers: the plan, the unit
//! file and the log description. Each case builds a valid document field by
//! field (the fields of docs/formats.md), then makes one edit: a value
//! replaced (wrong type, NaN, infinite, huge, negative, zero, empty), a field
//! dropped, or a field duplicated.
//!
//! What must hold: no parser panics; the valid document is accepted (and
//! what it gives is finite); an edit that breaks the format (a wrong type,
//! a value outside the field's documented range, a required field dropped,
//! any duplicate key) is refused; and every refusal, whether required or not,
//! names the edited field's TOML key in its message.
//!
//! The CI tests run 500 cases each from fixed seeds; the ignored ones run
//! 10 000 from random seeds.

use std::fmt::{self, Write as _};

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestCaseError, TestRunner};

use sinscal::imu::{Group, Param, TermSet, UnitSpec};
use sinscal::io::LogSpec;
use sinscal::plan::Plan;

// ------------------------------------------------------- document model

/// One key of a TOML table, with what its parser makes of edits.
#[derive(Clone, Debug)]
struct Entry {
    key: String,
    node: Node,
    /// Dropping it must be refused.
    required: bool,
    /// Replacement values, each with whether the parser must refuse it.
    candidates: Vec<Candidate>,
}

#[derive(Clone, Debug)]
struct Candidate {
    text: String,
    refuse: bool,
}

#[derive(Clone, Debug)]
enum Node {
    /// A TOML literal as written.
    Value(String),
    /// A table, written inline (`k = { … }`) or as a `[section]`.
    Table { entries: Vec<Entry>, inline: bool },
    /// An array of tables (`[[k]]`).
    Array(Vec<Vec<Entry>>),
}

fn value(key: &str, text: String, required: bool, candidates: Vec<Candidate>) -> Entry {
    Entry {
        key: key.into(),
        node: Node::Value(text),
        required,
        candidates,
    }
}

fn table(key: &str, entries: Vec<Entry>, inline: bool, required: bool) -> Entry {
    Entry {
        key: key.into(),
        node: Node::Table { entries, inline },
        required,
        candidates: wrong_types(&["1.0", "\"text\"", "true", "[1.0]"]),
    }
}

/// serde reads a struct from an array too, field by field in declaration
/// order: a table whose fields all have defaults accepts `[1.0]` as its
/// first field (e.g. `attitude = [1.0]` is a pitch of 1°). Allowed here, but
/// it must still never panic.
fn positional(mut e: Entry) -> Entry {
    for c in &mut e.candidates {
        if c.text == "[1.0]" {
            c.refuse = false;
        }
    }
    e
}

fn render(root: &[Entry]) -> String {
    let mut out = String::new();
    render_body(&mut out, "", root);
    out
}

fn render_body(out: &mut String, prefix: &str, entries: &[Entry]) {
    // A table's own keys precede its sub-table headers in TOML.
    for e in entries {
        match &e.node {
            Node::Value(v) => writeln!(out, "{} = {v}", e.key).unwrap(),
            Node::Table {
                entries,
                inline: true,
            } => writeln!(out, "{} = {}", e.key, inline(entries)).unwrap(),
            _ => {}
        }
    }
    for e in entries {
        let path = if prefix.is_empty() {
            e.key.clone()
        } else {
            format!("{prefix}.{}", e.key)
        };
        match &e.node {
            Node::Table {
                entries,
                inline: false,
            } => {
                writeln!(out, "\n[{path}]").unwrap();
                render_body(out, &path, entries);
            }
            Node::Array(items) => {
                for item in items {
                    writeln!(out, "\n[[{path}]]").unwrap();
                    render_body(out, &path, item);
                }
            }
            _ => {}
        }
    }
}

fn inline(entries: &[Entry]) -> String {
    let parts: Vec<String> = entries
        .iter()
        .map(|e| {
            let v = match &e.node {
                Node::Value(v) => v.clone(),
                Node::Table { entries, .. } => inline(entries),
                Node::Array(items) => format!(
                    "[{}]",
                    items
                        .iter()
                        .map(|i| inline(i))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            format!("{} = {v}", e.key)
        })
        .collect();
    if parts.is_empty() {
        "{}".into()
    } else {
        format!("{{ {} }}", parts.join(", "))
    }
}

/// Every entry of the document, as index paths (an array's item index
/// follows its entry's index).
fn targets(entries: &[Entry], path: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    for (i, e) in entries.iter().enumerate() {
        path.push(i);
        out.push(path.clone());
        match &e.node {
            Node::Table { entries, .. } => targets(entries, path, out),
            Node::Array(items) => {
                for (j, item) in items.iter().enumerate() {
                    path.push(j);
                    targets(item, path, out);
                    path.pop();
                }
            }
            Node::Value(_) => {}
        }
        path.pop();
    }
}

/// The table holding the entry at `path`, and the entry's index in it.
fn holder<'a>(entries: &'a mut Vec<Entry>, path: &[usize]) -> (&'a mut Vec<Entry>, usize) {
    if path.len() == 1 {
        return (entries, path[0]);
    }
    match &mut entries[path[0]].node {
        Node::Table { entries, .. } => holder(entries, &path[1..]),
        Node::Array(items) => holder(&mut items[path[1]], &path[2..]),
        Node::Value(_) => unreachable!("a path runs through tables only"),
    }
}

/// The dotted name of the entry at `path` (items 1-based), for reports.
fn dotted(entries: &[Entry], path: &[usize]) -> String {
    let e = &entries[path[0]];
    match (&e.node, path.len()) {
        (_, 1) => e.key.clone(),
        (Node::Table { entries, .. }, _) => format!("{}.{}", e.key, dotted(entries, &path[1..])),
        (Node::Array(items), _) => format!(
            "{}[{}].{}",
            e.key,
            path[1] + 1,
            dotted(&items[path[1]], &path[2..])
        ),
        (Node::Value(_), _) => unreachable!("a path runs through tables only"),
    }
}

// ------------------------------------------------------------- the edit

#[derive(Clone, Copy, Debug)]
enum Edit {
    Replace,
    Drop,
    Duplicate,
}

/// A valid document and one edit of it.
#[derive(Clone)]
struct Case {
    valid: String,
    edited: String,
    /// The edited entry's key, which a refusal must name.
    key: String,
    /// Its place in the document, for the report.
    place: String,
    what: String,
    must_refuse: bool,
}

impl fmt::Debug for Case {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} of {} (must refuse: {})\n--- valid:\n{}\n--- edited:\n{}",
            self.what, self.place, self.must_refuse, self.valid, self.edited
        )
    }
}

fn edit(doc: Vec<Entry>, at: Index, how: Edit, pick: Index) -> Case {
    let mut all = Vec::new();
    targets(&doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        // An empty document (valid for some): nothing to edit.
        let valid = render(&doc);
        return Case {
            edited: valid.clone(),
            valid,
            key: String::new(),
            place: "the empty document".into(),
            what: "nothing".into(),
            must_refuse: false,
        };
    }
    let path = &all[at.index(all.len())];
    let place = dotted(&doc, path);
    let valid = render(&doc);
    let mut doc2 = doc;
    let (entries, i) = holder(&mut doc2, path);
    let key = entries[i].key.clone();
    let is_array = matches!(entries[i].node, Node::Array(_));
    // Another copy of an array of tables only adds items.
    let how = match how {
        Edit::Duplicate if is_array => Edit::Replace,
        h => h,
    };
    let (what, must_refuse) = match how {
        Edit::Replace => {
            let c = entries[i].candidates[pick.index(entries[i].candidates.len())].clone();
            entries[i].node = Node::Value(c.text.clone());
            (format!("{key} = {}", c.text), c.refuse)
        }
        Edit::Drop => {
            let e = entries.remove(i);
            ("drop".into(), e.required)
        }
        Edit::Duplicate => {
            let e = entries[i].clone();
            entries.insert(i + 1, e);
            ("duplicate".into(), true)
        }
    };
    Case {
        valid,
        edited: render(&doc2),
        key,
        place,
        what,
        must_refuse,
    }
}

fn edit_strategy() -> impl Strategy<Value = (Index, Edit, Index)> {
    let how = prop_oneof![
        4 => Just(Edit::Replace),
        1 => Just(Edit::Drop),
        1 => Just(Edit::Duplicate),
    ];
    (any::<Index>(), how, any::<Index>())
}

fn cases(doc: impl Strategy<Value = Vec<Entry>>) -> impl Strategy<Value = Case> {
    (doc, edit_strategy()).prop_map(|(doc, (at, how, pick))| edit(doc, at, how, pick))
}

// ----------------------------------------------------------- candidates

fn wrong_types(texts: &[&str]) -> Vec<Candidate> {
    texts
        .iter()
        .map(|t| Candidate {
            text: t.to_string(),
            refuse: true,
        })
        .collect()
}

/// Numbers to put in a numeric field (a TOML literal and its value), and
/// values of another type.
const NUMBERS: [(&str, f64); 10] = [
    ("nan", f64::NAN),
    ("inf", f64::INFINITY),
    ("-inf", f64::NEG_INFINITY),
    ("1e300", 1e300),
    ("-1e300", -1e300),
    ("1e20", 1e20),
    ("-1.0", -1.0),
    ("-0.0", -0.0),
    ("0.0", 0.0),
    ("0", 0.0),
];
const NOT_NUMBERS: [&str; 6] = [
    "\"1.0\"",
    "\"\"",
    "true",
    "[1.0]",
    "{}",
    // Beyond i64: the TOML reader refuses it.
    "99999999999999999999",
];

/// Candidates of a number field whose documented range is `ok`.
fn numbers(ok: impl Fn(f64) -> bool) -> Vec<Candidate> {
    let mut c: Vec<Candidate> = NUMBERS
        .iter()
        .map(|(t, v)| Candidate {
            text: t.to_string(),
            refuse: !ok(*v),
        })
        .collect();
    c.extend(wrong_types(&NOT_NUMBERS));
    c
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}
fn non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}
fn within(lo: f64, hi: f64) -> impl Fn(f64) -> bool {
    move |v| v.is_finite() && (lo..=hi).contains(&v)
}

/// Candidates of a field that takes one of a few words.
fn words() -> Vec<Candidate> {
    wrong_types(&["\"\"", "\"bogus\"", "\"  \"", "1.0", "true", "[\"csv\"]"])
}

/// Candidates of a free text field.
fn texts() -> Vec<Candidate> {
    wrong_types(&["1.0", "true", "[\"a\"]", "{}"])
}

fn bools() -> Vec<Candidate> {
    wrong_types(&["\"true\"", "1", "[true]", "{}"])
}

fn num(key: &str, v: f64, required: bool, ok: impl Fn(f64) -> bool) -> Entry {
    value(key, format!("{v:?}"), required, numbers(ok))
}

fn quoted(s: &str) -> String {
    format!("{s:?}")
}

/// A uniform value in [lo, hi] to 5 significant digits, as a file has it.
fn real(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..=hi).prop_map(move |v| {
        let r: f64 = format!("{v:.4e}").parse().unwrap();
        r.clamp(lo, hi)
    })
}

/// Keeps the entries that are present.
fn some(entries: Vec<Option<Entry>>) -> Vec<Entry> {
    entries.into_iter().flatten().collect()
}

// ------------------------------------------------------------ the check

/// The error's message with its sources.
fn chain(e: &dyn std::error::Error) -> String {
    let mut m = e.to_string();
    let mut s = e.source();
    while let Some(x) = s {
        write!(m, ": {x}").unwrap();
        s = x.source();
    }
    m
}

/// `key` appears in `message` as a whole name (not inside a longer one).
fn names(message: &str, key: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    message.match_indices(key).any(|(i, _)| {
        !message[..i].chars().next_back().is_some_and(ident)
            && !message[i + key.len()..].chars().next().is_some_and(ident)
    })
}

/// Parses the valid and the edited document with `parse` (Ok: what is
/// wrong with an accepted value, if anything).
fn check<T, E: std::error::Error>(
    case: &Case,
    parse: impl Fn(&str) -> Result<T, E>,
    sound: impl Fn(&T) -> Result<(), String>,
) -> Result<(), TestCaseError> {
    match parse(&case.valid) {
        Ok(v) => {
            if let Err(m) = sound(&v) {
                return Err(TestCaseError::fail(format!("valid document gives {m}")));
            }
        }
        Err(e) => {
            return Err(TestCaseError::fail(format!(
                "valid document refused: {}",
                chain(&e)
            )))
        }
    }
    match parse(&case.edited) {
        Ok(v) => {
            if case.must_refuse {
                return Err(TestCaseError::fail("accepted, expected a refusal"));
            }
            sound(&v).map_err(|m| TestCaseError::fail(format!("accepted, but gives {m}")))
        }
        Err(e) => {
            let m = chain(&e);
            if names(&m, &case.key) {
                Ok(())
            } else {
                Err(TestCaseError::fail(format!(
                    "the refusal does not name '{}':\n{m}",
                    case.key
                )))
            }
        }
    }
}

fn run(
    cases: u32,
    seed: Option<u64>,
    strategy: impl Strategy<Value = Case>,
    test: fn(&Case) -> Result<(), TestCaseError>,
) {
    let config = Config {
        cases,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: seed.map_or(RngSeed::Random, RngSeed::Fixed),
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    if let Err(e) = runner.run(&strategy, |c| test(&c)) {
        panic!("{e}");
    }
}

// ------------------------------------------------------------------ plan

#[derive(Debug, Clone, Copy)]
struct Defaults {
    rate: f64,
    accel: f64,
}

fn site() -> impl Strategy<Value = Entry> {
    (
        real(-89.0, 89.0),
        real(-360.0, 360.0),
        real(-1000.0, 20000.0),
        proptest::option::of(real(9.7, 9.9)),
        proptest::option::of(real(1e-6, 1e-3)),
        any::<bool>(),
    )
        .prop_map(|(lat, lon, h, g, gs, inline)| {
            let entries = some(vec![
                Some(num("lat_deg", lat, true, within(-89.0, 89.0))),
                Some(num("lon_deg", lon, true, within(-360.0, 360.0))),
                Some(num("height_m", h, true, within(-1000.0, 20000.0))),
                g.map(|g| num("gravity_m_s2", g, false, within(9.7, 9.9))),
                gs.map(|s| num("gravity_sigma_m_s2", s, false, positive)),
            ]);
            table("site", entries, inline, false)
        })
}

fn bench() -> impl Strategy<Value = Entry> {
    (
        real(100.0, 1000.0),
        real(1.0, 50.0),
        real(0.0, 120.0),
        real(0.0, 1e-3),
        any::<bool>(),
    )
        .prop_map(|(fs, fo, gap, vib, inline)| {
            let entries = vec![
                num("sample_rate_hz", fs, true, positive),
                num("output_rate_hz", fo, true, positive),
                num("gap_s", gap, true, non_negative),
                num("vibration_sigma_m_s", vib, true, non_negative),
            ];
            table("bench", entries, inline, false)
        })
}

/// `[defaults]` (absent: the built-in values) and the turn values the
/// operations inherit.
fn defaults() -> impl Strategy<Value = (Option<Entry>, Defaults)> {
    proptest::option::of((
        real(10.0, 600.0),
        real(10.0, 300.0),
        real(5.0, 60.0),
        real(10.0, 300.0),
        any::<bool>(),
    ))
    .prop_map(|d| match d {
        None => (
            None,
            Defaults {
                rate: 30.0,
                accel: 100.0,
            },
        ),
        Some((align, nav, rate, accel, inline)) => {
            let entries = vec![
                num("align_s", align, true, positive),
                num("nav_s", nav, true, positive),
                num("rate_deg_s", rate, true, positive),
                num("accel_deg_s2", accel, true, positive),
            ];
            (
                Some(table("defaults", entries, inline, false)),
                Defaults { rate, accel },
            )
        }
    })
}

/// A right-handed `orientation`: a permutation of the body axes with signs
/// of determinant +1, the assignments in any order.
fn orientation() -> impl Strategy<Value = String> {
    (
        Just([0usize, 1, 2]).prop_shuffle(),
        proptest::array::uniform2(any::<bool>()),
        Just(["E", "N", "U"]).prop_shuffle(),
        any::<bool>(),
    )
        .prop_map(|(perm, signs, order, plus)| {
            let parity = {
                let mut p = perm;
                let mut swaps = 0;
                for i in 0..3 {
                    while p[i] != i {
                        let j = p[i];
                        p.swap(i, j);
                        swaps += 1;
                    }
                }
                if swaps % 2 == 0 {
                    1.0
                } else {
                    -1.0
                }
            };
            let mut s = [
                if signs[0] { 1.0 } else { -1.0 },
                if signs[1] { 1.0 } else { -1.0 },
                1.0,
            ];
            s[2] = parity * s[0] * s[1];
            let body = ["x", "y", "z"];
            let nav_row = |n: &str| ["E", "N", "U"].iter().position(|x| *x == n).unwrap();
            order
                .iter()
                .map(|n| {
                    let r = nav_row(n);
                    let sign = match (s[r] > 0.0, plus) {
                        (true, true) => "+",
                        (true, false) => "",
                        (false, _) => "-",
                    };
                    format!("{n}={sign}{}", body[perm[r]])
                })
                .collect::<Vec<_>>()
                .join(" ")
        })
}

fn tilt() -> impl Strategy<Value = String> {
    proptest::collection::vec(
        (prop::sample::select(vec!["E", "N", "U"]), -3600i32..=3600),
        1..=2,
    )
    .prop_map(|items| {
        items
            .iter()
            .map(|(a, d)| {
                let deg = *d as f64 / 10.0;
                if deg < 0.0 {
                    format!("{a}{deg}")
                } else {
                    format!("{a}+{deg}")
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    })
}

fn attitude() -> impl Strategy<Value = Entry> {
    (
        proptest::option::of(real(-360.0, 360.0)),
        proptest::option::of(real(-360.0, 360.0)),
        proptest::option::of(real(-360.0, 360.0)),
        any::<bool>(),
    )
        .prop_map(|(p, r, y, inline)| {
            let ok = within(-360.0, 360.0);
            let entries = some(vec![
                p.map(|v| num("pitch_deg", v, false, &ok)),
                r.map(|v| num("roll_deg", v, false, &ok)),
                y.map(|v| num("yaw_deg", v, false, &ok)),
            ]);
            positional(table("attitude", entries, inline, true))
        })
}

/// The shortest duration of a turn of `angle` (deg) at the rate and peak
/// acceleration (the smooth profile times as a trapezoid at half of it).
fn fastest_s(angle: f64, rate: f64, accel: f64) -> f64 {
    let a = angle.abs();
    if a >= rate * rate / accel {
        a / rate + rate / accel
    } else {
        2.0 * (a / accel).sqrt()
    }
}

fn turn(d: &Defaults) -> impl Strategy<Value = Entry> {
    let (d_rate, d_accel) = (d.rate, d.accel);
    let axis = prop_oneof![
        (
            prop::sample::select(vec!["E", "N", "U", "x", "y", "z"]),
            prop::sample::select(vec!["", "+", "-"]),
            any::<bool>(),
        )
            .prop_map(|(a, s, frame)| {
                let body = a.chars().all(|c| c.is_lowercase());
                let f = frame.then_some(if body { "body" } else { "enu" });
                (quoted(&format!("{s}{a}")), f, false)
            }),
        (
            proptest::array::uniform3(-1.0f64..1.0),
            prop::sample::select(vec!["enu", "ENU", "bench", "body"]),
        )
            .prop_map(|(v, f)| {
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let u = if n < 0.1 {
                    [0.0, 0.0, 1.0]
                } else {
                    [v[0] / n, v[1] / n, v[2] / n]
                };
                (
                    format!("[{:?}, {:?}, {:?}]", u[0], u[1], u[2]),
                    Some(f),
                    true,
                )
            }),
    ];
    (
        axis,
        real(-720.0, 720.0),
        proptest::option::of(prop::sample::select(vec![
            "trapezoid",
            "smooth",
            "raised-cosine",
        ])),
        proptest::option::of(real(5.0, 60.0)),
        proptest::option::of(real(10.0, 300.0)),
        proptest::option::of(1.01f64..3.0),
        any::<bool>(),
    )
        .prop_map(
            move |((axis, frame, vector), angle, profile, rate, accel, stretch, inline)| {
                let smooth = matches!(profile, Some("smooth" | "raised-cosine"));
                let a = accel.unwrap_or(d_accel) * if smooth { 0.5 } else { 1.0 };
                let duration = stretch.map(|k| {
                    let t = fastest_s(angle, rate.unwrap_or(d_rate), a) * k + 0.01;
                    (t * 1e3).ceil() / 1e3
                });
                let entries = some(vec![
                    Some(value(
                        "axis",
                        axis,
                        true,
                        wrong_types(&[
                            "\"\"",
                            "\"Q\"",
                            "\"+\"",
                            "[0.0, 0.0, 2.0]",
                            "[0.0, 0.0]",
                            "[]",
                            "1.0",
                            "true",
                            "{}",
                        ]),
                    )),
                    frame.map(|f| value("frame", quoted(f), vector, words())),
                    Some(num("angle_deg", angle, true, within(-3600.0, 3600.0))),
                    profile.map(|p| value("profile", quoted(p), false, words())),
                    rate.map(|v| num("rate_deg_s", v, false, positive)),
                    accel.map(|v| num("accel_deg_s2", v, false, positive)),
                    duration.map(|v| num("duration_s", v, false, positive)),
                ]);
                table("turn", entries, inline, true)
            },
        )
}

/// The turns of an operation: the one-turn form (`turn`, `nav_s`) or steps.
fn turns(d: &Defaults) -> impl Strategy<Value = Vec<Entry>> {
    let one = (turn(d), proptest::option::of(real(1.0, 300.0)))
        .prop_map(|(t, nav)| some(vec![Some(t), nav.map(|v| num("nav_s", v, false, positive))]));
    let steps = proptest::collection::vec((turn(d), proptest::option::of(real(0.0, 300.0))), 1..=3)
        .prop_map(|steps| {
            let last = steps.len() - 1;
            let items = steps
                .into_iter()
                .enumerate()
                .map(|(j, (t, rest))| {
                    // Only the last rest (the navigation time) must be > 0.
                    let rest = rest.map(|v| {
                        if j == last {
                            num("rest_s", v.max(1.0), false, positive)
                        } else {
                            num("rest_s", v, false, non_negative)
                        }
                    });
                    some(vec![Some(t), rest])
                })
                .collect();
            vec![Entry {
                key: "step".into(),
                node: Node::Array(items),
                required: true,
                candidates: wrong_types(&["1.0", "\"U\"", "[]", "{}"]),
            }]
        });
    prop_oneof![one, steps]
}

fn operation(d: &Defaults, k: usize) -> impl Strategy<Value = Vec<Entry>> {
    let initial = prop_oneof![
        orientation().prop_map(|o| value(
            "orientation",
            quoted(&o),
            true,
            wrong_types(&[
                "\"\"",
                "\"bogus\"",
                "\"E=+x N=+y U=-z\"",
                "\"E=+x N=+x U=+z\"",
                "\"E=+x N=+y\"",
                "1.0",
                "true",
                "[]",
            ]),
        )),
        attitude(),
    ];
    (
        proptest::option::of(prop::sample::select(vec!["z-up", "", "op two"])),
        initial,
        proptest::option::of(tilt()),
        proptest::option::of(real(1.0, 600.0)),
        proptest::option::of(real(0.0, 60.0)),
        turns(d),
        proptest::option::of(0.0f64..1e6),
    )
        .prop_map(move |(name, initial, tilt, align, pre, turns, start)| {
            let mut tilt_candidates = wrong_types(&[
                "\"N+45E+30\"",
                "\"N+1e20\"",
                "\"N+361\"",
                "\"Q+1\"",
                "\"N\"",
                "1.0",
                "true",
            ]);
            // No items: no tilt.
            tilt_candidates.push(Candidate {
                text: "\"\"".into(),
                refuse: false,
            });
            let mut entries = some(vec![
                name.map(|n| value("name", quoted(n), false, texts())),
                Some(initial),
                tilt.map(|t| value("tilt", quoted(&t), false, tilt_candidates)),
                align.map(|v| num("align_s", v, false, positive)),
                pre.map(|v| num("pre_s", v, false, non_negative)),
                // Far apart: each operation (at most a few thousand s) ends
                // before the next start.
                start.map(|s| {
                    let t = (k as f64 * 1e7 + s).round();
                    num("start_s", t, false, f64::is_finite)
                }),
            ]);
            entries.extend(turns);
            entries
        })
}

fn plan_doc() -> impl Strategy<Value = Vec<Entry>> {
    defaults().prop_flat_map(|(defaults, d)| {
        let ops = (1usize..=3)
            .prop_flat_map(move |n| (0..n).map(|k| operation(&d, k).boxed()).collect::<Vec<_>>());
        (
            proptest::option::of(prop::sample::select(vec!["probe", "", "two ops"])),
            proptest::option::of(any::<bool>()),
            proptest::option::of(site()),
            proptest::option::of(bench()),
            Just(defaults),
            ops,
        )
            .prop_map(|(name, axes, site, bench, defaults, ops)| {
                let mut doc = some(vec![
                    name.map(|n| value("name", quoted(n), false, texts())),
                    axes.map(|b| value("reference_on_axes", b.to_string(), false, bools())),
                    site,
                    bench,
                    defaults,
                ]);
                doc.push(Entry {
                    key: "operation".into(),
                    node: Node::Array(ops),
                    required: true,
                    candidates: wrong_types(&["1.0", "\"op\"", "[]", "{}"]),
                });
                doc
            })
    })
}

/// An accepted plan's times and turns are finite.
fn sound_plan(p: &Plan) -> Result<(), String> {
    for (k, op) in p.operations.iter().enumerate() {
        for (j, s) in op.steps.iter().enumerate() {
            let t = &s.profile;
            let values = [t.angle, t.accel, t.coast_rate, t.t_accel, t.t_coast];
            if !values.iter().all(|v| v.is_finite()) || t.coast_rate < 0.0 {
                return Err(format!(
                    "operation {} step {}: the turn {t:?}",
                    k + 1,
                    j + 1
                ));
            }
        }
        if !(op.start.is_finite() && op.end().is_finite() && op.end() >= op.start) {
            return Err(format!(
                "operation {}: from {} s to {} s",
                k + 1,
                op.start,
                op.end()
            ));
        }
    }
    Ok(())
}

fn plan_case(c: &Case) -> Result<(), TestCaseError> {
    check(c, |t| Plan::from_toml_str(t, "fuzz-plan.toml"), sound_plan)
}

#[test]
fn plan() {
    run(500, Some(0x706c_616e), cases(plan_doc()), plan_case);
}

#[test]
#[ignore = "10 000 plans, ~2 s: cargo test --release -p sinscal --test tests -- --ignored structured_fuzzing::plan_10k"]
fn plan_10k() {
    run(10_000, None, cases(plan_doc()), plan_case);
}

// ------------------------------------------------------------- unit file

const PRESETS: [&str; 7] = [
    "nav", "mems", "ideal", "nav-31", "nav-46", "mems-31", "mems-46",
];

/// Values of a quantity of a group, as a file writes them.
fn unit_texts(group: Group) -> &'static [&'static str] {
    match group.key() {
        "b_a" => &["\"100 ug\"", "\"1e-3 m/s^2\"", "\"2 mg\"", "0.001"],
        "s_a" | "s_g" | "as" | "asg" => &["\"100 ppm\"", "\"0.01 %\"", "1e-4"],
        "gamma_a" | "gamma_g" => &["\"20 arcsec\"", "\"0.1 mrad\"", "1e-4"],
        "rho" => &["\"1 cm\"", "\"5 mm\"", "0.01"],
        "b_g" => &["\"0.02 deg/h\"", "\"1e-7 rad/s\"", "1e-7"],
        "k2" => &["\"10 ug/g^2\"", "1e-6"],
        "tau_ga" => &["\"1 ms\"", "\"100 us\"", "0.001"],
        "gs" => &["\"0.01 deg/h/g\"", "1e-8"],
        other => unreachable!("group {other}"),
    }
}

/// Candidates of a quantity field of the unit file: `ok` is its range in
/// SI; `wrong_unit` a unit of another dimension.
fn quantities(ok: impl Fn(f64) -> bool, wrong_unit: &str) -> Vec<Candidate> {
    let mut c: Vec<Candidate> = NUMBERS
        .iter()
        .map(|(t, v)| Candidate {
            text: t.to_string(),
            refuse: !ok(*v),
        })
        .collect();
    c.extend(wrong_types(&[
        "\"\"",
        "\"nan\"",
        "\"1e999\"",
        "\"1 bogus\"",
        &format!("\"1 {wrong_unit}\""),
        "true",
        "[1.0]",
        "{}",
        "99999999999999999999",
    ]));
    c
}

fn quantity(key: &str, text: &str, ok: impl Fn(f64) -> bool, wrong_unit: &str) -> Entry {
    value(key, text.into(), false, quantities(ok, wrong_unit))
}

fn any_finite(v: f64) -> bool {
    v.is_finite()
}

fn terms_of(groups: &[&str]) -> TermSet {
    let mut g: Vec<Group> = Vec::new();
    for k in groups {
        let group = *Group::ALL.iter().find(|g| g.key() == *k).unwrap();
        if !g.contains(&group) {
            g.push(group);
        }
    }
    TermSet::from_groups(&g).unwrap()
}

fn unit_doc() -> impl Strategy<Value = Vec<Entry>> {
    let terms = proptest::option::of(prop::sample::select(vec![
        vec![],
        vec!["k2", "tau_ga"],
        vec!["tau_ga", "k2", "k2"],
        vec!["k2", "tau_ga", "as", "asg", "gs"],
        vec!["gs", "asg", "as", "tau_ga", "k2"],
    ]));
    (
        proptest::option::of(prop::sample::select(PRESETS.to_vec())),
        terms,
    )
        .prop_flat_map(|(preset, terms)| {
            let set = match &terms {
                Some(t) => terms_of(t),
                None => UnitSpec::preset(preset.unwrap_or("nav")).unwrap().terms,
            };
            let params: Vec<Param> = set.params().to_vec();
            let groups: Vec<Group> = Group::ALL
                .iter()
                .copied()
                .filter(|g| set.has_group(*g))
                .collect();
            let prior_keys = proptest::collection::vec(
                prop_oneof![
                    prop::sample::select(groups).prop_map(|g| (g.key(), g)),
                    prop::sample::select(params.clone()).prop_map(|p| (p.name(), p.group())),
                ],
                0..6,
            );
            let truth_keys = proptest::option::of(proptest::collection::vec(
                (prop::sample::select(params), any::<bool>()),
                0..5,
            ));
            (
                Just((preset, terms)),
                proptest::option::of(prop::sample::select(vec!["unit-42", ""])),
                proptest::option::of(prop::sample::select(vec!["self-align", "bench-heading"])),
                proptest::option::of(prop::sample::select(vec![
                    "\"30 arcsec\"",
                    "\"0.01 deg\"",
                    "1e-4",
                    "0",
                ])),
                noise(),
                (prior_keys, any::<Index>(), any::<bool>()),
                (truth_keys, any::<Index>(), any::<bool>()),
                (
                    proptest::option::of(prop::sample::select(vec!["\"400 deg/s\"", "7.0"])),
                    proptest::option::of(prop::sample::select(vec!["\"10 g\"", "98.1"])),
                    any::<bool>(),
                ),
            )
        })
        .prop_map(
            |((preset, terms), name, alignment, heading, noise, prior, truth, range)| {
                let mut doc = some(vec![
                    preset.map(|p| value("preset", quoted(p), false, words())),
                    terms.map(|t| {
                        let list: Vec<String> = t.iter().map(|k| quoted(k)).collect();
                        let mut c = wrong_types(&[
                            "[\"k2\"]",
                            "[\"bogus\"]",
                            "\"k2\"",
                            "[1]",
                            "true",
                            "{}",
                        ]);
                        // The 27: refused only when an entry needs a term.
                        c.push(Candidate {
                            text: "[]".into(),
                            refuse: false,
                        });
                        value("terms", format!("[{}]", list.join(", ")), false, c)
                    }),
                    name.map(|n| value("name", quoted(n), false, texts())),
                    alignment.map(|a| value("alignment", quoted(a), false, words())),
                    heading.map(|h| quantity("bench_heading_sigma", h, non_negative, "m")),
                ]);
                doc.extend(noise);
                let (keys, pick, inline) = prior;
                let mut entries: Vec<Entry> = Vec::new();
                for (key, group) in keys {
                    // TOML refuses a key twice: each once.
                    if entries.iter().any(|e| e.key == key) {
                        continue;
                    }
                    let texts = unit_texts(group);
                    let t = texts[pick.index(texts.len())];
                    entries.push(quantity(key, t, positive, wrong_unit(group)));
                }
                if !entries.is_empty() || inline {
                    doc.push(table("prior", entries, inline, false));
                }
                let (keys, pick, inline) = truth;
                if let Some(keys) = keys {
                    let mut entries: Vec<Entry> = Vec::new();
                    for (p, negative) in keys {
                        if entries.iter().any(|e| e.key == p.name()) {
                            continue;
                        }
                        let texts = unit_texts(p.group());
                        let t = texts[pick.index(texts.len())];
                        let t = match (negative, t.strip_prefix('"')) {
                            (true, Some(rest)) => format!("\"-{rest}"),
                            (true, None) => format!("-{t}"),
                            (false, _) => t.to_string(),
                        };
                        entries.push(quantity(p.name(), &t, any_finite, wrong_unit(p.group())));
                    }
                    doc.push(table("truth", entries, inline, false));
                }
                let (gyro, accel, inline) = range;
                if gyro.is_some() || accel.is_some() {
                    let entries = some(vec![
                        gyro.map(|g| quantity("gyro", g, positive, "m")),
                        accel.map(|a| quantity("accel", a, positive, "deg/h")),
                    ]);
                    doc.push(positional(table("range", entries, inline, false)));
                }
                doc
            },
        )
}

/// A unit of another dimension than the group's.
fn wrong_unit(group: Group) -> &'static str {
    match group.key() {
        "b_a" => "deg/h",
        _ => "m/s^2",
    }
}

/// `noise = true/false`, or a `[noise]` table.
fn noise() -> impl Strategy<Value = Option<Entry>> {
    let switch = any::<bool>().prop_map(|b| {
        // An empty table is the table form with nothing changed.
        let mut c = wrong_types(&["\"true\"", "1", "[true]"]);
        c.push(Candidate {
            text: "{}".into(),
            refuse: false,
        });
        value("noise", b.to_string(), false, c)
    });
    let extra = [
        "gyro_bias_instability",
        "accel_bias_instability",
        "gyro_bias_random_walk",
        "accel_bias_random_walk",
        "gyro_quantization",
        "accel_quantization",
    ];
    let table_form = (
        proptest::option::of(prop::sample::select(vec!["\"0.003 m/s/sqrt(h)\"", "5e-5"])),
        proptest::option::of(prop::sample::select(vec!["\"0.003 deg/sqrt(h)\"", "1e-6"])),
        proptest::collection::vec(prop::sample::select(extra.to_vec()), 0..3),
        any::<bool>(),
    )
        .prop_map(|(vrw, arw, extra, inline)| {
            let mut entries = some(vec![
                vrw.map(|v| quantity("vrw", v, non_negative, "deg/h")),
                arw.map(|v| quantity("arw", v, non_negative, "m")),
            ]);
            for k in extra {
                if !entries.iter().any(|e| e.key == k) {
                    entries.push(quantity(k, "1e-6", non_negative, "bogus/unit"));
                }
            }
            let mut t = table("noise", entries, inline, false);
            // The switch form.
            t.candidates = wrong_types(&["1.0", "\"text\"", "[1.0]"]);
            t.candidates.push(Candidate {
                text: "false".into(),
                refuse: false,
            });
            t
        });
    proptest::option::of(prop_oneof![switch, table_form])
}

/// An accepted unit's values are finite, its σ positive.
fn sound_unit(u: &UnitSpec) -> Result<(), String> {
    let n = &u.noise_terms;
    let values = [
        u.vrw,
        u.arw,
        u.bench_heading_sigma,
        n.gyro_bias_instability,
        n.accel_bias_instability,
        n.gyro_bias_random_walk,
        n.accel_bias_random_walk,
        n.gyro_quantization,
        n.accel_quantization,
    ];
    if !values.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(format!("noise or heading values {values:?}"));
    }
    for p in u.terms.params() {
        let s = u.prior_sigma[p.index()];
        if !(s.is_finite() && s > 0.0) {
            return Err(format!("prior σ of {} = {s}", p.name()));
        }
        if let Some(t) = &u.truth {
            if !t[p.index()].is_finite() {
                return Err(format!("truth of {} = {}", p.name(), t[p.index()]));
            }
        }
    }
    for r in [u.range.gyro_rate_rad_s, u.range.accel_m_s2]
        .into_iter()
        .flatten()
    {
        if !(r.is_finite() && r > 0.0) {
            return Err(format!("range {r}"));
        }
    }
    Ok(())
}

fn unit_case(c: &Case) -> Result<(), TestCaseError> {
    check(
        c,
        |t| UnitSpec::from_toml_str(t, "fuzz-unit.toml"),
        sound_unit,
    )
}

#[test]
fn unit_file() {
    run(500, Some(0x756e_6974), cases(unit_doc()), unit_case);
}

#[test]
#[ignore = "10 000 unit files, ~1 s: cargo test --release -p sinscal --test tests -- --ignored structured_fuzzing::unit_file_10k"]
fn unit_file_10k() {
    run(10_000, None, cases(unit_doc()), unit_case);
}

// ------------------------------------------------------- log description

/// A column reference: a 1-based position or, with a header, a name.
fn column(pos: usize, by_name: bool) -> String {
    if by_name {
        quoted(&format!("c{pos}"))
    } else {
        pos.to_string()
    }
}

fn column_candidates() -> Vec<Candidate> {
    wrong_types(&["0", "-1", "\"\"", "\"  \"", "1.5", "true", "[1]", "{}"])
}

fn log_doc() -> impl Strategy<Value = Vec<Entry>> {
    let head = || {
        (
            proptest::option::of(real(1.0, 2000.0)),
            proptest::option::of(real(9.7, 9.9)),
        )
    };
    let format_only = (
        proptest::option::of(prop::sample::select(vec![
            "csv", "bin", "psins", "BIN", "binary",
        ])),
        head(),
    )
        .prop_map(|(format, (rate, g))| {
            some(vec![
                format.map(|f| value("format", quoted(f), false, words())),
                rate.map(|r| num("sample_rate_hz", r, false, positive)),
                g.map(|g| num("g_m_s2", g, false, within(9.7, 9.9))),
            ])
        });
    let mapped = (
        (
            proptest::option::of(prop::sample::select(vec!["csv", "CSV", " csv "])),
            head(),
            proptest::option::of(prop::sample::select(vec!["increments", "rates", " rates "])),
            proptest::option::of(prop::sample::select(vec![",", ";", " ", "tab", "\t"])),
            proptest::option::of(any::<bool>()),
            proptest::option::of(0usize..5),
        ),
        Just((1usize..=9).collect::<Vec<_>>()).prop_shuffle(),
        proptest::collection::vec(any::<bool>(), 8),
        any::<bool>(),
        proptest::option::of(prop::sample::select(vec!["s", "ms", "us", "ns", "µs"])),
        proptest::option::of(prop::sample::select(vec!["s", "ms", "us", "ns"])),
        (any::<Index>(), any::<Index>()),
        proptest::collection::vec(any::<bool>(), 4),
    )
        .prop_map(
            |(
                (format, (rate, g), samples, delimiter, header, skip),
                cols,
                by_name,
                has_dt,
                time_unit,
                dt_unit,
                (gu, au),
                inline,
            )| {
                let names = header != Some(false);
                let col = |i: usize| column(cols[i], names && by_name[i]);
                let rates = samples.is_some_and(|s| s.trim() == "rates");
                let (gyro_units, accel_units): (&[&str], &[&str]) = if rates {
                    (
                        &["rad/s", "deg/s", "deg/h"],
                        &["m/s^2", "m/s2", "m/s²", "g", "mg", "ug"],
                    )
                } else {
                    (
                        &["rad", "mrad", "urad", "deg", "arcmin", "arcsec"],
                        &["m/s", "cm/s", "mm/s"],
                    )
                };
                let one = |key: &str, c: String, unit: Option<&str>, inline: bool| {
                    let entries = some(vec![
                        Some(value("column", c, true, column_candidates())),
                        unit.map(|u| value("unit", quoted(u), false, words())),
                    ]);
                    table(key, entries, inline, true)
                };
                let triad = |key: &str, first: usize, unit: &str, inline: bool| {
                    let list = format!("[{}, {}, {}]", col(first), col(first + 1), col(first + 2));
                    let mut unit_candidates = words();
                    unit_candidates.extend(wrong_types(&["\"m\"", "\"s\""]));
                    let entries = vec![
                        value(
                            "columns",
                            list,
                            true,
                            wrong_types(&[
                                "[]",
                                "[1, 2]",
                                "[1, 2, 3, 4]",
                                "\"c1\"",
                                "1",
                                "[0, 1, 2]",
                            ]),
                        ),
                        value("unit", quoted(unit), true, unit_candidates),
                    ];
                    table(key, entries, inline, true)
                };
                let mut header_candidates = bools();
                if let Some(h) = header {
                    // The other value: refused only when the columns need the header.
                    header_candidates.push(Candidate {
                        text: (!h).to_string(),
                        refuse: false,
                    });
                }
                let mut skip_candidates = wrong_types(&[
                    "-1",
                    "1.5",
                    "\"1\"",
                    "nan",
                    "1e300",
                    "true",
                    "99999999999999999999",
                ]);
                skip_candidates.push(Candidate {
                    text: "0".into(),
                    refuse: false,
                });
                let mut delimiter_candidates = words();
                delimiter_candidates.extend(wrong_types(&["\"ab\"", "\"\\n\""]));
                some(vec![
                    format.map(|f| value("format", quoted(f), false, words())),
                    rate.map(|r| num("sample_rate_hz", r, false, positive)),
                    g.map(|g| num("g_m_s2", g, false, within(9.7, 9.9))),
                    samples.map(|s| value("samples", quoted(s), false, words())),
                    delimiter.map(|d| value("delimiter", quoted(d), false, delimiter_candidates)),
                    header.map(|h| value("header", h.to_string(), false, header_candidates)),
                    skip.map(|s| value("skip_lines", s.to_string(), false, skip_candidates)),
                    Some(one("time", col(7), time_unit, inline[0])),
                    has_dt.then(|| {
                        let mut d = one("dt", col(6), dt_unit, inline[1]);
                        d.required = false;
                        d
                    }),
                    Some(triad(
                        "gyro",
                        0,
                        gyro_units[gu.index(gyro_units.len())],
                        inline[2],
                    )),
                    Some(triad(
                        "accel",
                        3,
                        accel_units[au.index(accel_units.len())],
                        inline[3],
                    )),
                ])
            },
        );
    prop_oneof![1 => format_only, 4 => mapped]
}

/// An accepted description's factors are finite and positive.
fn sound_log_spec(s: &LogSpec) -> Result<(), String> {
    if !(s.g_m_s2.is_finite() && s.sample_rate_hz.is_none_or(|r| r.is_finite() && r > 0.0)) {
        return Err(format!("g {} or rate {:?}", s.g_m_s2, s.sample_rate_hz));
    }
    if let Some(c) = &s.columns {
        let mut factors = vec![c.time.factor, c.gyro.factor, c.accel.factor];
        factors.extend(c.dt.as_ref().map(|d| d.factor));
        if !factors.iter().all(|f| f.is_finite() && *f > 0.0) {
            return Err(format!("unit factors {factors:?}"));
        }
    }
    Ok(())
}

fn log_case(c: &Case) -> Result<(), TestCaseError> {
    check(
        c,
        |t| LogSpec::from_toml_str(t, "fuzz-imu.csv.toml"),
        sound_log_spec,
    )
}

#[test]
fn log_description() {
    run(500, Some(0x6c6f_6773), cases(log_doc()), log_case);
}

#[test]
#[ignore = "10 000 log descriptions, ~1 s: cargo test --release -p sinscal --test tests -- --ignored structured_fuzzing::log_description_10k"]
fn log_description_10k() {
    run(10_000, None, cases(log_doc()), log_case);
}
