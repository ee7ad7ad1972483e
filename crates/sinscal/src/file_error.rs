//! The error of every input file that is not a log (plan, unit, bench,
//! calibration, truth): which file, and either why it could not be read, why
//! it does not parse, or which field is wrong and what was expected.

use std::path::Path;

/// What is wrong with an input file; `path` names it (or `<built-in>`).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{path}: cannot read: {err}")]
    Io { path: String, err: std::io::Error },
    #[error("{path}: {message}")]
    Syntax { path: String, message: String },
    #[error("{path}: field '{field}': {message}")]
    Field {
        path: String,
        field: String,
        message: String,
    },
}

impl FileError {
    pub fn syntax(path: &str, message: impl Into<String>) -> FileError {
        FileError::Syntax {
            path: path.to_string(),
            message: message.into(),
        }
    }

    pub fn field(path: &str, field: impl Into<String>, message: impl Into<String>) -> FileError {
        FileError::Field {
            path: path.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// The field's name when the error is about one field.
    pub fn field_name(&self) -> Option<&str> {
        match self {
            FileError::Field { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// Reads a whole text file; the error names the path. A set of files whose
/// commit was killed in that folder is finished first
/// ([`crate::journal::settle_input`]; a front end that shows its warning
/// settles the folder itself before).
pub fn read_text(path: &Path) -> Result<String, FileError> {
    let io = |err| FileError::Io {
        path: path.display().to_string(),
        err,
    };
    crate::journal::settle_input(path).map_err(|e| io(e.into()))?;
    std::fs::read_to_string(path).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_names_the_file() {
        let missing = read_text(Path::new("/nonexistent/plan.toml")).unwrap_err();
        assert!(missing
            .to_string()
            .starts_with("/nonexistent/plan.toml: cannot read:"));
        let f = FileError::field("u.toml", "gyro.arw", "expected a positive number");
        assert_eq!(
            f.to_string(),
            "u.toml: field 'gyro.arw': expected a positive number"
        );
        assert_eq!(f.field_name(), Some("gyro.arw"));
        assert_eq!(
            FileError::syntax("c.json", "eof").to_string(),
            "c.json: eof"
        );
    }
}
