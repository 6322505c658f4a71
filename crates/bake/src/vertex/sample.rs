//! One grid vertex's baked sample, before invalid vertices are filled: what
//! a bake, a shard file and a checkpoint hold per vertex.

use glam::Vec3;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::FLOATS_PER_VERTEX;

use crate::path::TraceStats;

/// One vertex's estimate before invalid vertices are filled.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexSample {
    /// The 54 floats (see [`ivg_grid::grid`]).
    pub irradiance: [f32; FLOATS_PER_VERTEX],
    /// The SH L2 projection of the incident radiance, from the same samples
    /// (27 floats, see [`ivg_grid::basis`]).
    pub sh: [f32; SH_FLOATS],
    /// Standard error of `I_δ · δ` per direction, mean over RGB.
    pub std_error: [f32; 6],
    /// Fraction of rays whose first hit was a back face.
    pub backface_ratio: f32,
    /// Samples dropped because they were NaN or infinite.
    pub nan_samples: u64,
    /// Rays traced.
    pub stats: TraceStats,
    /// Where the vertex was baked minus its lattice position
    /// ([`Relocation`](crate::Relocation); zero for points baked where asked).
    pub offset: Vec3,
}
