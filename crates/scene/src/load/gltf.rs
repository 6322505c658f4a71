//! gltf loader (being written).

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::scene::Asset;

/// Loads a gltf file.
pub fn load(path: &Path) -> Result<Asset> {
    Err(SceneError::invalid(path, "gltf loading is not built yet"))
}
