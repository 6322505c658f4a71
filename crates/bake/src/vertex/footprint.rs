//! 2D grid vertices with none of their object under them.
//!
//! A 2D grid spans its object's bounding rectangle, and the object need not
//! fill it: an L-shaped floor, a wall with a window, a floor that runs on
//! through a doorway under the wall (Sponza's: its grid's last rows stand
//! behind the long walls, in a slot open to the sky, and read 0.76 where
//! the gallery floor before them gets 0.003). Such a vertex lights no point
//! of its object under it, yet the floor in front of the wall interpolates
//! it across the wall. It is *uncovered* when its lattice position, seen
//! along the plane's normal, falls on none of its object's triangles (to
//! [`EDGE_TOLERANCE`] of a cell), and is baked as an invalid vertex, so
//! that the fill ([`super::fill`]) gives it its covered neighbours'
//! average. A test over the vertex alone, not its cell: a margin of half a
//! cell would keep the vertex behind Sponza's wall at 0.65 m cells and not
//! at 0.8 m ones, as the wall stands 0.34 m before it.
//!
//! Cost: each triangle tests the vertices of its bounding rectangle in
//! vertex units. Where that would pass [`MAX_TESTS_PER_VERTEX`] tests a
//! vertex (many large overlapping triangles), the mask is left empty and
//! every vertex baked. 3D grids are read by other objects' surfaces too and
//! keep every vertex.

use glam::{Vec2, Vec3};
use ivg_grid::{GridKind, GridLayout};
use ivg_scene::Scene;

/// How far beyond a triangle's edge a vertex still counts as on it, in
/// cells.
pub const EDGE_TOLERANCE: f32 = 0.01;

/// Most point-in-triangle tests per grid vertex before the mask is given up.
pub const MAX_TESTS_PER_VERTEX: u64 = 64;

/// Per vertex of `layout` (index order), whether it is uncovered (module
/// doc); empty for a 3D grid, an object the scene does not have, or too
/// much work.
pub(crate) fn uncovered(scene: &Scene, layout: &GridLayout) -> Vec<bool> {
    if layout.kind != GridKind::Planar {
        return Vec::new();
    }
    let Some(object) = scene.objects.iter().find(|o| o.name == layout.object) else {
        return Vec::new();
    };
    let [nu, nv, _] = layout.resolution.map(|r| r as usize);
    if nu < 2 || nv < 2 {
        return Vec::new();
    }
    let step = |a: usize, n: usize| layout.extent[a] / (n - 1) as f32;
    let (du, dv) = (step(0, nu), step(1, nv));
    if !(du > 0.0 && dv > 0.0) {
        return Vec::new();
    }
    let shift = object.mesh.origin.as_vec3();
    let to_grid = |p: Vec3| {
        let d = p + shift - layout.origin;
        Vec2::new(d.dot(layout.basis[0]) / du, d.dot(layout.basis[1]) / dv)
    };
    let triangles: Vec<[Vec2; 3]> = (0..object.mesh.triangle_count())
        .map(|t| object.mesh.triangle_positions(t).map(to_grid))
        .collect();
    let span = |lo: f32, hi: f32, n: usize| {
        let first = (lo - EDGE_TOLERANCE).ceil().max(0.0);
        let last = (hi + EDGE_TOLERANCE).floor().min((n - 1) as f32);
        (first <= last).then_some((first as usize, last as usize))
    };
    let rectangles: Vec<_> = triangles
        .iter()
        .map(|c| {
            let lo = c[0].min(c[1]).min(c[2]);
            let hi = c[0].max(c[1]).max(c[2]);
            span(lo.x, hi.x, nu).zip(span(lo.y, hi.y, nv))
        })
        .collect();
    let tests: u64 = rectangles
        .iter()
        .flatten()
        .map(|&((i0, i1), (j0, j1))| ((i1 - i0 + 1) * (j1 - j0 + 1)) as u64)
        .sum();
    if tests > MAX_TESTS_PER_VERTEX * (nu * nv) as u64 {
        return Vec::new();
    }
    let mut out = vec![true; nu * nv];
    for (c, r) in triangles.iter().zip(&rectangles) {
        let Some(((i0, i1), (j0, j1))) = *r else {
            continue;
        };
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = j * nu + i;
                if out[k] && on_triangle(Vec2::new(i as f32, j as f32), c) {
                    out[k] = false;
                }
            }
        }
    }
    out
}

/// Whether `p` lies in triangle `c` or within [`EDGE_TOLERANCE`] of it.
fn on_triangle(p: Vec2, c: &[Vec2; 3]) -> bool {
    let edge = |a: Vec2, b: Vec2| (b - a).perp_dot(p - a);
    let e = [edge(c[0], c[1]), edge(c[1], c[2]), edge(c[2], c[0])];
    if e.iter().all(|&x| x >= 0.0) || e.iter().all(|&x| x <= 0.0) {
        return true;
    }
    (0..3).any(|k| segment_distance(p, c[k], c[(k + 1) % 3]) <= EDGE_TOLERANCE)
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ivg_scene::{GridSize, GridSpec, Mesh, Object, PlaneFacing, shapes};

    /// An L-shaped floor: a 4 × 4 m square with its (+x, +z) quarter cut.
    fn l_floor() -> Scene {
        let quarter = |x: f32, z: f32| {
            let mut q = shapes::quad("q", 2.0, 2.0);
            q.transform(glam::Mat4::from_translation(Vec3::new(x, 0.0, z)));
            q
        };
        let mesh = Mesh::merge(
            "floor",
            vec![quarter(-1.0, -1.0), quarter(1.0, -1.0), quarter(-1.0, 1.0)],
        );
        let mut object = Object::new(mesh);
        object.grid = Some(GridSpec::Planar {
            resolution: GridSize::Cell(0.5),
            facing: PlaneFacing::Auto,
            offset: None,
        });
        let mut scene = Scene::default();
        scene.objects.push(object);
        scene
    }

    #[test]
    fn the_missing_quarter_of_an_l_shaped_floor_is_uncovered() {
        let scene = l_floor();
        let settings = crate::BakeSettings::from_config(&scene.bake);
        let layout = &crate::grid_layouts(&scene, &settings).unwrap()[0];
        let mask = uncovered(&scene, layout);
        assert_eq!(mask.len(), layout.vertex_count());
        let [nu, nv, _] = layout.resolution.map(|r| r as usize);
        // Vertices more than half a cell inside the missing quarter.
        let mut missing = 0;
        for j in 0..nv {
            for i in 0..nu {
                let p = layout.position(i as u32, j as u32, 0);
                let inside = p.x > 0.3 && p.z > 0.3;
                assert_eq!(mask[j * nu + i], inside, "vertex ({i}, {j}) at {p}");
                missing += usize::from(inside);
            }
        }
        assert_eq!(missing, 16, "a 4 × 4 block of the 9 × 9 vertices");
    }

    #[test]
    fn a_vertex_a_fraction_of_a_cell_beyond_the_floor_is_uncovered() {
        // The floor's bounds reach 0.2 m further through a 0.5 m wide
        // doorway strip; the grid's last row (cells of 0.47 m) stands 0.43
        // of a cell beyond the floor everywhere else: within half a cell.
        let mut scene = l_floor();
        let mut strip = shapes::quad("strip", 0.5, 0.2);
        strip.transform(glam::Mat4::from_translation(Vec3::new(-1.75, 0.0, 2.1)));
        let floor = &mut scene.objects[0];
        floor.mesh = Mesh::merge("floor", vec![floor.mesh.clone(), strip]);
        let settings = crate::BakeSettings::from_config(&scene.bake);
        let layout = &crate::grid_layouts(&scene, &settings).unwrap()[0];
        let mask = uncovered(&scene, layout);
        let [nu, nv, _] = layout.resolution.map(|r| r as usize);
        let mut beyond = 0;
        for j in 0..nv {
            for i in 0..nu {
                let p = layout.position(i as u32, j as u32, 0);
                if p.z > 2.01 && !(-2.01..=-1.49).contains(&p.x) {
                    assert!(mask[j * nu + i], "vertex ({i}, {j}) at {p}");
                    beyond += 1;
                }
            }
        }
        assert!(beyond >= 7, "{beyond} vertices beyond the floor");
    }
}
