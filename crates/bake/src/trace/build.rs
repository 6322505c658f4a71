//! Building the CWBVH: the scene's triangles in world space, their padded
//! boxes, obvhs's build at a chosen quality, and the traversal-depth check
//! (see the [module doc](super) for why).

use std::time::Duration;

use glam::{Vec3, Vec3A};
use ivg_scene::Scene;
use obvhs::{BvhBuildParams, aabb::Aabb as BvhAabb, cwbvh::CwBvh};

use super::PrimRef;
use super::slot::Slot;
use crate::error::{BakeError, Result};

/// obvhs's traversal stack size (`cwbvh::TRAVERSAL_STACK_SIZE`, private).
const TRAVERSAL_STACK_SIZE: usize = 32;

/// How hard obvhs works on the BVH: build time against trace time
/// (`ivg bench bake` measures the trade). Never with pre-splitting, which may
/// list a primitive more than once.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhQuality {
    /// obvhs's `fast_build`.
    Fast,
    /// obvhs's `medium_build` (the baker's default).
    #[default]
    Medium,
    /// obvhs's `slow_build` without pre-splitting.
    Slow,
    /// obvhs's `very_slow_build` without pre-splitting.
    VerySlow,
}

impl BvhQuality {
    /// Every quality, fastest build first.
    pub const ALL: [BvhQuality; 4] = [
        BvhQuality::Fast,
        BvhQuality::Medium,
        BvhQuality::Slow,
        BvhQuality::VerySlow,
    ];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            BvhQuality::Fast => "fast",
            BvhQuality::Medium => "medium",
            BvhQuality::Slow => "slow",
            BvhQuality::VerySlow => "very slow",
        }
    }

    fn params(self) -> BvhBuildParams {
        match self {
            BvhQuality::Fast => BvhBuildParams::fast_build(),
            BvhQuality::Medium => BvhBuildParams::medium_build(),
            BvhQuality::Slow => BvhBuildParams {
                pre_split: false,
                ..BvhBuildParams::slow_build()
            },
            BvhQuality::VerySlow => BvhBuildParams {
                pre_split: false,
                ..BvhBuildParams::very_slow_build()
            },
        }
    }
}

/// Every triangle of every object of `scene` in world space, with the
/// object and triangle each global id stands for.
pub(super) fn scene_triangles(scene: &Scene) -> Result<(Vec<[Vec3; 3]>, Vec<PrimRef>)> {
    let mut prims = Vec::new();
    let mut corners = Vec::new();
    for (o, object) in scene.objects.iter().enumerate() {
        let mesh = &object.mesh;
        let world: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| (mesh.origin + p.as_dvec3()).as_vec3())
            .collect();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let mut v = [Vec3::ZERO; 3];
            for (k, &i) in tri.iter().enumerate() {
                v[k] = *world.get(i as usize).ok_or_else(|| {
                    BakeError::Geometry(format!(
                        "object `{}`: triangle {t} uses vertex {i}, but the mesh has {} vertices",
                        object.name,
                        world.len()
                    ))
                })?;
            }
            if !v.iter().all(|p| p.is_finite()) {
                return Err(BakeError::Geometry(format!(
                    "object `{}`: triangle {t} has a non-finite corner",
                    object.name
                )));
            }
            prims.push(PrimRef {
                object: o as u32,
                triangle: t as u32,
            });
            corners.push(v);
        }
    }
    Ok((corners, prims))
}

/// The corners' bounds and the scene scale: the larger of the bounds'
/// extent and their distance from zero, at least 10⁻⁶ (1 without corners).
pub(super) fn corner_bounds(corners: &[[Vec3; 3]]) -> (Vec3, Vec3, f32) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for v in corners.iter().flatten() {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let scale = if corners.is_empty() {
        1.0
    } else {
        (hi - lo)
            .max_element()
            .max(lo.abs().max(hi.abs()).max_element())
            .max(1e-6)
    };
    (lo, hi, scale)
}

/// Builds the CWBVH over the triangles' padded boxes, refusing one deeper
/// than the traversal stack.
pub(super) fn build_bvh(corners: &[[Vec3; 3]], scale: f32, quality: BvhQuality) -> Result<CwBvh> {
    // At least 2·10⁻⁴ so that a triangle through the ray origin always
    // extends past obvhs's 10⁻⁴ node epsilon (a grid vertex on a wall).
    let pad = Vec3A::splat((scale * (1.0 / 65536.0)).max(2.0e-4));
    let aabbs: Vec<BvhAabb> = corners
        .iter()
        .map(|v| {
            let lo = Vec3A::from(v[0].min(v[1]).min(v[2]));
            let hi = Vec3A::from(v[0].max(v[1]).max(v[2]));
            BvhAabb::new(lo - pad, hi + pad)
        })
        .collect();
    let bvh =
        obvhs::cwbvh::builder::build_cwbvh(&aabbs, quality.params(), &mut Duration::default());
    let depth = cwbvh_depth(&bvh);
    if depth >= TRAVERSAL_STACK_SIZE {
        return Err(BakeError::Geometry(format!(
            "the BVH is {depth} levels deep, more than obvhs's traversal stack of \
             {TRAVERSAL_STACK_SIZE} (degenerate geometry?)"
        )));
    }
    Ok(bvh)
}

/// The triangles in BVH order.
pub(super) fn bvh_slots(bvh: &CwBvh, corners: &[[Vec3; 3]]) -> Result<Vec<Slot>> {
    bvh.primitive_indices
        .iter()
        .map(|&g| {
            let v = *corners.get(g as usize).ok_or_else(|| {
                BakeError::Geometry(format!("BVH names primitive {g}, which does not exist"))
            })?;
            Ok(Slot::new(v, g))
        })
        .collect()
}

/// Depth of a CWBVH in levels (1 for a root-only tree).
fn cwbvh_depth(bvh: &CwBvh) -> usize {
    if bvh.nodes.is_empty() {
        return 0;
    }
    let mut max_depth = 0;
    let mut stack = vec![(0usize, 1usize)];
    while let Some((i, depth)) = stack.pop() {
        max_depth = max_depth.max(depth);
        let Some(node) = bvh.nodes.get(i) else {
            continue;
        };
        let internal = node.imask.count_ones() as usize;
        for c in 0..internal {
            stack.push((node.child_base_idx as usize + c, depth + 1));
        }
    }
    max_depth
}
