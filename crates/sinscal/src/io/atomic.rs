//! Atomic output files: every file sinscal writes appears whole or not at
//! all. Written under a temporary name (`.sinscal-<pid>-<random>.tmp`) in
//! the target's folder, synced, and renamed into place; dropped
//! uncommitted, the temporary file vanishes, so a failed run never leaves
//! a partial file or clobbers a good one.
//!
//! What a target may be (checked by [`AtomicFile::create`], see
//! [`resolve_target`]): absent or a regular file, which is
//! replaced; a symbolic link is followed and the regular file it points to
//! is replaced (the link stays a link); a folder, FIFO, socket or device
//! node is refused, never replaced. Temporary files left by a killed run
//! (their process is gone) are removed by the next file created in that
//! folder. Every error names the path.

use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::journal::{clean_stale_temporaries, named, TEMP_PREFIX, TEMP_SUFFIX};

/// A file written under a temporary name in the target's folder and renamed
/// into place by [`AtomicFile::commit`]; dropped uncommitted, it vanishes, so
/// a failed run never leaves a partial file or clobbers a good one.
pub struct AtomicFile {
    target: PathBuf,
    writer: BufWriter<tempfile::NamedTempFile>,
}

/// A complete, synced temporary file waiting to be renamed onto its
/// target ([`Staged::persist`]); dropped, it vanishes.
pub struct Staged {
    pub(crate) target: PathBuf,
    pub(crate) tmp: tempfile::NamedTempFile,
}

impl Staged {
    /// The file it will replace (symbolic links resolved).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the file into place.
    pub fn persist(self) -> std::io::Result<()> {
        let target = self.target;
        self.tmp
            .persist(&target)
            .map_err(|e| named(&target, "rename the finished file into place", e.error))?;
        Ok(())
    }
}

impl AtomicFile {
    /// Starts a new file for `target` (its folder must exist); refuses a
    /// target that is not a regular file (see the module doc).
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let target = resolve_target(target).map_err(std::io::Error::from)?;
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        clean_stale_temporaries(&dir);
        let mut builder = tempfile::Builder::new();
        let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
        builder.prefix(&prefix).suffix(TEMP_SUFFIX);
        // An ordinary file's mode (0666 less the umask), not the temp file's 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = builder
            .tempfile_in(&dir)
            .map_err(|e| named(&target, "create a temporary file beside it", e))?;
        Ok(AtomicFile {
            target,
            writer: BufWriter::with_capacity(1 << 20, tmp),
        })
    }

    /// The file it will replace (symbolic links resolved).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes and syncs the file, without renaming it.
    pub fn finish(self) -> std::io::Result<Staged> {
        let target = self.target;
        let tmp = self
            .writer
            .into_inner()
            .map_err(|e| named(&target, "write", e.into_error()))?;
        tmp.as_file()
            .sync_all()
            .map_err(|e| named(&target, "write", e))?;
        Ok(Staged { target, tmp })
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(self) -> std::io::Result<()> {
        self.finish()?.persist()
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let target = &self.target;
        self.writer
            .write(buf)
            .map_err(|e| named(target, "write", e))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let target = &self.target;
        self.writer.flush().map_err(|e| named(target, "write", e))
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.writer.seek(pos)
    }
}

/// Writes a whole file atomically.
pub fn write_atomic(target: &Path, content: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(target)?;
    f.write_all(content)?;
    f.commit()
}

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
    #[error("{path}: no file can be created in this folder ({err}): expected a folder the outputs can be written to")]
    NotWritable { path: String, err: std::io::Error },
}

impl From<OutputError> for std::io::Error {
    fn from(e: OutputError) -> Self {
        let kind = match &e {
            OutputError::Io { err, .. } | OutputError::NotWritable { err, .. } => err.kind(),
            _ => std::io::ErrorKind::InvalidInput,
        };
        std::io::Error::new(kind, e.to_string())
    }
}

pub(crate) fn io_error(path: &Path, action: &'static str, err: std::io::Error) -> OutputError {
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
