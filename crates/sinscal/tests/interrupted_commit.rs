//! A set of output files (simulate's log, truth and plan) is
//! committed as one unit even when the run is killed between its renames:
//! the commit journal lets the next reader or writer finish it
//! (`io::output`, docs/formats.md "Sets survive a kill").

use std::path::{Path, PathBuf};

use sinscal::imu::UnitSpec;
use sinscal::io::output::{complete_interrupted_commit, JOURNAL_NAME};
use sinscal::io::{LogError, Outputs};
use sinscal::plan::Plan;
use sinscal::sim::truth_file::TruthFile;
use sinscal::sim::{self, timed_plan};

const NAMES: [&str; 3] = ["imu.csv", "truth.json", "plan.toml"];

/// The three files of a set made with `seed`: a stand-in log line, the
/// real truth file and the real plan (both parsed back below).
fn set(seed: u64) -> Vec<(&'static str, String)> {
    let plan = timed_plan(&Plan::default_plan());
    let unit = UnitSpec::preset("nav").unwrap();
    let truth = sim::draw_truth(&plan, &unit, seed);
    vec![
        ("imu.csv", format!("log of seed {seed}\n")),
        ("truth.json", TruthFile::new(&truth, &unit, seed).to_json()),
        (
            "plan.toml",
            plan.to_toml()
                .replace("name = ", &format!("# seed {seed}\nname = ")),
        ),
    ]
}

fn stage(dir: &Path, seed: u64) -> Outputs {
    let mut o = Outputs::new(&[]);
    for (name, text) in set(seed) {
        o.add(&dir.join(name), text.as_bytes()).unwrap();
    }
    o
}

/// Which seed's version each file of the set is.
fn seeds(dir: &Path) -> Vec<u64> {
    NAMES
        .iter()
        .map(|n| {
            let text = std::fs::read_to_string(dir.join(n)).unwrap();
            if n.ends_with(".json") {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                v["seed"].as_u64().unwrap()
            } else {
                let at = text.find("seed ").unwrap() + 5;
                text[at..]
                    .split_whitespace()
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap()
            }
        })
        .collect()
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".sinscal-")
        })
        .collect()
}

#[test]
fn a_commit_killed_between_renames_is_finished_by_the_next_reader() {
    for renames in 0..=3 {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("r");
        stage(&dir, 1).commit().unwrap();
        assert_eq!(seeds(&dir), [1, 1, 1]);
        assert!(
            !dir.join(JOURNAL_NAME).exists(),
            "no journal after a commit"
        );
        // Killed after `renames` of the three renames.
        stage(&dir, 2).commit_stopping_after(renames).unwrap();
        let mut mixed = vec![1u64; 3];
        mixed[..renames].fill(2);
        assert_eq!(seeds(&dir), mixed, "the state a kill leaves");
        assert!(dir.join(JOURNAL_NAME).exists());
        // A reader of any file of the set finishes it first: here the
        // truth file, the one that would otherwise be old beside a new log.
        let truth = TruthFile::read(&dir.join("truth.json")).unwrap();
        assert_eq!(truth.seed, 2, "after {renames} renames");
        assert_eq!(seeds(&dir), [2, 2, 2]);
        assert!(!dir.join(JOURNAL_NAME).exists());
        // The journal and the renamed temporaries are gone; what is left
        // (the hard-linked backups of the killed run) is a dead process's
        // temporary, removed by the next writer.
        for t in temporaries(&dir) {
            assert!(t.to_string_lossy().contains("-bak"), "{}", t.display());
        }
    }
}

#[test]
fn the_next_writer_and_the_plan_and_log_readers_finish_it_too() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    stage(&dir, 1).commit().unwrap();
    // A writer of any other file into the folder.
    stage(&dir, 2).commit_stopping_after(1).unwrap();
    sinscal::io::write_atomic(&dir.join("notes.txt"), b"x").unwrap();
    assert_eq!(seeds(&dir), [2, 2, 2]);
    // The plan reader.
    stage(&dir, 3).commit_stopping_after(2).unwrap();
    let plan = Plan::from_path(&dir.join("plan.toml")).unwrap();
    assert_eq!(plan.operations.len(), 14);
    assert_eq!(seeds(&dir), [3, 3, 3]);
    // The log reader: it finishes the set first, so the stand-in log it
    // then refuses is seed 4's.
    stage(&dir, 4).commit_stopping_after(0).unwrap();
    let e = sinscal::io::open_log(&dir.join("imu.csv"), None)
        .err()
        .expect("the stand-in log is not a log");
    assert!(
        matches!(&e, LogError::Header { found, .. } if found == "log of seed 4"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("imu.csv: line 1: header is 'log of seed 4'"),
        "{e}"
    );
    assert_eq!(seeds(&dir), [4, 4, 4]);
    assert!(!dir.join(JOURNAL_NAME).exists());
}

#[test]
fn a_journal_of_a_running_writer_is_left_alone_and_a_bad_one_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // A running process (the test's parent chain: pid 1 always runs).
    let journal = dir.join(JOURNAL_NAME);
    let temp = dir.join(".sinscal-1-x.tmp");
    std::fs::write(&temp, "new").unwrap();
    std::fs::write(
        &journal,
        serde_json::json!({"schema": "sinscal-commit", "pid": 1, "files": [[temp, dir.join("a")]]})
            .to_string(),
    )
    .unwrap();
    complete_interrupted_commit(dir).unwrap();
    assert!(journal.exists() && temp.exists() && !dir.join("a").exists());
    // Not a journal: an error naming it, nothing touched.
    std::fs::write(&journal, "{ not json").unwrap();
    let e = complete_interrupted_commit(dir).unwrap_err().to_string();
    assert!(
        e.contains(JOURNAL_NAME) && e.contains("not a sinscal commit journal"),
        "{e}"
    );
    assert!(temp.exists());
}
