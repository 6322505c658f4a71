//! The bake crate's memory-budget checks (see `ivg_scene::budget` for the
//! budget itself and why sizes are checked before they are allocated).
//!
//! - Grids: a bake holds, per grid vertex, its samples (in the checkpoint
//!   collector, then as records, then assembled) and the baked grid; all
//!   baked grids stay in memory until they are written. The check is
//!   `Σ_grids vertices · GRID_VERTEX_BYTES ≤ room`, summed over the scene in
//!   object order, so the error names the grid that crosses the limit.
//!
//! EXR files are checked where they are read
//! (`ivg_scene::load::openexr::check_declared_size`).

use ivg_grid::GridLayout;
use ivg_scene::{GridSize, GridSpec, budget};

/// Bytes one grid vertex occupies at the peak of a bake, measured (see
/// `docs/robustness.md`): the checkpoint collector's map of finished
/// samples (a `VertexSample` of 388 bytes with its key, in a B-tree),
/// the records gathered from it and the samples assembled from those, the
/// encoded checkpoint being written, the baked grid (irradiance, SH, error,
/// state) and the grid file's encoding buffer.
pub(crate) const GRID_VERTEX_BYTES: u64 = 2048;

/// Refuses a set of grid layouts whose vertices, summed over the scene,
/// would need more than the memory budget's room: the index of the grid
/// that crosses it and the message.
pub(crate) fn check_grids(layouts: &[GridLayout]) -> Result<(), (usize, String)> {
    let room = budget::Room::now();
    let mut vertices: u64 = 0;
    for (i, l) in layouts.iter().enumerate() {
        vertices = vertices.saturating_add(l.vertex_count() as u64);
        let what = format!(
            "baking the scene's grids up to this one ({vertices} vertices in {} grid{}, {} bytes each at the peak)",
            i + 1,
            if i == 0 { "" } else { "s" },
            GRID_VERTEX_BYTES
        );
        if let Some(message) = room.refuse(&what, vertices.saturating_mul(GRID_VERTEX_BYTES)) {
            return Err((i, message));
        }
    }
    Ok(())
}

/// A grid setting as the scene file writes it, for errors.
pub(crate) fn grid_setting(spec: &GridSpec) -> String {
    fn size<const N: usize>(s: &GridSize<N>) -> String {
        match s {
            GridSize::Vertices(r) => format!("grid.resolution = {r:?}"),
            GridSize::Cell(c) => format!("grid.cell = {c}"),
        }
    }
    match spec {
        GridSpec::Volume { resolution, .. } => format!("volume {}", size(resolution)),
        GridSpec::Planar { resolution, .. } => format!("planar {}", size(resolution)),
    }
}
