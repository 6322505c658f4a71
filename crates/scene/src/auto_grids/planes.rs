//! Quasi-planar parts of a mesh (the paper's "quasi-planar surfaces"):
//! triangles clustered by their oriented plane.
//!
//! Each triangle has a unit normal `n` and an offset `d = n·c` (its
//! centroid `c`). Triangles are visited by area, largest first; each joins
//! the first cluster whose seed plane it lies in — normals within
//! [`MAX_ANGLE_DEG`] and all three corners within `tolerance` of the seed
//! plane — or seeds a cluster of its own. Candidates are looked up in a hash
//! of quantised normals and offsets (the triangle's cell and its 80
//! neighbours), so the pass is linear in the triangles. Opposite faces of a
//! thin wall face opposite ways and stay apart; coplanar pieces apart from
//! each other (a floor around pillars) join, since one 2D grid covers them.

use std::collections::HashMap;

use glam::Vec3;

use crate::Mesh;

/// Largest angle between a triangle's normal and its plane's.
pub const MAX_ANGLE_DEG: f32 = 10.0;

/// Normal quantisation: components rounded to 1/`NORMAL_STEPS`.
const NORMAL_STEPS: f32 = 8.0;

/// Triangles of one oriented plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal (the seed triangle's): the side the triangles face.
    pub normal: Vec3,
    /// `normal · p` of points on the plane.
    pub offset: f32,
    /// Triangle indices in the mesh, largest seed first.
    pub triangles: Vec<u32>,
    /// Their total area.
    pub area: f64,
}

/// Triangle geometry the clustering reads.
struct Face {
    normal: Vec3,
    corners: [Vec3; 3],
    area: f32,
}

fn faces(mesh: &Mesh) -> Vec<Option<Face>> {
    (0..mesh.triangles.len())
        .map(|t| {
            let corners = mesh.triangle_positions(t);
            let [a, b, c] = corners;
            let cross = (b - a).cross(c - a);
            let area = 0.5 * cross.length();
            let normal = cross.try_normalize()?;
            (area.is_finite() && area > 0.0).then_some(Face {
                normal,
                corners,
                area,
            })
        })
        .collect()
}

/// Hash key of a quantised normal and offset.
type Key = ([i32; 3], i64);

fn key(normal: Vec3, offset: f32, tolerance: f32) -> Key {
    let q = (normal * NORMAL_STEPS).round();
    (
        [q.x as i32, q.y as i32, q.z as i32],
        (offset / tolerance).round() as i64,
    )
}

/// The 81 keys around `(q, d)`: each normal component and the offset ±1
/// step (a plane's seed may round into the next cell).
fn neighbours(q: [i32; 3], d: i64) -> impl Iterator<Item = Key> {
    (0..81).map(move |i: i32| {
        let step = |k: i32| (i / 3_i32.pow(k as u32)) % 3 - 1;
        (
            [q[0] + step(0), q[1] + step(1), q[2] + step(2)],
            d + i64::from(step(3)),
        )
    })
}

/// The oriented planes of `mesh`, largest first, corners within
/// `tolerance` (scene units, > 0) of each plane (module doc).
pub fn planes(mesh: &Mesh, tolerance: f32) -> Vec<Plane> {
    let faces = faces(mesh);
    let mut order: Vec<usize> = (0..faces.len()).filter(|&t| faces[t].is_some()).collect();
    let area = |t: usize| faces[t].as_ref().map_or(0.0, |f| f.area);
    order.sort_by(|&a, &b| area(b).total_cmp(&area(a)).then(a.cmp(&b)));
    let cos_max = MAX_ANGLE_DEG.to_radians().cos();
    let mut planes: Vec<Plane> = Vec::new();
    let mut index: HashMap<Key, Vec<usize>> = HashMap::new();
    for t in order {
        let Some(f) = &faces[t] else { continue };
        let offset = f.normal.dot(f.corners[0]);
        let (q, d) = key(f.normal, offset, tolerance);
        let fits = |p: &Plane| {
            p.normal.dot(f.normal) >= cos_max
                && f.corners
                    .iter()
                    .all(|c| (p.normal.dot(*c) - p.offset).abs() <= tolerance)
        };
        let found = neighbours(q, d)
            .filter_map(|k| index.get(&k))
            .flatten()
            .copied()
            .find(|&p| fits(&planes[p]));
        let p = found.unwrap_or_else(|| {
            planes.push(Plane {
                normal: f.normal,
                offset,
                triangles: Vec::new(),
                area: 0.0,
            });
            index.entry((q, d)).or_default().push(planes.len() - 1);
            planes.len() - 1
        });
        planes[p].triangles.push(t as u32);
        planes[p].area += f64::from(f.area);
    }
    planes.sort_by(|a, b| b.area.total_cmp(&a.area));
    planes
}

/// An orthonormal pair spanning the plane of unit normal `n`.
fn in_plane_axes(n: Vec3) -> (Vec3, Vec3) {
    let helper = if n.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
    let u = helper.cross(n).normalize();
    (u, n.cross(u))
}

/// `plane` split into the pieces that lie apart by more than about `cell`
/// (a gallery floor on either side of an atrium): the plane's triangles
/// cover cells of an occupancy image of edge `cell` in the plane (each its
/// bounding rectangle), 4-connected cells make a piece, and a triangle
/// goes with the piece of its centroid. Largest piece first.
pub fn pieces(mesh: &Mesh, plane: &Plane, cell: f32) -> Vec<Plane> {
    let (u, v) = in_plane_axes(plane.normal);
    let uv = |p: Vec3| glam::Vec2::new(u.dot(p), v.dot(p));
    let corners: Vec<[glam::Vec2; 3]> = plane
        .triangles
        .iter()
        .map(|&t| mesh.triangle_positions(t as usize).map(uv))
        .collect();
    let (mut lo, mut hi) = (
        glam::Vec2::splat(f32::INFINITY),
        glam::Vec2::splat(f32::NEG_INFINITY),
    );
    for c in corners.iter().flatten() {
        (lo, hi) = (lo.min(*c), hi.max(*c));
    }
    let cell = cell
        .max((hi - lo).max_element() / 1024.0)
        .max(f32::MIN_POSITIVE);
    let dims = ((hi - lo) / cell).as_uvec2() + glam::UVec2::ONE;
    let (w, h) = (dims.x as usize, dims.y as usize);
    let at = |p: glam::Vec2| {
        let q = ((p - lo) / cell).as_uvec2().min(dims - glam::UVec2::ONE);
        q.y as usize * w + q.x as usize
    };
    let mut label = vec![0u32; w * h]; // 0: empty, 1: covered, then piece + 2
    for c in &corners {
        let (a, b) = (at(c[0].min(c[1]).min(c[2])), at(c[0].max(c[1]).max(c[2])));
        for y in a / w..=b / w {
            for x in a % w..=b % w {
                label[y * w + x] = 1;
            }
        }
    }
    let count = flood_pieces(&mut label, w, h);
    let mut out: Vec<Plane> = (0..count)
        .map(|_| Plane {
            triangles: Vec::new(),
            area: 0.0,
            ..*plane
        })
        .collect();
    for (&t, c) in plane.triangles.iter().zip(&corners) {
        let piece = (label[at((c[0] + c[1] + c[2]) / 3.0)] - 2) as usize;
        let [a, b, d] = mesh.triangle_positions(t as usize);
        out[piece].triangles.push(t);
        out[piece].area += f64::from(0.5 * (b - a).cross(d - a).length());
    }
    out.retain(|p| !p.triangles.is_empty());
    out.sort_by(|a, b| b.area.total_cmp(&a.area));
    out
}

/// Labels the 4-connected runs of covered cells (`1`) as `2, 3, …`;
/// returns how many there are.
fn flood_pieces(label: &mut [u32], w: usize, h: usize) -> usize {
    let mut count = 0;
    for start in 0..label.len() {
        if label[start] != 1 {
            continue;
        }
        let id = count as u32 + 2;
        count += 1;
        let mut stack = vec![start];
        label[start] = id;
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let around = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in around.into_iter().flatten() {
                if label[j] == 1 {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::quad;

    #[test]
    fn a_closed_room_is_six_planes_and_coplanar_pieces_one() {
        let scene = crate::default_scene();
        let walls: Vec<Mesh> = scene
            .objects
            .iter()
            .filter(|o| o.name != "statue")
            .map(|o| o.mesh.clone())
            .collect();
        let found = planes(&Mesh::merge("room", walls), 1e-3);
        assert_eq!(found.len(), 6, "{found:?}");
        assert!(found.iter().all(|p| p.triangles.len() == 2));
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            assert!(found.iter().any(|p| p.normal.dot(axis) > 0.999));
            assert!(found.iter().any(|p| p.normal.dot(-axis) > 0.999));
        }
        // Two coplanar quads apart from each other are one plane; a third
        // tilted by 20° is another.
        let mut a = quad("a", 1.0, 1.0);
        let mut b = quad("b", 1.0, 1.0);
        let mut c = quad("c", 1.0, 1.0);
        a.transform(glam::Mat4::from_translation(Vec3::new(-2.0, 0.0, 0.0)));
        b.transform(glam::Mat4::from_translation(Vec3::new(2.0, 0.0, 0.0)));
        c.transform(glam::Mat4::from_rotation_x(20f32.to_radians()));
        let mesh = Mesh::merge("abc", vec![a, b, c]);
        let found = planes(&mesh, 1e-3);
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!(found[0].triangles.len(), 4);
        // Three cells apart, the two quads are two pieces; with cells
        // larger than the gap, one.
        assert_eq!(pieces(&mesh, &found[0], 0.5).len(), 2);
        assert_eq!(pieces(&mesh, &found[0], 4.0).len(), 1);
    }
}
