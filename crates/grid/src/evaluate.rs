//! Evaluating grids at points: what the renderer's lookup returns at a
//! point and shading normal, on the CPU.
//!
//! - [`BakedGrid::irradiance_at`]: one grid, at one point — the grid's data
//!   interpolated with its own lookup ([`crate::interpolation`], the taps
//!   [`BakedGrid::lookup_taps`] gives) and reconstructed in a basis; the
//!   render crate's `grid.wgsl` computes the same, and its tests compare
//!   the two.
//! - [`grid_estimates`]: a grid set at surface points of a scene
//!   ([`Probe`]s). Probe `i` on object `o` reads the grid the object→grid
//!   rule gives `o` ([`crate::assign`]: its own, else the enclosing 3D grid
//!   the renderer lends it, else none, which gives zero as the renderer
//!   gives no indirect light). Storage precision: at [`Precision::F16`]
//!   every stored value (the paper's 54 and the SH 27) is first rounded to
//!   f16 as a grid file of that precision stores it; [`Precision::F32`]
//!   uses them as baked.

use glam::Vec3;
use half::f16;
use ivg_scene::Scene;

use crate::assign::{grid_sources, world_bounds};
use crate::basis::Basis;
use crate::error::{GridError, Result};
use crate::file::Precision;
use crate::grid::{BakedGrid, FLOATS_PER_VERTEX, SH_FLOATS, VertexState};
use crate::interpolation::{
    GridFilter, Interpolation, Lattice, LatticeVertex, MAX_TAPS, cell_corners, lookup_weights,
};

/// A point on a gridded surface, where grids are evaluated and the accuracy
/// instrument's reference is traced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    /// World position on the surface.
    pub point: Vec3,
    /// Unit shading normal (what the renderer shades with).
    pub normal: Vec3,
    /// Unit geometric normal of the triangle, on the lit side.
    pub geometric_normal: Vec3,
    /// Index of the object in `scene.objects`.
    pub object: usize,
}

/// The irradiance (RGB) each probe gets from `grids` (module doc).
pub fn grid_estimates(
    scene: &Scene,
    grids: &[BakedGrid],
    probes: &[Probe],
    basis: Basis,
    precision: Precision,
) -> Result<Vec<Vec3>> {
    let stored: Vec<BakedGrid> = match precision {
        Precision::F32 => grids.to_vec(),
        Precision::F16 => grids.iter().map(rounded_to_f16).collect(),
    };
    let objects: Vec<(&str, (Vec3, Vec3))> = scene
        .objects
        .iter()
        .map(|o| (o.name.as_str(), world_bounds(o)))
        .collect();
    let by_object: Vec<Option<&BakedGrid>> = grid_sources(&objects, &stored)
        .into_iter()
        .map(|s| s.grid().map(|i| &stored[i]))
        .collect();
    probes
        .iter()
        .map(|p| match by_object.get(p.object).copied().flatten() {
            Some(grid) => grid.irradiance_at(p.point, p.normal, basis),
            None => Ok(Vec3::ZERO),
        })
        .collect()
}

/// `grid` with its stored values rounded to f16 and back.
fn rounded_to_f16(grid: &BakedGrid) -> BakedGrid {
    let round = |x: &mut f32| *x = f16::from_f32(*x).to_f32();
    let mut g = grid.clone();
    g.irradiance.iter_mut().flatten().for_each(round);
    g.sh.iter_mut().flatten().for_each(round);
    g
}

impl BakedGrid {
    /// Vertex coordinates of `p`, as the renderer computes them
    /// (`CpuGrid::vertex_coords` in the render crate): `t_a = (p − o)·b_a ·
    /// (n_a − 1)/extent_a` with `o = origin + n·offset` (0 on an axis with one
    /// vertex or no extent), clamped to `[0, n_a − 1]`.
    pub fn vertex_coords(&self, p: Vec3) -> Vec3 {
        let l = &self.layout;
        let d = p - (l.origin + l.basis[2] * l.offset);
        let res = l.resolution;
        let t = Vec3::from_array(std::array::from_fn(|a| {
            let (n, e) = (res[a], l.extent[a]);
            if n > 1 && e > 0.0 {
                d.dot(l.basis[a] * ((n - 1) as f32 / e))
            } else {
                0.0
            }
        }));
        t.clamp(
            Vec3::ZERO,
            Vec3::from_array(res.map(|r| r as f32)) - Vec3::ONE,
        )
    }

    /// Irradiance per colour at `point` for the unit `normal`, reconstructed
    /// with `basis` from the grid's data interpolated as the renderer does,
    /// in f32, with the grid's own [`BakedGrid::interpolation`] (points
    /// outside read the nearest boundary values). An error when the grid
    /// lacks the data the basis needs.
    pub fn irradiance_at(&self, point: Vec3, normal: Vec3, basis: Basis) -> Result<Vec3> {
        self.irradiance_with(point, normal, basis, &self.interpolation)
    }

    /// [`BakedGrid::irradiance_at`] with `interpolation` instead of the
    /// grid's own (for comparisons).
    pub fn irradiance_with(
        &self,
        point: Vec3,
        normal: Vec3,
        basis: Basis,
        interpolation: &Interpolation,
    ) -> Result<Vec3> {
        let mut paper = [0.0f32; FLOATS_PER_VERTEX];
        let mut sh = [0.0f32; SH_FLOATS];
        for (v, weight) in self.lookup_taps(point, normal, interpolation) {
            if weight == 0.0 {
                continue;
            }
            for (o, x) in paper.iter_mut().zip(&self.irradiance[v]) {
                *o += weight * x;
            }
            if let Some(s) = self.sh.get(v) {
                for (o, x) in sh.iter_mut().zip(s) {
                    *o += weight * x;
                }
            }
        }
        let coefficients = basis
            .coefficients(&paper, self.has_sh().then_some(&sh))
            .ok_or_else(|| self.unavailable(basis))?;
        Ok(basis.irradiance(&coefficients, normal))
    }

    /// Where vertex `v` was baked: its lattice position plus its virtual
    /// offset ([`BakedGrid::relocation`]).
    pub fn baked_position(&self, v: usize) -> Vec3 {
        let [nx, ny, _] = self.layout.resolution.map(|r| r as usize);
        let p = self.layout.position(
            (v % nx) as u32,
            ((v / nx) % ny) as u32,
            (v / (nx * ny)) as u32,
        );
        p + self.relocation.get(v).copied().unwrap_or(Vec3::ZERO)
    }

    /// The `(vertex index, weight)` taps of the lookup at `point` with unit
    /// `normal` ([`crate::interpolation`]: the eight cell corners, then the
    /// vertices an extrapolation reads; trilinear weights for
    /// [`GridFilter::Trilinear`]).
    pub fn lookup_taps(
        &self,
        point: Vec3,
        normal: Vec3,
        interpolation: &Interpolation,
    ) -> [(usize, f32); MAX_TAPS] {
        let res = self.layout.resolution;
        let index = |[i, j, k]: [usize; 3]| i + res[0] as usize * (j + res[1] as usize * k);
        if interpolation.filter != GridFilter::GeometryAware {
            let (idx, trilinear) = cell_corners(self.vertex_coords(point), res);
            let mut taps = [(0, 0.0); MAX_TAPS];
            for c in 0..8 {
                taps[c] = (index(idx[c]), trilinear[c]);
            }
            return taps;
        }
        let cell = self.layout.min_cell();
        let lookup = point + normal * (interpolation.normal_offset * cell);
        let lattice = Lattice {
            resolution: res,
            axes: self.layout.basis,
            vertex: |i: [usize; 3]| LatticeVertex {
                position: self.baked_position(index(i)),
                valid: self.state.get(index(i)) == Some(&VertexState::Valid),
            },
        };
        let w = lookup_weights(
            &lattice,
            self.vertex_coords(lookup),
            (point, normal),
            interpolation,
            cell,
        );
        w.taps.map(|(i, weight)| (index(i), weight))
    }

    /// The error for a basis this grid cannot reconstruct.
    pub fn unavailable(&self, basis: Basis) -> GridError {
        GridError::BasisUnavailable {
            object: self.layout.object.clone(),
            basis: basis.name(),
            available: self
                .bases()
                .iter()
                .map(|b| b.name())
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}
