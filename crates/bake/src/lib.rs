//! Irradiance-vector grids baked by a CPU path tracer (Pacanowski et al.,
//! VAST 2008), and path-traced reference images.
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
//! Module map (no file of the crate imports one that imports it back).
//! Public namespaces are linked; the other modules are private and reached
//! through the re-exports below.
//!
//! - `trace/`: the obvhs CWBVH, a watertight ray/triangle test, robust
//!   ray-origin offsets ([`Tracer`]);
//! - [`sampling`]: random numbers, sphere sequences, warps and the
//!   environment map's importance sampling;
//! - `path/`: the path tracer ([`PathTracer`]) and its accounting interface
//!   ([`effects::PathAccount`]);
//! - `vertex/`: what a vertex's bake gives ([`VertexSample`]), its number
//!   over all grids ([`VertexNumbering`]), replicas and their error,
//!   relocation ([`Relocation`]), the fill of invalid vertices, gaps narrower
//!   than a cell ([`GapReport`]);
//! - `settings`, [`effects`], `baker`, `bake`, `report`: the settings
//!   ([`BakeSettings`]), the effect plan and what each effect measurably
//!   contributes and costs, a scene prepared for baking ([`Baker`]), the
//!   three steps of a bake ([`grid_layouts`], [`bake_vertices`],
//!   [`assemble_grids`]) and its report ([`BakeReport`]);
//! - [`adaptive`]: baking to a target error;
//! - [`combine`]: independent bakes (rounds) of the same vertices combined,
//!   with an error from their spread;
//! - [`distributed`]: bakes split over machines (shards and their merge) and
//!   resumed (checkpoints);
//! - [`profile`]: where a bake's time goes (stage clocks, `ivg bench bake`);
//! - `reference`: path-traced reference images ([`render_reference`]);
//! - [`accuracy`]: probe points, two-half references and the noise-free
//!   error estimator.
//!
//! The grids as data (layouts, bases, lookups, files) are `ivg-grid`'s, the
//! linear images `ivg-measure`'s.
//!
//! ```
//! use glam::Vec3;
//! use ivg_bake::{BakeSettings, bake};
//! use ivg_grid::{Precision, SceneStamp, read_grid_folder, write_grid_folder};
//! use ivg_scene::{GridSize, GridSpec, Object, Scene, shapes::quad};
//!
//! // A floor under a uniform sky, with a small 3D grid above it.
//! let floor = Object::new(quad("floor", 2.0, 2.0))
//!     .with_grid(GridSpec::Volume { resolution: GridSize::Vertices([3, 2, 3]), margin: 0.5 });
//! let scene = Scene { objects: vec![floor], materials: vec![Default::default()], ..Scene::default() };
//! let settings = BakeSettings { samples_per_vertex: 64, environment: Vec3::ONE, ..BakeSettings::preview() };
//! let baked = bake(&scene, &settings)?;
//! println!("{}: {:.0} rays/s", baked.report.effects, baked.report.rays_per_second);
//! let dir = std::env::temp_dir().join("ivg-doc-floor");
//! let stamp = SceneStamp::of(&scene);
//! write_grid_folder(&dir, &baked.grids, Precision::F32, &stamp)?;
//! assert_eq!(read_grid_folder(&dir, &stamp)?, baked.grids);
//! # Ok::<(), ivg_bake::BakeError>(())
//! ```

pub mod accuracy;
pub mod adaptive;
mod bake;
mod baker;
pub mod balanced;
mod budget;
pub mod combine;
pub mod distributed;
pub mod effects;
mod error;
mod path;
pub mod profile;
mod reference;
mod report;
pub mod sampling;
mod settings;
pub mod surface;
mod trace;
mod vertex;

// Baking a scene.
pub use bake::{
    Assembly, Bake, assemble_grids, bake, bake_vertices, bake_with_progress, finish_bake,
    grid_layouts,
};
pub use baker::Baker;
pub use error::{BakeError, Result};
pub use report::{BakeReport, GridReport};
pub use settings::BakeSettings;
// Grid vertices: their samples and numbering, relocation, replicas, gaps.
pub use vertex::{
    FIXED_REPLICAS, GAP_SAMPLES, GAP_SHARE_GOAL, GapReport, MAX_REFINEMENT, Refinement, Relocation,
    VertexNumbering, VertexSample,
};
// Path-traced reference images.
pub use reference::{MAX_IMAGE_SIZE, Reference, render_reference};
// Tracing rays and paths, for callers that estimate arbitrary points.
pub use path::{FirstHit, PathParams, PathTracer, TraceStats};
pub use trace::{BvhQuality, Hit, PrimRef, Tracer};
