//! Procedural geometry: quads for walls and floors, and a statue-like scan
//! stand-in of any size for the built-in scene and for tests.
//!
//! The statue is a closed star-shaped surface of revolution about +Y:
//! vertex (i, j) sits at height `y = H·t_i` and angle `φ_j = 2πj/n_φ` at
//! radius `r(t, φ) = profile(t) · (1 + drapery(t, φ)) + relief(p)`, with
//! `relief` a fixed-seed fractal value noise evaluated on the 3D position (so
//! there is no seam at φ = 0). The profile (pedestal, waist, robed body,
//! shoulders, neck, head) and deep drapery folds give concavities that trap
//! light; the noise gives millimetre detail that a simplified mesh loses and
//! normal detail (APO, atlas) must restore. Both ends are closed by fans, so
//! the surface is watertight: `2·n_rings·n_φ + 2·n_φ` triangles.

use glam::{Vec2, Vec3};

use crate::mesh::{Mesh, MeshGroup};

/// A `width × depth` rectangle in the XZ plane, centred on the origin,
/// facing +Y, with UVs spanning [0, 1]² (u along +X, v along +Z).
pub fn quad(name: &str, width: f32, depth: f32) -> Mesh {
    let (hx, hz) = (0.5 * width, 0.5 * depth);
    Mesh {
        name: name.to_string(),
        positions: vec![
            Vec3::new(-hx, 0.0, -hz),
            Vec3::new(hx, 0.0, -hz),
            Vec3::new(hx, 0.0, hz),
            Vec3::new(-hx, 0.0, hz),
        ],
        normals: vec![Vec3::Y; 4],
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        triangles: vec![[0, 2, 1], [0, 3, 2]],
        material_ids: vec![0, 0],
        groups: vec![MeshGroup {
            name: name.to_string(),
            triangles: 0..2,
        }],
        ..Mesh::default()
    }
}

/// Parameters of the procedural statue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatueParams {
    /// Approximate triangle count (the exact count is `2·rings·segments + 2·segments`).
    pub triangles: usize,
    /// Height in scene units.
    pub height: f32,
    /// Noise seed.
    pub seed: u32,
}

impl Default for StatueParams {
    fn default() -> Self {
        StatueParams {
            triangles: 1_000_000,
            height: 1.6,
            seed: 7,
        }
    }
}

/// Builds the statue (see the module doc), base centred on the origin.
pub fn statue(name: &str, params: StatueParams) -> Mesh {
    // Quads are kept roughly square: segments ≈ 1.2 × rings.
    let quads = (params.triangles.max(64) / 2) as f64;
    let rings = ((quads / 1.2).sqrt().round() as usize).max(4);
    let segments = ((quads / rings as f64).round() as usize).max(8);
    let h = params.height;
    let mut positions = Vec::with_capacity((rings + 1) * segments + 2);
    for i in 0..=rings {
        let t = i as f32 / rings as f32;
        let base = profile(t) * h;
        for j in 0..segments {
            let phi = std::f32::consts::TAU * j as f32 / segments as f32;
            let dir = Vec3::new(phi.cos(), 0.0, phi.sin());
            let r0 = base * (1.0 + drapery(t, phi));
            let p = dir * r0 + Vec3::Y * (t * h);
            let r = (r0 + h * relief(p / h, params.seed)).max(0.002 * h);
            positions.push(dir * r + Vec3::Y * (t * h));
        }
    }
    let bottom = positions.len() as u32;
    positions.push(Vec3::ZERO);
    let top = positions.len() as u32;
    positions.push(Vec3::Y * h);

    let seg = segments as u32;
    let mut triangles = Vec::with_capacity(2 * rings * segments + 2 * segments);
    for i in 0..rings as u32 {
        for j in 0..seg {
            let a = i * seg + j;
            let b = i * seg + (j + 1) % seg;
            let (c, d) = (a + seg, b + seg);
            // Outward-facing (counter-clockwise seen from outside).
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    let last = rings as u32 * seg;
    for j in 0..seg {
        let next = (j + 1) % seg;
        triangles.push([bottom, j, next]);
        triangles.push([top, last + next, last + j]);
    }
    let n = triangles.len() as u32;
    let mut mesh = Mesh {
        name: name.to_string(),
        positions,
        triangles,
        material_ids: vec![0; n as usize],
        groups: vec![MeshGroup {
            name: name.to_string(),
            triangles: 0..n,
        }],
        ..Mesh::default()
    };
    mesh.normals = mesh.face_weighted_normals();
    mesh
}

/// Radius over height (both as fractions of the statue's height).
fn profile(t: f32) -> f32 {
    let s = |a: f32, b: f32, x: f32| {
        let u = ((x - a) / (b - a)).clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    };
    let pedestal = 0.21;
    let plinth_gap = 0.12; // the narrow throat above the pedestal
    let body = 0.16 + 0.035 * (std::f32::consts::PI * (t - 0.2) / 0.5).sin();
    let shoulders = 0.17;
    let neck = 0.045;
    let head_c = 0.91;
    let head_r = 0.085;
    let mut r = pedestal;
    r += (plinth_gap - pedestal) * s(0.10, 0.13, t);
    r += (body - plinth_gap) * s(0.13, 0.20, t);
    r += (shoulders - body) * s(0.60, 0.74, t);
    r += (neck - shoulders) * s(0.76, 0.82, t);
    if t > 0.82 {
        let d = ((t - head_c) / head_r).clamp(-1.0, 1.0);
        let head = head_r * 0.85 * (1.0 - d * d).max(0.0).sqrt();
        r = r.max(head).min(head.max(neck * (1.0 - s(0.97, 1.0, t))));
    }
    r.max(0.004)
}

/// Deep vertical folds on the robe, fading out on the pedestal and head.
fn drapery(t: f32, phi: f32) -> f32 {
    let robe = ((t - 0.14) / 0.06).clamp(0.0, 1.0) * ((0.78 - t) / 0.06).clamp(0.0, 1.0);
    let folds = (9.0 * phi + 2.5 * (3.0 * t).sin()).sin();
    // Sharpened so the valleys are narrow and deep.
    robe * 0.22 * (folds.abs().powf(0.6) * folds.signum() - 0.3)
}

/// Fractal value noise (four octaves), amplitude ~1% of the height.
fn relief(p: Vec3, seed: u32) -> f32 {
    let mut sum = 0.0;
    let mut amp = 0.006;
    let mut freq = 18.0;
    for octave in 0..4 {
        sum += amp * value_noise(p * freq, seed.wrapping_add(octave));
        amp *= 0.5;
        freq *= 2.3;
    }
    sum
}

/// Trilinear value noise in [−1, 1] on an integer lattice hashed with `seed`.
fn value_noise(p: Vec3, seed: u32) -> f32 {
    let cell = p.floor();
    let f = p - cell;
    let w = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let (x, y, z) = (cell.x as i32, cell.y as i32, cell.z as i32);
    let at = |dx: i32, dy: i32, dz: i32| lattice_value(x + dx, y + dy, z + dz, seed);
    let x00 = at(0, 0, 0) + (at(1, 0, 0) - at(0, 0, 0)) * w.x;
    let x10 = at(0, 1, 0) + (at(1, 1, 0) - at(0, 1, 0)) * w.x;
    let x01 = at(0, 0, 1) + (at(1, 0, 1) - at(0, 0, 1)) * w.x;
    let x11 = at(0, 1, 1) + (at(1, 1, 1) - at(0, 1, 1)) * w.x;
    let y0 = x00 + (x10 - x00) * w.y;
    let y1 = x01 + (x11 - x01) * w.y;
    y0 + (y1 - y0) * w.z
}

fn lattice_value(x: i32, y: i32, z: i32, seed: u32) -> f32 {
    // A 32-bit integer hash (lowbias32) of the packed lattice coordinates.
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ seed.wrapping_mul(0x9e37_79b9);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    (h as f32 / u32::MAX as f32) * 2.0 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::path::Path;

    #[test]
    fn statue_is_closed_and_sized() {
        let m = statue(
            "s",
            StatueParams {
                triangles: 20_000,
                ..StatueParams::default()
            },
        );
        let n = m.triangle_count();
        assert!((19_000..=21_000).contains(&n), "{n}");
        // Closed 2-manifold: every edge is shared by exactly two triangles, in opposite directions.
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
        }
        assert!(edges.values().all(|&v| v == 0));
        let b = m.bounds();
        assert!((b.max.y - 1.6).abs() < 1e-5 && b.min.y == 0.0);
        let (m, repairs) = m.finish(Path::new("<statue>")).unwrap();
        assert_eq!(repairs.zero_area_triangles, 0);
        // Outward normals: the normal at the widest ring points away from the axis.
        let i = m
            .positions
            .iter()
            .position(|p| p.y > 0.4 && p.y < 0.5)
            .unwrap();
        let radial = Vec3::new(m.positions[i].x, 0.0, m.positions[i].z).normalize();
        assert!(m.normals[i].dot(radial) > 0.0);
    }

    #[test]
    fn statue_is_deterministic_and_detailed() {
        let p = StatueParams {
            triangles: 5_000,
            ..StatueParams::default()
        };
        assert_eq!(statue("a", p).positions, statue("a", p).positions);
        let other = statue("a", StatueParams { seed: 8, ..p });
        assert_ne!(statue("a", p).positions, other.positions);
    }

    #[test]
    fn quad_faces_up() {
        let (q, _) = quad("floor", 2.0, 3.0).finish(Path::new("q")).unwrap();
        let [a, b, c] = q.triangle_positions(0);
        assert!((b - a).cross(c - a).normalize().y > 0.999);
        assert!((q.surface_area() - 6.0).abs() < 1e-9);
    }
}
