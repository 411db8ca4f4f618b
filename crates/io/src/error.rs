//! The error types of this crate.

use std::path::{Path, PathBuf};

/// An I/O or format failure, naming the file: `scenes/x.png: cannot decode: …`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct IoError {
    /// The file or folder.
    pub path: PathBuf,
    /// What went wrong (one line).
    pub message: String,
}

impl IoError {
    /// Builds an error for `path`.
    pub fn new(path: &Path, message: impl std::fmt::Display) -> Self {
        Self {
            path: path.to_owned(),
            message: message.to_string(),
        }
    }
}

/// A failure to encode or decode bytes in memory (no file involved yet): the caller names the
/// file or element when it reports it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct FormatError(pub String);

impl FormatError {
    /// Builds an error from any message.
    pub fn new(message: impl std::fmt::Display) -> Self {
        Self(message.to_string())
    }

    /// The error for the file at `path`.
    pub fn at(self, path: &Path) -> IoError {
        IoError::new(path, self.0)
    }
}
