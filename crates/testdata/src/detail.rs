//! Fixtures of the detail structures' tests, for ivg-apo's CPU checks
//! and ivg-render's GPU twins (feature `detail`): the procedural statue
//! ([`ivg_scene::shapes::statue`]), simplified, with the transfer, APO and
//! atlas built from it.
//!
//! The transfer follows the full mesh within the simplification's error:
//! `TransferParams::from_error(error, extent)`, `extent` the full mesh's
//! largest bounding-box side.

use ivg_apo::{
    Apo, ApoParams, Atlas, AtlasParams, NormalSource, Transfer, TransferParams, build_apo,
    build_atlas,
};
use ivg_scene::shapes::{StatueParams, statue};
use ivg_scene::simplify::{Simplified, simplify};
use ivg_scene::{Mesh, SimplifyTarget};

/// The statue `name` of about `triangles` triangles (default shape) and its
/// simplification to `simplified` triangles.
pub fn simplified_statue(name: &str, triangles: usize, simplified: u32) -> (Mesh, Simplified) {
    let full = statue(
        name,
        StatueParams {
            triangles,
            ..StatueParams::default()
        },
    );
    let s = simplify(&full, SimplifyTarget::Triangles(simplified));
    (full, s)
}

/// The transfer from `full` for a simplification of error `error`.
///
/// # Panics
/// When the transfer cannot be built (an empty mesh).
pub fn transfer(full: &Mesh, error: f32) -> Transfer {
    let extent = full.bounds().size().max_element();
    Transfer::new(full, TransferParams::from_error(error, extent))
        .unwrap_or_else(|e| panic!("transfer of `{}`: {e}", full.name))
}

/// The default APO parameters with `max_depth`.
pub fn apo_params(max_depth: u32) -> ApoParams {
    ApoParams {
        max_depth,
        ..ApoParams::default()
    }
}

/// The default atlas parameters with `budget_bytes` and `page_size`.
pub fn atlas_params(budget_bytes: u64, page_size: u32) -> AtlasParams {
    AtlasParams {
        budget_bytes,
        page_size,
        ..AtlasParams::default()
    }
}

/// A statue, its simplification and the detail structures of the latter.
pub struct StatueDetail {
    /// The full-detail statue.
    pub full: Mesh,
    /// Its simplification (mesh and error).
    pub simplified: Simplified,
    /// The transfer from `full` at the simplification's error.
    pub transfer: Transfer,
    /// The APO of the simplified mesh.
    pub apo: Apo,
    /// The atlas of the simplified mesh, baked from the full mesh.
    pub atlas: Atlas,
}

impl StatueDetail {
    /// The statue of about `triangles` triangles simplified to `simplified`,
    /// its APO at `apo_depth` and its atlas of `atlas_bytes` in pages of
    /// `page_size` texels.
    ///
    /// # Panics
    /// When a build fails.
    pub fn new(
        triangles: usize,
        simplified: u32,
        apo_depth: u32,
        atlas_bytes: u64,
        page_size: u32,
    ) -> StatueDetail {
        let (full, s) = simplified_statue("statue", triangles, simplified);
        let transfer = transfer(&full, s.error);
        let (apo, _) = build_apo(&transfer, &s.mesh, &apo_params(apo_depth))
            .unwrap_or_else(|e| panic!("APO: {e}"));
        let ap = atlas_params(atlas_bytes, page_size);
        let (atlas, _) = build_atlas(NormalSource::Full(&transfer), &s.mesh, &ap)
            .unwrap_or_else(|e| panic!("atlas: {e}"));
        StatueDetail {
            full,
            simplified: s,
            transfer,
            apo,
            atlas,
        }
    }
}
