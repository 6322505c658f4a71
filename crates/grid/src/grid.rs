//! Grid layouts: where the vertices of an object's 3D or 2D grid lie, and
//! the per-vertex data a bake produces.
//!
//! Layout (both kinds): a grid has `resolution = [nx, ny, nz]` vertices
//! (`nz = 1` for a 2D grid), an `origin` (world position of vertex 0), an
//! orthonormal `basis = [u, v, n]`, `extent = [eu, ev, en]` (edge lengths
//! along the basis, `en = 0` for 2D) and a normal `offset`. Vertex `(i, j, k)`
//! has linear index `i + nx·(j + ny·k)` and lies at
//!
//! ```text
//! p(i,j,k) = origin + u·eu·i/(nx−1) + v·ev·j/(ny−1) + n·en·k/(nz−1) + n·offset
//! ```
//!
//! (a term is zero when its axis has one vertex).
//! - [`GridSpec::Volume`]: `basis` = world axes, `origin` = the object's world
//!   bounds' min corner − margin, `extent` = bounds size + 2·margin, offset 0.
//! - [`GridSpec::Planar`]: `n` = the facing axis (or the area-weighted mean
//!   face normal for `auto`), `u` = the world axis (Y, or Z when `n` is
//!   nearly ±Y) made orthogonal to `n`, `v = n × u`; the rectangle spans the
//!   object's vertices projected on `u` and `v`, at the object's front-most
//!   `n` level; vertices are displaced along `n` by `offset` (default
//!   `offset_fraction × min(cell edge)`) so they sit in front of the surface
//!   rather than on it.
//!
//! Per vertex, a bake stores the six hemisphere irradiance vectors
//! `I_δ,c = ∫_{ω·δ>0} L_c(p, ω) ω dω` (docs/architecture.md) as 54 floats, index
//! `(d·3 + c)·3 + e` with direction `d` in `[+x, −x, +y, −y, +z, −z]`, colour
//! `c` in `[R, G, B]` and vector component `e` in `[x, y, z]`.

use glam::Vec3;
use ivg_scene::scene::MAX_GRID_RESOLUTION;
use ivg_scene::{GridSize, GridSpec, Object};

use crate::error::{GridError, Result};
use crate::interpolation::Interpolation;

/// The six hemisphere directions, in storage order.
pub const DIRECTIONS: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

/// Names of the six directions, in storage order.
pub(crate) const DIRECTION_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// Floats per vertex: 6 directions × 3 colours × 3 components.
pub const FLOATS_PER_VERTEX: usize = 54;

/// SH coefficients per colour (bands 0, 1, 2).
pub const SH_COEFFICIENTS: usize = 9;
/// SH floats per vertex: 9 coefficients × RGB, index `k·3 + c`
/// ([`crate::basis`]).
pub const SH_FLOATS: usize = SH_COEFFICIENTS * 3;

/// Index of `(direction, colour, component)` in a vertex's 54 floats.
pub const fn irradiance_index(direction: usize, colour: usize, component: usize) -> usize {
    (direction * 3 + colour) * 3 + component
}

/// Which kind of grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridKind {
    /// A 3D grid (trilinear lookup).
    Volume,
    /// A 2D grid over a plane (bilinear lookup).
    Planar,
}

/// Where a grid's vertices lie (see the module doc for the formula).
#[derive(Clone, Debug, PartialEq)]
pub struct GridLayout {
    /// The object the grid belongs to.
    pub object: String,
    /// 3D or 2D.
    pub kind: GridKind,
    /// Vertices per axis (`[nu, nv, 1]` for 2D).
    pub resolution: [u32; 3],
    /// World position of vertex 0 before the offset.
    pub origin: Vec3,
    /// Orthonormal axes `[u, v, n]`.
    pub basis: [Vec3; 3],
    /// Edge lengths along the axes.
    pub extent: Vec3,
    /// Displacement along `n` (2D grids).
    pub offset: f32,
}

/// State of a baked vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexState {
    /// Baked: its back-face ratio is at or below the threshold.
    Valid,
    /// Invalid (mostly back faces), given the average of its neighbours.
    Filled,
    /// Invalid and no valid vertex reaches it: all zeros.
    Unassigned,
}

impl VertexState {
    /// The value stored in grid files: valid 1, filled 2, unassigned 0.
    pub fn code(self) -> u32 {
        match self {
            VertexState::Unassigned => 0,
            VertexState::Valid => 1,
            VertexState::Filled => 2,
        }
    }

    /// The inverse of [`VertexState::code`].
    pub(crate) fn from_code(c: u32) -> Option<VertexState> {
        match c {
            0 => Some(VertexState::Unassigned),
            1 => Some(VertexState::Valid),
            2 => Some(VertexState::Filled),
            _ => None,
        }
    }
}

/// A baked grid: layout and per-vertex data, indexed as in the module doc.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedGrid {
    /// Where the vertices lie.
    pub layout: GridLayout,
    /// Sphere samples per vertex.
    pub samples_per_vertex: u32,
    /// 54 floats per vertex (W·m⁻² in the scene's radiance units × sr).
    pub irradiance: Vec<[f32; FLOATS_PER_VERTEX]>,
    /// Per vertex, the SH L2 projection of the incident radiance (27 floats,
    /// [`crate::basis`]); empty for grids read from version-1 files.
    pub sh: Vec<[f32; SH_FLOATS]>,
    /// Per vertex and direction δ: the standard error of `I_δ · δ`, mean over RGB.
    pub std_error: Vec<[f32; 6]>,
    /// Per vertex: fraction of its rays whose first hit was a back face.
    pub backface_ratio: Vec<f32>,
    /// Per vertex: valid, filled or unassigned.
    pub state: Vec<VertexState>,
    /// Per vertex: where it was baked minus its lattice position (world
    /// units; the bake's relocation); empty when no vertex moved (and for
    /// files written before relocation).
    pub relocation: Vec<Vec3>,
    /// How the renderer interpolates this grid ([`crate::interpolation`]).
    pub interpolation: Interpolation,
    /// The bake's `emissive_direct` setting: with `PerFrame`
    /// the grid holds no direct light of emitters that qualify
    /// ([`ivg_scene::area_light`]), and the renderer draws it; `Baked` for
    /// files written before the setting.
    pub emissive_direct: ivg_scene::EmissiveDirect,
}

impl BakedGrid {
    /// A grid holding the given per-vertex values (`sh` empty or one entry
    /// per vertex), as data from outside a bake arrives (an analytic field,
    /// an import, a test): every vertex valid, no error estimate, no
    /// relocation, one sample per vertex, read trilinearly, emitters' direct
    /// light included. `None` when a count does not match the layout.
    pub fn from_values(
        layout: GridLayout,
        irradiance: Vec<[f32; FLOATS_PER_VERTEX]>,
        sh: Vec<[f32; SH_FLOATS]>,
    ) -> Option<BakedGrid> {
        let n = layout.vertex_count();
        if irradiance.len() != n || !(sh.is_empty() || sh.len() == n) {
            return None;
        }
        Some(BakedGrid {
            layout,
            samples_per_vertex: 1,
            irradiance,
            sh,
            std_error: vec![[0.0; 6]; n],
            backface_ratio: vec![0.0; n],
            state: vec![VertexState::Valid; n],
            relocation: Vec::new(),
            interpolation: Interpolation::TRILINEAR,
            emissive_direct: ivg_scene::EmissiveDirect::Baked,
        })
    }
}

impl AsRef<GridLayout> for GridLayout {
    fn as_ref(&self) -> &GridLayout {
        self
    }
}

impl AsRef<GridLayout> for BakedGrid {
    fn as_ref(&self) -> &GridLayout {
        &self.layout
    }
}

/// Copies of `grids` that the renderer reads with `interpolation`: one bake
/// looked up several ways (the leak and filter studies).
pub fn with_interpolation(grids: &[BakedGrid], interpolation: Interpolation) -> Vec<BakedGrid> {
    grids
        .iter()
        .cloned()
        .map(|mut g| {
            g.interpolation = interpolation;
            g
        })
        .collect()
}

impl GridLayout {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.resolution.iter().map(|&r| r as usize).product()
    }

    /// World position of vertex `(i, j, k)`.
    pub fn position(&self, i: u32, j: u32, k: u32) -> Vec3 {
        let frac = |x: u32, n: u32| {
            if n > 1 {
                x as f32 / (n - 1) as f32
            } else {
                0.0
            }
        };
        let [nx, ny, nz] = self.resolution;
        self.origin
            + self.basis[0] * (self.extent.x * frac(i, nx))
            + self.basis[1] * (self.extent.y * frac(j, ny))
            + self.basis[2] * (self.extent.z * frac(k, nz) + self.offset)
    }

    /// The smallest cell edge (over axes with more than one vertex; 0 when none).
    pub fn min_cell(&self) -> f32 {
        let cell = (0..3)
            .filter(|&a| self.resolution[a] > 1 && self.extent[a] > 0.0)
            .map(|a| self.extent[a] / (self.resolution[a] - 1) as f32)
            .fold(f32::INFINITY, f32::min);
        if cell.is_finite() { cell } else { 0.0 }
    }

    /// World positions of all vertices in index order.
    pub fn positions(&self) -> Vec<Vec3> {
        let [nx, ny, nz] = self.resolution;
        let mut out = Vec::with_capacity(self.vertex_count());
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    out.push(self.position(i, j, k));
                }
            }
        }
        out
    }

    /// The layout an object's grid spec asks for; `offset_fraction` sets the
    /// default 2D offset, `max_vertices` bounds the grid's size.
    pub fn for_object(
        object: &Object,
        spec: &GridSpec,
        offset_fraction: f32,
        max_vertices: u64,
    ) -> Result<GridLayout> {
        let bad = |message: String| GridError::InvalidGrid {
            object: object.name.clone(),
            message,
        };
        let mesh = &object.mesh;
        if mesh.triangles.is_empty() || mesh.positions.is_empty() {
            return Err(GridError::EmptyMesh {
                object: object.name.clone(),
            });
        }
        match spec {
            GridSpec::Volume { resolution, margin } => {
                volume_layout(object, resolution, *margin, max_vertices).map_err(bad)
            }
            GridSpec::Planar {
                resolution,
                facing,
                offset,
            } => {
                let n = match facing.axis() {
                    Some(n) => n,
                    None => mean_face_normal(mesh).ok_or_else(|| {
                        bad("`auto` facing: the mean face normal is zero (not a plane?)".into())
                    })?,
                };
                let size = (resolution, max_vertices);
                planar_layout(object, size, n, *offset, offset_fraction).map_err(bad)
            }
        }
    }

    /// The cell edges along the axes that have more than one vertex (scene
    /// units): `extent_a / (n_a − 1)`.
    pub fn cell_edges(&self) -> Vec<f32> {
        (0..3)
            .filter(|&a| self.resolution[a] > 1)
            .map(|a| self.extent[a] / (self.resolution[a] - 1) as f32)
            .collect()
    }

    /// How elongated the cells are: the longest cell edge over the shortest
    /// (1 for square cells; 1 when an axis has no extent).
    pub fn cell_aspect(&self) -> f32 {
        let edges = self.cell_edges();
        let long = edges.iter().copied().fold(0.0, f32::max);
        let short = edges.iter().copied().fold(f32::INFINITY, f32::min);
        if short > 0.0 && short.is_finite() {
            long / short
        } else {
            1.0
        }
    }

    /// The layout in words: `"32 across × 16 up, cells 0.19 × 0.20 m"` for
    /// a wall (`"along x"`, `"along z"` on floors and ceilings), `"8 × 16 ×
    /// 8 (x, y, z), cells 0.10 × 0.11 × 0.10 m"` for a 3D grid.
    pub fn describe(&self) -> String {
        let [a, b, c] = self.resolution;
        let cells = self
            .cell_edges()
            .iter()
            .map(|e| format!("{e:.2}"))
            .collect::<Vec<_>>()
            .join(" × ");
        match self.kind {
            GridKind::Volume => format!("{a} × {b} × {c} (x, y, z), cells {cells} m"),
            GridKind::Planar if is_wall(self.basis[2]) => {
                format!("{a} across × {b} up, cells {cells} m")
            }
            GridKind::Planar => format!("{a} along x × {b} along z, cells {cells} m"),
        }
    }
}

/// Cells more elongated than this draw a warning: their noise smears along
/// the long edge as streaks ([`GridLayout::cell_aspect`]).
pub const MAX_CELL_ASPECT: f32 = 2.0;

impl GridLayout {
    /// The warning for cells more than [`MAX_CELL_ASPECT`]:1 elongated,
    /// naming the object; `None` for cells near square.
    pub fn elongation_warning(&self) -> Option<String> {
        let aspect = self.cell_aspect();
        (aspect > MAX_CELL_ASPECT).then(|| {
            let hint = match self.kind {
                GridKind::Planar => "give `resolution` across, then up, in proportion to the sides, or `cell`",
                GridKind::Volume => "give `resolution` in proportion to the sides, or `cell`",
            };
            format!(
                "object `{}`: its grid's cells are {aspect:.1}:1 elongated ({}): noise smears along \
                 the long edge as streaks; {hint}",
                self.object,
                self.describe()
            )
        })
    }
}

/// Refuses a resolution with an axis outside `2..=MAX_GRID_RESOLUTION` or
/// more than `max_vertices` vertices (the message, for an invalid-grid error).
fn check_resolution<const N: usize>(
    size: &GridSize<N>,
    r: [u32; N],
    max_vertices: u64,
) -> std::result::Result<(), String> {
    let asked = match size {
        GridSize::Vertices(_) => format!("resolution {r:?}"),
        GridSize::Cell(c) => format!("cell {c} gives resolution {r:?}, which"),
    };
    if r.iter().any(|&n| !(2..=MAX_GRID_RESOLUTION).contains(&n)) {
        return Err(format!(
            "{asked}: each axis must be 2..={MAX_GRID_RESOLUTION}"
        ));
    }
    let total: u64 = r.iter().map(|&n| u64::from(n)).product();
    if total > max_vertices {
        return Err(format!(
            "{asked} has {total} vertices, more than the limit of {max_vertices}"
        ));
    }
    Ok(())
}

/// A 3D grid over the object's world bounds grown by `margin`.
fn volume_layout(
    object: &Object,
    size: &GridSize<3>,
    margin: f32,
    max_vertices: u64,
) -> std::result::Result<GridLayout, String> {
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(format!("margin {margin} must be finite and ≥ 0"));
    }
    let mesh = &object.mesh;
    let shift = mesh.origin.as_vec3();
    let b = mesh.bounds();
    let lo = b.min + shift - Vec3::splat(margin);
    let hi = b.max + shift + Vec3::splat(margin);
    let extent = hi - lo;
    if !(lo.is_finite() && extent.is_finite()) {
        return Err("bounds are not finite".into());
    }
    let resolution = size.vertices(extent.to_array());
    check_resolution(size, resolution, max_vertices)?;
    Ok(GridLayout {
        object: object.name.clone(),
        kind: GridKind::Volume,
        resolution,
        origin: lo,
        basis: [Vec3::X, Vec3::Y, Vec3::Z],
        extent,
        offset: 0.0,
    })
}

/// The normalised sum of the mesh's face normals (area-weighted), `None`
/// when it is zero.
fn mean_face_normal(mesh: &ivg_scene::Mesh) -> Option<Vec3> {
    let mut sum = Vec3::ZERO;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle_positions(t);
        sum += (b - a).cross(c - a);
    }
    sum.try_normalize()
}

/// Whether a plane facing `n` is a wall (its axes read across, then up)
/// rather than a floor or ceiling (along x, then z).
fn is_wall(n: Vec3) -> bool {
    n.y.abs() < 0.9
}

/// The plane's first two axes (module doc): on a wall, `u` runs across
/// (left to right for a person facing it) and `v` up; on a floor or
/// ceiling, `u` along x and `v` along z (up to sign: `[u, v, n]` stays
/// right-handed, `v = n × u`).
pub fn plane_axes(n: Vec3) -> (Vec3, Vec3) {
    let u = if is_wall(n) {
        Vec3::Y.cross(n).normalize()
    } else {
        (Vec3::X - n * n.x).normalize()
    };
    (u, n.cross(u))
}

/// A 2D grid facing `n` over the object's world extent along the plane's
/// axes, `offset` above its highest point (default: `offset_fraction` of a
/// cell).
fn planar_layout(
    object: &Object,
    (size, max_vertices): (&GridSize<2>, u64),
    n: Vec3,
    offset: Option<f32>,
    offset_fraction: f32,
) -> std::result::Result<GridLayout, String> {
    let mesh = &object.mesh;
    let shift = mesh.origin.as_vec3();
    let (u, v) = plane_axes(n);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &p in &mesh.positions {
        let w = p + shift;
        let q = Vec3::new(w.dot(u), w.dot(v), w.dot(n));
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let extent = Vec3::new(hi.x - lo.x, hi.y - lo.y, 0.0);
    if !(extent.x > 0.0 && extent.y > 0.0 && extent.is_finite()) {
        return Err(format!(
            "the object spans {} × {} along the plane's axes; a 2D grid needs both > 0",
            extent.x, extent.y
        ));
    }
    let resolution = size.vertices([extent.x, extent.y]);
    check_resolution(size, resolution, max_vertices)?;
    let cell = (extent.x / (resolution[0] - 1) as f32).min(extent.y / (resolution[1] - 1) as f32);
    let offset = match offset {
        Some(o) if o.is_finite() => o,
        Some(o) => return Err(format!("offset {o} must be finite")),
        None => offset_fraction * cell,
    };
    Ok(GridLayout {
        object: object.name.clone(),
        kind: GridKind::Planar,
        resolution: [resolution[0], resolution[1], 1],
        origin: u * lo.x + v * lo.y + n * hi.z,
        basis: [u, v, n],
        extent,
        offset,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use ivg_scene::{DetailSpec, Mesh, PlaneFacing};

    fn floor() -> Object {
        Object {
            name: "floor".into(),
            source: None,
            mesh: Mesh {
                name: "floor".into(),
                positions: vec![
                    Vec3::new(0.0, 1.0, 0.0),
                    Vec3::new(4.0, 1.0, 0.0),
                    Vec3::new(4.0, 1.0, 2.0),
                    Vec3::new(0.0, 1.0, 2.0),
                ],
                triangles: vec![[0, 2, 1], [0, 3, 2]],
                material_ids: vec![0, 0],
                ..Mesh::default()
            },
            grid: None,
            detail: DetailSpec::default(),
            simplify: None,
            surface: None,
            scan: None,
        }
    }

    #[test]
    fn planar_grid_spans_the_plane_and_is_offset_along_its_normal() {
        let spec = GridSpec::Planar {
            resolution: GridSize::Vertices([5, 3]),
            facing: PlaneFacing::Auto,
            offset: None,
        };
        let g = GridLayout::for_object(&floor(), &spec, 0.25, 1 << 20).unwrap();
        assert!((g.basis[2] - Vec3::Y).length() < 1e-6);
        // A floor: u along x (4 long, 5 vertices), v along z (2 long, 3
        // vertices): 1 × 1 cells, offset 0.25.
        assert!((g.basis[0] - Vec3::X).length() < 1e-6 && g.basis[1].z.abs() > 0.999);
        assert!((g.offset - 0.25).abs() < 1e-6);
        let p = g.positions();
        assert_eq!(p.len(), 15);
        assert!(p.iter().all(|q| (q.y - 1.25).abs() < 1e-6));
        let (lo, hi) = p
            .iter()
            .fold((Vec3::splat(9.0), Vec3::splat(-9.0)), |(a, b), &q| {
                (a.min(q), b.max(q))
            });
        assert!((lo - Vec3::new(0.0, 1.25, 0.0)).length() < 1e-5, "{lo}");
        assert!((hi - Vec3::new(4.0, 1.25, 2.0)).length() < 1e-5, "{hi}");
    }

    #[test]
    fn volume_grid_is_bounds_plus_margin_and_sizes_are_checked() {
        let spec = GridSpec::Volume {
            resolution: GridSize::Vertices([2, 3, 4]),
            margin: 0.5,
        };
        let g = GridLayout::for_object(&floor(), &spec, 0.25, 1 << 20).unwrap();
        assert_eq!(g.position(0, 0, 0), Vec3::new(-0.5, 0.5, -0.5));
        assert_eq!(g.position(1, 2, 3), Vec3::new(4.5, 1.5, 2.5));
        assert_eq!(g.vertex_count(), 24);
        for r in [[0, 2, 2], [1, 2, 2], [4096, 2, 2]] {
            let spec = GridSpec::Volume {
                resolution: GridSize::Vertices(r),
                margin: 0.0,
            };
            let e = GridLayout::for_object(&floor(), &spec, 0.25, 1 << 20).unwrap_err();
            assert!(
                e.to_string().contains("floor") && e.to_string().contains("resolution"),
                "{e}"
            );
        }
        let huge = GridSpec::Volume {
            resolution: GridSize::Vertices([2048, 2048, 2048]),
            margin: 0.0,
        };
        let e = GridLayout::for_object(&floor(), &huge, 0.25, 1 << 22).unwrap_err();
        assert!(e.to_string().contains("limit"), "{e}");
        let mut empty = floor();
        empty.mesh.triangles.clear();
        assert!(matches!(
            GridLayout::for_object(&empty, &spec, 0.25, 1 << 20),
            Err(GridError::EmptyMesh { .. })
        ));
    }

    /// A 6 m × 3 m wall standing in the x–y plane at z = 0, facing `facing`.
    fn wall(facing: Vec3) -> Object {
        let mut o = floor();
        o.name = "wall".into();
        o.mesh.positions = vec![
            Vec3::new(-3.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(3.0, 3.0, 0.0),
            Vec3::new(-3.0, 3.0, 0.0),
        ];
        o.mesh.triangles = if facing.z > 0.0 {
            vec![[0, 1, 2], [0, 2, 3]]
        } else {
            vec![[0, 2, 1], [0, 3, 2]]
        };
        o
    }

    /// A wall's `[32, 16]` reads across, then up, whichever way it faces:
    /// 32 vertices along its 6 m, 16 up its 3 m, and `u` runs left to right
    /// for a person facing it.
    #[test]
    fn a_walls_resolution_is_across_then_up() {
        let spec = GridSpec::Planar {
            resolution: GridSize::Vertices([32, 16]),
            facing: PlaneFacing::Auto,
            offset: None,
        };
        for facing in [Vec3::Z, Vec3::NEG_Z] {
            let g = GridLayout::for_object(&wall(facing), &spec, 0.25, 1 << 20).unwrap();
            assert!((g.basis[2] - facing).length() < 1e-6);
            assert!((g.extent.x - 6.0).abs() < 1e-5 && (g.extent.y - 3.0).abs() < 1e-5);
            assert!((g.basis[1] - Vec3::Y).length() < 1e-6, "v is up");
            // Facing the wall (looking along −n, up +y), right is up × n.
            let right = Vec3::Y.cross(facing);
            assert!((g.basis[0] - right).length() < 1e-6, "u runs left to right");
            assert_eq!(g.describe(), "32 across × 16 up, cells 0.19 × 0.20 m");
            assert!(g.cell_aspect() < 1.1 && g.elongation_warning().is_none());
        }
        // The old reading (up first) gives cells 0.40 wide and 0.10 tall.
        let tall = GridSpec::Planar {
            resolution: GridSize::Vertices([16, 32]),
            facing: PlaneFacing::Auto,
            offset: None,
        };
        let g = GridLayout::for_object(&wall(Vec3::Z), &tall, 0.25, 1 << 20).unwrap();
        assert!(g.cell_aspect() > MAX_CELL_ASPECT, "{}", g.cell_aspect());
        let w = g.elongation_warning().unwrap();
        assert!(
            w.contains("`wall`") && w.contains("4.1:1") && w.contains("16 across × 32 up"),
            "{w}"
        );
    }

    /// A cell size gives every axis `⌈extent / cell⌉ + 1` vertices (at
    /// least 2), so no cell is longer than asked.
    #[test]
    fn cell_sizes_derive_resolutions_from_the_extent() {
        let planar = GridSpec::Planar {
            resolution: GridSize::Cell(0.25),
            facing: PlaneFacing::Auto,
            offset: None,
        };
        let g = GridLayout::for_object(&wall(Vec3::Z), &planar, 0.25, 1 << 20).unwrap();
        assert_eq!(g.resolution, [25, 13, 1]);
        assert!(g.cell_edges().iter().all(|&e| e <= 0.25 + 1e-6));
        let volume = GridSpec::Volume {
            resolution: GridSize::Cell(0.3),
            margin: 0.5,
        };
        // The floor's bounds are 4 × 0 × 2, grown to 5 × 1 × 3.
        let g = GridLayout::for_object(&floor(), &volume, 0.25, 1 << 20).unwrap();
        assert_eq!(g.resolution, [18, 5, 11]);
        // An exact multiple stays exact; a flat axis still gets 2 vertices.
        assert_eq!(GridSize::Cell(0.5).vertices([2.0, 0.0, 1.5]), [5, 2, 4]);
        let tiny = GridSpec::Volume {
            resolution: GridSize::Cell(1e-4),
            margin: 0.5,
        };
        let e = GridLayout::for_object(&floor(), &tiny, 0.25, 1 << 22).unwrap_err();
        assert!(
            e.to_string().contains("cell 0.0001 gives resolution"),
            "{e}"
        );
    }
}
