//! scene_file (being written).
pub fn load(path: &std::path::Path) -> crate::Result<crate::Scene> {
    Err(crate::SceneError::invalid(
        path,
        "scene files are not built yet",
    ))
}
