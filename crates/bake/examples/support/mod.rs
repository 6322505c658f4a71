//! What the bake crate's scene studies (`bases`, `leaks`) share: the scene
//! with a grid per object when it names none, and the bake settings of a
//! study run.

use std::path::Path;

use ivg_bake::BakeSettings;
use ivg_scene::Scene;

/// `path` loaded; a scene without any grid gets a `res³` 3D grid (margin
/// 0.05) per object.
pub fn scene_with_grids(path: &Path, res: u32) -> Result<Scene, ivg_scene::SceneError> {
    let mut scene = ivg_scene::load(path)?;
    scene.give_grids_if_none(res, 0.05);
    Ok(scene)
}

/// The scene's own bake settings with `paths` paths per vertex and seed 1.
pub fn study_settings(scene: &Scene, paths: u32) -> BakeSettings {
    BakeSettings {
        samples_per_vertex: paths,
        seed: 1,
        ..BakeSettings::from_config(&scene.bake)
    }
}
