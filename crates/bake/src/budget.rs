//! The bake crate's memory-budget checks (see `ivg_scene::budget` for the
//! budget itself and why sizes are checked before they are allocated).
//!
//! - Grids: a bake holds, per grid vertex, its position, its sample
//!   ([`crate::bake::VertexSample`]) and the baked grid's copy of it; all
//!   baked grids stay in memory until they are written. The check is
//!   `Σ_grids vertices · GRID_VERTEX_BYTES ≤ limit`, summed over the scene in
//!   object order, so the error names the grid that crosses the limit.
//! - EXR files: the header is read first and `width · height · Σ_channels
//!   bytes per sample` (the data window as declared, ×2 for the decoded
//!   blocks and the flat copy) is checked before any pixel is read; a 3 KB
//!   file claiming 10⁹ pixels is an error naming the file.

use std::path::Path;

use ivg_scene::budget;
use ivg_scene::load::openexr;

use crate::error::{BakeError, Result};
use crate::grid::GridLayout;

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
            return Err(BakeError::InvalidGrid {
                object: l.object.clone(),
                message,
            });
        }
    }
    Ok(())
}

fn file_err(path: &Path, message: impl Into<String>) -> BakeError {
    BakeError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Checks that `path` is a regular file and that its EXR headers declare
/// data windows whose pixels fit the budget. Called before the image is read.
pub(crate) fn check_exr(path: &Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|source| BakeError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if let Some(why) = budget::not_regular(&meta) {
        return Err(file_err(path, why));
    }
    let headers = openexr::read_headers(path, |message| file_err(path, message))?;
    let mut total: u128 = 0;
    for (i, h) in headers.iter().enumerate() {
        let size = h.layer_size;
        let per_pixel = u128::from(openexr::bytes_per_pixel(h));
        total += size.0 as u128 * size.1 as u128 * per_pixel * 2;
        let bytes = u64::try_from(total).unwrap_or(u64::MAX);
        let what = format!(
            "layer {i}'s data window of {}x{} pixels ({} channels)",
            size.0,
            size.1,
            h.channels.list.len()
        );
        if let Some(m) = budget::over_budget(&what, bytes) {
            return Err(file_err(path, m));
        }
    }
    Ok(())
}
