//! A commit journal renames files of its own folder only: its entries are
//! plain names in that folder, a journal naming anything else is refused
//! with nothing touched, a copied folder's journal finishes the copy, and
//! a journal whose writer still seems to run is taken as stale past an age
//! limit, with a warning (`journal`, docs/formats.md "Sets survive a kill").

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sinscal::io::output::{complete_interrupted_commit, settle_input, JOURNAL_NAME};
use sinscal::io::Outputs;
use sinscal::journal::JOURNAL_AGE_LIMIT_S;

/// A process id above Linux's largest (2^22): no process has it, so a
/// journal with it is a dead writer's.
const NO_PROCESS: u32 = 4_000_000_000;
/// A process that always runs (init, in every process namespace).
const RUNNING: u32 = 1;

const NAMES: [&str; 3] = ["imu.csv", "truth.json", "plan.toml"];

fn now_unix_s() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs()
}

/// A journal's text as sinscal writes it: `files` are (temporary, target).
fn journal_json(pid: u32, written_unix_s: Option<u64>, files: &[(String, String)]) -> String {
    let mut j = serde_json::json!({"schema": "sinscal-commit", "pid": pid, "files": files});
    if let Some(t) = written_unix_s {
        j["written_unix_s"] = t.into();
    }
    j.to_string()
}

fn pair(temp: impl Into<String>, target: impl Into<String>) -> (String, String) {
    (temp.into(), target.into())
}

fn text(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// What is at a path: a file's bytes or a link's target (folders are
/// listed by their entries).
#[derive(Debug, PartialEq, Eq)]
enum Entry {
    File(Vec<u8>),
    Link(PathBuf),
    Folder,
}

/// Every entry under `root`, by path, without following links.
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Entry> {
    let mut out = BTreeMap::new();
    let mut todo = vec![root.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            let t = std::fs::symlink_metadata(&p).unwrap().file_type();
            let entry = if t.is_symlink() {
                Entry::Link(std::fs::read_link(&p).unwrap())
            } else if t.is_dir() {
                todo.push(p.clone());
                Entry::Folder
            } else {
                Entry::File(std::fs::read(&p).unwrap())
            };
            out.insert(p, entry);
        }
    }
    out
}

/// `snapshot` without the entries under `skip`.
fn snapshot_outside(root: &Path, skip: &Path) -> BTreeMap<PathBuf, Entry> {
    let mut s = snapshot(root);
    s.retain(|p, _| !p.starts_with(skip));
    s
}

/// A root with the folder `K` (an old set), a sibling folder `S` and a
/// file `outside/SECRET.txt`.
struct Site {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    k: PathBuf,
    secret: PathBuf,
}

const SECRET: &[u8] = b"secret: not sinscal's to move\n";

fn site() -> Site {
    let tmp = tempfile::tempdir().unwrap();
    let root = std::fs::canonicalize(tmp.path()).unwrap();
    let k = root.join("K");
    for d in ["K", "S", "outside"] {
        std::fs::create_dir(root.join(d)).unwrap();
    }
    for n in NAMES {
        std::fs::write(k.join(n), format!("old {n}\n")).unwrap();
        std::fs::write(root.join("S").join(n), format!("sibling {n}\n")).unwrap();
    }
    let secret = root.join("outside/SECRET.txt");
    std::fs::write(&secret, SECRET).unwrap();
    Site {
        _tmp: tmp,
        root,
        k,
        secret,
    }
}

fn temp_name(pid: u32, tag: &str) -> String {
    format!(".sinscal-{pid}-{tag}.tmp")
}

/// Which entry of a pair (temporary, target).
enum Side {
    Temp,
    Target,
}
use Side::{Target, Temp};

#[test]
fn a_journal_naming_anything_but_a_file_of_its_own_folder_is_refused_and_nothing_is_touched() {
    // Each case makes its entry (temporary, target) and says which of the
    // two is the offending one.
    type Case = (&'static str, Side, fn(&Site) -> (String, String));
    let cases: [Case; 10] = [
        ("an absolute temporary outside the folder", Temp, |s| {
            pair(text(&s.secret), text(&s.k.join("stolen.txt")))
        }),
        ("an absolute target outside the folder", Target, |s| {
            let t = s.k.join(temp_name(NO_PROCESS, "a"));
            std::fs::write(&t, "overwrites the secret").unwrap();
            pair(text(&t), text(&s.secret))
        }),
        (
            "a temporary's name with an absolute target outside",
            Target,
            |s| {
                std::fs::write(s.k.join(temp_name(NO_PROCESS, "a")), "x").unwrap();
                pair(temp_name(NO_PROCESS, "a"), text(&s.secret))
            },
        ),
        ("a target up one folder", Target, |s| {
            std::fs::write(s.k.join(temp_name(NO_PROCESS, "a")), "x").unwrap();
            pair(temp_name(NO_PROCESS, "a"), "../x")
        }),
        ("a target up into the outside folder", Target, |s| {
            std::fs::write(s.k.join(temp_name(NO_PROCESS, "a")), "x").unwrap();
            pair(temp_name(NO_PROCESS, "a"), "../outside/SECRET.txt")
        }),
        ("a temporary up one folder", Temp, |_| {
            pair(format!("../{}", temp_name(NO_PROCESS, "a")), "imu.csv")
        }),
        ("a target in the sibling folder", Target, |s| {
            let t = s.k.join(temp_name(NO_PROCESS, "a"));
            std::fs::write(&t, "overwrites the sibling").unwrap();
            pair(text(&t), text(&s.root.join("S/plan.toml")))
        }),
        ("a target in a subfolder", Target, |s| {
            std::fs::create_dir(s.k.join("sub")).unwrap();
            std::fs::write(s.k.join(temp_name(NO_PROCESS, "a")), "x").unwrap();
            pair(temp_name(NO_PROCESS, "a"), "sub/x")
        }),
        ("a temporary that is a link to a file outside", Temp, |s| {
            let link = s.k.join(temp_name(NO_PROCESS, "link"));
            std::os::unix::fs::symlink(&s.secret, &link).unwrap();
            pair(temp_name(NO_PROCESS, "link"), "plan.toml")
        }),
        ("a target that is a link to a file outside", Target, |s| {
            std::os::unix::fs::symlink(&s.secret, s.k.join("notes.txt")).unwrap();
            std::fs::write(s.k.join(temp_name(NO_PROCESS, "a")), "x").unwrap();
            pair(temp_name(NO_PROCESS, "a"), "notes.txt")
        }),
    ];
    for (what, side, make) in cases {
        let s = site();
        let bad = make(&s);
        let good = pair(temp_name(NO_PROCESS, "ok"), "truth.json");
        std::fs::write(s.k.join(&good.0), "new truth").unwrap();
        let journal = s.k.join(JOURNAL_NAME);
        std::fs::write(
            &journal,
            journal_json(NO_PROCESS, Some(now_unix_s()), &[good, bad.clone()]),
        )
        .unwrap();
        let before = snapshot(&s.root);
        let offending = match side {
            Temp => &bad.0,
            Target => &bad.1,
        };
        let e = complete_interrupted_commit(&s.k)
            .expect_err(what)
            .to_string();
        assert!(
            e.contains(&text(&journal)) && e.contains(&format!("'{offending}'")),
            "{what}: the error names the journal and the entry: {e}"
        );
        // A reader of the folder is refused the same way.
        let e = settle_input(&s.k.join("imu.csv"))
            .expect_err(what)
            .to_string();
        assert!(e.contains(&text(&journal)), "{what}: {e}");
        assert_eq!(std::fs::read(&s.secret).unwrap(), SECRET, "{what}");
        assert_eq!(snapshot(&s.root), before, "{what}: nothing is touched");
    }
}

/// One step of the commit of a set of files into a folder, in the order
/// `Outputs::commit` takes them.
#[derive(Clone, Copy, Debug)]
enum Step {
    /// The new file `i`, complete and synced, under its temporary name.
    Stage(usize),
    /// The journal, complete and synced, under a temporary name.
    StageJournal,
    /// The journal renamed into place.
    Journal,
    /// A hard link to the old file `i` (put back if a rename fails).
    Backup(usize),
    /// The new file `i` renamed onto its target.
    Rename(usize),
    RemoveBackup(usize),
    RemoveJournal,
}

fn commit_steps(n: usize) -> Vec<Step> {
    let mut steps: Vec<Step> = (0..n).map(Step::Stage).collect();
    steps.extend([Step::StageJournal, Step::Journal]);
    for i in 0..n {
        steps.extend([Step::Backup(i), Step::Rename(i)]);
    }
    steps.extend((0..n).map(Step::RemoveBackup));
    steps.push(Step::RemoveJournal);
    steps
}

fn new_text(name: &str) -> String {
    format!("new {name}\n")
}

/// Carries out one step in `dir` as the commit does, by a dead writer.
fn take(dir: &Path, step: Step) {
    let temp = |i: usize| dir.join(temp_name(NO_PROCESS, &format!("new{i}")));
    let backup = |i: usize| dir.join(temp_name(NO_PROCESS, &format!("bak{i}")));
    let staged_journal = dir.join(temp_name(NO_PROCESS, "journal"));
    match step {
        Step::Stage(i) => std::fs::write(temp(i), new_text(NAMES[i])).unwrap(),
        Step::StageJournal => {
            let files: Vec<_> = (0..NAMES.len())
                .map(|i| pair(temp_name(NO_PROCESS, &format!("new{i}")), NAMES[i]))
                .collect();
            let j = journal_json(NO_PROCESS, Some(now_unix_s()), &files);
            std::fs::write(staged_journal, j).unwrap();
        }
        Step::Journal => std::fs::rename(staged_journal, dir.join(JOURNAL_NAME)).unwrap(),
        Step::Backup(i) => std::fs::hard_link(dir.join(NAMES[i]), backup(i)).unwrap(),
        Step::Rename(i) => std::fs::rename(temp(i), dir.join(NAMES[i])).unwrap(),
        Step::RemoveBackup(i) => std::fs::remove_file(backup(i)).unwrap(),
        Step::RemoveJournal => std::fs::remove_file(dir.join(JOURNAL_NAME)).unwrap(),
    }
}

fn contents(dir: &Path) -> Vec<String> {
    NAMES
        .iter()
        .map(|n| std::fs::read_to_string(dir.join(n)).unwrap())
        .collect()
}

#[test]
fn a_commit_killed_after_any_step_ends_all_old_or_all_new_and_only_inside_its_folder() {
    let steps = commit_steps(NAMES.len());
    let old: Vec<String> = NAMES.iter().map(|n| format!("old {n}\n")).collect();
    let new: Vec<String> = NAMES.iter().map(|n| new_text(n)).collect();
    for done in 0..=steps.len() {
        let s = site();
        for &step in &steps[..done] {
            take(&s.k, step);
        }
        let journaled = steps[..done].iter().any(|s| matches!(s, Step::Journal));
        let killed_at = format!("killed after {:?}", steps[..done].last());
        let outside = snapshot_outside(&s.root, &s.k);
        // The next reader of any file of the set finishes it.
        settle_input(&s.k.join("truth.json")).expect(&killed_at);
        let expected = if journaled { &new } else { &old };
        assert_eq!(&contents(&s.k), expected, "{killed_at}");
        assert!(!s.k.join(JOURNAL_NAME).exists(), "{killed_at}");
        assert_eq!(snapshot_outside(&s.root, &s.k), outside, "{killed_at}");
        // Settled once, settled for good.
        settle_input(&s.k.join("imu.csv")).expect(&killed_at);
        assert_eq!(&contents(&s.k), expected, "{killed_at}");
    }
}

/// The set `NAMES` of `tag`'s version staged into `dir`.
fn stage(dir: &Path, tag: &str) -> Outputs {
    let mut o = Outputs::new(&[]);
    for n in NAMES {
        o.add(&dir.join(n), format!("{tag} {n}\n").as_bytes())
            .unwrap();
    }
    o
}

#[test]
fn a_commit_journals_the_names_of_its_files_not_their_paths() {
    for renames in 0..NAMES.len() {
        let s = site();
        stage(&s.k, "new").commit_stopping_after(renames).unwrap();
        let journal: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(s.k.join(JOURNAL_NAME)).unwrap())
                .unwrap();
        let files = journal["files"].as_array().unwrap();
        assert_eq!(files.len(), NAMES.len());
        for (i, f) in files.iter().enumerate() {
            let (temp, target) = (f[0].as_str().unwrap(), f[1].as_str().unwrap());
            assert_eq!(target, NAMES[i], "the target's name: {journal}");
            assert!(
                temp.starts_with(".sinscal-") && !temp.contains('/'),
                "the temporary's name: {journal}"
            );
            assert_eq!(s.k.join(temp).exists(), i >= renames, "{journal}");
        }
        let outside = snapshot_outside(&s.root, &s.k);
        settle_input(&s.k.join("plan.toml")).unwrap();
        assert_eq!(contents(&s.k), NAMES.map(new_text));
        assert_eq!(snapshot_outside(&s.root, &s.k), outside);
    }
}

#[test]
fn a_set_with_a_file_linked_into_another_folder_is_journaled_in_each_folder() {
    let s = site();
    let sibling = s.root.join("S");
    std::fs::remove_file(s.k.join("plan.toml")).unwrap();
    std::os::unix::fs::symlink("../S/plan.toml", s.k.join("plan.toml")).unwrap();
    stage(&s.k, "new").commit_stopping_after(0).unwrap();
    let names = |dir: &Path| -> Vec<String> {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(JOURNAL_NAME)).unwrap())
                .unwrap();
        j["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f[1].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names(&s.k), ["imu.csv", "truth.json"]);
    assert_eq!(names(&sibling), ["plan.toml"]);
    // Each folder is finished by a reader of that folder, from its own
    // journal.
    settle_input(&s.k.join("imu.csv")).unwrap();
    assert_eq!(contents(&s.k)[..2], ["new imu.csv\n", "new truth.json\n"]);
    assert_eq!(
        std::fs::read_to_string(sibling.join("plan.toml")).unwrap(),
        "sibling plan.toml\n"
    );
    settle_input(&sibling.join("plan.toml")).unwrap();
    assert_eq!(contents(&s.k), NAMES.map(new_text), "through the link");
    assert!(!s.k.join(JOURNAL_NAME).exists() && !sibling.join(JOURNAL_NAME).exists());
}

/// Copies the files of `from` into the new folder `to`, as `cp -r` does
/// (contents, not times).
fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn reading_a_copied_folder_finishes_the_commit_in_the_copy_and_leaves_the_original_alone() {
    let s = site();
    stage(&s.k, "new").commit_stopping_after(1).unwrap();
    let copy = s.root.join("copy");
    copy_folder(&s.k, &copy);
    let original = snapshot(&s.root);
    settle_input(&copy.join("truth.json")).unwrap();
    assert_eq!(contents(&copy), NAMES.map(new_text), "the copy is finished");
    assert!(!copy.join(JOURNAL_NAME).exists());
    let mut after = snapshot(&s.root);
    after.retain(|p, _| !p.starts_with(&copy));
    let mut before = original;
    before.retain(|p, _| !p.starts_with(&copy));
    assert_eq!(after, before, "the original folder is untouched");
    assert_eq!(
        contents(&s.k)[1..],
        ["old truth.json\n", "old plan.toml\n"],
        "the original is still interrupted, until it is read itself"
    );
    settle_input(&s.k.join("truth.json")).unwrap();
    assert_eq!(contents(&s.k), NAMES.map(new_text));
}

#[test]
fn a_copied_journal_with_the_original_folders_paths_is_refused_and_the_original_is_untouched() {
    // A journal that lists absolute paths, as a folder copied from one
    // that an earlier sinscal was interrupted in holds.
    let s = site();
    let files: Vec<_> = NAMES
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let t = s.k.join(temp_name(NO_PROCESS, &i.to_string()));
            std::fs::write(&t, new_text(n)).unwrap();
            pair(text(&t), text(&s.k.join(n)))
        })
        .collect();
    let journal = journal_json(NO_PROCESS, None, &files);
    std::fs::write(s.k.join(JOURNAL_NAME), &journal).unwrap();
    let copy = s.root.join("copy");
    copy_folder(&s.k, &copy);
    let before = snapshot(&s.root);
    let e = settle_input(&copy.join("imu.csv")).unwrap_err().to_string();
    assert!(
        e.contains(&text(&copy.join(JOURNAL_NAME))) && e.contains(&files[0].0),
        "{e}"
    );
    assert_eq!(snapshot(&s.root), before, "neither folder is touched");
    // In its own folder the same journal is finished.
    settle_input(&s.k.join("imu.csv")).unwrap();
    assert_eq!(contents(&s.k), NAMES.map(new_text));
}

/// A folder with a journal of `pid` renaming one temporary onto `a.txt`.
fn pending(pid: u32, written_unix_s: Option<u64>) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let temp = tmp.path().join(temp_name(pid, "x"));
    std::fs::write(&temp, "new").unwrap();
    let journal = tmp.path().join(JOURNAL_NAME);
    let files = [pair(temp_name(pid, "x"), "a.txt")];
    std::fs::write(&journal, journal_json(pid, written_unix_s, &files)).unwrap();
    (tmp, journal, temp)
}

#[test]
fn a_journal_of_a_running_process_is_taken_as_stale_past_the_age_limit_with_a_warning() {
    let limit = Duration::from_secs(JOURNAL_AGE_LIMIT_S);
    let past = now_unix_s() - JOURNAL_AGE_LIMIT_S - 60;
    // Within the limit its writer may still be renaming: left alone.
    let (tmp, journal, temp) = pending(RUNNING, Some(now_unix_s()));
    let dir = tmp.path();
    assert_eq!(complete_interrupted_commit(dir).unwrap(), None);
    assert!(journal.exists() && temp.exists() && !dir.join("a.txt").exists());
    // Written longer ago than the limit (the process id is another
    // process's now): finished, with a warning naming the journal.
    let (tmp, journal, temp) = pending(RUNNING, Some(past));
    let dir = tmp.path();
    let warning = complete_interrupted_commit(dir).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("a.txt")).unwrap(), "new");
    assert!(!journal.exists() && !temp.exists());
    let warning = warning.expect("a warning");
    assert!(
        warning.contains(&text(&journal)) && warning.contains(&format!("process {RUNNING}")),
        "{warning}"
    );
    // A journal without the time it was written: its modification time;
    // one with a time still to come is not trusted beyond its
    // modification time either.
    for stamp in [None, Some(now_unix_s() + 86_400)] {
        let (tmp, journal, _) = pending(RUNNING, stamp);
        let dir = tmp.path();
        assert_eq!(complete_interrupted_commit(dir).unwrap(), None, "{stamp:?}");
        let old = SystemTime::now() - limit - Duration::from_secs(60);
        std::fs::File::options()
            .write(true)
            .open(&journal)
            .unwrap()
            .set_modified(old)
            .unwrap();
        let warning = complete_interrupted_commit(dir).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("a.txt")).unwrap(), "new");
        assert!(
            warning.is_some_and(|w| w.contains(JOURNAL_NAME)),
            "{stamp:?}"
        );
    }
}
