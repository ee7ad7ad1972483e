//! How a failed run ends: the message on stderr, the log's detail when it
//! has one, and the exit code (1 an error, 3 a failed self-check under
//! `--strict`; 2, a usage error, is clap's).

use std::process::ExitCode;

/// A calibration whose self-check failed under `--strict` (its innovation
/// test, or one pass outside the one-pass envelope): exit code 3.
#[derive(Debug)]
pub struct SelfCheckFailed(pub String);

impl std::fmt::Display for SelfCheckFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (--strict: no calibration written)", self.0)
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
