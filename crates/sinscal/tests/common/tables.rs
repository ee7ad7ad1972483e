//! Table-driven tests: every row runs, all failures are reported together.

use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f` on every case; collects accepted inputs, panics and messages that
/// miss an expected fragment, and fails once with all of them.
pub fn check_table<C>(cases: &[C], name: impl Fn(&C) -> String, f: impl Fn(&C) -> Vec<String>) {
    let mut failures = Vec::new();
    for c in cases {
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| {
            for problem in f(c) {
                failures.push(format!("{}: {problem}", name(c)));
            }
        })) {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{}: PANICKED: {what}", name(c)));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
