//! One BVH slot per triangle, one cache line each (the layout of the
//! [module doc](super)).

use glam::{Vec3, Vec3A, Vec4, Vec4Swizzles};

/// One BVH slot, one cache line: a triangle's world-space corners by
/// coordinate and its unit normal, `rows[i] = (v0[i], v1[i], v2[i], n[i])`,
/// its global id and its material (the caller's index, 0 until
/// [`Tracer::set_materials`](super::Tracer::set_materials) names one).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Slot {
    rows: [Vec4; 3],
    pub(super) global: u32,
    pub(super) material: u32,
}

impl Slot {
    pub(super) fn new(v: [Vec3; 3], global: u32) -> Slot {
        let n = unit_normal(v);
        Slot {
            rows: [0, 1, 2].map(|i| Vec4::new(v[0][i], v[1][i], v[2][i], n[i])),
            global,
            material: 0,
        }
    }

    /// Coordinate row `i` of the corners, `(v0[i], v1[i], v2[i])` (free:
    /// the normal's lane is dropped).
    #[inline(always)]
    pub(super) fn row(&self, i: usize) -> Vec3A {
        Vec3A::from_vec4(self.rows[i])
    }

    /// The corners `[v0, v1, v2]`.
    #[inline]
    pub(super) fn corners(&self) -> [Vec3; 3] {
        let [x, y, z] = self.rows;
        [
            Vec3::new(x.x, y.x, z.x),
            Vec3::new(x.y, y.y, z.y),
            Vec3::new(x.z, y.z, z.z),
        ]
    }

    /// The unit geometric normal, [`unit_normal`] of the corners.
    #[inline]
    pub(super) fn normal(&self) -> Vec3 {
        let [x, y, z] = self.rows;
        Vec3::new(x.w, y.w, z.w)
    }

    /// Whether a ray along `dir` arrives on the front side: the sign of
    /// `dir · ((v1 − v0) × (v2 − v0))`.
    #[inline]
    pub(super) fn faces(&self, dir: Vec3) -> bool {
        let [x, y, z] = self.rows.map(|r| r.xyz());
        let e1 = Vec3::new(x.y - x.x, y.y - y.x, z.y - z.x);
        let e2 = Vec3::new(x.z - x.x, y.z - y.x, z.z - z.x);
        dir.dot(e1.cross(e2)) < 0.0
    }
}

/// The unit geometric normal `(v1 − v0) × (v2 − v0)` normalised, `+y` for a
/// triangle without area.
fn unit_normal(v: [Vec3; 3]) -> Vec3 {
    (v[1] - v[0])
        .cross(v[2] - v[0])
        .try_normalize()
        .unwrap_or(Vec3::Y)
}
