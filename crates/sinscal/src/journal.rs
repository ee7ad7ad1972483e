//! The commit journal of a set of output files, and the temporary files
//! every output is written under: a run killed between the renames of a
//! set leaves the journal, and the next run that reads or writes in that
//! folder finishes the renames ([`complete_interrupted_commit`]), so no
//! reader sees a new log beside an old plan. At the bottom of the flow:
//! every file reader ([`crate::file_error::read_text`], the log readers)
//! settles its input's folder first; the writers are in [`crate::io`].

use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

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

/// The commit journal of a set of files, in the folder of its first target.
pub const JOURNAL_NAME: &str = ".sinscal-commit.json";
const JOURNAL_SCHEMA: &str = "sinscal-commit";

/// Journals of this process's commits between their writing and their
/// removal: a journal with this process's id and not listed is stale.
static JOURNALS_IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A journal's path in one spelling (its folder resolved).
fn journal_key(journal: &Path) -> PathBuf {
    match journal.parent() {
        Some(d) if !d.as_os_str().is_empty() => normalize(d).join(JOURNAL_NAME),
        _ => normalize(Path::new(".")).join(JOURNAL_NAME),
    }
}

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    JOURNALS_IN_FLIGHT.lock().unwrap_or_else(|p| p.into_inner())
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Journal {
    schema: String,
    pid: u32,
    /// (temporary file, target), absolute, in commit order.
    files: Vec<(PathBuf, PathBuf)>,
}

/// The journal of this process's commit of `files` ((temporary file,
/// target), absolute, in commit order), as JSON text.
pub(crate) fn journal_text(files: Vec<(PathBuf, PathBuf)>) -> String {
    let journal = Journal {
        schema: JOURNAL_SCHEMA.to_string(),
        pid: std::process::id(),
        files,
    };
    serde_json::to_string_pretty(&journal).expect("a journal serializes")
}

/// Lists a journaled commit of this process while it runs.
pub(crate) struct InFlight(Option<PathBuf>);

impl InFlight {
    pub(crate) fn new(journal: Option<PathBuf>) -> Self {
        let key = journal.map(|j| journal_key(&j));
        if let Some(k) = &key {
            in_flight().push(k.clone());
        }
        InFlight(key)
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        if let Some(j) = &self.0 {
            let mut list = in_flight();
            if let Some(i) = list.iter().position(|x| x == j) {
                list.swap_remove(i);
            }
        }
    }
}

/// Whether process `pid` may still be running (no process table: only a
/// journal older than a day counts as dead).
fn writer_alive(pid: u32, journal: &Path) -> bool {
    if pid == std::process::id() {
        let key = journal_key(journal);
        return in_flight().contains(&key);
    }
    if Path::new("/proc/self").exists() {
        return Path::new("/proc").join(pid.to_string()).exists();
    }
    std::fs::metadata(journal)
        .ok()
        .and_then(|m| m.modified().ok())
        .and_then(|m| m.elapsed().ok())
        .is_none_or(|age| age.as_secs() <= 86_400)
}

/// Finishes a commit of a set that was killed between its renames (see the
/// module doc): renames the temporary files still there onto their targets
/// and removes the journal. Nothing to do without a journal, or while its
/// writer still runs. Errors name the journal.
pub fn complete_interrupted_commit(dir: &Path) -> std::io::Result<()> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let path = dir.join(JOURNAL_NAME);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(named(&path, "read the commit journal", e)),
    };
    let journal: Journal = serde_json::from_str(&text)
        .ok()
        .filter(|j: &Journal| j.schema == JOURNAL_SCHEMA)
        .ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "{}: not a sinscal commit journal: expected the list of files of an interrupted commit",
                    path.display()
                ),
            )
        })?;
    if writer_alive(journal.pid, &path) {
        return Ok(());
    }
    for (temp, target) in &journal.files {
        if temp.exists() {
            std::fs::rename(temp, target).map_err(|e| {
                named(
                    &path,
                    &format!("complete the interrupted commit of {}", target.display()),
                    e,
                )
            })?;
        }
    }
    std::fs::remove_file(&path).map_err(|e| named(&path, "remove the commit journal", e))
}

/// For readers of a set's files: completes an interrupted commit in the
/// folder of `input` first ([`complete_interrupted_commit`]); `-`
/// (standard input) has none.
pub fn settle_input(input: &Path) -> std::io::Result<()> {
    if input.as_os_str() == "-" {
        return Ok(());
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
