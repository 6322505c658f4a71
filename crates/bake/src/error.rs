//! The bake crate's error type.
//!
//! Messages name the object, grid or file concerned and what was expected, so
//! a user can fix a scene file without reading the baker's source.

use std::path::PathBuf;

/// Everything that can go wrong while baking, tracing or reading grid files.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// A grid cannot be placed, read, written or evaluated
    /// ([`ivg_grid::GridError`]: its message, unchanged).
    #[error(transparent)]
    Grid(#[from] ivg_grid::GridError),
    /// A bake or reference setting is out of range.
    #[error("invalid setting `{setting}`: {message}")]
    InvalidSetting {
        /// The setting's name.
        setting: &'static str,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The scene's geometry cannot be traced.
    #[error("scene geometry: {0}")]
    Geometry(String),
    /// The bake was cancelled through its cancel flag.
    #[error("the bake was cancelled")]
    Cancelled,
    /// A shard, checkpoint or image file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A shard, checkpoint or image file is not what ivg wrote, or does not match.
    #[error("{}: {message}", path.display())]
    File {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A round given to a combination ([`crate::combine::Accumulator`])
    /// does not match its vertices.
    #[error("a round returned {samples} samples and {paths} path counts for {vertices} vertices")]
    RoundSize {
        /// Samples returned.
        samples: usize,
        /// Path counts returned.
        paths: usize,
        /// Vertices of the grids.
        vertices: usize,
    },
    /// Shard files that do not make one whole bake (a shard is missing).
    #[error("merge: {0}")]
    Merge(String),
}

/// The crate's result type.
pub type Result<T, E = BakeError> = std::result::Result<T, E>;
