//! Bakes split over machines: shards, their files, and the merge that gives
//! the grids of a single bake, bit for bit.
//!
//! Why it works: every grid vertex is computed start to finish by one
//! thread from its own RNG stream (`Rng::for_item(seed, grid, vertex)`,
//! [`crate::bake_vertices`]), so a vertex's sample does not depend on which machine
//! or which other vertices were baked with it. A bake is split in three
//! steps ([`crate::grid_layouts`], [`crate::bake_vertices`],
//! [`crate::assemble_grids`]); a shard runs the first two on its subset of
//! the vertices and writes the samples, the merge runs the third — the
//! invalid-vertex fill included — on all of them.
//!
//! Which vertices: number the vertices of all grids in scene order
//! ([`crate::VertexNumbering`]: grid `g`'s vertex `v` is `t = Σ_{h<g} n_h + v`).
//! Shard `K` of `N` (1-based) bakes every `t` with `t mod N = K − 1`: the
//! shards interleave over every grid and every row, so each gets the same
//! mix of cheap (open space) and expensive (inside clutter) vertices.
//!
//! Files: `spec` (which vertices a shard bakes, its names), `part` (what a
//! file holds), `codec` (its bytes), `file` (its atomic write and checked
//! read), `merge`, `status` (`ivg merge --status`) and `checkpoint`
//! (resumable bakes).
//!
//! # File layout (format version [`FORMAT_VERSION`])
//!
//! Shard files (`shard-K-of-N.ivgshard`) and checkpoints
//! (`shard-K-of-N.checkpoint`, `bake.checkpoint`; [`bake_part`])
//! share one layout, all numbers little-endian, floats as IEEE-754 bits:
//!
//! ```text
//! magic        8 bytes   "IVGSHARD"
//! version      u32       FORMAT_VERSION
//! kind         u8        0 checkpoint (some of the shard's vertices), 1 shard (all of them)
//! precision    u8        grid files to write: 0 f32, 1 f16
//! scene hash   u64       ivg_scene::content_hash::lit_content_hash of the simplified scene
//! scene origin f64 × 3   the scene's world origin (survey frame), recorded in the grid files
//! settings               samples u32, max_bounces u32, rr_start_bounce u32, seed u64,
//!                        environment f32×3, backface_threshold f32,
//!                        planar_offset_fraction f32, max_grid_vertices u64,
//!                        interpolation: geometry-aware u32 (0/1), normal_offset f32,
//!                        side_tolerance f32, extrapolation f32; relocation: enabled u32 (0/1),
//!                        search_radius f32, clearance f32; emissive direct
//!                        light u32 (0 per frame, 1 baked)
//! shard        u32 × 2   K (1-based), N
//! grids        u32       G, then G layouts: object (u32 byte length + UTF-8), kind u8
//!                        (0 volume, 1 planar), resolution u32×3, origin f32×3,
//!                        basis f32×9 (u, v, n), extent f32×3, offset f32
//! records      u64       R, then R records in increasing t: t u64 + one VertexSample
//! checksum     u32       CRC-32 (IEEE, as zlib) of every byte before it
//! ```
//!
//! A `VertexSample` is written by [`write_sample`] and read by
//! [`read_sample`] — the one place to extend when the sample grows a field
//! (then bump [`FORMAT_VERSION`]): irradiance f32×54, sh f32×27 (SH L2,
//! [`ivg_grid::basis`]), std_error f32×6, backface_ratio f32, nan_samples u64,
//! closest_rays u64, shadow_rays u64, offset f32×3 (388 bytes). The layouts travel in the file so that the merge needs no
//! scene; the settings so that the merge fills and tags exactly as the bake
//! would; the hash, settings and `N` so that parts of different bakes are
//! never mixed.
//!
//! # Checkpoints
//!
//! Resumable bakes: the finished vertices of a running bake (or shard) kept
//! in a checkpoint file, so that a crash, a killed job or a preempted array
//! task loses at most the last few seconds of work.
//!
//! A checkpoint is a shard-layout file (the layout above, kind
//! `checkpoint`) holding the `(t, VertexSample)` of every vertex finished so
//! far. While worker threads bake, one collector thread receives each
//! finished vertex and rewrites the checkpoint atomically (temporary file,
//! `fsync`, rename) once [`CheckpointPolicy::interval`] has passed or
//! [`CheckpointPolicy::every_vertices`] new vertices arrived since the last
//! write, and once more when the bake is cancelled. A reader therefore sees
//! the previous complete checkpoint or the new one, never half of one, even
//! after `SIGKILL`.
//!
//! Resuming reads the checkpoint, refuses it unless its header (scene
//! content hash, settings, precision, shard, layouts) equals this bake's,
//! and bakes only the vertices it lacks. Since every vertex is computed from
//! its own RNG stream, the samples of a resumed bake equal those of an
//! uninterrupted one bit for bit, and so do the grids assembled from them.
//!
//! Cost: each write is `O(finished vertices)` (384 bytes a vertex: 4.7 MB
//! for three 16³ grids), made off the tracing threads.

mod checkpoint;
mod codec;
mod file;
#[cfg(test)]
mod fixtures;
mod merge;
mod part;
mod spec;
mod status;

pub use checkpoint::{CheckpointPolicy, PartOutcome, bake_part, load_checkpoint};
pub use codec::{FORMAT_VERSION, Reader, read_sample, write_sample};
pub use file::{read_part, write_part};
pub use merge::{Merged, merge, shard_files};
pub use part::{PartFile, PartHeader, PartKind};
pub use spec::ShardSpec;
pub use status::{BakeStatus, PartStatus, Progress, Status, status};
