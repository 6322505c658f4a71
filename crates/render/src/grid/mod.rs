//! Indirect light from baked irradiance-vector grids (docs/architecture.md, "The light
//! model"): each object's grid is uploaded as one 3D texture of packed f16
//! values, interpolated from the eight corners of the cell around each
//! fragment (four for 2D grids, whose texture is one vertex deep per layer)
//! and reconstructed with the paper's formula or another basis in
//! `shaders/grid.wgsl`. [`CpuGrid`] is the same reconstruction in Rust,
//! texel for texel, used to test the shader.
//!
//! # Bases
//!
//! A grid is packed for one reconstruction [`Basis`] ([`CpuGrid::with_basis`]):
//! the texels hold that basis's `K` coefficients per vertex
//! ([`Basis::coefficients`]: 54 for `paper`, 18 for `ambient-cube`, 12 for
//! `sh-l1`, 27 for `sh-l2`, `sh-l2-windowed` and `paper-fit`) in
//! `S = ⌈K/4⌉` slabs of four floats (float `f` in slab `⌊f/4⌋`, channel
//! `f mod 4`, the rest zero), and the pipeline variant's override
//! `GRID_BASIS` (`basis_code`) selects the shader function of
//! `shaders/basis.wgsl` that reconstructs it (`paper` keeps the paper's
//! slab-wise formula below). `paper-fit` is packed as its fitted SH L2
//! coefficients and drawn by the `sh-l2` function.
//!
//! # Slabs ([`CpuGrid`]'s texels)
//!
//! A grid of `nx × ny × nz` vertices (`nz = 1` for 2D) with the 54 floats
//! `f[(d·3 + c)·3 + e]` per vertex ([`ivg_grid::grid`]) is held as
//! `(S + 1)·nz` layers of `nx × ny` f16 quads, `S = 14` coefficient slabs
//! and the meta slab:
//!
//! ```text
//! quad (i, j, s·nz + k) = (f[4s], f[4s+1], f[4s+2], f[4s+3])   of vertex (i, j, k)
//!                         (f[54], f[55] = 0)
//! quad (i, j, S·nz + k) = (valid, dx, dy, dz)   valid 1 for VertexState::Valid else 0,
//!                                                (dx, dy, dz) the virtual offset (world units)
//! ```
//!
//! # GPU layout (v3)
//!
//! The texture is `Rgba32Uint`, `nx × ny × (L·nz)` texels with
//! `L = ⌈(S + 1)/2⌉` layers per vertex: each texel holds two slabs as
//! eight f16, two per word (the first in the low half), the meta slab first:
//!
//! ```text
//! texel (i, j, t·nz + k) = (slab 2t − 1, slab 2t) of vertex (i, j, k)   slab −1: the meta slab,
//!                                                                     slabs ≥ S: zero
//! ```
//!
//! so a vertex of `sh-l2` (27 floats and 4 meta) is 4 fetches, `paper` 8.
//! `resolution.w` of the uniform stays `S`.
//!
//! # Lookup
//!
//! A point `p` has vertex coordinates `t_a = (p − o) · b_a · (n_a − 1)/extent_a`
//! (`o = origin + n·offset`, the vertex positions of [`ivg_grid::GridLayout`];
//! `t_a = 0` on an axis with one vertex), clamped to `[0, n_a − 1]`; the cell
//! corners are `⌊t⌋` and `⌊t⌋ + 1` (clamped) with trilinear weights. With
//! `origin.w = 1` (geometry-aware) the corners are those of `p + h·n` and
//! weighted as [`ivg_grid::interpolation`] defines (normal offset
//! `h = axis_u.w`, ramp width `ε = axis_v.w`), corner `c` lying at
//! `origin + Σ_a idx_a · axis_a/|axis_a|² + offset_c`. Each layer the basis
//! needs is loaded at the eight corners and weighted, corner 0 first (the
//! CPU twin's order). For a unit normal `n` with signs `s_a`, direction
//! `d_a` ∈ {±x, ±y, ±z} and colour `c` the paper's formula is
//!
//! ```text
//! E_c = max(0, Σ_a n_a² · (I_{d_a,c} · n))      I_{d,c} = (f[9d+3c], f[9d+3c+1], f[9d+3c+2])
//! ```
//!
//! the nine floats of `d` lying in slabs `⌊9d/4⌋ … ⌊9d/4⌋+2`. The direct
//! pass adds `albedo/π · E`.
//!
//! # Why this design
//!
//! One texture per grid keeps the per-stage texture count at one whatever the
//! scene (wgpu's default limit is 16 sampled textures per stage), 2D and 3D
//! grids share one code path, and f16 storage halves the memory (112 bytes
//! per vertex for `paper`, the paper's 108 plus two pad floats, and 8 for
//! the meta slab). Packing two slabs a texel halves the fetches: on lavapipe
//! a frame's indirect light costs about one fetch per slab and corner, and
//! the hardware filter of an `Rgba16Float` texture, which the layout gave up,
//! was no cheaper than eight loads. The limit is
//! `L·nz ≤ max_texture_dimension_3d` (2048 by default: nz ≤ 256 for `paper`).
//!
//! # Outside the grid, objects without grids
//!
//! An object reads its own grid, or, without one, the grid the renderer
//! lends it (`Renderer::set_grids`: the smallest 3D grid containing it). A point outside it reads the value at
//! the nearest point of the grid's box (clamp to the boundary vertices); an
//! object with no grid gets no indirect light (its pipeline variant has
//! `HAS_GRIDS = false` and samples nothing). Unassigned vertices
//! ([`ivg_grid::VertexState::Unassigned`]) hold zeros, as in the bake.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use half::f16;
use ivg_grid::grid::FLOATS_PER_VERTEX;
use ivg_grid::interpolation::{
    GridFilter, Interpolation, Lattice, LatticeVertex, LookupWeights, lookup_weights,
};
use ivg_grid::{BakedGrid, Basis, GridKind, VertexState};

use crate::error::{RenderError, Result};

mod texture;
mod twin;

pub(crate) use texture::{GridTexture, grid_layout_entries};
pub use twin::reconstruct_gpu;

/// Slabs of four floats per vertex of the `paper` basis (54 floats + 2 zeros).
pub(crate) const SLABS: u32 = 14;

/// The `GRID_BASIS` code of `grid.wgsl` (the `BASIS_*` constants of
/// `basis.wgsl`) that reconstructs `basis`.
pub(crate) const fn basis_code(basis: Basis) -> u32 {
    match basis {
        Basis::Paper => 0,
        Basis::AmbientCube => 1,
        Basis::ShL1 => 2,
        Basis::ShL2 | Basis::PaperFit => 3,
        Basis::ShL2Windowed => 4,
        Basis::HemisphereVector => 5,
    }
}

/// Slabs of four floats a vertex of `basis` needs on the GPU.
pub(crate) const fn slabs(basis: Basis) -> u32 {
    basis.coefficients_per_vertex().div_ceil(4) as u32
}
/// Format of the grid textures: four words of two f16 each (the GPU layout
/// in the module doc).
pub(crate) const TEXEL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;

/// The per-grid uniform, GPU layout v2 (80 bytes; `Grid` in `grid.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuGrid {
    /// World position of vertex (0, 0, 0); w: 1 for geometry-aware lookups, 0 for trilinear.
    pub origin: [f32; 4],
    /// `basis_u · (nx − 1)/extent_u` (zero with one vertex); w: the normal
    /// offset `h` of the lookup point (world units, 0 for trilinear).
    pub axis_u: [f32; 4],
    /// Same for v; w: the side ramp width `ε` (world units, > 0).
    pub axis_v: [f32; 4],
    /// Same for n; w: the extrapolation `α` (0 for trilinear).
    pub axis_n: [f32; 4],
    /// `(nx, ny, nz, slabs)`.
    pub resolution: [f32; 4],
}

/// A grid packed as the GPU stores it: the uniform and the f16 texels.
#[derive(Clone, Debug, PartialEq)]
pub struct CpuGrid {
    /// The object it belongs to.
    pub object: String,
    /// 3D or 2D.
    pub kind: GridKind,
    /// The basis its texels hold.
    pub basis: Basis,
    /// The uniform.
    pub(crate) params: GpuGrid,
    /// `[nx, ny, nz]`.
    pub resolution: [u32; 3],
    /// f16 bits, RGBA, texel `(i, j, z)` at `((z·ny + j)·nx + i)·4`.
    pub texels: Vec<u16>,
}

/// Errors unless `grid`'s layout is usable: no empty axis, one layer for
/// a 2D grid, one value per vertex, spherical harmonics where `basis`
/// needs them, finite placement.
fn check_layout(grid: &BakedGrid, basis: Basis) -> Result<()> {
    let l = &grid.layout;
    let bad = |m: String| grid_error(&l.object, m);
    let [nx, ny, nz] = l.resolution;
    if nx == 0 || ny == 0 || nz == 0 {
        return Err(bad(format!(
            "resolution {:?} has an empty axis",
            l.resolution
        )));
    }
    if l.kind == GridKind::Planar && nz != 1 {
        return Err(bad(format!(
            "a 2D grid has one vertex along its normal, not {nz}"
        )));
    }
    let count = l.vertex_count();
    if grid.irradiance.len() != count {
        return Err(bad(format!(
            "{} vertex values for a {nx}×{ny}×{nz} grid ({count} vertices)",
            grid.irradiance.len()
        )));
    }
    if basis.needs_sh() && !grid.has_sh() {
        return Err(bad(grid.unavailable(basis).to_string()));
    }
    if !(l.origin.is_finite() && l.extent.is_finite() && l.offset.is_finite())
        || l.basis.iter().any(|b| !b.is_finite())
    {
        return Err(bad(
            "layout (origin, basis, extent, offset) is not finite".into()
        ));
    }
    Ok(())
}

/// The uniform of `grid` for `basis` (see [`GpuGrid`]).
fn grid_uniform(grid: &BakedGrid, basis: Basis) -> Result<GpuGrid> {
    let l = &grid.layout;
    let bad = |m: String| grid_error(&l.object, m);
    let [nx, ny, nz] = l.resolution;
    let axis = |a: usize, n: u32| {
        let e = l.extent[a];
        if n > 1 && e > 0.0 {
            (l.basis[a] * ((n - 1) as f32 / e)).extend(0.0).to_array()
        } else {
            [0.0; 4]
        }
    };
    let i = &grid.interpolation;
    i.validate()
        .map_err(|m| bad(format!("interpolation: {m}")))?;
    let aware = i.filter == GridFilter::GeometryAware;
    let cell = l.min_cell();
    let mut axis_u = axis(0, nx);
    let mut axis_v = axis(1, ny);
    axis_u[3] = if aware { i.normal_offset * cell } else { 0.0 };
    axis_v[3] = (i.side_tolerance * cell).max(f32::MIN_POSITIVE);
    let mut axis_n = axis(2, nz);
    axis_n[3] = if aware { i.extrapolation } else { 0.0 };
    Ok(GpuGrid {
        origin: (l.origin + l.basis[2] * l.offset)
            .extend(if aware { 1.0 } else { 0.0 })
            .to_array(),
        axis_u,
        axis_v,
        axis_n,
        resolution: [nx as f32, ny as f32, nz as f32, slabs(basis) as f32],
    })
}

/// The f16 texels of `grid` for `basis`: its slabs of coefficients, then
/// the metadata slab (valid flag, virtual offset) of each vertex.
fn pack_texels(grid: &BakedGrid, basis: Basis) -> Result<Vec<u16>> {
    let l = &grid.layout;
    let bad = |m: String| grid_error(&l.object, m);
    let [nx, ny, _] = l.resolution;
    let count = l.vertex_count();
    let max = f32::from(f16::MAX);
    let mut texels = vec![0u16; count * (slabs(basis) as usize + 1) * 4];
    let per_slab = count * 4;
    for (v, paper) in grid.irradiance.iter().enumerate() {
        let [i, j, k] = [
            v % nx as usize,
            (v / nx as usize) % ny as usize,
            v / (nx as usize * ny as usize),
        ];
        let values = basis
            .coefficients(paper, grid.sh.get(v))
            .ok_or_else(|| bad(grid.unavailable(basis).to_string()))?;
        for (f, &value) in values.iter().enumerate() {
            if !value.is_finite() || value.abs() > max {
                return Err(bad(format!(
                    "vertex ({i}, {j}, {k}) float {f} is {value}: expected a finite value \
                     within f16 range (±{max})"
                )));
            }
            let s = f / 4;
            let at = s * per_slab + v * 4 + f % 4;
            texels[at] = f16::from_f32(value).to_bits();
        }
        let offset = grid.relocation.get(v).copied().unwrap_or(Vec3::ZERO);
        if !offset.is_finite() || offset.abs().max_element() > max {
            return Err(bad(format!(
                "vertex ({i}, {j}, {k}) virtual offset {offset} is not finite or beyond f16"
            )));
        }
        let valid = grid.state.get(v) == Some(&VertexState::Valid);
        let meta = [f32::from(u8::from(valid)), offset.x, offset.y, offset.z];
        let at = slabs(basis) as usize * per_slab + v * 4;
        for (c, x) in meta.into_iter().enumerate() {
            texels[at + c] = f16::from_f32(x).to_bits();
        }
    }
    Ok(texels)
}

fn grid_error(object: &str, message: String) -> RenderError {
    RenderError::Grid {
        object: object.to_string(),
        message,
    }
}

impl CpuGrid {
    /// Packs `grid` for the `paper` basis (see the module doc); errors name
    /// the object and what is wrong.
    pub fn new(grid: &BakedGrid) -> Result<CpuGrid> {
        CpuGrid::with_basis(grid, Basis::Paper)
    }

    /// Packs `grid` for `basis`; an error when the grid lacks its data.
    pub fn with_basis(grid: &BakedGrid, basis: Basis) -> Result<CpuGrid> {
        let l = &grid.layout;
        check_layout(grid, basis)?;
        let params = grid_uniform(grid, basis)?;
        let texels = pack_texels(grid, basis)?;
        debug_assert_eq!(FLOATS_PER_VERTEX, 54);
        Ok(CpuGrid {
            object: l.object.clone(),
            kind: l.kind,
            basis,
            params,
            resolution: l.resolution,
            texels,
        })
    }

    /// Slabs per vertex.
    pub(crate) fn slabs(&self) -> u32 {
        self.params.resolution[3] as u32
    }

    /// Whether the grid is one vertex deep (2D grids): its lookups weigh
    /// the upper four corners by zero, so the shader leaves them out.
    pub(crate) fn planar(&self) -> bool {
        self.resolution[2] == 1
    }

    /// Whether its lookups extrapolate (`α > 0`, geometry-aware only).
    pub(crate) fn extrapolates(&self) -> bool {
        self.params.axis_n[3] > 0.0
    }

    /// Texture layers per vertex on the GPU: the meta slab and the
    /// coefficient slabs, two slabs a texel (`⌈(S + 1)/2⌉`).
    pub(crate) fn gpu_layers(&self) -> u32 {
        (self.slabs() + 1).div_ceil(2)
    }

    /// Texture size: `nx × ny × (gpu_layers·nz)`.
    pub fn extent(&self) -> wgpu::Extent3d {
        let [nx, ny, nz] = self.resolution;
        wgpu::Extent3d {
            width: nx,
            height: ny,
            depth_or_array_layers: nz * self.gpu_layers(),
        }
    }

    /// The GPU texture's words (module doc, "GPU layout"): texel
    /// `(i, j, t·nz + k)` holds slabs `2t − 1` and `2t` of vertex `(i, j, k)`
    /// as two f16 per word, slab −1 being the meta slab and slabs past the
    /// last zero. The same f16 values as the CPU twin reads.
    pub fn gpu_texels(&self) -> Vec<u32> {
        let [nx, ny, nz] = self.resolution.map(|r| r as usize);
        let slabs = self.slabs() as usize;
        let per_slab = nx * ny * nz * 4;
        let slab = |s: usize| -> Option<&[u16]> {
            // Quad 0 is the meta slab (logical slab S), quad q ≥ 1 is slab q − 1.
            let logical = if s == 0 { slabs } else { s - 1 };
            (s <= slabs).then(|| &self.texels[logical * per_slab..(logical + 1) * per_slab])
        };
        let word = |h: &[u16]| u32::from(h[0]) | (u32::from(h[1]) << 16);
        let mut out = Vec::with_capacity(self.gpu_layers() as usize * per_slab / 2 * 2);
        for t in 0..self.gpu_layers() as usize {
            let (a, b) = (slab(2 * t), slab(2 * t + 1));
            for v in 0..nx * ny * nz {
                for quad in [a, b] {
                    let h = quad.map_or([0; 4], |q| {
                        [q[4 * v], q[4 * v + 1], q[4 * v + 2], q[4 * v + 3]]
                    });
                    out.push(word(&h[0..2]));
                    out.push(word(&h[2..4]));
                }
            }
        }
        out
    }

    /// The grid bound for objects that read none (never sampled: their
    /// pipeline variant has `HAS_GRIDS = false`): one zero vertex.
    pub(crate) fn placeholder() -> CpuGrid {
        CpuGrid {
            object: "(no grid)".into(),
            kind: GridKind::Volume,
            basis: Basis::Paper,
            params: GpuGrid {
                resolution: [1.0, 1.0, 1.0, SLABS as f32],
                ..Default::default()
            },
            resolution: [1, 1, 1],
            texels: vec![0; (SLABS as usize + 1) * 4],
        }
    }

    /// Whether lookups are geometry-aware (`origin.w`).
    pub(crate) fn geometry_aware(&self) -> bool {
        self.params.origin[3] > 0.5
    }

    /// Bytes of the GPU texture.
    pub fn bytes(&self) -> u64 {
        u64::from(self.gpu_layers())
            * self
                .resolution
                .iter()
                .map(|&r| u64::from(r))
                .product::<u64>()
            * 16
    }

    fn texel(&self, i: usize, j: usize, z: usize) -> [f32; 4] {
        let [nx, ny, _] = self.resolution.map(|r| r as usize);
        let at = ((z * ny + j) * nx + i) * 4;
        let t = &self.texels[at..at + 4];
        [0, 1, 2, 3].map(|c| f16::from_bits(t[c]).to_f32())
    }

    /// `grid_vertex_coords` of `grid.wgsl`.
    pub fn vertex_coords(&self, p: Vec3) -> Vec3 {
        let g = &self.params;
        let d = p - Vec3::from_slice(&g.origin[..3]);
        let t = Vec3::new(
            d.dot(Vec3::from_slice(&g.axis_u[..3])),
            d.dot(Vec3::from_slice(&g.axis_v[..3])),
            d.dot(Vec3::from_slice(&g.axis_n[..3])),
        );
        t.clamp(Vec3::ZERO, Vec3::from_slice(&g.resolution[..3]) - Vec3::ONE)
    }

    /// `grid_begin` and `grid_weigh`: the geometry-aware taps of the lookup
    /// at the point `p` with unit normal `n` ([`ivg_grid::interpolation`]),
    /// from the meta slab's f16 validity and offsets.
    pub fn lookup_weights(&self, p: Vec3, n: Vec3) -> LookupWeights {
        let g = &self.params;
        let t = self.vertex_coords(p + n * g.axis_u[3]);
        let step = |a: &[f32; 4]| {
            let v = Vec3::from_slice(&a[..3]);
            let l2 = v.length_squared();
            if l2 > 0.0 { v / l2 } else { Vec3::ZERO }
        };
        let axes = [&g.axis_u, &g.axis_v, &g.axis_n];
        let steps = axes.map(step);
        let meta_z = self.slabs() as usize * self.resolution[2] as usize;
        let [u, v, w] = axes.map(|a| Vec3::from_slice(&a[..3]).normalize_or_zero());
        // A 2D grid's third axis is zero in the uniform: its basis's u × v.
        let w = if w == Vec3::ZERO { u.cross(v) } else { w };
        let lattice = Lattice {
            resolution: self.resolution,
            axes: [u, v, w],
            vertex: |[i, j, k]: [usize; 3]| {
                let m = self.texel(i, j, meta_z + k);
                let position = Vec3::from_slice(&g.origin[..3])
                    + steps[0] * i as f32
                    + steps[1] * j as f32
                    + steps[2] * k as f32
                    + Vec3::new(m[1], m[2], m[3]);
                LatticeVertex {
                    position,
                    valid: m[0] > 0.5,
                }
            },
        };
        let settings = Interpolation {
            filter: GridFilter::GeometryAware,
            normal_offset: 0.0,
            side_tolerance: 1.0,
            extrapolation: g.axis_n[3],
        };
        lookup_weights(&lattice, t, (p, n), &settings, g.axis_v[3])
    }

    /// Slab `s` at the given taps: filtered at `t`, or the weighted corners.
    fn read_slab(&self, taps: &Taps, slab: u32) -> [f32; 4] {
        let weights = match taps {
            Taps::Filtered(t) => return self.slab(*t, slab),
            Taps::Weighted(weights) => weights,
        };
        let z0 = slab as usize * self.resolution[2] as usize;
        let mut out = [0f32; 4];
        for &([i, j, k], w) in &weights.taps {
            if w == 0.0 {
                continue;
            }
            let v = self.texel(i, j, z0 + k);
            for (o, x) in out.iter_mut().zip(v) {
                *o += w * x;
            }
        }
        out
    }

    /// Slab `s` trilinear at `t` (the shader's `grid_layer_at` after plain
    /// `grid_begin`).
    pub fn slab(&self, t: Vec3, slab: u32) -> [f32; 4] {
        let res = self.resolution;
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        let mut w = [0f32; 3];
        for a in 0..3 {
            let f = t[a].floor();
            lo[a] = (f as usize).min(res[a] as usize - 1);
            hi[a] = (lo[a] + 1).min(res[a] as usize - 1);
            w[a] = t[a] - f;
        }
        let z0 = slab as usize * res[2] as usize;
        let mut out = [0f32; 4];
        for (dz, wz) in [(lo[2], 1.0 - w[2]), (hi[2], w[2])] {
            for (dy, wy) in [(lo[1], 1.0 - w[1]), (hi[1], w[1])] {
                for (dx, wx) in [(lo[0], 1.0 - w[0]), (hi[0], w[0])] {
                    let weight = wx * wy * wz;
                    if weight == 0.0 {
                        continue;
                    }
                    let v = self.texel(dx, dy, z0 + dz);
                    for c in 0..4 {
                        out[c] += weight * v[c];
                    }
                }
            }
        }
        out
    }

    /// `grid_hemisphere`: `I_d,c · n` for the three colours.
    fn hemisphere(&self, taps: &Taps, d: u32, n: Vec3) -> Vec3 {
        let s0 = 9 * d / 4;
        let mut f = [0f32; 12];
        for s in 0..3 {
            f[s * 4..s * 4 + 4].copy_from_slice(&self.read_slab(taps, s0 + s as u32));
        }
        let o = (9 * d - 4 * s0) as usize;
        let dot = |at: usize| Vec3::new(f[at], f[at + 1], f[at + 2]).dot(n);
        Vec3::new(dot(o), dot(o + 3), dot(o + 6))
    }

    /// `grid_irradiance`: the reconstruction in the grid's basis at `p` for
    /// the unit normal `n` (irradiance per colour; radiance is `albedo/π`
    /// times this).
    pub fn reconstruct(&self, p: Vec3, n: Vec3) -> Vec3 {
        let taps = if self.geometry_aware() {
            Taps::Weighted(self.lookup_weights(p, n))
        } else {
            Taps::Filtered(self.vertex_coords(p))
        };
        if self.basis == Basis::Paper {
            return self.reconstruct_paper(&taps, n);
        }
        // `grid_coefficients`, then the basis.wgsl function of the basis.
        let mut f = Vec::with_capacity(self.slabs() as usize * 4);
        for s in 0..self.slabs() {
            f.extend_from_slice(&self.read_slab(&taps, s));
        }
        f.truncate(self.basis.coefficients_per_vertex());
        self.basis.irradiance(&f, n)
    }

    /// `grid_irradiance_paper`: the paper's formula at the taps.
    fn reconstruct_paper(&self, taps: &Taps, n: Vec3) -> Vec3 {
        let w = n * n;
        let dx = if n.x >= 0.0 { 0 } else { 1 };
        let dy = if n.y >= 0.0 { 2 } else { 3 };
        let dz = if n.z >= 0.0 { 4 } else { 5 };
        let e = self.hemisphere(taps, dx, n) * w.x
            + self.hemisphere(taps, dy, n) * w.y
            + self.hemisphere(taps, dz, n) * w.z;
        e.max(Vec3::ZERO)
    }
}

/// Where a lookup reads: the cell at vertex coordinates `t` with trilinear
/// weights, or the cell's eight corners with geometry-aware weights (one per
/// lookup, on the stack: the size difference does not matter).
#[allow(clippy::large_enum_variant)]
enum Taps {
    Filtered(Vec3),
    Weighted(LookupWeights),
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use ivg_grid::grid::{DIRECTIONS, irradiance_index};
    use ivg_grid::{GridLayout, VertexState};

    /// A 3×2×2 grid over [0,2]×[0,1]×[0,1]; vertex v's irradiance vectors
    /// are `value(v) · π·δ` (uniform radiance `value(v)`).
    fn uniform_grid(value: impl Fn(usize) -> f32) -> BakedGrid {
        let layout = GridLayout {
            object: "box".into(),
            kind: GridKind::Volume,
            resolution: [3, 2, 2],
            origin: Vec3::ZERO,
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::new(2.0, 1.0, 1.0),
            offset: 0.0,
        };
        let n = layout.vertex_count();
        let irradiance = (0..n)
            .map(|v| {
                let mut f = [0.0; FLOATS_PER_VERTEX];
                for (d, axis) in DIRECTIONS.iter().enumerate() {
                    for c in 0..3 {
                        let i = *axis * std::f32::consts::PI * value(v) * (c + 1) as f32;
                        for e in 0..3 {
                            f[irradiance_index(d, c, e)] = i[e];
                        }
                    }
                }
                f
            })
            .collect();
        BakedGrid::from_values(layout, irradiance, Vec::new()).unwrap()
    }

    /// Uniform radiance L: the paper's formula gives πL·Σ|n_a|³ — exact on
    /// the axes, 1/√3 (42% low) at the diagonals (docs/architecture.md).
    #[test]
    fn uniform_light_gives_the_papers_cubic_weights() {
        let grid = CpuGrid::new(&uniform_grid(|_| 1.0)).unwrap();
        let pi = std::f32::consts::PI;
        let p = Vec3::new(0.7, 0.4, 0.6);
        for n in [Vec3::X, Vec3::NEG_Y, Vec3::Z] {
            let e = grid.reconstruct(p, n);
            assert!((e - Vec3::new(pi, 2.0 * pi, 3.0 * pi)).abs().max_element() < 4e-3);
        }
        let diagonal = Vec3::new(1.0, -1.0, 1.0).normalize();
        let e = grid.reconstruct(p, diagonal);
        assert!((e.x / pi - 1.0 / 3f32.sqrt()).abs() < 1e-3, "{e}");
    }

    /// At a vertex the lookup is that vertex's value; between two it is
    /// linear; outside the grid it is the nearest boundary value.
    #[test]
    fn trilinear_between_vertices_and_clamped_outside() {
        // value = i + 1 (x index), so E_R along +x is π·(i + 1).
        let grid = CpuGrid::new(&uniform_grid(|v| (v % 3) as f32 + 1.0)).unwrap();
        let pi = std::f32::consts::PI;
        let at = |x: f32| grid.reconstruct(Vec3::new(x, 0.5, 0.5), Vec3::X).x / pi;
        assert!((at(0.0) - 1.0).abs() < 1e-3);
        assert!((at(1.0) - 2.0).abs() < 1e-3);
        assert!((at(1.5) - 2.5).abs() < 2e-3);
        assert!((at(-5.0) - 1.0).abs() < 1e-3);
        assert!((at(9.0) - 3.0).abs() < 2e-3);
    }

    /// The geometry-aware CPU twin equals the bake's own lookup
    /// (`BakedGrid::irradiance_at`) to f16 precision, validity and virtual
    /// offsets included.
    #[test]
    fn geometry_aware_twin_matches_the_bake_lookup() {
        let mut baked = uniform_grid(|v| 1.0 + (v % 5) as f32 * 0.25);
        baked.interpolation = ivg_grid::Interpolation::DEFAULT;
        baked.state[1] = VertexState::Filled;
        baked.state[7] = VertexState::Unassigned;
        baked.relocation = (0..12)
            .map(|v| Vec3::new(0.03 * (v % 3) as f32, -0.02, 0.01 * v as f32))
            .collect();
        let grid = CpuGrid::new(&baked).unwrap();
        assert!(grid.geometry_aware());
        for (p, n) in [
            (Vec3::new(0.7, 0.4, 0.6), Vec3::X),
            (
                Vec3::new(1.2, 0.1, 0.9),
                Vec3::new(-1.0, 1.0, 0.5).normalize(),
            ),
            (Vec3::new(1.0, 0.5, 0.5), Vec3::NEG_Z),
            (Vec3::new(2.5, -1.0, 0.5), Vec3::Y),
        ] {
            let gpu_twin = grid.reconstruct(p, n);
            let bake = baked.irradiance_at(p, n, Basis::Paper).unwrap();
            let err = (gpu_twin - bake).abs().max_element();
            assert!(
                err <= 2e-3 * bake.max_element().max(1.0),
                "{p} {n}: {gpu_twin} vs {bake}"
            );
        }
    }

    #[test]
    fn packing_follows_the_documented_layout() {
        let mut baked = uniform_grid(|_| 0.0);
        baked.irradiance[4][53] = 1.5; // vertex (1, 1, 0), float 53: slab 13, channel 1
        let grid = CpuGrid::new(&baked).unwrap();
        let [nx, ny, nz] = grid.resolution.map(|r| r as usize);
        let (i, j, k, s) = (1, 1, 0, 13);
        let at = (((s * nz + k) * ny + j) * nx + i) * 4 + 1;
        assert_eq!(f16::from_bits(grid.texels[at]).to_f32(), 1.5);
        let nonzero = grid.texels[..SLABS as usize * nx * ny * nz * 4]
            .iter()
            .filter(|&&t| f16::from_bits(t).to_f32() != 0.0);
        assert_eq!(nonzero.count(), 1);
        // The meta slab: every vertex valid, no offset.
        let meta = (SLABS as usize * nz) * ny * nx * 4;
        assert_eq!(f16::from_bits(grid.texels[meta]).to_f32(), 1.0);
        // On the GPU: (14 + 1) slabs in 8 layers of two; slab 13 is quad 14,
        // the first of layer 7, channel 1 the high half of its first word.
        assert_eq!(grid.extent().depth_or_array_layers, 8 * 2);
        let words = grid.gpu_texels();
        let (t, q) = (7, 0);
        let word = words[((((t * nz + k) * ny + j) * nx + i) * 4) + 2 * q];
        assert_eq!(f16::from_bits((word >> 16) as u16).to_f32(), 1.5);
        assert_eq!(f16::from_bits(words[0] as u16).to_f32(), 1.0, "meta first");
        // Every other value of layers 1.. is zero (of either sign).
        let halves = |w: u32| [w as u16, (w >> 16) as u16].map(|h| f16::from_bits(h).to_f32());
        let nonzero = words[4 * nx * ny * nz..]
            .iter()
            .flat_map(|&w| halves(w))
            .filter(|&x| x != 0.0);
        assert_eq!(nonzero.count(), 1);
    }
}
