//! The commit journal of a set of output files, and the temporary files
//! every output is written under: a run killed between the renames of a
//! set leaves the journal, and the next run that reads or writes in that
//! folder finishes the renames ([`complete_interrupted_commit`]), so no
//! reader sees a new log beside an old plan. At the bottom of the flow:
//! every file reader ([`crate::file_error::read_text`], the log readers)
//! settles its input's folder first; the writers are in [`crate::io`].
//!
//! A journal renames files of its own folder only: it lists names
//! (`imu.csv`, `.sinscal-<pid>-….tmp`), never paths, and one with any other
//! entry is refused with nothing touched ([`JournalError::Entry`]). A set
//! whose files lie in several folders (an output that is a symbolic link
//! into another folder) has a journal in each. A journal whose writer may
//! still run is left alone until it is [`JOURNAL_AGE_LIMIT_S`] old, then
//! taken as stale, with a warning for the front end to show.

use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

/// Prefix of every temporary file, followed by the writer's process id.
pub const TEMP_PREFIX: &str = ".sinscal-";
pub const TEMP_SUFFIX: &str = ".tmp";

/// An I/O error with the path (and what was being done) in its message.
pub(crate) fn named(path: &Path, action: &str, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(
        e.kind(),
        format!("{}: cannot {action}: {e}", path.display()),
    )
}

/// The commit journal of a set of files, in the folder of its files (one
/// in each folder when the set spans several).
pub const JOURNAL_NAME: &str = ".sinscal-commit.json";
const JOURNAL_SCHEMA: &str = "sinscal-commit";

/// How old (s) a journal whose writer's process id still runs may get
/// before it is taken as stale. The renames a journal covers take
/// milliseconds, so a journal this old is not being carried out: its id is
/// another process's now (reused, or the folder comes from another
/// machine), or its writer hangs. The age is the larger of the time since
/// the `written_unix_s` in the journal and since its modification time (a
/// copy keeps the first, a stamp still to come does not count). Without a
/// process table every writer may still run, so the limit applies to all.
pub const JOURNAL_AGE_LIMIT_S: u64 = 600;

/// Why a commit journal is not carried out; every variant names it.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("{journal}: cannot {action}: {err}")]
    Io {
        journal: String,
        action: String,
        err: std::io::Error,
    },
    #[error("{journal}: not a sinscal commit journal: expected the list of files of an interrupted commit")]
    NotAJournal { journal: String },
    /// An entry that is not a file of the journal's own folder, or not one
    /// a commit leaves: the whole journal is refused, nothing is renamed.
    #[error(
        "{journal}: refused, nothing renamed: the entry '{entry}' {problem}: expected {expected}"
    )]
    Entry {
        journal: String,
        entry: String,
        problem: &'static str,
        expected: &'static str,
    },
}

impl From<JournalError> for std::io::Error {
    fn from(e: JournalError) -> Self {
        let kind = match &e {
            JournalError::Io { err, .. } => err.kind(),
            _ => std::io::ErrorKind::InvalidData,
        };
        std::io::Error::new(kind, e.to_string())
    }
}

/// Journals of this process's commits between their writing and their
/// removal: a journal with this process's id and not listed is stale.
static JOURNALS_IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// `dir`, with `.` for the empty path.
fn folder(dir: &Path) -> &Path {
    if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    }
}

/// A journal's path in one spelling (its folder resolved).
fn journal_key(journal: &Path) -> PathBuf {
    normalize(folder(journal.parent().unwrap_or(Path::new(".")))).join(JOURNAL_NAME)
}

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    JOURNALS_IN_FLIGHT.lock().unwrap_or_else(|p| p.into_inner())
}

fn now_unix_s() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// A journal's entries: (temporary file, target), names in its folder, in
/// commit order.
pub(crate) type Renames = Vec<(String, String)>;

#[derive(serde::Serialize, serde::Deserialize)]
struct Journal {
    schema: String,
    pid: u32,
    /// When it was written (s since 1970); absent in journals of earlier
    /// versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    written_unix_s: Option<u64>,
    files: Renames,
}

/// Writes the journal of this process's commit of `files` ((temporary
/// file, target), names in `dir`, in commit order) into `dir`, synced. It
/// is written under a temporary name renamed onto [`JOURNAL_NAME`], so
/// whatever has that name is replaced, never written through. Returns its
/// path.
pub(crate) fn write_journal(dir: &Path, files: Renames) -> std::io::Result<PathBuf> {
    let dir = folder(dir);
    let path = dir.join(JOURNAL_NAME);
    let io = |e: std::io::Error| named(&path, "write the commit journal", e);
    clean_stale_temporaries(dir);
    let journal = Journal {
        schema: JOURNAL_SCHEMA.to_string(),
        pid: std::process::id(),
        written_unix_s: Some(now_unix_s()),
        files,
    };
    let text = serde_json::to_string_pretty(&journal).map_err(|e| io(e.into()))?;
    let mut builder = tempfile::Builder::new();
    let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    tmp.write_all(text.as_bytes()).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(&path).map_err(|e| io(e.error))?;
    Ok(path)
}

/// Lists journaled commits of this process while they run.
pub(crate) struct InFlight(Vec<PathBuf>);

impl InFlight {
    pub(crate) fn new(journals: &[PathBuf]) -> Self {
        let keys: Vec<PathBuf> = journals.iter().map(|j| journal_key(j)).collect();
        in_flight().extend(keys.iter().cloned());
        InFlight(keys)
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut list = in_flight();
        for j in &self.0 {
            if let Some(i) = list.iter().position(|x| x == j) {
                list.swap_remove(i);
            }
        }
    }
}

/// What became of a journal's writer.
enum Writer {
    /// It may still be renaming: the journal is left alone.
    Running,
    /// Its process no longer runs (or it is this process, and the commit
    /// is not in flight).
    Gone,
    /// Its process id runs (or, without a process table, may run), but the
    /// journal is older than [`JOURNAL_AGE_LIMIT_S`].
    TooOld { age_s: u64, id_runs: bool },
}

/// The age (s) of `journal` (see [`JOURNAL_AGE_LIMIT_S`]).
fn journal_age_s(written_unix_s: Option<u64>, journal: &Path) -> u64 {
    let by_stamp = written_unix_s.map(|t| now_unix_s().saturating_sub(t));
    let by_mtime = std::fs::metadata(journal)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|m| m.elapsed().ok())
        .map(|d| d.as_secs());
    by_stamp.max(by_mtime).unwrap_or(0)
}

fn writer(pid: u32, written_unix_s: Option<u64>, journal: &Path) -> Writer {
    if pid == std::process::id() {
        let key = journal_key(journal);
        return if in_flight().contains(&key) {
            Writer::Running
        } else {
            Writer::Gone
        };
    }
    let id_runs = Path::new("/proc/self").exists();
    if id_runs && !Path::new("/proc").join(pid.to_string()).exists() {
        return Writer::Gone;
    }
    match journal_age_s(written_unix_s, journal) {
        age_s if age_s > JOURNAL_AGE_LIMIT_S => Writer::TooOld { age_s, id_runs },
        _ => Writer::Running,
    }
}

/// `s` seconds as minutes, or hours past two.
fn duration_text(s: u64) -> String {
    if s >= 7200 {
        format!("{} h", s / 3600)
    } else {
        format!("{} min", s / 60)
    }
}

const PLAIN_NAME: &str =
    "the plain name of a file in the journal's own folder (no folder, no '..', not an absolute path)";

/// The name in `dir` that a journal entry stands for: a plain name, or an
/// absolute path into `dir` itself (journals of earlier versions wrote
/// those); otherwise what is wrong with it.
fn entry_name<'a>(dir: &Path, entry: &'a str) -> Result<&'a str, &'static str> {
    let path = Path::new(entry);
    if !path.is_absolute() {
        return plain_name(entry);
    }
    let outside = "is an absolute path outside the journal's folder";
    let (Some(parent), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str()))
    else {
        return Err(outside);
    };
    if normalize(parent) != normalize(dir) {
        return Err(outside);
    }
    plain_name(name)
}

/// `entry` when it is one component of a path: not empty, not `.` or
/// `..`, without a separator.
fn plain_name(entry: &str) -> Result<&str, &'static str> {
    if entry.is_empty() {
        Err("is empty")
    } else if entry == "." || entry == ".." {
        Err("names a folder")
    } else if entry.contains(['/', '\\']) {
        Err("is a path, not a file name")
    } else if entry.contains('\0') {
        Err("holds a NUL character")
    } else {
        Ok(entry)
    }
}

fn is_temporary_name(name: &str) -> bool {
    name.starts_with(TEMP_PREFIX) && name.ends_with(TEMP_SUFFIX)
}

/// The renames of `journal` (at `path`, in `dir`) as names in `dir`, once
/// every entry is checked: a plain name of `dir` (see [`entry_name`]), the
/// temporary a sinscal temporary file, the target an output's name, and
/// each a regular file or absent (a temporary is absent once renamed).
fn checked_renames(
    dir: &Path,
    path: &Path,
    journal: &Journal,
) -> Result<Vec<(PathBuf, PathBuf)>, JournalError> {
    let refuse = |entry: &str, problem, expected| JournalError::Entry {
        journal: path.display().to_string(),
        entry: entry.to_string(),
        problem,
        expected,
    };
    let name = |entry: &str| {
        entry_name(dir, entry)
            .map(str::to_string)
            .map_err(|p| refuse(entry, p, PLAIN_NAME))
    };
    let regular = |entry: &str, name: &str| -> Result<(), JournalError> {
        let problem = match std::fs::symlink_metadata(dir.join(name)) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(err) => {
                return Err(JournalError::Io {
                    journal: path.display().to_string(),
                    action: format!("inspect {}", dir.join(name).display()),
                    err,
                })
            }
            Ok(m) if m.is_file() => return Ok(()),
            Ok(m) if m.file_type().is_symlink() => "is a symbolic link",
            Ok(m) if m.is_dir() => "is a folder",
            Ok(_) => "is not a regular file",
        };
        Err(refuse(
            entry,
            problem,
            "a regular file of the journal's own folder, or none",
        ))
    };
    let mut renames = Vec::with_capacity(journal.files.len());
    for (temp, target) in &journal.files {
        let temp_name = name(temp)?;
        if !is_temporary_name(&temp_name) {
            return Err(refuse(
                temp,
                "is not a sinscal temporary file",
                "a name .sinscal-<pid>-….tmp",
            ));
        }
        let target_name = name(target)?;
        if target_name == JOURNAL_NAME || is_temporary_name(&target_name) {
            return Err(refuse(
                target,
                "is the journal or a temporary file",
                "the name of an output file",
            ));
        }
        regular(temp, &temp_name)?;
        regular(target, &target_name)?;
        renames.push((PathBuf::from(temp_name), PathBuf::from(target_name)));
    }
    Ok(renames)
}

/// Finishes a commit of a set that was killed between its renames (see the
/// module doc): renames the temporary files still there onto their targets
/// and removes the journal. Nothing to do without a journal, or while its
/// writer may still run (up to [`JOURNAL_AGE_LIMIT_S`]). Only files of
/// `dir` are renamed: a journal with an entry that is not the name of a
/// file there is an error, and nothing is touched. Returns the warning
/// when a journal was taken as stale by its age, for the front end to
/// show. Errors name the journal.
pub fn complete_interrupted_commit(dir: &Path) -> Result<Option<String>, JournalError> {
    let dir = folder(dir);
    let path = dir.join(JOURNAL_NAME);
    let shown = path.display().to_string();
    let io = |action: &str, err| JournalError::Io {
        journal: shown.clone(),
        action: action.to_string(),
        err,
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return Ok(None)
        }
        Err(e) => return Err(io("read the commit journal", e)),
    };
    let journal: Journal = serde_json::from_str(&text)
        .ok()
        .filter(|j: &Journal| j.schema == JOURNAL_SCHEMA)
        .ok_or_else(|| JournalError::NotAJournal {
            journal: shown.clone(),
        })?;
    let renames = checked_renames(dir, &path, &journal)?;
    let pid = journal.pid;
    let warning = match writer(pid, journal.written_unix_s, &path) {
        Writer::Running => return Ok(None),
        Writer::Gone => None,
        Writer::TooOld { age_s, id_runs } => Some(format!(
            "{shown}: the commit of process {pid} was journaled {} ago, longer than a commit takes ({}): {}; the commit was finished",
            duration_text(age_s),
            duration_text(JOURNAL_AGE_LIMIT_S),
            if id_runs {
                "a process with that id runs, taken to be another one"
            } else {
                "whether the process still runs cannot be told (no process table)"
            },
        )),
    };
    for (temp, target) in &renames {
        let (temp, target) = (dir.join(temp), dir.join(target));
        if std::fs::symlink_metadata(&temp).is_ok() {
            std::fs::rename(&temp, &target).map_err(|e| {
                io(
                    &format!("complete the interrupted commit of {}", target.display()),
                    e,
                )
            })?;
        }
    }
    std::fs::remove_file(&path).map_err(|e| io("remove the commit journal", e))?;
    Ok(warning)
}

/// For readers of a set's files: completes an interrupted commit in the
/// folder of `input` first ([`complete_interrupted_commit`], whose warning
/// it returns); `-` (standard input) has none.
pub fn settle_input(input: &Path) -> Result<Option<String>, JournalError> {
    if input.as_os_str() == "-" {
        return Ok(None);
    }
    complete_interrupted_commit(input.parent().unwrap_or(Path::new(".")))
}

/// Removes the temporary files of dead sinscal processes from `dir`
/// (`.sinscal-<pid>-*.tmp` whose process no longer runs; without a process
/// table, or for a name without a pid, those older than a day). Files of
/// running processes are never touched. An interrupted commit is finished
/// first (its temporary files are the new set). Best effort: errors are
/// ignored.
pub fn clean_stale_temporaries(dir: &Path) {
    let _ = complete_interrupted_commit(dir);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let proc_table = Path::new("/proc/self").exists();
    let me = std::process::id();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(middle) = name
            .strip_prefix(TEMP_PREFIX)
            .and_then(|r| r.strip_suffix(TEMP_SUFFIX))
        else {
            continue;
        };
        let Ok(meta) = entry.metadata() else { continue };
        if !meta.is_file() {
            continue;
        }
        let pid = middle
            .split('-')
            .next()
            .and_then(|p| p.parse::<u32>().ok())
            .filter(|_| middle.contains('-'));
        let stale = match pid {
            Some(p) if p == me => false,
            Some(p) if proc_table => !Path::new("/proc").join(p.to_string()).exists(),
            _ => meta
                .modified()
                .ok()
                .and_then(|m| m.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 86_400),
        };
        if stale {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// `path` made absolute and free of `.` and `..`, with every symbolic link
/// resolved in the part that exists.
pub(crate) fn normalize(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    // The longest existing ancestor, canonicalized, plus the rest.
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => {
                out.push(other);
                if let Ok(real) = std::fs::canonicalize(&out) {
                    out = real;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_entry_is_a_plain_name_or_an_absolute_path_into_the_folder_itself() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        for ok in ["imu.csv", ".sinscal-12-a.tmp", "a..b", "..x"] {
            assert_eq!(entry_name(dir, ok), Ok(ok));
        }
        let inside = dir.join("sub/../plan.toml");
        assert_eq!(entry_name(dir, inside.to_str().unwrap()), Ok("plan.toml"));
        for (bad, problem) in [
            ("", "is empty"),
            (".", "names a folder"),
            ("..", "names a folder"),
            ("../x", "is a path, not a file name"),
            ("sub/x", "is a path, not a file name"),
            ("x/", "is a path, not a file name"),
            ("a\\b", "is a path, not a file name"),
            (
                "/etc/passwd",
                "is an absolute path outside the journal's folder",
            ),
            ("/", "is an absolute path outside the journal's folder"),
        ] {
            assert_eq!(entry_name(dir, bad), Err(problem), "{bad:?}");
        }
        let up = dir.join("..").join("x");
        assert!(entry_name(dir, up.to_str().unwrap()).is_err());
        let into_dir_itself = dir.join("sub/..");
        assert!(entry_name(dir, into_dir_itself.to_str().unwrap()).is_err());
    }

    #[test]
    fn a_refused_entry_names_the_journal_the_entry_and_what_was_expected() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let journal = dir.join(JOURNAL_NAME);
        let cases = [
            (
                ("../.sinscal-1-a.tmp", "a"),
                "../.sinscal-1-a.tmp",
                "is a path",
            ),
            (
                ("imu.csv", "a"),
                "imu.csv",
                "is not a sinscal temporary file",
            ),
            (
                (".sinscal-1-a.tmp", JOURNAL_NAME),
                JOURNAL_NAME,
                "the journal",
            ),
            (
                (".sinscal-1-a.tmp", ".sinscal-1-b.tmp"),
                ".sinscal-1-b.tmp",
                "a temporary",
            ),
        ];
        for ((temp, target), entry, problem) in cases {
            let text =
                serde_json::json!({"schema": JOURNAL_SCHEMA, "pid": 1, "files": [[temp, target]]});
            std::fs::write(&journal, text.to_string()).unwrap();
            let e = complete_interrupted_commit(dir).unwrap_err();
            assert!(
                matches!(&e, JournalError::Entry { entry: en, .. } if en == entry),
                "{e:?}"
            );
            let m = e.to_string();
            assert!(
                m.starts_with(&format!("{}: refused", journal.display()))
                    && m.contains(&format!("'{entry}' "))
                    && m.contains(problem)
                    && m.contains(": expected "),
                "{m}"
            );
            assert!(journal.exists(), "a refused journal stays");
        }
        std::fs::create_dir(dir.join("folder")).unwrap();
        let text = serde_json::json!({"schema": JOURNAL_SCHEMA, "pid": 1, "files": [[".sinscal-1-a.tmp", "folder"]]});
        std::fs::write(&journal, text.to_string()).unwrap();
        let m = complete_interrupted_commit(dir).unwrap_err().to_string();
        assert!(m.contains("'folder' is a folder"), "{m}");
    }

    #[test]
    fn a_written_journal_holds_names_the_writer_and_when() {
        let tmp = tempfile::tempdir().unwrap();
        let files = vec![(".sinscal-1-a.tmp".to_string(), "imu.csv".to_string())];
        let path = write_journal(tmp.path(), files.clone()).unwrap();
        assert_eq!(path, tmp.path().join(JOURNAL_NAME));
        let j: Journal = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(j.schema, JOURNAL_SCHEMA);
        assert_eq!(j.pid, std::process::id());
        assert_eq!(j.files, files);
        let written = j.written_unix_s.expect("the time it was written");
        assert!(now_unix_s().abs_diff(written) < 60, "{written}");
        // Not in flight: this process's journal is stale, and finished
        // (its temporary is gone, so only the journal is removed).
        assert_eq!(complete_interrupted_commit(tmp.path()).unwrap(), None);
        assert!(!path.exists());
    }

    #[cfg(unix)]
    #[test]
    fn a_journal_link_is_replaced_not_written_through() {
        let tmp = tempfile::tempdir().unwrap();
        let outside = tmp.path().join("outside.txt");
        std::fs::write(&outside, "kept").unwrap();
        let dir = tmp.path().join("k");
        std::fs::create_dir(&dir).unwrap();
        std::os::unix::fs::symlink(&outside, dir.join(JOURNAL_NAME)).unwrap();
        write_journal(&dir, Vec::new()).unwrap();
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "kept");
        assert!(std::fs::symlink_metadata(dir.join(JOURNAL_NAME))
            .unwrap()
            .is_file());
    }
}
