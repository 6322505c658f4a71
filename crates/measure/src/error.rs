//! The measuring crate's error type: messages name the file or the data
//! concerned and what was expected.

use std::path::{Path, PathBuf};

/// Everything that can go wrong reading, writing or comparing measurements.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// An image file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// An image file is not what ivg wrote, or does not match.
    #[error("{}: {message}", path.display())]
    File {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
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
    /// A [`MeasureError::File`] naming `path`.
    pub fn file(path: &Path, message: impl Into<String>) -> MeasureError {
        MeasureError::File {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = MeasureError> = std::result::Result<T, E>;
