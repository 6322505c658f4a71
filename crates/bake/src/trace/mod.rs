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
//! slot's global id `slots[k].global` follows the rows, and the slot is
//! aligned to one 64-byte cache line: a triangle test loads exactly one line
//! (48-byte slots straddled two for every other triangle), and neither the
//! hit's global id nor the skip test of the triangle a secondary ray leaves
//! loads another array. Positions are `f32` relative to the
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

use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A, Vec3Swizzles, Vec4, Vec4Swizzles};
use ivg_scene::Scene;
use obvhs::{BvhBuildParams, aabb::Aabb as BvhAabb, cwbvh::CwBvh, ray::Ray};

use crate::error::{BakeError, Result};
use crate::stages::{self, Stage};

/// obvhs's traversal stack size (`cwbvh::TRAVERSAL_STACK_SIZE`, private).
const TRAVERSAL_STACK_SIZE: usize = 32;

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

/// One BVH slot, one cache line: a triangle's world-space corners by
/// coordinate and its unit normal, `rows[i] = (v0[i], v1[i], v2[i], n[i])`,
/// and its global id.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Slot {
    rows: [Vec4; 3],
    global: u32,
}

impl Slot {
    fn new(v: [Vec3; 3], global: u32) -> Slot {
        let n = unit_normal(v);
        Slot {
            rows: [0, 1, 2].map(|i| Vec4::new(v[0][i], v[1][i], v[2][i], n[i])),
            global,
        }
    }

    /// Coordinate row `i` of the corners, `(v0[i], v1[i], v2[i])` (free:
    /// the normal's lane is dropped).
    #[inline(always)]
    fn row(&self, i: usize) -> Vec3A {
        Vec3A::from_vec4(self.rows[i])
    }

    /// The corners `[v0, v1, v2]`.
    #[inline]
    fn corners(&self) -> [Vec3; 3] {
        let [x, y, z] = self.rows;
        [
            Vec3::new(x.x, y.x, z.x),
            Vec3::new(x.y, y.y, z.y),
            Vec3::new(x.z, y.z, z.z),
        ]
    }

    /// The unit geometric normal, [`unit_normal`] of the corners.
    #[inline]
    fn normal(&self) -> Vec3 {
        let [x, y, z] = self.rows;
        Vec3::new(x.w, y.w, z.w)
    }

    /// Whether a ray along `dir` arrives on the front side: the sign of
    /// `dir · ((v1 − v0) × (v2 − v0))`.
    #[inline]
    fn faces(&self, dir: Vec3) -> bool {
        let [x, y, z] = self.rows.map(|r| r.xyz());
        let e1 = Vec3::new(x.y - x.x, y.y - y.x, z.y - z.x);
        let e2 = Vec3::new(x.z - x.x, y.z - y.x, z.z - z.x);
        dir.dot(e1.cross(e2)) < 0.0
    }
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
    /// Whether the ray arrived on the front side (`d · normal < 0`).
    pub front: bool,
}

/// How hard obvhs works on the BVH: build time against trace time
/// (`ivg bench bake` measures the trade). Never with pre-splitting (see the
/// module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhQuality {
    /// obvhs's `fast_build`.
    Fast,
    /// obvhs's `medium_build` (the baker's default).
    #[default]
    Medium,
    /// obvhs's `slow_build` without pre-splitting.
    Slow,
}

impl BvhQuality {
    /// Every quality, fastest build first.
    pub const ALL: [BvhQuality; 3] = [BvhQuality::Fast, BvhQuality::Medium, BvhQuality::Slow];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            BvhQuality::Fast => "fast",
            BvhQuality::Medium => "medium",
            BvhQuality::Slow => "slow",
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
        }
    }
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

/// Every triangle of every object of `scene` in world space, with the
/// object and triangle each global id stands for.
fn scene_triangles(scene: &Scene) -> Result<(Vec<[Vec3; 3]>, Vec<PrimRef>)> {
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

/// The unit geometric normal `(v1 − v0) × (v2 − v0)` normalised, `+y` for a
/// triangle without area.
fn unit_normal(v: [Vec3; 3]) -> Vec3 {
    (v[1] - v[0])
        .cross(v[2] - v[0])
        .try_normalize()
        .unwrap_or(Vec3::Y)
}

/// `-0.0` components become `+0.0` (see the module doc).
fn canonical(d: Vec3) -> Vec3 {
    d + Vec3::ZERO
}

/// The corners' bounds and the scene scale: the larger of the bounds'
/// extent and their distance from zero, at least 10⁻⁶ (1 without corners).
fn corner_bounds(corners: &[[Vec3; 3]]) -> (Vec3, Vec3, f32) {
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
fn build_bvh(corners: &[[Vec3; 3]], scale: f32, quality: BvhQuality) -> Result<CwBvh> {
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
fn bvh_slots(bvh: &CwBvh, corners: &[[Vec3; 3]]) -> Result<Vec<Slot>> {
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

/// Per-ray constants of the watertight test: the axis permutation that makes
/// the largest direction component `z` and the shear that maps the ray onto
/// the `+z` axis.
///
/// The test runs on a [`Slot`]'s coordinate rows, one corner per SIMD lane:
/// every lane operation is the scalar operation of the paper's test on that
/// corner, in the same order, so results are bit-identical to the scalar
/// form.
struct WatertightRay {
    org: Vec3,
    dir: Vec3,
    k: [usize; 3],
    shear: Vec3,
    /// `org[i]` in every lane, per coordinate.
    org_rows: [Vec3A; 3],
    /// Whether a hit at exactly `t = 0` counts. A grid vertex lying exactly
    /// on a surface (a margin-0 grid's vertex on a wall) belongs to the
    /// surface's front side: rays into the surface see its front face at
    /// `t = 0`, rays leaving it pass its back face, which the caller drops.
    /// Without this the rays into the wall would leak through it unseen.
    touch: bool,
}

impl WatertightRay {
    fn new(org: Vec3, dir: Vec3) -> WatertightRay {
        // The two axes after `kz` in cyclic order (a table and array
        // indexing: this runs once per ray).
        const NEXT: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let d = dir.to_array();
        let dz = d[kz];
        let [mut kx, mut ky] = NEXT[kz];
        if dz < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            org,
            dir,
            k: [kx, ky, kz],
            shear: Vec3::new(d[kx] / dz, d[ky] / dz, 1.0 / dz),
            org_rows: [0, 1, 2].map(|i| Vec3A::splat(org[i])),
            touch: false,
        }
    }

    /// Corner `c` of `slot` relative to the origin (rare paths only).
    fn relative_corner(&self, slot: &Slot, c: usize) -> Vec3 {
        let r = |i: usize| (slot.row(i) - self.org_rows[i])[c];
        Vec3::new(r(0), r(1), r(2))
    }

    /// Distance in `(0, tmax]` and barycentrics of corners 1 and 2, if hit.
    ///
    /// Lanes: `x = (ax, bx, cx)` and `y = (ay, by, cy)` are the sheared
    /// corners, `e = x.zxy·y.yzx − y.zxy·x.yzx = (u, v, w)` the edge
    /// functions, `z = (az, bz, cz)` the scaled depths.
    #[inline(always)]
    fn intersect(&self, slot: &Slot, tmax: f32) -> Option<(f32, Vec2)> {
        let [kx, ky, kz] = self.k;
        let rx = slot.row(kx) - self.org_rows[kx];
        let ry = slot.row(ky) - self.org_rows[ky];
        let rz = slot.row(kz) - self.org_rows[kz];
        let x = rx - rz * self.shear.x;
        let y = ry - rz * self.shear.y;
        let mut e = x.zxy() * y.yzx() - y.zxy() * x.yzx();
        if e.cmpeq(Vec3A::ZERO).any() {
            let d = |p: f32, q: f32, r: f32, s: f32| {
                (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(s)) as f32
            };
            e = Vec3A::new(
                d(x.z, y.y, y.z, x.y),
                d(x.x, y.z, y.x, x.z),
                d(x.y, y.x, y.y, x.x),
            );
        }
        if e.cmplt(Vec3A::ZERO).any() && e.cmpgt(Vec3A::ZERO).any() {
            return None;
        }
        let (u, vv, w) = (e.x, e.y, e.z);
        let det = u + vv + w;
        if det == 0.0 {
            return None;
        }
        let p = e * (rz * self.shear.z);
        let t_scaled = p.x + p.y + p.z;
        if self.touch && self.near_plane(t_scaled / det) {
            let [a, b, c] = [0, 1, 2].map(|c| self.relative_corner(slot, c));
            if let Some(hit) = self.touching(&a, &b, &c, tmax) {
                return hit.map(|t| (t, Vec2::new(vv / det, w / det)));
            }
        }
        self.finish(
            [det, t_scaled, vv, w],
            tmax,
            || rx.abs().max(ry.abs()).max(rz.abs()).max_element(),
            || [0, 1, 2].map(|c| self.relative_corner(slot, c)),
        )
    }

    /// The end of the watertight test, shared by the SIMD form and its
    /// scalar twin: from the determinant, the scaled distance and the edge
    /// functions `[det, t_scaled, v, w]`, the sign test against
    /// `(0, tmax]·det`, then the f64 recomputation of a near hit from the
    /// plane of `corners()` (relative to the origin; `reach()` their largest
    /// coordinate magnitude). Both closures run only when needed.
    #[inline(always)]
    fn finish(
        &self,
        [det, t_scaled, vv, w]: [f32; 4],
        tmax: f32,
        reach: impl FnOnce() -> f32,
        corners: impl FnOnce() -> [Vec3; 3],
    ) -> Option<(f32, Vec2)> {
        let inside = if det > 0.0 {
            t_scaled > 0.0 && t_scaled <= tmax * det
        } else {
            t_scaled < 0.0 && t_scaled >= tmax * det
        };
        if !inside {
            return None;
        }
        let inv = 1.0 / det;
        let mut t = t_scaled * inv;
        // The f32 distance carries an error of a few ulps of the corners'
        // offsets from the origin: for a hit much nearer than the triangle is
        // large (leaving a huge floor), recompute it in f64 from the plane
        // equation. Only the distance changes; the watertight inside/outside
        // decision above stands.
        if t < 1e-3 * reach() {
            let [a, b, c] = corners().map(|c| c.as_dvec3());
            let n = (b - a).cross(c - a);
            let dn = n.dot(self.dir.as_dvec3());
            if dn == 0.0 {
                return None;
            }
            let t64 = n.dot(a) / dn;
            if t64.is_nan() || t64 <= 0.0 || t64 > f64::from(tmax) {
                return None;
            }
            t = t64 as f32;
        }
        if t.is_nan() || t <= 0.0 {
            return None;
        }
        Some((t, Vec2::new(vv * inv, w * inv)))
    }

    /// The tie width at the origin, the band of [`WatertightRay::touching`].
    #[inline]
    fn touch_band(&self) -> f32 {
        tie_width(0.0, self.org.abs().max_element())
    }

    /// Whether the f32 distance `t_approx` is near enough to zero for
    /// [`WatertightRay::touching`] to decide (clear hits and misses skip its
    /// f64 work and the corners it needs).
    #[inline]
    fn near_plane(&self, t_approx: f32) -> bool {
        !(t_approx.is_nan() || t_approx.abs() > 4.0 * self.touch_band())
    }

    /// For a query from a free point ([`WatertightRay::touch`]) whose ray
    /// passes inside the triangle's edges: decides the case of an origin
    /// lying on the triangle's plane, within the tie width `w`
    /// ([`tie_width`] at `t = 0`), from the plane distance `t64` in f64,
    /// where f32 rounding alone would decide at random:
    ///
    /// - `|t64| ≤ w`, front face: hit at `max(t64, 0)`;
    /// - `0 < t64 ≤ w`, back face: hit at `t64` (a vertex just behind a
    ///   surface sees its back, and is flagged);
    /// - `t64 ≤ 0`, back face, or `t64 < −w`: no hit.
    ///
    /// `None` leaves `t64 > w` to the usual test. Called only where
    /// [`WatertightRay::near_plane`] holds.
    #[inline]
    fn touching(&self, a: &Vec3, b: &Vec3, c: &Vec3, tmax: f32) -> Option<Option<f32>> {
        let band = self.touch_band();
        let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let n = (b - a).cross(c - a);
        let dn = n.dot(self.dir.as_dvec3());
        if dn == 0.0 {
            return Some(None);
        }
        let t64 = n.dot(a) / dn;
        let band = f64::from(band);
        if t64.is_nan() || t64 > band {
            return None;
        }
        let front = dn < 0.0;
        let hit = (t64 >= -band && (front || t64 > 0.0)).then_some(t64.max(0.0) as f32);
        Some(hit.filter(|&t| t <= tmax))
    }
}

/// The width of a distance tie in [`Tracer::closest_hit_from`]: two hits
/// whose distances differ by at most `w = 2⁻¹⁶ · max(t, |origin|∞, 2⁻¹⁰)`
/// (scene units) are the same surface as far as f32 can tell. That is the case of
/// coincident, coplanar, opposite-facing triangles (a scan's second skin
/// lying in a ceiling, a room exported with both sides of each wall): their
/// f32 distances differ only by rounding, a few ulps of the corners'
/// coordinates relative to the origin. Tie rule: **the face that faces the
/// ray wins**, so light arriving from the front is never blocked by the
/// back side of its own twin, whichever of the two the BVH happens to visit
/// first; between two faces of the same facing the nearer wins.
///
/// `2⁻¹⁶` relative is 128 ulps of f32: above the rounding of the two
/// distances (a few ulps of `t` and of the origin's coordinates), and half
/// of Wächter–Binder's 256-ulp ray offset, so the band is no wider than the
/// offset that already treats nearer surfaces as the one a ray leaves.
fn tie_width(t: f32, reach: f32) -> f32 {
    const TIE: f32 = 1.0 / 65536.0;
    TIE * t.max(reach).max(1.0 / 1024.0)
}

/// Wächter & Binder's robust offset of a surface point `p` along its unit
/// geometric normal `n` (pointing to the side the new ray leaves from).
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let (p, n) = (p.to_array(), n.to_array());
    Vec3::from_array(std::array::from_fn(|i| {
        let of_i = (INT_SCALE * n[i]) as i32;
        let bits = p[i].to_bits() as i32;
        let moved = if p[i] < 0.0 {
            bits.wrapping_sub(of_i)
        } else {
            bits.wrapping_add(of_i)
        };
        if p[i].abs() < ORIGIN {
            p[i] + FLOAT_SCALE * n[i]
        } else {
            f32::from_bits(moved as u32)
        }
    }))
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

    impl WatertightRay {
        /// The scalar test the SIMD one must match bit for bit (the form of
        /// the paper, one corner at a time).
        fn intersect_scalar(&self, v: &[Vec3; 3], tmax: f32) -> Option<(f32, Vec2)> {
            let [kx, ky, kz] = self.k;
            let (sx, sy, sz) = (self.shear.x, self.shear.y, self.shear.z);
            let a = v[0] - self.org;
            let b = v[1] - self.org;
            let c = v[2] - self.org;
            let ax = a[kx] - sx * a[kz];
            let ay = a[ky] - sy * a[kz];
            let bx = b[kx] - sx * b[kz];
            let by = b[ky] - sy * b[kz];
            let cx = c[kx] - sx * c[kz];
            let cy = c[ky] - sy * c[kz];
            let mut u = cx * by - cy * bx;
            let mut vv = ax * cy - ay * cx;
            let mut w = bx * ay - by * ax;
            if u == 0.0 || vv == 0.0 || w == 0.0 {
                let d = |p: f32, q: f32, r: f32, s: f32| {
                    (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(s)) as f32
                };
                u = d(cx, by, cy, bx);
                vv = d(ax, cy, ay, cx);
                w = d(bx, ay, by, ax);
            }
            if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
                return None;
            }
            let det = u + vv + w;
            if det == 0.0 {
                return None;
            }
            let az = sz * a[kz];
            let bz = sz * b[kz];
            let cz = sz * c[kz];
            let t_scaled = u * az + vv * bz + w * cz;
            if self.touch
                && self.near_plane(t_scaled / det)
                && let Some(hit) = self.touching(&a, &b, &c, tmax)
            {
                return hit.map(|t| (t, Vec2::new(vv / det, w / det)));
            }
            self.finish(
                [det, t_scaled, vv, w],
                tmax,
                || a.abs().max(b.abs()).max(c.abs()).max_element(),
                || [a, b, c],
            )
        }
    }

    /// Bit-equality of two results (`-0.0` and `+0.0` are told apart).
    fn same(a: Option<(f32, Vec2)>, b: Option<(f32, Vec2)>) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some((t, p)), Some((u, q))) => {
                t.to_bits() == u.to_bits()
                    && p.x.to_bits() == q.x.to_bits()
                    && p.y.to_bits() == q.y.to_bits()
            }
            _ => false,
        }
    }

    #[test]
    fn simd_test_matches_the_scalar_form_bit_for_bit() {
        // Random triangles and rays, grid-snapped so that shared edges,
        // corners on the ray and origins on the plane (the f64 and touching
        // paths) all occur, from free points and from surfaces.
        let mut rng = crate::sampling::Rng::new(21);
        let mut snap = |scale: f32| (rng.next_f32() * 8.0).floor() * scale - 2.0 * scale;
        let (mut hits, mut misses) = (0, 0);
        for i in 0..200_000 {
            let scale = [0.25, 1.0, 1000.0][i % 3];
            let v: [Vec3; 3] =
                std::array::from_fn(|_| Vec3::new(snap(scale), snap(scale), snap(scale)));
            let o = Vec3::new(snap(scale), snap(scale), snap(scale)) * 0.5;
            let target = v[0] * 0.25
                + v[1] * 0.25
                + v[2] * 0.5
                + Vec3::new(snap(1.0), snap(1.0), snap(1.0)) * 0.01;
            let Some(d) = (target - o).try_normalize() else {
                continue;
            };
            let mut wt = WatertightRay::new(o, canonical(d));
            wt.touch = i % 2 == 0;
            for tmax in [f32::INFINITY, 0.5 * scale] {
                let simd = wt.intersect(&Slot::new(v, 0), tmax);
                let scalar = wt.intersect_scalar(&v, tmax);
                assert!(same(simd, scalar), "{v:?} {o} {d}: {simd:?} vs {scalar:?}");
                if simd.is_some() {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
            assert_eq!(
                Slot::new(v, 0).faces(d),
                d.dot((v[1] - v[0]).cross(v[2] - v[0])) < 0.0
            );
            assert_eq!(Slot::new(v, 0).corners(), v);
        }
        assert!(
            hits > 10_000 && misses > 10_000,
            "{hits} hits, {misses} misses"
        );
    }

    #[test]
    fn empty_scene_misses_everything() {
        let tr = tracer(Vec::new());
        assert!(tr.closest_hit(Vec3::ZERO, Vec3::X, 1.0).is_none());
        assert!(!tr.occluded(Vec3::ZERO, Vec3::X, 1.0));
    }
}
