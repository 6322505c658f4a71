//! The appearance-preserving octree (APO): a sparse octree around the
//! simplified mesh whose leaves hold the full scan's filtered normal, looked
//! up by position with no surface parameterisation (Lacoste et al. 2007,
//! "Appearance preserving octree-textures"; Pacanowski et al. 2008, §4).
//!
//! Geometry: a cube `[origin, origin + size]³`, `size` = 1.001 × the largest
//! extent of the simplified mesh. A node at depth l (root l = 0) covers a
//! cube of side `size / 2^l`; the deepest level is `max_depth` = D. A point
//! p has integer cell coordinates at depth D
//!
//! ```text
//! q = min(⌊(p − origin) / size · 2^D⌋, 2^D − 1)      (per axis, u32)
//! ```
//!
//! and its child slot at depth l is
//! `c = b(q.x) | b(q.y) << 1 | b(q.z) << 2`, `b(x) = (x >> (D − 1 − l)) & 1`.
//!
//! Flat node array (`nodes: Vec<u32>`, one word per node, root at 0):
//!
//! ```text
//! leaf:  bit 31 = 1, bits 0..30 = octahedral normal, 15 + 15 bits
//! inner: bit 31 = 0, bits 0..8 = child mask m, bits 8..31 = first child f
//! ```
//!
//! The children of an inner node are stored contiguously (breadth-first), in
//! slot order, only those present: child slot c is at
//! `f + popcount(m & ((1 << c) − 1))` when bit c of m is set; an absent slot is
//! a miss (no surface there). One word per node and 23-bit pointers address
//! 8,388,607 nodes (32 MiB), a quarter of wgpu's default 128 MiB storage
//! binding, so the array uploads as is, and the lookup
//! ([`Apo::lookup_leaf`]) uses only integer ops a shader has.
//!
//! Build: the simplified surface is sampled at spacing `leaf / 2` (leaf =
//! `size / 2^D`, see [`crate::surface`]); each sample gets the full normal by
//! [`crate::transfer`]. The samples are split top-down; a node becomes a leaf
//! when every sample normal lies within `split_angle_deg` of their mean (the
//! normal-driven criterion: flat regions stay coarse, detail goes deep), or
//! at depth D. A leaf stores the normalised mean of its samples' normals — the
//! full normal box-filtered over the leaf. Where two sheets share a cell (a
//! thin part) their normals disagree, so the cell splits down to D; a depth-D
//! leaf whose samples still disagree (some at more than 90° from the mean)
//! keeps the mean of the larger of the two facing groups, and the lookup
//! ([`Apo::lookup`]) rejects a leaf normal facing away from the interpolated
//! normal, falling back to the latter.

use std::time::Instant;

use glam::Vec3;
use ivg_scene::Mesh;
use rayon::prelude::*;

use crate::error::{ApoError, Result};
use crate::octahedral;
use crate::progress::{Counter, Progress};
use crate::surface::Surface;
use crate::transfer::Transfer;

/// Leaf flag (bit 31).
pub const LEAF_BIT: u32 = 1 << 31;
/// Bits per octahedral coordinate in a leaf.
pub const NORMAL_BITS: u32 = 15;
/// Most nodes a 23-bit child pointer addresses.
pub const MAX_NODES: usize = (1 << 23) - 1;
/// Deepest supported level.
pub const MAX_DEPTH: u32 = 16;
/// Most surface samples a build takes (≈ 16 bytes each while building):
/// a depth too fine for the mesh's size is an error, not an allocation.
pub const MAX_SAMPLES: f64 = 4e8;

/// APO build parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApoParams {
    /// Deepest level D (leaf side = size / 2^D), 1..=16.
    pub max_depth: u32,
    /// A node stays a leaf when all its sample normals are within this angle
    /// (degrees) of their mean.
    pub split_angle_deg: f32,
    /// Build fails when fewer than this fraction of samples find the full
    /// surface (the simplified mesh does not match the full one).
    pub min_coverage: f32,
    /// Reject simplified meshes with edges on more than two triangles.
    /// Off by default: meshoptimizer's output has a few (the 5K statue has
    /// an edge on four triangles), and neither structure needs manifold
    /// input — the atlas charts triangles one by one, the APO samples them.
    pub reject_non_manifold: bool,
}

impl ApoParams {
    /// Quick look: leaves down to size/256, split above 6°.
    pub const fn preview() -> ApoParams {
        ApoParams {
            max_depth: 8,
            split_angle_deg: 6.0,
            min_coverage: 0.5,
            reject_non_manifold: false,
        }
    }

    /// The default: leaves down to size/1024 (1.6 mm on a 1.6 m statue), split above 3°.
    pub const fn standard() -> ApoParams {
        ApoParams {
            max_depth: 10,
            split_angle_deg: 3.0,
            min_coverage: 0.5,
            reject_non_manifold: false,
        }
    }
}

impl Default for ApoParams {
    fn default() -> Self {
        ApoParams::standard()
    }
}

/// What a build produced and cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ApoStats {
    /// Nodes (inner + leaves).
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Leaves per depth (index = depth).
    pub leaves_per_depth: Vec<usize>,
    /// Bytes of the node array.
    pub bytes: usize,
    /// Surface samples taken.
    pub samples: usize,
    /// Samples whose transfer found the full surface.
    pub transferred: usize,
    /// Wall-clock seconds for sampling + transfer.
    pub transfer_seconds: f64,
    /// Wall-clock seconds for the whole build.
    pub build_seconds: f64,
}

/// The APO (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Apo {
    /// Lowest corner of the root cube, relative to the simplified mesh's
    /// origin (lookups take points in the same frame).
    pub origin: Vec3,
    /// Side of the root cube.
    pub size: f32,
    /// Deepest level D.
    pub max_depth: u32,
    /// The flat node array (module doc).
    pub nodes: Vec<u32>,
}

#[derive(Clone, Copy)]
struct Sample {
    q: [u32; 3],
    n: Vec3,
}

enum BuildNode {
    Leaf(Vec3),
    Inner(Vec<(u32, BuildNode)>),
}

/// Builds the APO of `simplified` from the full mesh behind `transfer`.
pub fn build_apo(
    transfer: &Transfer,
    simplified: &Mesh,
    params: &ApoParams,
) -> Result<(Apo, ApoStats)> {
    build_apo_with_progress(transfer, simplified, params, &crate::progress::silent)
}

/// [`build_apo`], reporting the transfer's progress (most of the time) to `progress`.
pub fn build_apo_with_progress(
    transfer: &Transfer,
    simplified: &Mesh,
    params: &ApoParams,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Apo, ApoStats)> {
    let start = Instant::now();
    check_params(params)?;
    let surface = Surface::new(simplified, params.reject_non_manifold)?;
    let (lo, hi) = surface.bounds();
    let size = (hi - lo).max_element().max(1e-6) * 1.001;
    let origin = (lo + hi) * 0.5 - Vec3::splat(size * 0.5);
    let depth = params.max_depth;
    let cells = 1u32 << depth;
    let spacing = size / cells as f32 * 0.5;
    check_sample_count(&surface, spacing, params)?;

    let grid = Cells {
        origin,
        size,
        depth,
    };
    let (total, mut samples) =
        transfer_samples(transfer, simplified, &surface, spacing, grid, progress);
    let transfer_seconds = start.elapsed().as_secs_f64();
    let found = samples.len();
    if (found as f64) < f64::from(params.min_coverage) * total as f64 || found == 0 {
        return Err(ApoError::NoTransfer {
            found,
            total,
            max_distance: transfer.params.max_distance,
            needed: 100.0 * params.min_coverage,
        });
    }

    let cos_split = params.split_angle_deg.to_radians().cos();
    let root = build_node(&mut samples, 0, depth, cos_split);
    let mut stats = ApoStats {
        samples: total,
        transferred: found,
        transfer_seconds,
        leaves_per_depth: vec![0; depth as usize + 1],
        ..ApoStats::default()
    };
    let nodes = flatten(root, &mut stats)?;
    stats.nodes = nodes.len();
    stats.bytes = nodes.len() * 4;
    stats.build_seconds = start.elapsed().as_secs_f64();
    Ok((
        Apo {
            origin,
            size,
            max_depth: depth,
            nodes,
        },
        stats,
    ))
}

/// The octree's cube: min corner, edge length and depth.
#[derive(Clone, Copy)]
struct Cells {
    origin: Vec3,
    size: f32,
    depth: u32,
}

fn check_params(params: &ApoParams) -> Result<()> {
    if !(1..=MAX_DEPTH).contains(&params.max_depth) {
        return Err(ApoError::param("max_depth", params.max_depth, "1..=16"));
    }
    if !(params.split_angle_deg > 0.0 && params.split_angle_deg < 90.0) {
        return Err(ApoError::param(
            "split_angle_deg",
            params.split_angle_deg,
            "an angle in (0, 90) degrees",
        ));
    }
    if !(0.0..=1.0).contains(&params.min_coverage) {
        return Err(ApoError::param(
            "min_coverage",
            params.min_coverage,
            "a fraction in [0, 1]",
        ));
    }
    Ok(())
}

/// Refuses a depth whose surface samples (area and perimeter at `spacing`)
/// would exceed [`MAX_SAMPLES`], before any is drawn.
fn check_sample_count(surface: &Surface, spacing: f32, params: &ApoParams) -> Result<()> {
    let estimate: f64 = (0..surface.triangles.len())
        .map(|t| {
            let [a, b, c] = surface.corners(t);
            let s = f64::from(spacing);
            let area = 0.5 * f64::from((b - a).cross(c - a).length());
            let perimeter = f64::from((b - a).length() + (c - b).length() + (a - c).length());
            area / (s * s) + perimeter / s
        })
        .sum();
    if estimate > MAX_SAMPLES {
        return Err(ApoError::param(
            "max_depth",
            params.max_depth,
            "a depth whose surface samples (4 per leaf area) stay under 4e8 for this mesh",
        ));
    }
    Ok(())
}

/// Samples every triangle at `spacing` and transfers the full mesh's normal
/// to each sample: (samples drawn, samples with a normal found).
fn transfer_samples(
    transfer: &Transfer,
    simplified: &Mesh,
    surface: &Surface,
    spacing: f32,
    grid: Cells,
    progress: &(dyn Fn(Progress) + Sync),
) -> (usize, Vec<Sample>) {
    let shift = transfer.offset_from(simplified);
    let counter = Counter::new("apo transfer", surface.triangles.len(), progress);
    let per_triangle: Vec<(usize, Vec<Sample>)> = (0..surface.triangles.len())
        .into_par_iter()
        .map(|t| {
            let bary = surface.samples(t, spacing);
            let total = bary.len();
            let found = bary
                .into_iter()
                .filter_map(|b| {
                    let p = surface.point(t, b);
                    let n = transfer.normal_at(p + shift, surface.normal(t, b))?;
                    Some(Sample {
                        q: cell_coords(p, grid.origin, grid.size, grid.depth),
                        n,
                    })
                })
                .collect();
            counter.tick();
            (total, found)
        })
        .collect();
    let total = per_triangle.iter().map(|(n, _)| n).sum();
    (
        total,
        per_triangle.into_iter().flat_map(|(_, s)| s).collect(),
    )
}

fn cell_coords(p: Vec3, origin: Vec3, size: f32, depth: u32) -> [u32; 3] {
    let cells = (1u32 << depth) as f32;
    let r = (p - origin) / size * cells;
    let max = (1u32 << depth) - 1;
    // `as u32` saturates: negative and NaN give 0.
    [r.x, r.y, r.z].map(|c| (c as u32).min(max))
}

fn slot(q: [u32; 3], level: u32, depth: u32) -> u32 {
    let s = depth - 1 - level;
    ((q[0] >> s) & 1) | (((q[1] >> s) & 1) << 1) | (((q[2] >> s) & 1) << 2)
}

fn build_node(samples: &mut [Sample], level: u32, depth: u32, cos_split: f32) -> BuildNode {
    let sum: Vec3 = samples.iter().map(|s| s.n).sum();
    let mean = sum.normalize_or_zero();
    let agree = mean != Vec3::ZERO && samples.iter().all(|s| s.n.dot(mean) >= cos_split);
    if agree {
        return BuildNode::Leaf(mean);
    }
    if level == depth {
        // Two facing groups (a thin part): keep the larger one's mean.
        let n0 = samples[0].n;
        let (mut with, mut against, mut cw, mut ca) = (Vec3::ZERO, Vec3::ZERO, 0, 0);
        for s in samples.iter() {
            if s.n.dot(n0) >= 0.0 {
                with += s.n;
                cw += 1;
            } else {
                against += s.n;
                ca += 1;
            }
        }
        let pick = if cw >= ca { with } else { against };
        return BuildNode::Leaf(pick.normalize_or(n0));
    }
    samples.sort_unstable_by_key(|s| slot(s.q, level, depth));
    let mut groups: Vec<(u32, &mut [Sample])> = Vec::with_capacity(8);
    let mut rest = samples;
    while let Some(first) = rest.first() {
        let c = slot(first.q, level, depth);
        let len = rest
            .iter()
            .take_while(|s| slot(s.q, level, depth) == c)
            .count();
        let (head, tail) = rest.split_at_mut(len);
        groups.push((c, head));
        rest = tail;
    }
    let big = groups.iter().map(|g| g.1.len()).sum::<usize>() > 20_000;
    let build = |(c, g): (u32, &mut [Sample])| (c, build_node(g, level + 1, depth, cos_split));
    let children = if big {
        groups.into_par_iter().map(build).collect()
    } else {
        groups.into_iter().map(build).collect()
    };
    BuildNode::Inner(children)
}

/// Lays the tree out breadth-first into the flat array (module doc).
fn flatten(root: BuildNode, stats: &mut ApoStats) -> Result<Vec<u32>> {
    let mut nodes = vec![0u32];
    let mut queue = std::collections::VecDeque::new();
    queue.push_back((0usize, 0usize, root));
    while let Some((index, level, node)) = queue.pop_front() {
        match node {
            BuildNode::Leaf(n) => {
                nodes[index] = LEAF_BIT | octahedral::encode(n, NORMAL_BITS);
                stats.leaves += 1;
                if let Some(c) = stats.leaves_per_depth.get_mut(level) {
                    *c += 1;
                }
            }
            BuildNode::Inner(children) => {
                let first = nodes.len();
                if first + children.len() > MAX_NODES {
                    return Err(ApoError::TooManyNodes {
                        nodes: first + children.len() + queue.len(),
                        max: MAX_NODES,
                    });
                }
                let mut mask = 0u32;
                for (k, (c, child)) in children.into_iter().enumerate() {
                    mask |= 1 << c;
                    nodes.push(0);
                    queue.push_back((first + k, level + 1, child));
                }
                nodes[index] = mask | ((first as u32) << 8);
            }
        }
    }
    Ok(nodes)
}

/// The uniform block a shader needs beside the node array: eight words,
/// `[origin.x, origin.y, origin.z, size]` as f32 bits, then `max_depth`,
/// the node count and two zero pads (32 bytes, 16-byte aligned as WGSL's
/// uniform layout rules want).
pub type ApoUniform = [u32; 8];

impl Apo {
    /// The shader's uniform block (see [`ApoUniform`]).
    pub fn gpu_uniform(&self) -> ApoUniform {
        [
            self.origin.x.to_bits(),
            self.origin.y.to_bits(),
            self.origin.z.to_bits(),
            self.size.to_bits(),
            self.max_depth,
            self.nodes.len() as u32,
            0,
            0,
        ]
    }

    /// Bytes of the node array.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * 4
    }

    /// The leaf word covering `p`, or `None` outside the cube or in an absent
    /// cell. Integer ops on the flat array only: this is the shader's loop.
    pub fn lookup_word(&self, p: Vec3) -> Option<u32> {
        let r = (p - self.origin) / self.size;
        if !(r.cmpge(Vec3::ZERO).all() && r.cmple(Vec3::ONE).all()) {
            return None;
        }
        let depth = self.max_depth;
        let q = cell_coords(p, self.origin, self.size, depth);
        let mut index = 0usize;
        for level in 0..=depth {
            let word = *self.nodes.get(index)?;
            if word & LEAF_BIT != 0 {
                return Some(word);
            }
            if level == depth {
                return None;
            }
            let c = slot(q, level, depth);
            let mask = word & 0xff;
            if mask & (1 << c) == 0 {
                return None;
            }
            let first = (word >> 8) & 0x7f_ffff;
            index = (first + (mask & ((1 << c) - 1)).count_ones()) as usize;
        }
        None
    }

    /// The leaf normal covering `p`, if any.
    pub fn lookup_leaf(&self, p: Vec3) -> Option<Vec3> {
        self.lookup_word(p)
            .map(|w| octahedral::decode(w & !LEAF_BIT, NORMAL_BITS))
    }

    /// The detail normal at `p` for a fragment whose interpolated unit normal
    /// is `interpolated`: the leaf normal, or `interpolated` on a miss or
    /// where the leaf normal faces away from it (a thin part's other side).
    pub fn lookup(&self, p: Vec3, interpolated: Vec3) -> Vec3 {
        match self.lookup_leaf(p) {
            Some(n) if n.dot(interpolated) >= 0.0 => n,
            _ => interpolated,
        }
    }

    /// Checks the array's structure: every child pointer in range and
    /// pointing forward, so a lookup terminates. Used on load.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.nodes.is_empty() {
            return Err("no nodes".into());
        }
        if self.nodes.len() > MAX_NODES {
            return Err(format!("{} nodes, more than {MAX_NODES}", self.nodes.len()));
        }
        if !(1..=MAX_DEPTH).contains(&self.max_depth) {
            return Err(format!(
                "max depth {} not in 1..={MAX_DEPTH}",
                self.max_depth
            ));
        }
        if !(self.size > 0.0 && self.size.is_finite() && self.origin.is_finite()) {
            return Err(format!(
                "bad cube: origin {}, size {}",
                self.origin, self.size
            ));
        }
        for (i, &w) in self.nodes.iter().enumerate() {
            if w & LEAF_BIT != 0 {
                continue;
            }
            let mask = w & 0xff;
            let first = ((w >> 8) & 0x7f_ffff) as usize;
            let end = first + mask.count_ones() as usize;
            if mask == 0 || first <= i || end > self.nodes.len() {
                return Err(format!(
                    "node {i}: children {first}..{end} invalid (mask {mask:#04x}, {} nodes)",
                    self.nodes.len()
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Root with children in slots 1 and 6; slot 6 is inner with one leaf in slot 7.
    fn tiny() -> Apo {
        let up = LEAF_BIT | octahedral::encode(Vec3::Y, NORMAL_BITS);
        let x = LEAF_BIT | octahedral::encode(Vec3::X, NORMAL_BITS);
        Apo {
            origin: Vec3::ZERO,
            size: 1.0,
            max_depth: 2,
            nodes: vec![(1 << 1) | (1 << 6) | (1 << 8), up, (1 << 7) | (3 << 8), x],
        }
    }

    #[test]
    fn lookup_follows_masks_and_popcounts() {
        let apo = tiny();
        apo.validate().unwrap();
        // Slot 1 = +x half, low y, low z: the whole octant is one leaf.
        let n = apo.lookup_leaf(Vec3::new(0.9, 0.1, 0.2)).unwrap();
        assert!(n.dot(Vec3::Y) > 0.9999);
        // Slot 6 = low x, high y, high z; inside it slot 7 = its top corner.
        let n = apo.lookup_leaf(Vec3::new(0.4, 0.9, 0.8)).unwrap();
        assert!(n.dot(Vec3::X) > 0.9999);
        assert_eq!(apo.lookup_leaf(Vec3::new(0.1, 0.6, 0.6)), None);
        assert_eq!(apo.lookup_leaf(Vec3::new(0.1, 0.1, 0.1)), None);
        assert_eq!(apo.lookup_leaf(Vec3::new(1.5, 0.1, 0.1)), None);
        // A leaf facing away from the interpolated normal is rejected.
        let p = Vec3::new(0.9, 0.1, 0.2);
        assert_eq!(apo.lookup(p, -Vec3::Y), -Vec3::Y);
        assert!(
            apo.lookup(p, Vec3::new(0.3, 0.95, 0.0).normalize())
                .dot(Vec3::Y)
                > 0.9999
        );
    }

    #[test]
    fn validate_rejects_bad_pointers() {
        let mut apo = tiny();
        apo.nodes[2] = (1 << 7) | (9 << 8);
        assert!(apo.validate().unwrap_err().contains("node 2"));
        apo.nodes[2] = (1 << 7) | (1 << 8); // points backwards: a cycle
        assert!(apo.validate().is_err());
    }
}
