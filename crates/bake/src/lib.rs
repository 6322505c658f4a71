//! Irradiance-vector grids baked by a path tracer (being written).

pub mod error;
pub mod sampling;
pub mod trace;

pub use error::{BakeError, Result};
