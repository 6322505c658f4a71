//! Irradiance-vector grids as data: where a grid's vertices lie, what each
//! vertex stores, how the renderer looks it up and reconstructs irradiance,
//! which grid each object reads, and the grid files and folders a bake
//! writes. No tracer here: the path tracer that fills grids is `ivg-bake`,
//! the GPU lookup is `ivg-render`, and both build on this crate.
//!
//! Per vertex, six hemisphere irradiance vectors per colour channel (54
//! floats) and the SH L2 projection of the incident radiance (27 floats):
//!
//! ```text
//! I_δ,c(p) = ∫_{ω·δ > 0} L_c(p, ω) ω dω        δ ∈ {±x, ±y, ±z}
//! ```
//!
//! Modules: [`grid`] (layouts and per-vertex data), [`basis`]
//! (reconstruction bases), [`interpolation`] (geometry-aware lookup weights),
//! [`evaluate`] (a grid's value at a point, the CPU twin of the shader),
//! [`assign`] (the object→grid rule), [`surface`] (per-vertex surface
//! bakes, the alternative to a grid on a scan), [`file`](mod@file) (the
//! OpenEXR grid and surface files) and [`folder`] (a bake's folder of them).
//!
//! ```
//! use glam::Vec3;
//! use ivg_grid::{Basis, BakedGrid, GridKind, GridLayout, FLOATS_PER_VERTEX};
//!
//! // A 2×2×2 grid under uniform radiance L = 1: every hemisphere vector is π·δ.
//! let layout = GridLayout {
//!     object: "statue".into(),
//!     kind: GridKind::Volume,
//!     resolution: [2, 2, 2],
//!     origin: Vec3::ZERO,
//!     basis: [Vec3::X, Vec3::Y, Vec3::Z],
//!     extent: Vec3::ONE,
//!     offset: 0.0,
//! };
//! let mut vertex = [0.0; FLOATS_PER_VERTEX];
//! for (d, axis) in ivg_grid::grid::DIRECTIONS.iter().enumerate() {
//!     for c in 0..3 {
//!         for e in 0..3 {
//!             vertex[ivg_grid::grid::irradiance_index(d, c, e)] = std::f32::consts::PI * axis[e];
//!         }
//!     }
//! }
//! let grid = BakedGrid::from_values(layout, vec![vertex; 8], Vec::new()).unwrap();
//! // The ambient cube is exact for uniform light: E = π at any normal.
//! let e = grid.irradiance_at(Vec3::splat(0.5), Vec3::ONE.normalize(), Basis::AmbientCube)?;
//! assert!((e.x - std::f32::consts::PI).abs() < 1e-4);
//! # Ok::<(), ivg_grid::GridError>(())
//! ```

pub mod assign;
pub mod basis;
pub mod error;
pub mod evaluate;
pub mod file;
pub mod folder;
pub mod grid;
pub mod interpolation;
pub mod surface;

pub use assign::{GridSource, enclosing_grid, grid_sources, world_bounds};
pub use basis::Basis;
pub use error::{GridError, Result};
pub use evaluate::{Probe, grid_estimates};
pub use file::{
    Precision, SceneStamp, read_grid, read_grid_stamped, write_grid, write_grid_stamped,
};
pub use folder::{
    grid_file, read_grid_folder, read_surface_folder, surface_file, write_bake_folder,
    write_grid_folder,
};
pub use grid::{BakedGrid, FLOATS_PER_VERTEX, GridKind, GridLayout, SH_FLOATS, VertexState};
pub use interpolation::{GridFilter, Interpolation};
pub use surface::SurfaceBake;
