//! ivg's scene model and loaders.
//!
//! A [`Scene`] is a list of [`Object`]s (one world-space [`Mesh`] each, with the
//! grid, detail structures and simplification it asks for), the
//! [`Material`]s and [`Texture`]s they index, punctual [`Light`]s with
//! `KHR_lights_punctual` semantics, [`Camera`]s and bake settings. [`load`](fn@load)
//! reads glTF 2.0 (`.gltf`, `.glb`), OBJ/MTL, PLY (`.ply`, `.ply.gz`; ASCII and
//! binary) and TOML scene files that place several of them in a room;
//! [`default_scene`](fn@default_scene) builds the scene ivg opens with no arguments.
//!
//! ```no_run
//! let scene = ivg_scene::load(std::path::Path::new("assets/scenes/example.toml"))?;
//! for object in &scene.objects {
//!     println!("{}: {} triangles", object.name, object.mesh.triangle_count());
//! }
//! # Ok::<(), ivg_scene::SceneError>(())
//! ```

pub mod area_light;
pub mod auto_grids;
pub mod budget;
pub mod camera;
pub mod content_hash;
pub mod default_light;
pub mod default_scene;
pub mod error;
pub mod exr_write;
pub mod first_view;
pub mod light;
pub mod load;
pub mod material;
pub mod mesh;
pub mod scene;
pub mod scene_file;
pub mod shapes;
pub mod simplify;
pub mod summary;
pub mod tour;

pub use area_light::{AreaLight, EmissiveDirect, EmitterPlan, UnknownEmissiveDirect};
pub use camera::Camera;
pub use default_scene::default_scene;
pub use error::{FileError, Result, SceneError};
pub use light::{Light, LightKind};
pub use load::environment::EnvironmentMap;
pub use load::{FileFormat, load_asset};
pub use material::{ColorSpace, Material, NormalMap, NormalMapKind, Texture, TextureId};
pub use mesh::{Aabb, Mesh, MeshGroup};
pub use scene::{
    Asset, BakeConfig, BakePreset, DetailSpec, GridFilter, GridSize, GridSpec, Object, PlaneFacing,
    Scene, SimplifyTarget, SurfacePoints, SurfaceSpec, SurfaceStore, TargetAllocation,
    UnknownGridFilter, UnknownTargetAllocation, file_safe_name,
};

/// Loads any supported file as a scene: a scene file as written, any other
/// file as a scene of one object, given what it does not say: the default
/// light ([`default_light`]), grids placed automatically ([`auto_grids`])
/// and a view from inside ([`first_view`]). Here rather than in [`mod@load`] because
/// scene files themselves load geometry through [`load_asset`].
pub fn load(path: &std::path::Path) -> Result<Scene> {
    match FileFormat::of(path)? {
        FileFormat::SceneFile => scene_file::load(path),
        _ => {
            let mut scene = Scene::from_asset(path, load_asset(path)?)?;
            complete_model(&mut scene);
            Ok(scene)
        }
    }
}

/// What a model file that names no light, grid or camera gets: the
/// default light, grids placed automatically and, where it encloses space,
/// a view from inside (each noted in [`Scene::notes`]).
fn complete_model(scene: &mut Scene) {
    default_light::give_default_light(scene);
    auto_grids::place_scene(scene, &auto_grids::AutoGrids::default());
    first_view::give_inside_view(scene);
}
