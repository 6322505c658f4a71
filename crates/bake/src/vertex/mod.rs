//! Grid vertices one at a time, and what the bake does to them after:
//!
//! - [`sample`]: what a vertex's bake gives ([`VertexSample`]);
//! - [`numbering`]: one number per vertex over all grids
//!   ([`VertexNumbering`]), the order of shards and checkpoints;
//! - [`replica`]: a vertex's estimate from independent randomised replicas,
//!   and its standard error ([`FIXED_REPLICAS`]);
//! - [`relocation`]: where a vertex inside or against geometry is baked
//!   from ([`Relocation`]);
//! - [`fill`]: invalid vertices given their valid neighbours' average;
//! - [`footprint`]: 2D vertices with none of their object under them,
//!   baked as invalid;
//! - [`gaps`]: the share of a 3D grid's surface that faces another surface
//!   across a gap narrower than a cell ([`GapReport`]).

pub(crate) mod fill;
pub(crate) mod footprint;
pub(crate) mod gaps;
pub(crate) mod numbering;
pub(crate) mod relocation;
pub(crate) mod replica;
pub(crate) mod sample;

pub use gaps::{GAP_SAMPLES, GAP_SHARE_GOAL, GapReport, MAX_REFINEMENT, Refinement};
pub use numbering::VertexNumbering;
pub use relocation::Relocation;
pub use replica::FIXED_REPLICAS;
pub use sample::VertexSample;
