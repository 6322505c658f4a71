//! obvhs's own triangle test over the tracer's BVH, for benchmarks only.

use glam::{Vec3, Vec3A};
use obvhs::{cwbvh::CwBvh, ray::Ray};

use super::{Tracer, canonical};

impl Tracer {
    /// The same BVH with obvhs's own triangles and Möller–Trumbore test, for
    /// benchmarks only (it leaks at shared edges; see the module doc).
    #[doc(hidden)]
    pub(crate) fn raw_obvhs(&self) -> Option<RawObvhs<'_>> {
        let bvh = self.bvh.as_ref()?;
        let tris = self
            .slots
            .iter()
            .map(|s| {
                let [v0, v1, v2] = s.corners().map(Vec3A::from);
                obvhs::triangle::Triangle { v0, v1, v2 }
            })
            .collect();
        Some(RawObvhs { bvh, tris })
    }
}

/// A tracer's BVH with obvhs's triangles in BVH-slot order, as an obvhs user
/// would trace it: the speed of the traversal itself (benchmarks only).
#[doc(hidden)]
pub(crate) struct RawObvhs<'a> {
    bvh: &'a CwBvh,
    tris: Vec<obvhs::triangle::Triangle>,
}

impl RawObvhs<'_> {
    /// Closest-hit distance by obvhs's `ray_traverse` and Möller–Trumbore.
    pub fn hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<f32> {
        let dir = canonical(dir);
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let mut hit = obvhs::ray::RayHit::none();
        self.bvh
            .ray_traverse(ray, &mut hit, |r, k| self.tris[k].intersect(r))
            .then_some(hit.t)
    }
}
