//! The bake crate's memory-budget checks (see `ivg_scene::budget` for the
//! budget itself and why sizes are checked before they are allocated).
//!
//! - Grids: a bake holds, per grid vertex, its position, its sample
//!   ([`crate::vertex::sample::VertexSample`]) and the baked grid's copy of it; all
//!   baked grids stay in memory until they are written. The check is
//!   `Σ_grids vertices · GRID_VERTEX_BYTES ≤ limit`, summed over the scene in
//!   object order, so the error names the grid that crosses the limit.
//!
//! EXR files are checked where they are read
//! (`ivg_scene::load::openexr::check_declared_size`).

use ivg_grid::{GridError, GridLayout};
use ivg_scene::budget;

use crate::error::Result;

/// Bytes one grid vertex occupies during a bake: position (12), sample
/// (`54·4 + 6·4 + 4 + 8 + ray counts` ≈ 300), the baked grid's irradiance,
/// error, back-face ratio and state (`216 + 24 + 4 + 4`), and slack for
/// the fill pass and the file writer's per-channel buffer.
pub(crate) const GRID_VERTEX_BYTES: u64 = 640;

/// Refuses a set of grid layouts whose vertices, summed over the scene,
/// would need more than the memory budget.
pub(crate) fn check_grids(layouts: &[GridLayout]) -> Result<()> {
    let mut vertices: u64 = 0;
    for (i, l) in layouts.iter().enumerate() {
        vertices = vertices.saturating_add(l.vertex_count() as u64);
        let what = format!(
            "the scene's grids up to this one ({vertices} vertices in {} grids)",
            i + 1
        );
        if let Some(message) =
            budget::over_budget(&what, vertices.saturating_mul(GRID_VERTEX_BYTES))
        {
            return Err(GridError::InvalidGrid {
                object: l.object.clone(),
                message,
            }
            .into());
        }
    }
    Ok(())
}
