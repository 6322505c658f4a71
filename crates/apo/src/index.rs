//! A compact BVH over the full mesh's triangles for the two queries the
//! transfer needs: the closest point within a radius, and the ray hit
//! closest to a given ray parameter.
//!
//! Layout: `nodes[i]` is 32 bytes, `{min: [f32; 3], max: [f32; 3], a: u32,
//! count: u32}`. An inner node has `count = 0` and children `i + 1` (left,
//! stored right after its parent) and `a` (right); a leaf holds triangles
//! `tris[a .. a + count]` (count ≤ [`LEAF_SIZE`]). `tris` is the mesh's
//! triangles reordered by the build, each with its corner positions copied
//! (36 bytes) and its original index, so a leaf test touches one cache run.
//! Memory: ≈ 40 B per triangle + 32 B per node (≈ 2n/LEAF_SIZE nodes).
//!
//! The build splits at the median centroid along the longest axis of the
//! centroid bounds (`select_nth_unstable`, O(n log n)), recursing in
//! parallel with `rayon::join`; median splits give a balanced tree whose
//! depth is ⌈log2(n / LEAF_SIZE)⌉ + 1, so traversal stacks of 64 suffice for
//! any mesh that fits in memory. Closest-point queries visit children
//! nearest-first and prune boxes farther than the best point so far;
//! the triangle test is Ericson's `ClosestPtPointTriangle` (Real-Time
//! Collision Detection, §5.1.5). Ray queries use a double-sided
//! Möller–Trumbore test; its rare leaks through shared edges only make the
//! transfer fall back to the closest point.

use glam::Vec3;

/// Most triangles in a leaf.
pub const LEAF_SIZE: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    a: u32,
    count: u32,
}

/// One indexed triangle: corner positions and the index into the source mesh.
#[derive(Clone, Copy, Debug)]
pub struct IndexedTriangle {
    /// Corner positions.
    pub p: [Vec3; 3],
    /// Index in the source mesh's triangle list.
    pub id: u32,
}

/// A point found on the indexed surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Source triangle index.
    pub triangle: u32,
    /// Barycentric coordinates (weights of corners 0, 1, 2).
    pub bary: Vec3,
    /// Distance from the query point (closest point) or ray parameter (ray).
    pub t: f32,
}

/// The BVH (see the module doc).
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<Node>,
    tris: Vec<IndexedTriangle>,
}

impl TriangleBvh {
    /// Builds over `triangles` (zero-area ones should be left out by the caller).
    pub fn build(mut triangles: Vec<IndexedTriangle>) -> TriangleBvh {
        if triangles.is_empty() {
            return TriangleBvh {
                nodes: Vec::new(),
                tris: triangles,
            };
        }
        let nodes = build_rec(&mut triangles, 0);
        TriangleBvh {
            nodes,
            tris: triangles,
        }
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes of the node and triangle arrays.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>()
            + self.tris.len() * std::mem::size_of::<IndexedTriangle>()
    }

    /// The closest surface point to `q` within `radius`, if any.
    pub fn closest_point(&self, q: Vec3, radius: f32) -> Option<SurfacePoint> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (radius * radius, None);
        self.walk(
            &mut best,
            |&(best_d2, _), node| box_distance2(node, q) >= best_d2,
            |(best_d2, best), tri| {
                let (c, bary) = closest_point_on_triangle(q, tri.p);
                let d2 = (c - q).length_squared();
                if d2 < *best_d2 {
                    *best_d2 = d2;
                    *best = Some(SurfacePoint {
                        triangle: tri.id,
                        bary,
                        t: 0.0,
                    });
                }
            },
            |index, node| {
                let left = index + 1;
                let right = node.a;
                let dl = box_distance2(&self.nodes[left as usize], q);
                let dr = box_distance2(&self.nodes[right as usize], q);
                // Push the farther child first so the nearer one is visited first.
                if dl <= dr {
                    [right, left]
                } else {
                    [left, right]
                }
            },
        );
        let (best_d2, best) = best;
        best.map(|mut b: SurfacePoint| {
            b.t = best_d2.sqrt();
            b
        })
    }

    /// The ray hit `origin + t·dir` (any `dir` length) with `t` closest to
    /// `t_center` among hits with `|t − t_center| < t_radius` for which
    /// `accept(hit)` holds.
    pub fn ray_closest_to(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_center: f32,
        t_radius: f32,
        accept: impl Fn(&SurfacePoint) -> bool,
    ) -> Option<SurfacePoint> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = dir.recip();
        let mut best = (t_radius, None);
        self.walk(
            &mut best,
            |&(best_dt, _), node| {
                !slab_overlaps(node, origin, inv, t_center - best_dt, t_center + best_dt)
            },
            |(best_dt, best), tri| {
                if let Some((t, bary)) = intersect(origin, dir, tri.p) {
                    let dt = (t - t_center).abs();
                    if dt < *best_dt {
                        let hit = SurfacePoint {
                            triangle: tri.id,
                            bary,
                            t,
                        };
                        if accept(&hit) {
                            *best_dt = dt;
                            *best = Some(hit);
                        }
                    }
                }
            },
            |index, node| [node.a, index + 1],
        );
        best.1
    }

    /// Depth-first walk from the root (a stack of 64): a popped node for
    /// which `skip(state, node)` holds is passed over (the test sees the
    /// latest `state`); a leaf hands each of its triangles to `leaf`; an
    /// inner node pushes the two nodes `children(index, node)` names, the
    /// second on top (visited first).
    fn walk<S>(
        &self,
        state: &mut S,
        skip: impl Fn(&S, &Node) -> bool,
        mut leaf: impl FnMut(&mut S, &IndexedTriangle),
        children: impl Fn(u32, &Node) -> [u32; 2],
    ) {
        let mut stack = [0u32; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let index = stack[sp];
            let node = &self.nodes[index as usize];
            if skip(state, node) {
                continue;
            }
            if node.count > 0 {
                for tri in &self.tris[node.a as usize..(node.a + node.count) as usize] {
                    leaf(state, tri);
                }
            } else if sp + 2 <= stack.len() {
                let [first, second] = children(index, node);
                stack[sp] = first;
                stack[sp + 1] = second;
                sp += 2;
            }
        }
    }
}

fn centroid(t: &IndexedTriangle) -> Vec3 {
    (t.p[0] + t.p[1] + t.p[2]) / 3.0
}

/// Builds the subtree over `tris` (whose first element sits at `offset` in
/// the final array) and returns its nodes, root first.
fn build_rec(tris: &mut [IndexedTriangle], offset: usize) -> Vec<Node> {
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (mut cmin, mut cmax) = (min, max);
    for t in tris.iter() {
        for p in t.p {
            min = min.min(p);
            max = max.max(p);
        }
        let c = centroid(t);
        cmin = cmin.min(c);
        cmax = cmax.max(c);
    }
    if tris.len() <= LEAF_SIZE {
        return vec![Node {
            min,
            max,
            a: offset as u32,
            count: tris.len() as u32,
        }];
    }
    let ext = cmax - cmin;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = tris.len() / 2;
    tris.select_nth_unstable_by(mid, |a, b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
    let (lt, rt) = tris.split_at_mut(mid);
    let (left, right) = if lt.len() > 4096 {
        rayon::join(|| build_rec(lt, offset), || build_rec(rt, offset + mid))
    } else {
        (build_rec(lt, offset), build_rec(rt, offset + mid))
    };
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    let right_index = 1 + left.len();
    nodes.push(Node {
        min,
        max,
        a: 0,
        count: 0,
    });
    // Child indices are relative to this subtree's root; they are made
    // absolute by adding the subtree's position when it is appended.
    let shift = |mut n: Node, by: usize| {
        if n.count == 0 {
            n.a += by as u32;
        }
        n
    };
    nodes.extend(left.into_iter().map(|n| shift(n, 1)));
    nodes.extend(right.into_iter().map(|n| shift(n, right_index)));
    nodes[0].a = right_index as u32;
    nodes
}

fn box_distance2(node: &Node, q: Vec3) -> f32 {
    let d = (node.min - q).max(q - node.max).max(Vec3::ZERO);
    d.length_squared()
}

fn slab_overlaps(node: &Node, o: Vec3, inv: Vec3, t0: f32, t1: f32) -> bool {
    let a = (node.min - o) * inv;
    let b = (node.max - o) * inv;
    // NaN (0 · ∞ for a ray in a slab's plane) is dropped by min/max.
    let lo = a.min(b).max_element().max(t0);
    let hi = a.max(b).min_element().min(t1);
    lo <= hi
}

/// Double-sided Möller–Trumbore: `(t, barycentric)` for any `t`.
fn intersect(o: Vec3, d: Vec3, p: [Vec3; 3]) -> Option<(f32, Vec3)> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det.abs() < 1e-20 {
        return None;
    }
    let inv = 1.0 / det;
    let tv = o - p[0];
    let u = tv.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    Some((t, Vec3::new(1.0 - u - v, u, v)))
}

/// Ericson's closest point on triangle `p` to `q`, with its barycentric
/// coordinates (Real-Time Collision Detection, §5.1.5).
pub fn closest_point_on_triangle(q: Vec3, p: [Vec3; 3]) -> (Vec3, Vec3) {
    let [a, b, c] = p;
    let ab = b - a;
    let ac = c - a;
    let (d1, d2) = edge_dots(q - a, ab, ac);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let (d3, d4) = edge_dots(q - b, ab, ac);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if let Some(v) = edge_param(vc, d1, d3) {
        return (a + ab * v, Vec3::new(1.0 - v, v, 0.0));
    }
    let (d5, d6) = edge_dots(q - c, ab, ac);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if let Some(w) = edge_param(vb, d2, d6) {
        return (a + ac * w, Vec3::new(1.0 - w, 0.0, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Vec3::new(0.0, 1.0 - w, w));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

/// Projections `(ab·d, ac·d)` of the offset `d` from a corner to the query.
fn edge_dots(d: Vec3, ab: Vec3, ac: Vec3) -> (f32, f32) {
    (ab.dot(d), ac.dot(d))
}

/// Edge parameter `near / (near - far)` when the query lies in that edge's
/// Voronoi region (`area ≤ 0`, `near ≥ 0`, `far ≤ 0`).
fn edge_param(area: f32, near: f32, far: f32) -> Option<f32> {
    (area <= 0.0 && near >= 0.0 && far <= 0.0).then(|| near / (near - far))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, 1) from a 64-bit LCG seeded with `seed`.
    fn lcg(mut s: u64) -> impl FnMut() -> f32 {
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A deterministic soup of small triangles in the unit cube.
    fn soup(n: usize) -> Vec<IndexedTriangle> {
        let mut r = lcg(12345);
        (0..n)
            .map(|i| {
                let c = Vec3::new(r(), r(), r());
                let p = [0, 1, 2].map(|_| c + 0.05 * Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5));
                IndexedTriangle { p, id: i as u32 }
            })
            .collect()
    }

    #[test]
    fn closest_point_and_ray_match_brute_force() {
        let tris = soup(3000);
        let bvh = TriangleBvh::build(tris.clone());
        let mut r = lcg(99);
        for _ in 0..300 {
            let q = Vec3::new(r(), r(), r()) * 1.2 - 0.1;
            let brute = tris
                .iter()
                .map(|t| (closest_point_on_triangle(q, t.p).0 - q).length())
                .fold(f32::INFINITY, f32::min);
            let found = bvh.closest_point(q, 10.0).unwrap();
            assert!((found.t - brute).abs() < 1e-5, "{} vs {brute}", found.t);
            assert!(bvh.closest_point(q, brute * 0.99).is_none());

            let d = Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize();
            let brute = tris
                .iter()
                .filter_map(|t| intersect(q, d, t.p))
                .map(|(t, _)| t)
                .filter(|t| t.abs() < 0.3)
                .fold(
                    f32::INFINITY,
                    |a: f32, b: f32| if b.abs() < a.abs() { b } else { a },
                );
            let hit = bvh.ray_closest_to(q, d, 0.0, 0.3, |_| true);
            match hit {
                Some(h) => assert!((h.t - brute).abs() < 1e-6),
                None => assert!(brute.is_infinite()),
            }
        }
    }

    #[test]
    fn ericson_regions() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let (c, b) = closest_point_on_triangle(Vec3::new(0.25, 0.25, 1.0), p);
        assert!((c - Vec3::new(0.25, 0.25, 0.0)).length() < 1e-6);
        assert!((b - Vec3::new(0.5, 0.25, 0.25)).length() < 1e-6);
        let (c, _) = closest_point_on_triangle(Vec3::new(2.0, -1.0, 0.0), p);
        assert_eq!(c, Vec3::X);
        let (c, b) = closest_point_on_triangle(Vec3::new(1.0, 1.0, 0.0), p);
        assert!((c - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6 && b.x.abs() < 1e-6);
    }
}
