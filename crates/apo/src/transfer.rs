//! Normal transfer: the full scan's normal at a point of the simplified
//! surface.
//!
//! For a point p on the simplified mesh with interpolated normal n, the
//! corresponding full-surface point is the ray hit `p + t·n` with the
//! smallest |t| < d, d the search distance (a small multiple of the
//! simplification's error bound: the full surface lies within it), among
//! hits whose full normal faces the same way (n_full · n > 0). The facing
//! test is what keeps thin parts (a fin, a finger, a fold: two sheets of
//! the full surface within d) from handing one side the other side's
//! normal. Where the ray finds nothing (it leaked through an edge, or the
//! surfaces are far from parallel) the closest full-surface point within d
//! is used, with the same facing test. The returned normal is the full
//! mesh's vertex normals interpolated at the hit, as its renderer would
//! shade it. Queries run over [`crate::index::TriangleBvh`].

use glam::{DVec3, Vec3};
use ivg_scene::Mesh;

use crate::error::{ApoError, Result};
use crate::index::{IndexedTriangle, SurfacePoint, TriangleBvh};
use crate::surface::check_mesh;

/// How the full surface is found from a simplified point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TransferMethod {
    /// Ray along the interpolated normal, then the closest point (default).
    #[default]
    RayThenNearest,
    /// Ray along the interpolated normal only.
    Ray,
    /// Closest point only.
    Nearest,
}

/// Transfer parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferParams {
    /// Search distance d in scene units (see the module doc).
    pub max_distance: f32,
    /// Search method.
    pub method: TransferMethod,
}

impl TransferParams {
    /// d = 2 × the simplification error (meshoptimizer's estimate is of the
    /// typical, not the worst, deviation), at least 1e-4 of the mesh extent.
    pub fn from_error(simplification_error: f32, extent: f32) -> TransferParams {
        TransferParams {
            max_distance: (2.0 * simplification_error).max(1e-4 * extent),
            method: TransferMethod::default(),
        }
    }
}

/// The full mesh indexed for transfer queries.
#[derive(Clone, Debug)]
pub struct Transfer {
    bvh: TriangleBvh,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vec3>,
    /// The full mesh's origin: query points are relative to it.
    pub origin: DVec3,
    /// The parameters queries use.
    pub params: TransferParams,
}

impl Transfer {
    /// Indexes `full` (zero-area triangles are skipped: they carry no surface).
    pub fn new(full: &Mesh, params: TransferParams) -> Result<Transfer> {
        if !(params.max_distance > 0.0 && params.max_distance.is_finite()) {
            return Err(ApoError::param(
                "max_distance",
                params.max_distance,
                "a positive finite distance in scene units",
            ));
        }
        let normals = check_mesh(full)?;
        let tris: Vec<IndexedTriangle> = (0..full.triangles.len())
            .filter_map(|t| {
                let p = full.triangle_positions(t);
                let area2 = (p[1] - p[0]).cross(p[2] - p[0]).length_squared();
                (area2 > 0.0).then_some(IndexedTriangle { p, id: t as u32 })
            })
            .collect();
        if tris.is_empty() {
            return Err(ApoError::EmptyMesh {
                mesh: full.name.clone(),
            });
        }
        Ok(Transfer {
            bvh: TriangleBvh::build(tris),
            triangles: full.triangles.clone(),
            normals,
            origin: full.origin,
            params,
        })
    }

    /// The full mesh's interpolated unit normal at a surface point.
    pub fn full_normal(&self, sp: &SurfacePoint) -> Vec3 {
        let [a, b, c] = self.triangles[sp.triangle as usize].map(|v| self.normals[v as usize]);
        (a * sp.bary.x + b * sp.bary.y + c * sp.bary.z).normalize_or(a)
    }

    /// The full surface point for point `p` (relative to the full mesh's
    /// origin, see `Transfer::offset_from`) with unit normal `n`
    /// (module doc), or `None` when nothing facing `n` lies within the distance.
    pub fn find(&self, p: Vec3, n: Vec3) -> Option<SurfacePoint> {
        let d = self.params.max_distance;
        let facing = |sp: &SurfacePoint| self.full_normal(sp).dot(n) > 0.0;
        let ray = || self.bvh.ray_closest_to(p, n, 0.0, d, facing);
        let nearest = || self.bvh.closest_point(p, d).filter(facing);
        match self.params.method {
            TransferMethod::RayThenNearest => ray().or_else(nearest),
            TransferMethod::Ray => ray(),
            TransferMethod::Nearest => nearest(),
        }
    }

    /// The full mesh's normal for simplified point `p` with unit normal `n`.
    pub fn normal_at(&self, p: Vec3, n: Vec3) -> Option<Vec3> {
        self.find(p, n).map(|sp| self.full_normal(&sp))
    }

    /// The offset that takes positions relative to `mesh`'s origin to
    /// positions relative to the full mesh's (zero when they share one, as
    /// a mesh and its simplification do).
    pub(crate) fn offset_from(&self, mesh: &Mesh) -> Vec3 {
        (mesh.origin - self.origin).as_vec3()
    }

    /// Bytes held by the index.
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes()
            + self.triangles.len() * std::mem::size_of::<[u32; 3]>()
            + self.normals.len() * std::mem::size_of::<Vec3>()
    }
}
