//! ply loader (being written).

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::scene::Asset;

/// Loads a ply file.
pub fn load(path: &Path) -> Result<Asset> {
    Err(SceneError::invalid(path, "ply loading is not built yet"))
}
