//! Every output of every command goes through here: the checks that keep an
//! output from destroying anything, the output folders, and the commit of
//! a set of files as one unit.
//!
//! - A target is absent or a regular file; a symbolic link is written
//!   through (the regular file it points to is replaced, the link stays);
//!   a folder, FIFO, socket or device node is refused ([`resolve_target`]).
//! - An output may not be any input of the command: compared after
//!   resolving `.`, `..` and symbolic links, and by file identity (device
//!   and inode), so a hard link to an input is caught too ([`Outputs`]).
//! - Missing output folders are created, and removed again when the
//!   command fails before committing (no empty folder is left behind).
//! - [`Outputs::commit`] renames a set of complete, synced files into place
//!   one after the other; a failed rename puts back the files already
//!   replaced, so the folder holds the earlier complete set, never a mix.
//!   A set of several files is crash-consistent too: before the first
//!   rename a commit journal ([`JOURNAL_NAME`], the list of temporary files
//!   and their targets) is written beside the first target, and removed
//!   after the last. A run killed in between leaves the journal and the
//!   remaining complete temporary files; the next sinscal run that writes
//!   into that folder, or reads a log, plan or truth file from it, first
//!   finishes the renames ([`complete_interrupted_commit`]), so what any
//!   later command sees is the whole new set, never a new log beside an
//!   old truth.
//! - Temporary files of a killed run are removed by the next run writing
//!   into the same folder ([`clean_stale_temporaries`]).
//! - Every error names the path.

use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

use super::atomic::{named, AtomicFile, Staged, TEMP_PREFIX, TEMP_SUFFIX};

/// What is wrong with an output; every variant names the path.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: cannot {action}: {err}")]
    Io {
        path: String,
        action: &'static str,
        err: std::io::Error,
    },
    #[error("{path}: is {kind}, which an output never replaces (outputs are regular files): expected the path of a file")]
    NotRegular { path: String, kind: &'static str },
    #[error("{path}: is a symbolic link to {target}, which does not exist: expected a link to a regular file, or a plain path")]
    Dangling { path: String, target: String },
    #[error("{path}: is the input {what} itself ({input}): an output never replaces an input; expected a new file name")]
    IsInput {
        path: String,
        what: &'static str,
        input: String,
    },
    #[error("{path}: exists and is not a folder: expected a folder for the outputs")]
    NotAFolder { path: String },
}

impl From<OutputError> for std::io::Error {
    fn from(e: OutputError) -> Self {
        let kind = match &e {
            OutputError::Io { err, .. } => err.kind(),
            _ => std::io::ErrorKind::InvalidInput,
        };
        std::io::Error::new(kind, e.to_string())
    }
}

/// The folders of `dir` and its parents that do not exist, innermost first;
/// an error if one of them is not a folder.
fn missing_folders(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let mut missing = Vec::new();
    let mut d = Some(dir);
    while let Some(p) = d.filter(|p| !p.as_os_str().is_empty()) {
        match std::fs::metadata(p) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(OutputError::NotAFolder {
                    path: p.display().to_string(),
                })
            }
            Err(_) => missing.push(p.to_path_buf()),
        }
        d = p.parent();
    }
    Ok(missing)
}

fn io_error(path: &Path, action: &'static str, err: std::io::Error) -> OutputError {
    OutputError::Io {
        path: path.display().to_string(),
        action,
        err,
    }
}

fn kind_of(ft: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// The file an output to `path` replaces: `path` itself when it is absent
/// or a regular file, the regular file a symbolic link points to; an error
/// for anything else.
pub fn resolve_target(path: &Path) -> Result<PathBuf, OutputError> {
    let name = path.display().to_string();
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if path.as_os_str().is_empty() || path.file_name().is_none() {
                return Err(OutputError::NotRegular {
                    path: name,
                    kind: "a folder",
                });
            }
            Ok(path.to_path_buf())
        }
        Err(e) => Err(io_error(path, "inspect", e)),
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(real) => {
                let m = std::fs::metadata(&real).map_err(|e| io_error(&real, "inspect", e))?;
                if m.is_file() {
                    Ok(real)
                } else {
                    Err(OutputError::NotRegular {
                        path: format!("{name} (a link to {})", real.display()),
                        kind: kind_of(&m.file_type()),
                    })
                }
            }
            Err(_) => Err(OutputError::Dangling {
                path: name,
                target: std::fs::read_link(path)
                    .map(|t| t.display().to_string())
                    .unwrap_or_default(),
            }),
        },
        Ok(m) if m.is_file() => Ok(path.to_path_buf()),
        Ok(m) => Err(OutputError::NotRegular {
            path: name,
            kind: kind_of(&m.file_type()),
        }),
    }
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
fn normalize(path: &Path) -> PathBuf {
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

#[cfg(unix)]
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(_path: &Path) -> Option<(u64, u64)> {
    None
}

struct Input {
    what: &'static str,
    shown: String,
    real: PathBuf,
    id: Option<(u64, u64)>,
}

/// The outputs of one command: checked against its inputs, their folders
/// created on demand, committed together (see the module doc). Dropped
/// without [`Outputs::commit`], it removes its staged files and the
/// folders it created, when empty.
pub struct Outputs {
    inputs: Vec<Input>,
    created: Vec<PathBuf>,
    staged: Vec<Staged>,
}

impl Outputs {
    /// Outputs of a command that reads `inputs`, each with what it is
    /// (`"log"`, `"plan"`, …; `-`, standard input, is no file and is
    /// skipped).
    pub fn new(inputs: &[(&Path, &'static str)]) -> Self {
        let inputs = inputs
            .iter()
            .filter(|(p, _)| p.as_os_str() != "-")
            .map(|&(p, what)| Input {
                what,
                shown: p.display().to_string(),
                real: normalize(p),
                id: identity(p),
            })
            .collect();
        Outputs {
            inputs,
            created: Vec::new(),
            staged: Vec::new(),
        }
    }

    /// Creates `dir` and its missing parents (remembered, to be removed on
    /// failure).
    pub fn folder(&mut self, dir: &Path) -> Result<(), OutputError> {
        if dir.as_os_str().is_empty() {
            return Ok(());
        }
        for p in missing_folders(dir)?.into_iter().rev() {
            match std::fs::create_dir(&p) {
                Ok(()) => self.created.push(p),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && p.is_dir() => {}
                Err(e) => return Err(io_error(&p, "create the folder", e)),
            }
        }
        Ok(())
    }

    /// Checks an output file: its folder is created, it is not an input,
    /// and it is a file that may be replaced. Returns the file that will be
    /// written (symbolic links resolved).
    pub fn check(&mut self, target: &Path) -> Result<PathBuf, OutputError> {
        if let Some(parent) = target.parent() {
            self.folder(parent)?;
        }
        self.check_planned(target)
    }

    /// The checks of [`Outputs::check`] without creating anything: for a
    /// command that refuses a bad output before its long work.
    pub fn check_planned(&self, target: &Path) -> Result<PathBuf, OutputError> {
        // A missing folder is fine (created later); a file in its place not.
        if let Some(parent) = target.parent() {
            missing_folders(parent)?;
        }
        let real = resolve_target(target)?;
        let norm = normalize(&real);
        let id = identity(&real);
        for i in &self.inputs {
            if i.real == norm || (id.is_some() && i.id == id) {
                return Err(OutputError::IsInput {
                    path: target.display().to_string(),
                    what: i.what,
                    input: i.shown.clone(),
                });
            }
        }
        Ok(real)
    }

    /// Checks `target` and starts its atomic file.
    pub fn create(&mut self, target: &Path) -> Result<AtomicFile, OutputError> {
        let real = self.check(target)?;
        AtomicFile::create(&real).map_err(|err| OutputError::Io {
            path: target.display().to_string(),
            action: "create",
            err,
        })
    }

    /// Adds a finished file to the set committed by [`Outputs::commit`].
    pub fn stage(&mut self, file: Staged) {
        self.staged.push(file);
    }

    /// Writes a whole file into the set.
    pub fn add(&mut self, target: &Path, content: &[u8]) -> Result<(), OutputError> {
        use std::io::Write;
        let mut f = self.create(target)?;
        let name = target.display().to_string();
        let io = |err| OutputError::Io {
            path: name.clone(),
            action: "write",
            err,
        };
        f.write_all(content).map_err(io)?;
        let staged = f.finish().map_err(io)?;
        self.stage(staged);
        Ok(())
    }

    /// Renames every staged file into place. When a rename fails, the files
    /// already replaced are put back (from hard-linked copies made first)
    /// and the new ones removed. Several files are journaled (module doc).
    pub fn commit(self) -> Result<(), OutputError> {
        self.commit_stopping_after(usize::MAX)
    }

    /// [`Outputs::commit`] that stops, as a kill would, after `renames`
    /// renames: journal and remaining temporary files stay. For the tests
    /// of the recovery.
    #[doc(hidden)]
    pub fn commit_stopping_after(mut self, renames: usize) -> Result<(), OutputError> {
        let staged = std::mem::take(&mut self.staged);
        let journal_path = staged.first().filter(|_| staged.len() > 1).map(|s| {
            s.target()
                .parent()
                .unwrap_or(Path::new("."))
                .join(JOURNAL_NAME)
        });
        let _in_flight = InFlight::new(journal_path.clone());
        let journal = match &journal_path {
            Some(p) => Some(self.write_journal(&staged, p)?),
            None => None,
        };
        let mut backups: Vec<(PathBuf, Option<PathBuf>)> = Vec::new();
        let mut result = Ok(());
        for (i, s) in staged.into_iter().enumerate() {
            if i >= renames {
                // Killed: nothing is cleaned up.
                std::mem::forget(s);
                continue;
            }
            let target = s.target().to_path_buf();
            let backup = if target.exists() {
                let b = backup_name(&target);
                std::fs::hard_link(&target, &b).ok().map(|_| b)
            } else {
                None
            };
            match s.persist() {
                Ok(()) => backups.push((target, backup)),
                Err(e) => {
                    if let Some(b) = backup {
                        let _ = std::fs::remove_file(b);
                    }
                    result = Err(io_error(&target, "commit", e));
                    break;
                }
            }
        }
        if renames < usize::MAX {
            self.created.clear();
            return result;
        }
        match result {
            Ok(()) => {
                for b in backups.into_iter().filter_map(|(_, b)| b) {
                    let _ = std::fs::remove_file(b);
                }
                self.created.clear();
                if let Some(j) = journal {
                    std::fs::remove_file(&j).map_err(|e| io_error(&j, "remove", e))?;
                }
                Ok(())
            }
            Err(e) => {
                for (target, b) in backups.into_iter().rev() {
                    match b {
                        Some(b) => {
                            let _ = std::fs::rename(&b, &target);
                        }
                        None => {
                            let _ = std::fs::remove_file(&target);
                        }
                    }
                }
                if let Some(j) = journal {
                    let _ = std::fs::remove_file(j);
                }
                Err(e)
            }
        }
    }

    /// Writes the journal of `staged` (atomically, synced) beside the
    /// first target; returns its path.
    fn write_journal(&self, staged: &[Staged], path: &Path) -> Result<PathBuf, OutputError> {
        let absolute = |p: &Path| -> PathBuf {
            match (p.parent(), p.file_name()) {
                (Some(d), Some(n)) => normalize(if d.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    d
                })
                .join(n),
                _ => normalize(p),
            }
        };
        let files = staged
            .iter()
            .map(|s| (absolute(s.tmp.path()), absolute(s.target())))
            .collect();
        let journal = Journal {
            schema: JOURNAL_SCHEMA.to_string(),
            pid: std::process::id(),
            files,
        };
        let path = path.to_path_buf();
        let text = serde_json::to_string_pretty(&journal).expect("a journal serializes");
        let io = |err| io_error(&path, "write the commit journal", err);
        let mut f = AtomicFile::create(&path).map_err(io)?;
        std::io::Write::write_all(&mut f, text.as_bytes()).map_err(io)?;
        f.commit().map_err(io)?;
        Ok(path)
    }
}

/// Lists a journaled commit of this process while it runs.
struct InFlight(Option<PathBuf>);

impl InFlight {
    fn new(journal: Option<PathBuf>) -> Self {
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

fn backup_name(target: &Path) -> PathBuf {
    let dir = target.parent().unwrap_or(Path::new("."));
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    dir.join(format!(
        "{TEMP_PREFIX}{}-bak{stamp}{TEMP_SUFFIX}",
        std::process::id()
    ))
}

impl Drop for Outputs {
    fn drop(&mut self) {
        self.staged.clear();
        for d in self.created.drain(..).rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// For commands that write a fixed set of files into `dir` themselves:
/// creates `dir`, checks each of `files` (names inside `dir`) against the
/// `inputs` and the target rules. Failures name the path.
pub fn prepare(
    dir: &Path,
    files: &[&str],
    inputs: &[(&Path, &'static str)],
) -> Result<(), OutputError> {
    let mut o = Outputs::new(inputs);
    o.folder(dir)?;
    for f in files {
        o.check(&dir.join(f))?;
    }
    // The folder stays: the command writes into it next.
    o.created.clear();
    Ok(())
}
