//! The one error type of this crate.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while writing a result file.
///
/// Every variant names the file that was being written, so a message such as
/// `results/run3/stress.csv: length mismatch ...` is enough to locate the
/// problem without any further context.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// An operating-system error while creating, writing, syncing or renaming.
    #[error("{}: I/O error: {source}", path.display())]
    Io {
        /// The target file (not the temporary file) that was being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Two inputs that must have the same length do not.
    #[error("{}: length mismatch for {what}: expected {expected}, got {got}", path.display())]
    LengthMismatch {
        /// The file that was being written.
        path: PathBuf,
        /// Which input had the wrong length (e.g. `"field 'stress'"`).
        what: String,
        /// The length it should have had.
        expected: usize,
        /// The length it had.
        got: usize,
    },
    /// An input that is not valid for this kind of file (empty name, bad bin width, ...).
    #[error("{}: invalid input: {reason}", path.display())]
    InvalidInput {
        /// The file that was being written.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// The plotting library failed while drawing.
    #[error("{}: plotting failed: {message}", path.display())]
    Plot {
        /// The file that was being written.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The PNG encoder failed.
    #[error("{}: PNG encoding failed: {message}", path.display())]
    Png {
        /// The file that was being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

impl ReportError {
    /// The file this error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReportError::Io { path, .. }
            | ReportError::LengthMismatch { path, .. }
            | ReportError::InvalidInput { path, .. }
            | ReportError::Plot { path, .. }
            | ReportError::Png { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn invalid(path: &Path, reason: impl Into<String>) -> Self {
        ReportError::InvalidInput {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn mismatch(
        path: &Path,
        what: impl Into<String>,
        expected: usize,
        got: usize,
    ) -> Self {
        ReportError::LengthMismatch {
            path: path.to_path_buf(),
            what: what.into(),
            expected,
            got,
        }
    }
}
