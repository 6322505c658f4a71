//! obj loader (being written).

use std::path::Path;

use crate::error::{Result, SceneError};
use crate::scene::Asset;

/// Loads a obj file.
pub fn load(path: &Path) -> Result<Asset> {
    Err(SceneError::invalid(path, "obj loading is not built yet"))
}
