//! Ray tracing core: an obvhs CWBVH over every triangle of the scene,
//! closest-hit and occlusion queries with a watertight ray/triangle test,
//! and robust ray-origin offsets.
//!
//! Data layout: the scene's triangles get one *global id* each, object by
//! object in scene order (`prims[g] = (object, triangle)`). The BVH is built
//! over one padded AABB per global id; obvhs reorders them and its
//! `primitive_indices[k]` is the global id of BVH slot `k`. The vertex data the
//! traversal reads (`slots[k]`) is stored in BVH-slot order so the hot loop
//! makes no indirect lookup, one 16-byte row per coordinate,
//! `slots[k].rows[i] = (v0[i], v1[i], v2[i], n[i])`, so the watertight test
//! runs on all three corners at once in SIMD lanes, and the unit normal `n`
//! rides in the spare fourth lane (a hit reads it from the cache line the
//! test just loaded instead of normalising a cross product per ray). The
//! slot's global id `slots[k].global` and the triangle's material
//! `slots[k].material` follow the rows, and the slot is aligned to one
//! 64-byte cache line: a triangle test loads exactly one line (48-byte
//! slots straddled two for every other triangle), and neither the hit's
//! global id and material nor the skip test of the triangle a secondary ray
//! leaves loads another array (a per-triangle material table, indexed by
//! the hit's global id, missed the cache on most hits of a 100k-triangle
//! scan: 13% of the perf samples in the path loop's own code in the Lucy
//! room). Positions are `f32` relative to the
//! scene's origin (`mesh.origin + position`, summed in `f64`; the scene keeps
//! survey coordinates in its f64 [`ivg_scene::Scene::origin`]).
//!
//! Why this design, and the obvhs 0.4 pitfalls it avoids:
//! - obvhs's Möller–Trumbore test leaks through shared edges and its
//!   `Triangle::compute_barycentric` is wrong, so the traversal closure runs
//!   Woop, Benthin & Wald's watertight test ("Watertight Ray/Triangle
//!   Intersection", JCGT 2013), which also yields exact barycentrics. Its edge
//!   functions are computed in the same order for an edge shared by two
//!   triangles, so the two results are exact negatives and no ray slips
//!   between them from either side; a zero edge function is recomputed in
//!   `f64`.
//! - The CWBVH node test is a plain `f32` slab test and can round a ray out of
//!   a flat box (an axis-aligned wall) at the box's edge. Every primitive AABB is
//!   padded by `2⁻¹⁶ ×` the scene's scale, far above that rounding, so the node
//!   test is conservative. Pre-splitting is not used (it may list a primitive
//!   more than once; the closest-hit logic would tolerate it anyway).
//! - obvhs treats a `-0.0` direction component as positive in its octant
//!   selection but gives it a negative inverse; directions are canonicalised
//!   to `+0.0`.
//! - The traversal stack is fixed at 32 entries: the BVH's depth is checked
//!   after the build and a deeper tree is an error rather than silently
//!   missed geometry.
//! - The node test never reports boxes that end within `1e-4` of the ray
//!   origin (obvhs's internal epsilon); the padding below keeps every box
//!   that holds geometry near the origin longer than that.
//!
//! Ties and touching (decided rules, tested in `tests/hard_cases.rs`):
//! - Two hits within the tie width `w = 2⁻¹⁶ · max(t, |origin|∞, 2⁻¹⁰)` of
//!   each other (coincident coplanar triangles facing opposite ways, as in
//!   scans with a second skin or rooms exported double-walled): **the face
//!   that faces the ray wins**; among equal facings the nearer.
//! - A query from a free point (a grid vertex, not a ray leaving a surface)
//!   that lies on a triangle's plane within `w` belongs to the front side:
//!   a ray into the front face hits it at `t = 0`, a ray leaving through
//!   the back face passes. So a margin-0 grid vertex on a wall sees the
//!   wall instead of leaking half its rays through it.
//! - Triangles with non-finite corners, or bounds that overflow f32, are an
//!   error before the BVH is built (obvhs would panic on them).
//! - Primitive boxes are padded by at least `2·10⁻⁴`, so a triangle through
//!   a ray's origin always extends past obvhs's `10⁻⁴` node epsilon.
//!
//! Self-intersection: secondary rays start at [`offset_ray_origin`], Wächter &
//! Binder's integer-ULP offset along the geometric normal ("A Fast and Robust
//! Method for Avoiding Self-Intersection", Ray Tracing Gems, ch. 6), with the
//! hit point reconstructed from barycentrics rather than `o + t·d`. That
//! offset is scaled to the hit point's coordinates, not to the triangle's: a
//! ray leaving a huge triangle (a 2 km ground plane) near the origin would
//! still find it again, because the f32 distance to it carries errors of a few
//! ulps of its far corners. So secondary rays also name the triangle they
//! leave, which is skipped ([`Tracer::closest_hit_from`]), and a hit much
//! nearer than its triangle is large has its distance recomputed in f64.
//!
//! Files: `slot` (the cache-line layout above), `build` (world-space
//! triangles, padded boxes, the CWBVH build and its depth check),
//! `watertight` (the ray/triangle test, ties and touching), `offset` (ray
//! origins leaving a surface) and `raw` (obvhs's own test, for benchmarks).

use glam::{Vec2, Vec3};
use ivg_scene::Scene;
use obvhs::{cwbvh::CwBvh, ray::Ray};

use crate::error::{BakeError, Result};
use crate::profile::stages::{self, Stage};
use build::{build_bvh, bvh_slots, corner_bounds, scene_triangles};
use slot::Slot;
use watertight::{WatertightRay, tie_width};

mod build;
mod offset;
mod raw;
mod slot;
mod watertight;

pub use build::BvhQuality;
pub(crate) use offset::offset_ray_origin;

/// The global id no triangle has (a tracer holds fewer than `u32::MAX`): the
/// skip test's value for a ray that leaves no triangle.
const NO_TRIANGLE: u32 = u32::MAX;

/// Which object and triangle a global triangle id stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrimRef {
    /// Index into [`Scene::objects`].
    pub object: u32,
    /// Triangle index in that object's mesh.
    pub triangle: u32,
}

/// A ray/triangle intersection.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Global triangle id (index into [`Tracer::prims`]).
    pub global: u32,
    /// Barycentric weights of corners 1 and 2 (corner 0 gets `1 − b.x − b.y`).
    pub bary: Vec2,
    /// Hit position from the barycentrics (more accurate than `o + t·d`).
    pub point: Vec3,
    /// Unit geometric normal by the right-hand rule (the front side).
    pub normal: Vec3,
    /// The triangle's material as given to [`Tracer::set_materials`] (0
    /// until then).
    pub material: u32,
    /// Whether the ray arrived on the front side (`d · normal < 0`).
    pub front: bool,
}

/// The scene's triangles in a CWBVH, ready for queries from many threads.
pub struct Tracer {
    bvh: Option<CwBvh>,
    slots: Vec<Slot>,
    prims: Vec<PrimRef>,
    /// World-space corners per global id (for light sampling and tests).
    corners: Vec<[Vec3; 3]>,
    scale: f32,
}

impl Tracer {
    /// Builds the BVH over every triangle of every object of `scene`.
    pub fn new(scene: &Scene) -> Result<Tracer> {
        let (corners, prims) = scene_triangles(scene)?;
        Self::from_triangles(corners, prims)
    }

    /// [`Tracer::new`] with a BVH of the given quality.
    pub(crate) fn with_quality(scene: &Scene, quality: BvhQuality) -> Result<Tracer> {
        let (corners, prims) = scene_triangles(scene)?;
        Self::from_triangles_with(corners, prims, quality)
    }

    /// Builds the BVH over explicit world-space triangles (`prims[g]` names
    /// the object and triangle of `corners[g]`).
    pub fn from_triangles(corners: Vec<[Vec3; 3]>, prims: Vec<PrimRef>) -> Result<Tracer> {
        Self::from_triangles_with(corners, prims, BvhQuality::default())
    }

    /// [`Tracer::from_triangles`] with a BVH of the given quality.
    pub(crate) fn from_triangles_with(
        corners: Vec<[Vec3; 3]>,
        prims: Vec<PrimRef>,
        quality: BvhQuality,
    ) -> Result<Tracer> {
        if corners.len() != prims.len() {
            return Err(BakeError::Geometry(format!(
                "{} triangles but {} primitive references",
                corners.len(),
                prims.len()
            )));
        }
        if corners.len() >= u32::MAX as usize {
            return Err(BakeError::Geometry(format!(
                "{} triangles: at most {} can be traced",
                corners.len(),
                u32::MAX - 1
            )));
        }
        let (lo, hi, scale) = corner_bounds(&corners);
        if corners.is_empty() {
            return Ok(Tracer {
                bvh: None,
                slots: Vec::new(),
                prims,
                corners,
                scale,
            });
        }
        if !(lo.is_finite() && hi.is_finite() && scale.is_finite()) {
            return Err(BakeError::Geometry(format!(
                "triangle corners are not finite or their bounds overflow f32 ({lo} to {hi})"
            )));
        }
        let bvh = build_bvh(&corners, scale, quality)?;
        let slots = bvh_slots(&bvh, &corners)?;
        Ok(Tracer {
            bvh: Some(bvh),
            slots,
            prims,
            corners,
            scale,
        })
    }

    /// Records `material(g)` as the material of each global triangle id `g`,
    /// which every [`Hit`] on it then carries from the cache line its
    /// triangle test loaded.
    pub fn set_materials(&mut self, material: impl Fn(u32) -> u32) {
        for s in &mut self.slots {
            s.material = material(s.global);
        }
    }

    /// Object and triangle of each global id.
    pub fn prims(&self) -> &[PrimRef] {
        &self.prims
    }

    /// World-space corners of global triangle `g`.
    pub fn corners(&self, g: u32) -> [Vec3; 3] {
        self.corners[g as usize]
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.prims.len()
    }

    /// The scene's coordinate scale (largest extent or coordinate magnitude).
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Bytes held by the BVH and the triangle copies.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let bvh = self.bvh.as_ref().map_or(0, |b| {
            b.nodes.len() * size_of::<obvhs::cwbvh::node::CwBvhNode>()
                + b.primitive_indices.len() * size_of::<u32>()
        });
        bvh + self.slots.len() * size_of::<Slot>()
            + self.prims.len() * size_of::<PrimRef>()
            + self.corners.len() * size_of::<[Vec3; 3]>()
    }

    /// The closest hit along the unit direction `dir` from `origin` within
    /// `(0, tmax]`, or `None`.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        self.closest_hit_from(origin, dir, tmax, None)
    }

    /// [`Tracer::closest_hit`] for a ray leaving the surface of global
    /// triangle `from`, which is never reported (a ray leaving a plane cannot
    /// meet it again; this is what keeps huge triangles, whose intersection
    /// distances carry errors beyond any offset, from shadowing themselves).
    pub fn closest_hit_from(
        &self,
        origin: Vec3,
        dir: Vec3,
        tmax: f32,
        from: Option<u32>,
    ) -> Option<Hit> {
        let _stage = stages::enter(Stage::Traversal);
        let bvh = self.bvh.as_ref()?;
        let skip = from.unwrap_or(NO_TRIANGLE);
        let dir = canonical(dir);
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let mut wt = WatertightRay::new(origin, dir);
        // A query from a free point (not leaving a surface) accepts a front
        // face through the origin itself, at t = 0: see `touch`.
        wt.touch = from.is_none();
        let reach = origin.abs().max_element();
        let mut best: Option<(usize, f32, Vec2, bool)> = None;
        let mut hit = obvhs::ray::RayHit::none();
        bvh.ray_traverse(ray, &mut hit, |r, k| {
            let s = &self.slots[k];
            if s.global == skip {
                return f32::INFINITY;
            }
            let Some((t, b)) = wt.intersect(s, r.tmax) else {
                return f32::INFINITY;
            };
            let front = s.faces(dir);
            let wins = match best {
                None => t <= tmax,
                Some((_, bt, _, bfront)) => {
                    let w = tie_width(bt, reach);
                    t < bt - w || (t <= bt + w && (front, -t) > (bfront, -bt))
                }
            };
            if !wins {
                return f32::INFINITY;
            }
            best = Some((k, t, b, front));
            // Keep testing primitives a tie's width beyond the best hit, so a
            // coplanar front face just behind it in f32 can still win.
            (t + tie_width(t, reach)).min(tmax)
        });
        let (k, t, bary, front) = best?;
        let slot = &self.slots[k];
        let [a, b, c] = slot.corners();
        let point = a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y;
        Some(Hit {
            t,
            global: slot.global,
            bary,
            point,
            normal: slot.normal(),
            material: slot.material,
            front,
        })
    }

    /// Whether anything lies along the unit direction `dir` from `origin`
    /// within `(0, tmax)`.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        self.occluded_from(origin, dir, tmax, None)
    }

    /// [`Tracer::occluded`] for a ray leaving global triangle `from` (see
    /// [`Tracer::closest_hit_from`]).
    pub(crate) fn occluded_from(
        &self,
        origin: Vec3,
        dir: Vec3,
        tmax: f32,
        from: Option<u32>,
    ) -> bool {
        let _stage = stages::enter(Stage::Traversal);
        let skip = from.unwrap_or(NO_TRIANGLE);
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let dir = canonical(dir);
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let wt = WatertightRay::new(origin, dir);
        !bvh.ray_traverse_miss(ray, |r, k| {
            let s = &self.slots[k];
            if s.global == skip {
                return f32::INFINITY;
            }
            match wt.intersect(s, r.tmax) {
                Some((t, _)) if t < r.tmax => t,
                _ => f32::INFINITY,
            }
        })
    }
}

/// `-0.0` components become `+0.0` (see the module doc).
fn canonical(d: Vec3) -> Vec3 {
    d + Vec3::ZERO
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn quad_pair() -> Vec<[Vec3; 3]> {
        let (a, b, c, d) = (
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        );
        vec![[a, b, c], [a, c, d]]
    }

    fn tracer(corners: Vec<[Vec3; 3]>) -> Tracer {
        let prims = (0..corners.len() as u32)
            .map(|t| PrimRef {
                object: 0,
                triangle: t,
            })
            .collect();
        Tracer::from_triangles(corners, prims).unwrap()
    }

    #[test]
    fn barycentrics_reconstruct_the_hit_point() {
        let tr = tracer(quad_pair());
        let o = Vec3::new(0.3, -0.5, 2.0);
        let d = Vec3::NEG_Z;
        let h = tr.closest_hit(o, d, f32::INFINITY).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.point - Vec3::new(0.3, -0.5, 0.0)).length() < 1e-6);
        assert!(h.front && h.global == 0);
        // Triangle 0 = (-1,-1), (1,-1), (1,1): p = a + b1 (b - a) + b2 (c - a).
        assert!(
            (h.bary - Vec2::new(0.4, 0.25)).length() < 1e-6,
            "{:?}",
            h.bary
        );
        let back = tr
            .closest_hit(Vec3::new(0.3, -0.5, -2.0), Vec3::Z, 10.0)
            .unwrap();
        assert!(!back.front);
        assert!(tr.closest_hit(o, d, 1.5).is_none());
        assert!(tr.occluded(o, d, 3.0) && !tr.occluded(o, d, 1.5));
    }

    #[test]
    fn diagonal_of_a_quad_never_leaks_from_either_side() {
        let tr = tracer(quad_pair());
        let mut misses = 0;
        for i in 0..2000 {
            let s = i as f32 / 2000.0 * 1.9 - 0.95;
            let target = Vec3::new(s, s, 0.0);
            for o in [Vec3::new(0.37, -0.21, 1.3), Vec3::new(-0.11, 0.43, -0.7)] {
                let d = (target - o).normalize();
                if tr.closest_hit(o, d, f32::INFINITY).is_none() {
                    misses += 1;
                }
            }
        }
        assert_eq!(misses, 0);
    }

    #[test]
    fn offset_origin_escapes_its_own_triangle() {
        let tri = [
            Vec3::new(10.0, 0.1, 3.0),
            Vec3::new(11.5, 0.7, 3.2),
            Vec3::new(10.2, 1.9, 2.1),
        ];
        let tr = tracer(vec![tri]);
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
        let mut rng = crate::sampling::Rng::new(7);
        let mut self_hits = 0;
        for _ in 0..5000 {
            let (u, v) = (rng.next_f32(), rng.next_f32());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let p = tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v;
            let o = offset_ray_origin(p, n);
            let d = crate::sampling::cosine_hemisphere(n, rng.next_f32(), rng.next_f32());
            if tr.occluded(o, d, f32::INFINITY) {
                self_hits += 1;
            }
        }
        assert_eq!(self_hits, 0);
    }

    #[test]
    fn rays_leaving_a_huge_triangle_do_not_find_it_again() {
        // A 2 km ground: f32 distances to it err by ~1e-4, more than the
        // offset near the origin. Both defences must hold on their own.
        let g = 1000.0;
        let tr = tracer(vec![
            [
                Vec3::new(-g, 0.0, g),
                Vec3::new(g, 0.0, g),
                Vec3::new(g, 0.0, -g),
            ],
            [
                Vec3::new(-g, 0.0, g),
                Vec3::new(g, 0.0, -g),
                Vec3::new(-g, 0.0, -g),
            ],
        ]);
        let mut rng = crate::sampling::Rng::new(3);
        let (mut plain, mut skipping) = (0, 0);
        for _ in 0..5000 {
            let o = Vec3::new(0.0, 0.25, 0.0);
            let d = crate::sampling::uniform_sphere(rng.next_f32(), rng.next_f32());
            let d = Vec3::new(d.x, -d.y.abs(), d.z);
            let Some(h) = tr.closest_hit(o, d, f32::INFINITY) else {
                continue;
            };
            let p = offset_ray_origin(h.point, h.normal);
            let up = crate::sampling::cosine_hemisphere(h.normal, rng.next_f32(), rng.next_f32());
            plain += usize::from(tr.closest_hit(p, up, f32::INFINITY).is_some());
            skipping += usize::from(
                tr.closest_hit_from(p, up, f32::INFINITY, Some(h.global))
                    .is_some(),
            );
        }
        assert_eq!((plain, skipping), (0, 0));
    }

    #[test]
    fn empty_scene_misses_everything() {
        let tr = tracer(Vec::new());
        assert!(tr.closest_hit(Vec3::ZERO, Vec3::X, 1.0).is_none());
        assert!(!tr.occluded(Vec3::ZERO, Vec3::X, 1.0));
    }
}
