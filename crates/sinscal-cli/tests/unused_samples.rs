//! What `calibrate` says of the samples that no operation of its plan
//! used: a timed plan that lacks the log's last operation leaves that
//! operation's samples out, and the warning counts them and says where.

use crate::common::*;

#[test]
fn calibrate_warns_of_the_samples_no_operation_used() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate_plan(dir.path(), &short_plan("short", 100.0), "nav", "5");
    let imu = run.join("imu.csv");
    let text = std::fs::read_to_string(run.join("plan.toml")).unwrap();
    let last = text.rfind("[[operation]]").expect("two operations");
    let cut = dir.path().join("first.toml");
    std::fs::write(&cut, &text[..last]).unwrap();
    let plan = sinscal::plan::Plan::from_path(&cut).unwrap();
    assert_eq!(plan.operations.len(), 1);
    let end = plan.operations[0].end();
    // The log's own rows after that end (a sample belongs to an operation
    // by the midpoint of its interval, half of 0.01 s).
    let after: Vec<f64> = std::fs::read_to_string(&imu)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse::<f64>().unwrap())
        .filter(|t| t - 0.005 > end)
        .collect();
    assert!(after.len() > 3000, "{}", after.len());
    let r = sinscal(&[
        "calibrate",
        "--plan",
        s(&cut),
        "--imu",
        s(&imu),
        "--out",
        s(&dir.path().join("cut")),
    ]);
    assert_ok(&r);
    let stderr = String::from_utf8_lossy(&r.stderr);
    let n = after.len();
    let expected = format!(
        "warning: {}: {n} sample(s) that no operation of the plan used: {n} after the last operation (operation 1 ends at {end} s), t {} s to {} s",
        imu.display(),
        after[0],
        after[n - 1]
    );
    assert!(
        stderr.contains(&expected),
        "'{expected}' missing from: {stderr}"
    );
    // With the whole plan every sample is used: nothing to say.
    let whole = sinscal_on_run("calibrate", &run, &[], &dir.path().join("whole"));
    assert_ok(&whole);
    let stderr = String::from_utf8_lossy(&whole.stderr);
    assert!(
        !stderr.contains("no operation of the plan used"),
        "{stderr}"
    );
}
