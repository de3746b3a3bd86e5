//! Why learning failed, by kind: a setting out of range, training data that cannot teach, a
//! checkpoint that cannot be written or read, a recorded input file, the backend itself.

/// A learning error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnError {
    /// A setting (network size, steps, lookahead, ...) is out of range.
    #[error("{0}")]
    Config(String),
    /// The training data cannot be used (no rows, wrong shapes, NaN).
    #[error("{0}")]
    Data(String),
    /// A checkpoint could not be written or read.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A recorded input file (e.g. pixel-position pairs) could not be used.
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        /// The file.
        path: String,
        /// The line (from 1), where one is to blame.
        line: Option<usize>,
        /// What went wrong.
        message: String,
    },
    /// Training stopped at its deadline.
    #[error("training stopped after {done} of {steps} steps: the time allowed for it ran out")]
    OutOfTime {
        /// Steps done.
        done: usize,
        /// Steps asked for.
        steps: usize,
    },
    /// The tensor backend failed.
    #[error("the learning backend failed: {0}")]
    Backend(String),
}

impl LearnError {
    /// A checkpoint error for `path`.
    pub fn checkpoint(path: &std::path::Path, message: impl std::fmt::Display) -> Self {
        Self::Checkpoint { path: path.display().to_string(), message: message.to_string() }
    }
}

// Plugins' learned models report errors as text across the WIT boundary.
impl From<LearnError> for String {
    fn from(e: LearnError) -> Self {
        e.to_string()
    }
}
