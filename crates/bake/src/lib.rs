//! Irradiance-vector grids baked by a path tracer (being written).

pub mod bake;
pub mod error;
pub mod exr_file;
pub mod fill;
pub mod grid;
pub mod path;
pub mod reference;
pub mod sampling;
pub mod trace;

pub use bake::{Bake, BakeReport, BakeSettings, Baker, GridReport, VertexSample, bake};
pub use error::{BakeError, Result};
pub use grid::{BakedGrid, GridKind, GridLayout, VertexState};
