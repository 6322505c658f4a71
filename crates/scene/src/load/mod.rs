//! Geometry files: format detection and dispatch to one module per format.
//! (Scene files, which place these, are [`crate::scene_file`]; [`crate::load()`]
//! opens either.)
//!
//! Every loader is bounded in memory by what the file really holds: counts
//! in headers are checked against the bytes present before anything is
//! allocated from them, so a header claiming billions of vertices is an error,
//! not an allocation. Declared sizes are also checked against the memory
//! budget of [`crate::budget`], and only regular files are read.

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::scene::Asset;

pub mod environment;
pub mod gltf;
pub mod obj;
pub mod openexr;
pub mod ply;
pub mod radiance;
pub mod texture;

/// The file formats ivg reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// glTF 2.0, JSON (`.gltf`) or binary (`.glb`).
    Gltf,
    /// Wavefront OBJ with MTL materials.
    Obj,
    /// Stanford PLY, optionally gzip-compressed (`.ply.gz`).
    Ply,
    /// An ivg TOML scene file.
    SceneFile,
}

impl FileFormat {
    /// The format named by `path`'s extension (case-insensitive).
    pub fn of(path: &Path) -> Result<FileFormat> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let format = if name.ends_with(".gltf") || name.ends_with(".glb") {
            FileFormat::Gltf
        } else if name.ends_with(".obj") {
            FileFormat::Obj
        } else if name.ends_with(".ply") || name.ends_with(".ply.gz") {
            FileFormat::Ply
        } else if name.ends_with(".toml") {
            FileFormat::SceneFile
        } else {
            return Err(SceneError::UnsupportedFormat {
                path: path.to_path_buf(),
            });
        };
        Ok(format)
    }
}

/// Loads a geometry file (not a scene file) as an [`Asset`].
pub fn load_asset(path: &Path) -> Result<Asset> {
    std::fs::metadata(path).map_err(|e| SceneError::io(path, e))?;
    match FileFormat::of(path)? {
        FileFormat::Gltf => gltf::load(path),
        FileFormat::Obj => obj::load(path),
        FileFormat::Ply => ply::load(path),
        FileFormat::SceneFile => Err(SceneError::invalid(
            path,
            "a scene file cannot be placed inside another scene file",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            FileFormat::of(Path::new("a/B.PLY.GZ")).unwrap(),
            FileFormat::Ply
        );
        assert_eq!(
            FileFormat::of(Path::new("x.glb")).unwrap(),
            FileFormat::Gltf
        );
        let e = FileFormat::of(Path::new("notes.txt"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("notes.txt") && e.contains("unsupported"), "{e}");
    }

    #[test]
    fn missing_file_names_the_path() {
        let e = load_asset(Path::new("/nonexistent/statue.ply"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/statue.ply") && e.contains("cannot read"),
            "{e}"
        );
    }
}
