//! How a failed run ends: the message on stderr, the log's detail when it
//! has one, and the exit code (1 an error, 3 a failed self-check; 2, a
//! usage error, is clap's).

use std::process::ExitCode;

/// A calibration whose self-check failed (its innovation test, or one pass
/// outside the one-pass envelope): exit code 3, whether its file was
/// written with the failure recorded or, under `--strict`, not at all.
#[derive(Debug)]
pub struct SelfCheckFailed(pub String);

impl SelfCheckFailed {
    /// `--strict`: nothing written.
    pub fn refused(failed: &[String]) -> Self {
        SelfCheckFailed(format!(
            "{} (--strict: no calibration written)",
            failed.join("; ")
        ))
    }

    /// The file is written, the failure recorded in it.
    pub fn recorded(failed: &[String], path: &std::path::Path) -> Self {
        SelfCheckFailed(format!(
            "the calibration failed its self-check ({} check{}; written to {} with the failure recorded under \"self_check\"): exit code 3; --accept-failed-checks exits 0, --strict writes no file",
            failed.len(),
            if failed.len() == 1 { "" } else { "s" },
            path.display()
        ))
    }
}

impl std::fmt::Display for SelfCheckFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SelfCheckFailed {}

/// An error with a line of detail printed below it (e.g. where in the log
/// a navigation gap is).
#[derive(Debug)]
pub struct Explained {
    pub error: anyhow::Error,
    pub detail: String,
}

impl std::fmt::Display for Explained {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The whole chain here: this error is printed as its inner one.
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for Explained {}

/// Prints `e` and returns the exit code it calls for.
pub fn fail(e: &anyhow::Error) -> ExitCode {
    eprintln!("error: {e:#}");
    let inner = match e.downcast_ref::<Explained>() {
        Some(x) => {
            eprintln!("  {}", x.detail);
            &x.error
        }
        None => e,
    };
    if inner.downcast_ref::<SelfCheckFailed>().is_some() {
        return ExitCode::from(3);
    }
    ExitCode::from(1)
}
