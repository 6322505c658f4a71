//! Irradiance-vector grids baked by a CPU path tracer (Pacanowski et al.,
//! VAST 2008), their OpenEXR files, and path-traced reference images.
//!
//! For each grid vertex `p` and each axis direction `δ ∈ {±x, ±y, ±z}` the
//! bake estimates the hemisphere irradiance vector per colour channel
//!
//! ```text
//! I_δ,c(p) = ∫_{ω·δ > 0} L_c(p, ω) ω dω        (54 floats per vertex)
//! ```
//!
//! from one set of uniform sphere samples (docs/architecture.md, "The light model").
//! Only what the renderer does not draw itself is baked: punctual lights'
//! direct light at the vertex is left out (it reaches the grid after one or
//! more bounces), emissive surfaces and the environment are baked in full.
//! Vertices that see mostly back faces (inside objects, behind walls) are
//! tagged invalid and filled from their valid neighbours.
//!
//! Modules, one per feature: [`trace`] (obvhs CWBVH, watertight
//! intersection, robust offsets), [`sampling`], [`path`] (the path tracer),
//! [`grid`] (layouts and vertex data), [`grid_folder`] (a bake's folder of grid files), [`basis`] (reconstruction bases), [`fill`] (invalid vertices),
//! [`interpolation`] (geometry-aware lookups), [`relocation`] (virtual offsets),
//! [`bake`](mod@bake) (settings, parallel deterministic baking, report),
//! [`shard`] (bakes split over machines: shard files and their merge),
//! [`checkpoint`] (resumable bakes),
//! [`exr_file`] (grid and image files), [`reference`](mod@reference) (reference images),
//! [`bench`](mod@bench) and [`stages`] (the baker against its BVH, where its time goes)
//! and [`accuracy`] (probe points, two-half references and the noise-free
//! error estimator).
//!
//! ```
//! use glam::Vec3;
//! use ivg_bake::{BakeSettings, Precision, bake, read_grid_folder, write_grid_folder};
//! use ivg_scene::{GridSpec, Object, Scene, shapes::quad};
//!
//! // A floor under a uniform sky, with a small 3D grid above it.
//! let floor = Object::new(quad("floor", 2.0, 2.0))
//!     .with_grid(GridSpec::Volume { resolution: [3, 2, 3], margin: 0.5 });
//! let scene = Scene { objects: vec![floor], materials: vec![Default::default()], ..Scene::default() };
//! let settings = BakeSettings { samples_per_vertex: 64, environment: Vec3::ONE, ..BakeSettings::preview() };
//! let baked = bake(&scene, &settings)?;
//! println!("{}: {:.0} rays/s", baked.report.effects, baked.report.rays_per_second);
//! let dir = std::env::temp_dir().join("ivg-doc-floor");
//! write_grid_folder(&dir, &baked.grids, Precision::F32, scene.origin)?;
//! assert_eq!(read_grid_folder(&dir, scene.origin)?, baked.grids);
//! # Ok::<(), ivg_bake::BakeError>(())
//! ```

pub mod accuracy;
pub mod adaptive;
pub mod bake;
mod baker;
pub mod budget;
pub mod distributed;
pub mod effects;
pub mod error;
pub mod path;
pub mod profile;
pub mod reference;
mod report;
pub mod sampling;
mod settings;
pub mod trace;
mod vertex;

pub use bake::{
    Assembly, Bake, assemble_grids, bake, bake_vertices, bake_with_progress, finish_bake,
    grid_layouts,
};
pub use baker::Baker;
pub use error::{BakeError, Result};
pub use reference::{Reference, reference_image, render_reference};
pub use report::{BakeReport, GridReport};
pub use settings::BakeSettings;
pub use vertex::{
    FIXED_REPLICAS, GAP_SAMPLES, GAP_SHARE_GOAL, GapReport, MAX_REFINEMENT, Refinement, Relocation,
    VertexNumbering, VertexSample,
};

/// [`Relocation`] under its former path, for the renderer's tests and
/// examples until they name it from the crate root.
#[doc(hidden)]
pub mod relocation {
    pub use crate::vertex::relocation::Relocation;
}
