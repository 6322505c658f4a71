//! The grid crate's error type.
//!
//! Messages name the object, grid or file concerned and what was expected, so
//! a user can fix a scene file or find a damaged grid file without reading
//! the source.

/// Everything that can go wrong placing, reading, writing or evaluating grids.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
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
    /// A grid file or folder could not be written or read, or is not what
    /// ivg wrote.
    #[error(transparent)]
    File(#[from] ivg_scene::FileError),
}

impl GridError {
    /// A [`GridError::File`]: `path` is not what ivg wrote.
    pub fn file(path: &std::path::Path, message: impl Into<String>) -> GridError {
        ivg_scene::FileError::invalid(path, message).into()
    }

    /// A [`GridError::File`]: the operating system refused `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> GridError {
        ivg_scene::FileError::io(path, source).into()
    }
}

/// The crate's result type.
pub type Result<T, E = GridError> = std::result::Result<T, E>;
