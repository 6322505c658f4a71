//! Detail structures built from a full scan over its simplified mesh
//! (Pacanowski et al. 2008, §4): the simplified mesh is rendered with the
//! full scan's normals, stored either in an appearance-preserving octree
//! ([`octree`], APO: volumetric, no parameterisation) or in a
//! triangle-packed atlas ([`atlas`]: each triangle laid flat without shear).
//!
//! Both are filled by [`transfer`]: the full mesh's normal at a simplified
//! point, found by a ray along the interpolated normal within the
//! simplification's error bound (or the closest point), over a BVH of the
//! full mesh ([`index`]). Both have CPU lookups written to map one-to-one to
//! the shaders that come with the renderer, files ([`mod@file`]) and error
//! measurements ([`measure`]); [`object_detail`] is the whole build of one object and its folder.
//!
//! Measured with `cargo run --release -p ivg-apo --example detail_bench`
//! (2 threads of an AMD EPYC shared with other builds; errors at 200K
//! random points of the simplified surface against the ray-cast full
//! normal). Stanford dragon, 871K → 100K triangles (measured with the PLY
//! loader of `main`):
//!
//! | structure                      | bytes    | build   | mean  | p95   | p99   | >90° |
//! |--------------------------------|----------|---------|-------|-------|-------|------|
//! | simplified mesh's own normals  | —        | —       | 2.98° | 7.59° | 11.9° | 0    |
//! | APO, depth 10, split 3°        | 5.5 MiB  | 11 s    | 1.16° | 3.00° | 6.27° | 1    |
//! | atlas, one 4096² page          | 64 MiB   | 15 s    | 0.19° | 0.43° | 1.39° | 3    |
//! | atlas, one 1024² page          | 4 MiB    | 5 s     | 1.90° | 6.04° | 11.1° | 4    |
//!
//! Procedural statue, 872K → 100K:
//!
//! | structure                      | bytes    | build   | mean  | p95   | p99   | >90° |
//! |--------------------------------|----------|---------|-------|-------|-------|------|
//! | simplified mesh's own normals  | —        | —       | 2.91° | 7.85° | 11.3° | 0    |
//! | APO, depth 10, split 3°        | 4.9 MiB  | 11 s    | 1.06° | 2.58° | 4.27° | 0    |
//! | atlas, one 4096² page          | 64 MiB   | 15 s    | 0.14° | 0.27° | 0.44° | 0    |
//! | atlas, one 1024² page          | 4 MiB    | 5 s     | 2.09° | 6.33° | 9.82° | 0    |
//!
//! Plus 0.6 s for the full mesh's BVH, shared by both; about 3 s of each
//! atlas build is the density search (14 packings). At equal memory the APO
//! wins: at 10 texels per triangle the atlas's gutters take most of the
//! page (the triangles cover 6% of it; 49% at 64 MiB). Maxima (not shown)
//! stay high for all, set by a few points where the reference itself jumps
//! (thin claws, deep folds); the >90° column counts flipped normals. The
//! paper, on 2008 hardware and Lucy (15M triangles): APO 21 MB in 4–7 min,
//! atlas 45 MB in 5–10 min.
//!
//! ```
//! use ivg_apo::{ApoParams, AtlasParams, NormalSource, Transfer, TransferParams};
//! use ivg_scene::shapes::{StatueParams, statue};
//! use ivg_scene::{SimplifyTarget, simplify::simplify};
//!
//! let full = statue("s", StatueParams { triangles: 4_000, ..Default::default() });
//! let simple = simplify(&full, SimplifyTarget::Triangles(400));
//! let extent = full.bounds().size().max_element();
//! let transfer = Transfer::new(&full, TransferParams::from_error(simple.error, extent))?;
//! let (apo, stats) = ivg_apo::build_apo(&transfer, &simple.mesh, &ApoParams { max_depth: 6, ..Default::default() })?;
//! println!("APO: {} nodes, {} leaves, {} bytes", stats.nodes, stats.leaves, stats.bytes);
//! let atlas_params = AtlasParams { budget_bytes: 1 << 20, page_size: 256, ..Default::default() };
//! let (atlas, _) = ivg_apo::build_atlas(NormalSource::Full(&transfer), &simple.mesh, &atlas_params)?;
//! let n = atlas.lookup(0, glam::Vec3::splat(1.0 / 3.0));
//! assert!(n.is_some());
//! # let _ = apo;
//! # Ok::<(), ivg_apo::ApoError>(())
//! ```

pub mod atlas;
pub mod atlas_bake;
pub mod error;
pub mod file;
pub mod index;
pub mod measure;
pub mod object_detail;
pub mod octahedral;
pub mod octree;
pub mod progress;
pub mod surface;
pub mod transfer;

pub use atlas::{Atlas, AtlasParams};
pub use atlas_bake::{AtlasStats, NormalSource, build_atlas, build_atlas_with_progress};
pub use error::{ApoError, Result};
pub use file::{detail_file, read_apo, read_atlas, write_apo, write_atlas};
pub use measure::{AngularError, angle_deg};
pub use object_detail::{
    DetailStructures, ObjectDetail, build_object_detail, read_detail_folder, write_detail_folder,
};
pub use octree::{Apo, ApoParams, ApoStats, ApoUniform, build_apo, build_apo_with_progress};
pub use progress::Progress;
pub use surface::{Rng, Surface};
pub use transfer::{Transfer, TransferMethod, TransferParams};
