//! The simplified surface that carries the detail: checked input, points
//! and interpolated normals by (triangle, barycentric), and sample points.
//!
//! Samples for the APO lie on a square lattice of pitch s (the spacing) in
//! the triangle's own plane — the triangle laid flat with its longest edge
//! on the x axis, lattice points `((i + ½)s, (j + ½)s)` that fall inside —
//! plus ⌈|e|/s⌉ evenly spaced points on each edge e. A point of the
//! triangle whose nearest lattice point lies outside is within s·√2/2 of an
//! edge, hence within ≈ 0.87 s of an edge sample: no point is farther than s
//! from a sample, whatever the triangle's shape, and the count is about
//! area/s² + perimeter/s (a sliver costs its perimeter, not its longest
//! edge squared). Every octree cell the surface crosses by more than a
//! sliver receives samples, with no random gaps, deterministically.

use std::collections::HashMap;

use glam::Vec3;
use ivg_scene::Mesh;

use crate::error::{ApoError, Result};

/// A checked simplified mesh (see the module doc).
#[derive(Clone, Debug)]
pub struct Surface {
    /// Mesh name, for messages.
    pub name: String,
    /// Vertex positions (relative to the mesh origin).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals (the mesh's, or area-weighted face normals when it has none).
    pub normals: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
}

/// Checks indices and coordinates of any mesh; returns its vertex normals.
pub(crate) fn check_mesh(mesh: &Mesh) -> Result<Vec<Vec3>> {
    let n = mesh.positions.len();
    if let Some(v) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(ApoError::NonFinite {
            mesh: mesh.name.clone(),
            vertex: v,
        });
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
            return Err(ApoError::IndexOutOfRange {
                mesh: mesh.name.clone(),
                triangle: t,
                vertex: v,
                vertices: n,
            });
        }
    }
    if mesh.normals.len() != n {
        return Ok(mesh.face_weighted_normals());
    }
    mesh.normals
        .iter()
        .enumerate()
        .map(|(v, m)| {
            m.try_normalize().ok_or_else(|| ApoError::NonFinite {
                mesh: mesh.name.clone(),
                vertex: v,
            })
        })
        .collect()
}

impl Surface {
    /// Checks `mesh` as the simplified surface: finite, in range, non-empty,
    /// no zero-area triangle, and (with `reject_non_manifold`) no edge on
    /// more than two triangles.
    pub fn new(mesh: &Mesh, reject_non_manifold: bool) -> Result<Surface> {
        let normals = check_mesh(mesh)?;
        if mesh.triangles.is_empty() {
            return Err(ApoError::EmptyMesh {
                mesh: mesh.name.clone(),
            });
        }
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.triangle_positions(t);
            let tri = mesh.triangles[t];
            if tri[0] == tri[1]
                || tri[1] == tri[2]
                || tri[0] == tri[2]
                || (b - a).cross(c - a).length_squared() == 0.0
            {
                return Err(ApoError::DegenerateTriangle {
                    mesh: mesh.name.clone(),
                    triangle: t,
                });
            }
        }
        if reject_non_manifold {
            let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
            for tri in &mesh.triangles {
                for k in 0..3 {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    *edges.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            // Report the smallest offending edge, so the message is deterministic.
            if let Some((&(a, b), &count)) = edges.iter().filter(|(_, c)| **c > 2).min() {
                return Err(ApoError::NonManifoldEdge {
                    mesh: mesh.name.clone(),
                    a,
                    b,
                    count,
                });
            }
        }
        Ok(Surface {
            name: mesh.name.clone(),
            positions: mesh.positions.clone(),
            normals,
            triangles: mesh.triangles.clone(),
        })
    }

    /// Corner positions of triangle `t`.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|v| self.positions[v as usize])
    }

    /// The point at barycentric `bary` of triangle `t`.
    pub fn point(&self, t: usize, bary: Vec3) -> Vec3 {
        let [a, b, c] = self.corners(t);
        a * bary.x + b * bary.y + c * bary.z
    }

    /// The interpolated (Phong) unit normal at `bary` of triangle `t`, or the
    /// face normal where the corner normals cancel.
    pub fn normal(&self, t: usize, bary: Vec3) -> Vec3 {
        let [a, b, c] = self.triangles[t].map(|v| self.normals[v as usize]);
        let n = a * bary.x + b * bary.y + c * bary.z;
        n.try_normalize().unwrap_or_else(|| self.face_normal(t))
    }

    /// The corner normals extrapolated to `bary` (weights may be negative,
    /// outside the triangle), or the face normal where they cancel.
    pub(crate) fn extrapolated_normal(&self, t: usize, bary: Vec3) -> Vec3 {
        let [a, b, c] = self.triangles[t].map(|v| self.normals[v as usize]);
        let n = a * bary.x + b * bary.y + c * bary.z;
        match n.try_normalize() {
            Some(n) if n.dot(self.face_normal(t)) > 0.0 => n,
            _ => self.face_normal(t),
        }
    }

    /// The unit face normal of triangle `t` (counter-clockwise front).
    pub(crate) fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a).normalize_or(Vec3::Y)
    }

    /// Bounds of the positions.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        )
    }

    /// Barycentric sample points of triangle `t` at `spacing` (module doc).
    pub fn samples(&self, t: usize, spacing: f32) -> Vec<Vec3> {
        let FlatFrame { k, l, cx, cy } = FlatFrame::new(self.corners(t));
        // Weights of (a, b, c) for a flat point, reordered to corners 0, 1, 2.
        let bary = |qx: f32, qy: f32| {
            let wc = qy / cy;
            let wb = (qx - wc * cx) / l;
            let w = [1.0 - wb - wc, wb, wc];
            let mut out = [0.0; 3];
            for (i, wi) in w.into_iter().enumerate() {
                out[(k + i) % 3] = wi;
            }
            Vec3::from_array(out)
        };
        let mut out = Vec::new();
        let s = spacing;
        let (x0, x1) = (cx.min(0.0), cx.max(l));
        let (nx, ny) = (((x1 - x0) / s).ceil() as usize, (cy / s).ceil() as usize);
        for j in 0..ny.min(1 << 16) {
            for i in 0..nx.min(1 << 16) {
                let w = bary(x0 + (i as f32 + 0.5) * s, (j as f32 + 0.5) * s);
                if w.min_element() >= 0.0 {
                    out.push(w);
                }
            }
        }
        let flat = [(0.0, 0.0), (l, 0.0), (cx, cy)];
        for e in 0..3 {
            let (p0, p1) = (flat[e], flat[(e + 1) % 3]);
            let n = (((p1.0 - p0.0).hypot(p1.1 - p0.1) / s).ceil() as usize).clamp(1, 1 << 16);
            for m in 0..n {
                let f = (m as f32 + 0.5) / n as f32;
                let w = bary(p0.0 + (p1.0 - p0.0) * f, p0.1 + (p1.1 - p0.1) * f);
                out.push(w.max(Vec3::ZERO) / w.max(Vec3::ZERO).element_sum());
            }
        }
        out
    }
}

/// A small deterministic generator (SplitMix64) for test and benchmark points.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    /// Next value in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

impl Surface {
    /// `count` area-uniform random points `(triangle, barycentric)` from `seed`.
    pub fn random_points(&self, count: usize, seed: u64) -> Vec<(usize, Vec3)> {
        let mut cdf = Vec::with_capacity(self.triangles.len());
        let mut total = 0.0f64;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            total += f64::from((b - a).cross(c - a).length());
            cdf.push(total);
        }
        let mut rng = Rng::new(seed);
        (0..count)
            .map(|_| {
                let x = f64::from(rng.next_f32()) * total;
                let t = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
                let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                (t, Vec3::new(1.0 - u - v, u, v))
            })
            .collect()
    }
}

/// Triangle laid flat along its longest edge: corner `k` at the origin,
/// corner `k+1` at `(l, 0)`, corner `k+2` at `(cx, cy)` with `cy ≥ 0`.
pub(crate) struct FlatFrame {
    /// Start corner of the longest edge.
    pub k: usize,
    /// Length of the longest edge.
    pub l: f32,
    /// Third corner along the longest edge.
    pub cx: f32,
    /// Third corner's distance from the longest edge.
    pub cy: f32,
}

impl FlatFrame {
    /// Frame of the corners `p` (`x = (b − a)/l`, `cx = (c − a)·x`, `cy = |(c − a)×x|`).
    pub(crate) fn new(p: [Vec3; 3]) -> Self {
        let len = |k: usize| (p[(k + 1) % 3] - p[k]).length();
        let k = (0..3)
            .max_by(|&a, &b| len(a).total_cmp(&len(b)))
            .unwrap_or(0);
        let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
        let l = (b - a).length();
        let x = (b - a) / l;
        let (cx, cy) = ((c - a).dot(x), (c - a).cross(x).length());
        FlatFrame { k, l, cx, cy }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_cover_the_triangle() {
        let s = Surface {
            name: "t".into(),
            positions: vec![
                Vec3::ZERO,
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.3, 0.7, 0.0),
            ],
            normals: vec![Vec3::Z; 3],
            triangles: vec![[0, 1, 2]],
        };
        let spacing = 0.05;
        let samples: Vec<Vec3> = s
            .samples(0, spacing)
            .iter()
            .map(|&b| s.point(0, b))
            .collect();
        // Area 0.35, perimeter ≈ 2.68: about 140 lattice + 54 edge points.
        assert!((170..230).contains(&samples.len()), "{}", samples.len());
        for p in s.random_points(2000, 3) {
            let q = s.point(p.0, p.1);
            let d = samples
                .iter()
                .map(|&x| (x - q).length())
                .fold(f32::INFINITY, f32::min);
            assert!(d <= spacing, "{d}");
        }
    }
}
