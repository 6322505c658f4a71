//! The scene crate's error type.
//!
//! Every message names the file, the element of that file that was wrong
//! (a vertex, a face, a material, a TOML key) and what was expected, so that a
//! user holding a 2 GB scan knows where to look without a debugger.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while loading or building a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or one it references) could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file that failed.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file's extension is not one ivg reads.
    #[error(
        "{}: unsupported file type (expected .gltf, .glb, .obj, .ply, .ply.gz or a .toml scene file)",
        path.display()
    )]
    UnsupportedFormat {
        /// The file that was given.
        path: PathBuf,
    },
    /// The file's content is malformed: `element` says where, `message` what.
    #[error("{}: {element}: {message}", path.display())]
    Parse {
        /// The file that is malformed.
        path: PathBuf,
        /// Where in the file: "header line 3", "vertex 1204", "face 7", "key `object[2].grid`".
        element: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The scene is well formed but cannot be used as asked (e.g. an empty mesh).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file, or `<default scene>` / `<generated>` for scenes built in code.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A file another crate of ivg reads or writes (grid files and folders,
/// shards, checkpoints, linear images) that could not be opened, read or
/// written, or is not what ivg wrote: the path and the reason, so each
/// crate's error carries its file failures the same way.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused to read or write it.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Its content is not what ivg wrote, or does not match.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file or folder concerned.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl FileError {
    /// A [`FileError::Io`] naming `path`.
    pub fn io(path: &Path, source: std::io::Error) -> FileError {
        FileError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A [`FileError::Invalid`] naming `path`.
    pub fn invalid(path: &Path, message: impl Into<String>) -> FileError {
        FileError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

impl SceneError {
    /// A [`SceneError::Parse`] for `path`.
    pub fn parse(path: &Path, element: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError::Parse {
            path: path.to_path_buf(),
            element: element.into(),
            message: message.into(),
        }
    }

    /// A [`SceneError::Invalid`] for `path`.
    pub fn invalid(path: &Path, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// A [`SceneError::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SceneError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
