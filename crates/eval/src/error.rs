//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while generating scenes or evaluating depth maps.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Reading or writing a file failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A region file (`*.eval.json`) is malformed or does not fit the image.
    #[error("{}: {element}: {message}", path.display())]
    Regions {
        /// The region file.
        path: PathBuf,
        /// The offending element, e.g. `rois[2].box`.
        element: String,
        /// What is wrong with it.
        message: String,
    },
    /// Two depth maps (or a map and a region file) disagree in size.
    #[error("size mismatch: {what} is {got_w}x{got_h}, expected {want_w}x{want_h}")]
    SizeMismatch {
        /// Which input is the wrong size.
        what: String,
        /// Its width (px).
        got_w: usize,
        /// Its height (px).
        got_h: usize,
        /// Expected width (px).
        want_w: usize,
        /// Expected height (px).
        want_h: usize,
    },
    /// A depth map's data length is not width × height.
    #[error("{what}: {len} values for a {width}x{height} map")]
    BadMap {
        /// Which map.
        what: String,
        /// Number of values given.
        len: usize,
        /// Width (px).
        width: usize,
        /// Height (px).
        height: usize,
    },
    /// A region holds no pixel where both the estimate and the ground truth are valid.
    #[error("{region}: no valid pixel (finite estimate and finite ground truth > 0)")]
    NoValidPixels {
        /// The region (or "whole map").
        region: String,
    },
    /// A run specification cannot be realised (e.g. a binning that does not divide the sensor).
    #[error("{0}")]
    Spec(String),
    /// Rendering a stack failed.
    #[error(transparent)]
    Render(#[from] lcdepth_render::RenderError),
    /// Reading or writing a file through the I/O crate failed (a stack, its ground truth, a
    /// manifest, a scene file).
    #[error(transparent)]
    StackIo(#[from] lcdepth_io::IoError),
    /// Solving a stack failed.
    #[error(transparent)]
    Dff(#[from] lcdepth_dff::DffError),
}

impl EvalError {
    pub(crate) fn io(path: &std::path::Path, message: impl std::fmt::Display) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// Result with [`EvalError`].
pub type Result<T> = std::result::Result<T, EvalError>;
