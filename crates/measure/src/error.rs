//! The measuring crate's error type: messages name the file or the data
//! concerned and what was expected.

use std::path::{Path, PathBuf};

/// Everything that can go wrong reading, writing or comparing measurements.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// An image file could not be written or read, or is not what ivg
    /// wrote.
    #[error(transparent)]
    File(#[from] ivg_scene::FileError),
    /// Values to measure do not fit together (lengths differ, nothing to
    /// measure on, a zero reference).
    #[error("invalid setting `{setting}`: {message}")]
    InvalidSetting {
        /// What is wrong: `estimates`, `probes` or `reference`.
        setting: &'static str,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Two images compared are not the same size.
    #[error("cannot compare a {reference:?} image with a {test:?} one")]
    SizeMismatch {
        /// Width and height of the reference.
        reference: (u32, u32),
        /// Width and height of the image compared with it.
        test: (u32, u32),
    },
    /// A chart cannot be drawn: what was being drawn and why.
    #[error("{0}")]
    Plot(String),
    /// A PNG image (a chart) could not be written.
    #[error("cannot write {}", path.display())]
    WriteImage {
        /// The file concerned.
        path: PathBuf,
        /// The encoder's or the operating system's reason.
        source: image::ImageError,
    },
}

impl MeasureError {
    /// A [`MeasureError::File`]: `path` is not what ivg wrote.
    pub fn file(path: &Path, message: impl Into<String>) -> MeasureError {
        ivg_scene::FileError::invalid(path, message).into()
    }

    /// A [`MeasureError::File`]: the operating system refused `path`.
    pub fn io(path: &Path, source: std::io::Error) -> MeasureError {
        ivg_scene::FileError::io(path, source).into()
    }
}

/// The crate's result type.
pub type Result<T, E = MeasureError> = std::result::Result<T, E>;
