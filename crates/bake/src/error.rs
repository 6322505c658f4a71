//! The bake crate's error type.
//!
//! Messages name the object, grid or file concerned and what was expected, so
//! a user can fix a scene file without reading the baker's source.

use std::path::PathBuf;

/// Everything that can go wrong while baking, tracing or reading grid files.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// An object asks for a grid but has no triangles to bound it.
    #[error("object `{object}`: its mesh is empty, so it has no bounds to place a grid on")]
    EmptyMesh {
        /// The object's name.
        object: String,
    },
    /// A grid's parameters cannot be used.
    #[error("object `{object}`: invalid grid: {message}")]
    InvalidGrid {
        /// The object's name.
        object: String,
        /// What is wrong and what was expected.
        message: String,
    },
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
    /// A grid lacks the data a reconstruction basis needs.
    #[error(
        "grid of object `{object}`: basis `{basis}` needs the SH data of a grid baked with \
         format version 2 or later; this grid has {available} (re-bake it for `{basis}`)"
    )]
    BasisUnavailable {
        /// The grid's object.
        object: String,
        /// The basis asked for.
        basis: &'static str,
        /// The bases it can use, comma-separated.
        available: String,
    },
    /// The bake was cancelled through its cancel flag.
    #[error("the bake was cancelled")]
    Cancelled,
    /// A grid or image file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A grid or image file is not what ivg wrote, or does not match.
    #[error("{}: {message}", path.display())]
    File {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Shard files that do not make one whole bake (a shard is missing).
    #[error("merge: {0}")]
    Merge(String),
}

/// The crate's result type.
pub type Result<T, E = BakeError> = std::result::Result<T, E>;
