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
//!   rename a commit journal ([`JOURNAL_NAME`], the names of the temporary
//!   files and their targets) is written in the folder of the targets (in
//!   each, when they lie in several), and removed after the last. A run killed in between leaves the journal and the
//!   remaining complete temporary files; the next sinscal run that writes
//!   into that folder, or reads a log, plan or truth file from it, first
//!   finishes the renames ([`complete_interrupted_commit`]), so what any
//!   later command sees is the whole new set, never a new log beside an
//!   old truth. A journal only renames files of its own folder
//!   (`crate::journal`).
//! - Temporary files of a killed run are removed by the next run writing
//!   into the same folder ([`clean_stale_temporaries`]).
//! - Every error names the path.

use std::path::{Path, PathBuf};

pub use super::atomic::resolve_target;
pub use super::atomic::OutputError;
use super::atomic::{io_error, AtomicFile, Staged};
pub use crate::journal::{
    clean_stale_temporaries, complete_interrupted_commit, settle_input, JournalError,
    JOURNAL_AGE_LIMIT_S, JOURNAL_NAME,
};
use crate::journal::{normalize, write_journal, InFlight, Renames, TEMP_PREFIX, TEMP_SUFFIX};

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

/// Whether a file can be created in `dir` (the current folder when empty):
/// a temporary, named as every temporary of ours, made and removed at once.
fn probe_writable(dir: &Path) -> Result<(), OutputError> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!("{}{}-", TEMP_PREFIX, std::process::id());
    tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)
        .map(drop)
        .map_err(|err| OutputError::NotWritable {
            path: dir.display().to_string(),
            err,
        })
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
        // A missing folder is fine (created later); a file in its place not,
        // nor a folder nothing can be written in.
        if let Some(parent) = target.parent() {
            let missing = missing_folders(parent)?;
            let existing = match missing.last() {
                Some(top) => top.parent().unwrap_or(Path::new("")),
                None => parent,
            };
            probe_writable(existing)?;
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
        let folders = if staged.len() > 1 {
            journal_entries(&staged)?
        } else {
            Vec::new()
        };
        let journal_paths: Vec<PathBuf> =
            folders.iter().map(|(d, _)| d.join(JOURNAL_NAME)).collect();
        let _in_flight = InFlight::new(&journal_paths);
        let mut journals = Vec::new();
        for (dir, files) in folders {
            match write_journal(&dir, files) {
                Ok(j) => journals.push(j),
                Err(e) => {
                    for j in journals {
                        let _ = std::fs::remove_file(j);
                    }
                    return Err(io_error(&dir.join(JOURNAL_NAME), "write", e));
                }
            }
        }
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
                for j in journals {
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
                for j in journals {
                    let _ = std::fs::remove_file(j);
                }
                Err(e)
            }
        }
    }
}

/// The journal entries of `staged` by folder, in commit order: (the
/// folder, its (temporary file, target) names). A temporary file is always
/// in its target's folder ([`AtomicFile::create`]).
fn journal_entries(staged: &[Staged]) -> Result<Vec<(PathBuf, Renames)>, OutputError> {
    let mut folders: Vec<(PathBuf, PathBuf, Renames)> = Vec::new();
    for s in staged {
        let target = s.target();
        let name = |p: &Path| -> Result<String, OutputError> {
            p.file_name()
                .and_then(|n| n.to_str())
                .map(str::to_string)
                .ok_or_else(|| {
                    io_error(
                        target,
                        "record in the commit journal",
                        std::io::Error::new(
                            std::io::ErrorKind::InvalidInput,
                            "a commit journal holds UTF-8 file names: expected a name in UTF-8",
                        ),
                    )
                })
        };
        let entry = (name(s.tmp.path())?, name(target)?);
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let key = normalize(&dir);
        match folders.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, _, files)) => files.push(entry),
            None => folders.push((key, dir, vec![entry])),
        }
    }
    Ok(folders.into_iter().map(|(_, d, f)| (d, f)).collect())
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
