//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the optics crate. Messages are one line and name the
/// offending key, file or element.
#[derive(Debug, thiserror::Error)]
pub enum OpticsError {
    /// A parameter is out of its physical range, or contradicts another one.
    #[error("{key}: {message}")]
    InvalidParameter {
        /// Dotted config key, e.g. `lens.aperture_mm`.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A measured-transient CSV is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 for the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl OpticsError {
    /// Shorthand for [`OpticsError::InvalidParameter`].
    pub fn invalid(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidParameter {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Result alias.
pub type Result<T, E = OpticsError> = std::result::Result<T, E>;
