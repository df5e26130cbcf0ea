//! Errors of offline evaluation: every one names the file, and the line where there is one.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {reason}")]
    Parse {
        path: PathBuf,
        line: u64,
        reason: String,
    },
    #[error("{path}: header must be {expected}, found {found:?}")]
    Header {
        path: PathBuf,
        expected: &'static str,
        found: String,
    },
    #[error("{path}: line {line}: goal id {id:?} is not in the goal file (known: {known})")]
    UnknownGoal {
        path: PathBuf,
        line: u64,
        id: String,
        known: String,
    },
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error("dimension mismatch: {what}")]
    Dimension { what: String },
    #[error("unknown scenario {0:?} (expected one of two-bins, collinear, unintended-right)")]
    UnknownScenario(String),
    #[error("{0}")]
    Config(#[from] crate::intent::IntentError),
    #[error("{0}")]
    Model(#[from] crate::behavior::BehaviorError),
    #[error("{0}")]
    Other(String),
}
